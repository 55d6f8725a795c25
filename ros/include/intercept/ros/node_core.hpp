#pragma once
// What intercept_node does with its messages, behind a C++17 interface (the node's ROS 1 side is
// C++17; the pipeline, pipeline.hpp, is C++20). One Pipeline inside; NodeFrame carries what the
// node publishes for one cloud.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "intercept/ros/node_settings.hpp"
#include "intercept/ros/point_cloud.hpp"
#include "intercept/ros/pose_history.hpp"

namespace intercept::ros {

/// One cloud's outcome, in the world frame (ENU) [m, s, rad].
struct NodeFrame {
  std::string status;  ///< "planned", "bad-cloud", "no-odometry" (FrameStatus), "no-mount"
  bool detected = false;
  bool has_setpoint = false;
  Eigen::Vector3d setpoint_world = Eigen::Vector3d::Zero();
  double setpoint_yaw_rad = 0.0;
  bool has_estimate = false;
  double estimate_t_s = 0.0;
  Eigen::Vector3d estimate_world = Eigen::Vector3d::Zero();
  Eigen::Matrix3d estimate_covariance = Eigen::Matrix3d::Zero();  ///< position block [m^2]
  std::vector<std::pair<double, Eigen::Vector3d>> path;           ///< predicted (t, p)
  /// Wall-clock time of the pipeline's stages for this cloud (StageTimes, pipeline.hpp) [s].
  double decode_s = 0.0, detect_s = 0.0, update_s = 0.0, predict_s = 0.0, plan_s = 0.0;
};

class NodeCore {
 public:
  /// Throws intercept::Error naming the parameter for a bad setting, an unknown estimator or
  /// planner (listing the known names).
  explicit NodeCore(const NodeSettings& settings);
  ~NodeCore();
  NodeCore(const NodeCore&) = delete;
  NodeCore& operator=(const NodeCore&) = delete;

  /// True when ~extrinsics was given or set_mount was called.
  bool has_mount() const { return has_mount_; }
  void set_mount(const Eigen::Isometry3d& T_body_camera);
  void on_odometry(const OdometrySample& pose);
  /// Never throws. The result is valid until the next call (frame.path keeps its capacity,
  /// 1024 points reserved at construction; the pipeline's buffers are pre-sized, pipeline.hpp).
  const NodeFrame& on_cloud(const PointCloudMessage& cloud);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  bool has_mount_ = false;
  NodeFrame frame_;
};

}  // namespace intercept::ros
