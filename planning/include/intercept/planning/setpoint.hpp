#pragma once
// What a planner tells the UAV's position controller: a PX4-style trajectory
// setpoint in the ENU world frame (z up; yaw about +z, 0 = facing +x, i.e.
// east, counter-clockwise positive). PX4 itself takes NED; the sim's
// controller takes ENU directly, as MAVROS and ROS do (REP-103).

#include <Eigen/Core>

namespace intercept::planning {

struct Setpoint {
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();  ///< [m]
  double yaw_rad = 0.0;
  /// Feed-forward velocity and acceleration (PX4's trajectory_setpoint); zero = plain position
  /// hold.
  Eigen::Vector3d v_world = Eigen::Vector3d::Zero();  ///< [m/s]
  Eigen::Vector3d a_world = Eigen::Vector3d::Zero();  ///< [m/s^2]

  bool finite() const {
    return p_world.allFinite() && v_world.allFinite() && a_world.allFinite() &&
           yaw_rad - yaw_rad == 0.0;
  }
};

}  // namespace intercept::planning
