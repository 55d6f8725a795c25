#pragma once
// Bags written in the tests through the module's ROS 1 writer (rosbag's C++ Bag): a moving,
// yawing UAV whose odometry is exact (position linear and yaw linear in time, so the reader's
// interpolation is exact too), its camera's clouds rendered by the sim's depth camera (320 x 240,
// the D435-class depth noise and holes) with a 40 mm ball at a known world position in view.

#include <Eigen/Geometry>

#include <cstdint>
#include <string>
#include <vector>

#include "intercept/detection/detector.hpp"
#include "intercept/ros/bag_io.hpp"
#include "intercept/sim/depth_camera.hpp"

namespace intercept::testing {

struct BagCase {
  std::string name;
  bool organized = true;
  bool rgba = false;
  std::uint32_t point_step = 32;
  double odometry_hz = 200.0;
  ros::BagCompression compression = ros::BagCompression::kNone;
  bool pose_stamped = false;    ///< geometry_msgs/PoseStamped instead of nav_msgs/Odometry
  bool tf_chain = false;        ///< base_link -> camera_link -> optical frame (else one link)
  bool write_tf = true;         ///< false: no /tf_static at all
  bool colour = true;           ///< false: fields x, y, z, intensity
  double odometry_end_s = 1e9;  ///< no odometry after this stamp
  int frames = 10;
};

struct BagTruth {
  std::vector<double> t_s;                  ///< cloud stamps
  std::vector<Eigen::Vector3d> ball_world;  ///< the ball's centre at each
};

/// The camera both the writer and the reader's detector use (320 x 240, default noise).
sim::DepthCameraOptions fixture_camera();
/// The detector options matching fixture_camera().
detection::DetectorOptions fixture_detector();
/// The UAV's pose at t (world ENU, body FLU): moving at (1, 0.5, 0.2) m/s, yawing at 0.8 rad/s.
ros::OdometrySample fixture_pose(double t_s);

/// Writes the case's bag at `path` and returns the truth. Topics: /camera/depth/color/points,
/// /mavros/local_position/odom (Odometry) or /mavros/local_position/pose (PoseStamped),
/// /tf_static.
BagTruth write_fixture_bag(const std::string& path, const BagCase& c);

}  // namespace intercept::testing
