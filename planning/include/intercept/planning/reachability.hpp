#pragma once
// ReachabilityModel: the minimum time for the UAV, from its current position
// and velocity, to come to rest at a point, under UavLimits. The planners
// keep a predicted ball point only if this time is no later than the ball's.
//
// Model kBangCoastBang (the default): the time-optimal 1-D "bang-coast-bang"
// profile (full acceleration, coast at the speed limit if reached, full
// braking) with the initial velocity and the airframe's linear drag taken into
// account, per axis group. Each axis obeys (c = UavLimits::linear_drag_per_s)
//    dv/dt = u - c v,   u the commanded acceleration, in [-a_brake, a_accel],
// so under a constant u (the closed form every segment uses)
//    v(t) = u/c + (v0 - u/c) e^{-ct},  x(t) = v0 t + (u - c v0) (ct - 1 + e^{-ct}) / c^2,
// and the time and distance from v_a to v_b under u are, with r = (v_b - v_a) / (u - c v_a),
// w = c r:   t = -ln(1 - w) / c,   x = (u t - (v_b - v_a)) / c
// (evaluated through log1p/expm1 forms exact as c -> 0, where they are dv/u and
// (v_b^2 - v_a^2) / 2u). Holding the speed limit vm costs u = c vm (possible only
// if c vm < a_accel: otherwise the top speed stays below a_accel / c, reached
// only asymptotically, and the profile never coasts); the drag helps braking.
// The peak speed of accelerate-then-brake over d from v0: with equal
// accelerations a, from c^2 d - c v0 = a ln(a (a - c v0) / (a^2 - c^2 vp^2)),
//    vp^2 = (a^2 / c^2) (1 - (1 - c v0 / a) e^{c v0 / a - c^2 d / a});
// with unequal ones (the vertical) a few Newton steps on the convex distance.
// Latency, allocation, limits:
//  * horizontal: a 2-D problem split into the along-track axis (from the UAV
//    to the point) and the cross-track axis. The cross-track velocity v_c must
//    be nulled and its drift undone: drag-free, rest at 0 from (0, v_c) takes
//    (1 + sqrt 2) |v_c| / a_c. The acceleration budget |a_xy| <= a is split
//    once, a_c^2 + a_l^2 = a^2, so both axes finish by T; the smallest such T
//    is found by bisection (min_time) or tested directly (can_reach). A fixed
//    split is an upper bound on the true 2-D optimum (conservative); with no
//    cross-track velocity it is exact. The split uses the drag-free cross-track
//    time, which the drag only shortens (conservative by 5% of it at 4 m/s and 5
//    m/s^2, 0.5% at 0.4 m/s). The controller limits the norm of the horizontal
//    velocity: the along-track axis gets sqrt(vm^2 - v_c^2) (the cross-track speed
//    never exceeds |v_c|), conservative by up to that.
//  * vertical: its own 1-D profile with the asymmetric limits (3 m/s up,
//    1.5 m/s down, 4 m/s^2 up, 3 m/s^2 down).
//  * shared thrust (UavLimits: tilt and collective limits): the horizontal budget
//    a = horizontal_acceleration_m_s2() and the upward one
//    vertical_acceleration_up_m_s2() are chosen so that both fit in one thrust
//    vector at once (conservative where the thrust or tilt would bind; at the Iris
//    defaults they do not, and the limits are PX4's).
//  The reach time is max(horizontal, vertical) after a response latency
//  during which the UAV holds its current velocity (the drag compensated, as in
//  steady flight):
//    T = L + max(T_xy, T_z)  from  p + v L.
//  Check (NOTES.md, rest to rest, one axis, no drag): T = 2 sqrt(d / a) if d <= v^2 / a,
//  else d / v + v / a. At the bare limits (scales 1) with the Iris drag (0.13 1/s) 8 m
//  rest to rest takes 2.536 s
//  instead of 2.530 s: the drag slows the acceleration and helps the braking nearly as much.
//  The accelerations are the limits times ReachabilityOptions::acceleration_scale /
//  vertical_acceleration_scale (0.65 / 0.6: the headroom the controller's feedback needs),
//  and the latency (0.12 s) about the tilt lag: the model is the motion ReferenceTracker
//  flies (its reference waits 0.15 s). Measured against the sim's closed loop
//  (tests/integration/test_reach_model.cpp: PX4-style cascade, tracker at 30 Hz, 500
//  random flights), the actual time to within 0.05 m of the point is 0.80-1.02 of the
//  model's (median 0.92), inside the test's [0.75, 1.05]. The early ones pass through
//  the point before the model's rest there. The margins are thin.
// Model kPaperConstantSpeed: the seed paper's fastest-path model, a constant
// 5 m/s in any direction with no acceleration limit and no latency:
//    T = |d| / 5.
//
// The profile also gives the planner a feed-forward: the velocity and the
// commanded acceleration u (the thrust's, gravity excluded; dv/dt = u - c v) the
// time-optimal motion wants at any time from now.
//
// Frames: world ENU, z up. Units SI. Every call is allocation-free and never
// throws; non-finite input gives a non-finite time (can_reach: false).

#include <Eigen/Core>

#include "intercept/planning/uav_limits.hpp"

