// intercept detect: find the ball in PCD point clouds (camera optical frame)
// with the detection module: the paper's colour threshold, fringe filter and
// centroid, plus the bias-corrected centre.

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>

#include "cli_common.hpp"
#include "intercept/detection/detection_config.hpp"
#include "intercept/detection/detector.hpp"
#include "intercept/detection/pcd_io.hpp"

namespace intercept::cli {
namespace {

struct DetectArgs {
  std::vector<std::string> clouds;
  std::string config;
  bool json = false;
};

}  // namespace

nlohmann::json detection_to_json(const detection::Detection& d) {
  nlohmann::json entry;
  entry["found"] = d.found();
  entry["status"] = detection::to_string(d.status);
  entry["centroid"] = d.found() ? to_json(d.centroid_camera) : nlohmann::json(nullptr);
  entry["center"] = d.found() ? to_json(d.center_camera) : nlohmann::json(nullptr);
  entry["points"] = d.points;
  entry["confidence"] = d.confidence;
  return entry;
}

namespace {

int run_detect(const DetectArgs& args, std::ostream& os) {
  const detection::DetectorOptions options = args.config.empty()
                                                 ? detection::DetectorOptions{}
                                                 : detection::read_detector_config(args.config);
  detection::Detector detector(options);
  nlohmann::json out;
  out["detections"] = nlohmann::json::array();
  for (const std::string& file : args.clouds) {
    const detection::ColoredCloud cloud = detection::read_pcd(file);
    const detection::Detection d = detector.detect(cloud);
    nlohmann::json entry = detection_to_json(d);
    entry["file"] = file;
    out["detections"].push_back(entry);
    if (args.json) continue;
    if (d.found()) {
      std::printf(
          "%s: found, %zu points (%zu in the ball, %zu of the colour), confidence %.2f%s\n"
          "  centroid (paper) %9.4f %9.4f %9.4f m\n"
          "  center           %9.4f %9.4f %9.4f m  (sigma %.1f %.1f %.1f mm)\n",
          file.c_str(), d.points, d.cluster_points, d.color_points, d.confidence,
          d.touches_border ? ", touches the image border" : "", d.centroid_camera.x(),
          d.centroid_camera.y(), d.centroid_camera.z(), d.center_camera.x(), d.center_camera.y(),
          d.center_camera.z(), 1e3 * std::sqrt(d.covariance_camera(0, 0)),
          1e3 * std::sqrt(d.covariance_camera(1, 1)), 1e3 * std::sqrt(d.covariance_camera(2, 2)));
    } else {
      std::printf("%s: not found (%s, %zu colour points)\n", file.c_str(),
                  detection::to_string(d.status), d.color_points);
    }
  }
  if (args.json) os << out.dump(2) << "\n";
  return 0;
}

}  // namespace

Command add_detect_command(CLI::App& root) {
  auto args = std::make_shared<DetectArgs>();
  CLI::App* app = root.add_subcommand(
      "detect",
      "Find the ball in PCD point clouds (x, y, z, rgb; camera optical frame: x right, y down, "
      "z forward; metres): the paper's colour threshold, fringe filter and centroid, plus the "
      "bias-corrected ball centre");
  app->add_option("clouds", args->clouds, "PCD files (ASCII, binary or binary-compressed)")
      ->required()
      ->type_name("CLOUD.pcd...");
  app->add_option("--config", args->config,
                  "Detector config (JSON: thresholds, fringe filter, ball radius, depth noise)")
      ->type_name("FILE");
  app->add_flag("--json", args->json, "One JSON document on stdout");
  return {app, [args](std::ostream& os) { return run_detect(*args, os); }};
}

}  // namespace intercept::cli
