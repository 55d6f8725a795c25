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

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "intercept/sim/depth_camera.hpp"
#include "intercept/sim/episode.hpp"

namespace intercept::sim {

struct CampaignSpec {
  std::vector<std::string> scenarios;
  std::vector<std::string> estimators;
  /// Empty: each scenario's own default planner.
  std::vector<std::string> planners;
  int trials = 20;
  std::uint64_t seed = 1;
  CameraMode mode = CameraMode::kMeasurement;
  /// Throws intercept::Error for unknown names (listing the known ones), no
  /// scenario or estimator, or trials < 1.
  void validate() const;
  /// A one-line fingerprint of everything above (merge refuses shards whose fingerprints differ).
  std::string fingerprint() const;
};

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
  double median_miss_m = 0.0;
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
