#include "bag_fixtures.hpp"

#include <cmath>

#include "intercept/ros/point_cloud.hpp"
#include "intercept/sim/random.hpp"
#include "intercept/sim/scene.hpp"

namespace intercept::testing {

sim::DepthCameraOptions fixture_camera() {
  sim::CameraIntrinsics intrinsics;
  intrinsics.width = 320;
  intrinsics.height = 240;
  return sim::DepthCameraOptions::for_intrinsics(intrinsics);
}

detection::DetectorOptions fixture_detector() {
  return sim::detector_options_for(fixture_camera());
}

ros::OdometrySample fixture_pose(double t_s) {
  const double s = t_s - 1.0;
  ros::OdometrySample pose;
  pose.t_s = t_s;
  pose.p_world = Eigen::Vector3d(0.5 + 1.0 * s, -0.3 + 0.5 * s, 2.0 + 0.2 * s);
  pose.v_world = Eigen::Vector3d(1.0, 0.5, 0.2);
  pose.q_world_body =
      Eigen::Quaterniond(Eigen::AngleAxisd(0.3 + 0.8 * s, Eigen::Vector3d::UnitZ()));
  return pose;
}

BagTruth write_fixture_bag(const std::string& path, const BagCase& c) {
  const sim::DepthCameraOptions options = fixture_camera();
  sim::DepthCamera camera(options);
  sim::Scene scene;
  sim::Rng rng(17);
  auto bag = ros::open_bag_writer(path, c.compression);

  if (c.write_tf) {
    std::vector<ros::FrameTransform> transforms;
    if (c.tf_chain) {
      Eigen::Isometry3d T_body_link = Eigen::Isometry3d::Identity();
      T_body_link.translation() = Eigen::Vector3d(0.08, 0.0, 0.0);
      transforms.push_back({"base_link", "camera_link", T_body_link});
      transforms.push_back({"camera_link", "camera_depth_optical_frame",
                            T_body_link.inverse() * options.T_body_camera});
    } else {
      transforms.push_back({"base_link", "camera_depth_optical_frame", options.T_body_camera});
    }
    bag->write_static_transforms(0.5, transforms);
  }
  const std::string odometry_topic =
      c.pose_stamped ? "/mavros/local_position/pose" : "/mavros/local_position/odom";
  const double odometry_period = 1.0 / c.odometry_hz;
  const double cloud_period = 1.0 / 30.0;
  const double t_begin = 1.0;
  const double t_end = t_begin + (c.frames + 2) * cloud_period;
  int next_odometry = 0;
  const auto odometry_until = [&](double t) {
    for (;; ++next_odometry) {
      const double t_odometry = t_begin + next_odometry * odometry_period;
      if (t_odometry > t || t_odometry > c.odometry_end_s) return;
      const ros::OdometrySample pose = fixture_pose(t_odometry);
      if (c.pose_stamped) {
        bag->write_pose(odometry_topic, t_odometry + 0.002, pose, "map");
      } else {
        bag->write_odometry(odometry_topic, t_odometry + 0.002, pose, "map", "base_link");
      }
    }
  };

  BagTruth truth;
  detection::ColoredCloud cloud;
  std::vector<std::uint8_t> bytes;
  for (int k = 0; k < c.frames; ++k) {
    const double t = t_begin + (k + 1) * cloud_period + 0.0037;  // off the odometry grid
    odometry_until(t + 0.05);
    const ros::OdometrySample pose = fixture_pose(t);
    const Eigen::Isometry3d T_world_camera =
        camera.world_camera_pose(pose.p_world, pose.q_world_body);
    const Eigen::Vector3d ball_camera(0.25 * std::sin(3.0 * k), -0.1 + 0.02 * k, 1.2 + 0.2 * k);
    scene.ball.p_world = T_world_camera * ball_camera;
    camera.render(scene, T_world_camera, rng, cloud);
    ros::PointCloudMessage message;
    ros::encode_cloud(cloud, {c.point_step, c.rgba, c.organized}, bytes, message);
    if (!c.colour) message.fields.back().name = "intensity";
    message.t_stamp_s = t;
    message.frame_id = "camera_depth_optical_frame";
    bag->write_cloud("/camera/depth/color/points", t + 0.03, message);
    truth.t_s.push_back(t);
    truth.ball_world.push_back(scene.ball.p_world);
  }
  odometry_until(t_end);
  bag->close();
  return truth;
}

}  // namespace intercept::testing
