#include "intercept/sim/campaign.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <exception>
#include <iomanip>
#include <limits>
#include <mutex>
#include <sstream>
#include <thread>

#include "intercept/planning/planner.hpp"
#include "intercept/prediction/error.hpp"
#include "intercept/sim/oracle_estimator.hpp"
#include "intercept/sim/scenario.hpp"

namespace intercept::sim {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::uint64_t splitmix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

std::uint64_t fnv1a(const std::string& text) {
  std::uint64_t hash = 0xcbf29ce484222325ULL;
  for (const char c : text) {
    hash ^= static_cast<unsigned char>(c);
    hash *= 0x100000001b3ULL;
  }
  return hash;
}

void require_known(const std::vector<std::string>& names, const std::vector<std::string>& known,
                   const char* what) {
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (std::find(names.begin(), names.begin() + static_cast<std::ptrdiff_t>(i), names[i]) !=
        names.begin() + static_cast<std::ptrdiff_t>(i)) {
      throw Error(std::string("campaign: ") + what + " '" + names[i] + "' given twice");
    }
  }
  for (const auto& name : names) {
    if (std::find(known.begin(), known.end(), name) != known.end()) continue;
    std::ostringstream message;
    message << "unknown " << what << " '" << name << "'; known " << what << "s:";
    for (const auto& k : known) message << ' ' << k;
    throw Error(message.str());
  }
}

double median(std::vector<double> values) {
  values.erase(
      std::remove_if(values.begin(), values.end(), [](double v) { return !std::isfinite(v); }),
      values.end());
  if (values.empty()) return kNaN;
  std::sort(values.begin(), values.end());
  const std::size_t n = values.size();
  return n % 2 == 1 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

}  // namespace

void CampaignSpec::validate() const {
  if (scenarios.empty()) throw Error("campaign: no scenario given");
  if (estimators.empty()) throw Error("campaign: no estimator given");
  if (trials < 1) throw Error("campaign: trials must be >= 1, got " + std::to_string(trials));
  require_known(scenarios, scenario_names(), "scenario");
  require_known(estimators, episode_estimator_names(), "estimator");
  require_known(planners, planning::planner_names(), "planner");
  const bool replay = std::find(scenarios.begin(), scenarios.end(), "replay") != scenarios.end();
  if (replay && flights.empty()) {
    throw Error("campaign: the replay scenario needs recorded flights (--flights PATH...)");
  }
  if (!(flight_reading.time_scale > 0.0) || !std::isfinite(flight_reading.time_scale)) {
    throw Error("campaign: the flights' time scale must be finite and > 0, got " +
                std::to_string(flight_reading.time_scale));
  }
}

ScenarioOptions CampaignSpec::scenario_options() const {
  ScenarioOptions options;
  options.world = world;
  const bool replay = std::find(scenarios.begin(), scenarios.end(), "replay") != scenarios.end();
  if (replay) {
    static std::mutex loading;
    const std::lock_guard<std::mutex> lock(loading);
    if (!loaded_flights_) loaded_flights_ = load_flight_library(flights, flight_reading);
    options.flights = loaded_flights_;
  }
  return options;
}

std::string CampaignSpec::fingerprint() const {
  std::ostringstream out;
  const auto list = [&](const std::vector<std::string>& names) {
    for (std::size_t i = 0; i < names.size(); ++i) out << (i ? "," : "") << names[i];
  };
  out << "scenarios=";
  list(scenarios);
  out << ";estimators=";
  list(estimators);
  out << ";planners=";
  if (planners.empty()) out << "(scenario defaults)";
  list(planners);
  out << ";trials=" << trials << ";seed=" << seed << ";mode=" << camera_mode_name(mode)
      << ";world=" << world_name(world) << ";baseline=" << (baseline ? 1 : 0);
  if (!flights.empty()) {
    out << ";flights=";
    list(flights);
    out << ";up=" << estimation::to_string(flight_reading.up)
        << ";time_scale=" << flight_reading.time_scale;
  }
  if (prior) {  // the prior's numbers, exactly (a shard with another prior is another campaign)
    out << ";prior=" << prior->model << std::setprecision(17);
    for (int i = 0; i < 4; ++i) out << "," << prior->mean[i];
    for (int i = 0; i < 4; ++i) {
      for (int j = i; j < 4; ++j) out << "," << prior->covariance(i, j);
    }
  }
  return out.str();
}

