#pragma once
// UavLimits: what the UAV can do, as the planners' reachability model sees it.
//
// Defaults are PX4's multicopter position-control defaults for an Iris
// (NOTES.md): MPC_XY_VEL_MAX 12 m/s, MPC_ACC_HOR_MAX 5 m/s^2, MPC_Z_VEL_MAX_UP
// 3 m/s, MPC_Z_VEL_MAX_DN 1.5 m/s, MPC_ACC_UP_MAX 4 m/s^2, MPC_ACC_DOWN_MAX
// 3 m/s^2, MPC_TILTMAX_AIR 45 deg, MPC_YAWRAUTO_MAX 60 deg/s. The tilt limit
// caps the horizontal acceleration at g tan(tilt) (9.81 m/s^2 at 45 deg, so
// MPC_ACC_HOR_MAX binds).
//
// Frames: world ENU, z up ("up" is +z). Units SI, angles in rad.

#include <numbers>

namespace intercept::planning {

struct UavLimits {
  static constexpr double kDeg = std::numbers::pi / 180.0;

  double max_horizontal_speed_m_s = 12.0;         ///< MPC_XY_VEL_MAX (norm of v_xy)
  double max_horizontal_acceleration_m_s2 = 5.0;  ///< MPC_ACC_HOR_MAX (norm of a_xy)
  double max_tilt_rad = 45.0 * kDeg;              ///< MPC_TILTMAX_AIR, in (0, 90) deg
  double max_speed_up_m_s = 3.0;                  ///< MPC_Z_VEL_MAX_UP
  double max_speed_down_m_s = 1.5;                ///< MPC_Z_VEL_MAX_DN
  double max_acceleration_up_m_s2 = 4.0;          ///< MPC_ACC_UP_MAX
  double max_acceleration_down_m_s2 = 3.0;        ///< MPC_ACC_DOWN_MAX
  double max_yaw_rate_rad_s = 60.0 * kDeg;        ///< MPC_YAWRAUTO_MAX (yaw setpoint slew)
  double gravity_m_s2 = 9.81;
  /// Time from a new setpoint to the UAV accelerating at its limit [s]: the
  /// attitude loop (MC_ROLL_P 6.5 1/s, ~0.15 s to tilt) and the rotor lag
  /// (12.5 to 25 ms) of the sim's PX4-style cascade, rounded to 0.1 s. The
  /// reachability model lets the UAV coast at its current velocity for this
  /// long before its time-optimal profile starts.
  double response_latency_s = 0.1;

  /// min(max_horizontal_acceleration, g tan(max_tilt)) [m/s^2].
  double horizontal_acceleration_m_s2() const;
  /// Throws intercept::Error naming the first invalid field and its value.
  void validate() const;
};

}  // namespace intercept::planning
