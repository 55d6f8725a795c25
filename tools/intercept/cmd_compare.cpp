// intercept compare: a campaign over scenarios x estimators x planners x trials
// (sim/campaign.hpp), in parallel, deterministic for a seed whatever --jobs is;
// intercept merge: the same table from the --out directories of its shards.

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <set>

#include "cli_common.hpp"
#include "intercept/prediction/error.hpp"
#include "intercept/sim/campaign.hpp"
#include "intercept/sim/oracle_estimator.hpp"
#include "intercept/sim/scenario.hpp"

namespace intercept::cli {
namespace {

constexpr const char* kCampaignFile = "campaign.json";

struct CompareArgs {
  std::string scenarios = "throw";
  std::string estimators = "all";
  std::string planners;
  int trials = 20;
  std::uint64_t seed = 1;
  int jobs = 0;
  std::string shard = "0/1";
  std::string mode = "measurement";
  std::string world = "real";
  std::vector<std::string> flights;
  std::string up = "z";
  double time_scale = 1.0;
  std::string prior;
  bool no_baseline = false;
  std::string out_dir;
  bool json = false;
};

struct MergeArgs {
  std::vector<std::string> dirs;
  bool json = false;
};

nlohmann::json number(double value) {
  return std::isfinite(value) ? nlohmann::json(value) : nlohmann::json(nullptr);
}
double number_from(const nlohmann::json& value) {
  return value.is_null() ? std::nan("") : value.get<double>();
}

// The spec `merge` rebuilds the campaign from ("prior" only when one is set).
nlohmann::json spec_to_json(const sim::CampaignSpec& spec) {
  nlohmann::json j = {{"scenarios", spec.scenarios},
                      {"estimators", spec.estimators},
                      {"planners", spec.planners},
                      {"trials", spec.trials},
                      {"seed", spec.seed},
                      {"mode", std::string(sim::camera_mode_name(spec.mode))},
                      {"world", std::string(sim::world_name(spec.world))},
                      {"flights", spec.flights},
                      {"up", estimation::to_string(spec.flight_reading.up)},
                      {"time_scale", spec.flight_reading.time_scale},
                      {"baseline", spec.baseline},
                      {"fingerprint", spec.fingerprint()}};
  if (spec.prior) j["prior"] = nlohmann::json::parse(estimation::to_json(*spec.prior));
  return j;
}

sim::EpisodeOutcome parse_outcome(const std::string& text, const std::string& where) {
  for (const auto outcome : {sim::EpisodeOutcome::kCaught, sim::EpisodeOutcome::kBallLanded,
                             sim::EpisodeOutcome::kTimeout, sim::EpisodeOutcome::kFault}) {
    if (text == sim::to_string(outcome)) return outcome;
  }
  throw Error(where + ": unknown outcome '" + text + "'");
}

nlohmann::json trial_to_json(const sim::TrialResult& r) {
  nlohmann::json j = {{"index", r.key.index},
                      {"scenario", r.key.scenario},
                      {"estimator", r.key.estimator},
                      {"planner", r.key.planner},
                      {"trial", r.key.trial},
                      {"seed", r.key.seed},
                      {"outcome", sim::to_string(r.outcome)},
                      {"intercepted", r.intercepted},
                      {"miss_distance_m", number(r.miss_distance_m)},
                      {"time_to_intercept_s", number(r.time_to_intercept_s)},
                      {"final_prediction_error_m", number(r.final_prediction_error_m)}};
  if (!r.fault.empty()) j["fault"] = r.fault;
  return j;
}

sim::TrialResult trial_from_json(const nlohmann::json& j, const std::string& where) {
  sim::TrialResult r;
  r.key.index = j.at("index").get<std::size_t>();
  r.key.scenario = j.at("scenario").get<std::string>();
  r.key.estimator = j.at("estimator").get<std::string>();
  r.key.planner = j.at("planner").get<std::string>();
  r.key.trial = j.at("trial").get<int>();
  r.key.seed = j.at("seed").get<std::uint64_t>();
  r.outcome = parse_outcome(j.at("outcome").get<std::string>(), where);
  r.intercepted = j.at("intercepted").get<bool>();
  r.miss_distance_m = number_from(j.at("miss_distance_m"));
  r.time_to_intercept_s = number_from(j.at("time_to_intercept_s"));
  r.final_prediction_error_m = number_from(j.at("final_prediction_error_m"));
  if (j.contains("fault")) r.fault = j.at("fault").get<std::string>();
  return r;
}

void print_rows(const std::vector<sim::CampaignRow>& rows, bool json,
                const nlohmann::json& campaign, std::ostream& os) {
  nlohmann::json out = {{"campaign", campaign}, {"rows", nlohmann::json::array()}};
  for (const auto& row : rows) {
    out["rows"].push_back(
        {{"scenario", row.scenario},
         {"estimator",
          row.estimator.empty() ? nlohmann::json(nullptr) : nlohmann::json(row.estimator)},
         {"planner", row.planner},
         {"trials", row.trials},
         {"success_rate", row.success_rate},
         {"success_ci95", {row.success_ci95.lower, row.success_ci95.upper}},
         {"median_miss_m", number(row.median_miss_m)},
         {"median_miss_caught_m", number(row.median_miss_caught_m)},
         {"median_miss_missed_m", number(row.median_miss_missed_m)},
         {"median_time_to_intercept_s", number(row.median_time_to_intercept_s)},
         {"median_final_prediction_error_m", number(row.median_final_prediction_error_m)},
         {"faults", row.faults}});
  }
  if (json) {
    os << out.dump(2) << "\n";
    return;
  }
  std::printf("%-8s %-18s %-14s %6s %8s %15s %10s %10s %12s\n", "scenario", "estimator", "planner",
              "trials", "success", "95% interval", "miss_m", "tti_s", "final_err_m");
  for (const auto& row : rows) {
    std::printf("%-8s %-18s %-14s %6d %7.1f%% [%5.1f, %5.1f]%% %10.3f %10.3f %12.4f%s\n",
                row.scenario.c_str(), row.estimator.empty() ? "(none)" : row.estimator.c_str(),
                row.planner.c_str(), row.trials, 100.0 * row.success_rate,
                100.0 * row.success_ci95.lower, 100.0 * row.success_ci95.upper, row.median_miss_m,
                row.median_time_to_intercept_s, row.median_final_prediction_error_m,
                row.faults > 0 ? ("  (" + std::to_string(row.faults) + " faults)").c_str() : "");
  }
}

void print_progress(std::size_t done, std::size_t total) {
  constexpr int kWidth = 30;
  const int filled = static_cast<int>(kWidth * done / std::max<std::size_t>(total, 1));
  std::fprintf(stderr, "\r[%.*s%*s] %zu/%zu trials", filled, "##############################",
               kWidth - filled, "", done, total);
  if (done == total) std::fprintf(stderr, "\n");
  std::fflush(stderr);
}

int run_compare(const CompareArgs& args, std::ostream& os) {
  // Upper bounds: a campaign's trial keys are held in memory (1e6 per combination is
  // ~100 MB), and more threads than this is a typo.
  constexpr int kMaxTrials = 1000000;
  constexpr int kMaxJobs = 4096;
  if (args.trials < 1 || args.trials > kMaxTrials) {
    throw Error("--trials: must be in [1, " + std::to_string(kMaxTrials) + "], got " +
                std::to_string(args.trials));
  }
  if (args.jobs < 0 || args.jobs > kMaxJobs) {
    throw Error("--jobs: must be in [0, " + std::to_string(kMaxJobs) + "] (0: all cores), got " +
                std::to_string(args.jobs));
  }
  sim::CampaignSpec spec;
  spec.scenarios =
      split_names(args.scenarios, "--scenarios", sim::scenario_names(!args.flights.empty()));
  spec.estimators = split_names(args.estimators, "--estimators", sim::episode_estimator_names());
  if (!args.planners.empty()) {
    spec.planners = split_names(args.planners, "--planners", planning::planner_names());
  }
  spec.trials = args.trials;
  spec.seed = args.seed;
  const auto mode = sim::parse_camera_mode(args.mode);
  if (!mode) throw Error("--mode: expected measurement or rendered, got '" + args.mode + "'");
  spec.mode = *mode;
  const auto world = sim::parse_world(args.world);
  if (!world) throw Error("--world: expected real or ideal, got '" + args.world + "'");
  spec.world = *world;
  spec.flights = args.flights;
  spec.flight_reading.up = estimation::parse_up_axis(args.up);
  require_positive(args.time_scale, "--time-scale");
  spec.flight_reading.time_scale = args.time_scale;
  spec.baseline = !args.no_baseline;
  spec.validate();
  spec.prior = read_prior_option(args.prior, spec.estimators);
  (void)spec.scenario_options();  // read the flights before any trial runs
  const sim::Shard shard = sim::Shard::parse(args.shard);

  std::ofstream campaign_file;
  if (!args.out_dir.empty()) {  // fail before hours of trials, not after
    std::error_code error;
    std::filesystem::create_directories(args.out_dir, error);
    const std::string path = args.out_dir + "/" + kCampaignFile;
    campaign_file.open(path);
    if (error || !campaign_file) throw Error("--out: cannot write " + path);
  }
  const std::vector<sim::TrialKey> trials = sim::campaign_trials(spec, shard);
  const bool show_progress = isatty(STDERR_FILENO) != 0;
  const std::vector<sim::TrialResult> results = sim::run_trials(
      spec, trials, args.jobs,
      show_progress ? std::function<void(std::size_t, std::size_t)>(print_progress) : nullptr);
  for (const auto& r : results) {
    if (r.outcome == sim::EpisodeOutcome::kFault) {
      std::cerr << "note: trial " << r.key.trial << " of " << r.key.scenario << " ("
                << r.key.estimator << ", " << r.key.planner << ", seed " << r.key.seed
                << ") failed: " << r.fault << "\n";
    }
  }

  nlohmann::json campaign = spec_to_json(spec);
  campaign["shard"] = {{"index", shard.index}, {"count", shard.count}};
  if (campaign_file.is_open()) {
    nlohmann::json doc = campaign;
    doc["results"] = nlohmann::json::array();
    for (const auto& r : results) doc["results"].push_back(trial_to_json(r));
    campaign_file << doc.dump(1) << "\n";
  }
  if (shard.count > 1) {
    if (args.json) {
      os << nlohmann::json({{"campaign", campaign}, {"trials", results.size()}}).dump(2) << "\n";
    } else {
      std::printf("shard %d/%d: %zu trials done%s\n", shard.index, shard.count, results.size(),
                  args.out_dir.empty() ? " (no --out: nothing kept for merge)"
                                       : "; combine the shards' --out directories with "
                                         "`intercept merge`");
    }
    return 0;
  }
  campaign.erase("shard");
  print_rows(sim::summarize(spec, results), args.json, campaign, os);
  return 0;
}

int run_merge(const MergeArgs& args, std::ostream& os) {
  std::optional<sim::CampaignSpec> spec;
  std::string fingerprint;
  int count = 0;
  std::set<int> seen;
  std::vector<sim::TrialResult> results;
  for (const std::string& dir : args.dirs) {
    const std::string path = dir + "/" + kCampaignFile;
    std::ifstream file(path);
    if (!file) throw Error(path + ": cannot read (not a `compare --out` directory?)");
    nlohmann::json doc;
    try {
      doc = nlohmann::json::parse(file);
      const std::string this_fingerprint = doc.at("fingerprint").get<std::string>();
      const int index = doc.at("shard").at("index").get<int>();
      const int this_count = doc.at("shard").at("count").get<int>();
      if (!spec) {
        sim::CampaignSpec s;
        s.scenarios = doc.at("scenarios").get<std::vector<std::string>>();
        s.estimators = doc.at("estimators").get<std::vector<std::string>>();
        s.planners = doc.at("planners").get<std::vector<std::string>>();
        s.trials = doc.at("trials").get<int>();
        s.seed = doc.at("seed").get<std::uint64_t>();
        const auto mode = sim::parse_camera_mode(doc.at("mode").get<std::string>());
        if (!mode) throw Error(path + ": unknown mode");
        s.mode = *mode;
        const auto world = sim::parse_world(doc.at("world").get<std::string>());
        if (!world) throw Error(path + ": unknown world");
        s.world = *world;
        s.flights = doc.at("flights").get<std::vector<std::string>>();
        s.flight_reading.up = estimation::parse_up_axis(doc.at("up").get<std::string>());
        s.flight_reading.time_scale = doc.at("time_scale").get<double>();
        s.baseline = doc.at("baseline").get<bool>();
        if (doc.contains("prior") && !doc.at("prior").is_null()) {
          s.prior = estimation::flight_prior_from_json(doc.at("prior").dump(), path + ": prior");
        }
        s.validate();
        if (s.fingerprint() != this_fingerprint) throw Error(path + ": inconsistent campaign");
        spec = s;
        fingerprint = this_fingerprint;
        count = this_count;
      } else if (this_fingerprint != fingerprint || this_count != count) {
        throw Error(path + ": a shard of another campaign (" + this_fingerprint + ", " +
                    std::to_string(this_count) + " shards) than " + args.dirs.front() + " (" +
                    fingerprint + ", " + std::to_string(count) + " shards)");
      }
      if (index < 0 || index >= this_count) {
        throw Error(path + ": shard index " + std::to_string(index) + " outside 0.." +
                    std::to_string(this_count - 1));
      }
      if (!seen.insert(index).second) {
        throw Error(path + ": shard " + std::to_string(index) + "/" + std::to_string(count) +
                    " given twice");
      }
      for (const auto& trial : doc.at("results")) results.push_back(trial_from_json(trial, path));
    } catch (const nlohmann::json::exception& e) {
      throw Error(path + ": not a campaign file: " + e.what());
    }
  }
  if (static_cast<int>(seen.size()) != count) {
    throw Error("merge: " + std::to_string(seen.size()) + " of " + std::to_string(count) +
                " shards given");
  }
  print_rows(sim::summarize(*spec, results), args.json, spec_to_json(*spec), os);
  return 0;
}

}  // namespace

Command add_compare_command(CLI::App& root) {
  auto args = std::make_shared<CompareArgs>();
  CLI::App* app = root.add_subcommand(
      "compare",
      "Run a campaign (scenarios x estimators x planners x trials) in the sim and print, per "
      "combination, the success rate and the median miss distance, time to intercept and final "
      "prediction error. Every estimator and planner faces the same trials (paired seeds)");
  app->add_option("--scenarios", args->scenarios, "Comma-separated scenarios, or all")
      ->capture_default_str();
  app->add_option("--estimators", args->estimators,
                  "Comma-separated estimators, or all (the registry's and oracle)")
      ->capture_default_str();
  app->add_option("--planners", args->planners,
                  "Comma-separated planners (default: each scenario's own)");
  app->add_option("--trials", args->trials, "Trials per combination")->capture_default_str();
  app->add_option("--seed", args->seed, "Campaign seed")
      ->check(unsigned_integer())
      ->capture_default_str();
  app->add_option("--jobs", args->jobs, "Threads (0: all cores); results do not depend on it")
      ->capture_default_str();
  app->add_option("--shard", args->shard,
                  "Run only shard I of N (I/N, 0-based); combine the --out dirs with merge")
      ->capture_default_str();
  app->add_option("--mode", args->mode, "Camera: measurement (fast) or rendered")
      ->capture_default_str();
  app->add_option("--world", args->world,
                  "real (synthetic aerodynamics, stereo camera errors, latency, odometry error) "
                  "or ideal (the first releases' world)")
      ->capture_default_str();
  app->add_option("--flights", args->flights,
                  "Recorded flights for the replay scenario: track files or folders of them");
  app->add_option("--up", args->up, "Up axis of the --flights files: z or y")
      ->capture_default_str();
  app->add_option("--time-scale", args->time_scale, "Multiplies the --flights files' time column")
      ->capture_default_str();
  app->add_option("--prior", args->prior,
                  "A prior over k and spin learned by `fit --prior-out`, for estimators that "
                  "estimate them (carried in --out's campaign.json for merge)")
      ->type_name("PRIOR.json");
  app->add_flag("--no-baseline", args->no_baseline,
                "Drop the per-scenario hover baseline row (estimator null)");
  app->add_option("--out", args->out_dir, "Write DIR/campaign.json (every trial's result)");
  app->add_flag("--json", args->json, "One JSON document on stdout");
  return {app, [args](std::ostream& os) { return run_compare(*args, os); }};
}

Command add_merge_command(CLI::App& root) {
  auto args = std::make_shared<MergeArgs>();
  CLI::App* app = root.add_subcommand(
      "merge",
      "Combine the --out directories of the shards of one compare campaign into its table");
  app->add_option("dirs", args->dirs, "The shards' --out directories")->required();
  app->add_flag("--json", args->json, "One JSON document on stdout");
  return {app, [args](std::ostream& os) { return run_merge(*args, os); }};
}

}  // namespace intercept::cli
