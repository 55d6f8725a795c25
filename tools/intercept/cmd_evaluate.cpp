// intercept evaluate: compare estimators on recorded tracks with the
// observe/horizon protocol of ARCHITECTURE.md (estimation/evaluation.hpp),
// or with --online on whole streamed tracks (estimation/online_evaluation.hpp).

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <limits>
#include <memory>
#include <span>

#include "cli_common.hpp"
#include "intercept/estimation/estimator_registry.hpp"
#include "intercept/estimation/evaluation.hpp"
#include "intercept/estimation/flight_plausibility.hpp"
#include "intercept/estimation/online_evaluation.hpp"
#include "intercept/estimation/segmentation.hpp"
#include "intercept/estimation/track_io.hpp"
#include "intercept/prediction/error.hpp"

namespace intercept::cli {
namespace {

struct EvaluateArgs : TrackInputArgs {
  std::vector<std::string> tracks;
  std::string estimators;
  double observe = 0.0;
  /// Set when --observe is given (it is required without --online).
  const CLI::Option* observe_option = nullptr;
  double horizon = 0.0;
  bool online = false;
  std::string prior;
  bool json = false;
};

std::vector<std::string> parse_estimators(const std::string& text) {
  if (text == "all") return estimation::estimator_names();
  std::vector<std::string> names;
  std::size_t start = 0;
  while (true) {
    const std::size_t end = text.find(',', start);
    const std::string name = text.substr(start, end == std::string::npos ? end : end - start);
    if (name.empty()) throw Error("--estimator: empty name in '" + text + "'");
    names.push_back(name);
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return names;
}

// Unknown names fail before any work.
void check_estimators(const std::vector<std::string>& names,
                      const estimation::EstimatorConfig& config) {
  for (const std::string& name : names) {
    try {
      (void)estimation::make_estimator(name, config);
    } catch (const Error& e) {
      throw Error(std::string("--estimator: ") + e.what());
    }
  }
}

void print_online_results(const EvaluateArgs& args,
                          const estimation::OnlineEvaluationOptions& options,
                          const std::vector<estimation::OnlineEvaluationResult>& totals,
                          const std::vector<std::vector<double>>& common, std::size_t sample_count,
                          std::size_t segment_count, std::ostream& os);

// --online: every whole track streamed through every estimator
// (online_evaluation.hpp); the segmentation is only the scorer's truth. The
// track is held whole (online evaluation needs its segments before scoring).
int run_evaluate_online(const EvaluateArgs& args, std::ostream& os) {
  estimation::OnlineEvaluationOptions options;
  if (args.observe_option != nullptr && args.observe_option->count() > 0) {
    if (!(std::isfinite(args.observe) && args.observe >= 0.0)) {
      throw Error("--observe: must be finite and >= 0, got " + std::to_string(args.observe));
    }
    options.observe_s = args.observe;
  }
  require_positive(args.horizon, "--horizon");
  validate_track_input(args);
  const std::vector<std::string> names = parse_estimators(args.estimators);
  estimation::EstimatorConfig config;
  check_estimators(names, config);
  config.prior = read_prior_option(args.prior, names);
  options.horizon_s = args.horizon;
  options.default_sigma_m = args.sigma;
  options.keep_records = true;  // for the comparison on common updates, dropped per track
  estimation::SegmentationOptions segmentation;
  segmentation.max_gap_s = args.max_gap;
  const estimation::ReadOptions read_options = make_read_options(args);

  std::vector<std::unique_ptr<estimation::Estimator>> estimators;
  for (const std::string& name : names) {
    estimators.push_back(estimation::make_estimator(name, config));
  }
  std::vector<std::vector<estimation::OnlineEvaluationResult>> parts(names.size());
  std::vector<std::vector<double>> common(names.size());  // errors at updates all scored
  std::size_t segment_count = 0;
  std::size_t sample_count = 0;
  for (const std::string& path : args.tracks) {
    estimation::ReadStats stats;
    const estimation::Track track = estimation::read_track(path, read_options, &stats);
    if (stats.rows_skipped > 0) {
      std::cerr << "note: " << path << ": skipped " << stats.rows_skipped
                << " bad row(s); first: " << stats.first_skipped << "\n";
    }
    const std::vector<estimation::FlightSegment> segments =
        estimation::segment_free_flights(track, segmentation);
    segment_count += segments.size();
    sample_count += track.size();
    std::vector<estimation::OnlineEvaluationResult> track_results;
    for (std::size_t e = 0; e < names.size(); ++e) {
      track_results.push_back(estimation::evaluate_online(*estimators[e], config.common.model,
                                                          track, segments, options));
    }
    const std::vector<std::vector<double>> track_common =
        estimation::common_scored_errors(track_results);
    for (std::size_t e = 0; e < names.size(); ++e) {
      common[e].insert(common[e].end(), track_common[e].begin(), track_common[e].end());
      track_results[e].records = {};
      parts[e].push_back(std::move(track_results[e]));
    }
  }
  std::vector<estimation::OnlineEvaluationResult> totals;
  for (std::size_t e = 0; e < names.size(); ++e) {
    totals.push_back(estimation::combine_online_results(parts[e]));
    totals.back().estimator = names[e];
  }
  print_online_results(args, options, totals, common, sample_count, segment_count, os);
  return 0;
}

void print_online_results(const EvaluateArgs& args,
                          const estimation::OnlineEvaluationOptions& options,
                          const std::vector<estimation::OnlineEvaluationResult>& totals,
                          const std::vector<std::vector<double>>& common, std::size_t sample_count,
                          std::size_t segment_count, std::ostream& os) {
  nlohmann::json out;
  out["observe_s"] = options.observe_s;
  out["horizon_s"] = options.horizon_s;
  out["online"] = true;
  // The updates every listed estimator scored: medians on identical updates.
  out["common_updates"] = common.empty() ? 0 : common.front().size();
  out["results"] = nlohmann::json::array();
  if (!args.json) {
    std::printf(
        "evaluate --online: %zu track(s), %zu samples streamed, %zu free-flight segments "
        "(scorer's truth; observe >= %g s, horizon %g s)\n",
        args.tracks.size(), sample_count, segment_count, options.observe_s, options.horizon_s);
    std::printf("%-18s %8s %8s %14s %11s %11s %11s %8s %6s %14s %15s\n", "estimator", "scorable",
                "coverage", "median_error_m", "p90_error_m", "median_nees", "reacquire_s",
                "num_fail", "resets", "mean_update_us", "common_median_m");
  }
  for (std::size_t e = 0; e < totals.size(); ++e) {
    const estimation::OnlineEvaluationResult& r = totals[e];
    const double common_median = estimation::median_of(common[e]);
    out["results"].push_back({{"estimator", r.estimator},
                              {"scorable", r.scorable},
                              {"coverage", r.coverage},
                              {"median_error_m", r.median_error_m},
                              {"p90_error_m", r.p90_error_m},
                              {"median_nees", r.median_nees},
                              {"reacquire_s", r.reacquire_s},
                              {"segments", r.segments},
                              {"segments_not_reacquired", r.segments_not_reacquired},
                              {"numerical_failures", r.numerical_failures},
                              {"resets", r.resets},
                              {"mean_update_us", r.mean_update_us},
                              {"median_error_common_m", common_median}});
    if (!args.json) {
      std::printf(
          "%-18s %8zu %8.4f %14.4f %11.4f %11.3f %11.4f %8zu %6zu %14.2f %15.4f%s\n",
          r.estimator.c_str(), r.scorable, r.coverage, r.median_error_m, r.p90_error_m,
          r.median_nees, r.reacquire_s, r.numerical_failures, r.resets, r.mean_update_us,
          common_median,
          r.segments_not_reacquired > 0
              ? ("  (" + std::to_string(r.segments_not_reacquired) + " segment(s) never covered)")
                    .c_str()
              : "");
    }
  }
  if (args.json) os << out.dump(2) << "\n";
}

int run_evaluate(const EvaluateArgs& args, std::ostream& os) {
  if (args.online) return run_evaluate_online(args, os);
  if (args.observe_option == nullptr || args.observe_option->count() == 0) {
    throw Error("--observe: required (optional only with --online)");
  }
  require_positive(args.observe, "--observe");
  require_positive(args.horizon, "--horizon");
  validate_track_input(args);
  const std::vector<std::string> names = parse_estimators(args.estimators);
  estimation::EstimatorConfig config;
  for (const std::string& name : names) {
    try {
      (void)estimation::make_estimator(name, config);  // unknown names fail before any work
    } catch (const Error& e) {
      throw Error(std::string("--estimator: ") + e.what());
    }
  }
  config.prior = read_prior_option(args.prior, names);

  estimation::EvaluationOptions options;
  options.observe_s = args.observe;
  options.horizon_s = args.horizon;
  options.default_sigma_m = args.sigma;
  estimation::SegmentationOptions segmentation;
  segmentation.max_gap_s = args.max_gap;
  const estimation::ReadOptions read_options = make_read_options(args);

  // Tracks are streamed block by block (segmentation.hpp, "Streaming"): each
  // block's cases go through every estimator at once and only the per-case
  // errors are kept, so memory is bounded by the block, not the file.
  std::vector<std::unique_ptr<estimation::Estimator>> estimators;
  std::vector<estimation::EvaluationResult> totals(names.size());
  std::vector<double> update_seconds(names.size(), 0.0);
  for (std::size_t e = 0; e < names.size(); ++e) {
    estimators.push_back(estimation::make_estimator(names[e], config));
    totals[e].estimator = names[e];
  }
  estimation::CaseSkips skips;
  std::size_t segment_count = 0;
  std::size_t non_ballistic = 0;  // segments left out: not a free flight (flight_plausibility.hpp)
  std::size_t case_count = 0;
  for (const std::string& path : args.tracks) {
    std::ifstream in(path);
    if (!in) {
      throw Error(path + ": cannot open the track file (" + std::strerror(errno) + ")");
    }
    estimation::TrackReader reader(in, path, read_options);
    const auto evaluate_block = [&](const estimation::Track& block,
                                    std::span<const estimation::FlightSegment> segments) {
      segment_count += segments.size();
      std::size_t rejected = 0;
      const std::vector<estimation::FlightSegment> flights =
          estimation::ballistic_segments(block, segments, args.sigma, &rejected);
      non_ballistic += rejected;
      const std::vector<estimation::EvaluationCase> cases =
          estimation::make_evaluation_cases(block, flights, options, &skips);
      case_count += cases.size();
      if (cases.empty()) return;
      for (std::size_t e = 0; e < names.size(); ++e) {
        const estimation::EvaluationResult part =
            estimation::evaluate_estimator(*estimators[e], config.common.model, cases, options);
        estimation::EvaluationResult& total = totals[e];
        total.segments += part.segments;
        total.failed += part.failed;
        total.updates += part.updates;
        if (part.updates > 0) {
          update_seconds[e] += 1e-6 * part.mean_update_us * static_cast<double>(part.updates);
        }
        total.errors_m.insert(total.errors_m.end(), part.errors_m.begin(), part.errors_m.end());
        total.nees.insert(total.nees.end(), part.nees.begin(), part.nees.end());
      }
    };
    estimation::stream_free_flights(reader, segmentation, {}, evaluate_block);
    const estimation::ReadStats& stats = reader.stats();
    if (stats.rows_skipped > 0) {
      std::cerr << "note: " << path << ": skipped " << stats.rows_skipped
                << " bad row(s); first: " << stats.first_skipped << "\n";
    }
  }
  for (std::size_t e = 0; e < names.size(); ++e) {
    estimation::EvaluationResult& total = totals[e];
    total.median_error_m = estimation::median_of(total.errors_m);
    total.p90_error_m = estimation::percentile_of(total.errors_m, 0.9);
    total.median_nees = estimation::median_of(total.nees);
    total.mean_update_us = total.updates == 0
                               ? std::numeric_limits<double>::quiet_NaN()
                               : 1e6 * update_seconds[e] / static_cast<double>(total.updates);
  }

  nlohmann::json out;
  out["observe_s"] = args.observe;
  out["horizon_s"] = args.horizon;
  out["non_ballistic_segments"] = non_ballistic;
  out["results"] = nlohmann::json::array();
  if (!args.json) {
    std::printf(
        "evaluate: %zu track(s), %zu free-flight segments (%zu left out: not ballistic), %zu long "
        "enough (observe %g s, horizon %g s; %zu skipped: no sample within half a frame of the "
        "target, %zu: too few observed)\n",
        args.tracks.size(), segment_count, non_ballistic, case_count, args.observe, args.horizon,
        skips.no_sample_near_target, skips.too_few_observed);
    std::printf("%-20s %9s %15s %12s %12s %17s\n", "estimator", "segments", "median_error_m",
                "p90_error_m", "median_nees", "mean_update_us");
  }
  for (const estimation::EvaluationResult& r : totals) {
    out["results"].push_back({{"estimator", r.estimator},
                              {"segments", r.segments},
                              {"median_error_m", r.median_error_m},
                              {"p90_error_m", r.p90_error_m},
                              {"median_nees", r.median_nees},
                              {"mean_update_us", r.mean_update_us}});
    if (!args.json) {
      std::printf(
          "%-20s %9zu %15.4f %12.4f %12.3f %17.2f%s\n", r.estimator.c_str(), r.segments,
          r.median_error_m, r.p90_error_m, r.median_nees, r.mean_update_us,
          r.failed > 0 ? ("  (" + std::to_string(r.failed) + " without an estimate)").c_str() : "");
    }
  }
  if (args.json) os << out.dump(2) << "\n";
  return 0;
}

}  // namespace

Command add_evaluate_command(CLI::App& root) {
  auto args = std::make_shared<EvaluateArgs>();
  CLI::App* app = root.add_subcommand(
      "evaluate",
      "Compare estimators on recorded tracks: per free-flight segment, observe the first "
      "--observe seconds, predict --horizon seconds further, compare with the measured sample "
      "nearest that time. Segments that are not free flights (flight_plausibility.hpp: a drag + "
      "Magnus fit that does not explain them at the noise level or needs unphysical parameters) "
      "are left out and counted (non_ballistic_segments)");
  app->add_option("tracks", args->tracks, "Track files (CSV: t,x,y,z[,sx,sy,sz])")
      ->required()
      ->type_name("TRACK.csv...");
  app->add_option("--estimator", args->estimators,
                  "Estimator names, comma-separated (see `intercept list`), or all")
      ->required();
  args->observe_option =
      app->add_option("--observe", args->observe,
                      "Observed time from the segment start [s] (required without --online; with "
                      "--online the least time from the segment start before an update is scored, "
                      "default 0.05)");
  app->add_option("--horizon", args->horizon, "Prediction horizon after the observation [s]")
      ->required();
  app->add_flag("--online", args->online,
                "Stream each whole track through each estimator, one update per sample; score "
                "every update at least --observe after its segment's start whose target lies in "
                "the same segment");
  add_track_input_options(app, *args);
  app->add_option("--prior", args->prior,
                  "A prior over k and spin learned by `fit --prior-out` (flight_prior.hpp), for "
                  "the estimators that estimate them")
      ->type_name("PRIOR.json");
  app->add_flag("--json", args->json, "One JSON document on stdout");
  return {app, [args](std::ostream& os) { return run_evaluate(*args, os); }};
}

}  // namespace intercept::cli
