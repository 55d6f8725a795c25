#include "intercept/planning/reachability.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>
#include <string>

#include "intercept/prediction/error.hpp"

namespace intercept::planning {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kOnePlusSqrt2 = 1.0 + std::numbers::sqrt2;
// Below these a distance [m] or speed [m/s] counts as zero.
constexpr double kTinyDistance = 1e-9;
constexpr double kTinySpeed = 1e-9;

// Throws "<owner>: <field> must be <condition>, got <value>" unless ok.
void require(bool ok, const char* owner, const char* field, const std::string& condition,
             double value) {
  if (ok) return;
  std::ostringstream message;
  message << owner << ": " << field << " must be " << condition << ", got " << value;
  throw Error(message.str());
}

void require(bool ok, const char* field, double value) {
  require(ok, "UavLimits", field, "finite and > 0", value);
}

bool positive(double x) { return std::isfinite(x) && x > 0.0; }

// --- 1-D motion under a constant commanded acceleration u with linear drag c ------------------
// dv/dt = u - c v:  v(t) = u/c + (v0 - u/c) e^{-ct},  x(t) = v0 t + (u - c v0) t^2 h(ct).
// Written through functions that stay exact as c -> 0 (no division by c):
//   e1(s) = (1 - e^-s) / s,            h(s) = (s - 1 + e^-s) / s^2       (-> 1, 1/2)
//   lf(w) = -ln(1 - w) / w,            lF(w) = (-ln(1 - w) - w) / w^2    (-> 1, 1/2)

double e1(double s) {
  if (std::abs(s) < 1e-4) return 1.0 - s * (0.5 - s * (1.0 / 6.0 - s / 24.0));
  return -std::expm1(-s) / s;
}

double h2(double s) {
  if (std::abs(s) < 1e-3) return 0.5 - s * (1.0 / 6.0 - s * (1.0 / 24.0 - s / 120.0));
  return (s + std::expm1(-s)) / (s * s);
}

double lf(double w) {
  if (std::abs(w) < 1e-4) return 1.0 + w * (0.5 + w * (1.0 / 3.0 + w * 0.25));
  return -std::log1p(-w) / w;
}

double lF(double w) {
  if (std::abs(w) < 1e-3) return 0.5 + w * (1.0 / 3.0 + w * (0.25 + w * (0.2 + w / 6.0)));
  return (-std::log1p(-w) - w) / (w * w);
}

struct Ramp {
  double t = 0.0;  // duration [s]
  double x = 0.0;  // displacement [m]
};

// From v_a to v_b under u (u - c v of one sign all along, v_b short of u / c):
//   r = (v_b - v_a) / (u - c v_a), w = c r:  t = r lf(w),  x = r (v_a + u lF(w) r).
// (c = 0: t = dv / u, x = (v_b^2 - v_a^2) / 2u.) Unreachable v_b: t = x = +inf.
Ramp ramp(double v_a, double v_b, double u, double c) {
  const double r = (v_b - v_a) / (u - c * v_a);
  const double w = c * r;
  if (!(r >= 0.0) || !(w < 1.0)) return Ramp{kInf, kInf};
  return Ramp{r * lf(w), r * (v_a + u * lF(w) * r)};
}

// The peak speed of accelerate (a1) then brake (a2) to rest over d from v0 (v0 <= peak).
// Equal accelerations: closed form, from  c^2 d - c v0 = a ln(a (a - c v0) / (a^2 - c^2 vp^2)):
//   vp^2 = (a d + v0^2 lF(s)) e1(y),  s = c v0 / a,  y = c^2 d / a + s^2 lF(s)
// (c = 0: a d + v0^2 / 2). Unequal: Newton on the convex distance D(vp), D' = vp / (a1 - c vp) +
// vp / (a2 + c vp), from the drag-free peak, kept below a1 / c.
double peak_speed(double d, double v0, double a1, double a2, double c) {
  if (a1 == a2) {
    const double s = c * v0 / a1;
    const double ls = lF(s);
    const double vp2 = (a1 * d + v0 * v0 * ls) * e1(c * c * d / a1 + s * s * ls);
    return std::sqrt(std::max(vp2, 0.0));
  }
  const double lo = std::max(v0, 0.0);
  double vp = std::max(lo, std::sqrt((2.0 * d * a1 * a2 + v0 * v0 * a2) / (a1 + a2)));
  if (c <= 0.0) return vp;
  const double hi = a1 / c;
  if (vp >= hi) vp = 0.5 * (lo + hi);
  for (int i = 0; i < 40; ++i) {
    const double f = ramp(v0, vp, a1, c).x + ramp(vp, 0.0, -a2, c).x - d;
    const double slope = vp / (a1 - c * vp) + vp / (a2 + c * vp);
    if (!(slope > 0.0)) break;
    double next = vp - f / slope;
    if (next >= hi) next = 0.5 * (vp + hi);
    if (next < lo) next = 0.5 * (vp + lo);
    const bool done = std::abs(next - vp) <= 1e-14 * (1.0 + vp);
    vp = next;
    if (done) break;
  }
  return vp;
}

// Accelerate at a1, coast at the speed limit vm if reached (commanded c vm, feasible only if
// c vm < a1), brake at a2 to rest, over d >= 0 from v0 (v0 <= 0, or the stop from v0 fits in d
// and v0 <= vm).
AxisProfile accelerate_coast_brake(double d, double v0, double a1, double a2, double vm, double c) {
  AxisProfile out;
  out.v0 = v0;
  out.a1 = a1;
  out.a3 = -a2;
  out.drag = c;
  const double vp = peak_speed(d, v0, a1, a2, c);
  if (vp <= vm) {
    out.t1 = std::max(0.0, ramp(v0, vp, a1, c).t);
    out.t3 = ramp(vp, 0.0, -a2, c).t;
  } else {
    const Ramp up = ramp(v0, vm, a1, c);
    const Ramp down = ramp(vm, 0.0, -a2, c);
    out.t1 = std::max(0.0, up.t);
    out.t3 = down.t;
    out.t2 = std::max(0.0, (d - up.x - down.x) / vm);
  }
  return out;
}

AxisProfile mirrored(AxisProfile p) {
  p.v0 = -p.v0;
  p.a1 = -p.a1;
  p.a3 = -p.a3;
  return p;
}

// d >= 0 towards +; limits as seen in that direction.
AxisProfile towards_positive(double d, double v0, double vm_pos, double vm_neg, double a_pos,
                             double a_neg, double c) {
  if (v0 <= 0.0) return accelerate_coast_brake(d, v0, a_pos, a_neg, vm_pos, c);
  const Ramp stop = ramp(v0, 0.0, -a_neg, c);
  if (stop.x > d) {
    // Overshoot: brake through zero, come back over the overshoot (rest to rest, mirrored).
    const AxisProfile back = accelerate_coast_brake(stop.x - d, 0.0, a_neg, a_pos, vm_neg, c);
    AxisProfile out;
    out.v0 = v0;
    out.drag = c;
    out.a1 = -a_neg;
    out.t1 = stop.t + back.t1;
    out.t2 = back.t2;
    out.a3 = a_pos;
    out.t3 = back.t3;
    return out;
  }
  if (v0 <= vm_pos) return accelerate_coast_brake(d, v0, a_pos, a_neg, vm_pos, c);
  // Faster than the limit: brake to it, coast, brake to rest (braking distance stop.x in all).
  AxisProfile out;
  out.v0 = v0;
  out.drag = c;
  out.a1 = -a_neg;
  out.t1 = ramp(v0, vm_pos, -a_neg, c).t;
  out.t2 = (d - stop.x) / vm_pos;
  out.a3 = -a_neg;
  out.t3 = ramp(vm_pos, 0.0, -a_neg, c).t;
  return out;
}

// The 1-D time of a symmetric axis.
double symmetric_time(double d, double v0, double a, double vm, double c) {
  return time_optimal_profile(d, v0, AxisLimits{vm, vm, a, a, c}).duration();
}

struct HorizontalSplit {
  Eigen::Vector2d along = Eigen::Vector2d::UnitX();
  double distance = 0.0;  // along `along`
  double v_along = 0.0;
  double v_cross = 0.0;  // along `along` turned +90 deg
};

HorizontalSplit split(const Eigen::Vector2d& d, const Eigen::Vector2d& v) {
  HorizontalSplit s;
  const double n = d.norm();
  if (n > kTinyDistance) {
    s.along = d / n;
    s.distance = n;
  } else {
    const double speed = v.norm();
    if (speed > kTinySpeed) s.along = v / speed;
    s.distance = 0.0;
  }
  s.v_along = s.along.dot(v);
  s.v_cross = s.along.x() * v.y() - s.along.y() * v.x();
  return s;
}

// The along-track speed limit while a cross-track speed |v_c| is being nulled: the controller
// limits the norm of the horizontal velocity (setpoint), and the cross-track speed never exceeds
// |v_c| in its profile, so sqrt(vm^2 - v_c^2) keeps the norm within vm (at least 0.1 vm, for a
// start above the limit).
double along_speed_limit(double vm, double v_cross) {
  return std::sqrt(std::max(vm * vm - v_cross * v_cross, 0.01 * vm * vm));
}

// Can the horizontal motion finish within T with the split of a? The cross-track share is
// the drag-free one, a_c = (1 + sqrt 2) |v_c| / T: the drag only shortens nulling a velocity and
// undoing its drift (it helps both brakings more than it slows the return), so the cross-track
// motion with drag finishes by T too (conservative: 5% of the cross-track time at 4 m/s and
// 5 m/s^2, 0.5% at 0.4 m/s).
bool horizontal_feasible(const HorizontalSplit& s, double a, double vm, double c, double T) {
  if (!(T >= 0.0)) return false;
  const double vc = std::abs(s.v_cross);
  double a_along = a;
  if (vc > kTinySpeed) {
    if (T <= 0.0) return false;
    const double a_cross = kOnePlusSqrt2 * vc / T;
    if (a_cross >= a) return false;
    a_along = std::sqrt(a * a - a_cross * a_cross);
  }
  return symmetric_time(s.distance, s.v_along, a_along, along_speed_limit(vm, vc), c) <= T;
}

// Smallest T with horizontal_feasible (bisection when there is cross-track velocity).
double horizontal_time(const HorizontalSplit& s, double a, double vm, double c) {
  const double vc = std::abs(s.v_cross);
  const double t_along = symmetric_time(s.distance, s.v_along, a, along_speed_limit(vm, vc), c);
  if (vc <= kTinySpeed) return t_along;
  if (!std::isfinite(t_along) || !std::isfinite(vc)) return kInf;
  double lo = std::max(t_along, kOnePlusSqrt2 * vc / a);
  double hi = 2.0 * lo + 1e-6;
  for (int i = 0; i < 200 && !horizontal_feasible(s, a, vm, c, hi); ++i) hi *= 2.0;
  if (!horizontal_feasible(s, a, vm, c, hi)) return kInf;
  for (int i = 0; i < 100 && hi - lo > 1e-12 * (1.0 + hi); ++i) {
    const double mid = 0.5 * (lo + hi);
    (horizontal_feasible(s, a, vm, c, mid) ? hi : lo) = mid;
  }
  return hi;
}

}  // namespace

