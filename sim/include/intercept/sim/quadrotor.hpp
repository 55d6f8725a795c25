#pragma once
// Quadrotor: the sim's 6-DoF rigid body with four rotors (a 3DR Iris as in
// PX4's Gazebo model by default; numbers in NOTES.md).
//
// Frames and units: world ENU (z up), body FLU (x forward, y left, z up),
// SI units, rotor speeds in rad/s. q_world_body rotates body vectors into
// the world: v_world = q_world_body * v_body.
//
// Equations of motion (Newton-Euler, rotors' own inertia neglected):
//   dp_world/dt = v_world
//   dv_world/dt = (R f_body) / m + (0, 0, -g)
//       f_body  = (0, 0, sum_i T_i) - D v_body,  D = diag(linear_drag), v_body = R^T v_world
//   dq/dt       = 1/2 q (x) (0, w_body)
//   dw_body/dt  = J^-1 (tau - w_body x J w_body)          (Euler, with the gyroscopic term)
//   T_i = k_f omega_i^2,  yaw torque of rotor i = s_i k_m T_i
//   domega_i/dt = (omega_cmd_i - omega_i) / tau_m, tau_m = tau_up if omega_cmd_i > omega_i else
//                 tau_down (first-order motor lag, separate up/down time constants)
//
// Rotors, X configuration in PX4's quad-X order, at (+-a, +-a, 0) with
// a = arm / sqrt(2) (body FLU):
//   0: front-right (+a, -a), spins CCW seen from above -> yaw torque s = -1
//   1: rear-left   (-a, +a), CCW                          s = -1
//   2: front-left  (+a, +a), CW                           s = +1
//   3: rear-right  (-a, -a), CW                           s = +1
// so roll torque = sum y_i T_i, pitch torque = -sum x_i T_i (allocation()).
//
// Integration (Flightmare's scheme): each step() is split into equal RK4
// sub-steps no longer than max_substep_s; within a sub-step the commanded
// rotor speed is held and the motor lag is solved exactly,
// omega(t) = cmd + (omega0 - cmd) exp(-t / tau_m), and the RK4 stages use
// the rotor speeds of that exact solution at their own times (a motor within
// 1e-9 rad/s of its command is set to it). The quaternion is renormalised
// after every sub-step.
//
// Ground contact (deliberately simple): the world plane z = 0 is solid. After
// every sub-step a body below it is put back on it and its downward velocity
// zeroed; the contact is frictionless, does not bounce and exerts no torque.
// acceleration_world() includes the contact (no downward acceleration while
// resting on the ground).
//
// Cost: fixed-size Eigen, no allocation, no virtual calls; one 1 ms step (one
// sub-step, four derivative evaluations) takes about 150 ns of CPU.

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace intercept::sim {

struct QuadrotorParams {
  double mass_kg = 1.535;
  /// Principal moments of inertia, body FLU axes [kg m^2].
  Eigen::Vector3d inertia_kg_m2 = Eigen::Vector3d(0.029125, 0.029125, 0.055225);
  /// Distance from the centre to each rotor [m] (X configuration).
  double arm_length_m = 0.25;
  /// k_f: thrust per rotor = k_f omega^2 [N / (rad/s)^2].
  double motor_constant = 5.84e-6;
  /// k_m: yaw torque per rotor = +-k_m * thrust [m].
  double moment_constant_m = 0.06;
  double motor_time_constant_up_s = 0.0125;
  double motor_time_constant_down_s = 0.025;
  double max_rotor_speed_rad_s = 1100.0;
  /// Linear body drag, force = -diag(linear_drag) v_body [N s/m]. 0.2 per
  /// axis: 2.4 N (1.6 m/s^2) at the 12 m/s speed limit, a mild damping next
  /// to the Iris's 28 N of thrust; set to zero for the conservation tests.
  Eigen::Vector3d linear_drag_n_s_m = Eigen::Vector3d::Constant(0.2);
  double gravity_m_s2 = 9.81;
  /// Longest RK4 sub-step [s] (Flightmare: 2.5 ms).
  double max_substep_s = 0.0025;

  /// The defaults above: PX4's Gazebo Iris.
  static QuadrotorParams iris() { return QuadrotorParams{}; }
  /// Throws intercept::Error naming the first invalid field and its value.
  void validate() const;

  /// Thrust of one rotor at full speed [N] (7.07 N for the Iris).
  double max_rotor_thrust_n() const;
  /// Rotor speed at which the four rotors carry the weight [rad/s] (803 for the Iris).
  double hover_rotor_speed() const;
  /// Maps rotor thrusts [N] (rotor order above) to (collective thrust [N],
  /// body torque [N m]); invertible for any valid parameters.
  Eigen::Matrix4d allocation() const;
};

struct QuadrotorState {
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();  ///< body origin = centre of mass [m]
  Eigen::Vector3d v_world = Eigen::Vector3d::Zero();  ///< [m/s]
  Eigen::Quaterniond q_world_body = Eigen::Quaterniond::Identity();
  Eigen::Vector3d w_body = Eigen::Vector3d::Zero();       ///< angular velocity [rad/s]
  Eigen::Vector4d rotor_speed = Eigen::Vector4d::Zero();  ///< [rad/s], rotor order above
};

class Quadrotor {
 public:
  /// An Iris at rest at the origin (on the ground).
  Quadrotor();
  /// Throws intercept::Error for invalid parameters or a bad initial state (see set_state()).
  explicit Quadrotor(const QuadrotorParams& params, const QuadrotorState& initial = {});

  /// Advances by dt_s [s] holding the rotor speed command [rad/s] (each entry
  /// clamped to [0, max_rotor_speed_rad_s], a non-finite entry read as 0).
  /// Never throws; a non-positive or non-finite dt_s does nothing.
  void step(const Eigen::Vector4d& rotor_speed_command, double dt_s);

  const QuadrotorState& state() const { return state_; }
  /// Throws intercept::Error for a non-finite state or a zero quaternion; the
  /// quaternion is normalised, rotor speeds clamped to [0, max].
  void set_state(const QuadrotorState& state);
  const QuadrotorParams& params() const { return params_; }
  double hover_rotor_speed() const { return params_.hover_rotor_speed(); }

  /// (collective thrust [N], body torque [N m]) of the given rotor speeds [rad/s].
  Eigen::Vector4d wrench(const Eigen::Vector4d& rotor_speed) const;

  // Derivatives at the current state (after the last step, with the current
  // rotor speeds): what tests and an IMU model read.
  /// dv_world/dt [m/s^2], including the ground contact.
  Eigen::Vector3d acceleration_world() const;
  /// Specific force in the body frame, R^T (dv_world/dt - g_world) [m/s^2]:
  /// what an accelerometer reads (+g up at hover).
  Eigen::Vector3d specific_force_body() const;
  /// dw_body/dt [rad/s^2].
  Eigen::Vector3d angular_acceleration_body() const;

 private:
  struct Derivative;
  Derivative derivative(const Eigen::Vector3d& v, const Eigen::Vector4d& q,
                        const Eigen::Vector3d& w, const Eigen::Vector4d& wrench) const;
  void cache_substep(double dt_s);

  QuadrotorParams params_;
  QuadrotorState state_;
  Eigen::Matrix4d allocation_;
  Eigen::Vector3d inertia_inv_;
  double inverse_mass_ = 1.0;
  // Drag diag(d, d, d_z) (equal x and y) has a cheaper world-frame form.
  bool drag_axisymmetric_ = true;
  double drag_xy_ = 0.0;
  double drag_z_excess_ = 0.0;
  Eigen::Vector3d gravity_world_;
  // Sub-step plan of the last dt (recomputed when dt changes).
  double cached_dt_s_ = -1.0;
  int substeps_ = 1;
  double h_s_ = 0.0;
  // exp(-h / (2 tau)) for the up and down motor time constants.
  double decay_half_up_ = 1.0;
  double decay_half_down_ = 1.0;
};

}  // namespace intercept::sim
