#pragma once
// PlannerConfig: the settings every planner of the registry reads (each uses
// the fields that concern it). make_planner(name, config) validates it.
//
// Frames: world ENU, z up. Units SI.

#include <Eigen/Core>

#include <optional>

#include "intercept/planning/reachability.hpp"

namespace intercept::planning {

/// How a planner fills the setpoint's feed-forward (v_world, a_world).
///
/// The sim's PX4-style controller runs v_sp = K_p (p_sp - p) + v_ff and
/// a_sp = K_v (v_sp - v) + ... + a_ff. Its position loop alone is slow (K_p
/// 0.95 1/s: measured in the sim, a 1 m step settles within 0.1 m after 3.3 s), too
/// slow for a 1 s throw.
///
/// Both feed-forward modes follow a reference: the reachability model's own
/// bang-coast-bang profile (PlannerConfig::reach, its scaled accelerations; from the
/// measured state with its response latency, from the reference's own state without),
/// kept while the target stays and replanned when it moves. Replanning from the measured state
/// instead would be a bang-bang controller at the camera rate and limit-cycles around the target;
/// the reference restarts from the measured state only when they drift apart (feedforward_resync_m,
/// _m_s) or after reset(). It is sampled at feedforward_lookahead_s for (p_c, v_c) and
/// feedforward_acceleration_lead_s for a_c.
enum class Feedforward {
  /// Zero feed-forward: a plain position setpoint (the paper's planners).
  kNone,
  /// v_ff = v_c, a_ff = a_c. The position term comes on top, so the UAV flies
  /// faster than the reference and overshoots the target.
  kProfile,
  /// v_ff = v_c + K_p (p_c - p_sp) + K_fp (p_c - p), a_ff = a_c + K_fv (v_c - v):
  /// the controller's v_sp becomes v_c + (K_p + K_fp) (p_c - p), i.e. it tracks the
  /// reference as a PX4 trajectory setpoint (p_c, v_c, a_c) would, with extra
  /// feedback, while p_sp stays the target (at the end of the reference p_c = p_sp,
  /// v_c = 0: a position hold with the extra gain).
  kTracking,
};

/// A plane n . p = offset_m (n need not be unit; it is normalised).
struct PlaneConstraint {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitX();
  double offset_m = 0.0;
};

struct PlannerConfig {
  ReachabilityOptions reach;
  /// A predicted point is reachable if reach time <= (ball time - now) - margin_s [s].
  double margin_s = 0.1;
  /// The ball counts as caught when its centre passes within this distance of the UAV's
  /// centre [m] (the sim's EpisodeConfig::catch_radius_m, the seed paper's 0.2 m); planners
  /// that weigh the chance of a catch (catch-probability) read it.
  double catch_radius_m = 0.2;
  /// Candidate points and cat-mouse targets stay within [min, max] height (z) [m].
  double min_height_m = 0.5;
  double max_height_m = 10.0;
  /// The predicted path is sampled (PredictedPath::at) every sample_dt_s from now to its end [s].
  double sample_dt_s = 0.005;
  /// At most this many samples per plan (longer paths are cut at the far end).
  int max_samples = 4000;
  /// cat-mouse-yaw: yaw towards the ball when |image x offset| exceeds this
  /// fraction of the half width (0.5: halfway to the edge), in (0, 1].
  double yaw_image_threshold = 0.5;
  /// Below this horizontal distance to the ball the yaw is kept (its bearing is ill-defined) [m].
  double min_yaw_distance_m = 0.3;
  /// Empty: the planner's own default (cat-mouse and cat-mouse-yaw kNone, the paper's
  /// plain position setpoint; shortest and fastest kTracking).
  std::optional<Feedforward> feedforward;
  /// Where the feed-forward samples the reference's position and velocity (p_c, v_c),
  /// from now [s]: about one camera frame, since the setpoint is held that long.
  double feedforward_lookahead_s = 0.033;
  /// ... and its acceleration (a_c) [s]: ahead by the UAV's tilt lag (its acceleration
  /// follows the command ~0.15 s late in the sim), so that it starts braking in time.
  double feedforward_acceleration_lead_s = 0.15;
  /// A reference started from the measured state (the first plan, a resync) first coasts at
  /// the measured velocity for this long [s]: the UAV's tilt lag (time constant 0.154 s), so
  /// that the UAV, its acceleration fed feedforward_acceleration_lead_s ahead, starts with it.
  double feedforward_start_latency_s = 0.15;
  /// kTracking's own feedback gains K_fp [1/s], K_fv [1/s] on the reference, on top of the
  /// controller's (MPC_XY_P 0.95, MPC_XY_VEL_P_ACC 1.8, which alone leave the lagging
  /// UAV 0.1-0.3 m off the target when the reference arrives, and the last centimetres
  /// then take up to a second). With 4 and 8 and the reach model's defaults the UAV
  /// comes within 0.05 m of the target at 0.80-1.02 of the model's time
  /// (tests/integration/test_reach_model.cpp: 500 random starts and targets). A larger
  /// K_fp tracks tighter still but chases the moving catch point: with K_fp 8 the
  /// ideal-world throw campaign (ekf-drag-magnus, fastest) caught 92.5% instead of 98.5%.
  double feedforward_position_gain = 4.0;
  double feedforward_velocity_gain = 8.0;
  /// The reference restarts from the measured state when it is this far from it [m], [m/s].
  double feedforward_resync_m = 2.0;
  double feedforward_resync_m_s = 4.0;
  /// The controller's position gains for Feedforward::kTracking [1/s] (MPC_XY_P, MPC_Z_P).
  double controller_xy_p = 0.95;
  double controller_z_p = 1.0;
  /// shortest/fastest: once the ball is due at the current target within commit_s,
  /// the target is no longer re-chosen, only moved to the new path's point nearest
  /// to it (the latency the reach model charges on every replan would otherwise
  /// make the UAV's own spot "unreachable" in the last moments and the choice jump) [s].
  /// 0 disables.
  double commit_s = 0.5;
  /// shortest/fastest: only points of the predicted path on this plane (its
  /// crossings) are candidates, and every setpoint (hold points and feed-forward
  /// included) is projected onto it, so the UAV stays in the plane (scenario `plane`).
  std::optional<PlaneConstraint> plane;
  /// shortest/fastest/catch-probability: with no reachable point (catch-probability: no
  /// candidate with a chance above 0.05), fly to the least-late one (the smallest reach time
  /// minus ball time) instead of holding. Off: hold (the brief's rule). The throw and replay
  /// scenarios turn it on.
  bool best_effort_when_unreachable = false;
  /// catch-probability (catch_probability_planner.hpp): below this best catch probability the
  /// estimate counts as wide and the UAV hedges, in [0, 1] (0: never hedge).
  double catch_hedge_probability = 0.5;
  /// catch-probability: candidates with at least (1 - this) times the best probability tie;
  /// the earliest wins, in [0, 1). 0.2 chosen on 200 throws of seed 2026 (0.02-0.5 tried).
  double catch_probability_tie = 0.2;
  /// catch-probability: a flight begins when the detections move faster than this [m/s]
  /// (a held or carried ball in scenarios A-C moves at 0-1.2 m/s, a throw at 5-15 m/s; the
  /// real-world camera's depth noise at 6 m, 9 cm per detection, reads 1.2 m/s of speed in a
  /// held ball over the flight test's four detections).
  double catch_flight_speed_m_s = 4.0;
  /// catch-probability: a ball seen slower than catch_flight_speed_m_s for this long is held
  /// or carried, and the planner follows it as cat-mouse-yaw; before that the UAV stays [s].
  /// 0 (follow at once) since the flight test fits its speed over >= 3 detections: while
  /// tuning (400 throws of seed 2026, real world), 0.3 s cost ekf-drag-magnus 2.3 and
  /// ceres-drag-magnus 2.2 points of success.
  double catch_hold_confirm_s = 0.0;
  /// catch-probability: while it follows a held or carried ball (cat-mouse-yaw), its setpoint
  /// lies at most this far from the UAV [m] (0: no limit). cat-mouse-yaw's setpoint is the ball:
  /// a step of 6 m towards a thrower's hand saturates the position controller at full tilt,
  /// which pitches the camera down as the ball is released upwards, and the ball leaves the
  /// view. 1.5 m chosen on 400 throws each of seeds 2026 and 2028 (real world): 1-2 m lifted
  /// ekf-drag-magnus by 6.0-8.6 points on both against no limit (seed 2026: 0.3 m +1.5, 3 m
  /// +2.7).
  double catch_follow_step_m = 1.5;
  /// catch-probability: once the ball is due at the current target within this, the target
  /// only moves to the new path's point nearest to it (as commit_s for fastest) [s]; 0 (the
  /// default) re-chooses every frame: while tuning (400 throws of seed 2026, real world),
  /// committing at 0.5 s cost ekf-drag-magnus 6.0 and ceres-drag-magnus 6.3 points of success.
  double catch_commit_s = 0.0;
  /// catch-probability: also score candidates whose mean is unreachable, by the chance that the
  /// ball passes within the catch radius of the nearest reachable point (off: they score 0).
  bool catch_offset_candidates = true;
  /// catch-probability: the UAV must be there this many standard deviations of the crossing
  /// time before the ball's mean time (on top of margin_s), >= 0.
  double catch_time_sigmas = 0.0;
  /// catch-probability: a flight ends after this long without a detection [s].
  double catch_flight_lost_s = 0.5;

  /// Throws intercept::Error naming the first invalid field and its value.
  void validate() const;
};

}  // namespace intercept::planning