// --- UavLimits ----------------------------------------------------------------------------------

double UavLimits::horizontal_acceleration_m_s2() const {
  return std::min(max_horizontal_acceleration_m_s2,
                  std::tan(max_tilt_rad) * (gravity_m_s2 - max_acceleration_down_m_s2));
}

double UavLimits::vertical_acceleration_up_m_s2() const {
  const double a_xy = horizontal_acceleration_m_s2();
  const double room = max_thrust_acceleration_m_s2 * max_thrust_acceleration_m_s2 - a_xy * a_xy;
  return std::min(max_acceleration_up_m_s2, std::sqrt(std::max(room, 0.0)) - gravity_m_s2);
}

void UavLimits::validate() const {
  require(positive(max_horizontal_speed_m_s), "max_horizontal_speed_m_s", max_horizontal_speed_m_s);
  require(positive(max_horizontal_acceleration_m_s2), "max_horizontal_acceleration_m_s2",
          max_horizontal_acceleration_m_s2);
  require(positive(max_speed_up_m_s), "max_speed_up_m_s", max_speed_up_m_s);
  require(positive(max_speed_down_m_s), "max_speed_down_m_s", max_speed_down_m_s);
  require(positive(max_acceleration_up_m_s2), "max_acceleration_up_m_s2", max_acceleration_up_m_s2);
  require(positive(max_acceleration_down_m_s2), "max_acceleration_down_m_s2",
          max_acceleration_down_m_s2);
  require(positive(max_yaw_rate_rad_s), "max_yaw_rate_rad_s", max_yaw_rate_rad_s);
  require(positive(gravity_m_s2), "gravity_m_s2", gravity_m_s2);
  require(std::isfinite(linear_drag_per_s) && linear_drag_per_s >= 0.0, "UavLimits",
          "linear_drag_per_s", "finite and >= 0", linear_drag_per_s);
  {
    std::ostringstream bound;
    bound << "< gravity_m_s2 (" << gravity_m_s2 << ")";
    require(max_acceleration_down_m_s2 < gravity_m_s2, "UavLimits", "max_acceleration_down_m_s2",
            bound.str(), max_acceleration_down_m_s2);
  }
  require(positive(max_thrust_acceleration_m_s2), "max_thrust_acceleration_m_s2",
          max_thrust_acceleration_m_s2);
  require(
      std::isfinite(max_tilt_rad) && max_tilt_rad > 0.0 && max_tilt_rad < 0.5 * std::numbers::pi,
      "UavLimits", "max_tilt_rad", "in (0, pi/2)", max_tilt_rad);
  if (!(vertical_acceleration_up_m_s2() > 0.0)) {
    std::ostringstream message;
    message << "UavLimits: max_thrust_acceleration_m_s2 must exceed the hypotenuse of gravity and "
               "the horizontal acceleration ("
            << std::hypot(gravity_m_s2, horizontal_acceleration_m_s2()) << "), got "
            << max_thrust_acceleration_m_s2;
    throw Error(message.str());
  }
  require(std::isfinite(response_latency_s) && response_latency_s >= 0.0, "UavLimits",
          "response_latency_s", "finite and >= 0", response_latency_s);
}

