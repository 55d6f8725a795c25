#pragma once
// Is a fitted segment a free flight? (`fit`'s "ballistic", `evaluate`'s
// non_ballistic_segments.)
//
// A batch fit (trajectory_fit.hpp) always returns parameters; a ball rolling on
// a table at 1 m/s is "explained" by drag + Magnus with a spin of 1721 rad/s
// whose lift c_M |w x v| cancels gravity. A segment is ballistic when all of
// these hold (ENU world, z up, SI units):
//
//   1. Noise level. The reduced chi-square of the fit's residuals r_i
//      (measured minus model) whitened by each measurement's R_i,
//          chi2_red = sum_i r_i^T R_i^-1 r_i / (3 N - n),  n = 7 (drag) or 10 (+ spin),
//      is at most max_reduced_chi2: the model explains the samples at the noise
//      level, up to the model error a real ball shows (1 is pure noise).
//   2. Gravity. A linearised refit of the vertical residuals with the vertical
//      acceleration free (k and spin held at the fit's values),
//          r_z(t_i) = dp + dv (t_i - t_ref) - 0.5 dg (t_i - t_ref)^2,
//      weighted by 1 / R_i,zz, finds g + dg with |dg| <= max_gravity_error_fraction g
//      or |dg| <= 5 sigma(dg) (not significant). A full refit with g free would be
//      degenerate with the spin (Magnus lift perpendicular to v mimics any change
//      of the vertical acceleration), which is why test 4 bounds the spin: a fit
//      that cancels gravity with lift passes 1 and 2 and fails 4.
//   3. Drag: 0 <= k <= max_k_per_m. A table-tennis ball has k ~ 0.1-0.2 1/m
//      (k = rho Cd A / (2 m), Cd ~ 0.5, 40 mm, 2.7 g); 1 1/m is a ball 5x lighter
//      for its size than any sports ball.
//   4. Spin. The spin the data demand, w_low = w (|w| - 2 sigma_w) / |w| (sigma_w
//      the fit's standard deviation along w; the point estimate without a
//      covariance: a short hop's spin is barely observed and its estimate can
//      be hundreds of rad/s of noise), must satisfy
//        a. |w_low| <= max_spin_rad_s. Table-tennis spins are quoted at
//           ~150-170 rad/s; 1000 rad/s (~9500 rpm) is a generous bound above them.
//        b. not both: a vertical Magnus lift c_M (w_low x v)_z >= max_lift_fraction g
//           and a spin ratio r |w_low,perp| / |v| > max_spin_ratio (r the ball
//           radius, v the fit's start velocity). Lift that cancels gravity needs
//           c_M |w| |v| = g, a spin ratio r g / (c_M |v|^2) (34 / |v|^2 for the
//           default ball: 34 for the 1 m/s rolling ball), while fast backspin
//           balls that float (lift ~ g at 10 m/s) have spin ratios ~ 0.3 and lift
//           coefficients of spinning balls saturate at spin ratios ~ 1; 3 is far
//           above any ball. Small table hops (|v| ~ 1 m/s, 20 samples) have large
//           spin ratios from poorly observed spin but little lift, and pass.
//   5. Speed: |v| <= max_speed_m_s (100 m/s, beyond any thrown or struck ball)
//      at the start of the segment.
// The first test that fails gives the reason. An empty fit (fewer than n / 3 + 1
// samples) skips test 1; a degenerate vertical refit (all samples at one time)
// skips test 2.

#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include "intercept/estimation/measurement.hpp"
#include "intercept/estimation/segmentation.hpp"
#include "intercept/estimation/track.hpp"
#include "intercept/estimation/trajectory_fit.hpp"
#include "intercept/prediction/flight_model.hpp"

namespace intercept::estimation {

struct PlausibilityOptions {
  /// Gravity, ball radius and c_M of the fit (TrajectoryFitOptions::model).
  prediction::FlightModel::Options model;
  double max_reduced_chi2 = 25.0;
  double max_gravity_error_fraction = 0.5;
  double max_k_per_m = 1.0;
  double max_spin_rad_s = 1000.0;
  double max_spin_ratio = 3.0;
  double max_lift_fraction = 0.5;
  double max_speed_m_s = 100.0;
  /// Throws intercept::Error naming the first field that is not finite and > 0.
  void validate() const;
};

struct FlightPlausibility {
  bool ballistic = true;
  /// Why not, e.g. "spin 1721 rad/s exceeds 1000 rad/s"; empty when ballistic.
  std::string reason;
  double reduced_chi2 = 0.0;  ///< test 1 (NaN when skipped)
  double gravity_m_s2 = 0.0;  ///< test 2's g + dg (NaN when skipped)
  double gravity_sigma_m_s2 = 0.0;
  double spin_low_rad_s = 0.0;  ///< test 4's |w_low|
  double spin_ratio = 0.0;      ///< test 4's r |w_low,perp| / |v|
  double lift_fraction = 0.0;   ///< test 4's c_M (w_low x v)_z / g
};

/// The tests of the header on `fit`, the result of fit_trajectory on
/// `measurements` (the same, in the same order: fit.residuals_m[i] belongs to
/// measurements[i]). Throws intercept::Error for invalid options or when the
/// residuals do not match the measurements.
FlightPlausibility check_flight_plausibility(const TrajectoryFitResult& fit,
                                             std::span<const Measurement> measurements,
                                             const PlausibilityOptions& options = {});

/// How ballistic_segments judges each segment: a drag + Magnus fit (spin
/// free, so a spinning ball is a flight; its covariance for test 4), then the tests.
struct BallisticFilterOptions {
  TrajectoryFitOptions fit = [] {
    TrajectoryFitOptions options;
    options.fit_spin = true;
    return options;
  }();
  PlausibilityOptions plausibility;
};

/// The segments of `track` that are free flights: each is fitted from its
/// start (segment_measurements with default_sigma_m) and kept when
/// check_flight_plausibility says ballistic. `non_ballistic` (optional) gets
/// how many were left out. Throws what fit_trajectory throws.
std::vector<FlightSegment> ballistic_segments(const Track& track,
                                              std::span<const FlightSegment> segments,
                                              double default_sigma_m,
                                              std::size_t* non_ballistic = nullptr,
                                              const BallisticFilterOptions& options = {});

}  // namespace intercept::estimation
