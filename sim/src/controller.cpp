#include "intercept/sim/controller.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <string>

#include "intercept/prediction/error.hpp"

namespace intercept::sim {
namespace {

constexpr double kPi = std::numbers::pi;

[[noreturn]] void fail(const char* field, const char* px4_name, const std::string& value,
                       const char* rule) {
  std::ostringstream out;
  out << "controller: " << field;
  if (px4_name[0] != '\0') out << " (" << px4_name << ")";
  out << " must be " << rule << ", got " << value;
  throw Error(out.str());
}

std::string str(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

std::string str(const Eigen::Vector3d& value) {
  std::ostringstream out;
  out << "(" << value.x() << ", " << value.y() << ", " << value.z() << ")";
  return out.str();
}

void require_positive(const char* field, const char* px4_name, double value) {
  if (!(value > 0.0) || !std::isfinite(value)) fail(field, px4_name, str(value), "finite and > 0");
}

void require_non_negative(const char* field, const char* px4_name, double value) {
  if (!(value >= 0.0) || !std::isfinite(value)) {
    fail(field, px4_name, str(value), "finite and >= 0");
  }
}

void require_non_negative(const char* field, const char* px4_name, const Eigen::Vector3d& value) {
  if (!value.allFinite() || value.minCoeff() < 0.0) {
    fail(field, px4_name, str(value), "finite and >= 0 on every axis");
  }
}

double wrap_pi(double angle) {
  if (angle > kPi || angle < -kPi) angle = std::remainder(angle, 2.0 * kPi);
  return angle;
}

// PX4 ControlMath::constrainXY: v0 + v1 limited to norm `max`, v0 (the
// position term) first: if v0 alone exceeds `max` it is scaled; otherwise the
// largest s in [0, 1] with |v0 + s v1| = max.
Eigen::Vector2d constrain_xy(const Eigen::Vector2d& v0, const Eigen::Vector2d& v1, double max) {
  const Eigen::Vector2d sum = v0 + v1;
  if (sum.squaredNorm() <= max * max) return sum;
  const double n0 = v0.norm();
  if (n0 >= max) return v0 * (max / n0);
  const double a = v1.squaredNorm();  // > 0 here
  const double b = 2.0 * v0.dot(v1);
  const double c = n0 * n0 - max * max;  // < 0
  const double s = (-b + std::sqrt(b * b - 4.0 * a * c)) / (2.0 * a);
  return v0 + s * v1;
}

// The shortest rotation taking unit vector a onto unit vector b; false if they are opposite.
bool two_vector_rotation(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                         Eigen::Quaterniond* out) {
  const double c = a.dot(b);
  if (c < -1.0 + 1e-9) return false;
  const Eigen::Vector3d axis = a.cross(b);
  Eigen::Quaterniond q(1.0 + c, axis.x(), axis.y(), axis.z());
  q.normalize();
  *out = q;
  return true;
}

Eigen::Quaterniond canonical(const Eigen::Quaterniond& q) {
  return q.w() < 0.0 ? Eigen::Quaterniond(-q.coeffs()) : q;
}

// Columns of the rotation matrix of a unit quaternion: the body axes in the world.
Eigen::Vector3d axis_x(const Eigen::Quaterniond& q) {
  const double x = q.x(), y = q.y(), z = q.z(), w = q.w();
  return {1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + w * z), 2.0 * (x * z - w * y)};
}

Eigen::Vector3d axis_z(const Eigen::Quaterniond& q) {
  const double x = q.x(), y = q.y(), z = q.z(), w = q.w();
  return {2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y)};
}

// Last row of the rotation matrix: the world z axis in the body frame.
Eigen::Vector3d world_z_in_body(const Eigen::Quaterniond& q) {
  const double x = q.x(), y = q.y(), z = q.z(), w = q.w();
  return {2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)};
}

// Heading of the body x axis in the world xy plane.
double yaw_of(const Eigen::Quaterniond& q) {
  const Eigen::Vector3d x = axis_x(q);
  return std::atan2(x.y(), x.x());
}

}  // namespace

