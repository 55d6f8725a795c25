// The `evaluate` protocol on synthetic tracks: which sample is the reference,
// when a segment is skipped, and what an estimator that knows the truth scores.

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "intercept/estimation/estimator_registry.hpp"
#include "intercept/estimation/evaluation.hpp"
#include "intercept/prediction/error.hpp"
#include "intercept/testing/statistics.hpp"

namespace intercept::estimation {
namespace {

prediction::FlightModel::Options truth_model() {
  prediction::FlightModel::Options options;
  options.drag = prediction::DragModel::direct_k(0.15);
  return options;
}

prediction::PredictedPath truth_path(const Eigen::Vector3d& p0, const Eigen::Vector3d& v0) {
  prediction::PredictorOptions options;
  options.dt_s = 1e-4;
  options.stop = prediction::StopRule::horizon(1.0);
  const prediction::Predictor predictor(prediction::FlightModel(truth_model()), options);
  prediction::BallState state;
  state.p_world = p0;
  state.v_world = v0;
  return predictor.predict(state);
}

// Samples the truth at t0 + i / rate_hz (time relative to the path's start).
Track sample(const prediction::PredictedPath& path, double t0, double rate_hz, int count,
             double sigma_m, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma_m);
  Track track;
  track.source = "synthetic";
  for (int i = 0; i < count; ++i) {
    const double t = t0 + i / rate_hz;
    Eigen::Vector3d p = path.at(t).p_world;
    if (sigma_m > 0.0) p += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    track.samples.push_back({t, p, std::nullopt});
  }
  return track;
}

// An estimator that knows the true flight: its estimate is the truth at the
// last measurement's time, with the true k.
class OracleEstimator : public Estimator {
 public:
  explicit OracleEstimator(const prediction::PredictedPath& truth) : truth_(truth) {}
  UpdateResult update(const Measurement& m) override {
    last_t_ = m.t_s;
    ++updates_;
    return {};
  }
  std::optional<Estimate> estimate() const override {
    if (updates_ < 2) return std::nullopt;
    const prediction::PathPoint point = truth_.at(last_t_);
    Estimate e;
    e.t_s = last_t_;
    e.p_world = point.p_world;
    e.v_world = point.v_world;
    e.drag_k = 0.15;
    return e;
  }
  void reset() override { updates_ = 0; }
  std::string name() const override { return "oracle"; }

