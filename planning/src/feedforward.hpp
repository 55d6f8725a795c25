#pragma once
// Private helpers the planners share: the feed-forward reference, yaw towards
// a point, finiteness of the UAV state.

#include <Eigen/Core>

#include <cmath>

#include "intercept/planning/planner.hpp"
#include "intercept/planning/planner_config.hpp"
#include "intercept/planning/reachability.hpp"

namespace intercept::planning::detail {

/// The feed-forward of Feedforward::kProfile / kTracking: a reference motion
/// (a bang-coast-bang profile without latency) replanned at every call from the
/// reference's own state, not from the measured one, so that it stays smooth
/// (replanning a time-optimal profile from the measured state at 30 Hz is a
/// bang-bang controller: it limit-cycles around the target). The reference is
/// re-synchronised with the UAV when they drift apart by more than the config's
/// feedforward_resync_m / feedforward_resync_m_s, and at reset.
class ReferenceTracker {
 public:
  explicit ReferenceTracker(const PlannerConfig& config)
      : config_(config), model_(reference_options(config)) {}

  void reset() { active_ = false; }

  /// Fills setpoint.v_world / a_world towards setpoint.p_world (zero for kNone or
  /// when anything is not finite).
  void apply(Feedforward mode, double now, const UavState& uav, Setpoint& setpoint) {
    setpoint.v_world.setZero();
    setpoint.a_world.setZero();
    if (mode == Feedforward::kNone || !std::isfinite(now)) {
      active_ = false;
      return;
    }
    Eigen::Vector3d p_ref = uav.p_world, v_ref = uav.v_world;
    if (active_) {
      profile_.sample(now - t0_, &p_ref, &v_ref, nullptr);
      if (!p_ref.allFinite() || !v_ref.allFinite() ||
          (p_ref - uav.p_world).norm() > config_.feedforward_resync_m ||
          (v_ref - uav.v_world).norm() > config_.feedforward_resync_m_s) {
        p_ref = uav.p_world;
        v_ref = uav.v_world;
      }
    }
    profile_ = model_.profile(p_ref, v_ref, setpoint.p_world);
    t0_ = now;
    active_ = std::isfinite(profile_.time_s);
    if (!active_) return;
    Eigen::Vector3d p_c, v_c, a_c;
    profile_.sample(config_.feedforward_lookahead_s, &p_c, &v_c, nullptr);
    profile_.sample(config_.feedforward_acceleration_lead_s, nullptr, nullptr, &a_c);
    Eigen::Vector3d v_ff = v_c;
    if (mode == Feedforward::kTracking) {
      const Eigen::Vector3d gain(config_.controller_xy_p, config_.controller_xy_p,
                                 config_.controller_z_p);
      v_ff += gain.cwiseProduct(p_c - setpoint.p_world) +
              config_.feedforward_position_gain * (p_c - uav.p_world);
      a_c += config_.feedforward_velocity_gain * (v_c - uav.v_world);
    }
    if (!v_ff.allFinite() || !a_c.allFinite()) {
      active_ = false;
      return;
    }
    setpoint.v_world = v_ff;
    setpoint.a_world = a_c;
  }

 private:
  static ReachabilityOptions reference_options(const PlannerConfig& config) {
    ReachabilityOptions options;
    options.kind = ReachModelKind::kBangCoastBang;
    options.limits = config.reach.limits;
    options.limits.response_latency_s = 0.0;
    options.limits.max_horizontal_acceleration_m_s2 *= config.feedforward_acceleration_scale;
    options.limits.max_acceleration_up_m_s2 *= config.feedforward_acceleration_scale;
    options.limits.max_acceleration_down_m_s2 *= config.feedforward_acceleration_scale;
    return options;
  }

  PlannerConfig config_;
  ReachabilityModel model_;
  ReachProfile profile_;
  double t0_ = 0.0;
  bool active_ = false;
};

/// Heading [rad] from `from` to `to` in the horizontal plane; `keep` when they are
/// closer than min_distance (or anything is not finite).
inline double yaw_towards(const Eigen::Vector3d& from, const Eigen::Vector3d& to,
                          double min_distance, double keep) {
  const Eigen::Vector2d d = (to - from).head<2>();
  if (!d.allFinite() || !(d.norm() >= min_distance) || d.isZero(0.0)) return keep;
  return std::atan2(d.y(), d.x());
}

inline bool finite_state(const UavState& uav) {
  return uav.p_world.allFinite() && uav.v_world.allFinite() && std::isfinite(uav.yaw_rad);
}

}  // namespace intercept::planning::detail