void ReachabilityOptions::validate() const {
  limits.validate();
  if (kind != ReachModelKind::kBangCoastBang && kind != ReachModelKind::kPaperConstantSpeed) {
    throw Error("ReachabilityOptions: unknown kind " + std::to_string(static_cast<int>(kind)));
  }
  require(acceleration_scale > 0.0 && acceleration_scale <= 1.0, "ReachabilityOptions",
          "acceleration_scale", "in (0, 1]", acceleration_scale);
  require(vertical_acceleration_scale > 0.0 && vertical_acceleration_scale <= 1.0,
          "ReachabilityOptions", "vertical_acceleration_scale", "in (0, 1]",
          vertical_acceleration_scale);
  require(positive(paper_speed_m_s), "ReachabilityOptions", "paper_speed_m_s", "finite and > 0",
          paper_speed_m_s);
}

// --- AxisProfile --------------------------------------------------------------------------------

void AxisProfile::sample(double t, double* x, double* v, double* a) const {
  double xs = 0.0, vs = v0, as = 0.0;
  // Under the commanded acceleration u for dt: dv/dt = u - c v (exact).
  const auto advance = [&](double u, double dt) {
    const double s = drag * dt;
    const double excess = u - drag * vs;
    xs += vs * dt + excess * dt * dt * h2(s);
    vs += excess * dt * e1(s);
  };
  const auto coast = [&](double dt) { xs += vs * dt; };
  if (!(t > 0.0)) {
    as = t1 > 0.0 ? a1 : (t2 > 0.0 ? drag * v0 : (t3 > 0.0 ? a3 : 0.0));
  } else if (t < t1) {
    advance(a1, t);
    as = a1;
  } else {
    advance(a1, t1);
    if (t < t1 + t2) {
      coast(t - t1);
      as = drag * vs;
    } else {
      coast(t2);
      if (t < t1 + t2 + t3) {
        advance(a3, t - t1 - t2);
        as = a3;
      } else {
        advance(a3, t3);
        vs = 0.0;  // at rest (exactly, whatever the rounding)
      }
    }
  }
  if (x != nullptr) *x = xs;
  if (v != nullptr) *v = vs;
  if (a != nullptr) *a = as;
}

