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

// Upper 99.9% quantile of chi-square with `dof` degrees of freedom (Wilson-Hilferty).
double chi2_quantile_999(int dof) {
  constexpr double kZ = 3.090232306;
  const double k = dof;
  const double c = 2.0 / (9.0 * k);
  const double x = 1.0 - c + kZ * std::sqrt(c);
  return k * x * x * x;
}

// Normal equations of the arc fit, accumulated sample by sample (newest
// first), so every suffix of a sample run is tested in one pass. Unknowns
// scaled by `span` (u = tau / span): [p0, v0 span, b span^2].
class ArcFit {
 public:
  ArcFit(const Measurement& newest, double span, const Eigen::Vector3d& a_model,
         const RecoveryOptions& options)
      : newest_(newest),
        span_(span),
        a_model_(a_model),
        model_variance_(options.model_sigma_m * options.model_sigma_m) {
    const double bias_sigma_scaled = options.accel_bias_sigma * span * span;
    H_.bottomRightCorner<3, 3>().diagonal().setConstant(1.0 /
                                                        (bias_sigma_scaled * bias_sigma_scaled));
  }

  bool add(const Measurement& m) {
    const double tau = m.t_s - newest_.t_s;
    const double u = tau / span_;
    const Eigen::Vector3d y = m.p_world - newest_.p_world - 0.5 * tau * tau * a_model_;
    Eigen::Matrix3d S = 0.5 * (m.R + m.R.transpose());
    S.diagonal().array() += model_variance_;
    const Eigen::LLT<Eigen::Matrix3d> llt(S);
    if (llt.info() != Eigen::Success) return false;
    const Eigen::Matrix3d omega = llt.solve(Eigen::Matrix3d::Identity());
    const Eigen::Vector3d omega_y = omega * y;
    const double c[3] = {1.0, u, 0.5 * u * u};
    for (int a = 0; a < 3; ++a) {
      g_.segment<3>(3 * a) += c[a] * omega_y;
      for (int b = 0; b < 3; ++b) H_.block<3, 3>(3 * a, 3 * b) += c[a] * c[b] * omega;
    }
    yy_ += y.dot(omega_y);
    ++count_;
    return std::isfinite(yy_);
  }

  /// The minimum chi-square of the samples added so far (NaN if not solvable).
  double chi2() const {
    const Eigen::LDLT<Mat9> ldlt(H_);
    if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return kNaN;
    const Vec9 theta = ldlt.solve(g_);
    const double value = yy_ - theta.dot(g_);
    return std::isfinite(value) ? std::max(value, 0.0) : kNaN;
  }
  int count() const { return count_; }

 private:
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  const Measurement& newest_;
  double span_;
  Eigen::Vector3d a_model_;
  double model_variance_;
  Mat9 H_ = Mat9::Zero();
  Vec9 g_ = Vec9::Zero();
  double yy_ = 0.0;
  int count_ = 0;
};

// Suffix chi-squares of `samples`: out[m] = chi2 of samples[m:] for m < n - 2
// (suffixes of at least 3 samples); false if a sample cannot be whitened.
bool suffix_chi2(std::span<const Measurement> samples, const prediction::FlightModel& model,
                 const RecoveryOptions& options, std::span<double> out) {
  const std::size_t n = samples.size();
  const Measurement& newest = samples[n - 1];
  const double span = newest.t_s - samples[0].t_s;
  if (!(span > 0.0) || !std::isfinite(span)) return false;
  const Eigen::Vector3d v_mean = (newest.p_world - samples[0].p_world) / span;
  ArcFit fit(newest, span, model.acceleration(v_mean), options);
  for (std::size_t i = n; i-- > 0;) {
    if (!fit.add(samples[i])) return false;
    if (n - i >= 3) out[i] = fit.chi2();
  }
  return true;
}

}  // namespace

bool is_one_free_flight(std::span<const Measurement> samples, const prediction::FlightModel& model,
                        const RecoveryOptions& options) {
  const std::size_t n = samples.size();
  if (n < 3) return true;
  std::array<double, RecoveringEstimator::kCapacity> chi2{};
  if (n > chi2.size() || !suffix_chi2(samples, model, options, chi2)) return false;
  return chi2[0] <= chi2_quantile_999(3 * static_cast<int>(n) - 6);
}

