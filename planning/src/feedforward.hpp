#pragma once
// Private helpers the planners share: yaw towards a point, finiteness of the UAV
// state (the feed-forward reference is the public ReferenceTracker).

#include <Eigen/Core>

#include <cmath>

#include "intercept/planning/planner.hpp"
#include "intercept/planning/reference_tracker.hpp"

namespace intercept::planning::detail {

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
