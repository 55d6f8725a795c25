#include "intercept/estimation/evaluation.hpp"

#include <Eigen/Cholesky>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

#include "intercept/estimation/estimator_registry.hpp"
#include "intercept/prediction/error.hpp"

namespace intercept::estimation {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

template <typename V>
void require(bool ok, const char* field, const char* rule, V value) {
  if (!ok) {
    std::ostringstream msg;
    msg << "evaluate: " << field << " must be " << rule << ", got " << value;
    throw Error(msg.str());
  }
}

bool positive(double x) { return std::isfinite(x) && x > 0.0; }

}  // namespace

void EvaluationOptions::validate() const {
  require(positive(observe_s), "observe_s", "finite and > 0", observe_s);
  require(positive(horizon_s), "horizon_s", "finite and > 0", horizon_s);
  require(positive(default_sigma_m), "default_sigma_m", "finite and > 0", default_sigma_m);
  require(min_observed_samples >= 1, "min_observed_samples", ">= 1", min_observed_samples);
  predictor.validate();
}

double normalised_prediction_error(const prediction::PredictedPath& path, double t_reference_s,
                                   const Eigen::Vector3d& p_reference_world,
                                   const Eigen::Matrix3d& R_reference) {
  const std::vector<prediction::PathPoint>& points = path.points;
  if (path.covariance.size() != points.size() || points.empty()) return kNaN;
  if (!(t_reference_s >= points.front().t_s - 1e-9 && t_reference_s <= points.back().t_s + 1e-9)) {
    return kNaN;
  }
  // The path point at or after t_ref, and the fraction from the one before.
  const auto after =
      std::lower_bound(points.begin(), points.end(), t_reference_s,
                       [](const prediction::PathPoint& p, double t) { return p.t_s < t; });
  const std::size_t j =
      after == points.end() ? points.size() - 1 : static_cast<std::size_t>(after - points.begin());
  Eigen::Matrix3d P_pos = path.covariance[j].topLeftCorner<3, 3>();
  if (j > 0 && points[j].t_s > points[j - 1].t_s) {
    const double w =
        std::clamp((points[j].t_s - t_reference_s) / (points[j].t_s - points[j - 1].t_s), 0.0, 1.0);
    P_pos = (1.0 - w) * P_pos + w * path.covariance[j - 1].topLeftCorner<3, 3>();
  }
  const Eigen::Vector3d d = path.at(t_reference_s).p_world - p_reference_world;
  // The covariance of d. Model-error process noise, when the predictor gains
  // it, is added here.
  const Eigen::Matrix3d S = P_pos + R_reference;
  const Eigen::LLT<Eigen::Matrix3d> llt(S);
  if (llt.info() != Eigen::Success) return kNaN;
  const double e = d.dot(llt.solve(d)) / 3.0;
  return std::isfinite(e) ? e : kNaN;
}

double median_of(std::vector<double> values) { return percentile_of(std::move(values), 0.5); }

double percentile_of(std::vector<double> values, double q) {
  values.erase(
      std::remove_if(values.begin(), values.end(), [](double v) { return !std::isfinite(v); }),
      values.end());
  if (values.empty() || !(q >= 0.0 && q <= 1.0)) return kNaN;
  std::sort(values.begin(), values.end());
  const double position = q * static_cast<double>(values.size() - 1);
  const auto lower = static_cast<std::size_t>(std::floor(position));
  const std::size_t upper = std::min(lower + 1, values.size() - 1);
  const double fraction = position - static_cast<double>(lower);
  return values[lower] + fraction * (values[upper] - values[lower]);
}

std::vector<EvaluationCase> make_evaluation_cases(const Track& track,
                                                  std::span<const FlightSegment> segments,
                                                  const EvaluationOptions& options,
                                                  CaseSkips* skips) {
  options.validate();
  const double half_period = 0.5 * track.median_period_s();
  std::vector<EvaluationCase> cases;
  CaseSkips local;
  for (std::size_t s = 0; s < segments.size(); ++s) {
    const FlightSegment& segment = segments[s];
    const std::vector<Measurement> samples =
        segment_measurements(track, segment, options.default_sigma_m);
    if (samples.empty()) {
      ++local.no_sample_near_target;
      continue;
    }
    EvaluationCase c;
    c.source = track.source;
    c.segment_index = s;
    c.t_start_s = samples.front().t_s;
    c.t_target_s = c.t_start_s + options.observe_s + options.horizon_s;
    // Nearest sample to the target (the earlier one on a tie).
    const Measurement* nearest = nullptr;
    for (const Measurement& m : samples) {
      if (!nearest || std::abs(m.t_s - c.t_target_s) < std::abs(nearest->t_s - c.t_target_s)) {
        nearest = &m;
      }
    }
    if (!(std::abs(nearest->t_s - c.t_target_s) <= half_period)) {
      ++local.no_sample_near_target;
      continue;
    }
    constexpr double kTimeEpsilon = 1e-9;
    for (const Measurement& m : samples) {
      if (m.t_s - c.t_start_s <= options.observe_s + kTimeEpsilon) c.observed.push_back(m);
    }
    if (c.observed.size() < static_cast<std::size_t>(options.min_observed_samples)) {
      ++local.too_few_observed;
      continue;
    }
    c.t_reference_s = nearest->t_s;
    c.p_reference_world = nearest->p_world;
    c.R_reference = nearest->R;
    cases.push_back(std::move(c));
  }
  if (skips) {
    skips->no_sample_near_target += local.no_sample_near_target;
    skips->too_few_observed += local.too_few_observed;
  }
  return cases;
}