void ControllerParams::validate() const {
  require_positive("xy_p", "MPC_XY_P", xy_p);
  require_positive("z_p", "MPC_Z_P", z_p);
  require_positive("xy_vel_p_acc", "MPC_XY_VEL_P_ACC", xy_vel_p_acc);
  require_non_negative("xy_vel_i_acc", "MPC_XY_VEL_I_ACC", xy_vel_i_acc);
  require_non_negative("xy_vel_d_acc", "MPC_XY_VEL_D_ACC", xy_vel_d_acc);
  require_positive("z_vel_p_acc", "MPC_Z_VEL_P_ACC", z_vel_p_acc);
  require_non_negative("z_vel_i_acc", "MPC_Z_VEL_I_ACC", z_vel_i_acc);
  require_non_negative("z_vel_d_acc", "MPC_Z_VEL_D_ACC", z_vel_d_acc);
  require_positive("vel_deriv_cutoff_hz", "MPC_VELD_LP", vel_deriv_cutoff_hz);
  require_positive("xy_vel_max_m_s", "MPC_XY_VEL_MAX", xy_vel_max_m_s);
  require_positive("z_vel_max_up_m_s", "MPC_Z_VEL_MAX_UP", z_vel_max_up_m_s);
  require_positive("z_vel_max_dn_m_s", "MPC_Z_VEL_MAX_DN", z_vel_max_dn_m_s);
  require_positive("acc_hor_max_m_s2", "MPC_ACC_HOR_MAX", acc_hor_max_m_s2);
  require_positive("acc_up_max_m_s2", "MPC_ACC_UP_MAX", acc_up_max_m_s2);
  require_positive("acc_down_max_m_s2", "MPC_ACC_DOWN_MAX", acc_down_max_m_s2);
  if (!(tilt_max_air_rad > 0.0 && tilt_max_air_rad < 0.5 * kPi)) {
    fail("tilt_max_air_rad", "MPC_TILTMAX_AIR", str(tilt_max_air_rad), "in (0, pi/2)");
  }
  require_positive("yaw_rate_auto_max_rad_s", "MPC_YAWRAUTO_MAX", yaw_rate_auto_max_rad_s);
  if (!(thr_min >= 0.0 && thr_min < 1.0)) fail("thr_min", "MPC_THR_MIN", str(thr_min), "in [0, 1)");
  if (!(thr_max > thr_min && thr_max <= 1.0)) {
    fail("thr_max", "MPC_THR_MAX", str(thr_max), "in (thr_min, 1]");
  }
  if (!(thr_xy_marg >= 0.0 && thr_xy_marg < thr_max)) {
    fail("thr_xy_marg", "MPC_THR_XY_MARG", str(thr_xy_marg), "in [0, thr_max)");
  }
  require_positive("roll_p", "MC_ROLL_P", roll_p);
  require_positive("pitch_p", "MC_PITCH_P", pitch_p);
  require_positive("yaw_p", "MC_YAW_P", yaw_p);
  require_positive("roll_rate_max_rad_s", "MC_ROLLRATE_MAX", roll_rate_max_rad_s);
  require_positive("pitch_rate_max_rad_s", "MC_PITCHRATE_MAX", pitch_rate_max_rad_s);
  require_positive("yaw_rate_max_rad_s", "MC_YAWRATE_MAX", yaw_rate_max_rad_s);
  if (!rate_p_n_m_s.allFinite() || !(rate_p_n_m_s.minCoeff() > 0.0)) {
    fail("rate_p_n_m_s", "MC_*RATE_P", str(rate_p_n_m_s), "finite and > 0 on every axis");
  }
  require_non_negative("rate_i_n_m", "MC_*RATE_I", rate_i_n_m);
  require_non_negative("rate_d_n_m_s2", "MC_*RATE_D", rate_d_n_m_s2);
  require_non_negative("rate_int_lim_n_m", "MC_*R_INT_LIM", rate_int_lim_n_m);
  require_positive("rate_deriv_cutoff_hz", "MC_DTERM_CUTOFF", rate_deriv_cutoff_hz);
  if (!(outer_loop_divider >= 1)) {
    fail("outer_loop_divider", "", std::to_string(outer_loop_divider), ">= 1");
  }
}

PositionController::PositionController()
    : PositionController(ControllerParams::px4_defaults(), QuadrotorParams::iris()) {}