Shard Shard::parse(const std::string& text, const std::string& flag) {
  const std::size_t slash = text.find('/');
  Shard shard;
  bool ok = slash != std::string::npos && slash > 0 && slash + 1 < text.size();
  if (ok) {
    try {
      std::size_t used_i = 0, used_n = 0;
      const std::string i_text = text.substr(0, slash), n_text = text.substr(slash + 1);
      shard.index = std::stoi(i_text, &used_i);
      shard.count = std::stoi(n_text, &used_n);
      ok = used_i == i_text.size() && used_n == n_text.size() && shard.count >= 1 &&
           shard.index >= 0 && shard.index < shard.count;
    } catch (const std::exception&) {
      ok = false;
    }
  }
  if (!ok) {
    throw Error(flag + ": expected I/N with 0 <= I < N (e.g. 0/4), got '" + text + "'");
  }
  return shard;
}

std::uint64_t trial_seed(std::uint64_t campaign_seed, const std::string& scenario, int trial) {
  return splitmix(splitmix(campaign_seed ^ fnv1a(scenario)) + static_cast<std::uint64_t>(trial));
}

std::vector<TrialKey> campaign_trials(const CampaignSpec& spec, const Shard& shard) {
  std::vector<TrialKey> keys;
  std::size_t index = 0;
  for (const std::string& scenario : spec.scenarios) {
    const std::vector<std::string> planners =
        spec.planners.empty() ? std::vector<std::string>{scenario_default_planner(scenario)}
                              : spec.planners;
    const auto add_block = [&](const std::string& estimator, const std::string& planner) {
      for (int trial = 0; trial < spec.trials; ++trial, ++index) {
        if (static_cast<int>(index % static_cast<std::size_t>(shard.count)) != shard.index) {
          continue;
        }
        keys.push_back(
            {scenario, estimator, planner, trial, trial_seed(spec.seed, scenario, trial), index});
      }
    };
    for (const std::string& estimator : spec.estimators) {
      for (const std::string& planner : planners) add_block(estimator, planner);
    }
    if (spec.baseline) add_block(std::string(), kBaselinePlanner);
  }
  return keys;
}

TrialResult run_trial(const CampaignSpec& spec, const TrialKey& key) {
  TrialResult result;
  result.key = key;
  result.miss_distance_m = kNaN;
  result.time_to_intercept_s = kNaN;
  result.final_prediction_error_m = kNaN;
  try {
    Scenario scenario = make_scenario(key.scenario, key.seed, spec.scenario_options());
    // A baseline trial's planner ignores every estimate: the cheapest estimator stands in.
    scenario.episode.estimator = key.estimator.empty() ? "paper-queue" : key.estimator;
    scenario.episode.estimator_config.prior = spec.prior;
    scenario.episode.camera.mode = spec.mode;
    scenario.episode.record_log = false;
    const auto planner = planning::make_planner(key.planner, scenario.planner);
    thread_local EpisodeRunner runner;
    const EpisodeResult episode = runner.run(scenario.episode, *planner);
    const EpisodeSummary& s = episode.summary;
    result.outcome = s.outcome;
    result.intercepted = s.intercepted;
    result.miss_distance_m = s.miss_distance_m;
    result.time_to_intercept_s = s.time_to_intercept_s;
    // A baseline trial predicts nothing of its own (its stand-in estimator's paths are unused).
    result.final_prediction_error_m = key.estimator.empty() ? kNaN : s.final_prediction_error_m;
    result.fault = s.fault;
    if (s.outcome != EpisodeOutcome::kFault && !std::isfinite(s.miss_distance_m)) {
      result.outcome = EpisodeOutcome::kFault;
      result.intercepted = false;
      result.fault = "non-finite miss distance";
    }
  } catch (const std::exception& e) {
    result.outcome = EpisodeOutcome::kFault;
    result.intercepted = false;
    result.fault = e.what();
  }
  return result;
}

