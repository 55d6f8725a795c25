#include "flight_recovery.hpp"

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace intercept::estimation::detail {
namespace {

using Mat9 = Eigen::Matrix<double, 9, 9>;
using Vec9 = Eigen::Matrix<double, 9, 1>;
using Mat93 = Eigen::Matrix<double, 9, 3>;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Upper 99.9% quantile of chi-square with `dof` degrees of freedom (Wilson-Hilferty).
double chi2_quantile_999(int dof) {
  constexpr double kZ = 3.090232306;
  const double k = dof;
  const double c = 2.0 / (9.0 * k);
  const double x = 1.0 - c + kZ * std::sqrt(c);
  return k * x * x * x;
}

// Upper 99.99% quantile of chi-square with 3 degrees of freedom.
constexpr double kChi2Step9999 = 21.108;

}  // namespace

bool whiten(const Measurement& m, double model_variance, Eigen::Matrix3d& omega) {
  Eigen::Matrix3d S = 0.5 * (m.R + m.R.transpose());
  S.diagonal().array() += model_variance;
  const Eigen::LLT<Eigen::Matrix3d> llt(S);
  if (llt.info() != Eigen::Success) return false;
  omega = llt.solve(Eigen::Matrix3d::Identity());
  return omega.allFinite();
}

void ArcMoments::add(const Measurement& m, const Eigen::Matrix3d& omega, const ArcFrame& frame) {
  const double u = (m.t_s - frame.t0_s) / frame.unit_s;
  const Eigen::Vector3d z = m.p_world - frame.p0_world;
  const Eigen::Vector3d omega_z = omega * z;
  double power = 1.0;
  for (int k = 0; k < 5; ++k) {
    M[k] += power * omega;
    if (k < 3) N[k] += power * omega_z;
    power *= u;
  }
  Q += z.dot(omega_z);
  ++count;
}

ArcMoments::ArcMoments() {
  for (Eigen::Matrix3d& m : M) m.setZero();
  for (Eigen::Vector3d& n : N) n.setZero();
}

ArcMoments ArcMoments::minus(const ArcMoments& earlier) const {
  ArcMoments out;
  for (int k = 0; k < 5; ++k) out.M[k] = M[k] - earlier.M[k];
  for (int k = 0; k < 3; ++k) out.N[k] = N[k] - earlier.N[k];
  out.Q = Q - earlier.Q;
  out.count = count - earlier.count;
  return out;
}

namespace {

// Normal equations of the arc fit over the samples whose moments are given, in
// the frame's units: unknowns [p0, v0 T, b T^2] (basis 1, u, u^2/2), the
// model's acceleration a enters as a T^2 (a_unit).
struct ArcSystem {
  Mat9 H;
  Vec9 g;
  double yy = 0.0;
};

void normal_equations(const ArcMoments& s, const Eigen::Vector3d& a_unit, ArcSystem& out) {
  out.H.block<3, 3>(0, 0) = s.M[0];
  out.H.block<3, 3>(0, 3) = s.M[1];
  out.H.block<3, 3>(0, 6) = 0.5 * s.M[2];
  out.H.block<3, 3>(3, 3) = s.M[2];
  out.H.block<3, 3>(3, 6) = 0.5 * s.M[3];
  out.H.block<3, 3>(6, 6) = 0.25 * s.M[4];
  out.H.block<3, 3>(3, 0) = s.M[1];
  out.H.block<3, 3>(6, 0) = 0.5 * s.M[2];
  out.H.block<3, 3>(6, 3) = 0.5 * s.M[3];
  out.g.segment<3>(0) = s.N[0] - 0.5 * (s.M[2] * a_unit);
  out.g.segment<3>(3) = s.N[1] - 0.5 * (s.M[3] * a_unit);
  out.g.segment<3>(6) = 0.5 * s.N[2] - 0.25 * (s.M[4] * a_unit);
  out.yy = s.Q - a_unit.dot(s.N[2]) + 0.25 * a_unit.dot(s.M[4] * a_unit);
}

// The minimum chi-square of an arc system with the bias prior added,
//   chi2 = yy - g' H^-1 g = yy - |L^-1 g|^2,   H = L L';
// the factor and L^-1 g are left for the change-point test.
double arc_chi2(ArcSystem& system, double bias_information, Eigen::LLT<Mat9>& llt, Vec9& w_g) {
  system.H.block<3, 3>(6, 6).diagonal().array() += bias_information;
  llt.compute(system.H);
  if (llt.info() != Eigen::Success) return kNaN;
  w_g = llt.matrixL().solve(system.g);
  const double value = system.yy - w_g.squaredNorm();
  return std::isfinite(value) ? std::max(value, 0.0) : kNaN;
}

double bias_information(const RecoveryOptions& options, double unit_s) {
  const double sigma = options.accel_bias_sigma * unit_s * unit_s;
  return 1.0 / (sigma * sigma);
}

}  // namespace

bool passes_arc_test(const ArcMoments& moments, const ArcFrame& frame,
                     const Eigen::Vector3d& a_model, const RecoveryOptions& options) {
  if (moments.count < 3) return true;
  ArcSystem system;
  normal_equations(moments, a_model * (frame.unit_s * frame.unit_s), system);
  Eigen::LLT<Mat9> llt;
  Vec9 w_g;
  const double chi2 = arc_chi2(system, bias_information(options, frame.unit_s), llt, w_g);
  return chi2 <= chi2_quantile_999(3 * moments.count - 6);
}

bool is_one_free_flight(std::span<const Measurement> samples, const prediction::FlightModel& model,
                        const RecoveryOptions& options) {
  const std::size_t n = samples.size();
  if (n < 3) return true;
  const double span = samples.back().t_s - samples.front().t_s;
  if (!(span > 0.0) || !std::isfinite(span)) return false;
  const ArcFrame frame{samples.front().t_s, samples.front().p_world, span};
  const double model_variance = options.model_sigma_m * options.model_sigma_m;
  ArcMoments moments;
  Eigen::Matrix3d omega;
  for (const Measurement& m : samples) {
    if (!whiten(m, model_variance, omega)) return false;
    moments.add(m, omega, frame);
  }
  const Eigen::Vector3d v_mean = (samples.back().p_world - samples.front().p_world) / span;
  return passes_arc_test(moments, frame, model.acceleration(v_mean), options);
}

void YoungFlight::clear(double unit_s) {
  size_ = 0;
  valid_ = true;
  start_passed_ = false;
  frame_.unit_s = unit_s;
}

void YoungFlight::push(const Measurement& m, double model_variance) {
  if (size_ == kCapacity) return;
  if (size_ == 0) {
    frame_.t0_s = m.t_s;
    frame_.p0_world = m.p_world;
  }
  Eigen::Matrix3d omega;
  if (!whiten(m, model_variance, omega)) {
    valid_ = false;
    omega.setZero();
  }
  prefix_[size_ + 1] = prefix_[size_];
  prefix_[size_ + 1].add(m, omega, frame_);
  t_s_[size_] = m.t_s;
  p_world_[size_] = m.p_world;
  ++size_;
}

bool YoungFlight::passes_start(std::size_t window, const prediction::FlightModel& model,
                               const RecoveryOptions& options) {
  if (!start_passed_ && size_ >= window) start_passed_ = passes(0, window, model, options);
  return start_passed_;
}

bool YoungFlight::passes(std::size_t first, std::size_t end, const prediction::FlightModel& model,
                         const RecoveryOptions& options) const {
  if (end - first < 3) return true;
  if (!valid_) return false;
  const double span = t_s_[end - 1] - t_s_[first];
  if (!(span > 0.0)) return false;
  const Eigen::Vector3d v_mean = (p_world_[end - 1] - p_world_[first]) / span;
  return passes_arc_test(moments(first, end), frame_, model.acceleration(v_mean), options);
}

std::size_t samples_to_shed(const YoungFlight& flight, const prediction::FlightModel& model,
                            const RecoveryOptions& options, bool test_change_points) {
  const std::size_t n = flight.size();
  if (n < 4) return 0;
  if (!flight.valid()) return n - 2;
  const ArcFrame& frame = flight.frame();
  const double span = flight.t_s(n - 1) - flight.t_s(0);
  if (!(span > 0.0)) return n - 2;
  const Eigen::Vector3d a_model =
      model.acceleration(Eigen::Vector3d((flight.p_world(n - 1) - flight.p_world(0)) / span));
  const double unit2 = frame.unit_s * frame.unit_s;
  const Eigen::Vector3d a_unit = a_model * unit2;
  const double bias_info = bias_information(options, frame.unit_s);
  const auto passes = [&](std::size_t first) {
    ArcSystem system;
    normal_equations(flight.moments(first, n), a_unit, system);
    Eigen::LLT<Mat9> llt;
    Vec9 w_g;
    return arc_chi2(system, bias_info, llt, w_g) <=
           chi2_quantile_999(3 * static_cast<int>(n - first) - 6);
  };
  ArcSystem whole;
  normal_equations(flight.moments(0, n), a_unit, whole);
  Eigen::LLT<Mat9> llt;
  Vec9 w_g;  // L^-1 g
  const double chi2_whole = arc_chi2(whole, bias_info, llt, w_g);
  if (!(chi2_whole <= chi2_quantile_999(3 * static_cast<int>(n) - 6))) {
    // Not one flight: keep the longest suffix that is (at least the newest 2).
    for (std::size_t m = 1; m + 3 <= n; ++m) {
      if (passes(m)) return m;
    }
    return n - 2;
  }
  if (!test_change_points) return 0;
  // One flight as a whole; do its oldest samples belong to it? Likelihood
  // ratio of a change (a step in acceleration: a release; in velocity: an
  // impact) acting on the samples before sample m, against none, 3 dof, per m.
  // The step's column is a combination alpha of the arc's basis on those
  // samples, so its blocks come from their moments; the drop in chi-square is
  // r' S^-1 r with the Schur complement of the arc's normal equations,
  //   W = L^-1 H_arc,step,  S = H_step - W' W,  r = g_step - W' L^-1 g.
  const Mat9 L_inverse = llt.matrixL().solve(Mat9::Identity());
  std::size_t shed = 0;
  double best = kChi2Step9999;
  const std::size_t max_shed = std::min(static_cast<std::size_t>(options.max_shed_samples), n - 4);
  ArcSystem before;
  for (std::size_t m = 1; m <= max_shed; ++m) {
    normal_equations(flight.moments(0, m), a_unit, before);
    const double u_c = (flight.t_s(m) - frame.t0_s) / frame.unit_s;
    for (const bool acceleration_step : {true, false}) {
      // c_step(u) = sum_b alpha_b c_b(u), basis c = (1, u, u^2 / 2).
      const Eigen::Vector3d alpha = acceleration_step ? Eigen::Vector3d(0.5 * u_c * u_c, -u_c, 1.0)
                                                      : Eigen::Vector3d(-u_c, 1.0, 0.0);
      Mat93 H_theta_step = Mat93::Zero();
      Eigen::Vector3d g_step = Eigen::Vector3d::Zero();
      for (int b = 0; b < 3; ++b) {
        if (alpha[b] == 0.0) continue;
        H_theta_step += alpha[b] * before.H.middleCols<3>(3 * b);
        g_step += alpha[b] * before.g.segment<3>(3 * b);
      }
      Eigen::Matrix3d H_step = Eigen::Matrix3d::Zero();
      for (int a = 0; a < 3; ++a) H_step += alpha[a] * H_theta_step.middleRows<3>(3 * a);
      const Mat93 W = L_inverse.lazyProduct(H_theta_step);  // L_inverse is lower triangular
      const Eigen::Matrix3d S = H_step - W.transpose().lazyProduct(W);
      const Eigen::Vector3d r = g_step - W.transpose() * w_g;
      const Eigen::LLT<Eigen::Matrix3d> s_llt(0.5 * (S + S.transpose()));
      if (s_llt.info() != Eigen::Success) continue;
      const double drop = r.dot(s_llt.solve(r));
      if (drop > best) {
        best = drop;
        shed = m;
      }
    }
  }
  return shed;
}

std::size_t samples_within_guard(const YoungFlight& flight, double guard_accel) {
  const std::size_t n = flight.size();
  if (n < 4 || !flight.valid() || !(guard_accel > 0.0)) return 0;
  // sigma: RMS over the axes of the first sample's noise Sigma (omega = Sigma^-1).
  const double variance = flight.moments(0, 1).M[0].inverse().trace() / 3.0;
  if (!(variance > 0.0) || !std::isfinite(variance)) return 0;
  const double tau_s = std::sqrt(4.0 * std::sqrt(variance) / guard_accel);
  std::size_t guarded = 1;
  while (guarded + 3 < n && flight.t_s(guarded) < flight.t_s(0) + tau_s) ++guarded;
  return guarded;
}

void RecoveringEstimator::Ring::push(const Measurement& m) {
  slots_[head_] = m;
  head_ = (head_ + 1) % kCapacity;
  size_ = std::min(size_ + 1, kCapacity);
}

std::span<const Measurement> RecoveringEstimator::Ring::newest(
    std::size_t count, std::array<Measurement, kCapacity>& out) const {
  count = std::min(count, size_);
  for (std::size_t i = 0; i < count; ++i) {
    out[i] = slots_[(head_ + kCapacity - count + i) % kCapacity];
  }
  return std::span<const Measurement>(out.data(), count);
}

RecoveringEstimator::RecoveringEstimator(std::unique_ptr<Estimator> inner,
                                         const EstimatorConfig& config)
    : inner_(std::move(inner)), options_(config.common.recovery), model_(config.common.model) {
  clear_flight();
}

void RecoveringEstimator::push_flight(const Measurement& m) {
  flight_.push(m);
  young_.push(m, options_.model_sigma_m * options_.model_sigma_m);
}

void RecoveringEstimator::clear_flight() {
  flight_.clear();
  young_.clear(options_.young_span_s > 0.0 ? options_.young_span_s : 0.1);
}

void RecoveringEstimator::reset() {
  inner_->reset();
  clear_flight();
  rejected_.clear();
  flight_count_ = 0;
  guard_armed_ = false;
}

void RecoveringEstimator::start_flight(const Measurement& m) {
  guard_armed_ = false;
  clear_flight();
  rejected_.clear();
  push_flight(m);
  flight_count_ = 1;
  flight_start_s_ = m.t_s;
}

UpdateResult RecoveringEstimator::restart_from(std::span<const Measurement> run, bool arm_guard) {
  // `run` may alias scratch_; replay from a copy that nothing below overwrites.
  if (run.data() != replay_.data()) std::copy(run.begin(), run.end(), replay_.begin());
  const std::span<const Measurement> samples(replay_.data(), run.size());
  inner_->reset();
  clear_flight();
  rejected_.clear();
  flight_count_ = 0;
  guard_armed_ = arm_guard && options_.guard_accel > 0.0;
  UpdateResult result;
  for (const Measurement& m : samples) {
    result = inner_->update(m);
    if (accepted(result.status)) {
      if (flight_count_ == 0) flight_start_s_ = m.t_s;
      push_flight(m);
      ++flight_count_;
    }
  }
  if (!accepted(result.status)) {
    // The restarted estimator refused the newest sample itself (absurd R, a
    // solve that failed): keep only that sample as the first of the flight, so
    // the estimate is never older than the sample a kReset accepted.
    inner_->reset();
    clear_flight();
    flight_count_ = 0;
    result = inner_->update(samples.back());
    if (!accepted(result.status)) return result;
    push_flight(samples.back());
    flight_count_ = 1;
    flight_start_s_ = samples.back().t_s;
  }
  result.status = UpdateStatus::kReset;
  return result;
}

UpdateResult RecoveringEstimator::restart_on_run(std::span<const Measurement> run) {
  // The flight's latest accepted samples within young_span_s before the run.
  const double t_from = run.front().t_s - options_.young_span_s;
  const std::size_t room = kCapacity - run.size();
  const auto flight = flight_.newest(std::min(flight_.size(), room), combined_);
  std::size_t first = 0;
  while (first < flight.size() && flight[first].t_s < t_from) ++first;
  const std::size_t kept = flight.size() - first;
  if (kept >= 3) {
    std::copy(flight.begin() + static_cast<std::ptrdiff_t>(first), flight.end(), combined_.begin());
    std::copy(run.begin(), run.end(), combined_.begin() + static_cast<std::ptrdiff_t>(kept));
    const std::span<const Measurement> combined(combined_.data(), kept + run.size());
    // One arc with the flight's latest samples: the estimator was overconfident,
    // not facing a new flight; let the run through its gate.
    if (is_one_free_flight(combined, model_, options_)) {
      UpdateResult result;
      std::copy(run.begin(), run.end(), replay_.begin());
      for (std::size_t i = 0; i < run.size(); ++i) {
        result = inner_->update_without_gate(replay_[i]);
        // A run the estimator cannot absorb (its solve fails, state kept):
        // start the flight from the run instead.
        if (result.status == UpdateStatus::kNumericalFailure) {
          return restart_from(std::span<const Measurement>(replay_.data(), run.size()),
                              /*arm_guard=*/true);
        }
        if (accepted(result.status)) {
          push_flight(replay_[i]);
          ++flight_count_;
        }
      }
      rejected_.clear();
      return result;
    }
  }
  return restart_from(run, /*arm_guard=*/true);
}

UpdateResult RecoveringEstimator::update(const Measurement& measurement) {
  UpdateResult result = inner_->update(measurement);
  if (!options_.enabled) return result;
  const auto confirm = static_cast<std::size_t>(options_.confirm_samples);
  switch (result.status) {
    case UpdateStatus::kStale:
    case UpdateStatus::kNotFinite:
    case UpdateStatus::kNumericalFailure:  // neither agreement nor disagreement
      return result;
    case UpdateStatus::kReset:
      start_flight(measurement);
      return result;
    case UpdateStatus::kOutlier: {
      // A run is in time order: a sample not after the run's newest (the same frame
      // twice, or an earlier one) does not extend it. Replayed, it would be stale, and
      // the update would report kStale for an estimate the earlier replays had changed.
      if (rejected_.size() > 0 && !(measurement.t_s > rejected_.newest().t_s)) return result;
      rejected_.push(measurement);
      if (rejected_.size() >= confirm) {
        const auto run = rejected_.newest(confirm, scratch_);
        if (is_one_free_flight(run, model_, options_)) return restart_on_run(run);
      }
      return result;
    }
    case UpdateStatus::kAccepted:
    case UpdateStatus::kInitializing:
      break;
  }
  if (flight_count_ == 0) {
    start_flight(measurement);
    return result;
  }
  push_flight(measurement);
  ++flight_count_;
  // Rule 1 for estimators without a gate: the arc test plays the gate.
  if (std::isnan(result.gate) && flight_.size() >= 3) {
    const auto recent =
        flight_.newest(static_cast<std::size_t>(options_.monitor_samples), scratch_);
    if (!is_one_free_flight(recent, model_, options_)) {
      rejected_.push(measurement);
      if (rejected_.size() >= confirm) {
        const auto run = rejected_.newest(confirm, scratch_);
        if (is_one_free_flight(run, model_, options_)) return restart_from(run, /*arm_guard=*/true);
      }
      return result;
    }
  }
  rejected_.clear();
  // Rule 2: a young flight sheds the samples that do not belong to it.
  const bool young = flight_count_ <= static_cast<std::size_t>(options_.young_samples) &&
                     measurement.t_s - flight_start_s_ <= options_.young_span_s;
  if (young && flight_count_ >= 4 && young_.size() == flight_count_) {
    const bool change_points = flight_count_ <= kChangePointEverySampleUpTo ||
                               flight_count_ % kChangePointPeriodAfter == 0;
    std::size_t shed = samples_to_shed(young_, model_, options_, change_points);
    // The start window: the flight's first start_window samples must be one
    // free flight by themselves (the offline segmentation's start rule).
    const auto window = static_cast<std::size_t>(options_.start_window);
    while (flight_count_ - shed >= window &&
           !(shed == 0 ? young_.passes_start(window, model_, options_)
                       : young_.passes(shed, shed + window, model_, options_))) {
      ++shed;
    }
    // Rule 3, when rule 2 sheds nothing: the start guard of a flight the
    // recovery started; its own restart does not arm it again.
    const bool guard = shed == 0 && guard_armed_ &&
                       flight_count_ >= static_cast<std::size_t>(options_.guard_after_samples);
    if (guard) {
      guard_armed_ = false;
      shed = samples_within_guard(young_, options_.guard_accel);
    }
    if (shed > 0) {
      const auto all = flight_.newest(flight_count_, scratch_);
      return restart_from(all.subspan(std::min(shed, all.size() - 2)), /*arm_guard=*/!guard);
    }
  }
  return result;
}

}  // namespace intercept::estimation::detail
