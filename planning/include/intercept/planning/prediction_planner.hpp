#pragma once
// "shortest" and "fastest": the seed paper's Methods 2 and 3 (scenarios D, E,
// `plane`, `throw`) on the predicted ball path.
//
// Every call (every camera frame) it replans from scratch:
//  1. candidates: the path sampled with PredictedPath::at every sample_dt_s
//     from max(now, path start) to the path's end (the last sample at the end),
//     keeping finite points with height in [min_height_m, max_height_m]; with
//     PlannerConfig::plane, the candidates are instead the path's crossings of
//     that plane (sign changes of n . p - d between samples, refined by bisection,
//     or samples within 1e-6 m of it, as the end of a path stopped at the plane).
//  2. reachable: ReachabilityModel::can_reach(uav, point, t_point - now - margin_s).
//  3. choice: "shortest" the reachable point nearest the UAV (paper Method 2);
//     "fastest" the earliest reachable point (paper Method 3), its time refined by
//     bisection between the last unreachable sample and the first reachable one.
//  (commit: once the ball is due at the current target within commit_s, the
//  target is only moved to the new path's point nearest to it.)
//  4. yaw: face the ball's predicted position now (or its estimate, or the latest
//     detection) horizontally; kept when closer than min_yaw_distance_m.
//  5. feed-forward towards the target (PlannerConfig::feedforward, default kTracking).
// With no estimate, no path or no reachable point it holds the last chosen
// target of this episode, else the hold point of reset() (best_effort_when_unreachable:
// the least-late point instead). Never the origin, never NaN. No allocation.

#include <memory>

#include "intercept/planning/planner.hpp"
#include "intercept/planning/planner_config.hpp"
#include "intercept/planning/reachability.hpp"

namespace intercept::planning {
class ReferenceTracker;

/// What the last plan() did (for logs and tests).
struct PlanDebug {
  enum class Status {
    kNewTarget,       ///< a reachable point was chosen this frame
    kCommitted,       ///< within commit_s of the target: moved to the new path's nearest point
    kBestEffort,      ///< none reachable: the least-late point (best_effort_when_unreachable)
    kHoldLastTarget,  ///< none reachable / no path: the last chosen target kept
    kHoldPoint,       ///< nothing chosen yet this episode: the reset() point
    kBadUavState,     ///< the UAV state was not finite: the last setpoint repeated
  };
  Status status = Status::kHoldPoint;
  int samples = 0;  ///< candidate points examined
  /// Reachable points found; a lower bound, as the scan skips the reach test where it
  /// cannot change the choice (shortest: points no nearer than the best so far;
  /// fastest: everything after the first).
  int reachable = 0;
  /// The ball's time at the chosen point (kNewTarget, kCommitted, kBestEffort).
  double target_t_s = 0.0;
  double reach_time_s = 0.0;  ///< the UAV's reach time to the setpoint's point from now
};

const char* to_string(PlanDebug::Status status);

class PredictionPlanner final : public Planner {
 public:
  enum class Mode { kShortest, kFastest };
  /// Throws intercept::Error if the config is invalid.
  explicit PredictionPlanner(Mode mode, const PlannerConfig& config = {});
  ~PredictionPlanner() override;

  Setpoint plan(const PlannerInput& input) override;
  void reset(const Setpoint& hold) override;
  std::string name() const override { return mode_ == Mode::kShortest ? "shortest" : "fastest"; }

  const PlanDebug& last_plan() const { return debug_; }
  Mode mode() const { return mode_; }

 private:
  bool usable(const Eigen::Vector3d& p) const;
  Eigen::Vector3d project(const Eigen::Vector3d& p) const;

  Mode mode_;
  PlannerConfig config_;
  ReachabilityModel reach_;
  Feedforward feedforward_;
  std::unique_ptr<ReferenceTracker> tracker_;  ///< allocated once, at construction
  PlaneConstraint plane_;  ///< config_.plane with its normal made unit (x = 0 without)
  Setpoint hold_;
  Setpoint last_;
  bool has_hold_ = false;
  bool has_target_ = false;
  Eigen::Vector3d target_ = Eigen::Vector3d::Zero();
  double target_t_s_ = 0.0;
  double yaw_rad_ = 0.0;
  PlanDebug debug_;
};

}  // namespace intercept::planning
