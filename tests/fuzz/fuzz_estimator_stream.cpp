// libFuzzer target: every registered estimator (estimator_registry.hpp) fed an
// arbitrary measurement stream: plausible ballistic samples mixed with NaN,
// inf, huge, negative and subnormal values, repeated, earlier and far-future
// times, long gaps, degenerate and non-finite R, and resets.
//
// Input: byte 0 picks the estimator (modulo the registry size), bytes 1..6
// the flight the plausible samples follow, then per measurement an op byte:
//   op % 16 == 0          reset()
//   (op >> 4) & 7         time: 0-3 next frame (1..256 ms later), 4 same time,
//                         5 earlier, 6 any double, 7 last time + any double
//   op & 8                R from three raw doubles (diagonal) instead of sigma^2 I
// then a mask byte (bit i: axis i a raw double, else the flight plus noise)
// and the values themselves. At most 64 measurements.
//
// Invariants after every update (estimator.hpp, measurement.hpp):
//   - update() never throws (an escaping exception is a crash);
//   - a measurement with a non-finite t, p or R is kNotFinite, and kNotFinite
//     means that or an R that is not positive definite; a finite measurement
//     not after the last accepted time is kStale (or kNotFinite for a bad R);
//   - a rejected update leaves estimate() exactly as it was;
//   - an accepted update's estimate (when there is one) is at the measurement
//     time and has finite p, v, drag and spin and a finite, symmetric
//     (relative 1e-9 of the largest entry), positive definite (LLT)
//     covariance of size 6, 7, 9 or 10;
//   - after reset() there is no estimate;
//   - the predictor takes the final estimate (to_ball_state) without throwing.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "fuzz_support.hpp"
#include "intercept/estimation/estimator_registry.hpp"
#include "intercept/prediction/predictor.hpp"

namespace {

using intercept::fuzz::check;
namespace est = intercept::estimation;
namespace pred = intercept::prediction;

constexpr int kMaxMeasurements = 64;

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

bool same_matrix(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) return false;
  for (Eigen::Index i = 0; i < a.size(); ++i) {
    if (!same_bits(a.data()[i], b.data()[i])) return false;
  }
  return true;
}

bool same_estimate(const std::optional<est::Estimate>& a, const std::optional<est::Estimate>& b) {
  if (a.has_value() != b.has_value()) return false;
  if (!a) return true;
  if (!same_bits(a->t_s, b->t_s) || !same_matrix(a->p_world, b->p_world) ||
      !same_matrix(a->v_world, b->v_world) || !same_matrix(a->covariance, b->covariance)) {
    return false;
  }
  if (a->drag_k.has_value() != b->drag_k.has_value()) return false;
  if (a->drag_k && !same_bits(*a->drag_k, *b->drag_k)) return false;
  if (a->spin_world.has_value() != b->spin_world.has_value()) return false;
  return !a->spin_world || same_matrix(*a->spin_world, *b->spin_world);
}

std::string describe(const std::string& name, int index, const est::Measurement& m,
                     est::UpdateStatus status) {
  char text[400];
  std::snprintf(text, sizeof text,
                "%s, measurement %d: t %.17g p (%.17g %.17g %.17g) R diag (%.17g %.17g %.17g), "
                "status %s",
                name.c_str(), index, m.t_s, m.p_world.x(), m.p_world.y(), m.p_world.z(), m.R(0, 0),
                m.R(1, 1), m.R(2, 2), est::to_string(status));
  return text;
}

void check_estimate(const est::Estimate& e, const est::Measurement& m, const std::string& what) {
  check(e.t_s == m.t_s, "accepted estimate not at the measurement time", what);
  check(e.p_world.allFinite() && e.v_world.allFinite(), "accepted estimate p or v not finite",
        what);
  if (e.drag_k) check(std::isfinite(*e.drag_k), "accepted estimate drag_k not finite", what);
  if (e.spin_world) check(e.spin_world->allFinite(), "accepted estimate spin not finite", what);
  const Eigen::MatrixXd& P = e.covariance;
  if (P.size() == 0) return;  // paper-queue has none
  const Eigen::Index n = P.rows();
  check(P.cols() == n && (n == 6 || n == 7 || n == 9 || n == 10), "covariance not square 6/7/9/10",
        what);
  const Eigen::Index expected = 6 + (e.drag_k ? 1 : 0) + (e.spin_world ? 3 : 0);
  check(n == expected, "covariance size does not match the layout [p, v, k?, w?]", what);
  check(P.allFinite(), "accepted covariance not finite", what);
  check(intercept::fuzz::symmetric(P), "accepted covariance not symmetric", what);
  check(intercept::fuzz::positive_definite(P), "accepted covariance not positive definite", what);
}

