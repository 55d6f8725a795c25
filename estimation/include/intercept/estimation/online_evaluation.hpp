#pragma once
// Online evaluation of an estimator on a whole recorded track: the
// `evaluate --online` protocol of ARCHITECTURE.md.
//
// The estimator (reset once, before the track) gets every sample of the track
// in time order, one update() per sample, as a camera stream would deliver
// them: outliers of the segmentation, samples between segments, the thrower's
// hand and the bounces included. It is never told where a flight starts. The
// offline segmentation (segmentation.hpp, or segments built by hand) is only
// the scorer's truth.
//
// Rules, for the update at sample i, time t (half_frame = half the track's
// median sample period):
//   - The sample's segment: the segment whose samples contain i. A sample that
//     is an outlier of its segment, or outside every segment, has none: it is
//     fed to the estimator but never scorable and never counted for coverage
//     or reacquisition.
//   - Scorable: t - t_start >= observe_s, t + horizon_s <= t_end (the
//     segment's first and last sample times; "t + H lies in the same
//     segment"), and the segment has a sample (not an outlier) within
//     half_frame of t + horizon_s; the nearest such sample (the earlier on a
//     tie) is the reference.
//   - Covered: after the update the estimator has an Estimate whose
//     track_start_s >= t_start - half_frame (it describes this flight, not the
//     previous one). No estimate, or a NaN track_start_s, is not covered.
//   - Scored: a covered scorable update. Its Estimate is predicted (with its
//     covariance when it has one) with prediction::Predictor under the assumed
//     model from the estimate's own time to the reference sample's time, and
//     error_m = |p_predicted(t_ref) - p_ref|; nees is
//     normalised_prediction_error() (evaluation.hpp), NaN without a covariance.
//   - Reacquisition of a segment: t - t_start of its first covered update
//     (whatever observe_s is). A segment with no covered update counts as its
//     whole duration (t_end - t_start) and is also counted in
//     OnlineEvaluationResult::segments_not_reacquired.
// Per result: coverage = covered scorable / scorable (NaN when nothing is
// scorable); median and 90th percentile (percentile_of) of error_m, and the
// median nees, over the scored updates; reacquire_s = the median over segments
// of the reacquisition times; counts of kNumericalFailure and kReset statuses
// over the whole stream; mean wall-clock time of one update() call [us]
// (estimate() and the prediction not included).
//
// Cost: one estimate() per update (for coverage) and one prediction per scored
// update only; the path buffer is reused across updates.
// Frame and units: ENU world frame, z up; SI units. Measurement noise as in
// evaluation.hpp (the track's sx, sy, sz, else default_sigma_m).

#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include "intercept/estimation/estimator.hpp"
#include "intercept/estimation/estimator_config.hpp"
#include "intercept/estimation/measurement.hpp"
#include "intercept/estimation/segmentation.hpp"
#include "intercept/estimation/track.hpp"
#include "intercept/prediction/predictor.hpp"

namespace intercept::estimation {

struct OnlineEvaluationOptions {
  /// Least time from the segment's start before an update is scorable [s].
  double observe_s = 0.05;
  double horizon_s = 0.15;
  /// Per-axis sigma of samples without sx, sy, sz [m].
  double default_sigma_m = 0.002;
  /// Keep one OnlineUpdateRecord per update (OnlineEvaluationResult::records).
  bool keep_records = true;
  /// Integrator and step of the prediction (its stop rule is set per update).
  prediction::PredictorOptions predictor;
  /// Throws intercept::Error naming the first invalid field (observe_s may be 0).
  void validate() const;
};

/// What happened at one update (one sample of the track).
struct OnlineUpdateRecord {
  double t_s = 0.0;
  UpdateStatus status = UpdateStatus::kAccepted;
  static constexpr std::size_t kNoSegment = static_cast<std::size_t>(-1);
  /// Index into the segments, or kNoSegment (outlier, or outside every segment).
  std::size_t segment = kNoSegment;
  bool scorable = false;
  bool covered = false;
  double t_reference_s = 0.0;  ///< the reference sample's time (when scorable)
  double error_m = 0.0;        ///< NaN unless scored (and the prediction succeeded)
  double nees = 0.0;           ///< NaN unless scored with a covariance
};

struct OnlineEvaluationResult {
  std::string estimator;
  std::size_t updates = 0;      ///< update() calls (the track's samples)
  std::size_t scorable = 0;     ///< scorable updates
  std::size_t covered = 0;      ///< covered scorable updates
  std::size_t scored = 0;       ///< of them, with a finite error (the prediction succeeded)
  double coverage = 0.0;        ///< covered / scorable; NaN when nothing is scorable
  double median_error_m = 0.0;  ///< over the scored updates; NaN when none
  double p90_error_m = 0.0;     ///< over the scored updates; NaN when none
  double median_nees = 0.0;     ///< NaN when no scored update had a covariance
  double reacquire_s = 0.0;     ///< median over segments; NaN without segments
  std::size_t segments = 0;
  std::size_t segments_not_reacquired = 0;  ///< segments without a covered update
  std::size_t numerical_failures = 0;       ///< kNumericalFailure statuses
  std::size_t resets = 0;                   ///< kReset statuses
  std::size_t outliers = 0;                 ///< kOutlier statuses
  double mean_update_us = 0.0;              ///< NaN when update() was never called
  double update_seconds = 0.0;              ///< total time in update() [s]
  std::vector<double> errors_m;             ///< per scored update, in order
  std::vector<double> nees;                 ///< per scored update, in order (NaN: no covariance)
  std::vector<double> reacquire_per_segment_s;  ///< per segment, in order
  std::vector<OnlineUpdateRecord> records;      ///< per update, when keep_records
};

/// Streams `track` through `estimator` (reset first) and scores it against
/// `truth` (segments of this track in time order, e.g. segment_free_flights),
/// predicting with `assumed_model`. Throws intercept::Error for invalid
/// options, an invalid track, or a segment outside the track.
OnlineEvaluationResult evaluate_online(Estimator& estimator,
                                       const prediction::FlightModel::Options& assumed_model,
                                       const Track& track, std::span<const FlightSegment> truth,
                                       const OnlineEvaluationOptions& options);
/// Builds make_estimator(name, config) and predicts with config.common.model.
OnlineEvaluationResult evaluate_online(const std::string& name, const EstimatorConfig& config,
                                       const Track& track, std::span<const FlightSegment> truth,
                                       const OnlineEvaluationOptions& options);

/// The comparison "on the same updates": `results` are several estimators'
/// results on the same track and truth (with records). Returns, per result,
/// the errors [m] at the updates that every result scored (finite error), in
/// update order, so medians compare estimators on identical updates. Throws
/// intercept::Error when a result has no records or the record counts differ.
std::vector<std::vector<double>> common_scored_errors(
    std::span<const OnlineEvaluationResult> results);

/// Pools results of the same estimator over several tracks: sums the counts
/// and update time, concatenates the per-update and per-segment values (not
/// the records) and recomputes the medians, coverage and mean update time.
OnlineEvaluationResult combine_online_results(std::span<const OnlineEvaluationResult> parts);

}  // namespace intercept::estimation
