#include "intercept/sim/quadrotor.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

#include "intercept/prediction/error.hpp"

namespace intercept::sim {
namespace {

[[noreturn]] void fail(const char* field, const std::string& value, const char* rule) {
  std::ostringstream out;
  out << "quadrotor: " << field << " must be " << rule << ", got " << value;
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

void require_positive(const char* field, double value) {
  if (!(value > 0.0) || !std::isfinite(value)) fail(field, str(value), "finite and > 0");
}

// Rotor layout (see the header): body x, y of each rotor in units of a = arm / sqrt(2),
// and the sign of its yaw reaction torque.
constexpr double kRotorX[4] = {1.0, -1.0, 1.0, -1.0};
constexpr double kRotorY[4] = {-1.0, 1.0, 1.0, -1.0};
constexpr double kRotorYaw[4] = {-1.0, -1.0, 1.0, 1.0};

}  // namespace

void QuadrotorParams::validate() const {
  require_positive("mass_kg", mass_kg);
  if (!inertia_kg_m2.allFinite() || !(inertia_kg_m2.minCoeff() > 0.0)) {
    fail("inertia_kg_m2", str(inertia_kg_m2), "finite and > 0 on every axis");
  }
  // Principal moments of a real body obey the triangle inequality.
  const Eigen::Vector3d& j = inertia_kg_m2;
  if (j.x() + j.y() < j.z() || j.y() + j.z() < j.x() || j.z() + j.x() < j.y()) {
    fail("inertia_kg_m2", str(inertia_kg_m2), "physical (each moment <= the sum of the others)");
  }
  require_positive("arm_length_m", arm_length_m);
  require_positive("motor_constant", motor_constant);
  require_positive("moment_constant_m", moment_constant_m);
  require_positive("motor_time_constant_up_s", motor_time_constant_up_s);
  require_positive("motor_time_constant_down_s", motor_time_constant_down_s);
  require_positive("max_rotor_speed_rad_s", max_rotor_speed_rad_s);
  if (!linear_drag_n_s_m.allFinite() || linear_drag_n_s_m.minCoeff() < 0.0) {
    fail("linear_drag_n_s_m", str(linear_drag_n_s_m), "finite and >= 0 on every axis");
  }
  if (!(gravity_m_s2 >= 0.0) || !std::isfinite(gravity_m_s2)) {
    fail("gravity_m_s2", str(gravity_m_s2), "finite and >= 0");
  }
  require_positive("max_substep_s", max_substep_s);
}

double QuadrotorParams::max_rotor_thrust_n() const {
  return motor_constant * max_rotor_speed_rad_s * max_rotor_speed_rad_s;
}

double QuadrotorParams::hover_rotor_speed() const {
  return std::sqrt(mass_kg * gravity_m_s2 / (4.0 * motor_constant));
}

Eigen::Matrix4d QuadrotorParams::allocation() const {
  const double a = arm_length_m / std::sqrt(2.0);
  Eigen::Matrix4d b;
  for (int i = 0; i < 4; ++i) {
    b(0, i) = 1.0;
    b(1, i) = a * kRotorY[i];
    b(2, i) = -a * kRotorX[i];
    b(3, i) = moment_constant_m * kRotorYaw[i];
  }
  return b;
}

struct Quadrotor::Derivative {
  Eigen::Vector3d dv;
  Eigen::Vector4d dq;
  Eigen::Vector3d dw;
};

Quadrotor::Quadrotor() : Quadrotor(QuadrotorParams::iris()) {}

Quadrotor::Quadrotor(const QuadrotorParams& params, const QuadrotorState& initial)
    : params_(params) {
  params_.validate();
  allocation_ = params_.allocation();
  inertia_inv_ = params_.inertia_kg_m2.cwiseInverse();
  inverse_mass_ = 1.0 / params_.mass_kg;
  const Eigen::Vector3d& drag = params_.linear_drag_n_s_m;
  drag_axisymmetric_ = drag.x() == drag.y();
  drag_xy_ = drag.x();
  drag_z_excess_ = drag.z() - drag.x();
  gravity_world_ = Eigen::Vector3d(0.0, 0.0, -params_.gravity_m_s2);
  set_state(initial);
}

void Quadrotor::set_state(const QuadrotorState& state) {
  if (!state.p_world.allFinite() || !state.v_world.allFinite() ||
      !state.q_world_body.coeffs().allFinite() || !state.w_body.allFinite() ||
      !state.rotor_speed.allFinite()) {
    throw Error("quadrotor: set_state: the state must be finite");
  }
  const double norm = state.q_world_body.norm();
  if (!(norm > 1e-9)) throw Error("quadrotor: set_state: q_world_body must not be zero");
  state_ = state;
  state_.q_world_body.coeffs() /= norm;
  state_.rotor_speed = state_.rotor_speed.cwiseMax(0.0).cwiseMin(params_.max_rotor_speed_rad_s);
}

Eigen::Vector4d Quadrotor::wrench(const Eigen::Vector4d& rotor_speed) const {
  return allocation_ * (params_.motor_constant * rotor_speed.cwiseAbs2());
}

Quadrotor::Derivative Quadrotor::derivative(const Eigen::Vector3d& v, const Eigen::Vector4d& q,
                                            const Eigen::Vector3d& w,
                                            const Eigen::Vector4d& wrench) const {
  // Stage quaternions are unit only to O(h^4); the field is smooth off the unit
  // sphere and exact on it, so RK4 keeps its order.
  const double x = q[0], y = q[1], z = q[2], s = q[3];
  const Eigen::Vector3d e_z(2.0 * (x * z + s * y), 2.0 * (y * z - s * x),
                            1.0 - 2.0 * (x * x + y * y));  // body z axis, world frame
  Eigen::Vector3d force;                                   // thrust + drag, world [N]
  if (drag_axisymmetric_) {
    // R diag(d, d, d_z) R^T v = d v + (d_z - d) (e_z . v) e_z
    force = (wrench[0] - drag_z_excess_ * e_z.dot(v)) * e_z - drag_xy_ * v;
  } else {
    Eigen::Matrix3d r;
    r << 1 - 2 * (y * y + z * z), 2 * (x * y - s * z), e_z.x(),  //
        2 * (x * y + s * z), 1 - 2 * (x * x + z * z), e_z.y(),   //
        2 * (x * z - s * y), 2 * (y * z + s * x), e_z.z();
    const Eigen::Vector3d drag_body = params_.linear_drag_n_s_m.cwiseProduct(r.transpose() * v);
    force = wrench[0] * e_z - r * drag_body;
  }
  Derivative d;
  d.dv = force * inverse_mass_ + gravity_world_;
  // dq/dt = 1/2 q (x) (0, w): vector part s w + q_v x w, scalar part -q_v . w.
  d.dq = 0.5 * Eigen::Vector4d(s * w.x() + y * w.z() - z * w.y(), s * w.y() + z * w.x() - x * w.z(),
                               s * w.z() + x * w.y() - y * w.x(),
                               -(x * w.x() + y * w.y() + z * w.z()));
  const Eigen::Vector3d jw = params_.inertia_kg_m2.cwiseProduct(w);
  d.dw = inertia_inv_.cwiseProduct(wrench.tail<3>() - w.cross(jw));
  return d;
}

void Quadrotor::cache_substep(double dt_s) {
  cached_dt_s_ = dt_s;
  const double count = std::ceil(dt_s / params_.max_substep_s - 1e-9);
  substeps_ = static_cast<int>(std::clamp(count, 1.0, 1e9));  // (1e9: no int overflow)
  h_s_ = dt_s / substeps_;
  decay_half_up_ = std::exp(-0.5 * h_s_ / params_.motor_time_constant_up_s);
  decay_half_down_ = std::exp(-0.5 * h_s_ / params_.motor_time_constant_down_s);
}

void Quadrotor::step(const Eigen::Vector4d& rotor_speed_command, double dt_s) {
  if (!(dt_s > 0.0) || !std::isfinite(dt_s)) return;
  if (dt_s != cached_dt_s_) cache_substep(dt_s);

  Eigen::Vector4d command;
  for (int i = 0; i < 4; ++i) {
    const double c = rotor_speed_command[i];
    command[i] = c > 0.0 ? std::min(c, params_.max_rotor_speed_rad_s) : 0.0;  // NaN -> 0
  }

  const double h = h_s_;
  const double kf = params_.motor_constant;
  Eigen::Vector3d p = state_.p_world;
  Eigen::Vector3d v = state_.v_world;
  Eigen::Vector4d q = state_.q_world_body.coeffs();
  Eigen::Vector3d w = state_.w_body;
  Eigen::Vector4d omega = state_.rotor_speed;

  for (int sub = 0; sub < substeps_; ++sub) {
    // Exact motor response at the stage times 0, h/2, h.
    Eigen::Vector4d decay_half;
    for (int i = 0; i < 4; ++i) {
      decay_half[i] = command[i] > omega[i] ? decay_half_up_ : decay_half_down_;
    }
    const Eigen::Vector4d gap = omega - command;
    const Eigen::Vector4d omega_mid = command + gap.cwiseProduct(decay_half);
    const Eigen::Vector4d omega_end =
        command + gap.cwiseProduct(decay_half).cwiseProduct(decay_half);
    const Eigen::Vector4d u0 = allocation_ * (kf * omega.cwiseAbs2());
    const Eigen::Vector4d u_mid = allocation_ * (kf * omega_mid.cwiseAbs2());
    const Eigen::Vector4d u1 = allocation_ * (kf * omega_end.cwiseAbs2());

    const Derivative k1 = derivative(v, q, w, u0);
    const Eigen::Vector3d v2 = v + 0.5 * h * k1.dv;
    const Derivative k2 = derivative(v2, q + 0.5 * h * k1.dq, w + 0.5 * h * k1.dw, u_mid);
    const Eigen::Vector3d v3 = v + 0.5 * h * k2.dv;
    const Derivative k3 = derivative(v3, q + 0.5 * h * k2.dq, w + 0.5 * h * k2.dw, u_mid);
    const Eigen::Vector3d v4 = v + h * k3.dv;
    const Derivative k4 = derivative(v4, q + h * k3.dq, w + h * k3.dw, u1);

    const double h6 = h / 6.0;
    p += h6 * (v + 2.0 * v2 + 2.0 * v3 + v4);
    v += h6 * (k1.dv + 2.0 * k2.dv + 2.0 * k3.dv + k4.dv);
    q += h6 * (k1.dq + 2.0 * k2.dq + 2.0 * k3.dq + k4.dq);
    q.normalize();
    w += h6 * (k1.dw + 2.0 * k2.dw + 2.0 * k3.dw + k4.dw);
    // Snap a converged motor to its command (no denormal tail from the exponential).
    omega = ((omega_end - command).cwiseAbs().array() < 1e-9).select(command, omega_end);

    if (p.z() < 0.0) {  // ground contact
      p.z() = 0.0;
      if (v.z() < 0.0) v.z() = 0.0;
    }
  }

  state_.p_world = p;
  state_.v_world = v;
  state_.q_world_body.coeffs() = q;
  state_.w_body = w;
  state_.rotor_speed = omega;
}

Eigen::Vector3d Quadrotor::acceleration_world() const {
  const Derivative d = derivative(state_.v_world, state_.q_world_body.coeffs(), state_.w_body,
                                  wrench(state_.rotor_speed));
  Eigen::Vector3d a = d.dv;
  if (state_.p_world.z() <= 0.0 && state_.v_world.z() <= 0.0 && a.z() < 0.0) {
    a.z() = 0.0;  // resting on the ground
  }
  return a;
}

Eigen::Vector3d Quadrotor::specific_force_body() const {
  return state_.q_world_body.conjugate() * (acceleration_world() - gravity_world_);
}

Eigen::Vector3d Quadrotor::angular_acceleration_body() const {
  return derivative(state_.v_world, state_.q_world_body.coeffs(), state_.w_body,
                    wrench(state_.rotor_speed))
      .dw;
}

}  // namespace intercept::sim
