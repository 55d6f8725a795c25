// ekf-ballistic, ekf-drag, ekf-drag-k, ekf-drag-magnus: (extended) Kalman
// filters of the ball state from position measurements, world frame ENU, SI units.
//
// State and covariance layout (the predictor's): x = [p (3), v (3)]; for
// ekf-drag-k [p, v, k] with the drag parameter k [1/m]; for ekf-drag-magnus
// [p, v, k, w] with the spin w [rad/s] (world frame, constant in flight).
//
// Process model: the FlightModel (CommonOptions::model) integrated over the
// measurement interval dt with equal rk4 sub-steps no longer than
// KalmanOptions::max_substep_s:
//   ekf-ballistic  a = g (the model's gravity, no drag). Linear: F and the
//                  mean are written in closed form (rk4 is exact for it).
//   ekf-drag       a = g - k(|v|)|v| v with the model's drag (Morrison Cd by default).
//   ekf-drag-k     a = g - k |v| v with k from the state; k is a random walk.
//   ekf-drag-magnus a = g - k |v| v + c_M w x v (FlightModel's Magnus term,
//                  c_M = magnus_coefficient), k and w random walks. The spin
//                  component along v does not act on the ball: only its prior
//                  (spin_sigma) bounds it.
// The Jacobian F of the discrete step is obtained by automatic
// differentiation (ceres::Jet seeded on v, and k, w) of that very rk4 step.
// Process noise: continuous white acceleration of PSD q per axis
// (accel_noise_psd) with its exact discrete covariance on [p, v],
//   Q = q [dt^3/3 I, dt^2/2 I; dt^2/2 I, dt I],
// plus k_noise_psd * dt on k and spin_noise_psd * dt on each spin component.
//
// Initialisation (two-point): the first measurement of a track only stores it
// (kInitializing); the second sets p and v by difference with the covariance
// of recursive_estimator_support.hpp (exact from R1, R2, raised to
// initial_velocity_sigma per velocity axis); k starts at k_initial with
// variance k_sigma^2, w at zero with variance spin_sigma^2 per axis. No gate
// on the second point (nothing to gate against).
// Learned prior (EstimatorConfig::prior, flight_prior.hpp), read only at that
// start, first conditioned on the two-point velocity v when it has a
// conditional part (condition_on_velocity, background N(k_initial, k_sigma^2),
// spin N(0, spin_sigma^2 I)); then ekf-drag-k takes its k marginal, k ~
// N(mean_k, Sigma_kk), in place of k_initial / k_sigma. ekf-drag-magnus takes
// the same k marginal and, from a
// "drag-magnus" prior, the spin converted to the world frame at the two-point
// start's velocity v: spin_prior_in_world(prior, v) gives w's mean V m_s and
// covariance V S_ss V^T and the k-w cross-covariance S_ks V^T, which fill the
// [k, w] block of P (a "drag" prior: k only, w as without a prior). Without a
// prior both start exactly as described above.
// ekf-drag-k keeps k >= 0 by projecting the updated mean (covariance kept).
//
// Update (H = [I 0]): S = H P H^T + R factorised by LLT (never inverted);
// NIS = nu^T S^-1 nu gated against CommonOptions::gate_chi2 (kOutlier leaves
// the state untouched); K^T = S^-1 H P; Joseph form
//   P+ = (I - K H) P (I - K H)^T + K R K^T (products formed with H's
// structure: O(n^2) instead of O(n^3)), then symmetrised.
// S not positive definite, a non-finite result or a P+ that rounding left not
// positive definite (detail::is_positive_definite): kNumericalFailure, state kept.

#include <ceres/jet.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include <algorithm>
#include <memory>
#include <optional>

#include "estimator_factories.hpp"
#include "gated_estimator.hpp"
#include "intercept/estimation/flight_prior.hpp"
#include "recursive_estimator_support.hpp"

