#pragma once
// PositionController: a PX4-style multicopter cascade (PX4 v1.14
// mc_pos_control PositionControl, mc_att_control AttitudeControl,
// mc_rate_control RateControl, control allocation) from an ENU position +
// yaw setpoint to the four rotor speed commands of the sim's Quadrotor.
//
// Frames and units: world ENU (z up), body FLU, SI units, angles in rad.
// (PX4 itself is NED/FRD; every sign below is the ENU/FLU translation.)
//
// Multi-rate, as PX4 (mc_rate_control runs on every gyro sample,
// mc_att_control and mc_pos_control on the slower attitude and position
// estimates): steps 1-5 (the outer loops) run on every outer_loop_divider-th
// update() (250 Hz with the default 4 at the sim's 1 kHz physics) with their
// own time step, the time since the previous outer run (4 dt); steps 6-7 (the
// rate loop and the mixer) run on every update() from the held rate setpoint and
// collective thrust. A divider of 1 runs the whole cascade on every call.
//
// The cascade:
//  1. position P:  v_sp = K_p (p_sp - p) + v_ff, the horizontal norm limited
//     to xy_vel_max giving the position term priority over the feed-forward
//     (PX4 ControlMath::constrainXY), the vertical to [-z_vel_max_dn, z_vel_max_up].
//  2. velocity PID: a_sp = K_v (v_sp - v) + I - K_d dv/dt + a_ff (derivative on the
//     measurement, low-passed), then |a_sp,xy| <= acc_hor_max and
//     a_sp,z in [-acc_down_max, acc_up_max].
//  3. thrust vector F = m (a_sp + g z_world) with vertical priority: the tilt
//     limit clips the horizontal part to F_z tan(tilt_max); the collective is at
//     least thr_min T_max; at most thr_max T_max, with the vertical part
//     first (keeping thr_xy_marg T_max for the horizontal part, PX4's
//     MPC_THR_XY_MARG). Anti-windup as PX4: tracking (gain 2 / K_v) on the
//     horizontal integrator, conditional integration on the vertical one.
//  4. attitude setpoint: body z along F, yaw from the setpoint yaw slewed at
//     yaw_rate_auto_max (ControlMath::bodyzToAttitude).
//  5. attitude P on the quaternion error with PX4's reduced-attitude-first
//     prioritisation (roll/pitch at full gain, yaw weighted by yaw_p / roll_pitch_p),
//     optionally the slew rate as yaw-rate feed-forward, per-axis rate limits.
//  6. rate PID in the torque domain: tau = K_p e_w + I - K_d dw/dt (+ w x J w).
//  7. X mixer (allocation of QuadrotorParams) with saturation handling in
//     priority order collective thrust/roll/pitch first, yaw last: roll/pitch
//     are scaled down only if they alone exceed a rotor's range, the
//     collective is shifted to fit, then yaw is scaled to what is left.
//  Rotor thrust -> speed: omega = sqrt(T_i / k_f) (the motor lag is not compensated).
//
// With the defaults on the Iris (tests/sim/test_controller.cpp): a 3 m
// horizontal step settles (5 cm, 0.1 m/s) in 6.5 s, 4.2x the bang-bang time,
// with 0.33 m overshoot from the velocity integrator, as PX4 itself does
// without its trajectory generator; feed v_world/a_world to follow a path.
// The default divider-4 path stays within 3 mm of the divider-1 one on that step
// (1.3 cm on the tilt-limited 20 m step).
//
// Cost: about 75 ns of CPU per update with the default divider 4 (rate loop and
// mixer every call, the rest every 4th), 175 ns with divider 1; no allocation,
// no virtual calls.
//
// The controller uses its own copy of the vehicle parameters (mass for the
// hover thrust, as PX4's MPC_THR_HOVER; inertia for the gyroscopic
// feed-forward; rotor layout and constants for the mixer), so a model mismatch
// is made by passing parameters different from the simulated body's.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <numbers>

#include "intercept/planning/setpoint.hpp"
#include "intercept/sim/quadrotor.hpp"

namespace intercept::sim {

struct ControllerParams {
  static constexpr double kDeg = std::numbers::pi / 180.0;

  // Loop rates.
  /// The outer loops (position, velocity, thrust and attitude setpoints,
  /// attitude P) run on every N-th update(); the rate loop and mixer on every
  /// one. 4 at a 1 kHz update rate is PX4's 250 Hz attitude/position rate; 1
  /// runs the whole cascade on every call. >= 1.
  int outer_loop_divider = 4;