PositionController::PositionController(const ControllerParams& params,
                                       const QuadrotorParams& vehicle)
    : params_(params), vehicle_(vehicle) {
  params_.validate();
  vehicle_.validate();
  if (!(params_.acc_down_max_m_s2 < vehicle_.gravity_m_s2)) {
    fail("acc_down_max_m_s2", "MPC_ACC_DOWN_MAX", str(params_.acc_down_max_m_s2),
         "< gravity_m_s2 of the vehicle");
  }
  mixer_ = vehicle_.allocation().fullPivLu().solve(Eigen::Matrix4d::Identity());
  rotor_thrust_max_n_ = vehicle_.max_rotor_thrust_n();
  inv_mass_ = 1.0 / vehicle_.mass_kg;
  inverse_motor_constant_ = 1.0 / vehicle_.motor_constant;
  const double full = 4.0 * rotor_thrust_max_n_;
  thrust_min_n_ = params_.thr_min * full;
  thrust_max_n_ = params_.thr_max * full;
  thrust_xy_margin_n_ = params_.thr_xy_marg * full;
  tan_tilt_max_ = std::tan(params_.tilt_max_air_rad);
  roll_pitch_p_ = 0.5 * (params_.roll_p + params_.pitch_p);
  yaw_weight_ = std::clamp(params_.yaw_p / roll_pitch_p_, 0.0, 1.0);
  QuadrotorState hover;
  reset(hover);
}

void PositionController::reset(const QuadrotorState& state) {
  if (!state.p_world.allFinite() || !state.v_world.allFinite() || !state.w_body.allFinite() ||
      !state.rotor_speed.allFinite() || !state.q_world_body.coeffs().allFinite() ||
      !(state.q_world_body.squaredNorm() > 1e-18)) {
    throw Error("controller: reset: the state must be finite with a non-zero quaternion");
  }
  const Eigen::Quaterniond q = state.q_world_body.normalized();
  const double yaw = yaw_of(q);
  setpoint_ = planning::Setpoint{};
  setpoint_.p_world = state.p_world;
  setpoint_.yaw_rad = yaw;
  yaw_slewed_rad_ = yaw;
  yaw_trig_rad_ = yaw;
  yaw_sin_ = std::sin(yaw);
  yaw_cos_ = std::cos(yaw);
  vel_int_.setZero();
  vel_prev_ = state.v_world;
  vel_dot_.setZero();
  rate_int_.setZero();
  rate_prev_ = state.w_body;
  rate_dot_.setZero();
  updates_to_outer_ = 0;
  outer_elapsed_s_ = 0.0;
  w_sp_body_.setZero();
  collective_n_ = 0.0;
  last_ = ControllerDebug{};
  last_.yaw_sp_rad = yaw;
  last_.q_sp_world_body = q;
  last_.rotor_speed_command = state.rotor_speed;
}

void PositionController::cache_outer_filters(double dt_s) {
  cached_outer_dt_s_ = dt_s;
  inv_outer_dt_ = 1.0 / dt_s;
  vel_deriv_alpha_ = 1.0 - std::exp(-2.0 * kPi * params_.vel_deriv_cutoff_hz * dt_s);
}

void PositionController::cache_rate_filters(double dt_s) {
  cached_rate_dt_s_ = dt_s;
  inv_rate_dt_ = 1.0 / dt_s;
  rate_deriv_alpha_ = 1.0 - std::exp(-2.0 * kPi * params_.rate_deriv_cutoff_hz * dt_s);
}