namespace intercept::estimation {
namespace {

template <typename T>
using Vector3 = Eigen::Matrix<T, 3, 1>;

// ---------------------------------------------------------------------------
// Process models. Each provides kDim, kName, acceleration(x) (for the
// two-point start), predict(x, dt, x_next, F), the extra prior (k) and the
// drag field of the estimate.

struct BallisticProcess {
  static constexpr int kDim = 6;
  static constexpr const char* kName = "ekf-ballistic";
  static constexpr bool kUsesPrior = false;
  using State = Eigen::Matrix<double, kDim, 1>;
  using Jacobian = Eigen::Matrix<double, kDim, kDim>;

  explicit BallisticProcess(const EstimatorConfig& config)
      : gravity_(0.0, 0.0, -config.common.model.air.gravity_m_s2),
        q_(config.kalman.accel_noise_psd) {}

  Eigen::Vector3d acceleration(const State& /*x*/) const { return gravity_; }

  // Exact: p += v dt + g dt^2 / 2, v += g dt; F = [I, dt I; 0, I].
  bool predict(const State& x, double dt, State& x_next, Jacobian& F) const {
    x_next.head<3>() = x.head<3>() + dt * x.tail<3>() + 0.5 * dt * dt * gravity_;
    x_next.tail<3>() = x.tail<3>() + dt * gravity_;
    F.setIdentity();
    F.topRightCorner<3, 3>().diagonal().setConstant(dt);
    return true;
  }
  void add_process_noise(Jacobian& P, double dt) const {
    detail::add_white_acceleration_noise(P, q_, dt);
  }
  void start_extra(State& /*x*/, Jacobian& /*P*/) const {}
  void constrain(State& /*x*/) const {}
  void fill_estimate(const State& /*x*/, Estimate& /*estimate*/) const {}

  Eigen::Vector3d gravity_;
  double q_;
};

struct DragProcess {
  static constexpr int kDim = 6;
  static constexpr const char* kName = "ekf-drag";
  static constexpr bool kUsesPrior = false;
  using State = Eigen::Matrix<double, kDim, 1>;
  using Jacobian = Eigen::Matrix<double, kDim, kDim>;
  // Seeded on v (p does not enter the dynamics); the unused 4th slot makes the
  // derivative part two SIMD packets, which Eigen vectorises and inlines.
  using Jet = ceres::Jet<double, 4>;

  explicit DragProcess(const EstimatorConfig& config)
      : model_(config.common.model),
        max_substep_s_(config.kalman.max_substep_s),
        q_(config.kalman.accel_noise_psd) {}

  Eigen::Vector3d acceleration(const State& x) const {
    return model_.acceleration(Eigen::Vector3d(x.tail<3>()));
  }

  bool predict(const State& x, double dt, State& x_next, Jacobian& F) const {
    Vector3<Jet> p;
    Vector3<Jet> v;
    for (int i = 0; i < 3; ++i) {
      p(i) = Jet(x(i));
      v(i) = Jet(x(i + 3), i);
    }
    detail::integrate_flight(
        p, v, dt, detail::substep_count(dt, max_substep_s_),
        [this](const Vector3<Jet>& velocity) { return model_.acceleration(velocity); });
    F.setIdentity();
    for (int i = 0; i < 3; ++i) {
      x_next(i) = p(i).a;
      x_next(i + 3) = v(i).a;
      F.block<1, 3>(i, 3) = p(i).v.head<3>().transpose();
      F.block<1, 3>(i + 3, 3) = v(i).v.head<3>().transpose();
    }
    return x_next.allFinite() && F.allFinite();
  }
  void add_process_noise(Jacobian& P, double dt) const {
    detail::add_white_acceleration_noise(P, q_, dt);
  }
  void start_extra(State& /*x*/, Jacobian& /*P*/) const {}
  void constrain(State& /*x*/) const {}
  void fill_estimate(const State& /*x*/, Estimate& /*estimate*/) const {}

