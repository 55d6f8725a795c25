#include "intercept/planning/cat_mouse_planner.hpp"

#include <algorithm>
#include <cmath>

#include "feedforward.hpp"

namespace intercept::planning {

CatMousePlanner::CatMousePlanner(const PlannerConfig& config, bool yaw_to_ball)
    : config_((config.validate(), config)),
      feedforward_(config.feedforward.value_or(Feedforward::kNone)),
      tracker_(std::make_unique<ReferenceTracker>(config)),
      yaw_to_ball_(yaw_to_ball) {}

CatMousePlanner::~CatMousePlanner() = default;

void CatMousePlanner::reset(const Setpoint& hold) {
  if (hold.finite()) {  // a non-finite hold keeps the previous one
    hold_ = hold;
    has_hold_ = true;
  }
  target_ = hold_.p_world;
  yaw_rad_ = hold_.yaw_rad;
  tracker_->reset();
}

Setpoint CatMousePlanner::plan(const PlannerInput& input) {
  const bool uav_ok = detail::finite_state(input.uav);
  if (!has_hold_ && uav_ok) {
    // Never reset: hold where the UAV is rather than at the origin.
    hold_.p_world = input.uav.p_world;
    hold_.yaw_rad = input.uav.yaw_rad;
    has_hold_ = true;
    target_ = hold_.p_world;
    yaw_rad_ = hold_.yaw_rad;
  }
  if (input.latest_detection_world && input.latest_detection_world->allFinite()) {
    const Eigen::Vector3d& ball = *input.latest_detection_world;
    target_ = ball;
    target_.z() = std::clamp(ball.z(), config_.min_height_m, config_.max_height_m);
    if (yaw_to_ball_ && uav_ok && input.image &&
        std::abs(input.image->offset_normalized.x()) > config_.yaw_image_threshold) {
      yaw_rad_ = detail::yaw_towards(input.uav.p_world, ball, config_.min_yaw_distance_m, yaw_rad_);
    }
  }
  Setpoint setpoint;
  setpoint.p_world = target_;
  setpoint.yaw_rad = yaw_rad_;
  if (uav_ok) tracker_->apply(feedforward_, input.t_s, input.uav, setpoint);
  return setpoint.finite() ? setpoint : hold_;
}

}  // namespace intercept::planning