namespace {

using Mat12 = Eigen::Matrix<double, 12, 12>;
using Vec12 = Eigen::Matrix<double, 12, 1>;

// Upper 99.99% quantile of chi-square with 3 degrees of freedom.
constexpr double kChi2Step9999 = 21.108;

// One sample of the arc fit, whitened once for all candidate change points.
struct ArcSample {
  double u = 0.0;  // tau / span
  Eigen::Matrix3d omega = Eigen::Matrix3d::Zero();
  Eigen::Vector3d omega_y = Eigen::Vector3d::Zero();
  double yy = 0.0;
};

// chi2 of the arc fit plus a change at u_c that acts on the samples before it
// (index < m): an acceleration step (c (u - u_c)^2 / 2) or a velocity step
// (d (u - u_c)); continuity of position (and, for the acceleration step, of
// velocity) at u_c is built into the basis.
double chi2_with_step(std::span<const ArcSample> samples, std::size_t m, bool acceleration_step,
                      double bias_information) {
  const double u_c = samples[m].u;
  Mat12 H = Mat12::Zero();
  Vec12 g = Vec12::Zero();
  double yy = 0.0;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const ArcSample& s = samples[i];
    const double du = s.u - u_c;
    const double step = i < m ? (acceleration_step ? 0.5 * du * du : du) : 0.0;
    const double c[4] = {1.0, s.u, 0.5 * s.u * s.u, step};
    for (int a = 0; a < 4; ++a) {
      if (c[a] == 0.0) continue;
      g.segment<3>(3 * a) += c[a] * s.omega_y;
      for (int b = 0; b < 4; ++b) {
        if (c[b] != 0.0) H.block<3, 3>(3 * a, 3 * b) += c[a] * c[b] * s.omega;
      }
    }
    yy += s.yy;
  }
  H.block<3, 3>(6, 6).diagonal().array() += bias_information;
  const Eigen::LDLT<Mat12> ldlt(H);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive())
    return std::numeric_limits<double>::quiet_NaN();
  return yy - ldlt.solve(g).dot(g);
}

}  // namespace

