#pragma once
// ReferenceTracker: flies the UAV to a point through the position controller's
// feed-forward (Feedforward::kProfile / kTracking), as the planners do; public so
// that tests and other planners can fly to a point the same way.
//
// The reference is the bang-coast-bang profile of the planners' reachability model
// (PlannerConfig::reach: its scaled accelerations and the drag, reachability.hpp), so
// that the UAV flies the motion the planners' reach times assume. Started from the
// measured state (the first plan, a resync, after reset()) it first coasts at the measured
// velocity for PlannerConfig::feedforward_start_latency_s while the UAV tilts (the model's
// own latency, 0.12 s, is a little shorter). It is planned once per target and kept while
// the target stays the same (replanning the split 2-D profile from its own state is not
// time-consistent: the remaining time would slip at every frame); when the target moves
// it is replanned from the reference's own state, not from the measured one, so that it
// stays smooth (replanning a time-optimal profile from the measured state at 30 Hz is a
// bang-bang controller: it limit-cycles around the target). The reference restarts from
// the measured state when they drift apart by more than the config's
// feedforward_resync_m / feedforward_resync_m_s, and after reset().
//
// Sampled feedforward_lookahead_s ahead of now for (p_c, v_c) and
// feedforward_acceleration_lead_s ahead for the acceleration: a_c is the reference's
// commanded (thrust) acceleration there, its dv/dt plus the drag it overcomes,
// c v(t_a) (the controller does not compensate the drag itself), i.e.
//   kProfile:  v_ff = v_c,  a_ff = a_c
//   kTracking: v_ff = v_c + K_p (p_c - p_sp) + K_fp (p_c - p),  a_ff = a_c + K_fv (v_c - v)
// with K_p the controller's position gains (controller_xy_p, controller_z_p) and K_fp,
// K_fv PlannerConfig's feedforward_position_gain, feedforward_velocity_gain.
//
// Frames: world ENU, z up. Units SI. apply() never throws and never allocates.

#include "intercept/planning/planner.hpp"
#include "intercept/planning/planner_config.hpp"
#include "intercept/planning/reachability.hpp"
#include "intercept/planning/setpoint.hpp"

namespace intercept::planning {

class ReferenceTracker {
 public:
  /// Throws intercept::Error if the config is invalid.
  explicit ReferenceTracker(const PlannerConfig& config);

  /// Forgets the reference: the next apply() starts from the measured state.
  void reset() { active_ = false; }

  /// Fills setpoint.v_world / a_world towards setpoint.p_world at time `now` [s] from
  /// the UAV's state (zero for kNone or when anything is not finite).
  void apply(Feedforward mode, double now, const UavState& uav, Setpoint& setpoint);

  /// The reference's reachability model for replans (PlannerConfig::reach, latency 0).
  const ReachabilityModel& reference_model() const { return model_; }
  /// The reference planned by the last apply(); valid while active().
  const ReachProfile& reference() const { return profile_; }
  bool active() const { return active_; }

 private:
  PlannerConfig config_;
  ReachabilityModel model_;        // replans from the reference's own state: no latency
  ReachabilityModel start_model_;  // starts from the measured state: the model's latency
  ReachProfile profile_;
  Eigen::Vector3d target_ = Eigen::Vector3d::Zero();
  double t0_ = 0.0;
  bool active_ = false;
};

}  // namespace intercept::planning
