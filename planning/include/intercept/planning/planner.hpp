#pragma once
// The planner interface: every camera frame, a planner turns what is known of
// the ball (the estimator's state and its predicted path) and of the UAV into
// a Setpoint. Planners do not know which estimator produced their input.
//
// Frames: ENU world (z up); yaw about +z from +x. Units SI.
//
// Contract of plan() (the per-frame path): never throws, never allocates in
// steady state, and always returns a finite setpoint; with no estimate, no
// path or no reachable point it holds a sensible setpoint (the last one, or
// the hold point given to reset()), never the origin and never NaN.

#include <Eigen/Core>

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "intercept/planning/planner_config.hpp"
#include "intercept/planning/setpoint.hpp"
#include "intercept/prediction/predictor.hpp"

namespace intercept::planning {

/// The UAV as odometry reports it.
struct UavState {
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();  ///< body origin [m]
  Eigen::Vector3d v_world = Eigen::Vector3d::Zero();  ///< [m/s]
  double yaw_rad = 0.0;
};

/// Where the latest detection sits in the camera image.
struct ImageObservation {
  /// Horizontal and vertical pixel offset of the ball from the principal
  /// point, normalised by half the image size: -1 left/top edge, +1 right/bottom edge.
  Eigen::Vector2d offset_normalized = Eigen::Vector2d::Zero();
};

struct PlannerInput {
  double t_s = 0.0;
  UavState uav;
  /// The estimator's ball state in the predictor's form (Estimate::to_ball_state);
  /// nullptr while the estimator has no estimate.
  const prediction::BallState* ball = nullptr;
  /// The predicted path from `ball`; nullptr (or empty) when there is none.
  const prediction::PredictedPath* path = nullptr;
  /// The latest detected ball position (world frame) and its time; empty if never seen.
  std::optional<Eigen::Vector3d> latest_detection_world;
  double latest_detection_t_s = 0.0;
  /// Set when the ball was detected in this very frame.
  std::optional<ImageObservation> image;
};

class Planner {
 public:
  virtual ~Planner() = default;
  /// One camera frame's plan. See the contract above.
  virtual Setpoint plan(const PlannerInput& input) = 0;
  /// Forget everything (a new episode); `hold` is the setpoint to keep until
  /// there is something better (the UAV's start position and yaw).
  virtual void reset(const Setpoint& hold) = 0;
  /// The registry name, e.g. "hover".
  virtual std::string name() const = 0;
  /// True if plan() reads the path's covariance (PredictedPath::covariance): callers then
  /// predict with the estimate's covariance (Estimate::to_ball_state), which costs more.
  virtual bool uses_covariance() const { return false; }
};

/// Throws intercept::Error for an unknown name, listing the known ones.
/// Names: "cat-mouse", "cat-mouse-yaw" (CatMousePlanner), "shortest", "fastest"
/// (PredictionPlanner), "catch-probability" (CatchProbabilityPlanner), "hover"
/// (HoverPlanner). Default PlannerConfig.
std::unique_ptr<Planner> make_planner(const std::string& name);
/// The same with a config; throws intercept::Error if it is invalid (PlannerConfig::validate).
std::unique_ptr<Planner> make_planner(const std::string& name, const PlannerConfig& config);
/// The names make_planner() accepts.
std::vector<std::string> planner_names();

}  // namespace intercept::planning
