// intercept scenario NAME: one closed-loop episode of a scenario (sim/scenario.hpp),
// with its summary on stdout and, with --out DIR, DIR/log.csv (one row per camera frame);
// with --bag OUT.bag (the ROS module), the episode's sensor messages as a ROS bag.

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>

#include "cli_common.hpp"
#include "intercept/planning/planner.hpp"
#include "intercept/prediction/error.hpp"
#include "intercept/sim/campaign.hpp"
#include "intercept/sim/scenario.hpp"
#ifdef INTERCEPT_HAS_ROS
#include "intercept/ros/bag_io.hpp"
#endif

namespace intercept::cli {
namespace {

struct ScenarioArgs {
  std::string name;
  std::string estimator;
  std::string planner;
  std::uint64_t seed = 1;
  std::string mode = "rendered";
  std::string world = "real";
  std::vector<std::string> flights;
  std::string up = "z";
  double time_scale = 1.0;
  std::string prior;
  std::string out_dir;
  std::string bag;
  std::string bag_compression = "lz4";
  bool json = false;
};

#ifdef INTERCEPT_HAS_ROS
// The episode's sensor messages as a bag, in the conventions `intercept bag` reads (REP-103/105,
// MAVROS, RealSense): each rendered cloud (organised, point_step 16, x y z rgb) on
// /camera/depth/color/points in camera_depth_optical_frame, stamped with the camera's reported
// exposure time; each odometry pose as nav_msgs/Odometry map -> base_link (ENU, FLU; twist in
// the body frame; its reported sigmas on the covariance diagonal) on /mavros/local_position/odom;
// the camera mount base_link -> camera_depth_optical_frame on /tf_static. ROS 1 time cannot be
// negative and the sim's odometry starts before t = 0: every stamp is the episode's time plus
// kEpochS (100 s); bag time = the message's delivery time in the episode plus kEpochS.
class BagRecorder final : public sim::EpisodeObserver {
 public:
  static constexpr double kEpochS = 100.0;
  BagRecorder(const std::string& path, ros::BagCompression compression,
              const Eigen::Isometry3d& T_body_camera, double t0_s)
      : bag_(ros::open_bag_writer(path, compression)) {
    bag_->write_static_transforms(kEpochS + t0_s, {{"base_link", kCameraFrame, T_body_camera}});
  }
  void on_pose(const sim::PoseMessage& pose) override {
    ros::OdometrySample sample;
    sample.t_s = kEpochS + pose.t_stamp_s;
    sample.p_world = pose.p_world;
    sample.q_world_body = pose.q_world_body;
    sample.v_world = pose.v_world;
    sample.position_sigma_m = pose.position_sigma_m;
    sample.attitude_sigma_rad = pose.attitude_sigma_rad;
    bag_->write_odometry("/mavros/local_position/odom", kEpochS + pose.t_delivered_s, sample, "map",
                         "base_link");
  }
  void on_frame(const sim::CameraMessage& frame) override {
    if (frame.cloud == nullptr) return;  // measurement mode: no pixels to record
    ros::PointCloudMessage message;
    ros::encode_cloud(*frame.cloud, {16, false, true}, bytes_, message);
    message.t_stamp_s = kEpochS + frame.t_stamp_s;
    message.frame_id = kCameraFrame;
    bag_->write_cloud("/camera/depth/color/points", kEpochS + frame.t_delivered_s, message);
    clouds_ += 1;
  }
  int clouds() const { return clouds_; }
  void close() { bag_->close(); }