  prediction::FlightModel model_;
  double max_substep_s_;
  double q_;
};

// ekf-drag-k (WithSpin = false): [p, v, k]; ekf-drag-magnus (true): [p, v, k, w].
template <bool WithSpin>
struct DragKProcess {
  static constexpr int kDim = WithSpin ? 10 : 7;
  static constexpr const char* kName = WithSpin ? "ekf-drag-magnus" : "ekf-drag-k";
  static constexpr bool kUsesPrior = true;
  using State = Eigen::Matrix<double, kDim, 1>;
  using Jacobian = Eigen::Matrix<double, kDim, kDim>;
  // Seeded on v (0..2), k (3) and, with spin, w (4..6); padded to SIMD packets.
  static constexpr int kSeeds = WithSpin ? 7 : 4;
  using Jet = ceres::Jet<double, WithSpin ? 8 : 4>;

  explicit DragKProcess(const EstimatorConfig& config)
      : model_(config.common.model),
        max_substep_s_(config.kalman.max_substep_s),
        k_initial_(config.kalman.k_initial),
        k_variance_(config.kalman.k_sigma * config.kalman.k_sigma),
        k_noise_psd_(config.kalman.k_noise_psd),
        spin_variance_(config.kalman.spin_sigma * config.kalman.spin_sigma),
        spin_noise_psd_(config.kalman.spin_noise_psd),
        q_(WithSpin ? config.kalman.spin_accel_noise_psd : config.kalman.accel_noise_psd) {
    if (config.prior) prior_ = config.prior;
  }

  static Eigen::Vector3d spin_of(const State& x) {
    if constexpr (WithSpin) {
      return x.template tail<3>();
    } else {
      return Eigen::Vector3d::Zero();
    }
  }

  Eigen::Vector3d acceleration(const State& x) const {
    return model_.acceleration_with_k(Eigen::Vector3d(x.template segment<3>(3)), x(6), spin_of(x));
  }

  bool predict(const State& x, double dt, State& x_next, Jacobian& F) const {
    Vector3<Jet> p;
    Vector3<Jet> v;
    Vector3<Jet> spin = Vector3<Jet>::Zero();
    for (int i = 0; i < 3; ++i) {
      p(i) = Jet(x(i));
      v(i) = Jet(x(i + 3), i);
      if constexpr (WithSpin) spin(i) = Jet(x(i + 7), i + 4);
    }
    const Jet k(x(6), 3);
    detail::integrate_flight(p, v, dt, detail::substep_count(dt, max_substep_s_),
                             [&](const Vector3<Jet>& velocity) {
                               return model_.acceleration_with_k(velocity, k, spin);
                             });
    F.setIdentity();
    for (int i = 0; i < 3; ++i) {
      x_next(i) = p(i).a;
      x_next(i + 3) = v(i).a;
      F.template block<1, kSeeds>(i, 3) = p(i).v.template head<kSeeds>().transpose();
      F.template block<1, kSeeds>(i + 3, 3) = v(i).v.template head<kSeeds>().transpose();
    }
    x_next.template tail<kDim - 6>() = x.template tail<kDim - 6>();
    return x_next.allFinite() && F.allFinite();
  }
  void add_process_noise(Jacobian& P, double dt) const {
    detail::add_white_acceleration_noise(P, q_, dt);
    P(6, 6) += k_noise_psd_ * dt;
    if constexpr (WithSpin) {
      P.template bottomRightCorner<3, 3>().diagonal().array() += spin_noise_psd_ * dt;
    }
  }
  // k and w at the start of a track; x's velocity (set before) fixes the
  // learned prior's frame and its conditional part's features.
  void start_extra(State& x, Jacobian& P) const {
    x(6) = k_initial_;
    P(6, 6) = k_variance_;
    std::optional<FlightPrior> learned;
    const Eigen::Vector3d v_world = x.template segment<3>(3);
    if (prior_) {
      learned = condition_on_velocity(*prior_, v_world, k_initial_, std::sqrt(k_variance_),
                                      std::sqrt(spin_variance_));
      x(6) = learned->k_mean();
      P(6, 6) = learned->covariance(0, 0);
    }
    if constexpr (WithSpin) {
      if (learned && learned->has_spin()) {
        const WorldSpinPrior world = spin_prior_in_world(*learned, v_world);
        x.template tail<3>() = world.mean;
        P.template bottomRightCorner<3, 3>() = world.covariance;
        P.template block<1, 3>(6, 7) = world.k_cross;
        P.template block<3, 1>(7, 6) = world.k_cross.transpose();
      } else {
        x.template tail<3>().setZero();
        P.template bottomRightCorner<3, 3>().diagonal().setConstant(spin_variance_);
      }
    }
  }
  // A negative drag is unphysical (and refused by the predictor): the mean is
  // projected onto k >= 0, the covariance kept.
  void constrain(State& x) const { x(6) = std::max(x(6), 0.0); }
  void fill_estimate(const State& x, Estimate& estimate) const {
    estimate.drag_k = x(6);
    if constexpr (WithSpin) estimate.spin_world = spin_of(x);
  }