bool finite_measurement(const est::Measurement& m) {
  return std::isfinite(m.t_s) && m.p_world.allFinite() && m.R.allFinite();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::vector<std::string> names = est::estimator_names();
  static const pred::Predictor predictor = [] {
    pred::PredictorOptions options;
    options.stop = pred::StopRule::horizon(0.05);
    return pred::Predictor(pred::FlightModel(), options);
  }();

  intercept::fuzz::ByteReader bytes(data, size);
  const std::string& name = names[bytes.u8() % names.size()];
  std::unique_ptr<est::Estimator> estimator = est::make_estimator(name);

  // The flight the plausible samples follow: p0 within +-6.4 m, v0 within +-12.8 m/s.
  Eigen::Vector3d p0, v0;
  for (int i = 0; i < 3; ++i) p0[i] = (bytes.u8() - 128) * 0.05;
  for (int i = 0; i < 3; ++i) v0[i] = (bytes.u8() - 128) * 0.1;
  const Eigen::Vector3d g(0.0, 0.0, -9.81);

  double t_prev = 0.0;  // the last time used to build the next one
  std::optional<double> last_accepted;
  for (int index = 0; index < kMaxMeasurements && !bytes.empty(); ++index) {
    const std::uint8_t op = bytes.u8();
    if (op % 16 == 0) {
      estimator->reset();
      check(!estimator->estimate().has_value(), "estimate after reset()", name);
      last_accepted.reset();
      continue;
    }
    est::Measurement m;
    switch ((op >> 4) & 7) {
      case 4:
        m.t_s = t_prev;
        break;
      case 5:
        m.t_s = t_prev - bytes.u8() * 1e-3;
        break;
      case 6:
        m.t_s = bytes.raw_double();
        break;
      case 7:
        m.t_s = t_prev + bytes.raw_double();
        break;
      default:
        m.t_s = t_prev + (1 + bytes.u8()) * 1e-3;
        break;
    }
    const std::uint8_t mask = bytes.u8();
    const Eigen::Vector3d truth = p0 + v0 * m.t_s + 0.5 * g * m.t_s * m.t_s;
    for (int i = 0; i < 3; ++i) {
      m.p_world[i] = (mask >> i) & 1 ? bytes.raw_double()
                                     : truth[i] + (static_cast<int>(bytes.u8()) - 128) * 2e-4;
    }
    if (op & 8) {
      m.R = Eigen::Matrix3d::Zero();
      for (int i = 0; i < 3; ++i) m.R(i, i) = bytes.raw_double();
    } else {
      // sigma from 0.06 mm to 16 m in quarter octaves.
      const double sigma = 1e-3 * std::exp2((bytes.u8() % 64) / 4.0 - 4.0);
      m.R = Eigen::Matrix3d::Identity() * sigma * sigma;
    }
    if (std::isfinite(m.t_s)) t_prev = m.t_s;

    const std::optional<est::Estimate> before = estimator->estimate();
    const est::UpdateResult result = estimator->update(m);
    const std::optional<est::Estimate> after = estimator->estimate();
    const std::string what = describe(name, index, m, result.status);

    const bool finite = finite_measurement(m);
    const bool r_spd = finite && intercept::fuzz::positive_definite(m.R);
    if (!finite) {
      check(result.status == est::UpdateStatus::kNotFinite, "non-finite measurement not kNotFinite",
            what);
    } else if (last_accepted && !(m.t_s > *last_accepted)) {
      // Some estimators test R before the time (a non-SPD R is kNotFinite there).
      check(result.status == est::UpdateStatus::kStale ||
                (!r_spd && result.status == est::UpdateStatus::kNotFinite),
            "time not after the last accepted not kStale", what);
    }
    if (result.status == est::UpdateStatus::kNotFinite) {
      check(!r_spd, "finite measurement with an SPD R rejected as kNotFinite", what);
    }
    if (!est::accepted(result.status)) {
      check(same_estimate(before, after), "rejected update changed the estimate", what);
      continue;
    }
    last_accepted = m.t_s;
    if (after) check_estimate(*after, m, what);
  }
  // The predictor takes the final estimate (once: covariance propagation is the slow part).
  if (const std::optional<est::Estimate> final_estimate = estimator->estimate()) {
    pred::PredictedPath path;
    const pred::PredictStatus status = predictor.predict(final_estimate->to_ball_state(), path);
    (void)status;  // any status is fine; it must not throw or crash
  }
  return 0;
}
