#pragma once
// Private: the machinery shared by fit_trajectory() (trajectory_fit.cpp), the
// ceres-drag / ceres-drag-magnus estimators (window_fit_estimator.cpp) and the
// smoother's gate. No Ceres types here: Ceres stays inside the .cpp files.
//
// TrajectoryFitter solves the batch problem of trajectory_fit.hpp:
//   unknowns  x = [p, v] at t_ref, k, and (fit_spin) u = w / spin_prior_sigma
//             (the spin is scaled to unit prior so the Jacobian is well conditioned)
//   cost      sum_i rho(|W_i (p_model(t_i) - z_i)|^2) + ((k - k0)/sigma_k)^2 + |u|^2
//             or, with a FlightPrior (flight_prior.hpp), its whitened residual in place of
//             the k prior (and, with spin and a drag-magnus prior, of the spin prior too):
//               r = L^-1 ([k, V^T w] - mean),  L L^T = covariance,  V = V(v_initial)
//             (drag only: r = (k - mean[0]) / sqrt(covariance(0, 0))). V is the velocity
//             frame of the initial state's velocity, fixed for the solve, so r is linear.
// After the solve the covariance (J^T J)^-1 is multiplied by max(1, chi2_red),
//   chi2_red = sum_i rho(|e_i|^2) / (3 N - n),  n = 7 (drag) or 10 (spin),
// the Huber-robustified whitened measurement residuals as the fit uses them,
// priors excluded (the Birge ratio: scale a least-squares covariance by the
// reduced chi-square of its own residuals: Numerical Recipes, 3rd ed., 15.6;
// the scale factor S = sqrt(chi2 / (N - 1)) of the PDG's Review of Particle
// Physics, Introduction, unconstrained averaging).
// with W_i = L_i^-1, R_i = L_i L_i^T (Cholesky), rho the Huber loss. The model
// integrates FlightModel::acceleration_with_k from t_ref forwards over the later
// measurements and backwards over the earlier ones with RK4 steps <= max_step,
// once per evaluation for all measurements (one residual block), differentiated
// with ceres::Jet. The Huber loss is applied inside that block per measurement
// as the residual rescaling r' = r sqrt(rho(s)/s), |r'|^2 = rho(s), so the cost
// and its gradient are exact.

#include <Eigen/Core>

#include <cmath>
#include <limits>
#include <memory>
#include <span>
#include <string>

#include "intercept/estimation/flight_prior.hpp"
#include "intercept/estimation/measurement.hpp"
#include "intercept/prediction/flight_model.hpp"
#include "intercept/prediction/integrator.hpp"

