// The ROS 1 adapter of bag_io.hpp: rosbag (Debian 12's librosbag-dev) and the ROS 1 message
// types. The only file of the library that includes ROS headers.

#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_msgs/TFMessage.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "conversions.hpp"
#include "intercept/prediction/error.hpp"
#include "intercept/ros/bag_io.hpp"

namespace intercept::ros {
namespace {

using ros1::cloud_of;
using ros1::isometry_of;
using ros1::pose_of;
using ros1::sample_of;

constexpr const char* kCloudType = "sensor_msgs/PointCloud2";
constexpr const char* kOdometryType = "nav_msgs/Odometry";
constexpr const char* kPoseType = "geometry_msgs/PoseStamped";
constexpr const char* kTfType = "tf2_msgs/TFMessage";
constexpr const char* kTfStatic = "/tf_static";

double seconds(const ::ros::Time& t) { return t.toSec(); }

::ros::Time stamp_of(double t_s, const std::string& what) {
  if (!(std::isfinite(t_s) && t_s >= 0.0 && t_s < 4.0e9)) {
    throw Error(what + ": time " + std::to_string(t_s) + " s is outside ROS 1's time range");
  }
  ::ros::Time t;
  t.fromSec(t_s);
  return t;
}

::ros::Time record_time(double t_s) {
  ::ros::Time t = stamp_of(std::max(t_s, 0.0), "bag record time");
  return std::max(t, ::ros::TIME_MIN);
}

class Ros1BagReader final : public BagReader {
 public:
  explicit Ros1BagReader(const std::string& path) : path_(path) {
    try {
      bag_.open(path, rosbag::bagmode::Read);
      rosbag::View view(bag_);
      std::map<std::string, TopicInfo> topics;
      for (const rosbag::ConnectionInfo* connection : view.getConnections()) {
        TopicInfo& info = topics[connection->topic];
        info.name = connection->topic;
        info.type = connection->datatype;
      }
      for (auto& [name, info] : topics) {
        info.messages = rosbag::View(bag_, rosbag::TopicQuery(name)).size();
        topics_.push_back(info);
      }
    } catch (const rosbag::BagException& e) {
      throw Error(path + ": cannot read the bag (" + e.what() + ")");
    }
  }

  const std::string& path() const override { return path_; }
  const std::vector<TopicInfo>& topics() const override { return topics_; }

  void read(const std::string& cloud_topic, const std::string& odometry_topic, bool transforms,
            BagHandler& handler) override {
    std::vector<std::string> wanted;
    if (!cloud_topic.empty()) wanted.push_back(require(cloud_topic, {kCloudType}));
    if (!odometry_topic.empty()) {
      wanted.push_back(require(odometry_topic, {kOdometryType, kPoseType}));
    }
    const bool has_tf = std::any_of(topics_.begin(), topics_.end(), [](const TopicInfo& t) {
      return t.name == kTfStatic && t.type == kTfType;
    });
    if (transforms && has_tf) wanted.push_back(kTfStatic);
    if (wanted.empty()) return;
    try {
      rosbag::View view(bag_, rosbag::TopicQuery(wanted));
      for (const rosbag::MessageInstance& message : view) {
        const std::string& topic = message.getTopic();
        if (topic == cloud_topic) {
          const auto cloud = message.instantiate<sensor_msgs::PointCloud2>();
          if (cloud) {
            PointCloudMessage cloud_view;
            cloud_of(*cloud, cloud_view);
            handler.on_cloud(cloud_view);
          }
        } else if (topic == odometry_topic) {
          if (const auto odometry = message.instantiate<nav_msgs::Odometry>()) {
            handler.on_odometry(sample_of(*odometry), odometry->child_frame_id);
          } else if (const auto pose = message.instantiate<geometry_msgs::PoseStamped>()) {
            handler.on_odometry(sample_of(pose->pose, seconds(pose->header.stamp)), "");
          }
        } else if (topic == kTfStatic) {
          if (const auto tf = message.instantiate<tf2_msgs::TFMessage>()) {
            for (const geometry_msgs::TransformStamped& t : tf->transforms) {
              handler.on_transform({t.header.frame_id, t.child_frame_id, isometry_of(t.transform)});
            }
          }
        }
      }
    } catch (const rosbag::BagException& e) {
      throw Error(path_ + ": cannot read the bag (" + e.what() + ")");
    }
  }

 private:
  const std::string& require(const std::string& topic, std::initializer_list<const char*> types) {
    for (const TopicInfo& info : topics_) {
      if (info.name != topic) continue;
      for (const char* type : types) {
        if (info.type == type) return topic;
      }
      std::string expected;
      for (const char* type : types)
        expected += (expected.empty() ? "" : " or ") + std::string(type);
      throw Error(path_ + ": topic '" + topic + "' is " + info.type + ", expected " + expected);
    }
    throw Error(path_ + ": no topic '" + topic + "'");
  }

