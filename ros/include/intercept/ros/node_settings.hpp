#pragma once
// intercept_node's parameters, as plain values (no ROS, no C++20: the node's ROS 1 side, compiled
// as C++17 because ROS 1's message headers need it, fills them from the parameter server).
// pipeline.hpp's pipeline_options() turns them into PipelineOptions with the library's
// validation (intercept::Error naming the parameter).
//
// Unset optionals keep the library's defaults. Frames: world ENU, body FLU, camera optical.

#include <array>
#include <optional>
#include <string>

namespace intercept::ros {

struct NodeSettings {
  std::string estimator = "ekf-drag-magnus";  ///< ~estimator (the project's best)
  std::string planner = "fastest";            ///< ~planner
  std::string detector_config;                ///< ~detector_config: a detection JSON file
  // ~detection/...: the detector's thresholds (override the file).
  std::optional<std::array<int, 3>> rgb_min, rgb_max;  ///< ~detection/rgb_min, rgb_max
  std::optional<double> ball_radius_m;                 ///< ~detection/ball_radius
  std::optional<double> fringe_sigma;                  ///< ~detection/fringe_sigma
  std::optional<double> gate_sigma;                    ///< ~detection/gate_sigma
  std::optional<int> min_points;                       ///< ~detection/min_points
  /// ~extrinsics: X,Y,Z,QX,QY,QZ,QW, the camera optical frame in the body frame; unset: from
  /// /tf_static (the chain from ~body_frame to the cloud's frame).
  std::optional<std::array<double, 7>> extrinsics;
  // ~uav/...: planning::UavLimits (PX4's MPC_* names in uav_limits.hpp).
  std::optional<double> max_horizontal_speed_m_s;          ///< ~uav/max_horizontal_speed
  std::optional<double> max_horizontal_acceleration_m_s2;  ///< ~uav/max_horizontal_acceleration
  std::optional<double> max_speed_up_m_s;                  ///< ~uav/max_speed_up
  std::optional<double> max_speed_down_m_s;                ///< ~uav/max_speed_down
  std::optional<double> max_acceleration_up_m_s2;          ///< ~uav/max_acceleration_up
  std::optional<double> max_acceleration_down_m_s2;        ///< ~uav/max_acceleration_down
  std::optional<double> max_tilt_deg;                      ///< ~uav/max_tilt_deg
  std::optional<double> min_height_m, max_height_m;        ///< ~uav/min_height, max_height
  /// ~catch_radius: planning::PlannerConfig::catch_radius_m [m] (default 0.2, the sim's).
  std::optional<double> catch_radius_m;
  // ~camera/...: the intrinsics behind the planners' image observation (CameraModel in
  // pipeline.hpp): CameraModel::from_fov(width, height, hfov), then fx, fy, cx, cy override.
  // Defaults: the sim's camera (640 x 480, hfov 1.047 rad, principal point at the centre).
  std::optional<int> camera_width, camera_height;  ///< ~camera/width, height [px]
  std::optional<double> camera_hfov_rad;           ///< ~camera/hfov [rad]
  std::optional<double> camera_fx, camera_fy;      ///< ~camera/fx, fy [px] (camera_info K[0], K[4])
  std::optional<double> camera_cx, camera_cy;      ///< ~camera/cx, cy [px] (K[2], K[5])
  double max_pose_gap_s = 0.05;                    ///< ~max_odometry_gap
};

}  // namespace intercept::ros
