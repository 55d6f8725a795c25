#pragma once
// One-step integrators for the autonomous flight ODE  p' = v,  v' = a(v).
//
// `accel` is any callable v -> a(v) (FlightModel::acceleration bound to its
// spin, or a lambda carrying an estimated k). All steps are templated on the
// scalar so that ceres::Jet and Eigen::AutoDiffScalar pass through.
//
//   paper-euler  the seed paper's Eq. 6, exactly: p += v dt + a dt^2 / 2, then
//                v += a dt, with a evaluated at the start of the step. Exact for
//                constant acceleration, first order in v with drag.
//   rk4          classical Runge-Kutta, 4th order.
//   rk45         Dormand-Prince 5(4) with an embedded error estimate; the
//                adaptive step control lives in Predictor.

#include <Eigen/Core>

#include <string>

namespace intercept::prediction {

enum class IntegratorKind { kPaperEuler, kRk4, kRk45 };

/// "paper-euler", "rk4" or "rk45"; throws intercept::Error naming the text otherwise.
IntegratorKind parse_integrator(const std::string& name);
std::string to_string(IntegratorKind kind);

/// The paper's Eq. 6 step from (p, v) with a = a(v) already known.
template <typename T>
void paper_euler_step_from(Eigen::Matrix<T, 3, 1>& p, Eigen::Matrix<T, 3, 1>& v,
                           const Eigen::Matrix<T, 3, 1>& a, double dt) {
  p += v * T(dt) + a * T(0.5 * dt * dt);
  v += a * T(dt);
}

template <typename T, typename Accel>
void paper_euler_step(Eigen::Matrix<T, 3, 1>& p, Eigen::Matrix<T, 3, 1>& v, double dt,
                      const Accel& accel) {
  const Eigen::Matrix<T, 3, 1> a = accel(v);
  paper_euler_step_from(p, v, a, dt);
}

/// Classical RK4 step from (p, v) with a1 = a(v) already known (the previous
/// step's end: saves one of five evaluations in a loop).
template <typename T, typename Accel>
void rk4_step_from(Eigen::Matrix<T, 3, 1>& p, Eigen::Matrix<T, 3, 1>& v,
                   const Eigen::Matrix<T, 3, 1>& a1, double dt, const Accel& accel) {
  using V3 = Eigen::Matrix<T, 3, 1>;
  const V3 v2 = v + a1 * T(0.5 * dt);
  const V3 a2 = accel(v2);
  const V3 v3 = v + a2 * T(0.5 * dt);
  const V3 a3 = accel(v3);
  const V3 v4 = v + a3 * T(dt);
  const V3 a4 = accel(v4);
  p += (v + T(2.0) * (v2 + v3) + v4) * T(dt / 6.0);
  v += (a1 + T(2.0) * (a2 + a3) + a4) * T(dt / 6.0);
}

template <typename T, typename Accel>
void rk4_step(Eigen::Matrix<T, 3, 1>& p, Eigen::Matrix<T, 3, 1>& v, double dt, const Accel& accel) {
  const Eigen::Matrix<T, 3, 1> a1 = accel(v);
  rk4_step_from(p, v, a1, dt, accel);
}

/// One Dormand-Prince 5(4) step of size h from (p, v) with a0 = a(v) (first
/// same as last). Writes the 5th-order solution, a at its end, and the
/// difference between the 5th- and 4th-order solutions (the local error estimate).
template <typename T, typename Accel>
void dopri5_step(const Eigen::Matrix<T, 3, 1>& p, const Eigen::Matrix<T, 3, 1>& v,
                 const Eigen::Matrix<T, 3, 1>& a0, double h, const Accel& accel,
                 Eigen::Matrix<T, 3, 1>& p_out, Eigen::Matrix<T, 3, 1>& v_out,
                 Eigen::Matrix<T, 3, 1>& a_out, Eigen::Matrix<T, 3, 1>& error_p,
                 Eigen::Matrix<T, 3, 1>& error_v) {
  using V3 = Eigen::Matrix<T, 3, 1>;
  const V3& k1 = a0;
  const V3 v2 = v + T(h / 5.0) * k1;
  const V3 k2 = accel(v2);
  const V3 v3 = v + T(h) * (T(3.0 / 40.0) * k1 + T(9.0 / 40.0) * k2);
  const V3 k3 = accel(v3);
  const V3 v4 = v + T(h) * (T(44.0 / 45.0) * k1 - T(56.0 / 15.0) * k2 + T(32.0 / 9.0) * k3);
  const V3 k4 = accel(v4);
  const V3 v5 = v + T(h) * (T(19372.0 / 6561.0) * k1 - T(25360.0 / 2187.0) * k2 +
                            T(64448.0 / 6561.0) * k3 - T(212.0 / 729.0) * k4);
  const V3 k5 = accel(v5);
  const V3 v6 =
      v + T(h) * (T(9017.0 / 3168.0) * k1 - T(355.0 / 33.0) * k2 + T(46732.0 / 5247.0) * k3 +
                  T(49.0 / 176.0) * k4 - T(5103.0 / 18656.0) * k5);
  const V3 k6 = accel(v6);
  // 5th-order weights b; the p-stages are the stage velocities v_i (v1 = v).
  constexpr double b1 = 35.0 / 384.0, b3 = 500.0 / 1113.0, b4 = 125.0 / 192.0,
                   b5 = -2187.0 / 6784.0, b6 = 11.0 / 84.0;
  v_out = v + T(h) * (T(b1) * k1 + T(b3) * k3 + T(b4) * k4 + T(b5) * k5 + T(b6) * k6);
  p_out = p + T(h) * (T(b1) * v + T(b3) * v3 + T(b4) * v4 + T(b5) * v5 + T(b6) * v6);
  a_out = accel(v_out);  // k7, reused as a0 of the next step
  // e = b - b* (5th minus 4th order weights).
  constexpr double e1 = 71.0 / 57600.0, e3 = -71.0 / 16695.0, e4 = 71.0 / 1920.0,
                   e5 = -17253.0 / 339200.0, e6 = 22.0 / 525.0, e7 = -1.0 / 40.0;
  error_v = T(h) * (T(e1) * k1 + T(e3) * k3 + T(e4) * k4 + T(e5) * k5 + T(e6) * k6 + T(e7) * a_out);
  error_p = T(h) * (T(e1) * v + T(e3) * v3 + T(e4) * v4 + T(e5) * v5 + T(e6) * v6 + T(e7) * v_out);
}

}  // namespace intercept::prediction