  // Position and velocity control (PX4 mc_pos_control defaults).
  double xy_p = 0.95;         ///< MPC_XY_P [1/s]
  double z_p = 1.0;           ///< MPC_Z_P [1/s]
  double xy_vel_p_acc = 1.8;  ///< MPC_XY_VEL_P_ACC [1/s]
  double xy_vel_i_acc = 0.4;  ///< MPC_XY_VEL_I_ACC [1/s^2]
  double xy_vel_d_acc = 0.2;  ///< MPC_XY_VEL_D_ACC [-]
  double z_vel_p_acc = 4.0;   ///< MPC_Z_VEL_P_ACC
  double z_vel_i_acc = 2.0;   ///< MPC_Z_VEL_I_ACC
  double z_vel_d_acc = 0.0;   ///< MPC_Z_VEL_D_ACC
  /// Low-pass cutoff of the velocity derivative for the D term [Hz] (PX4's MPC_VELD_LP).
  double vel_deriv_cutoff_hz = 5.0;
  double xy_vel_max_m_s = 12.0;                  ///< MPC_XY_VEL_MAX
  double z_vel_max_up_m_s = 3.0;                 ///< MPC_Z_VEL_MAX_UP
  double z_vel_max_dn_m_s = 1.5;                 ///< MPC_Z_VEL_MAX_DN
  double acc_hor_max_m_s2 = 5.0;                 ///< MPC_ACC_HOR_MAX
  double acc_up_max_m_s2 = 4.0;                  ///< MPC_ACC_UP_MAX
  double acc_down_max_m_s2 = 3.0;                ///< MPC_ACC_DOWN_MAX (must stay below g)
  double tilt_max_air_rad = 45.0 * kDeg;         ///< MPC_TILTMAX_AIR, in (0, 90) deg
  double yaw_rate_auto_max_rad_s = 60.0 * kDeg;  ///< MPC_YAWRAUTO_MAX: yaw setpoint slew rate
  /// Collective thrust limits and horizontal margin as fractions of the
  /// vehicle's full thrust (4 k_f omega_max^2): MPC_THR_MIN, MPC_THR_MAX, MPC_THR_XY_MARG.
  double thr_min = 0.12;
  double thr_max = 1.0;
  double thr_xy_marg = 0.3;

  // Attitude control (PX4 mc_att_control defaults) [1/s].
  double roll_p = 6.5;                         ///< MC_ROLL_P
  double pitch_p = 6.5;                        ///< MC_PITCH_P
  double yaw_p = 2.8;                          ///< MC_YAW_P
  double roll_rate_max_rad_s = 220.0 * kDeg;   ///< MC_ROLLRATE_MAX
  double pitch_rate_max_rad_s = 220.0 * kDeg;  ///< MC_PITCHRATE_MAX
  double yaw_rate_max_rad_s = 200.0 * kDeg;    ///< MC_YAWRATE_MAX
  /// Feed the yaw slew rate forward as a yaw-rate setpoint (PX4's yawspeed
  /// setpoint). Off by default: the slewed yaw is then followed through the P
  /// loop alone (about 21 deg behind the slew at 60 deg/s) and the yaw rate
  /// never exceeds MPC_YAWRAUTO_MAX; with it the body's lag adds P action on
  /// top and a 90 deg step peaks at about 73 deg/s.
  bool yaw_rate_feedforward = false;

  // Rate control in the torque domain (body roll, pitch, yaw). PX4's gains are
  // normalised to its actuator range; these are torques for the Iris's inertia:
  // K_p / J = 20 1/s on roll and pitch (0.58 / 0.029125) and 9 1/s on yaw
  // (0.5 / 0.055225). With the first-order motor lag tau_m (12.5 ms up, 25 ms
  // down) the rate loop is J tau_m s^2 + J s + K_p: damping 1 / (2 sqrt(K_p tau_m / J))
  // = 0.7 to 1.0 on roll/pitch, about 3x faster than the attitude loop (6.5 1/s;
  // yaw 9 vs 2.8 1/s). Integral K_i / K_p = 0.5 1/s, no D term by default.
  Eigen::Vector3d rate_p_n_m_s = Eigen::Vector3d(0.58, 0.58, 0.5);  ///< [N m / (rad/s)]
  Eigen::Vector3d rate_i_n_m = Eigen::Vector3d(0.3, 0.3, 0.2);      ///< [N m / rad]
  Eigen::Vector3d rate_d_n_m_s2 = Eigen::Vector3d(0.0, 0.0, 0.0);   ///< [N m / (rad/s^2)]
  /// Rate integrator limits [N m] (PX4's MC_*R_INT_LIM).
  Eigen::Vector3d rate_int_lim_n_m = Eigen::Vector3d(0.3, 0.3, 0.1);
  /// Low-pass cutoff of the angular acceleration for the D term [Hz] (MC_DTERM_CUTOFF).
  double rate_deriv_cutoff_hz = 30.0;
  /// Add w x J w to the torque (cancels the gyroscopic term of Euler's equations).
  bool gyroscopic_feedforward = true;

