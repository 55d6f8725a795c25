#pragma once
// "cat-mouse" and "cat-mouse-yaw": the seed paper's Method 1 (scenarios A, B, C).
//
// The setpoint is the latest detected ball position (world frame), its height
// clamped to [min_height_m, max_height_m]. "cat-mouse" keeps the yaw it was
// reset to. "cat-mouse-yaw" also yaws to face the ball (horizontal bearing
// from the UAV to the latest detection) whenever the ball, detected in this
// frame, sits more than yaw_image_threshold of the half width off the image
// centre (|offset_normalized.x| > threshold); otherwise it keeps its yaw.
// Without any detection (or with a non-finite one) it holds the last target,
// or the hold point given to reset(). Feed-forward: PlannerConfig::feedforward,
// by default none (the paper's plain position setpoint).

#include <memory>

#include "intercept/planning/planner.hpp"
#include "intercept/planning/planner_config.hpp"

namespace intercept::planning {
class ReferenceTracker;

class CatMousePlanner final : public Planner {
 public:
  /// Throws intercept::Error if the config is invalid.
  explicit CatMousePlanner(const PlannerConfig& config = {}, bool yaw_to_ball = false);
  ~CatMousePlanner() override;

  Setpoint plan(const PlannerInput& input) override;
  void reset(const Setpoint& hold) override;
  std::string name() const override { return yaw_to_ball_ ? "cat-mouse-yaw" : "cat-mouse"; }

 private:
  PlannerConfig config_;
  Feedforward feedforward_;
  std::unique_ptr<ReferenceTracker> tracker_;  ///< allocated once, at construction
  bool yaw_to_ball_;
  Setpoint hold_;
  bool has_hold_ = false;
  Eigen::Vector3d target_ = Eigen::Vector3d::Zero();
  double yaw_rad_ = 0.0;
};

}  // namespace intercept::planning
