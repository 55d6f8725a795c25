#pragma once
// The UAV's own pose estimate (odometry), as the on-board EKF would report
// it: the true pose with optional white noise. The episode turns camera-frame
// detections into world-frame measurements with this pose, so odometry error
// shows up in the ball's measured position exactly as it would on board.
//
// Frames: T_world_body maps body (FLU) coordinates into the ENU world frame.
// Attitude noise is a small rotation exp([dtheta]x) applied on the body side,
// dtheta ~ N(0, attitude_sigma^2 I) [rad].

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "intercept/sim/random.hpp"

namespace intercept::sim {

struct OdometryOptions {
  double position_sigma_m = 0.0;    ///< per axis, world frame
  double attitude_sigma_rad = 0.0;  ///< per axis, body frame
  /// Throws intercept::Error unless both are finite and >= 0.
  void validate() const;
};

struct Pose {
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_world_body = Eigen::Quaterniond::Identity();

  Eigen::Isometry3d T_world_body() const;
};

class Odometry {
 public:
  /// Throws intercept::Error if the options are invalid.
  explicit Odometry(const OdometryOptions& options = {});
  const OdometryOptions& options() const { return options_; }
  /// The reported pose for a true pose; draws from `rng` only when noisy.
  Pose sample(const Pose& truth, Rng& rng) const;

 private:
  OdometryOptions options_;
};

}  // namespace intercept::sim