AxisProfile time_optimal_profile(double distance, double v0, const AxisLimits& limits) {
  if (distance >= 0.0) {
    return towards_positive(distance, v0, limits.speed_positive, limits.speed_negative,
                            limits.acceleration_positive, limits.acceleration_negative,
                            limits.drag_per_s);
  }
  return mirrored(towards_positive(-distance, -v0, limits.speed_negative, limits.speed_positive,
                                   limits.acceleration_negative, limits.acceleration_positive,
                                   limits.drag_per_s));
}

// --- ReachProfile -------------------------------------------------------------------------------

void ReachProfile::sample(double t, Eigen::Vector3d* p_world, Eigen::Vector3d* v_world,
                          Eigen::Vector3d* a_world) const {
  Eigen::Vector3d p, v, a = Eigen::Vector3d::Zero();
  if (kind == ReachModelKind::kPaperConstantSpeed) {
    const double moving = std::clamp(t, 0.0, std::max(0.0, time_s));
    p = p_start_world + v_constant_world * moving;
    v = t < time_s ? v_constant_world : Eigen::Vector3d::Zero();
  } else if (t < latency_s) {
    // Coasting through the latency (t <= 0: the current state).
    const double tc = std::max(t, 0.0);
    p = p_start_world - v_start_world * (latency_s - tc);
    v = v_start_world;
    a = drag_per_s * v_start_world;
  } else {
    const double tp = t - latency_s;
    double xl, vl, al, xc, vc, ac, xz, vz, az;
    along.sample(tp, &xl, &vl, &al);
    cross.sample(tp, &xc, &vc, &ac);
    vertical.sample(tp, &xz, &vz, &az);
    p.head<2>() = p_start_world.head<2>() + xl * along_xy + xc * cross_xy;
    p.z() = p_start_world.z() + xz;
    v.head<2>() = vl * along_xy + vc * cross_xy;
    v.z() = vz;
    a.head<2>() = al * along_xy + ac * cross_xy;
    a.z() = az;
  }
  if (p_world != nullptr) *p_world = p;
  if (v_world != nullptr) *v_world = v;
  if (a_world != nullptr) *a_world = a;
}