  static ControllerParams px4_defaults() { return ControllerParams{}; }
  /// Throws intercept::Error naming the first invalid field (and its PX4 name) and value.
  void validate() const;
};

/// What the last update() computed, for tests and logs (world ENU / body FLU).
/// v_sp_world to w_sp_body come from the last outer-loop run (held between runs).
struct ControllerDebug {
  Eigen::Vector3d v_sp_world = Eigen::Vector3d::Zero();  ///< after the speed limits [m/s]
  /// After the acceleration limits; before the tilt/thrust limits [m/s^2].
  Eigen::Vector3d a_sp_world = Eigen::Vector3d::Zero();
  /// The acceleration the final thrust vector gives, F / m - g [m/s^2].
  Eigen::Vector3d a_produced_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d thrust_sp_world = Eigen::Vector3d::Zero();  ///< [N]
  double collective_thrust_n = 0.0;
  double yaw_sp_rad = 0.0;  ///< the slewed yaw setpoint
  Eigen::Quaterniond q_sp_world_body = Eigen::Quaterniond::Identity();
  Eigen::Vector3d w_sp_body = Eigen::Vector3d::Zero();            ///< after the rate limits [rad/s]
  Eigen::Vector3d torque_sp_body = Eigen::Vector3d::Zero();       ///< before the mixer [N m]
  Eigen::Vector4d rotor_speed_command = Eigen::Vector4d::Zero();  ///< [rad/s]
  bool setpoint_ignored = false;  ///< the last setpoint was not finite (the previous one kept)
  bool odometry_ignored = false;  ///< the last odometry or dt was unusable (last command repeated)
  bool outer_loop_ran = false;    ///< the outer loops ran on the last update
  bool mixer_rp_saturated = false;   ///< roll/pitch torque had to be scaled down
  bool mixer_yaw_saturated = false;  ///< yaw torque had to be scaled down
};

class PositionController {
 public:
  /// PX4 defaults for an Iris. Call reset() before the first update().
  PositionController();
  /// Throws intercept::Error if either parameter set is invalid (or acc_down_max >= g).
  PositionController(const ControllerParams& params, const QuadrotorParams& vehicle);

  /// Starts over at `state`: integrators and filters cleared, the setpoint
  /// set to hold the current position and yaw, the yaw slew started there.
  /// Throws intercept::Error for a non-finite state or a zero quaternion.
  void reset(const QuadrotorState& state);

  /// One control step: odometry (the full state, truth or noisy) and the
  /// setpoint in, rotor speed commands [rad/s] out. dt_s is the time since the
  /// last update. The outer loops run on the first update after reset() and
  /// then on every outer_loop_divider-th; the setpoint is taken on every call
  /// but acts at the next outer run. Never throws, never allocates. A
  /// non-finite setpoint is ignored (the previous one is kept); a non-finite
  /// odometry or a non-positive dt repeats the last command (and does not count
  /// towards the divider).
  Eigen::Vector4d update(const QuadrotorState& odometry, const planning::Setpoint& setpoint,
                         double dt_s);

  const ControllerDebug& last() const { return last_; }
  /// The setpoint in use (the last finite one).
  const planning::Setpoint& setpoint() const { return setpoint_; }
  const ControllerParams& params() const { return params_; }
  const QuadrotorParams& vehicle() const { return vehicle_; }

 private:
  // Steps 1-5: the rate setpoint and collective thrust from the outer loops.
  void update_outer(const QuadrotorState& odometry, double q_norm2, double dt_s);
  void cache_outer_filters(double dt_s);
  void cache_rate_filters(double dt_s);
  Eigen::Vector4d mix(double collective_n, const Eigen::Vector3d& torque_n_m);

  ControllerParams params_;
  QuadrotorParams vehicle_;
  // Derived constants.
  Eigen::Matrix4d mixer_;  // allocation^-1: (thrust, torque) -> rotor thrusts
  double rotor_thrust_max_n_ = 0.0;
  double inv_mass_ = 1.0;
  double inverse_motor_constant_ = 1.0;
  double thrust_min_n_ = 0.0;
  double thrust_max_n_ = 0.0;
  double thrust_xy_margin_n_ = 0.0;
  double tan_tilt_max_ = 1.0;
  double roll_pitch_p_ = 0.0;
  double yaw_weight_ = 0.0;
  // Per-dt filter coefficients of the outer loops and of the rate loop.
  double cached_outer_dt_s_ = -1.0;
  double inv_outer_dt_ = 1.0;
  double vel_deriv_alpha_ = 1.0;
  double cached_rate_dt_s_ = -1.0;
  double inv_rate_dt_ = 1.0;
  double rate_deriv_alpha_ = 1.0;
  // Controller state.
  int updates_to_outer_ = 0;      // updates before the next outer run (0: this one)
  double outer_elapsed_s_ = 0.0;  // time since the last outer run
  Eigen::Vector3d w_sp_body_ = Eigen::Vector3d::Zero();  // held rate setpoint
  double collective_n_ = 0.0;                            // held collective thrust
  planning::Setpoint setpoint_;
  double yaw_slewed_rad_ = 0.0;
  double yaw_trig_rad_ = 0.0;  // the yaw of yaw_sin_, yaw_cos_
  double yaw_sin_ = 0.0;
  double yaw_cos_ = 1.0;
  Eigen::Vector3d vel_int_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d vel_prev_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d vel_dot_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d rate_int_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d rate_prev_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d rate_dot_ = Eigen::Vector3d::Zero();
  ControllerDebug last_;
};

}  // namespace intercept::sim
