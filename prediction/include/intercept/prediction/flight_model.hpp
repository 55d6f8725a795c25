#pragma once
// Equations of motion of a ball in free flight, ENU world frame (z up).
//
//   dp_world/dt = v_world
//   dv_world/dt = a(v) = g - k(|v|) |v| v + c_M (w x v)
//
//   g    = (0, 0, -gravity_m_s2)                                  [m/s^2]
//   k    = rho Cd A / (2 m), the drag parameter of DragModel       [1/m]
//          (the vector form of the seed paper's Step 2; see NOTES: the paper's
//          angle decomposition is wrong, this is the correct one)
//   w    = spin of the ball, world frame, constant during flight   [rad/s]
//   c_M  = C_M rho A r / (2 m), the Magnus coefficient [1/rad]: lift
//          F_M = 1/2 rho C_M A r (w x v), i.e. a lift coefficient C_L = C_M r|w|/|v|
//          for spin perpendicular to v. C_M = 1 by default (c_M = 5.7e-3 for the
//          default ball); estimators fit w with c_M fixed, so only c_M w matters.
//
// All accelerations are templated on the scalar so that ceres::Jet and
// Eigen::AutoDiffScalar pass through (estimation fits through them).
//
// Speed: with Morrison drag, plain `double` evaluations at speeds in
// [1, 64) m/s read Cd(Re) Re / 24 from a cubic Hermite table of the exact
// correlation over |v|^2 (64 intervals per octave, no square root; relative
// error < 4e-10, checked by the tests); other speeds and every other scalar
// type evaluate Eq. 2 directly.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <bit>
#include <cmath>
#include <cstdint>
#include <memory>
#include <type_traits>
#include <vector>

#include "intercept/prediction/ball_parameters.hpp"
#include "intercept/prediction/drag_model.hpp"

namespace intercept::prediction {

template <typename T>
using Vector3 = Eigen::Matrix<T, 3, 1>;

class FlightModel {
 public:
  struct Options {
    BallParameters ball;
    AirParameters air;
    DragModel drag;
    /// C_M in c_M = C_M rho A r / (2 m); 0 disables the Magnus term.
    double magnus_lift_coefficient = 1.0;
    /// Throws intercept::Error naming the first invalid field.
    void validate() const;
  };

  /// The seed paper's ball and air with Morrison drag.
  FlightModel();
  /// Throws intercept::Error if the options are invalid.
  explicit FlightModel(const Options& options);

  const Options& options() const { return options_; }
  double gravity() const { return options_.air.gravity_m_s2; }
  /// c_M [1/rad].
  double magnus_coefficient() const { return magnus_coefficient_; }
  /// rho A / (2 m) [1/m]: k = drag_area_factor * Cd.
  double drag_area_factor() const { return drag_area_factor_; }
  /// Reynolds number per unit speed, D / nu [s/m].
  double reynolds_per_speed() const { return reynolds_per_speed_; }
  /// k(|v|) [1/m] of this model's drag; for kMorrison it depends on the speed [m/s].
  double drag_parameter(double speed_m_s) const;

  /// k(|v|) |v| [1/s] from |v|^2, finite and smooth down to |v| = 0.
  template <typename T>
  T drag_times_speed(const T& speed_squared) const;

  /// a(v) with this model's drag and spin w [rad/s], world frame.
  template <typename T>
  Vector3<T> acceleration(const Vector3<T>& v_world, const Vector3<T>& spin_world) const;

  /// a(v) with this model's drag and no spin.
  template <typename T>
  Vector3<T> acceleration(const Vector3<T>& v_world) const;

  /// a(v) with the drag parameter k [1/m] given explicitly (overrides the drag model),
  /// as used by estimators that carry k in their state.
  template <typename T>
  Vector3<T> acceleration_with_k(const Vector3<T>& v_world, const T& k,
                                 const Vector3<T>& spin_world) const;

 private:
  // Table of Cd Re / 24 over u = |v|^2 in [1, 4096) m^2/s^2 (1 to 64 m/s): 12
  // octaves of u, 64 cubic Hermite intervals each, indexed by the bits of u (no sqrt).
  static constexpr int kTableOctaves = 12;
  static constexpr int kTableIntervalsPerOctave = 64;  // = 2^6: the top 6 mantissa bits
  static constexpr double kTableMinSpeedSquared = 1.0;
  static constexpr double kTableMaxSpeedSquared = 4096.0;  // 2^kTableOctaves
  /// Cd(Re) Re / 24 at |v|^2 = u from the table; precondition: u in [1, 4096).
  double tabulated_morrison(double speed_squared) const;