  prediction::FlightModel model_;
  double max_substep_s_;
  double k_initial_;
  double k_variance_;
  double k_noise_psd_;
  double spin_variance_;
  double spin_noise_psd_;
  double q_;
  std::optional<FlightPrior> prior_;  // EstimatorConfig::prior
};

// ---------------------------------------------------------------------------
template <typename Process>
class KalmanFilterEstimator final : public detail::GatedEstimator {
 public:
  static constexpr int kDim = Process::kDim;
  using State = typename Process::State;
  using Covariance = typename Process::Jacobian;
  using Gain = Eigen::Matrix<double, kDim, 3>;

  explicit KalmanFilterEstimator(const EstimatorConfig& config)
      : process_(config),
        gap_reset_s_(config.common.gap_reset_s),
        gate_chi2_(config.common.gate_chi2),
        accel_noise_psd_(process_.q_),
        initial_velocity_sigma_(config.kalman.initial_velocity_sigma) {}

  UpdateResult update(const Measurement& measurement) override {
    UpdateResult result;
    if (const auto settled =
            detail::settle_admission(clock_.admit(measurement, gap_reset_s_), measurement,
                                     [this](const Measurement& first) { start_track(first); })) {
      result.status = *settled;
      return result;
    }
    if (!initialised_) {
      result.status =
          initialise(measurement) ? UpdateStatus::kAccepted : UpdateStatus::kNumericalFailure;
      return result;
    }
    correct(measurement, result);
    return result;
  }

  std::optional<Estimate> estimate() const override {
    if (!initialised_) return std::nullopt;
    Estimate estimate;
    estimate.t_s = t_s_;
    estimate.p_world = x_.template head<3>();
    estimate.v_world = x_.template segment<3>(3);
    estimate.covariance = P_;
    estimate.track_start_s = first_.t_s;
    process_.fill_estimate(x_, estimate);
    return estimate;
  }

  void reset() override {
    clock_.clear();
    initialised_ = false;
  }

  std::string name() const override { return Process::kName; }
  bool is_filter() const override { return true; }
  bool uses_flight_prior() const override { return Process::kUsesPrior; }

 private:
  void start_track(const Measurement& measurement) {
    first_ = measurement;
    initialised_ = false;
    clock_.accept(measurement.t_s);
  }

  // False (nothing changed) if the start is not finite (a time step so small
  // that the difference velocity overflows) or its covariance not positive
  // definite (an R that is not).
  bool initialise(const Measurement& second) {
    State x_guess = State::Zero();
    Covariance unused = Covariance::Zero();
    x_guess.template segment<3>(3) = detail::difference_velocity(first_, second);
    process_.start_extra(x_guess, unused);
    const detail::TwoPointStart start = detail::two_point_start(
        first_, second, process_.acceleration(x_guess), accel_noise_psd_, initial_velocity_sigma_);
    if (!start.v_world.allFinite() || !start.covariance.allFinite() ||
        Eigen::LLT<Eigen::Matrix<double, 6, 6>>(start.covariance).info() != Eigen::Success) {
      return false;
    }
    x_.setZero();
    P_.setZero();
    x_.template head<3>() = start.p_world;
    x_.template segment<3>(3) = start.v_world;
    P_.template topLeftCorner<6, 6>() = start.covariance;
    process_.start_extra(x_, P_);
    if (!detail::is_positive_definite(P_)) return false;
    t_s_ = second.t_s;
    initialised_ = true;
    clock_.accept(second.t_s);
    return true;
  }

