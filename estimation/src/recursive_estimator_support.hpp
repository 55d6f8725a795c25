#pragma once
// Private: pieces shared by the recursive estimators (paper-queue, ekf-*,
// ukf-drag):
//   - admission of a measurement before any estimator maths (finite, stale,
//     gap reset), the per-frame contract of Estimator::update;
//   - the flight model integrated with rk4 sub-steps;
//   - the exact discrete covariance of continuous white acceleration noise;
//   - the two-point initialisation of [p, v].
// World frame ENU, SI units.

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <optional>

#include "covariance_guard.hpp"
#include "intercept/estimation/measurement.hpp"
#include "intercept/prediction/integrator.hpp"

namespace intercept::estimation::detail {

/// What to do with a measurement, from its values and the time of the last
/// accepted one. Tested in this order: not finite, stale (t <= last), gap
/// (t - last > gap_reset_s), first of a track, continuation.
enum class Admission { kNotFinite, kStale, kGapRestart, kFirst, kContinue };

class MeasurementClock {
 public:
  Admission admit(const Measurement& measurement, double gap_reset_s) const {
    if (!is_admissible(measurement)) return Admission::kNotFinite;
    if (!started_) return Admission::kFirst;
    if (!(measurement.t_s > last_t_s_)) return Admission::kStale;
    if (measurement.t_s - last_t_s_ > gap_reset_s) return Admission::kGapRestart;
    return Admission::kContinue;
  }
  void accept(double t_s) {
    started_ = true;
    last_t_s_ = t_s;
  }
  void clear() { started_ = false; }
  double last_t_s() const { return last_t_s_; }