Eigen::Vector4d PositionController::update(const QuadrotorState& odometry,
                                           const planning::Setpoint& setpoint, double dt_s) {
  last_.setpoint_ignored = !setpoint.finite();
  if (!last_.setpoint_ignored) setpoint_ = setpoint;
  const double q_norm2 = odometry.q_world_body.squaredNorm();
  last_.odometry_ignored = !(dt_s > 0.0) || !std::isfinite(dt_s) || !odometry.p_world.allFinite() ||
                           !odometry.v_world.allFinite() || !odometry.w_body.allFinite() ||
                           !(q_norm2 > 1e-18) || !std::isfinite(q_norm2);
  last_.outer_loop_ran = false;
  if (last_.odometry_ignored) return last_.rotor_speed_command;

  // Steps 1-5 on the first update after reset() and then every N-th, with
  // the time since their previous run as their time step.
  outer_elapsed_s_ += dt_s;
  if (updates_to_outer_ == 0) {
    update_outer(odometry, q_norm2, outer_elapsed_s_);
    outer_elapsed_s_ = 0.0;
    updates_to_outer_ = params_.outer_loop_divider;
    last_.outer_loop_ran = true;
  }
  --updates_to_outer_;

  // 6. Rate PID in the torque domain, on every update.
  if (dt_s != cached_rate_dt_s_) cache_rate_filters(dt_s);
  const ControllerParams& c = params_;
  const Eigen::Vector3d& w = odometry.w_body;
  rate_dot_ += rate_deriv_alpha_ * ((w - rate_prev_) * inv_rate_dt_ - rate_dot_);
  rate_prev_ = w;
  const Eigen::Vector3d w_error = w_sp_body_ - w;
  Eigen::Vector3d torque =
      c.rate_p_n_m_s.cwiseProduct(w_error) + rate_int_ - c.rate_d_n_m_s2.cwiseProduct(rate_dot_);
  if (c.gyroscopic_feedforward) torque += w.cross(vehicle_.inertia_kg_m2.cwiseProduct(w));

  // 7. Mixer, then the rate integrator (not pushed further into a saturation).
  const Eigen::Vector4d command = mix(collective_n_, torque);
  for (int i = 0; i < 3; ++i) {
    const bool saturated = i < 2 ? last_.mixer_rp_saturated : last_.mixer_yaw_saturated;
    if (saturated && w_error[i] * torque[i] > 0.0) continue;
    rate_int_[i] = std::clamp(rate_int_[i] + c.rate_i_n_m[i] * w_error[i] * dt_s,
                              -c.rate_int_lim_n_m[i], c.rate_int_lim_n_m[i]);
  }

  last_.torque_sp_body = torque;
  last_.rotor_speed_command = command;
  return command;
}

