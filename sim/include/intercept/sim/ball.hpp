#pragma once
// The ball's true flight in the sim: the prediction module's dynamics
// (FlightModel, paper Step 2 in vector form, with optional Magnus) stepped
// with the prediction module's own integrators, so a drag-free or constant-k
// truth matches Predictor to the last bit for the same model, integrator and step.
//
// The truth model is configured apart from any estimator's: by default a real
// ball's Cd = 0.50 (NOTES: 0.47-0.51 fits real ping-pong balls), while the
// estimators assume Morrison's smooth sphere (Cd ~ 0.42 at Re 2700), so model
// mismatch is always present. World frame ENU (z up), SI units.

#include <Eigen/Core>

#include <cstdint>

#include "intercept/prediction/flight_model.hpp"
#include "intercept/prediction/integrator.hpp"

namespace intercept::sim {

struct BallTruthOptions {
  prediction::FlightModel::Options model = real_ball_model();
  /// paper-euler or rk4 (fixed steps); rk45 is refused (the sim steps on a fixed clock).
  prediction::IntegratorKind integrator = prediction::IntegratorKind::kRk4;

  /// The paper's ball and air with a constant Cd = 0.50.
  static prediction::FlightModel::Options real_ball_model();
  /// Throws intercept::Error naming the first invalid field.
  void validate() const;
};

/// Initial condition of a throw.
struct BallLaunch {
  double t_s = 0.0;
  Eigen::Vector3d p_world = Eigen::Vector3d(0.0, 0.0, 1.0);  ///< [m]
  Eigen::Vector3d v_world = Eigen::Vector3d::Zero();         ///< [m/s]
  Eigen::Vector3d spin_world = Eigen::Vector3d::Zero();      ///< [rad/s], constant in flight
};

class BallTruth {
 public:
  /// Throws intercept::Error if the options are invalid.
  explicit BallTruth(const BallTruthOptions& options = {});

  /// Restarts the flight; the step counter (and so the time grid) restarts too.
  void launch(const BallLaunch& launch);
  /// One fixed step of dt_s [s]. The n-th step ends at t0 + n dt exactly (the
  /// time grid of Predictor), so dt must stay the same within one flight.
  void step(double dt_s);

  double t_s() const { return t0_s_ + elapsed_s_; }
  const Eigen::Vector3d& p_world() const { return p_; }
  const Eigen::Vector3d& v_world() const { return v_; }
  const Eigen::Vector3d& spin_world() const { return spin_; }
  /// The current acceleration a(v) [m/s^2].
  const Eigen::Vector3d& a_world() const { return a_; }
  double radius_m() const { return model_.options().ball.radius_m(); }
  const prediction::FlightModel& model() const { return model_; }
  /// k(|v|) [1/m] of the truth at the current speed.
  double drag_parameter() const { return model_.drag_parameter(v_.norm()); }
  std::int64_t steps() const { return steps_; }

 private:
  Eigen::Vector3d acceleration(const Eigen::Vector3d& v) const;

  BallTruthOptions options_;
  prediction::FlightModel model_;
  bool spinning_ = false;
  double t0_s_ = 0.0;
  double elapsed_s_ = 0.0;
  std::int64_t steps_ = 0;
  Eigen::Vector3d p_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d spin_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d a_ = Eigen::Vector3d::Zero();
};

}  // namespace intercept::sim