namespace intercept::estimation::detail {

/// A measurement ready for the residuals: W = L^-1 with R = L L^T.
struct WhitenedMeasurement {
  double t_s = 0.0;
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();
  Eigen::Matrix3d W = Eigen::Matrix3d::Identity();
};

/// True if t, p and R are all finite.
bool is_finite(const Measurement& measurement);
/// False if the measurement is not finite or R is not symmetric positive definite.
bool whiten(const Measurement& measurement, WhitenedMeasurement& out);

/// A flight state with its drag parameter and spin at time t_s.
struct FlightState {
  double t_s = 0.0;
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_world = Eigen::Vector3d::Zero();
  double k = 0.0;
  Eigen::Vector3d spin_world = Eigen::Vector3d::Zero();
  bool all_finite() const {
    return std::isfinite(t_s) && p_world.allFinite() && v_world.allFinite() && std::isfinite(k) &&
           spin_world.allFinite();
  }
};

/// Number of equal RK4 steps no longer than max_step covering |dt|.
inline int substeps(double dt, double max_step) {
  const double n = std::ceil(std::abs(dt) / max_step - 1e-9);
  return n < 1.0 ? 1 : static_cast<int>(n);
}

/// Integrates p, v over dt (forwards or backwards) with constant k and spin.
template <typename T>
void propagate(const prediction::FlightModel& model, prediction::Vector3<T>& p,
               prediction::Vector3<T>& v, const T& k, const prediction::Vector3<T>& spin, double dt,
               double max_step) {
  if (dt == 0.0) return;
  const int steps = substeps(dt, max_step);
  const double h = dt / steps;
  const auto accel = [&](const prediction::Vector3<T>& velocity) {
    return model.acceleration_with_k(velocity, k, spin);
  };
  for (int i = 0; i < steps; ++i) prediction::rk4_step(p, v, h, accel);
}

/// Jacobian of [p, v](t_to) with respect to [p, v, k, w?](t_from): 6 x 7 or 6 x 10.
using PropagationJacobian = Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, 10>;
/// Covariance in the layout [p, v, k, w?]: 7 x 7 or 10 x 10.
using StateCovariance = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 10, 10>;

/// Propagates `from` to t_to; with_spin selects the 6 x 10 Jacobian (else 6 x 7).
/// Allocation-free. Returns false if the result is not finite.
bool propagate_with_jacobian(const prediction::FlightModel& model, const FlightState& from,
                             double t_to, double max_step, bool with_spin, FlightState& to,
                             PropagationJacobian* J_to_from);

/// Initial guess at t_ref: a per-axis quadratic least-squares fit of the
/// measurements nearest t_ref (about 0.1 s of them, at least 3), k = k_initial, no spin.
FlightState polynomial_guess(std::span<const WhitenedMeasurement> measurements, double t_ref,
                             double k_initial);

struct FitSettings {
  double k_prior_mean = 0.12;
  double k_prior_sigma = 0.08;
  double spin_prior_sigma = 300.0;
  /// In units of the measurement standard deviation; <= 0 disables the robust loss.
  double huber_scale_sigma = 3.0;
  int max_iterations = 50;
  double integration_dt_s = 0.002;
  bool compute_covariance = true;
  /// Ceres' relative cost-change convergence test.
  double function_tolerance = 1e-6;
  /// Replaces the k prior (and, with spin and a prior that has spin, the spin
  /// prior) when set; not owned, must outlive the solve. Validated by the caller.
  const FlightPrior* prior = nullptr;
  /// The time of the flight's first sample [s]: the prior's velocity frame and
  /// its conditional part's features are those of the velocity there (the
  /// initial state propagated back with the fit's model); NaN, or a failed
  /// propagation: the initial state's own velocity.
  double prior_velocity_t_s = std::numeric_limits<double>::quiet_NaN();
  /// Multiply the covariance by max(1, chi2_red) (the header's rule).
  bool scale_covariance_by_residual = true;
};

struct FitSolution {
  FlightState state;           ///< at t_ref
  StateCovariance covariance;  ///< [p, v, k, w?]; empty if not computed or rank deficient
  bool converged = false;      ///< Ceres' CONVERGENCE, or USER_SUCCESS (quadratic model exact)
  bool usable = false;         ///< finite (converged or not)
  int iterations = 0;
  int jacobian_evaluations = 0;
  int residual_evaluations = 0;
  double final_cost = 0.0;
  /// chi2_red of the header (nan when 3 N <= n); the covariance was scaled by max(1, it).
  double reduced_chi2 = 0.0;
};

/// Reusable solver of the batch problem above (buffers kept between calls).
class TrajectoryFitter {
 public:
  /// Throws intercept::Error if the model options are invalid.
  TrajectoryFitter(const prediction::FlightModel::Options& model, bool fit_spin);
  ~TrajectoryFitter();
  TrajectoryFitter(const TrajectoryFitter&) = delete;
  TrajectoryFitter& operator=(const TrajectoryFitter&) = delete;

  /// Never throws. `measurements` sorted by strictly increasing time, at least 3;
  /// `initial` at t_ref. `message` (optional) receives Ceres' termination message.
  void solve(std::span<const WhitenedMeasurement> measurements, const FlightState& initial,
             const FitSettings& settings, FitSolution& solution, std::string* message = nullptr);

  const prediction::FlightModel& model() const;
  bool fit_spin() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace intercept::estimation::detail
