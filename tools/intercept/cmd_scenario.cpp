// intercept scenario NAME: one closed-loop episode of a scenario (sim/scenario.hpp),
// with its summary on stdout and, with --out DIR, DIR/log.csv (one row per camera frame).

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
  bool json = false;
};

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
  const sim::EpisodeResult result = sim::run_episode(scenario.episode, *planner);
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
  app->add_flag("--json", args->json, "One JSON document on stdout");
  return {app, [args](std::ostream& os) { return run_scenario(*args, os); }};
}

}  // namespace intercept::cli