void PositionController::update_outer(const QuadrotorState& odometry, double q_norm2, double dt_s) {
  if (dt_s != cached_outer_dt_s_) cache_outer_filters(dt_s);
  const ControllerParams& c = params_;
  const double m = vehicle_.mass_kg;
  const double inv_dt = inv_outer_dt_;
  const double g = vehicle_.gravity_m_s2;

  // 1. Position P -> velocity setpoint, speed limits.
  const Eigen::Vector3d p_error = setpoint_.p_world - odometry.p_world;
  const Eigen::Vector2d v_pos_xy = c.xy_p * p_error.head<2>();
  Eigen::Vector3d v_sp;
  v_sp.head<2>() = constrain_xy(v_pos_xy, setpoint_.v_world.head<2>(), c.xy_vel_max_m_s);
  v_sp.z() = std::clamp(c.z_p * p_error.z() + setpoint_.v_world.z(), -c.z_vel_max_dn_m_s,
                        c.z_vel_max_up_m_s);

  // 2. Velocity PID -> acceleration setpoint, acceleration limits.
  vel_dot_ += vel_deriv_alpha_ * ((odometry.v_world - vel_prev_) * inv_dt - vel_dot_);
  vel_prev_ = odometry.v_world;
  Eigen::Vector3d v_error = v_sp - odometry.v_world;
  const Eigen::Vector3d kp(c.xy_vel_p_acc, c.xy_vel_p_acc, c.z_vel_p_acc);
  const Eigen::Vector3d ki(c.xy_vel_i_acc, c.xy_vel_i_acc, c.z_vel_i_acc);
  const Eigen::Vector3d kd(c.xy_vel_d_acc, c.xy_vel_d_acc, c.z_vel_d_acc);
  const Eigen::Vector3d a_demand =
      kp.cwiseProduct(v_error) + vel_int_ - kd.cwiseProduct(vel_dot_) + setpoint_.a_world;
  Eigen::Vector3d a_sp = a_demand;
  const double a_xy2 = a_sp.head<2>().squaredNorm();
  if (a_xy2 > c.acc_hor_max_m_s2 * c.acc_hor_max_m_s2) {
    a_sp.head<2>() *= c.acc_hor_max_m_s2 / std::sqrt(a_xy2);
  }
  a_sp.z() = std::clamp(a_sp.z(), -c.acc_down_max_m_s2, c.acc_up_max_m_s2);

  // 3. Thrust vector: tilt limit with vertical priority, collective limits.
  Eigen::Vector3d thrust = m * a_sp;
  thrust.z() += m * g;  // > 0: acc_down_max < g
  double thrust_xy = thrust.head<2>().norm();
  const double tilt_xy_max = tan_tilt_max_ * thrust.z();
  if (thrust_xy > tilt_xy_max) {
    thrust.head<2>() *= tilt_xy_max / thrust_xy;
    thrust_xy = tilt_xy_max;
  }
  if (thrust.squaredNorm() < thrust_min_n_ * thrust_min_n_) {
    const double scale = thrust_min_n_ / thrust.norm();
    thrust *= scale;
    thrust_xy *= scale;
  }
  const double xy_allocated = std::min(thrust_xy, thrust_xy_margin_n_);
  const double t_max2 = thrust_max_n_ * thrust_max_n_;
  if (thrust.z() * thrust.z() + xy_allocated * xy_allocated > t_max2) {
    thrust.z() = std::sqrt(t_max2 - xy_allocated * xy_allocated);
  }
  if (thrust_xy * thrust_xy + thrust.z() * thrust.z() > t_max2) {
    const double xy_left = std::sqrt(std::max(0.0, t_max2 - thrust.z() * thrust.z()));
    thrust.head<2>() *= xy_left / thrust_xy;
  }

  // Anti-windup: tracking on the horizontal integrator (PX4, Rundqwist 1990),
  // conditional integration on the vertical one.
  Eigen::Vector3d a_produced = thrust * inv_mass_;
  a_produced.z() -= g;
  const Eigen::Vector2d a_demand_xy = a_demand.head<2>();
  const Eigen::Vector2d a_limited_xy =
      a_demand_xy.squaredNorm() > a_produced.head<2>().squaredNorm()
          ? Eigen::Vector2d(a_produced.head<2>())
          : a_demand_xy;
  v_error.head<2>() -= (2.0 / c.xy_vel_p_acc) * (a_demand_xy - a_limited_xy);
  constexpr double kTol = 1e-9;
  if ((a_demand.z() > a_produced.z() + kTol && v_error.z() > 0.0) ||
      (a_demand.z() < a_produced.z() - kTol && v_error.z() < 0.0)) {
    v_error.z() = 0.0;
  }
  vel_int_ += ki.cwiseProduct(v_error) * dt_s;
  vel_int_.z() = std::clamp(vel_int_.z(), -g, g);
  const double int_xy2 = vel_int_.head<2>().squaredNorm();
  if (int_xy2 > g * g) vel_int_.head<2>() *= g / std::sqrt(int_xy2);

  // 4. Attitude setpoint: body z along the thrust, body x from the slewed yaw.
  const double yaw_step =
      std::clamp(wrap_pi(setpoint_.yaw_rad - yaw_slewed_rad_), -c.yaw_rate_auto_max_rad_s * dt_s,
                 c.yaw_rate_auto_max_rad_s * dt_s);
  yaw_slewed_rad_ = wrap_pi(yaw_slewed_rad_ + yaw_step);
  if (yaw_slewed_rad_ != yaw_trig_rad_) {  // sin/cos only when the yaw setpoint moves
    yaw_trig_rad_ = yaw_slewed_rad_;
    yaw_sin_ = std::sin(yaw_slewed_rad_);
    yaw_cos_ = std::cos(yaw_slewed_rad_);
  }
  const double collective = thrust.norm();
  const Eigen::Vector3d body_z = thrust * (1.0 / collective);  // body_z.z() > 0
  const Eigen::Vector3d body_x =
      Eigen::Vector3d(-yaw_sin_, yaw_cos_, 0.0).cross(body_z).normalized();

  // 5. Attitude P: reduced attitude (thrust direction) first, then yaw at
  // weight yaw_p / roll_pitch_p (PX4 AttitudeControl::update).
  const Eigen::Quaterniond q(
      Eigen::Vector4d(odometry.q_world_body.coeffs() * (1.0 / std::sqrt(q_norm2))));
  Eigen::Quaterniond q_tilt;
  Eigen::Quaterniond q_sp;
  Eigen::Quaterniond qd;
  if (two_vector_rotation(axis_z(q), body_z, &q_tilt)) {
    // qd_red: the current attitude tilted onto the desired thrust direction; the
    // full setpoint differs from it by a rotation theta about body_z.
    const Eigen::Quaterniond qd_red = q_tilt * q;
    const Eigen::Vector3d x_red = axis_x(qd_red);
    const double cos_theta = x_red.dot(body_x);
    const double sin_theta = x_red.cross(body_x).dot(body_z);
    // Rotation theta about z: (1 + cos, 0, 0, sin) / |.| = (cos(theta/2), 0, 0, sin(theta/2)).
    const double half_norm2 = (1.0 + cos_theta) * (1.0 + cos_theta) + sin_theta * sin_theta;
    if (half_norm2 > 1e-24) {
      const double k = 1.0 / std::sqrt(half_norm2);
      q_sp = qd_red * Eigen::Quaterniond((1.0 + cos_theta) * k, 0.0, 0.0, sin_theta * k);
    } else {
      q_sp = qd_red * Eigen::Quaterniond(0.0, 0.0, 0.0, 1.0);
    }
    const double half = 0.5 * yaw_weight_ * std::atan2(sin_theta, cos_theta);
    qd = qd_red * Eigen::Quaterniond(std::cos(half), 0.0, 0.0, std::sin(half));
  } else {  // thrust opposite to the body z axis: full attitude control
    Eigen::Matrix3d r_sp;
    r_sp << body_x, body_z.cross(body_x), body_z;
    q_sp = Eigen::Quaterniond(r_sp);
    qd = q_sp;
  }
  const Eigen::Quaterniond q_error = canonical(q.conjugate() * qd);
  Eigen::Vector3d w_sp = 2.0 * q_error.vec();
  w_sp.x() *= c.roll_p;
  w_sp.y() *= c.pitch_p;
  w_sp.z() *= roll_pitch_p_;
  if (c.yaw_rate_feedforward) w_sp += world_z_in_body(q) * (yaw_step * inv_dt);
  w_sp.x() = std::clamp(w_sp.x(), -c.roll_rate_max_rad_s, c.roll_rate_max_rad_s);
  w_sp.y() = std::clamp(w_sp.y(), -c.pitch_rate_max_rad_s, c.pitch_rate_max_rad_s);
  w_sp.z() = std::clamp(w_sp.z(), -c.yaw_rate_max_rad_s, c.yaw_rate_max_rad_s);
  w_sp_body_ = w_sp;
  collective_n_ = collective;

  last_.v_sp_world = v_sp;
  last_.a_sp_world = a_sp;
  last_.a_produced_world = a_produced;
  last_.thrust_sp_world = thrust;
  last_.collective_thrust_n = collective;
  last_.yaw_sp_rad = yaw_slewed_rad_;
  last_.q_sp_world_body = q_sp;
  last_.w_sp_body = w_sp;
}

