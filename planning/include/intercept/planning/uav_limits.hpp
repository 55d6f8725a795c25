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
  /// Linear drag per unit mass c [1/s]: the airframe's drag force -c m v (world frame, every
  /// axis; the sim's QuadrotorParams::linear_drag_n_s_m / mass_kg = 0.2 / 1.535 = 0.13 1/s,
  /// 0.52 m/s^2 at 4 m/s). 0: no drag. >= 0.
  double linear_drag_per_s = 0.2 / 1.535;
  /// The collective thrust's limit per unit mass [m/s^2]: MPC_THR_MAX times the full thrust
  /// over the mass (the sim's Iris: 4 x 5.84e-6 x 1100^2 / 1.535 = 18.41).
  double max_thrust_acceleration_m_s2 = 4.0 * 5.84e-6 * 1100.0 * 1100.0 / 1.535;
  /// Time from a new setpoint to the UAV accelerating [s]: the attitude loop
  /// (MC_ROLL_P 6.5 1/s, a time constant of 0.154 s to tilt) and the rotor lag (12.5 to
  /// 25 ms) of the sim's PX4-style cascade. The reachability model lets the UAV coast at
  /// its current velocity for this long before its time-optimal profile starts.
  /// ReferenceTracker's reference waits PlannerConfig::feedforward_start_latency_s (0.15 s);
  /// 0.12 here keeps the closed loop's arrival within [0.80, 1.02] of the model's time
  /// (tests/integration/test_reach_model.cpp), where 0.15 leaves it 0.77-0.98 but places
  /// one recorded replay flight fewer.
  double response_latency_s = 0.12;

  /// The horizontal acceleration the model uses [m/s^2]: min(max_horizontal_acceleration,
  /// tan(max_tilt) (g - max_acceleration_down)), the tilt limit even while accelerating down
  /// at full rate (5 at the defaults: MPC_ACC_HOR_MAX binds).
  double horizontal_acceleration_m_s2() const;
  /// The upward acceleration the model uses [m/s^2]: min(max_acceleration_up,
  /// sqrt(A^2 - a_xy^2) - g), A = max_thrust_acceleration, a_xy the horizontal one above, so
  /// that both fit in one thrust vector (4 at the defaults).
  double vertical_acceleration_up_m_s2() const;
  /// Throws intercept::Error naming the first invalid field and its value.
  void validate() const;
};

}  // namespace intercept::planning