std::vector<EvaluationCase> make_evaluation_cases(const Track& track,
                                                  const EvaluationOptions& options,
                                                  const SegmentationOptions& segmentation,
                                                  CaseSkips* skips) {
  options.validate();
  const std::vector<FlightSegment> segments = segment_free_flights(track, segmentation);
  return make_evaluation_cases(track, segments, options, skips);
}

EvaluationResult evaluate_estimator(Estimator& estimator,
                                    const prediction::FlightModel::Options& assumed_model,
                                    std::span<const EvaluationCase> cases,
                                    const EvaluationOptions& options) {
  options.validate();
  const prediction::FlightModel model(assumed_model);
  EvaluationResult result;
  result.estimator = estimator.name();
  result.errors_m.reserve(cases.size());
  result.nees.reserve(cases.size());
  std::chrono::steady_clock::duration update_time{0};
  prediction::PredictedPath path;
  for (const EvaluationCase& c : cases) {
    estimator.reset();
    for (const Measurement& m : c.observed) {
      const auto start = std::chrono::steady_clock::now();
      const UpdateResult update = estimator.update(m);
      update_time += std::chrono::steady_clock::now() - start;
      ++result.updates;
      (void)update;  // rejected samples are the estimator's business
    }
    const std::optional<Estimate> estimate = estimator.estimate();
    double error = kNaN;
    double nees = kNaN;
    if (estimate) {
      const double t_end = std::max(c.t_target_s, c.t_reference_s);
      prediction::PredictorOptions predictor_options = options.predictor;
      predictor_options.stop = prediction::StopRule::horizon(std::max(t_end - estimate->t_s, 1e-6));
      predictor_options.max_horizon_s =
          std::max(predictor_options.max_horizon_s, t_end - estimate->t_s + 1.0);
      const prediction::Predictor predictor(model, predictor_options);
      prediction::BallState state = estimate->to_ball_state();
      // The covariance is predicted too when there is one (the consistency
      // metric); a covariance the predictor refuses leaves the mean alone.
      prediction::PredictStatus status = predictor.predict(state, path);
      if (status == prediction::PredictStatus::kBadCovariance) {
        state.covariance.resize(0, 0);
        status = predictor.predict(state, path);
      }
      if (status == prediction::PredictStatus::kOk) {
        const prediction::PathPoint at = path.at(c.t_reference_s);
        error = (at.p_world - c.p_reference_world).norm();
        if (!std::isfinite(error)) error = kNaN;
        nees =
            normalised_prediction_error(path, c.t_reference_s, c.p_reference_world, c.R_reference);
      }
    }
    result.nees.push_back(std::isfinite(error) ? nees : kNaN);
    if (std::isfinite(error)) {
      ++result.segments;
    } else {
      ++result.failed;
    }
    result.errors_m.push_back(error);
  }
  result.median_error_m = median_of(result.errors_m);
  result.p90_error_m = percentile_of(result.errors_m, 0.9);
  result.median_nees = median_of(result.nees);
  result.mean_update_us = result.updates == 0
                              ? kNaN
                              : std::chrono::duration<double, std::micro>(update_time).count() /
                                    static_cast<double>(result.updates);
  return result;
}

EvaluationResult evaluate_estimator(const std::string& name, const EstimatorConfig& config,
                                    std::span<const EvaluationCase> cases,
                                    const EvaluationOptions& options) {
  const std::unique_ptr<Estimator> estimator = make_estimator(name, config);
  EvaluationResult result = evaluate_estimator(*estimator, config.common.model, cases, options);
  result.estimator = name;
  return result;
}

}  // namespace intercept::estimation
