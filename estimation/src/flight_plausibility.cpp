#include "intercept/estimation/flight_plausibility.hpp"

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "intercept/prediction/error.hpp"

namespace intercept::estimation {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kSignificance = 5.0;  // test 2: |dg| beyond 5 sigma(dg)

std::string describe(double value) {
  std::ostringstream out;
  out.precision(3);
  out << value;
  return out.str();
}

}  // namespace

void PlausibilityOptions::validate() const {
  model.validate();
  const auto require = [](double value, const char* field) {
    if (!(std::isfinite(value) && value > 0.0)) {
      throw Error(std::string("plausibility: ") + field + " must be finite and > 0, got " +
                  describe(value));
    }
  };
  require(max_reduced_chi2, "max_reduced_chi2");
  require(max_gravity_error_fraction, "max_gravity_error_fraction");
  require(max_k_per_m, "max_k_per_m");
  require(max_spin_rad_s, "max_spin_rad_s");
  require(max_spin_ratio, "max_spin_ratio");
  require(max_lift_fraction, "max_lift_fraction");
  require(max_speed_m_s, "max_speed_m_s");
}

FlightPlausibility check_flight_plausibility(const TrajectoryFitResult& fit,
                                             std::span<const Measurement> measurements,
                                             const PlausibilityOptions& options) {
  options.validate();
  if (fit.residuals_m.size() != measurements.size()) {
    throw Error("plausibility: the fit has " + std::to_string(fit.residuals_m.size()) +
                " residuals for " + std::to_string(measurements.size()) + " measurements");
  }
  FlightPlausibility out;
  const auto fail = [&out](std::string reason) {
    if (out.ballistic) {
      out.ballistic = false;
      out.reason = std::move(reason);
    }
  };
  const prediction::FlightModel model(options.model);
  const double g = model.gravity();

  // 1. Reduced chi-square at the noise level.
  const int parameters = fit.spin_fitted ? 10 : 7;
  const auto n = static_cast<long>(measurements.size());
  double chi2 = 0.0;
  double H[3][3] = {};  // test 2's normal equations, [dp, dv, dg]
  double b[3] = {};
  for (std::size_t i = 0; i < measurements.size(); ++i) {
    const Measurement& m = measurements[i];
    const Eigen::Vector3d& r = fit.residuals_m[i];
    chi2 += r.dot(m.R.llt().solve(r));
    const double dt = m.t_s - fit.t_ref_s;
    const double row[3] = {1.0, dt, -0.5 * dt * dt};
    const double w = 1.0 / m.R(2, 2);
    for (int a = 0; a < 3; ++a) {
      b[a] += w * row[a] * r.z();
      for (int c = 0; c < 3; ++c) H[a][c] += w * row[a] * row[c];
    }
  }
  const long dof = 3 * n - parameters;
  out.reduced_chi2 = dof > 0 ? chi2 / static_cast<double>(dof) : kNaN;

  // 2. Vertical acceleration free (linearised, k and spin held).
  Eigen::Matrix3d normal;
  Eigen::Vector3d rhs;
  for (int a = 0; a < 3; ++a) {
    rhs[a] = b[a];
    for (int c = 0; c < 3; ++c) normal(a, c) = H[a][c];
  }
  const Eigen::LDLT<Eigen::Matrix3d> ldlt(normal);
  const Eigen::Vector3d delta = ldlt.solve(rhs);
  const Eigen::Vector3d unit_g = ldlt.solve(Eigen::Vector3d::UnitZ());
  const bool refit_ok = ldlt.info() == Eigen::Success && ldlt.isPositive() && delta.allFinite() &&
                        unit_g.allFinite() && unit_g.z() > 0.0 && n >= 3;
  out.gravity_m_s2 = refit_ok ? g + delta.z() : kNaN;
  out.gravity_sigma_m_s2 = refit_ok ? std::sqrt(unit_g.z()) : kNaN;

  // 4. The spin the data demand: |w| less 2 sigma along w (the point estimate without a
  // covariance), then its lift and its spin ratio at the start velocity.
  const double spin = fit.spin_world.norm();
  double spin_sigma = 0.0;
  if (fit.spin_fitted && fit.covariance.rows() == 10 && spin > 0.0) {
    const Eigen::Vector3d u = fit.spin_world / spin;
    const double variance = u.dot(fit.covariance.bottomRightCorner<3, 3>() * u);
    if (std::isfinite(variance) && variance > 0.0) spin_sigma = std::sqrt(variance);
  }
  const double spin_low = std::max(0.0, spin - 2.0 * spin_sigma);
  out.spin_low_rad_s = spin_low;
  const Eigen::Vector3d w_low =
      spin > 0.0 ? Eigen::Vector3d(fit.spin_world * (spin_low / spin)) : Eigen::Vector3d::Zero();
  const double speed = fit.v_world.norm();
  const Eigen::Vector3d w_perp =
      speed > 0.0 ? Eigen::Vector3d(w_low - w_low.dot(fit.v_world) / (speed * speed) * fit.v_world)
                  : w_low;
  out.spin_ratio = speed > 0.0
                       ? options.model.ball.radius_m() * w_perp.norm() / speed
                       : (w_perp.norm() > 0.0 ? std::numeric_limits<double>::infinity() : 0.0);
  out.lift_fraction = model.magnus_coefficient() * w_low.cross(fit.v_world).z() / g;

  // In the order of the header; the first failure is the reason.
  if (!std::isfinite(fit.v_world.squaredNorm()) || !std::isfinite(fit.drag_k) ||
      !fit.spin_world.allFinite()) {
    fail("the fit's parameters are not finite");
  }
  if (std::isfinite(out.reduced_chi2) && !(out.reduced_chi2 <= options.max_reduced_chi2)) {
    fail("reduced chi-square " + describe(out.reduced_chi2) + " at the noise level exceeds " +
         describe(options.max_reduced_chi2) + ": not a free flight at this noise");
  }
  if (refit_ok && std::abs(delta.z()) > options.max_gravity_error_fraction * g &&
      std::abs(delta.z()) > kSignificance * out.gravity_sigma_m_s2) {
    fail("the vertical acceleration refit finds gravity " + describe(out.gravity_m_s2) + " +- " +
         describe(out.gravity_sigma_m_s2) + " m/s^2, not " + describe(g));
  }
  if (!(fit.drag_k >= 0.0 && fit.drag_k <= options.max_k_per_m)) {
    fail("drag k " + describe(fit.drag_k) + " 1/m outside [0, " + describe(options.max_k_per_m) +
         "]");
  }
  if (!(spin_low <= options.max_spin_rad_s)) {
    fail("spin " + describe(spin) + " +- " + describe(spin_sigma) + " rad/s exceeds " +
         describe(options.max_spin_rad_s) + " rad/s");
  }
  if (out.lift_fraction >= options.max_lift_fraction &&
      !(out.spin_ratio <= options.max_spin_ratio)) {
    fail("Magnus lift cancels " + describe(100.0 * out.lift_fraction) +
         "% of gravity at a spin ratio r|w|/|v| " + describe(out.spin_ratio) + " > " +
         describe(options.max_spin_ratio) + " (spin " + describe(spin) + " rad/s at " +
         describe(speed) + " m/s): not a flight");
  }
  if (!(speed <= options.max_speed_m_s)) {
    fail("speed " + describe(speed) + " m/s exceeds " + describe(options.max_speed_m_s) + " m/s");
  }
  return out;
}

std::vector<FlightSegment> ballistic_segments(const Track& track,
                                              std::span<const FlightSegment> segments,
                                              double default_sigma_m, std::size_t* non_ballistic,
                                              const BallisticFilterOptions& options) {
  options.fit.validate();
  PlausibilityOptions plausibility = options.plausibility;
  plausibility.model = options.fit.model;
  std::vector<FlightSegment> kept;
  std::size_t rejected = 0;
  for (const FlightSegment& segment : segments) {
    const std::vector<Measurement> ms = segment_measurements(track, segment, default_sigma_m);
    const TrajectoryFitResult fit = fit_trajectory(ms, segment.t_start_s, options.fit);
    if (check_flight_plausibility(fit, ms, plausibility).ballistic) {
      kept.push_back(segment);
    } else {
      ++rejected;
    }
  }
  if (non_ballistic) *non_ballistic = rejected;
  return kept;
}

}  // namespace intercept::estimation
