#pragma once
// A comparison campaign: every (scenario, estimator, planner) combination run
// over N trials, in parallel, with results that do not depend on the number of
// threads or on how the trials are split into shards.
//
// Trial i of scenario S uses the seed trial_seed(campaign seed, S, i) for
// every estimator and planner, so all of them face the same throws and the
// same sensor noise (a paired comparison). Shard I of N takes the trials
// whose index in the campaign's trial list is I modulo N; merging the N
// shards' results gives exactly the single run's table.
//
// Baseline: with `baseline` set, each scenario also runs its trials with the `hover` planner
// (the UAV holds its start pose; no estimator is used), reported as a row with an empty
// estimator name (JSON null): what a UAV that does nothing catches of the same throws.
//
// Metrics per trial: miss_distance_m is the closest approach, on the physics grid, of the ball's
// true path to the UAV's centre, with the ball going on along its path after a catch and the UAV
// held at its pose at the catch (EpisodeSummary). Caught <=> miss <= catch radius.

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "intercept/estimation/flight_prior.hpp"
#include "intercept/sim/campaign_statistics.hpp"
#include "intercept/sim/depth_camera.hpp"
#include "intercept/sim/episode.hpp"
#include "intercept/sim/scenario.hpp"

namespace intercept::sim {

struct CampaignSpec {
  std::vector<std::string> scenarios;
  std::vector<std::string> estimators;
  /// Empty: each scenario's own default planner.
  std::vector<std::string> planners;
  int trials = 20;
  std::uint64_t seed = 1;
  CameraMode mode = CameraMode::kMeasurement;
  WorldKind world = WorldKind::kReal;
  /// Recorded flights for the `replay` scenario (track files or folders), and how to read them.
  std::vector<std::string> flights;
  FlightReadOptions flight_reading;
  /// Add the hover baseline row per scenario.
  bool baseline = true;
  /// A learned prior for every trial's estimator (EstimatorConfig::prior); none by default.
  std::optional<estimation::FlightPrior> prior;
  /// Throws intercept::Error for unknown names (listing the known ones), no
  /// scenario or estimator, or trials < 1.
  void validate() const;
  /// A one-line fingerprint of everything above (merge refuses shards whose fingerprints differ).
  std::string fingerprint() const;
  /// The scenario options every trial uses (the flight library loaded once, on first use, and
  /// shared by all trials and threads). Throws intercept::Error for unreadable flights.
  ScenarioOptions scenario_options() const;

 private:
  mutable std::shared_ptr<const ReplayBank> loaded_flights_;
};

/// The planner of the baseline rows (their estimator is empty: none).
inline constexpr const char* kBaselinePlanner = "hover";

struct Shard {
  int index = 0;  ///< I in I/N, 0-based
  int count = 1;  ///< N
  /// Parses "I/N" (0 <= I < N); throws intercept::Error naming `flag` otherwise.
  static Shard parse(const std::string& text, const std::string& flag = "--shard");
};

struct TrialKey {
  std::string scenario;
  std::string estimator;
  std::string planner;
  int trial = 0;
  std::uint64_t seed = 0;
  std::size_t index = 0;  ///< position in the campaign's full trial list
};

struct TrialResult {
  TrialKey key;
  EpisodeOutcome outcome = EpisodeOutcome::kFault;
  bool intercepted = false;
  double miss_distance_m = 0.0;
  double time_to_intercept_s = 0.0;
  double final_prediction_error_m = 0.0;
  std::string fault;  ///< for kFault: what went wrong (an exception's message, a NaN)
};

struct CampaignRow {
  std::string scenario;
  std::string estimator;
  std::string planner;
  int trials = 0;
  double success_rate = 0.0;
  RateInterval success_ci95;  ///< 95% Wilson interval of success_rate
  /// Medians of the closest approach: all trials, the caught ones, the missed ones (NaN: none).
  double median_miss_m = 0.0;
  double median_miss_caught_m = 0.0;
  double median_miss_missed_m = 0.0;
  /// Over the intercepted trials; NaN when none.
  double median_time_to_intercept_s = 0.0;
  /// Over the trials with a prediction; NaN when none.
  double median_final_prediction_error_m = 0.0;
  int faults = 0;
};

/// The seed of trial `trial` of `scenario` in a campaign seeded `campaign_seed`.
std::uint64_t trial_seed(std::uint64_t campaign_seed, const std::string& scenario, int trial);
/// Every trial of the campaign (scenario-major, then estimator, planner, trial), or one shard's.
std::vector<TrialKey> campaign_trials(const CampaignSpec& spec, const Shard& shard = {});
/// Runs one trial; never throws (an exception inside becomes a kFault result with its message).
TrialResult run_trial(const CampaignSpec& spec, const TrialKey& key);
/// Runs the trials on `jobs` threads (0: all cores); `progress(done, total)` is called from
/// the calling thread. Results come back in the order of `trials`.
std::vector<TrialResult> run_trials(
    const CampaignSpec& spec, const std::vector<TrialKey>& trials, int jobs,
    const std::function<void(std::size_t, std::size_t)>& progress = {});
/// One row per (scenario, estimator, planner), in campaign order. `results` may come from
/// several shards in any order; every trial of the campaign must be present exactly once
/// (throws intercept::Error otherwise).
std::vector<CampaignRow> summarize(const CampaignSpec& spec, std::vector<TrialResult> results);

}  // namespace intercept::sim
