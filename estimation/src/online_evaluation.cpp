#include "intercept/estimation/online_evaluation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <sstream>

#include "intercept/estimation/estimator_registry.hpp"
#include "intercept/estimation/evaluation.hpp"
#include "intercept/prediction/error.hpp"

namespace intercept::estimation {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Slack on time comparisons (sums of sample times) [s].
constexpr double kTimeEpsilon = 1e-9;

template <typename V>
void require(bool ok, const char* field, const char* rule, V value) {
  if (!ok) {
    std::ostringstream msg;
    msg << "evaluate --online: " << field << " must be " << rule << ", got " << value;
    throw Error(msg.str());
  }
}

// The pooled statistics of a result from its per-update and per-segment values.
void finish(OnlineEvaluationResult& r) {
  r.coverage =
      r.scorable == 0 ? kNaN : static_cast<double>(r.covered) / static_cast<double>(r.scorable);
  r.median_error_m = median_of(r.errors_m);
  r.p90_error_m = percentile_of(r.errors_m, 0.9);
  r.median_nees = median_of(r.nees);
  r.reacquire_s = median_of(r.reacquire_per_segment_s);
  r.mean_update_us =
      r.updates == 0 ? kNaN : 1e6 * r.update_seconds / static_cast<double>(r.updates);
}

}  // namespace

void OnlineEvaluationOptions::validate() const {
  require(std::isfinite(observe_s) && observe_s >= 0.0, "observe_s", "finite and >= 0", observe_s);
  require(std::isfinite(horizon_s) && horizon_s > 0.0, "horizon_s", "finite and > 0", horizon_s);
  require(std::isfinite(default_sigma_m) && default_sigma_m > 0.0, "default_sigma_m",
          "finite and > 0", default_sigma_m);
  predictor.validate();
}

OnlineEvaluationResult evaluate_online(Estimator& estimator,
                                       const prediction::FlightModel::Options& assumed_model,
                                       const Track& track, std::span<const FlightSegment> truth,
                                       const OnlineEvaluationOptions& options) {
  options.validate();
  track.validate();
  const prediction::FlightModel model(assumed_model);
  const double half_frame = 0.5 * track.median_period_s();

  // The scorer's truth: each sample's segment, and each segment's samples.
  std::vector<std::size_t> segment_of(track.size(), OnlineUpdateRecord::kNoSegment);
  std::vector<std::vector<std::size_t>> segment_samples(truth.size());
  for (std::size_t s = 0; s < truth.size(); ++s) {
    const FlightSegment& segment = truth[s];
    if (!(segment.begin < segment.end && segment.end <= track.size())) {
      std::ostringstream msg;
      msg << "evaluate --online: " << track.source << ": segment " << s << " [" << segment.begin
          << ", " << segment.end << ") is outside the track's " << track.size() << " samples";
      throw Error(msg.str());
    }
    segment_samples[s] = segment.sample_indices();
    for (const std::size_t i : segment_samples[s]) segment_of[i] = s;
  }

  OnlineEvaluationResult result;
  result.estimator = estimator.name();
  result.segments = truth.size();
  if (options.keep_records) result.records.reserve(track.size());
  std::vector<std::optional<double>> reacquired(truth.size());
  std::chrono::steady_clock::duration update_time{0};
  prediction::PredictedPath path;

  estimator.reset();
  for (std::size_t i = 0; i < track.size(); ++i) {
    const Measurement m = track.measurement(i, options.default_sigma_m);
    const auto start = std::chrono::steady_clock::now();
    const UpdateResult update = estimator.update(m);
    update_time += std::chrono::steady_clock::now() - start;
    ++result.updates;
    if (update.status == UpdateStatus::kNumericalFailure) ++result.numerical_failures;
    if (update.status == UpdateStatus::kReset) ++result.resets;
    if (update.status == UpdateStatus::kOutlier) ++result.outliers;

    OnlineUpdateRecord record;
    record.t_s = m.t_s;
    record.status = update.status;
    record.segment = segment_of[i];
    record.t_reference_s = kNaN;
    record.error_m = kNaN;
    record.nees = kNaN;
    if (record.segment != OnlineUpdateRecord::kNoSegment) {
      const FlightSegment& segment = truth[record.segment];
      const std::vector<std::size_t>& samples = segment_samples[record.segment];
      const std::optional<Estimate> estimate = estimator.estimate();
      record.covered = estimate && std::isfinite(estimate->track_start_s) &&
                       estimate->track_start_s >= segment.t_start_s - half_frame;
      if (record.covered && !reacquired[record.segment]) {
        reacquired[record.segment] = m.t_s - segment.t_start_s;
      }

      // Scorable: observed long enough, the target inside the segment, a
      // sample of the segment within half a frame of it.
      const double t_target = m.t_s + options.horizon_s;
      std::size_t reference = track.size();
      if (m.t_s - segment.t_start_s >= options.observe_s - kTimeEpsilon &&
          t_target <= segment.t_end_s + kTimeEpsilon) {
        const auto after =
            std::lower_bound(samples.begin(), samples.end(), t_target,
                             [&](std::size_t j, double t) { return track.samples[j].t_s < t; });
        double best = std::numeric_limits<double>::infinity();
        if (after != samples.begin()) {  // the earlier one wins a tie
          reference = *(after - 1);
          best = std::abs(track.samples[reference].t_s - t_target);
        }
        if (after != samples.end() && std::abs(track.samples[*after].t_s - t_target) < best) {
          reference = *after;
          best = std::abs(track.samples[reference].t_s - t_target);
        }
        if (!(best <= half_frame + kTimeEpsilon)) reference = track.size();
      }
      record.scorable = reference < track.size();

      if (record.scorable) {
        ++result.scorable;
        const Measurement ref = track.measurement(reference, options.default_sigma_m);
        record.t_reference_s = ref.t_s;
        if (record.covered) {
          ++result.covered;
          prediction::PredictorOptions predictor_options = options.predictor;
          const double horizon = std::max(ref.t_s - estimate->t_s, 1e-6);
          predictor_options.stop = prediction::StopRule::horizon(horizon);
          predictor_options.max_horizon_s =
              std::max(predictor_options.max_horizon_s, horizon + 1.0);
          const prediction::Predictor predictor(model, predictor_options);
          prediction::BallState state = estimate->to_ball_state();
          prediction::PredictStatus status = predictor.predict(state, path);
          if (status == prediction::PredictStatus::kBadCovariance) {
            state.covariance.resize(0, 0);  // the mean still counts
            status = predictor.predict(state, path);
          }
          if (status == prediction::PredictStatus::kOk) {
            const double error = (path.at(ref.t_s).p_world - ref.p_world).norm();
            if (std::isfinite(error)) {
              record.error_m = error;
              record.nees = normalised_prediction_error(path, ref.t_s, ref.p_world, ref.R);
              ++result.scored;
              result.errors_m.push_back(record.error_m);
              result.nees.push_back(record.nees);
            }
          }
        }
      }
    }
    if (options.keep_records) result.records.push_back(record);
  }

  result.reacquire_per_segment_s.reserve(truth.size());
  for (std::size_t s = 0; s < truth.size(); ++s) {
    if (!reacquired[s]) ++result.segments_not_reacquired;
    result.reacquire_per_segment_s.push_back(reacquired[s] ? *reacquired[s]
                                                           : truth[s].duration_s());
  }
  result.update_seconds = std::chrono::duration<double>(update_time).count();
  finish(result);
  return result;
}

