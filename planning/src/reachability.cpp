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

void require(bool ok, const char* field, double value) {
  if (ok) return;
  std::ostringstream message;
  message << "UavLimits: " << field << " must be finite and > 0, got " << value;
  throw Error(message.str());
}

bool positive(double x) { return std::isfinite(x) && x > 0.0; }

// Rest to rest over distance d >= 0, accelerating at a1, braking at a2, speed limit vm,
// starting from v0 in [0 or negative, vm] at a virtual rest point v0^2 / (2 a1) behind:
// the profile's segments for the real start.
AxisProfile accelerate_coast_brake(double d, double v0, double a1, double a2, double vm) {
  AxisProfile out;
  out.v0 = v0;
  out.a1 = a1;
  out.a3 = -a2;
  const double d_virtual = d + v0 * v0 / (2.0 * a1);
  const double v_peak = std::sqrt(2.0 * d_virtual * a1 * a2 / (a1 + a2));
  if (v_peak <= vm) {
    out.t1 = std::max(0.0, (v_peak - v0) / a1);
    out.t3 = v_peak / a2;
  } else {
    out.t1 = std::max(0.0, (vm - v0) / a1);
    out.t3 = vm / a2;
    const double d_ramps = (vm * vm - v0 * v0) / (2.0 * a1) + vm * vm / (2.0 * a2);
    out.t2 = std::max(0.0, (d - d_ramps) / vm);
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
                             double a_neg) {
  if (v0 <= 0.0) return accelerate_coast_brake(d, v0, a_pos, a_neg, vm_pos);
  const double s_stop = v0 * v0 / (2.0 * a_neg);
  if (s_stop > d) {
    // Overshoot: brake through zero, come back over s_stop - d (rest to rest, mirrored).
    const AxisProfile back = accelerate_coast_brake(s_stop - d, 0.0, a_neg, a_pos, vm_neg);
    AxisProfile out;
    out.v0 = v0;
    out.a1 = -a_neg;
    out.t1 = v0 / a_neg + back.t1;
    out.t2 = back.t2;
    out.a3 = a_pos;
    out.t3 = back.t3;
    return out;
  }
  if (v0 <= vm_pos) return accelerate_coast_brake(d, v0, a_pos, a_neg, vm_pos);
  // Faster than the limit: brake to it, coast, brake to rest (braking distance s_stop in all).
  AxisProfile out;
  out.v0 = v0;
  out.a1 = -a_neg;
  out.t1 = (v0 - vm_pos) / a_neg;
  out.t2 = (d - s_stop) / vm_pos;
  out.a3 = -a_neg;
  out.t3 = vm_pos / a_neg;
  return out;
}

// The 1-D time of the symmetric axis (no profile built): the planners' inner loop.
double symmetric_time(double d, double v0, double a, double vm) {
  if (d < 0.0) {
    d = -d;
    v0 = -v0;
  }
  const double inv_a = 1.0 / a;
  if (v0 > 0.0) {
    const double s_stop = 0.5 * v0 * v0 * inv_a;
    if (s_stop > d) {
      const double back = s_stop - d;  // rest to rest after braking
      const double t_back =
          back <= vm * vm * inv_a ? 2.0 * std::sqrt(back * inv_a) : back / vm + vm * inv_a;
      return v0 * inv_a + t_back;
    }
    if (v0 > vm) return (v0 - vm) * inv_a + (d - s_stop) / vm + vm * inv_a;
  }
  // Virtual rest start v0^2 / (2a) behind (v0 <= 0: ahead of the braking).
  const double d_virtual = d + 0.5 * v0 * v0 * inv_a;
  const double t_virtual = d_virtual <= vm * vm * inv_a ? 2.0 * std::sqrt(d_virtual * inv_a)
                                                        : d_virtual / vm + vm * inv_a;
  return t_virtual - v0 * inv_a;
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

// Can the horizontal motion finish within T with the split of a?
bool horizontal_feasible(const HorizontalSplit& s, double a, double vm, double T) {
  if (!(T >= 0.0)) return false;
  const double vc = std::abs(s.v_cross);
  double a_along = a;
  if (vc > kTinySpeed) {
    if (T <= 0.0) return false;
    const double a_cross = kOnePlusSqrt2 * vc / T;
    if (a_cross >= a) return false;
    a_along = std::sqrt(a * a - a_cross * a_cross);
  }
  return symmetric_time(s.distance, s.v_along, a_along, vm) <= T;
}

// Smallest T with horizontal_feasible (bisection when there is cross-track velocity).
double horizontal_time(const HorizontalSplit& s, double a, double vm) {
  const double t_along = symmetric_time(s.distance, s.v_along, a, vm);
  const double vc = std::abs(s.v_cross);
  if (vc <= kTinySpeed) return t_along;
  if (!std::isfinite(t_along) || !std::isfinite(vc)) return kInf;
  double lo = std::max(t_along, kOnePlusSqrt2 * vc / a);
  double hi = 2.0 * lo + 1e-6;
  for (int i = 0; i < 200 && !horizontal_feasible(s, a, vm, hi); ++i) hi *= 2.0;
  if (!horizontal_feasible(s, a, vm, hi)) return kInf;
  for (int i = 0; i < 100 && hi - lo > 1e-12 * (1.0 + hi); ++i) {
    const double mid = 0.5 * (lo + hi);
    (horizontal_feasible(s, a, vm, mid) ? hi : lo) = mid;
  }
  return hi;
}

}  // namespace

// --- UavLimits ----------------------------------------------------------------------------------

double UavLimits::horizontal_acceleration_m_s2() const {
  return std::min(max_horizontal_acceleration_m_s2, gravity_m_s2 * std::tan(max_tilt_rad));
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
  if (!(std::isfinite(max_tilt_rad) && max_tilt_rad > 0.0 &&
        max_tilt_rad < 0.5 * std::numbers::pi)) {
    std::ostringstream message;
    message << "UavLimits: max_tilt_rad must be in (0, pi/2), got " << max_tilt_rad;
    throw Error(message.str());
  }
  if (!(std::isfinite(response_latency_s) && response_latency_s >= 0.0)) {
    std::ostringstream message;
    message << "UavLimits: response_latency_s must be finite and >= 0, got " << response_latency_s;
    throw Error(message.str());
  }
}

void ReachabilityOptions::validate() const {
  limits.validate();
  if (kind != ReachModelKind::kBangCoastBang && kind != ReachModelKind::kPaperConstantSpeed) {
    throw Error("ReachabilityOptions: unknown kind " + std::to_string(static_cast<int>(kind)));
  }
  if (!positive(paper_speed_m_s)) {
    std::ostringstream message;
    message << "ReachabilityOptions: paper_speed_m_s must be finite and > 0, got "
            << paper_speed_m_s;
    throw Error(message.str());
  }
}

// --- AxisProfile --------------------------------------------------------------------------------

void AxisProfile::sample(double t, double* x, double* v, double* a) const {
  double xs = 0.0, vs = v0, as = 0.0;
  const auto advance = [&](double acc, double dt) {
    xs += vs * dt + 0.5 * acc * dt * dt;
    vs += acc * dt;
  };
  if (!(t > 0.0)) {
    as = t1 > 0.0 ? a1 : (t2 > 0.0 ? 0.0 : (t3 > 0.0 ? a3 : 0.0));
  } else if (t < t1) {
    advance(a1, t);
    as = a1;
  } else {
    advance(a1, t1);
    if (t < t1 + t2) {
      advance(0.0, t - t1);
    } else {
      advance(0.0, t2);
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
                            limits.acceleration_positive, limits.acceleration_negative);
  }
  return mirrored(towards_positive(-distance, -v0, limits.speed_negative, limits.speed_positive,
                                   limits.acceleration_negative, limits.acceleration_positive));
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
  vertical_ = AxisLimits{l.max_speed_up_m_s, l.max_speed_down_m_s, l.max_acceleration_up_m_s2,
                         l.max_acceleration_down_m_s2};
  a_xy_ = l.horizontal_acceleration_m_s2();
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
  const double t_xy = horizontal_time(s, a_xy_, options_.limits.max_horizontal_speed_m_s);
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
                             options_.limits.max_horizontal_speed_m_s, T);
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
  out.p_start_world = p_from + v_from * latency;
  out.v_start_world = v_from;
  const Eigen::Vector3d d = p_to - out.p_start_world;
  const HorizontalSplit s = split(d.head<2>(), v_from.head<2>());
  out.along_xy = s.along;
  out.cross_xy = Eigen::Vector2d(-s.along.y(), s.along.x());
  const double t_xy = horizontal_time(s, a_xy_, vm);
  double a_along = a_xy_, a_cross = a_xy_;
  if (std::abs(s.v_cross) > kTinySpeed && t_xy > 0.0 && std::isfinite(t_xy)) {
    a_cross = std::min(a_xy_, kOnePlusSqrt2 * std::abs(s.v_cross) / t_xy);
    a_along = std::sqrt(std::max(0.0, a_xy_ * a_xy_ - a_cross * a_cross));
  }
  if (a_along <= 0.0) a_along = std::numeric_limits<double>::min();
  out.along = time_optimal_profile(s.distance, s.v_along, AxisLimits{vm, vm, a_along, a_along});
  out.cross = time_optimal_profile(0.0, s.v_cross, AxisLimits{vm, vm, a_cross, a_cross});
  out.vertical = time_optimal_profile(d.z(), v_from.z(), vertical_);
  out.time_s = latency + std::max({t_xy, out.vertical.duration()});
  if (std::isnan(t_xy) || std::isnan(out.vertical.duration())) {
    out.time_s = std::numeric_limits<double>::quiet_NaN();
  }
  return out;
}

}  // namespace intercept::planning
