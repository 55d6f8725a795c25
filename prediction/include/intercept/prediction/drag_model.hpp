#pragma once
// Aerodynamic drag of a sphere.
//
// Quadratic drag D = 1/2 rho Cd |v|^2 A (seed paper, Step 2) acts against the
// velocity, so the drag acceleration is the vector  a_D = -k(|v|) |v| v  with
// the drag parameter  k = rho Cd A / (2 m)  [1/m]. Three ways to set it:
//   kMorrison    Cd(Re) from Morrison's correlation (paper Eq. 2), Re = |v| D / nu
//   kConstantCd  a fixed Cd (0.47..0.51 fits real ping-pong balls, NOTES)
//   kDirectK     k given directly [1/m]

#include <cmath>
#include <string>

namespace intercept::prediction {

/// Morrison (2013) sphere drag correlation, the seed paper's Eq. 2.
///
///   Cd = 24/Re + 2.6 (Re/5) / (1 + (Re/5)^1.52)
///        + 0.411 (Re/2.63e5)^-7.94 / (1 + (Re/2.63e5)^-8) + 0.25 (Re/1e6) / (1 + Re/1e6)
///
/// Precondition: Re > 0. Templated so that ceres::Jet passes through.
template <typename T>
T morrison_cd(const T& re);

/// Cd(Re) * Re / 24 without the 1/Re singularity: equals 1 at Re = 0. Used to
/// evaluate k(|v|)|v| smoothly down to |v| = 0 (Stokes drag).
template <typename T>
T morrison_cd_times_re(const T& re);

struct DragModel {
  enum class Kind { kMorrison, kConstantCd, kDirectK };
  Kind kind = Kind::kMorrison;
  double cd = 0.47;      ///< used by kConstantCd
  double k_per_m = 0.0;  ///< used by kDirectK [1/m]

  static DragModel morrison() { return {}; }
  static DragModel constant_cd(double cd) { return {Kind::kConstantCd, cd, 0.0}; }
  static DragModel direct_k(double k) { return {Kind::kDirectK, 0.47, k}; }
  /// Parses "morrison", "cd=V" or "k=V"; throws intercept::Error naming the text.
  static DragModel parse(const std::string& text);
  std::string to_string() const;
  /// Throws intercept::Error unless the coefficient of the chosen kind is finite and >= 0.
  void validate() const;
};

// ---------------------------------------------------------------------------
template <typename T>
T morrison_cd_times_re(const T& re) {
  using std::exp;
  using std::log;
  using std::sqrt;
  if (!(re > T(0))) return T(1);
  // Written so that every term stays finite as Re -> 0, with one log and one
  // exp (this runs four times per rk4 step):
  //   0.411 y^-7.94 / (1 + y^-8) = 0.411 y^0.06 / (1 + y^8),  y = Re / 2.63e5
  //   x^1.52 = x sqrt(x) u,  y^0.06 = (5 / 2.63e5)^0.06 u^3,   x = Re / 5, u = x^0.02
  constexpr double kYOverX = 5.0 / 2.63e5;
  constexpr double kYOverX006 = 0.5208838056308874;  // (5 / 2.63e5)^0.06
  const T x = re / 5.0;
  const T u = exp(0.02 * log(x));
  const T y = kYOverX * x;
  const T z = re / 1.0e6;
  const T y2 = y * y;
  const T y4 = y2 * y2;
  const T rest = 2.6 * x / (1.0 + x * sqrt(x) * u) +
                 0.411 * kYOverX006 * u * u * u / (1.0 + y4 * y4) + 0.25 * z / (1.0 + z);
  return 1.0 + re * rest / 24.0;
}

template <typename T>
T morrison_cd(const T& re) {
  return 24.0 * morrison_cd_times_re(re) / re;
}

}  // namespace intercept::prediction
