#pragma once
// Offline evaluation of estimators on recorded tracks: the `evaluate`
// protocol of ARCHITECTURE.md.
//
// Per free-flight segment (segmentation.hpp) with start time t0 = the time of
// its first sample:
//   1. the estimator (reset first) is fed the segment's samples with
//      t - t0 <= observe_s, in order; each update() call is timed (wall clock);
//   2. its Estimate (Estimate::to_ball_state(): p, v, and k / spin when
//      estimated) is predicted with prediction::Predictor under the model the
//      estimator assumes (EstimatorConfig::common.model) to the target time
//      t* = t0 + observe_s + horizon_s;
//   3. the reference is the segment's measured sample nearest t*; the segment
//      is skipped (for every estimator alike) when none lies within half a
//      frame period (Track::median_period_s() / 2) of t*, or when fewer than
//      min_observed_samples samples were observed. The error is the distance
//      between the predicted and the measured position, with the prediction
//      read at the reference sample's own time stamp (the predicted path at
//      t_ref, |t_ref - t*| <= half a period), so the frame timing offset does
//      not add |v| |t_ref - t*| to the error.
//   4. when the Estimate has a covariance, it is predicted too and the
//      normalised error of the prediction (normalised_prediction_error below)
//      is recorded; EvaluationResult::median_nees is its median (NaN when the
//      estimator reports no covariance, e.g. paper-queue).
// Per estimator: the segments used, the median and the 90th percentile
// (linear interpolation between order statistics) of the errors [m], and the
// mean wall-clock time of one update() call [us]. A segment where the
// estimator gives no estimate or the prediction fails counts as `failed`.
//
// Measurement noise R of the samples: diag(sx^2, sy^2, sz^2) when the track
// has sigma columns, else default_sigma_m^2 I (2 mm by default).
// Frame and units: ENU world frame, z up; SI units.

#include <Eigen/Core>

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

struct EvaluationOptions {
  double observe_s = 0.1;
  double horizon_s = 0.15;
  /// Per-axis sigma of samples without sx, sy, sz [m].
  double default_sigma_m = 0.002;
  /// Segments with fewer observed samples are skipped.
  int min_observed_samples = 3;
  /// Integrator and step of the prediction (its stop rule is set per segment).
  prediction::PredictorOptions predictor;
  /// Throws intercept::Error naming the first invalid field.
  void validate() const;
};

/// One segment prepared for the protocol.
struct EvaluationCase {
  std::string source;  ///< the track's source
  std::size_t segment_index = 0;
  double t_start_s = 0.0;             ///< t0, the segment's first sample
  double t_target_s = 0.0;            ///< t0 + observe + horizon
  std::vector<Measurement> observed;  ///< the samples with t - t0 <= observe
  double t_reference_s = 0.0;         ///< the measured sample nearest t_target
  Eigen::Vector3d p_reference_world = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R_reference = Eigen::Matrix3d::Identity() * 4e-6;  ///< its noise [m^2]
};

/// Why segments were not turned into cases.
struct CaseSkips {
  std::size_t no_sample_near_target = 0;  ///< segment too short, or a hole at t_target
  std::size_t too_few_observed = 0;
};

/// The cases of `track` for the given segments (from segment_free_flights or
/// built by hand). Throws intercept::Error for invalid options or a segment
/// outside the track.
std::vector<EvaluationCase> make_evaluation_cases(const Track& track,
                                                  std::span<const FlightSegment> segments,
                                                  const EvaluationOptions& options,
                                                  CaseSkips* skips = nullptr);
/// Segments `track` with `segmentation` first.
std::vector<EvaluationCase> make_evaluation_cases(const Track& track,
                                                  const EvaluationOptions& options,
                                                  const SegmentationOptions& segmentation = {},
                                                  CaseSkips* skips = nullptr);

struct EvaluationResult {
  std::string estimator;
  std::size_t segments = 0;     ///< cases with an error
  std::size_t failed = 0;       ///< cases without an estimate or with a failed prediction
  double median_error_m = 0.0;  ///< NaN when no segment was used
  double p90_error_m = 0.0;     ///< NaN when no segment was used
  double mean_update_us = 0.0;  ///< NaN when update() was never called
  /// Median normalised error over the cases with a covariance; NaN when none had one.
  double median_nees = 0.0;
  std::size_t updates = 0;       ///< update() calls timed
  std::vector<double> errors_m;  ///< per case in order; NaN where failed
  std::vector<double> nees;      ///< per case in order; NaN without a covariance
};

/// Runs the protocol with `estimator` (reset before every case), predicting
/// with `assumed_model`. Throws intercept::Error for invalid options.
EvaluationResult evaluate_estimator(Estimator& estimator,
                                    const prediction::FlightModel::Options& assumed_model,
                                    std::span<const EvaluationCase> cases,
                                    const EvaluationOptions& options);
/// Builds make_estimator(name, config) and predicts with config.common.model.
EvaluationResult evaluate_estimator(const std::string& name, const EstimatorConfig& config,
                                    std::span<const EvaluationCase> cases,
                                    const EvaluationOptions& options);

/// The consistency metric of a predicted position against a measured sample
/// (both protocols use it):
///     e = d^T (P_pos + R_ref)^-1 d / 3,   d = p_predicted(t_ref) - p_ref,
/// with P_pos the 3x3 position block of the path's propagated covariance at
/// t_ref (linearly interpolated between the path points around t_ref; the
/// predictor's covariance has no process noise, so model error shows up as
/// e >> 1) and R_ref the reference sample's measurement covariance. Solved
/// with an LLT factorisation, no inverse. For a Gaussian prediction error
/// with exactly that covariance, E[e] = 1 (a chi-square with 3 dof over 3;
/// its median is 0.79). Returns NaN when the path has no covariance, when
/// t_ref is outside the path, or when P_pos + R_ref is not positive definite.
/// Never throws, does not allocate.
double normalised_prediction_error(const prediction::PredictedPath& path, double t_reference_s,
                                   const Eigen::Vector3d& p_reference_world,
                                   const Eigen::Matrix3d& R_reference);

/// Median and linearly interpolated percentile (q in [0, 1]) of finite values; NaN if none.
double median_of(std::vector<double> values);
double percentile_of(std::vector<double> values, double q);

}  // namespace intercept::estimation