  void correct(const Measurement& measurement, UpdateResult& result) {
    const double dt = measurement.t_s - t_s_;
    State x_pred;
    Covariance F;
    if (!process_.predict(x_, dt, x_pred, F)) {
      result.status = UpdateStatus::kNumericalFailure;
      return;
    }
    Covariance P_pred = F * P_ * F.transpose();
    process_.add_process_noise(P_pred, dt);

    const Eigen::Matrix3d R = 0.5 * (measurement.R + measurement.R.transpose());
    const Eigen::Vector3d innovation = measurement.p_world - x_pred.template head<3>();
    const Eigen::Matrix3d S = P_pred.template topLeftCorner<3, 3>() + R;
    const Eigen::LLT<Eigen::Matrix3d> llt(S);
    result.gate = gate_chi2_;
    if (llt.info() != Eigen::Success) {
      result.status = UpdateStatus::kNumericalFailure;
      return;
    }
    const Eigen::Matrix3d L = llt.matrixL();
    Eigen::Vector3d whitened = innovation;
    detail::cholesky_solve_in_place<1>(L, whitened);
    result.innovation_nis = innovation.dot(whitened);
    if (!std::isfinite(result.innovation_nis)) {
      result.status = UpdateStatus::kNumericalFailure;
      return;
    }
    if (result.innovation_nis > gate_chi2_ && !gate_open()) {
      result.status = UpdateStatus::kOutlier;
      return;
    }
    // K^T = S^-1 H P (H P = the first three rows of P).
    Eigen::Matrix<double, 3, kDim> K_transpose = P_pred.template topRows<3>();
    detail::cholesky_solve_in_place<kDim>(L, K_transpose);
    const Gain K = K_transpose.transpose();
    State x_new = x_pred + K * innovation;
    process_.constrain(x_new);
    // Joseph form (I - K H) P (I - K H)^T + K R K^T, the products taken with
    // H = [I 0] explicitly: M = P - K (H P), then M - (M H^T) K^T.
    const Covariance M = P_pred - K * P_pred.template topRows<3>();
    Covariance P_new = M - M.template leftCols<3>() * K_transpose + K * (R * K_transpose);
    P_new = detail::symmetrised(P_new);
    // Rounding can still cost definiteness when P spans many decades (absurd
    // streams): such an update is refused, so the covariance stays SPD.
    if (!x_new.allFinite() || !detail::is_positive_definite(P_new)) {
      result.status = UpdateStatus::kNumericalFailure;
      return;
    }
    x_ = x_new;
    P_ = P_new;
    t_s_ = measurement.t_s;
    clock_.accept(measurement.t_s);
    result.status = UpdateStatus::kAccepted;
  }

  Process process_;
  double gap_reset_s_;
  double gate_chi2_;
  double accel_noise_psd_;
  double initial_velocity_sigma_;

  detail::MeasurementClock clock_;
  bool initialised_ = false;
  Measurement first_;
  State x_ = State::Zero();
  Covariance P_ = Covariance::Zero();
  double t_s_ = 0.0;
};

}  // namespace

namespace detail {
std::unique_ptr<Estimator> make_ekf_ballistic(const EstimatorConfig& config) {
  return std::make_unique<KalmanFilterEstimator<BallisticProcess>>(config);
}
std::unique_ptr<Estimator> make_ekf_drag(const EstimatorConfig& config) {
  return std::make_unique<KalmanFilterEstimator<DragProcess>>(config);
}
std::unique_ptr<Estimator> make_ekf_drag_k(const EstimatorConfig& config) {
  return std::make_unique<KalmanFilterEstimator<DragKProcess<false>>>(config);
}
std::unique_ptr<Estimator> make_ekf_drag_magnus(const EstimatorConfig& config) {
  return std::make_unique<KalmanFilterEstimator<DragKProcess<true>>>(config);
}
}  // namespace detail

}  // namespace intercept::estimation
