#pragma once
// The adapter between the module and one ROS version: reading and writing bags in ROS-free
// types. Everything else in the module (bag_track.hpp, pipeline.hpp) is written against this
// interface; src/ros1/ implements it with ROS 1's rosbag (Debian 12's packages). A ROS 2 adapter
// (rosbag2) would implement the same two classes and open_* functions.
//
// Message conventions (REP-103/105, MAVROS):
//  - clouds: sensor_msgs/PointCloud2 in the camera optical frame (header.frame_id);
//  - odometry: nav_msgs/Odometry (pose of child_frame_id, the body FLU, in header.frame_id, the
//    world ENU `map`; twist in the body frame; covariance row-major 6x6 over x, y, z, roll,
//    pitch, yaw) or geometry_msgs/PoseStamped (no velocity, no covariance);
//  - the camera mount: tf2_msgs/TFMessage on /tf_static, parent -> child transforms.

#include <Eigen/Geometry>

#include <cstddef>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "intercept/ros/point_cloud.hpp"
#include "intercept/ros/pose_history.hpp"

namespace intercept::ros {

struct TopicInfo {
  std::string name;
  std::string type;  ///< e.g. "sensor_msgs/PointCloud2"
  std::size_t messages = 0;
};

/// One transform of /tf_static: the child frame's pose in the parent frame.
struct FrameTransform {
  std::string parent_frame;
  std::string child_frame;
  Eigen::Isometry3d T_parent_child = Eigen::Isometry3d::Identity();
};

/// Receives a bag's messages in bag time order (BagReader::read).
class BagHandler {
 public:
  virtual ~BagHandler() = default;
  virtual void on_cloud(const PointCloudMessage& cloud) = 0;
  /// An odometry message; `body_frame` is Odometry's child_frame_id (empty for PoseStamped).
  virtual void on_odometry(const OdometrySample& pose, const std::string& body_frame) = 0;
  virtual void on_transform(const FrameTransform& transform) = 0;
};

/// The camera frame in the body frame: the product of the transforms from `camera_frame` up to
/// `body_frame` (parent -> child links, keyed by child frame), or up to the chain's root when
/// body_frame is empty. Empty when the chain does not reach it.
std::optional<Eigen::Isometry3d> find_mount(const std::map<std::string, FrameTransform>& transforms,
                                            const std::string& camera_frame,
                                            const std::string& body_frame);

class BagReader {
 public:
  virtual ~BagReader() = default;
  virtual const std::string& path() const = 0;
  virtual const std::vector<TopicInfo>& topics() const = 0;
  /// Hands every message of these topics to `handler`: the cloud topic's as clouds, the odometry
  /// topic's (Odometry or PoseStamped) as odometry, /tf_static's as transforms (either may be
  /// empty: not read). Throws intercept::Error for a topic of another type.
  virtual void read(const std::string& cloud_topic, const std::string& odometry_topic,
                    bool transforms, BagHandler& handler) = 0;
};

enum class BagCompression { kNone, kBz2, kLz4 };

class BagWriter {
 public:
  virtual ~BagWriter() = default;
  /// Writes at bag (receive) time t_record_s [s] (at least 1 ns: rosbag's minimum time).
  virtual void write_cloud(const std::string& topic, double t_record_s,
                           const PointCloudMessage& cloud) = 0;
  /// nav_msgs/Odometry (world_frame -> body_frame; twist from v_world, in the body frame;
  /// covariance diagonal from the sample's sigmas).
  virtual void write_odometry(const std::string& topic, double t_record_s,
                              const OdometrySample& pose, const std::string& world_frame,
                              const std::string& body_frame) = 0;
  /// geometry_msgs/PoseStamped in world_frame.
  virtual void write_pose(const std::string& topic, double t_record_s, const OdometrySample& pose,
                          const std::string& world_frame) = 0;
  /// One tf2_msgs/TFMessage on /tf_static, stamped t_record_s.
  virtual void write_static_transforms(double t_record_s,
                                       const std::vector<FrameTransform>& transforms) = 0;
  virtual void close() = 0;
};

/// Opens a bag for reading (bz2 and lz4 chunks are read transparently); throws intercept::Error
/// naming the file when it cannot be opened.
std::unique_ptr<BagReader> open_bag_reader(const std::string& path);
/// Creates (overwrites) a bag; throws intercept::Error naming the file on failure.
std::unique_ptr<BagWriter> open_bag_writer(const std::string& path,
                                           BagCompression compression = BagCompression::kNone);

}  // namespace intercept::ros
