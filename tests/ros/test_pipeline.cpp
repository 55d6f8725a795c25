// intercept::ros::Pipeline (the node's per-frame pipeline, without ROS) on clouds rendered by the
// sim's 640 x 480 camera: the planners' image observation (cat-mouse-yaw yaws on it), the
// ~catch_radius and ~camera parameters' validation through pipeline_options().

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "intercept/prediction/error.hpp"
#include "intercept/ros/pipeline.hpp"
#include "intercept/ros/point_cloud.hpp"
#include "intercept/sim/depth_camera.hpp"
#include "intercept/sim/random.hpp"
#include "intercept/sim/scene.hpp"

namespace intercept {
namespace {

ros::OdometrySample still_pose(double t_s) {
  ros::OdometrySample pose;
  pose.t_s = t_s;
  pose.p_world = Eigen::Vector3d(0.0, 0.0, 2.0);
  pose.q_world_body = Eigen::Quaterniond::Identity();  // yaw 0
  return pose;
}

struct Frame {
  ros::FrameResult result;
  Eigen::Vector3d ball_world;
  Eigen::Vector2d true_offset;  ///< the true centre's offset, as the sim's agent computes it
};

/// One cloud at t = 0.5 s of a ball at `ball_camera` (optical frame) seen from still_pose, through
/// a fresh pipeline with `planner`.
Frame one_frame(const std::string& planner, const Eigen::Vector3d& ball_camera) {
  const sim::DepthCameraOptions camera_options;  // the sim's 640 x 480 camera
  sim::DepthCamera camera(camera_options);
  ros::NodeSettings settings;
  settings.planner = planner;
  ros::PipelineOptions options = ros::pipeline_options(settings);
  options.detector = sim::detector_options_for(camera_options);
  options.T_body_camera = camera_options.T_body_camera;
  ros::Pipeline pipeline(options);
  for (int k = 0; k <= 100; ++k) pipeline.on_odometry(still_pose(0.01 * k));

  const ros::OdometrySample pose = still_pose(0.5);
  const Eigen::Isometry3d T_world_camera =
      camera.world_camera_pose(pose.p_world, pose.q_world_body);
  sim::Scene scene;
  scene.ball.p_world = T_world_camera * ball_camera;
  sim::Rng rng(5);
  detection::ColoredCloud cloud;
  camera.render(scene, T_world_camera, rng, cloud);
  std::vector<std::uint8_t> bytes;
  ros::PointCloudMessage message;
  ros::encode_cloud(cloud, {}, bytes, message);
  message.t_stamp_s = 0.5;
  message.frame_id = "camera_depth_optical_frame";

  Frame frame;
  frame.result = pipeline.on_cloud(message);
  frame.ball_world = scene.ball.p_world;
  const Eigen::Vector2d pixel = *camera.project(ball_camera);
  const sim::CameraIntrinsics& in = camera.intrinsics();
  frame.true_offset =
      Eigen::Vector2d((pixel.x() - in.cx()) / in.cx(), (pixel.y() - in.cy()) / in.cy());
  return frame;
}

TEST(RosPipeline, DefaultCameraModelIsTheSimsCamera) {
  const sim::CameraIntrinsics sim_camera;
  const ros::CameraModel camera;
  EXPECT_EQ(camera.width, sim_camera.width);
  EXPECT_EQ(camera.height, sim_camera.height);
  EXPECT_DOUBLE_EQ(camera.fx, sim_camera.fx());
  EXPECT_DOUBLE_EQ(camera.fy, sim_camera.fy());
  EXPECT_DOUBLE_EQ(camera.cx, sim_camera.cx());
  EXPECT_DOUBLE_EQ(camera.cy, sim_camera.cy());
  const ros::CameraModel from_fov = ros::CameraModel::from_fov(640, 480, sim_camera.hfov_rad);
  EXPECT_DOUBLE_EQ(from_fov.fx, sim_camera.fx());
  EXPECT_DOUBLE_EQ(ros::pipeline_options(ros::NodeSettings{}).camera.fx, sim_camera.fx());
}

TEST(RosPipeline, ImageObservationIsTheDetectionsOffsetFromThePrincipalPoint) {
  // GIVEN a ball at 2 m, right of and below the image centre
  const Frame frame = one_frame("cat-mouse-yaw", Eigen::Vector3d(0.9, 0.3, 2.0));
  ASSERT_TRUE(frame.result.measurement.has_value());
  ASSERT_TRUE(frame.result.image.has_value());
  // THEN its offset is the true centre's, as the sim's agent reports it, to the detector's error
  // (a few mm at 2 m: ~1 px of 320)
  EXPECT_GT(frame.true_offset.x(), 0.7);
  EXPECT_NEAR(frame.result.image->offset_normalized.x(), frame.true_offset.x(), 0.01);
  EXPECT_NEAR(frame.result.image->offset_normalized.y(), frame.true_offset.y(), 0.01);
}

TEST(RosPipeline, CatMouseYawYawsTowardsABallOffTheImageCentre) {
  const Eigen::Vector3d off_centre(0.9, 0.0, 2.0);  // |x offset| ~0.78 > yaw_image_threshold 0.5
  const Frame yawing = one_frame("cat-mouse-yaw", off_centre);
  ASSERT_TRUE(yawing.result.has_setpoint);
  ASSERT_TRUE(yawing.result.measurement.has_value());
  const Eigen::Vector3d to_ball = yawing.result.measurement->p_world - still_pose(0.5).p_world;
  const double bearing = std::atan2(to_ball.y(), to_ball.x());
  EXPECT_LT(bearing, -0.3);  // the ball is to the UAV's right (optical x = -body y)
  EXPECT_NEAR(yawing.result.setpoint.yaw_rad, bearing, 1e-9);
  const Eigen::Vector3d true_ball = yawing.ball_world - still_pose(0.5).p_world;
  EXPECT_NEAR(yawing.result.setpoint.yaw_rad, std::atan2(true_ball.y(), true_ball.x()), 0.01);

  // cat-mouse (no yaw) keeps the UAV's yaw for the same frame
  const Frame plain = one_frame("cat-mouse", off_centre);
  ASSERT_TRUE(plain.result.has_setpoint);
  EXPECT_EQ(plain.result.setpoint.yaw_rad, 0.0);
  // and cat-mouse-yaw keeps it for a ball near the centre (|x offset| ~0.17 < 0.5)
  const Frame centred = one_frame("cat-mouse-yaw", Eigen::Vector3d(0.2, 0.0, 2.0));
  ASSERT_TRUE(centred.result.has_setpoint);
  ASSERT_TRUE(centred.result.image.has_value());
  EXPECT_LT(std::abs(centred.result.image->offset_normalized.x()), 0.5);
  EXPECT_EQ(centred.result.setpoint.yaw_rad, 0.0);
}

std::string options_error(const ros::NodeSettings& settings) {
  try {
    ros::pipeline_options(settings);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(RosPipeline, CatchRadiusParameterReachesThePlannerConfigAndIsValidated) {
  ros::NodeSettings settings;
  EXPECT_EQ(ros::pipeline_options(settings).planner_config.catch_radius_m, 0.2);
  settings.catch_radius_m = 0.35;
  EXPECT_EQ(ros::pipeline_options(settings).planner_config.catch_radius_m, 0.35);
  for (const double bad : {-1.0, 0.0, std::nan("")}) {
    settings.catch_radius_m = bad;
    const std::string error = options_error(settings);
    EXPECT_NE(error.find("~catch_radius: "), std::string::npos) << error;
    EXPECT_NE(error.find("catch_radius_m must be finite and > 0"), std::string::npos) << error;
  }
}

TEST(RosPipeline, CameraParametersAreValidated) {
  ros::NodeSettings settings;
  settings.camera_width = 1280;
  settings.camera_height = 720;
  settings.camera_fx = 640.5;
  settings.camera_cy = 361.0;
  const ros::CameraModel camera = ros::pipeline_options(settings).camera;
  EXPECT_EQ(camera.fx, 640.5);
  EXPECT_DOUBLE_EQ(camera.fy, 640.0 / std::tan(0.5 * ros::CameraModel::kSimHfovRad));
  EXPECT_EQ(camera.cx, 640.0);
  EXPECT_EQ(camera.cy, 361.0);

  ros::NodeSettings bad;
  bad.camera_fx = 0.0;
  EXPECT_NE(options_error(bad).find("~camera: camera fx must be finite and > 0"), std::string::npos)
      << options_error(bad);
  bad = {};
  bad.camera_cx = 700.0;
  EXPECT_NE(options_error(bad).find("camera cx must be in (0, width 640)"), std::string::npos)
      << options_error(bad);
  bad = {};
  bad.camera_width = 0;
  EXPECT_NE(options_error(bad).find("camera width must be > 0"), std::string::npos)
      << options_error(bad);
  bad = {};
  bad.camera_hfov_rad = 4.0;
  EXPECT_NE(options_error(bad).find("~camera/hfov must be in (0, pi) rad"), std::string::npos)
      << options_error(bad);
}

}  // namespace
}  // namespace intercept
