// ceres-drag and ceres-drag-magnus: sliding-window nonlinear least squares of
// the state at the newest measurement time (trajectory_fitter.hpp does the fit).
//
// Per update:
//   1. reject non-finite measurements / R not SPD (kNotFinite), times not after
//      the last accepted one (kStale); a gap > gap_reset_s restarts (kReset);
//   2. gate: the innovation of the new position against the previous solution
//      propagated to its time, NIS = r^T S^-1 r with S = J P J^T + R (J the
//      position rows of the propagation Jacobian, LDLT solve), against gate_chi2
//      (kOutlier). A run of rejections that agree with each other restarts the
//      flight from them: the shared recovery mechanism (flight_recovery.hpp)
//      the registry wraps every estimator in;
//   3. fit the window (window_s for ceres-drag-magnus; drag_window_s, but at
//      least drag_window_min_samples, for ceres-drag; max_frames) warm-started from the previous
//      solution propagated to the new time (a polynomial guess the first time);
//   4. a fit that does not converge, is not finite or has no covariance leaves
//      everything as before (kNumericalFailure): the measurement is dropped;
//      except before the track's first solution, when there is nothing to
//      protect: the measurement stays (kInitializing) for the next, larger fit.
//
// Covariance: the fit's (J^T J)^-1 times max(1, chi2_red) of the window's own
// residuals (trajectory_fitter.hpp); ceres-drag then adds the bias a constant
// unmodelled acceleration of sigma unmodelled_accel_sigma leaves at the newest
// time of a window of span T (estimator_config.hpp):
//   P_pp += s^2 T^4/144 I,  P_pv += s^2 T^3/24 I,  P_vv += s^2 T^2/4 I.
// Prior: EstimatorConfig::prior, when set, replaces the k prior (and for
// ceres-drag-magnus the spin prior) inside the fit, in the velocity frame of the
// flight's first velocity, and conditioned on it (FitSettings::prior_velocity_t_s:
// the first sample since the last reset; trajectory_fitter.hpp); the first guess
// takes its k mean.

#include <Eigen/Cholesky>

#include <cstddef>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "estimator_factories.hpp"
#include "gated_estimator.hpp"
#include "trajectory_fitter.hpp"

namespace intercept::estimation {
namespace {

constexpr std::size_t kBufferReserve = 1024;

class WindowFitEstimator final : public detail::GatedEstimator {
 public:
  WindowFitEstimator(const EstimatorConfig& config, bool fit_spin)
      : common_(config.common),
        options_(config.window_fit),
        fitter_(config.common.model, fit_spin),
        fit_spin_(fit_spin),
        prior_(config.prior) {
    settings_.prior = prior_ ? &*prior_ : nullptr;
    if (!fit_spin_)
      model_accel_variance_ = options_.unmodelled_accel_sigma * options_.unmodelled_accel_sigma;
    settings_.k_prior_mean = options_.k_prior_mean;
    settings_.k_prior_sigma = options_.k_prior_sigma;
    settings_.spin_prior_sigma = options_.spin_prior_sigma;
    settings_.huber_scale_sigma = options_.huber_scale_sigma;
    settings_.max_iterations = options_.max_iterations;
    settings_.integration_dt_s = options_.integration_dt_s;
    settings_.compute_covariance = true;
    buffer_.reserve(kBufferReserve);
  }

  WindowFitEstimator(const WindowFitEstimator&) = delete;  // settings_.prior points into it
  WindowFitEstimator& operator=(const WindowFitEstimator&) = delete;

  UpdateResult update(const Measurement& measurement) override {
    UpdateResult result;
    result.gate = common_.gate_chi2;
    detail::WhitenedMeasurement m;
    if (!detail::whiten(measurement, m)) {
      result.status = UpdateStatus::kNotFinite;
      return result;
    }
    if (has_last_ && !(m.t_s > last_t_)) {
      result.status = UpdateStatus::kStale;
      return result;
    }
    bool restarted = false;
    if (has_last_ && m.t_s - last_t_ > common_.gap_reset_s) {
      reset();
      restarted = true;
    }

    detail::FlightState initial;
    bool have_initial = false;
    if (solution_) {
      detail::PropagationJacobian J;
      if (detail::propagate_with_jacobian(fitter_.model(), solution_->state, m.t_s,
                                          options_.integration_dt_s, fit_spin_, initial, &J)) {
        have_initial = true;
        const Eigen::Matrix3d S =
            J.topRows<3>() * solution_->covariance * J.topRows<3>().transpose() + measurement.R;
        const Eigen::Vector3d innovation = m.p_world - initial.p_world;
        const Eigen::LDLT<Eigen::Matrix3d> ldlt(0.5 * (S + S.transpose()));
        if (ldlt.info() == Eigen::Success && ldlt.isPositive()) {
          result.innovation_nis = innovation.dot(ldlt.solve(innovation));
        }
        if (!(result.innovation_nis <= common_.gate_chi2) && !gate_open()) {
          result.status = UpdateStatus::kOutlier;
          return result;
        }
      }
    }

    const std::size_t begin_before = begin_;
    if (buffer_.empty()) settings_.prior_velocity_t_s = m.t_s;  // the flight's first sample
    buffer_.push_back(m);
    const std::span<const detail::WhitenedMeasurement> window = current_window();
    if (static_cast<int>(window.size()) < options_.min_measurements) {
      accept(m.t_s);
      result.status = restarted ? UpdateStatus::kReset : UpdateStatus::kInitializing;
      return result;
    }
    if (!have_initial) {
      initial = detail::polynomial_guess(window, m.t_s,
                                         prior_ ? prior_->k_mean() : options_.k_prior_mean);
    }
    fitter_.solve(window, initial, settings_, candidate_);
    if (!candidate_.converged || candidate_.covariance.size() == 0) {
      if (!solution_) {
        // No estimate yet to protect: keep the measurement, so the next fit
        // has one more (a first fit on few samples may not converge).
        accept(m.t_s);
        result.status = restarted ? UpdateStatus::kReset : UpdateStatus::kInitializing;
        return result;
      }
      buffer_.pop_back();
      begin_ = begin_before;
      result.status = UpdateStatus::kNumericalFailure;
      return result;
    }
    add_model_error(window.back().t_s - window.front().t_s, candidate_.covariance);
    solution_ = candidate_;
    solution_start_s_ = window.front().t_s;
    accept(m.t_s);
    compact();
    result.status = restarted ? UpdateStatus::kReset : UpdateStatus::kAccepted;
    return result;
  }

