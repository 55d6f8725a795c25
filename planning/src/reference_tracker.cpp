#include "intercept/planning/reference_tracker.hpp"

#include <cmath>

namespace intercept::planning {
namespace {

// The reach model's own bang-coast-bang options with the given latency.
ReachabilityOptions reference_options(const PlannerConfig& config, double latency_s) {
  config.validate();
  ReachabilityOptions options = config.reach;
  options.kind = ReachModelKind::kBangCoastBang;
  options.limits.response_latency_s = latency_s;
  return options;
}

}  // namespace

ReferenceTracker::ReferenceTracker(const PlannerConfig& config)
    : config_(config),
      model_(reference_options(config, 0.0)),
      start_model_(reference_options(config, config.feedforward_start_latency_s)) {}

void ReferenceTracker::apply(Feedforward mode, double now, const UavState& uav,
                             Setpoint& setpoint) {
  setpoint.v_world.setZero();
  setpoint.a_world.setZero();
  if (mode == Feedforward::kNone || !std::isfinite(now)) {
    active_ = false;
    return;
  }
  Eigen::Vector3d p_ref = uav.p_world, v_ref = uav.v_world;
  bool resynced = !active_;
  if (active_) {
    profile_.sample(now - t0_, &p_ref, &v_ref, nullptr);
    if (!p_ref.allFinite() || !v_ref.allFinite() ||
        (p_ref - uav.p_world).norm() > config_.feedforward_resync_m ||
        (v_ref - uav.v_world).norm() > config_.feedforward_resync_m_s) {
      p_ref = uav.p_world;
      v_ref = uav.v_world;
      resynced = true;
    }
  }
  // The same target, the reference on track: keep the profile (replanning a split 2-D profile
  // from its own state is not time-consistent, the remaining time would slip).
  const bool keep = active_ && !resynced && setpoint.p_world == target_;
  if (!keep) {
    // From the measured state the UAV first has to tilt: the reference waits the model's
    // latency (its acceleration is fed that much ahead); from its own state it goes on.
    profile_ = (resynced ? start_model_ : model_).profile(p_ref, v_ref, setpoint.p_world);
    t0_ = now;
    target_ = setpoint.p_world;
  }
  active_ = std::isfinite(profile_.time_s);
  if (!active_) return;
  Eigen::Vector3d p_c, v_c, a_c;
  const double t = now - t0_;
  profile_.sample(t + config_.feedforward_lookahead_s, &p_c, &v_c, nullptr);
  profile_.sample(t + config_.feedforward_acceleration_lead_s, nullptr, nullptr, &a_c);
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

}  // namespace intercept::planning
