// intercept bag BAG... --out TRACK.csv: recorded ROS bags (depth clouds, odometry, /tf_static)
// into a track file through the detection module (ros/include/intercept/ros/bag_track.hpp).
// Built without the ROS module (INTERCEPT_WITH_ROS=OFF or the packages missing), the command
// stays listed and exits 2 with "built without ROS (INTERCEPT_WITH_ROS=OFF)".

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>

#include "cli_common.hpp"
#include "intercept/detection/detection_config.hpp"
#include "intercept/estimation/track_io.hpp"
#include "intercept/prediction/error.hpp"
#ifdef INTERCEPT_HAS_ROS
#include "intercept/ros/bag_track.hpp"
#endif

namespace intercept::cli {
namespace {

struct BagArgs {
  std::vector<std::string> bags;
  std::string out;
  std::string cloud_topic = "/camera/depth/color/points";
  std::string odometry_topic = "/mavros/local_position/odom";
  std::string extrinsics;
  std::string config;
  bool json = false;
};

int run_bag(const BagArgs& args, std::ostream& os) {
#ifndef INTERCEPT_HAS_ROS
  (void)args;
  (void)os;
  throw Error("bag: built without ROS (INTERCEPT_WITH_ROS=OFF)");
#else
  ros::BagTrackOptions options;
  options.cloud_topic = args.cloud_topic;
  options.odometry_topic = args.odometry_topic;
  if (!args.config.empty()) options.detector = detection::read_detector_config(args.config);
  if (!args.extrinsics.empty()) {
    const std::vector<double> v = parse_numbers(args.extrinsics, 7, "--extrinsics");
    const Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
    if (!(q.norm() > 1e-9)) throw Error("--extrinsics: the quaternion QX,QY,QZ,QW is zero");
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = q.normalized().toRotationMatrix();
    T.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
    options.T_body_camera = T;
  }
  const ros::BagTrackReport report = ros::read_bag_track(args.bags, options);
  estimation::write_track(args.out, report.track);

  nlohmann::json skipped = nlohmann::json::object();
  int skipped_total = 0;
  for (const auto& [reason, count] : report.skipped) {
    skipped[reason] = count;
    skipped_total += count;
  }
  nlohmann::json out = {{"bags", args.bags},
                        {"out", args.out},
                        {"cloud_topic", args.cloud_topic},
                        {"odometry_topic", args.odometry_topic},
                        {"odometry_type", report.odometry_type},
                        {"cloud_frame", report.cloud_frame},
                        {"frames", report.clouds},
                        {"detected", report.detected},
                        {"skipped", skipped_total},
                        {"skipped_by_reason", skipped}};
  if (args.json) {
    os << out.dump(2) << "\n";
  } else {
    std::printf("%d clouds, %d detected, %d skipped -> %s\n", report.clouds, report.detected,
                skipped_total, args.out.c_str());
    for (const auto& [reason, count] : report.skipped) {
      std::printf("  skipped %s: %d\n", reason.c_str(), count);
    }
  }
  return 0;
#endif
}

}  // namespace

Command add_bag_command(CLI::App& root) {
  auto args = std::make_shared<BagArgs>();
  CLI::App* app = root.add_subcommand(
      "bag",
      "ROS bags (sensor_msgs/PointCloud2, nav_msgs/Odometry or geometry_msgs/PoseStamped, "
      "/tf_static) into a track file (t,x,y,z,sx,sy,sz; world ENU) through the detection module; "
      "needs the ROS module (INTERCEPT_WITH_ROS), else exits 2");
  app->add_option("bags", args->bags, "ROS 1 bags (uncompressed, bz2 or lz4), read in turn")
      ->required()
      ->type_name("BAG...");
  app->add_option("--out", args->out, "The track file to write")
      ->required()
      ->type_name("TRACK.csv");
  app->add_option("--cloud-topic", args->cloud_topic, "sensor_msgs/PointCloud2 topic")
      ->capture_default_str();
  app->add_option("--odom-topic", args->odometry_topic,
                  "nav_msgs/Odometry or geometry_msgs/PoseStamped topic (world ENU)")
      ->capture_default_str();
  app->add_option("--extrinsics", args->extrinsics,
                  "The camera optical frame in the body frame, overriding /tf_static")
      ->type_name("X,Y,Z,QX,QY,QZ,QW");
  app->add_option("--config", args->config, "Detector config (JSON, as for detect)")
      ->type_name("DETECTION.json");
  app->add_flag("--json", args->json,
                "One JSON document on stdout: frames read, detected, skipped and why");
  return {app, [args](std::ostream& os) { return run_bag(*args, os); }};
}

}  // namespace intercept::cli
