// The `evaluate` protocol on synthetic tracks: which sample is the reference,
// when a segment is skipped, and what an estimator that knows the truth scores.

#include <gtest/gtest.h>

#include <Eigen/Cholesky>

#include <cmath>
#include <iostream>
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

// The truth plus Gaussian noise of covariance P (p, v), reported with scale * P.
class GaussianOracle : public Estimator {
 public:
  GaussianOracle(const prediction::PredictedPath& truth, const Eigen::Matrix<double, 6, 6>& P,
                 double scale, unsigned seed)
      : truth_(&truth), P_(P), scale_(scale), L_(P.llt().matrixL()), rng_(seed) {}
  void set_truth(const prediction::PredictedPath& truth) { truth_ = &truth; }
  UpdateResult update(const Measurement& m) override {
    last_t_ = m.t_s;
    return {};
  }
  std::optional<Estimate> estimate() const override {
    Eigen::Matrix<double, 6, 1> noise;
    for (int j = 0; j < 6; ++j) noise(j) = normal_(rng_);
    noise = L_ * noise;
    const prediction::PathPoint point = truth_->at(last_t_);
    Estimate e;
    e.t_s = last_t_;
    e.p_world = point.p_world + noise.head<3>();
    e.v_world = point.v_world + noise.tail<3>();
    e.covariance = scale_ * P_;
    return e;
  }
  void reset() override {}
  std::string name() const override { return "gaussian"; }

 private:
  const prediction::PredictedPath* truth_;
  Eigen::Matrix<double, 6, 6> P_;
  double scale_;
  Eigen::Matrix<double, 6, 6> L_;
  mutable std::mt19937 rng_;
  mutable std::normal_distribution<double> normal_{0.0, 1.0};
  double last_t_ = 0.0;
};

TEST(Evaluation, TheNormalisedErrorOfACorrectGaussianEstimateAveragesOne) {
  // GIVEN 300 flights with 2 mm noise (sigma columns) and estimates that are the truth
  // plus Gaussian noise of covariance P (3 mm, 50 mm/s), reported with P
  Eigen::Matrix<double, 6, 6> P = Eigen::Matrix<double, 6, 6>::Zero();
  P.diagonal() << 9e-6, 9e-6, 9e-6, 2.5e-3, 2.5e-3, 2.5e-3;
  P(1, 4) = P(4, 1) = 0.4 * std::sqrt(9e-6 * 2.5e-3);
  EvaluationOptions options;
  const prediction::PredictedPath path = truth_path({0.0, 3.0, 1.2}, {0.6, -4.5, 2.0});
  GaussianOracle oracle(path, P, 1.0, 5);
  GaussianOracle overconfident(path, P, 0.1, 5);
  std::vector<double> three_e;
  std::vector<double> bad;
  for (unsigned seed = 0; seed < 300; ++seed) {
    Track track = sample(path, 0.0, 180.0, 60, 0.002, seed);
    for (TrackSample& s : track.samples) s.sigma_m = Eigen::Vector3d::Constant(0.002);
    const FlightSegment segment = whole(track);
    const std::vector<EvaluationCase> c =
        make_evaluation_cases(track, std::span(&segment, 1), options);
    ASSERT_EQ(c.size(), 1u);
    EXPECT_EQ(c[0].R_reference, Eigen::Matrix3d::Identity() * 4e-6);
    const EvaluationResult r = evaluate_estimator(oracle, truth_model(), c, options);
    ASSERT_EQ(r.nees.size(), 1u);
    three_e.push_back(3.0 * r.nees[0]);
    bad.push_back(evaluate_estimator(overconfident, truth_model(), c, options).median_nees);
  }
  // THEN 3 e averages in the 99% band of the mean of 300 chi-square (3 dof) draws
  const testing::ChiSquareBand band = testing::average_chi_square_band(3, 300, 0.01);
  EXPECT_GE(testing::mean(three_e), band.lower);
  EXPECT_LE(testing::mean(three_e), band.upper);
  // AND a 10x overconfident covariance shows as e >> 1
  EXPECT_GT(testing::median(bad), 3.0);
  std::cout << "[ measured ] segment protocol: mean 3e " << testing::mean(three_e) << " (band "
            << band.lower << ".." << band.upper << "), overconfident median e "
            << testing::median(bad) << "\n";
}

TEST(Evaluation, AnEstimatorWithoutCovarianceHasNoNormalisedError) {
  const prediction::PredictedPath path = truth_path({0.0, 3.0, 1.2}, {0.6, -4.5, 2.0});
  const Track track = sample(path, 0.0, 180.0, 60, 0.002, 3);
  const FlightSegment segment = whole(track);
  EvaluationOptions options;
  const std::vector<EvaluationCase> cases =
      make_evaluation_cases(track, std::span(&segment, 1), options);
  OracleEstimator oracle(path);
  const EvaluationResult r = evaluate_estimator(oracle, truth_model(), cases, options);
  EXPECT_EQ(r.segments, 1u);
  EXPECT_TRUE(std::isnan(r.median_nees));
}

TEST(Evaluation, NormalisedErrorInterpolatesThePathCovariance) {
  // GIVEN a path standing still at the origin with position covariance I at t = 0
  // and 3 I at t = 1 (so 2 I at t = 0.5)
  prediction::PredictedPath path;
  path.points = {{0.0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()},
                 {1.0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()}};
  Eigen::Matrix<double, 6, 6> c0 = Eigen::Matrix<double, 6, 6>::Identity();
  path.covariance = {c0, 3.0 * c0};
  const Eigen::Vector3d p_ref(1.0, 2.0, 2.0);  // |d|^2 = 9
  const Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  // THEN e = 9 / (2 + 1) / 3 = 1 at t = 0.5, and 9 / (1 + 1) / 3 at t = 0
  EXPECT_NEAR(normalised_prediction_error(path, 0.5, p_ref, R), 1.0, 1e-12);
  EXPECT_NEAR(normalised_prediction_error(path, 0.0, p_ref, R), 1.5, 1e-12);
  // AND outside the path, or without a covariance, it is NaN
  EXPECT_TRUE(std::isnan(normalised_prediction_error(path, 1.5, p_ref, R)));
  path.covariance.clear();
  EXPECT_TRUE(std::isnan(normalised_prediction_error(path, 0.5, p_ref, R)));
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