  std::string path_;
  rosbag::Bag bag_;
  std::vector<TopicInfo> topics_;
};

class Ros1BagWriter final : public BagWriter {
 public:
  Ros1BagWriter(const std::string& path, BagCompression compression) : path_(path) {
    try {
      bag_.open(path, rosbag::bagmode::Write);
      switch (compression) {
        case BagCompression::kNone:
          bag_.setCompression(rosbag::compression::Uncompressed);
          break;
        case BagCompression::kBz2:
          bag_.setCompression(rosbag::compression::BZ2);
          break;
        case BagCompression::kLz4:
          bag_.setCompression(rosbag::compression::LZ4);
          break;
      }
    } catch (const rosbag::BagException& e) {
      throw Error(path + ": cannot write the bag (" + e.what() + ")");
    }
  }
  ~Ros1BagWriter() override {
    try {
      bag_.close();
    } catch (...) {  // a destructor must not throw; close() reports
    }
  }

  void write_cloud(const std::string& topic, double t_record_s,
                   const PointCloudMessage& cloud) override {
    sensor_msgs::PointCloud2 message;
    message.header.stamp = stamp_of(cloud.t_stamp_s, "cloud stamp");
    message.header.frame_id = cloud.frame_id;
    message.width = cloud.width;
    message.height = cloud.height;
    message.point_step = cloud.point_step;
    message.row_step = cloud.row_step;
    message.is_bigendian = cloud.is_bigendian;
    message.is_dense = false;
    for (const PointField& field : cloud.fields) {
      sensor_msgs::PointField f;
      f.name = field.name;
      f.offset = field.offset;
      f.datatype = field.datatype;
      f.count = field.count;
      message.fields.push_back(f);
    }
    message.data.assign(cloud.data, cloud.data + cloud.data_size);
    write(topic, t_record_s, message);
  }

  void write_odometry(const std::string& topic, double t_record_s, const OdometrySample& pose,
                      const std::string& world_frame, const std::string& body_frame) override {
    nav_msgs::Odometry message;
    message.header.stamp = stamp_of(pose.t_s, "odometry stamp");
    message.header.frame_id = world_frame;
    message.child_frame_id = body_frame;
    message.pose.pose = pose_of(pose);
    const Eigen::Vector3d v_body =
        pose.q_world_body.normalized().conjugate() * pose.v_world.value_or(Eigen::Vector3d::Zero());
    message.twist.twist.linear.x = v_body.x();
    message.twist.twist.linear.y = v_body.y();
    message.twist.twist.linear.z = v_body.z();
    for (int i = 0; i < 3; ++i) {
      message.pose.covariance[i * 7] = pose.position_sigma_m * pose.position_sigma_m;
      message.pose.covariance[(i + 3) * 7] = pose.attitude_sigma_rad * pose.attitude_sigma_rad;
    }
    write(topic, t_record_s, message);
  }

  void write_pose(const std::string& topic, double t_record_s, const OdometrySample& pose,
                  const std::string& world_frame) override {
    geometry_msgs::PoseStamped message;
    message.header.stamp = stamp_of(pose.t_s, "pose stamp");
    message.header.frame_id = world_frame;
    message.pose = pose_of(pose);
    write(topic, t_record_s, message);
  }

  void write_static_transforms(double t_record_s,
                               const std::vector<FrameTransform>& transforms) override {
    tf2_msgs::TFMessage message;
    for (const FrameTransform& transform : transforms) {
      geometry_msgs::TransformStamped t;
      t.header.stamp = record_time(t_record_s);
      t.header.frame_id = transform.parent_frame;
      t.child_frame_id = transform.child_frame;
      const Eigen::Quaterniond q(transform.T_parent_child.linear());
      t.transform.rotation.w = q.w();
      t.transform.rotation.x = q.x();
      t.transform.rotation.y = q.y();
      t.transform.rotation.z = q.z();
      t.transform.translation.x = transform.T_parent_child.translation().x();
      t.transform.translation.y = transform.T_parent_child.translation().y();
      t.transform.translation.z = transform.T_parent_child.translation().z();
      message.transforms.push_back(t);
    }
    write(kTfStatic, t_record_s, message);
  }

  void close() override {
    try {
      bag_.close();
    } catch (const rosbag::BagException& e) {
      throw Error(path_ + ": cannot write the bag (" + e.what() + ")");
    }
  }

 private:
  template <class Message>
  void write(const std::string& topic, double t_record_s, const Message& message) {
    try {
      bag_.write(topic, record_time(t_record_s), message);
    } catch (const rosbag::BagException& e) {
      throw Error(path_ + ": cannot write the bag (" + e.what() + ")");
    }
  }

  std::string path_;
  rosbag::Bag bag_;
};

}  // namespace

std::unique_ptr<BagReader> open_bag_reader(const std::string& path) {
  return std::make_unique<Ros1BagReader>(path);
}

std::unique_ptr<BagWriter> open_bag_writer(const std::string& path, BagCompression compression) {
  return std::make_unique<Ros1BagWriter>(path, compression);
}

}  // namespace intercept::ros