 private:
  static constexpr const char* kCameraFrame = "camera_depth_optical_frame";
  std::unique_ptr<ros::BagWriter> bag_;
  std::vector<std::uint8_t> bytes_;
  int clouds_ = 0;
};
#endif

int run_scenario(const ScenarioArgs& args, std::ostream& os) {
  sim::CampaignSpec check;  // validates the three names with the usual "known ..." messages
  check.scenarios = {args.name};
  check.flights = args.flights;
  check.estimators = {args.estimator.empty() ? sim::default_estimator() : args.estimator};
  if (!args.planner.empty()) check.planners = {args.planner};
  check.trials = 1;
  check.validate();
  const auto mode = sim::parse_camera_mode(args.mode);
  if (!mode) throw Error("--mode: expected measurement or rendered, got '" + args.mode + "'");

  const auto world = sim::parse_world(args.world);
  if (!world) throw Error("--world: expected real or ideal, got '" + args.world + "'");
  require_positive(args.time_scale, "--time-scale");
  sim::ScenarioOptions options;
  options.world = *world;
  if (!args.flights.empty()) {
    sim::FlightReadOptions reading;
    reading.up = estimation::parse_up_axis(args.up);
    reading.time_scale = args.time_scale;
    options.flights = sim::load_flight_library(args.flights, reading);
  }
  sim::Scenario scenario = sim::make_scenario(args.name, args.seed, options);
  scenario.episode.estimator = check.estimators.front();
  scenario.episode.estimator_config.prior = read_prior_option(args.prior, check.estimators);
  scenario.episode.camera.mode = *mode;
  const std::string planner_name = args.planner.empty() ? scenario.default_planner : args.planner;
  const auto planner = planning::make_planner(planner_name, scenario.planner);
  scenario.episode.record_log = !args.out_dir.empty();
  std::ofstream log;
  if (!args.out_dir.empty()) {  // checked before the episode runs
    std::error_code error;
    std::filesystem::create_directories(args.out_dir, error);
    const std::string path = args.out_dir + "/log.csv";
    log.open(path);
    if (error || !log) throw Error("--out: cannot write " + path);
  }
  sim::EpisodeObserver* observer = nullptr;
#ifdef INTERCEPT_HAS_ROS
  std::unique_ptr<BagRecorder> recorder;
  if (!args.bag.empty()) {
    if (*mode != sim::CameraMode::kRendered) {
      throw Error(
          "--bag: needs the rendered camera (--mode rendered): measurement mode has no "
          "point clouds");
    }
    ros::BagCompression compression = ros::BagCompression::kLz4;
    if (args.bag_compression == "none") {
      compression = ros::BagCompression::kNone;
    } else if (args.bag_compression == "bz2") {
      compression = ros::BagCompression::kBz2;
    } else if (args.bag_compression != "lz4") {
      throw Error("--bag-compression: expected none, bz2 or lz4, got '" + args.bag_compression +
                  "'");
    }
    const double t0 = scenario.episode.ball_path ? scenario.episode.ball_path->t0_s()
                                                 : scenario.episode.ball_launch.t_s;
    recorder = std::make_unique<BagRecorder>(args.bag, compression,
                                             scenario.episode.camera.T_body_camera, t0);
    observer = recorder.get();
  }
#else
  if (!args.bag.empty()) throw Error("--bag: built without ROS (INTERCEPT_WITH_ROS=OFF)");
#endif
  sim::EpisodeRunner runner;
  const sim::EpisodeResult result = runner.run(scenario.episode, *planner, observer);
#ifdef INTERCEPT_HAS_ROS
  if (recorder) recorder->close();
#endif
  const sim::EpisodeSummary& s = result.summary;
  if (log.is_open()) sim::write_log_csv(log, result.log);

  nlohmann::json out = {{"scenario", scenario.name},
                        {"estimator", scenario.episode.estimator},
                        {"planner", planner_name},
                        {"seed", args.seed},
                        {"mode", std::string(sim::camera_mode_name(*mode))},
                        {"world", std::string(sim::world_name(*world))},
                        {"outcome", sim::to_string(s.outcome)},
                        {"intercepted", s.intercepted},
                        {"miss_distance_m", s.miss_distance_m},
                        {"time_to_intercept_s", s.time_to_intercept_s},
                        {"final_prediction_error_m", s.final_prediction_error_m},
                        {"frames", s.frames},
                        {"detections", s.detections}};
  if (!s.fault.empty()) out["fault"] = s.fault;
  if (!args.bag.empty()) {
    out["bag"] = args.bag;
#ifdef INTERCEPT_HAS_ROS
    out["bag_time_offset_s"] = BagRecorder::kEpochS;
#endif
  }
  if (args.json) {
    os << out.dump(2) << "\n";
  } else {
    std::printf(
        "scenario %s (%s): %s, %s with %s, seed %llu, %s camera, %s world\n"
        "  %s: miss %.3f m, time to intercept %.3f s, final prediction error %.3f m, "
        "%d frames, %d detections\n  paper: %s\n",
        scenario.name.c_str(), scenario.description.c_str(), sim::to_string(s.outcome),
        planner_name.c_str(), scenario.episode.estimator.c_str(),
        static_cast<unsigned long long>(args.seed),
        std::string(sim::camera_mode_name(*mode)).c_str(),
        std::string(sim::world_name(*world)).c_str(),
        s.intercepted ? "intercepted" : "not intercepted", s.miss_distance_m, s.time_to_intercept_s,
        s.final_prediction_error_m, s.frames, s.detections, scenario.paper_claim.c_str());
    if (!args.out_dir.empty()) std::printf("  log: %s/log.csv\n", args.out_dir.c_str());
  }
  return 0;
}

}  // namespace

Command add_scenario_command(CLI::App& root) {
  auto args = std::make_shared<ScenarioArgs>();
  CLI::App* app = root.add_subcommand(
      "scenario",
      "Run one closed-loop episode of a scenario (A, B, C, D, E, plane, throw, replay) in the sim; "
      "defaults: the scenario's paper planner and the project's best estimator (ekf-drag-magnus), "
      "the rendered camera (point clouds through the PCL detector)");
  app->add_option("name", args->name, "Scenario name (intercept list scenarios)")->required();
  app->add_option("--estimator", args->estimator, "Estimator (intercept list estimators)");
  app->add_option("--planner", args->planner, "Planner (intercept list planners)");
  app->add_option("--seed", args->seed, "Seed of the scenario's jitter and sensor noise")
      ->check(unsigned_integer());
  app->add_option("--mode", args->mode,
                  "Camera: rendered (640x480 clouds, detection) or measurement (no pixels)");
  app->add_option("--world", args->world,
                  "real (synthetic aerodynamics, stereo camera errors, latency, odometry error) "
                  "or ideal (the first releases' world)")
      ->capture_default_str();
  app->add_option("--flights", args->flights,
                  "Recorded flights for replay: track files or folders of them");
  app->add_option("--up", args->up, "Up axis of the --flights files: z or y")
      ->capture_default_str();
  app->add_option("--time-scale", args->time_scale, "Multiplies the --flights files' time column")
      ->capture_default_str();
  app->add_option("--prior", args->prior,
                  "A prior over k and spin learned by `fit --prior-out`, for estimators that "
                  "estimate them")
      ->type_name("PRIOR.json");
  app->add_option("--out", args->out_dir, "Write DIR/log.csv, one row per camera frame");
  app->add_option("--bag", args->bag,
                  "Write the episode's clouds, odometry and camera mount as a ROS bag (needs the "
                  "ROS module and the rendered camera)")
      ->type_name("OUT.bag");
  app->add_option("--bag-compression", args->bag_compression, "--bag's chunks: none, bz2 or lz4")
      ->capture_default_str();
  app->add_flag("--json", args->json, "One JSON document on stdout");
  return {app, [args](std::ostream& os) { return run_scenario(*args, os); }};
}

}  // namespace intercept::cli
