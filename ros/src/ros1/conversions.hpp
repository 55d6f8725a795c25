#pragma once
// ROS 1 messages <-> the module's ROS-free types (bag_io.hpp), shared by the bag adapter and
// intercept_node. C++17 (ROS 1's message headers).

#include <geometry_msgs/Pose.h>
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/Transform.h>
#include <nav_msgs/Odometry.h>
#include <sensor_msgs/PointCloud2.h>

#include <Eigen/Geometry>

#include <cmath>
#include <string>

#include "intercept/ros/bag_io.hpp"

namespace intercept::ros::ros1 {

inline Eigen::Isometry3d isometry_of(const geometry_msgs::Transform& transform) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(transform.rotation.w, transform.rotation.x, transform.rotation.y,
                                  transform.rotation.z)
                   .normalized()
                   .toRotationMatrix();
  T.translation() =
      Eigen::Vector3d(transform.translation.x, transform.translation.y, transform.translation.z);
  return T;
}

/// sqrt of the mean of three diagonal entries of a row-major 6x6 covariance from index `first`;
/// 0 when they are not finite and positive (MAVROS often reports none).
inline double isotropic_sigma(const boost::array<double, 36>& covariance, int first) {
  const double sum =
      covariance[first * 7] + covariance[(first + 1) * 7] + covariance[(first + 2) * 7];
  return std::isfinite(sum) && sum > 0.0 ? std::sqrt(sum / 3.0) : 0.0;
}

inline OdometrySample sample_of(const geometry_msgs::Pose& pose, double t_s) {
  OdometrySample sample;
  sample.t_s = t_s;
  sample.p_world = Eigen::Vector3d(pose.position.x, pose.position.y, pose.position.z);
  sample.q_world_body = Eigen::Quaterniond(pose.orientation.w, pose.orientation.x,
                                           pose.orientation.y, pose.orientation.z);
  return sample;
}

/// nav_msgs/Odometry: pose in the world, twist in the body frame (rotated into the world).
inline OdometrySample sample_of(const nav_msgs::Odometry& odometry) {
  OdometrySample sample = sample_of(odometry.pose.pose, odometry.header.stamp.toSec());
  const Eigen::Vector3d v_body(odometry.twist.twist.linear.x, odometry.twist.twist.linear.y,
                               odometry.twist.twist.linear.z);
  sample.v_world = sample.q_world_body.normalized() * v_body;
  sample.position_sigma_m = isotropic_sigma(odometry.pose.covariance, 0);
  sample.attitude_sigma_rad = isotropic_sigma(odometry.pose.covariance, 3);
  return sample;
}

inline geometry_msgs::Pose pose_of(const OdometrySample& sample) {
  geometry_msgs::Pose pose;
  pose.position.x = sample.p_world.x();
  pose.position.y = sample.p_world.y();
  pose.position.z = sample.p_world.z();
  pose.orientation.w = sample.q_world_body.w();
  pose.orientation.x = sample.q_world_body.x();
  pose.orientation.y = sample.q_world_body.y();
  pose.orientation.z = sample.q_world_body.z();
  return pose;
}

/// A view of the message (its data stays the message's); `out`'s field vector is reused.
inline void cloud_of(const sensor_msgs::PointCloud2& cloud, PointCloudMessage& out) {
  out.t_stamp_s = cloud.header.stamp.toSec();
  out.frame_id = cloud.header.frame_id;
  out.width = cloud.width;
  out.height = cloud.height;
  out.point_step = cloud.point_step;
  out.row_step = cloud.row_step;
  out.is_bigendian = cloud.is_bigendian != 0;
  out.fields.resize(cloud.fields.size());
  for (std::size_t i = 0; i < cloud.fields.size(); ++i) {
    out.fields[i].name = cloud.fields[i].name;
    out.fields[i].offset = cloud.fields[i].offset;
    out.fields[i].datatype = cloud.fields[i].datatype;
    out.fields[i].count = cloud.fields[i].count;
  }
  out.data = cloud.data.data();
  out.data_size = cloud.data.size();
}

}  // namespace intercept::ros::ros1