std::vector<TrialResult> run_trials(const CampaignSpec& spec, const std::vector<TrialKey>& trials,
                                    int jobs,
                                    const std::function<void(std::size_t, std::size_t)>& progress) {
  std::vector<TrialResult> results(trials.size());
  if (trials.empty()) return results;
  unsigned threads = jobs > 0 ? static_cast<unsigned>(jobs) : std::thread::hardware_concurrency();
  threads = std::max(1u, std::min<unsigned>(threads, static_cast<unsigned>(trials.size())));
  std::atomic<std::size_t> next{0};
  std::atomic<std::size_t> done{0};
  std::mutex mutex;
  std::condition_variable finished;
  const auto work = [&]() {
    for (std::size_t i = next.fetch_add(1); i < trials.size(); i = next.fetch_add(1)) {
      results[i] = run_trial(spec, trials[i]);
      done.fetch_add(1);
      finished.notify_one();
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(threads);
  for (unsigned t = 0; t < threads; ++t) pool.emplace_back(work);
  std::size_t reported = 0;
  while (reported < trials.size()) {
    std::unique_lock<std::mutex> lock(mutex);
    finished.wait_for(lock, std::chrono::milliseconds(200));
    const std::size_t now = done.load();
    if (now != reported) {
      reported = now;
      if (progress) progress(reported, trials.size());
    }
  }
  for (auto& thread : pool) thread.join();
  return results;
}

std::vector<CampaignRow> summarize(const CampaignSpec& spec, std::vector<TrialResult> results) {
  const std::vector<TrialKey> all = campaign_trials(spec);
  std::sort(results.begin(), results.end(),
            [](const TrialResult& a, const TrialResult& b) { return a.key.index < b.key.index; });
  if (results.size() != all.size()) {
    throw Error("campaign: " + std::to_string(results.size()) +
                " trial results for a campaign of " + std::to_string(all.size()) +
                " trials (missing or extra shards?)");
  }
  for (std::size_t i = 0; i < all.size(); ++i) {
    const TrialKey& a = all[i];
    const TrialKey& b = results[i].key;
    if (b.index != a.index || b.scenario != a.scenario || b.estimator != a.estimator ||
        b.planner != a.planner || b.trial != a.trial || b.seed != a.seed) {
      throw Error("campaign: trial " + std::to_string(a.index) +
                  " is missing, duplicated or from another campaign");
    }
  }
  std::vector<CampaignRow> rows;
  for (std::size_t start = 0; start < results.size();) {
    std::size_t end = start;
    const TrialKey& key = results[start].key;
    while (end < results.size() && results[end].key.scenario == key.scenario &&
           results[end].key.estimator == key.estimator && results[end].key.planner == key.planner) {
      ++end;
    }
    CampaignRow row;
    row.scenario = key.scenario;
    row.estimator = key.estimator;
    row.planner = key.planner;
    row.trials = static_cast<int>(end - start);
    std::vector<double> miss, miss_caught, miss_missed, tti, fpe;
    int successes = 0;
    for (std::size_t i = start; i < end; ++i) {
      const TrialResult& r = results[i];
      if (r.intercepted) successes += 1;
      if (r.outcome == EpisodeOutcome::kFault) row.faults += 1;
      miss.push_back(r.miss_distance_m);
      (r.intercepted ? miss_caught : miss_missed).push_back(r.miss_distance_m);
      if (r.intercepted) tti.push_back(r.time_to_intercept_s);
      fpe.push_back(r.final_prediction_error_m);
    }
    row.success_rate = static_cast<double>(successes) / row.trials;
    row.success_ci95 = wilson_interval(successes, row.trials);
    row.median_miss_m = median(miss);
    row.median_miss_caught_m = median(miss_caught);
    row.median_miss_missed_m = median(miss_missed);
    row.median_time_to_intercept_s = median(tti);
    row.median_final_prediction_error_m = median(fpe);
    rows.push_back(row);
    start = end;
  }
  return rows;
}

}  // namespace intercept::sim
