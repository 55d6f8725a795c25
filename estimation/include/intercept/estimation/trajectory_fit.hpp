#pragma once
// Batch nonlinear least-squares fit of one free-flight segment (Ceres inside,
// not in this header).
//
// Unknowns: the state x_ref = [p, v] at a reference time t_ref, the drag
// parameter k [1/m] and, with fit_spin, the spin w [rad/s] (world frame). The
// model prediction at each measurement time integrates the FlightModel
// (acceleration_with_k) from t_ref, forwards or backwards, with RK4 steps no
// longer than integration_dt_s, differentiated with ceres::Jet. Residuals are
// whitened by each measurement's R, under a Huber loss; Gaussian priors on k
// and w. The covariance of [p, v, k, w?] comes from ceres::Covariance.
//
// Only the spin component perpendicular to the velocity is observable; the
// spin prior keeps the parallel component at its prior mean (0).
//
// k >= 0 (drag never pushes; the predictor refuses k < 0): when the free optimum
// has k < 0 the fit is redone with k held at 0; its covariance keeps k free.
//
// Cost (whitened, W_i = L_i^-1 with R_i = L_i L_i^T):
//   sum_i rho(|W_i (p_model(t_i) - z_i)|^2) + ((k - k_prior_mean) / k_prior_sigma)^2
//   + |w|^2 / spin_prior_sigma^2,   rho = Huber with scale huber_scale_sigma,
// applied to each measurement's 3-D whitened residual (rho(s) = s for s <= b^2,
// 2 b sqrt(s) - b^2 beyond). The covariance is the Gauss-Newton one at the
// optimum, (J^T J)^-1 of the robustified, whitened residuals and priors,
// multiplied by max(1, chi2_red) with
//   chi2_red = sum_i rho(|W_i (p_model(t_i) - z_i)|^2) / (3 N - n),  n = 7 (drag) or 10 (spin),
// the Huber-robustified whitened measurement residuals as the fit uses them,
// without the priors' residuals: a fit whose residuals exceed the noise its R
// claims (model error, R too small) widens its covariance by that ratio (the
// Birge ratio, Numerical Recipes 3rd ed. 15.6; the PDG's scale factor). Never
// shrunk below (J^T J)^-1.
//
// With `prior` (a FlightPrior learned from recorded tracks, flight_prior.hpp)
// the k prior above is replaced by the whitened Gaussian residual
//   r = L^-1 ([k, V^T w] - mean),  L L^T = prior covariance,
// V = velocity_frame(v) of the initial guess's (or warm start's) velocity,
// fixed for the solve so the residual is a plain linear prior; the spin prior
// is replaced too when fit_spin and the prior has spin. Without spin (or with a
// "drag" prior) only the k marginal: (k - mean[0]) / sqrt(covariance(0, 0)).
// All measurements share one integration pass (one Ceres residual block), so a
// fit costs O(N) integration steps. Without a warm start the fit starts from a
// per-axis quadratic fit of the samples nearest t_ref (k = k_initial, no spin)
// and, for segments longer than 0.3 s, first fits the 0.2 s nearest t_ref.
// World frame ENU (z up), SI units.

#include <Eigen/Core>

#include <optional>
#include <span>
#include <string>
#include <vector>

#include "intercept/estimation/flight_prior.hpp"
#include "intercept/estimation/measurement.hpp"
#include "intercept/prediction/flight_model.hpp"

namespace intercept::estimation {

struct TrajectoryFitOptions {
  /// Ball, air and c_M; its drag model is not used (k is fitted).
  prediction::FlightModel::Options model;
  bool fit_spin = false;
  /// Starting k [1/m] when there is no warm start.
  double k_initial = 0.12;
  double k_prior_mean = 0.12;
  double k_prior_sigma = 0.08;
  double spin_prior_sigma = 300.0;
  /// Huber scale in units of the measurement standard deviation; <= 0 for plain least squares.
  double huber_scale_sigma = 3.0;
  int max_iterations = 50;
  /// Longest RK4 step of the model integration [s].
  double integration_dt_s = 0.002;
  bool compute_covariance = true;
  /// Multiply the covariance by max(1, reduced_chi2) (the header's rule).
  bool scale_covariance_by_residual = true;
  /// A learned prior replacing k_prior_* (and, with fit_spin and spin in it, spin_prior_sigma).
  std::optional<FlightPrior> prior;
  /// Throws intercept::Error naming the first invalid field.
  void validate() const;
};

struct TrajectoryFitResult {
  /// Ceres converged (its tolerances, or a step on which the Gauss-Newton model
  /// was exact to 1e-3); false also when it hit max_iterations.
  bool converged = false;
  std::string message;  ///< Ceres' termination message
  int iterations = 0;
  double t_ref_s = 0.0;
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_world = Eigen::Vector3d::Zero();
  double drag_k = 0.0;
  Eigen::Vector3d spin_world = Eigen::Vector3d::Zero();
  /// True when the spin was a free unknown (fit_spin); spin_world is then the estimate.
  bool spin_fitted = false;
  /// [p, v, k] (7x7) or [p, v, k, w] (10x10); empty if not computed, rank-deficient, or not
  /// positive definite with a margin (every variable keeps > 1e-10 of its variance unexplained
  /// by the others).
  Eigen::MatrixXd covariance;
  double rms_m = 0.0;           ///< RMS of the 3-D residual norms
  double max_residual_m = 0.0;  ///< largest 3-D residual norm
  /// chi2_red of the header (Huber-robustified, priors excluded); nan when 3 N <= n.
  double reduced_chi2 = 0.0;
  std::vector<Eigen::Vector3d> residuals_m;  ///< measured minus model, per measurement

  /// The fitted state at t_ref as an Estimate (drag_k and, with spin, spin_world set).
  Estimate to_estimate() const;
  /// k, spin and v as a prior's sample, with the spin_side / spin_up sigmas of
  /// the covariance's spin block in the velocity frame (infinite without one).
  PriorSample to_prior_sample() const;
};

/// Fits `measurements` (strictly increasing times, at least 3). `warm_start`
/// (optional) seeds p, v, k, w, propagated to t_ref when its t_ref differs.
/// Throws intercept::Error for invalid options, fewer than 3 measurements, a
/// non-finite measurement or R that is not positive definite, or times that do
/// not increase. A fit that does not converge is still returned, with
/// converged = false and Ceres' message.
TrajectoryFitResult fit_trajectory(std::span<const Measurement> measurements, double t_ref_s,
                                   const TrajectoryFitOptions& options,
                                   const TrajectoryFitResult* warm_start = nullptr);

}  // namespace intercept::estimation