// --- ReachabilityModel --------------------------------------------------------------------------

ReachabilityModel::ReachabilityModel() : ReachabilityModel(ReachabilityOptions{}) {}

ReachabilityModel::ReachabilityModel(const ReachabilityOptions& options) : options_(options) {
  options_.validate();
  const UavLimits& l = options_.limits;
  drag_ = l.linear_drag_per_s;
  const double sv = options_.vertical_acceleration_scale;
  vertical_ =
      AxisLimits{l.max_speed_up_m_s, l.max_speed_down_m_s, sv * l.vertical_acceleration_up_m_s2(),
                 sv * l.max_acceleration_down_m_s2, drag_};
  a_xy_ = options_.acceleration_scale * l.horizontal_acceleration_m_s2();
}

double ReachabilityModel::min_time(const Eigen::Vector3d& p_from, const Eigen::Vector3d& v_from,
                                   const Eigen::Vector3d& p_to) const {
  if (!p_from.allFinite() || !v_from.allFinite() || !p_to.allFinite()) {
    return std::numeric_limits<double>::quiet_NaN();
  }
  if (options_.kind == ReachModelKind::kPaperConstantSpeed) {
    return (p_to - p_from).norm() / options_.paper_speed_m_s;
  }
  const double latency = options_.limits.response_latency_s;
  const Eigen::Vector3d d = p_to - (p_from + v_from * latency);
  const HorizontalSplit s = split(d.head<2>(), v_from.head<2>());
  const double t_xy = horizontal_time(s, a_xy_, options_.limits.max_horizontal_speed_m_s, drag_);
  const double t_z = time_optimal_profile(d.z(), v_from.z(), vertical_).duration();
  const double t = latency + std::max(t_xy, t_z);
  return std::isnan(t_z) || std::isnan(t_xy) ? std::numeric_limits<double>::quiet_NaN() : t;
}