namespace intercept::planning {

enum class ReachModelKind { kBangCoastBang, kPaperConstantSpeed };

struct ReachabilityOptions {
  ReachModelKind kind = ReachModelKind::kBangCoastBang;
  UavLimits limits;
  /// The fraction of UavLimits' horizontal acceleration (after the tilt and thrust limits)
  /// and of its vertical ones (up and down) the planned motion uses, in (0, 1]: the
  /// headroom the controller's feedback needs to follow it (ReferenceTracker flies exactly
  /// this profile). At 0.8 the feedback saturates in the braking (the vertical worst: while
  /// the UAV tilts its thrust is not where the controller asks) and the UAV ends 0.1-0.3 m
  /// off with the last centimetres taking up to a second; with 0.65 / 0.6 the closed loop
  /// keeps within the band of tests/integration/test_reach_model.cpp (0.6 horizontal also
  /// does, but is too slow for scenario D's 0.6 m side step: 96% caught instead of 100%).
  /// 1: the bare limits (the physics tests).
  double acceleration_scale = 0.65;
  double vertical_acceleration_scale = 0.6;
  /// kPaperConstantSpeed: the UAV's constant speed [m/s] (the paper's 5 m/s).
  double paper_speed_m_s = 5.0;
  /// Throws intercept::Error naming the first invalid field and its value.
  void validate() const;
};

/// Limits of one axis: speeds and (commanded) accelerations towards + and - (all > 0),
/// and the linear drag per unit mass c [1/s] (>= 0): dv/dt = u - c v.
struct AxisLimits {
  double speed_positive = 0.0;
  double speed_negative = 0.0;
  double acceleration_positive = 0.0;
  double acceleration_negative = 0.0;
  double drag_per_s = 0.0;
};

/// A 1-D profile from velocity v0 under drag c (dv/dt = u - c v): commanded
/// acceleration a1 for t1, coast at constant speed for t2 (u = c v), commanded
/// acceleration a3 for t3, then at rest. Displacement counted from the start.
struct AxisProfile {
  double v0 = 0.0;
  double a1 = 0.0, t1 = 0.0;
  double t2 = 0.0;
  double a3 = 0.0, t3 = 0.0;
  double drag = 0.0;  ///< c [1/s]

  double duration() const { return t1 + t2 + t3; }
  /// Displacement, velocity and commanded acceleration u t [s] after the start (t <= 0:
  /// the start; after the end: at rest where it ended, u = 0). dv/dt = u - c v.
  void sample(double t, double* x, double* v, double* a) const;
};

/// The time-optimal rest-at-the-end profile over `distance` from velocity v0
/// under `limits` (both signs of distance and v0; a start faster than the
/// speed limit brakes down to it). Never throws.
AxisProfile time_optimal_profile(double distance, double v0, const AxisLimits& limits);

/// A planned motion from the UAV's state to a point; sample(t) is the state t
/// seconds from now (coasting for the latency, then the profile).
struct ReachProfile {
  /// Total time to rest at the point, latency included [s]; +inf/NaN if unusable.
  double time_s = 0.0;
  double latency_s = 0.0;
  ReachModelKind kind = ReachModelKind::kBangCoastBang;
  Eigen::Vector3d p_start_world = Eigen::Vector3d::Zero();  ///< where the latency ends
  Eigen::Vector3d v_start_world = Eigen::Vector3d::Zero();
  Eigen::Vector2d along_xy = Eigen::Vector2d::UnitX();  ///< unit, towards the point
  Eigen::Vector2d cross_xy = Eigen::Vector2d::UnitY();  ///< unit, along_xy turned +90 deg
  AxisProfile along, cross, vertical;
  /// kPaperConstantSpeed: the constant velocity until time_s.
  Eigen::Vector3d v_constant_world = Eigen::Vector3d::Zero();

  /// The linear drag per unit mass c [1/s] of the model.
  double drag_per_s = 0.0;

  /// Position, velocity and commanded acceleration (dv/dt + c v: during the latency c v, the
  /// drag held off) t [s] from now (any pointer may be null).
  void sample(double t, Eigen::Vector3d* p_world, Eigen::Vector3d* v_world,
              Eigen::Vector3d* a_world) const;
};

class ReachabilityModel {
 public:
  /// Bang-coast-bang with PX4's Iris defaults.
  ReachabilityModel();
  /// Throws intercept::Error if the options are invalid.
  explicit ReachabilityModel(const ReachabilityOptions& options);

  const ReachabilityOptions& options() const { return options_; }

  /// Minimum time [s] from (p_from, v_from) to rest at p_to, latency included.
  double min_time(const Eigen::Vector3d& p_from, const Eigen::Vector3d& v_from,
                  const Eigen::Vector3d& p_to) const;
  /// min_time(...) <= time_available_s, tested without the bisection (the cheap
  /// test planners run on every candidate point); false for non-finite input.
  bool can_reach(const Eigen::Vector3d& p_from, const Eigen::Vector3d& v_from,
                 const Eigen::Vector3d& p_to, double time_available_s) const;
  /// The time-optimal motion itself (time_s == min_time(...)).
  ReachProfile profile(const Eigen::Vector3d& p_from, const Eigen::Vector3d& v_from,
                       const Eigen::Vector3d& p_to) const;

 private:
  ReachabilityOptions options_;
  AxisLimits vertical_;
  double a_xy_ = 0.0;
  double drag_ = 0.0;
};

}  // namespace intercept::planning
