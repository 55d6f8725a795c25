#pragma once
// "catch-probability": plans with the predicted tube, not only its mean.
//
// Every call (every camera frame) it replans from scratch over candidate intercept points
// along the predicted path (sampled as PredictionPlanner does: every sample_dt_s from now to
// the path's end, heights in [min_height_m, max_height_m]; with PlannerConfig::plane, the
// path's crossings of that plane, and every setpoint projected onto it). For the candidate at time
// t_i, mean p_i, velocity v_i and position covariance P_i (PredictedPath::covariance, interpolated
// linearly in time between path points; zero when the path has none):
//
//  1. The ball passes the plane through p_i normal to m (m = v_i / |v_i|; with
//     PlannerConfig::plane, the constraint plane's normal) at p_i + d, d ~ N(0, S_i), and at
//     t_i + e: to first order, with the crossing time a function of the state,
//       S_i = B Phi P_i Phi^T B^T,  Phi = I - v_i m^T / (m . v_i),  var(e) = m^T P_i m / (m .
//       v_i)^2
//     (B the 2x3 orthonormal basis of the plane; Phi moves an error along v_i onto the plane,
//     so the crossing time's uncertainty is included; for m = v_i / |v_i|, Phi = I - m m^T).
//  2. Time the UAV has: tau_i = t_i - now - margin_s - catch_time_sigmas sd(e) (the ball may
//     come early; 0 by default: on 200 throws of seed 2026, 2 cost the ideal world 2 and the
//     real world 11 points of success against 0, as the tube's early spread delays the choice).
//  3. Slack: if the UAV can reach p_i within tau_i (ReachabilityModel::can_reach), the
//     largest s in [0, s_max] such that it could still reach p_i + s u (u the unit vector
//     from the UAV to p_i) within tau_i (bisection): how far the catch point may still move
//     and be reached. s_max = 3 sqrt(lambda_max(S_i)).
//  4. Catch probability: P_i = Pr(|d| <= r + s_i), r = catch_radius_m, for a reachable p_i.
//     For an unreachable p_i (with catch_offset_candidates, the default): the reachable point
//     q_i nearest to it on the segment from the UAV (bisection), and
//     P_i = Pr(|d - B (q_i - p_i)| <= r) (offset_disc_probability); 0 if not even the UAV's
//     own position is reachable in time. The disc probability of a 2-D Gaussian,
//     with d = L y, y ~ N(0, I) in polar form (|y|^2 is chi-square with 2 degrees of freedom,
//     exponential):
//       Pr(|d| <= rho) = 1/(2 pi) int_0^2pi (1 - exp(-rho^2 / (2 q(phi)))) dphi,
//       q(phi) = l1 cos^2 phi + l2 sin^2 phi  (l1, l2 the eigenvalues of S),
//     by the midpoint rule over 16 nodes of a quarter period (q is even and pi-periodic;
//     exact for isotropic S).
//  5. Choice: among the candidates with P_i >= (1 - catch_probability_tie) max P, the one
//     within 0.3 m of the current target (no jumping between equally good points), else the
//     earliest whose mean is reachable (as fastest), else the earliest.
//     If the largest is below catch_hedge_probability and the tube is wide there (its spread
//     sqrt(trace S) exceeds the catch radius), the UAV hedges: it flies to the P-weighted mean
//     of the candidates, the point that keeps the probability mass it can reach, instead of
//     committing to one point of the mean path or waiting. If no candidate has a probability
//     above 0.05: with best_effort_when_unreachable (the throw and replay scenarios), the
//     least-late candidate (as fastest's best effort); else the last target is kept (as
//     fastest keeps it when nothing is reachable).
//  6. Commit (catch_commit_s > 0; off by default): once the ball is due at the current target
//     within catch_commit_s, the target only moves to the new path's point nearest to it.
//  7. Yaw: faces the ball's predicted position now (horizontal bearing), which keeps it in
//     the camera's view while the UAV moves.
//
// Not in free flight: until a flight begins the planner behaves as cat-mouse-yaw
// (CatMousePlanner with yaw; its setpoint at most catch_follow_step_m from the UAV), once the ball
// has been seen slower than catch_flight_speed_m_s for catch_hold_confirm_s (0 by default; before
// that the UAV stays). A flight begins when the detections move faster than catch_flight_speed_m_s
// (the least-squares velocity of the detections of the last 0.1 s, at least 3 of them: a two-point
// difference of a stereo camera's depth at 6 m reads metres per second in the hand) and there is a
// predicted path; it ends when no detection came for catch_flight_lost_s and the predicted path (if
// any) ends before now (a ball that left the view keeps its flight). A held or carried ball
// (scenarios A-C, 0-1.2 m/s) never starts one.
//
// Frames: ENU world, z up. Units SI. plan() never throws and never allocates (the candidate
// buffers are sized to max_samples at construction).

