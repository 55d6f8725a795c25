#pragma once
// Physical parameters of the ball and of the air it flies through.
//
// Defaults are the seed paper's (its public code and report): a 2.7 g,
// 40 mm ping-pong ball in air at room temperature. SI units throughout.

#include <numbers>

namespace intercept::prediction {

struct BallParameters {
  double mass_kg = 0.0027;
  double diameter_m = 0.040;

  double radius_m() const { return 0.5 * diameter_m; }
  /// Frontal area A = pi D^2 / 4 [m^2].
  double area_m2() const { return std::numbers::pi * diameter_m * diameter_m / 4.0; }
  /// Throws intercept::Error unless mass and diameter are finite and > 0.
  void validate() const;
};

struct AirParameters {
  double density_kg_m3 = 1.225;
  double kinematic_viscosity_m2_s = 1.48e-5;
  /// Magnitude of gravity [m/s^2]; it acts along -z of the ENU world frame.
  double gravity_m_s2 = 9.81;
  /// Throws intercept::Error unless density >= 0, viscosity > 0 and gravity finite.
  void validate() const;
};

}  // namespace intercept::prediction