 private:
  const prediction::PredictedPath& truth_;
  double last_t_ = 0.0;
  int updates_ = 0;
};

// Never has an estimate.
class SilentEstimator : public Estimator {
 public:
  UpdateResult update(const Measurement&) override { return {}; }
  std::optional<Estimate> estimate() const override { return std::nullopt; }
  void reset() override {}
  std::string name() const override { return "silent"; }
};

FlightSegment whole(const Track& track) {
  FlightSegment s;
  s.begin = 0;
  s.end = track.size();
  s.t_start_s = track.samples.front().t_s;
  s.t_end_s = track.samples.back().t_s;
  return s;
}

class EvaluationProtocol : public ::testing::Test {
 protected:
  // 200 Hz from t = 0.001 s: t0 = 0.001, target 0.001 + 0.1 + 0.15 = 0.251 = sample 50.
  EvaluationProtocol()
      : path_(truth_path({0.0, 3.0, 1.2}, {0.8, -5.0, 2.5})),
        track_(sample(path_, 0.001, 200.0, 80, 0.0, 1)) {}
  prediction::PredictedPath path_;
  Track track_;
  EvaluationOptions options_;
};

TEST_F(EvaluationProtocol, ObservesUpToObserveAndTargetsTheNearestSample) {
  const FlightSegment segment = whole(track_);
  const std::vector<EvaluationCase> cases =
      make_evaluation_cases(track_, std::span(&segment, 1), options_);
  ASSERT_EQ(cases.size(), 1u);
  EXPECT_DOUBLE_EQ(cases[0].t_start_s, 0.001);
  EXPECT_NEAR(cases[0].t_target_s, 0.251, 1e-12);
  EXPECT_EQ(cases[0].observed.size(), 21u);  // t - t0 = 0, 0.005, .., 0.100
  EXPECT_NEAR(cases[0].observed.back().t_s, 0.101, 1e-12);
  EXPECT_NEAR(cases[0].t_reference_s, track_.samples[50].t_s, 1e-12);
  EXPECT_EQ(cases[0].p_reference_world, track_.samples[50].p_world);
}

TEST_F(EvaluationProtocol, TheErrorIsAgainstTheNearestSampleOnly) {
  // GIVEN the oracle on a noise-free track: its prediction is exact
  OracleEstimator oracle(path_);
  const FlightSegment segment = whole(track_);
  const auto error_with_offset_at = [&](std::size_t index) {
    Track track = track_;
    track.samples[index].p_world.z() += 0.03;
    const std::vector<EvaluationCase> cases =
        make_evaluation_cases(track, std::span(&segment, 1), options_);
    return evaluate_estimator(oracle, truth_model(), cases, options_).median_error_m;
  };
  // WHEN one sample is 3 cm off
  // THEN the error is 3 cm exactly when it is the nearest sample to the target
  EXPECT_NEAR(error_with_offset_at(50), 0.03, 1e-5);
  // AND zero when it is a neighbour
  EXPECT_LT(error_with_offset_at(49), 1e-5);
  EXPECT_LT(error_with_offset_at(51), 1e-5);
}

TEST_F(EvaluationProtocol, TheReferenceMayBeOffTargetByUpToHalfAFrame) {
  // GIVEN the sample near the target moved 2 ms later (half a frame is 2.5 ms)
  Track track = track_;
  track.samples[50].t_s += 0.002;
  track.samples[50].p_world = path_.at(track.samples[50].t_s).p_world;
  const FlightSegment segment = whole(track);
  const std::vector<EvaluationCase> cases =
      make_evaluation_cases(track, std::span(&segment, 1), options_);
  ASSERT_EQ(cases.size(), 1u);
  EXPECT_NEAR(cases[0].t_reference_s, 0.253, 1e-12);
  // THEN the prediction is compared at the sample's own time: the oracle's error stays ~0
  // (compared at the target time it would be |v| 2 ms, about 1 cm)
  OracleEstimator oracle(path_);
  EXPECT_LT(evaluate_estimator(oracle, truth_model(), cases, options_).median_error_m, 1e-5);
}

TEST_F(EvaluationProtocol, ASegmentWithoutASampleWithinHalfAFrameIsSkipped) {
  // GIVEN the sample at the target removed: the neighbours are a whole frame away
  Track track = track_;
  track.samples.erase(track.samples.begin() + 50);
  FlightSegment segment = whole(track);
  CaseSkips skips;
  // THEN the segment is skipped and counted
  EXPECT_TRUE(make_evaluation_cases(track, std::span(&segment, 1), options_, &skips).empty());
  EXPECT_EQ(skips.no_sample_near_target, 1u);
  // AND so is a segment that ends before the target
  Track short_track = track_;
  short_track.samples.resize(45);
  segment = whole(short_track);
  EXPECT_TRUE(make_evaluation_cases(short_track, std::span(&segment, 1), options_, &skips).empty());
  EXPECT_EQ(skips.no_sample_near_target, 2u);
  // AND an outlier of the segment is never the reference (its neighbours are a frame away)
  segment = whole(track_);
  segment.outliers = {50};
  EXPECT_TRUE(make_evaluation_cases(track_, std::span(&segment, 1), options_, &skips).empty());
}

TEST(Evaluation, AnEstimatorThatKnowsTheTruthScoresTheMeasurementNoise) {
  // GIVEN 40 noisy (2 mm) synthetic flights and the oracle
  std::vector<EvaluationCase> cases;
  std::vector<prediction::PredictedPath> paths;
  paths.reserve(40);
  EvaluationOptions options;
  for (unsigned seed = 0; seed < 40; ++seed) {
    paths.push_back(truth_path({0.1 * seed, 3.0, 1.2}, {0.5, -4.0 - 0.05 * seed, 2.0}));
  }
  std::vector<double> errors;
  for (unsigned seed = 0; seed < 40; ++seed) {
    const Track track = sample(paths[seed], 0.0, 180.0, 60, 0.002, seed);
    const FlightSegment segment = whole(track);
    const std::vector<EvaluationCase> c =
        make_evaluation_cases(track, std::span(&segment, 1), options);
    ASSERT_EQ(c.size(), 1u);
    OracleEstimator oracle(paths[seed]);
    const EvaluationResult r = evaluate_estimator(oracle, truth_model(), c, options);
    ASSERT_EQ(r.segments, 1u);
    errors.push_back(r.median_error_m);
    EXPECT_EQ(r.updates, c[0].observed.size());
  }
  // THEN the median error is the median norm of 3-D 2 mm noise (1.54 sigma = 3.1 mm)
  EXPECT_NEAR(testing::median(errors), 0.0031, 0.0012);
}

TEST(Evaluation, ARealEstimatorWithTheTrueModelPredictsWithinCentimetres) {
  const std::vector<std::string> names = estimator_names();
  if (std::find(names.begin(), names.end(), "ekf-drag") == names.end()) {
    GTEST_SKIP() << "ekf-drag is not registered yet";
  }
  // GIVEN 20 noisy synthetic flights and ekf-drag assuming the true drag
  EstimatorConfig config;
  config.common.model = truth_model();
  EvaluationOptions options;
  std::vector<EvaluationCase> cases;
  for (unsigned seed = 0; seed < 20; ++seed) {
    const prediction::PredictedPath path =
        truth_path({0.0, 3.0, 1.2}, {0.6, -4.5, 2.0 + 0.05 * seed});
    const Track track = sample(path, 0.0, 180.0, 60, 0.002, seed);
    const FlightSegment segment = whole(track);
    for (auto& c : make_evaluation_cases(track, std::span(&segment, 1), options)) {
      cases.push_back(std::move(c));
    }
  }
  // WHEN evaluated with observe 0.1 s, horizon 0.15 s
  const EvaluationResult r = evaluate_estimator("ekf-drag", config, cases, options);
  // THEN every case is used and the median error is a few centimetres at most
  EXPECT_EQ(r.segments, cases.size());
  EXPECT_EQ(r.failed, 0u);
  EXPECT_LT(r.median_error_m, 0.03);
  EXPECT_GE(r.p90_error_m, r.median_error_m);
  EXPECT_GT(r.mean_update_us, 0.0);
}

TEST(Evaluation, AnEstimatorWithoutAnEstimateCountsAsFailed) {
  const prediction::PredictedPath path = truth_path({0.0, 3.0, 1.2}, {0.6, -4.5, 2.0});
  const Track track = sample(path, 0.0, 180.0, 60, 0.002, 3);
  const FlightSegment segment = whole(track);
  EvaluationOptions options;
  const std::vector<EvaluationCase> cases =
      make_evaluation_cases(track, std::span(&segment, 1), options);
  SilentEstimator silent;
  const EvaluationResult r = evaluate_estimator(silent, truth_model(), cases, options);
  EXPECT_EQ(r.segments, 0u);
  EXPECT_EQ(r.failed, 1u);
  EXPECT_TRUE(std::isnan(r.median_error_m));
  EXPECT_TRUE(std::isnan(r.p90_error_m));
}

TEST(Evaluation, PercentilesInterpolateLinearly) {
  EXPECT_DOUBLE_EQ(median_of({3.0, 1.0, 2.0, 4.0}), 2.5);
  EXPECT_DOUBLE_EQ(percentile_of({5.0, 1.0, 2.0, 3.0, 4.0}, 0.9), 4.6);
  EXPECT_DOUBLE_EQ(percentile_of({7.0, std::nan("")}, 0.9), 7.0);
  EXPECT_TRUE(std::isnan(median_of({})));
}

TEST(Evaluation, OptionsAreValidated) {
  EvaluationOptions options;
  options.observe_s = 0.0;
  EXPECT_THROW(options.validate(), Error);
  options = {};
  options.horizon_s = -1.0;
  EXPECT_THROW(options.validate(), Error);
  options = {};
  options.default_sigma_m = std::nan("");
  EXPECT_THROW(options.validate(), Error);
  EXPECT_NO_THROW(EvaluationOptions{}.validate());
}

}  // namespace
}  // namespace intercept::estimation