  Options options_;
  // Interleaved (value, d/du) of Cd Re / 24 at u_i = 2^e (1 + j / 64), i = 64 e + j.
  std::shared_ptr<const std::vector<double>> morrison_table_;
  double drag_area_factor_ = 0.0;
  double reynolds_per_speed_ = 0.0;
  double stokes_factor_ = 0.0;  // drag_area_factor * 24 nu / D
  double constant_k_ = 0.0;     // k for kConstantCd and kDirectK
  double magnus_coefficient_ = 0.0;
};

// ---------------------------------------------------------------------------
template <typename T>
T FlightModel::drag_times_speed(const T& speed_squared) const {
  using std::sqrt;
  if (!(speed_squared > T(0))) {
    // The limit as |v| -> 0 (Stokes drag for Morrison, 0 otherwise), without the
    // sqrt, whose derivative is undefined at 0: keeps Jets finite and da/dv right.
    return T(options_.drag.kind == DragModel::Kind::kMorrison ? stokes_factor_ : 0.0);
  }
  if (options_.drag.kind == DragModel::Kind::kMorrison) {
    // k |v| = (rho A / 2m) Cd(Re) |v| = (rho A / 2m) (24 nu / D) [Cd Re / 24]
    if constexpr (std::is_same_v<T, double>) {
      if (speed_squared >= kTableMinSpeedSquared && speed_squared < kTableMaxSpeedSquared) {
        return stokes_factor_ * tabulated_morrison(speed_squared);
      }
    }
    return stokes_factor_ * morrison_cd_times_re(T(reynolds_per_speed_ * sqrt(speed_squared)));
  }
  const T speed = sqrt(speed_squared);
  return constant_k_ * speed;
}

inline double FlightModel::tabulated_morrison(double speed_squared) const {
  // u = 2^e (1 + f), f in [0, 1): e from the exponent bits, the interval j from the
  // top 6 mantissa bits, the position t in it from the remaining 46.
  const auto bits = std::bit_cast<std::uint64_t>(speed_squared);
  const auto e = static_cast<int>(bits >> 52) - 1023;
  const std::uint64_t mantissa = bits & ((std::uint64_t{1} << 52) - 1);
  const auto j = static_cast<int>(mantissa >> 46);
  const double t = static_cast<double>(mantissa & ((std::uint64_t{1} << 46) - 1)) * 0x1p-46;
  // Interval width 2^e / 64 = 2^(e - 6), built from its exponent bits.
  const double h = std::bit_cast<double>(static_cast<std::uint64_t>(e - 6 + 1023) << 52);
  const double* knot = morrison_table_->data() + 2 * (kTableIntervalsPerOctave * e + j);
  const double t2 = t * t;
  const double t3 = t2 * t;
  return (2 * t3 - 3 * t2 + 1) * knot[0] + (t3 - 2 * t2 + t) * h * knot[1] +
         (3 * t2 - 2 * t3) * knot[2] + (t3 - t2) * h * knot[3];
}

template <typename T>
Vector3<T> FlightModel::acceleration(const Vector3<T>& v_world,
                                     const Vector3<T>& spin_world) const {
  Vector3<T> a = -drag_times_speed(v_world.squaredNorm()) * v_world;
  a.z() -= T(gravity());
  if (magnus_coefficient_ != 0.0) {
    a += T(magnus_coefficient_) * spin_world.cross(v_world);
  }
  return a;
}

template <typename T>
Vector3<T> FlightModel::acceleration(const Vector3<T>& v_world) const {
  Vector3<T> a = -drag_times_speed(v_world.squaredNorm()) * v_world;
  a.z() -= T(gravity());
  return a;
}

template <typename T>
Vector3<T> FlightModel::acceleration_with_k(const Vector3<T>& v_world, const T& k,
                                            const Vector3<T>& spin_world) const {
  using std::sqrt;
  const T speed_squared = v_world.squaredNorm();
  Vector3<T> a = Vector3<T>::Zero();
  if (speed_squared > T(0)) {
    a = -(k * sqrt(speed_squared)) * v_world;
  }
  a.z() -= T(gravity());
  if (magnus_coefficient_ != 0.0) {
    a += T(magnus_coefficient_) * spin_world.cross(v_world);
  }
  return a;
}

}  // namespace intercept::prediction