  std::optional<Estimate> estimate() const override {
    if (!solution_) return std::nullopt;
    Estimate estimate;
    const detail::FlightState& s = solution_->state;
    estimate.t_s = s.t_s;
    estimate.p_world = s.p_world;
    estimate.v_world = s.v_world;
    estimate.covariance = solution_->covariance;
    estimate.drag_k = s.k;
    if (fit_spin_) estimate.spin_world = s.spin_world;
    estimate.track_start_s = solution_start_s_;
    return estimate;
  }

  void reset() override {
    buffer_.clear();
    begin_ = 0;
    solution_.reset();
    has_last_ = false;
    last_t_ = 0.0;
  }

  std::string name() const override { return fit_spin_ ? "ceres-drag-magnus" : "ceres-drag"; }
  bool uses_flight_prior() const override { return true; }

 private:
  void accept(double t) {
    has_last_ = true;
    last_t_ = t;
  }

  // The unmodelled-acceleration bias of the header over a window of span T.
  void add_model_error(double T, detail::StateCovariance& P) const {
    if (model_accel_variance_ <= 0.0) return;
    const double T2 = T * T;
    const double pp = model_accel_variance_ * T2 * T2 / 144.0;
    const double pv = model_accel_variance_ * T2 * T / 24.0;
    const double vv = model_accel_variance_ * T2 / 4.0;
    for (int i = 0; i < 3; ++i) {
      P(i, i) += pp;
      P(i, 3 + i) += pv;
      P(3 + i, i) += pv;
      P(3 + i, 3 + i) += vv;
    }
  }

  // Drops the measurements before the window now and then, so a sliding window
  // does not grow the buffer without bound.
  void compact() {
    if (begin_ > kBufferReserve / 2) {
      buffer_.erase(buffer_.begin(), buffer_.begin() + static_cast<std::ptrdiff_t>(begin_));
      begin_ = 0;
    }
  }

  // The measurements of the window ending at the newest one.
  std::span<const detail::WhitenedMeasurement> current_window() {
    const double t_new = buffer_.back().t_s;
    std::size_t first = begin_;
    const double window_s = fit_spin_ ? options_.window_s : options_.drag_window_s;
    const std::size_t least =
        fit_spin_ ? 1 : static_cast<std::size_t>(std::max(options_.drag_window_min_samples, 1));
    if (window_s > 0.0) {
      while (buffer_.size() - first > least && buffer_[first].t_s < t_new - window_s - 1e-9) {
        ++first;
      }
    }
    if (options_.max_frames > 0 &&
        buffer_.size() - first > static_cast<std::size_t>(options_.max_frames)) {
      first = buffer_.size() - static_cast<std::size_t>(options_.max_frames);
    }
    begin_ = first;
    return std::span<const detail::WhitenedMeasurement>(buffer_).subspan(begin_);
  }

  CommonOptions common_;
  WindowFitOptions options_;
  detail::TrajectoryFitter fitter_;
  detail::FitSettings settings_;
  bool fit_spin_;
  std::optional<FlightPrior> prior_;  // settings_.prior points here
  double model_accel_variance_ = 0.0;
  std::vector<detail::WhitenedMeasurement> buffer_;
  std::size_t begin_ = 0;
  std::optional<detail::FitSolution> solution_;
  detail::FitSolution candidate_;
  bool has_last_ = false;
  double last_t_ = 0.0;
  double solution_start_s_ = 0.0;  // the first measurement of the solution's window
};

}  // namespace

namespace detail {

std::unique_ptr<Estimator> make_ceres_drag(const EstimatorConfig& config) {
  return std::make_unique<WindowFitEstimator>(config, false);
}

std::unique_ptr<Estimator> make_ceres_drag_magnus(const EstimatorConfig& config) {
  return std::make_unique<WindowFitEstimator>(config, true);
}

}  // namespace detail
}  // namespace intercept::estimation