Eigen::Vector4d PositionController::mix(double collective_n, const Eigen::Vector3d& torque_n_m) {
  const double f_max = rotor_thrust_max_n_;
  // Roll/pitch part (sums to zero over the rotors).
  Eigen::Vector4d f_rp = mixer_.col(1) * torque_n_m.x() + mixer_.col(2) * torque_n_m.y();
  const double range = f_rp.maxCoeff() - f_rp.minCoeff();
  last_.mixer_rp_saturated = range > f_max;
  if (last_.mixer_rp_saturated) f_rp *= f_max / range;
  // Collective: as asked, shifted so that every rotor fits (mixer_.col(0) = 1/4 each).
  const double per_rotor =
      std::clamp(collective_n * mixer_(0, 0), -f_rp.minCoeff(), f_max - f_rp.maxCoeff());
  Eigen::Vector4d f = f_rp.array() + per_rotor;
  // Yaw last, scaled to what the rotors have left.
  const Eigen::Vector4d f_yaw = mixer_.col(3) * torque_n_m.z();
  const Eigen::Vector4d f_full = f + f_yaw;
  last_.mixer_yaw_saturated = f_full.minCoeff() < 0.0 || f_full.maxCoeff() > f_max;
  if (!last_.mixer_yaw_saturated) return (f_full * inverse_motor_constant_).cwiseSqrt();
  double scale = 1.0;
  for (int i = 0; i < 4; ++i) {
    if (f_yaw[i] > 0.0) {
      scale = std::min(scale, (f_max - f[i]) / f_yaw[i]);
    } else if (f_yaw[i] < 0.0) {
      scale = std::min(scale, -f[i] / f_yaw[i]);
    }
  }
  f += std::max(scale, 0.0) * f_yaw;
  return (f.cwiseMax(0.0) * inverse_motor_constant_).cwiseSqrt();
}

}  // namespace intercept::sim