std::size_t samples_to_shed(std::span<const Measurement> samples,
                            const prediction::FlightModel& model, const RecoveryOptions& options) {
  const std::size_t n = samples.size();
  std::array<double, RecoveringEstimator::kCapacity> chi2{};
  if (n < 4 || n > chi2.size()) return 0;
  if (!suffix_chi2(samples, model, options, chi2)) return n - 2;
  const auto passes = [&](std::size_t m) {
    return chi2[m] <= chi2_quantile_999(3 * static_cast<int>(n - m) - 6);
  };
  if (!passes(0)) {
    // Not one flight: keep the longest suffix that is (at least the newest 2).
    for (std::size_t m = 1; m + 3 <= n; ++m) {
      if (passes(m)) return m;
    }
    return n - 2;
  }
  // One flight as a whole; do its oldest samples belong to it? Likelihood
  // ratio of a change (a step in acceleration: a release; in velocity: an
  // impact) just before sample m against none, 3 dof, per m.
  const Measurement& newest = samples[n - 1];
  const double span = newest.t_s - samples[0].t_s;
  const Eigen::Vector3d a_model =
      model.acceleration(Eigen::Vector3d((newest.p_world - samples[0].p_world) / span));
  std::array<ArcSample, RecoveringEstimator::kCapacity> whitened;
  const double model_variance = options.model_sigma_m * options.model_sigma_m;
  for (std::size_t i = 0; i < n; ++i) {
    const Measurement& m = samples[i];
    const double tau = m.t_s - newest.t_s;
    const Eigen::Vector3d y = m.p_world - newest.p_world - 0.5 * tau * tau * a_model;
    Eigen::Matrix3d S = 0.5 * (m.R + m.R.transpose());
    S.diagonal().array() += model_variance;
    const Eigen::LLT<Eigen::Matrix3d> llt(S);
    ArcSample& w = whitened[i];
    w.u = tau / span;
    w.omega = llt.solve(Eigen::Matrix3d::Identity());
    w.omega_y = w.omega * y;
    w.yy = y.dot(w.omega_y);
  }
  const std::span<const ArcSample> arc(whitened.data(), n);
  const double bias_sigma_scaled = options.accel_bias_sigma * span * span;
  const double bias_information = 1.0 / (bias_sigma_scaled * bias_sigma_scaled);
  std::size_t shed = 0;
  double best = kChi2Step9999;
  const std::size_t max_shed = std::min(static_cast<std::size_t>(options.max_shed_samples), n - 4);
  for (std::size_t m = 1; m <= max_shed; ++m) {
    for (const bool acceleration_step : {true, false}) {
      const double drop = chi2[0] - chi2_with_step(arc, m, acceleration_step, bias_information);
      if (drop > best) {
        best = drop;
        shed = m;
      }
    }
  }
  return shed;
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
    : inner_(std::move(inner)), options_(config.common.recovery), model_(config.common.model) {}

void RecoveringEstimator::reset() {
  inner_->reset();
  flight_.clear();
  rejected_.clear();
  flight_count_ = 0;
}

void RecoveringEstimator::start_flight(const Measurement& m) {
  flight_.clear();
  rejected_.clear();
  flight_.push(m);
  flight_count_ = 1;
  flight_start_s_ = m.t_s;
}

UpdateResult RecoveringEstimator::restart_from(std::span<const Measurement> run) {
  // `run` may alias scratch_; replay from a copy that nothing below overwrites.
  if (run.data() != replay_.data()) std::copy(run.begin(), run.end(), replay_.begin());
  const std::span<const Measurement> samples(replay_.data(), run.size());
  inner_->reset();
  flight_.clear();
  rejected_.clear();
  flight_count_ = 0;
  UpdateResult result;
  for (const Measurement& m : samples) {
    result = inner_->update(m);
    if (accepted(result.status)) {
      if (flight_count_ == 0) flight_start_s_ = m.t_s;
      flight_.push(m);
      ++flight_count_;
    }
  }
  if (!accepted(result.status)) {
    // The restarted estimator refused the newest sample itself (absurd R, a
    // solve that failed): keep only that sample as the first of the flight, so
    // the estimate is never older than the sample a kReset accepted.
    inner_->reset();
    flight_.clear();
    flight_count_ = 0;
    result = inner_->update(samples.back());
    if (!accepted(result.status)) return result;
    flight_.push(samples.back());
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
          return restart_from(std::span<const Measurement>(replay_.data(), run.size()));
        }
        if (accepted(result.status)) {
          flight_.push(replay_[i]);
          ++flight_count_;
        }
      }
      rejected_.clear();
      return result;
    }
  }
  return restart_from(run);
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
  flight_.push(measurement);
  ++flight_count_;
  // Rule 1 for estimators without a gate: the arc test plays the gate.
  if (std::isnan(result.gate) && flight_.size() >= 3) {
    const auto recent =
        flight_.newest(static_cast<std::size_t>(options_.monitor_samples), scratch_);
    if (!is_one_free_flight(recent, model_, options_)) {
      rejected_.push(measurement);
      if (rejected_.size() >= confirm) {
        const auto run = rejected_.newest(confirm, scratch_);
        if (is_one_free_flight(run, model_, options_)) return restart_from(run);
      }
      return result;
    }
  }
  rejected_.clear();
  // Rule 2: a young flight sheds the samples that do not belong to it.
  const bool young = flight_count_ <= static_cast<std::size_t>(options_.young_samples) &&
                     measurement.t_s - flight_start_s_ <= options_.young_span_s;
  if (young && flight_count_ >= 4) {
    const auto all = flight_.newest(flight_count_, scratch_);
    std::size_t shed = samples_to_shed(all, model_, options_);
    // The start window: the flight's first start_window samples must be one
    // free flight by themselves (the offline segmentation's start rule).
    const auto window = static_cast<std::size_t>(options_.start_window);
    while (all.size() - shed >= window &&
           !is_one_free_flight(all.subspan(shed, window), model_, options_)) {
      ++shed;
    }
    if (shed > 0) return restart_from(all.subspan(std::min(shed, all.size() - 2)));
  }
  return result;
}

}  // namespace intercept::estimation::detail