 private:
  bool started_ = false;
  double last_t_s_ = 0.0;
};

/// The status `admission` ends an update with, or nullopt to go on (kContinue).
/// kGapRestart and kFirst take the measurement as the first of a new track:
/// `start_track(measurement)` is called before returning kReset / kInitializing.
template <typename StartTrack>
std::optional<UpdateStatus> settle_admission(Admission admission, const Measurement& measurement,
                                             StartTrack&& start_track) {
  switch (admission) {
    case Admission::kNotFinite:
      return UpdateStatus::kNotFinite;
    case Admission::kStale:
      return UpdateStatus::kStale;
    case Admission::kGapRestart:
      start_track(measurement);
      return UpdateStatus::kReset;
    case Admission::kFirst:
      start_track(measurement);
      return UpdateStatus::kInitializing;
    case Admission::kContinue:
      break;
  }
  return std::nullopt;
}

/// B <- S^-1 B for a 3x3 symmetric positive-definite S = L L^T given its lower
/// Cholesky factor L: forward then back substitution per column (a solve, no
/// inverse formed; written out because Eigen's general triangular-solve path
/// costs more than the arithmetic at this size).
template <int Cols>
void cholesky_solve_in_place(const Eigen::Matrix3d& L, Eigen::Matrix<double, 3, Cols>& B) {
  const double inv00 = 1.0 / L(0, 0), inv11 = 1.0 / L(1, 1), inv22 = 1.0 / L(2, 2);
  for (int j = 0; j < B.cols(); ++j) {
    const double y0 = B(0, j) * inv00;
    const double y1 = (B(1, j) - L(1, 0) * y0) * inv11;
    const double y2 = (B(2, j) - L(2, 0) * y0 - L(2, 1) * y1) * inv22;
    const double x2 = y2 * inv22;
    const double x1 = (y1 - L(2, 1) * x2) * inv11;
    const double x0 = (y0 - L(1, 0) * x1 - L(2, 0) * x2) * inv00;
    B(0, j) = x0;
    B(1, j) = x1;
    B(2, j) = x2;
  }
}

/// Number of equal rk4 sub-steps no longer than max_substep_s covering dt
/// (at least 1; capped at 1e6 so a huge configured gap cannot hang a frame).
inline int substep_count(double dt_s, double max_substep_s) {
  const double steps = std::ceil(dt_s / max_substep_s - 1e-9);
  return static_cast<int>(std::clamp(steps, 1.0, 1e6));
}

/// p, v advanced by dt with `substeps` equal rk4 steps of accel(v). Templated
/// on the scalar so ceres::Jet gives the Jacobian of this very discrete step.
template <typename T, typename Accel>
void integrate_flight(Eigen::Matrix<T, 3, 1>& p, Eigen::Matrix<T, 3, 1>& v, double dt_s,
                      int substeps, const Accel& accel) {
  const double h = dt_s / substeps;
  for (int i = 0; i < substeps; ++i) prediction::rk4_step(p, v, h, accel);
}

/// Adds the exact discrete covariance of continuous white acceleration noise
/// of PSD q [m^2/s^3] per axis over dt to the [p (0..2), v (3..5)] blocks of P:
///   Q = q [dt^3/3 I, dt^2/2 I; dt^2/2 I, dt I].
template <typename Derived>
void add_white_acceleration_noise(Eigen::MatrixBase<Derived>& P, double q, double dt_s) {
  const double qpp = q * dt_s * dt_s * dt_s / 3.0;
  const double qpv = q * dt_s * dt_s / 2.0;
  const double qvv = q * dt_s;
  for (int i = 0; i < 3; ++i) {
    P(i, i) += qpp;
    P(i, i + 3) += qpv;
    P(i + 3, i) += qpv;
    P(i + 3, i + 3) += qvv;
  }
}

/// Lower-triangular L with L L^T = the white-acceleration Q above (6x6,
/// closed form per axis: [sqrt(q dt^3/3), 0; sqrt(3 q dt)/2, sqrt(q dt)/2]).
inline Eigen::Matrix<double, 6, 6> white_acceleration_noise_sqrt(double q, double dt_s) {
  Eigen::Matrix<double, 6, 6> L = Eigen::Matrix<double, 6, 6>::Zero();
  const double l11 = std::sqrt(q * dt_s * dt_s * dt_s / 3.0);
  const double l21 = std::sqrt(3.0 * q * dt_s) / 2.0;
  const double l22 = std::sqrt(q * dt_s) / 2.0;
  for (int i = 0; i < 3; ++i) {
    L(i, i) = l11;
    L(i + 3, i) = l21;
    L(i + 3, i + 3) = l22;
  }
  return L;
}

/// Two-point initialisation of [p, v] at the second measurement's time.
///   p = z2
///   v = (z2 - z1) / dt + a dt / 2     (exact for a constant acceleration a; the
///                                      caller's model gives a at the difference velocity)
///   P = J diag(R1, R2) J^T + [0, 0; 0, q dt / 3 I]  with J = [0, I; -I/dt, I/dt]
/// the exact covariance of that difference under white acceleration noise, and
/// then the velocity variance raised to at least initial_velocity_sigma^2 per
/// axis (a conservative start: the first detections of a throw are often worse
/// than their R says; after a few frames the data dominate).
struct TwoPointStart {
  Eigen::Vector3d p_world;
  Eigen::Vector3d v_world;
  Eigen::Matrix<double, 6, 6> covariance;
};

/// First guess of the velocity for the model's acceleration: (z2 - z1) / dt.
inline Eigen::Vector3d difference_velocity(const Measurement& first, const Measurement& second) {
  return (second.p_world - first.p_world) / (second.t_s - first.t_s);
}

inline TwoPointStart two_point_start(const Measurement& first, const Measurement& second,
                                     const Eigen::Vector3d& acceleration, double accel_noise_psd,
                                     double initial_velocity_sigma) {
  const double dt = second.t_s - first.t_s;
  const Eigen::Matrix3d R1 = 0.5 * (first.R + first.R.transpose());
  const Eigen::Matrix3d R2 = 0.5 * (second.R + second.R.transpose());
  TwoPointStart start;
  start.p_world = second.p_world;
  start.v_world = difference_velocity(first, second) + 0.5 * dt * acceleration;
  auto& P = start.covariance;
  P.topLeftCorner<3, 3>() = R2;
  P.topRightCorner<3, 3>() = R2 / dt;
  P.bottomLeftCorner<3, 3>() = R2 / dt;
  P.bottomRightCorner<3, 3>() = (R1 + R2) / (dt * dt);
  P.bottomRightCorner<3, 3>().diagonal().array() += accel_noise_psd * dt / 3.0;
  const double floor = initial_velocity_sigma * initial_velocity_sigma;
  for (int i = 3; i < 6; ++i) P(i, i) = std::max(P(i, i), floor);
  return start;
}

}  // namespace intercept::estimation::detail