OnlineEvaluationResult evaluate_online(const std::string& name, const EstimatorConfig& config,
                                       const Track& track, std::span<const FlightSegment> truth,
                                       const OnlineEvaluationOptions& options) {
  const std::unique_ptr<Estimator> estimator = make_estimator(name, config);
  OnlineEvaluationResult result =
      evaluate_online(*estimator, config.common.model, track, truth, options);
  result.estimator = name;
  return result;
}

std::vector<std::vector<double>> common_scored_errors(
    std::span<const OnlineEvaluationResult> results) {
  std::vector<std::vector<double>> errors(results.size());
  if (results.empty()) return errors;
  const std::size_t n = results.front().records.size();
  for (const OnlineEvaluationResult& r : results) {
    if (r.records.size() != n || r.records.size() != r.updates) {
      throw Error(
          "evaluate --online: common_scored_errors needs the records of every result "
          "on the same track (keep_records)");
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    const bool all = std::all_of(
        results.begin(), results.end(),
        [i](const OnlineEvaluationResult& r) { return std::isfinite(r.records[i].error_m); });
    if (!all) continue;
    for (std::size_t e = 0; e < results.size(); ++e)
      errors[e].push_back(results[e].records[i].error_m);
  }
  return errors;
}

OnlineEvaluationResult combine_online_results(std::span<const OnlineEvaluationResult> parts) {
  OnlineEvaluationResult total;
  for (const OnlineEvaluationResult& part : parts) {
    if (total.estimator.empty()) total.estimator = part.estimator;
    total.updates += part.updates;
    total.scorable += part.scorable;
    total.covered += part.covered;
    total.scored += part.scored;
    total.segments += part.segments;
    total.segments_not_reacquired += part.segments_not_reacquired;
    total.numerical_failures += part.numerical_failures;
    total.resets += part.resets;
    total.outliers += part.outliers;
    total.update_seconds += part.update_seconds;
    total.errors_m.insert(total.errors_m.end(), part.errors_m.begin(), part.errors_m.end());
    total.nees.insert(total.nees.end(), part.nees.begin(), part.nees.end());
    total.reacquire_per_segment_s.insert(total.reacquire_per_segment_s.end(),
                                         part.reacquire_per_segment_s.begin(),
                                         part.reacquire_per_segment_s.end());
  }
  finish(total);
  return total;
}

}  // namespace intercept::estimation