#include <Eigen/Core>

#include <memory>
#include <vector>

#include "intercept/planning/cat_mouse_planner.hpp"
#include "intercept/planning/planner.hpp"
#include "intercept/planning/planner_config.hpp"
#include "intercept/planning/reachability.hpp"

namespace intercept::planning {
class ReferenceTracker;

/// Pr(|d| <= radius) for d ~ N(0, covariance) in the plane (the polar form above; a
/// covariance below (1e-4 m)^2 per axis counts as that floor). Never throws; 0 for a
/// non-finite input.
double disc_probability(const Eigen::Matrix2d& covariance, double radius_m);

/// Pr(|d - centre| <= radius), approximated as disc_probability(covariance, radius) times
/// exp(-1/2 c^T (covariance + radius^2/4 I)^-1 c): exact at c = 0, and for c away from 0 the
/// Gaussian of the disc's own second moment (radius^2 / 4 per axis) convolved with d's.
double offset_disc_probability(const Eigen::Matrix2d& covariance, const Eigen::Vector2d& centre,
                               double radius_m);

/// What the last plan() of a CatchProbabilityPlanner did (for logs and tests).
struct CatchPlanDebug {
  enum class Status {
    kNotInFlight,  ///< held or carried (or never seen): cat-mouse-yaw's setpoint
    kConfirming,   ///< seen slow for less than catch_hold_confirm_s: the UAV stays
    kTarget,       ///< flew to the most probable candidate
    kHedge,        ///< the estimate is wide: flew to the probability-weighted mean
    kCommitted,    ///< within commit_s of the target: moved to the new path's nearest point
    kBestEffort,   ///< nothing reachable with a usable chance: the least-late candidate
    kHold,         ///< in flight, nothing usable: the last target (or the hold point) kept
    kBadUavState,  ///< the UAV state was not finite: the last setpoint repeated
  };
  Status status = Status::kNotInFlight;
  int candidates = 0;               ///< candidate points examined
  int reachable = 0;                ///< of which reachable within their time
  double best_probability = 0.0;    ///< the largest P_i
  double target_t_s = 0.0;          ///< the ball's time at the chosen candidate
  double detected_speed_m_s = 0.0;  ///< the flight test's speed
};

const char* to_string(CatchPlanDebug::Status status);

class CatchProbabilityPlanner final : public Planner {
 public:
  /// Throws intercept::Error if the config is invalid.
  explicit CatchProbabilityPlanner(const PlannerConfig& config = {});
  ~CatchProbabilityPlanner() override;

  Setpoint plan(const PlannerInput& input) override;
  void reset(const Setpoint& hold) override;
  std::string name() const override { return "catch-probability"; }
  bool uses_covariance() const override { return true; }

  const CatchPlanDebug& last_plan() const { return debug_; }

 private:
  struct Candidate {
    double t_s = 0.0;
    Eigen::Vector3d p_world = Eigen::Vector3d::Zero();
    double probability = 0.0;
    double spread_m = 0.0;  ///< sqrt(trace S_i)
    double slack_m = -1.0;  ///< s_i; -1 for an unreachable mean
  };
  struct Detection {
    double t_s = 0.0;
    Eigen::Vector3d p_world = Eigen::Vector3d::Zero();
  };

  void remember_detection(const PlannerInput& input);
  double detected_speed(double now) const;
  bool usable(const Eigen::Vector3d& p) const;
  Eigen::Vector3d project(const Eigen::Vector3d& p) const;
  Setpoint finish(Setpoint setpoint, const PlannerInput& input);

  PlannerConfig config_;
  ReachabilityModel reach_;
  Feedforward feedforward_;
  std::unique_ptr<ReferenceTracker> tracker_;  ///< allocated once, at construction
  PlaneConstraint plane_;              ///< config_.plane with its normal made unit (x = 0 without)
  CatMousePlanner cat_mouse_;          ///< the not-in-flight behaviour
  std::vector<Candidate> candidates_;  ///< sized max_samples at construction
  static constexpr int kDetections = 8;
  Detection detections_[kDetections];
  int detection_count_ = 0;
  int detection_head_ = 0;
  bool in_flight_ = false;
  double slow_since_s_ = 0.0;  ///< since when the ball is seen slow (NaN: not slow)
  Setpoint hold_;
  Setpoint last_;
  bool has_hold_ = false;
  bool has_target_ = false;
  Eigen::Vector3d target_ = Eigen::Vector3d::Zero();
  double target_t_s_ = 0.0;
  double yaw_rad_ = 0.0;
  CatchPlanDebug debug_;
};

}  // namespace intercept::planning