bool ReachabilityModel::can_reach(const Eigen::Vector3d& p_from, const Eigen::Vector3d& v_from,
                                  const Eigen::Vector3d& p_to, double time_available_s) const {
  if (!p_from.allFinite() || !v_from.allFinite() || !p_to.allFinite()) return false;
  if (options_.kind == ReachModelKind::kPaperConstantSpeed) {
    return (p_to - p_from).norm() <= options_.paper_speed_m_s * time_available_s;
  }
  const double latency = options_.limits.response_latency_s;
  const double T = time_available_s - latency;
  if (!(T >= 0.0)) return false;
  const Eigen::Vector3d d = p_to - (p_from + v_from * latency);
  if (!(time_optimal_profile(d.z(), v_from.z(), vertical_).duration() <= T)) return false;
  return horizontal_feasible(split(d.head<2>(), v_from.head<2>()), a_xy_,
                             options_.limits.max_horizontal_speed_m_s, drag_, T);
}

ReachProfile ReachabilityModel::profile(const Eigen::Vector3d& p_from,
                                        const Eigen::Vector3d& v_from,
                                        const Eigen::Vector3d& p_to) const {
  ReachProfile out;
  out.kind = options_.kind;
  if (!p_from.allFinite() || !v_from.allFinite() || !p_to.allFinite()) {
    out.time_s = std::numeric_limits<double>::quiet_NaN();
    return out;
  }
  if (options_.kind == ReachModelKind::kPaperConstantSpeed) {
    const Eigen::Vector3d d = p_to - p_from;
    const double n = d.norm();
    out.latency_s = 0.0;
    out.p_start_world = p_from;
    out.v_start_world = v_from;
    out.time_s = n / options_.paper_speed_m_s;
    if (n > kTinyDistance) out.v_constant_world = d * (options_.paper_speed_m_s / n);
    return out;
  }
  const double latency = options_.limits.response_latency_s;
  const double vm = options_.limits.max_horizontal_speed_m_s;
  out.latency_s = latency;
  out.drag_per_s = drag_;
  out.p_start_world = p_from + v_from * latency;
  out.v_start_world = v_from;
  const Eigen::Vector3d d = p_to - out.p_start_world;
  const HorizontalSplit s = split(d.head<2>(), v_from.head<2>());
  out.along_xy = s.along;
  out.cross_xy = Eigen::Vector2d(-s.along.y(), s.along.x());
  const double t_xy = horizontal_time(s, a_xy_, vm, drag_);
  double a_along = a_xy_, a_cross = a_xy_;
  if (std::abs(s.v_cross) > kTinySpeed && t_xy > 0.0 && std::isfinite(t_xy)) {
    a_cross = std::min(a_xy_, kOnePlusSqrt2 * std::abs(s.v_cross) / t_xy);
    a_along = std::sqrt(std::max(0.0, a_xy_ * a_xy_ - a_cross * a_cross));
  }
  if (a_along <= 0.0) a_along = std::numeric_limits<double>::min();
  const double vm_along = along_speed_limit(vm, s.v_cross);
  out.along = time_optimal_profile(s.distance, s.v_along,
                                   AxisLimits{vm_along, vm_along, a_along, a_along, drag_});
  out.cross = time_optimal_profile(0.0, s.v_cross, AxisLimits{vm, vm, a_cross, a_cross, drag_});
  out.vertical = time_optimal_profile(d.z(), v_from.z(), vertical_);
  out.time_s = latency + std::max({t_xy, out.vertical.duration()});
  if (std::isnan(t_xy) || std::isnan(out.vertical.duration())) {
    out.time_s = std::numeric_limits<double>::quiet_NaN();
  }
  return out;
}

}  // namespace intercept::planning
