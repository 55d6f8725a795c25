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
  std::string out_dir;
  bool json = false;
};

int run_scenario(const ScenarioArgs& args) {
  sim::CampaignSpec check;  // validates the three names with the usual "known ..." messages
  check.scenarios = {args.name};
  check.estimators = {args.estimator.empty() ? sim::default_estimator() : args.estimator};
  if (!args.planner.empty()) check.planners = {args.planner};
  check.trials = 1;
  check.validate();
  const auto mode = sim::parse_camera_mode(args.mode);
  if (!mode) throw Error("--mode: expected measurement or rendered, got '" + args.mode + "'");

  sim::Scenario scenario = sim::make_scenario(args.name, args.seed);
  scenario.episode.estimator = check.estimators.front();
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
                        {"outcome", sim::to_string(s.outcome)},
                        {"intercepted", s.intercepted},
                        {"miss_distance_m", s.miss_distance_m},
                        {"time_to_intercept_s", s.time_to_intercept_s},
                        {"final_prediction_error_m", s.final_prediction_error_m},
                        {"frames", s.frames},
                        {"detections", s.detections}};
  if (!s.fault.empty()) out["fault"] = s.fault;
  if (args.json) {
    std::cout << out.dump(2) << "\n";
  } else {
    std::printf(
        "scenario %s (%s): %s, %s with %s, seed %llu, %s camera\n"
        "  %s: miss %.3f m, time to intercept %.3f s, final prediction error %.3f m, "
        "%d frames, %d detections\n  paper: %s\n",
        scenario.name.c_str(), scenario.description.c_str(), sim::to_string(s.outcome),
        planner_name.c_str(), scenario.episode.estimator.c_str(),
        static_cast<unsigned long long>(args.seed),
        std::string(sim::camera_mode_name(*mode)).c_str(),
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
      "Run one closed-loop episode of a scenario (A, B, C, D, E, plane, throw) in the sim; "
      "defaults: the scenario's paper planner and the project's best estimator (ekf-drag-magnus), "
      "the rendered camera (point clouds through the PCL detector)");
  app->add_option("name", args->name, "Scenario name (intercept list scenarios)")->required();
  app->add_option("--estimator", args->estimator, "Estimator (intercept list estimators)");
  app->add_option("--planner", args->planner, "Planner (intercept list planners)");
  app->add_option("--seed", args->seed, "Seed of the scenario's jitter and sensor noise");
  app->add_option("--mode", args->mode,
                  "Camera: rendered (640x480 clouds, detection) or measurement (no pixels)");
  app->add_option("--out", args->out_dir, "Write DIR/log.csv, one row per camera frame");
  app->add_flag("--json", args->json, "One JSON document on stdout");
  return {app, [args]() { return run_scenario(*args); }};
}

}  // namespace intercept::cli
