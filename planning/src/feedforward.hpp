#pragma once
// Private helpers the planners share: yaw towards a point, finiteness of the UAV
// state (the feed-forward reference is the public ReferenceTracker).

#include <Eigen/Core>

#include <cmath>
#include <optional>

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

/// PlannerConfig::plane with its normal made unit (n . p = offset_m); x = 0 when there is none.
inline PlaneConstraint unit_plane(const std::optional<PlaneConstraint>& plane) {
  if (!plane) return PlaneConstraint{};
  const double n = plane->normal.norm();
  return PlaneConstraint{plane->normal / n, plane->offset_m / n};
}

/// p moved along the unit normal onto the plane.
inline Eigen::Vector3d project_onto(const PlaneConstraint& unit, const Eigen::Vector3d& p) {
  return p - (unit.normal.dot(p) - unit.offset_m) * unit.normal;
}

/// The setpoint's feed-forward velocity and acceleration without their components along the
/// unit normal (the UAV stays in the plane).
inline void keep_in_plane(const PlaneConstraint& unit, Setpoint& setpoint) {
  setpoint.v_world -= unit.normal.dot(setpoint.v_world) * unit.normal;
  setpoint.a_world -= unit.normal.dot(setpoint.a_world) * unit.normal;
}

inline bool finite_state(const UavState& uav) {
  return uav.p_world.allFinite() && uav.v_world.allFinite() && std::isfinite(uav.yaw_rad);
}

}  // namespace intercept::planning::detail
