// smoother and smoother-magnus (fixed-lag factor graphs in Ceres) through the public API
// (make_estimator), driven by synthetic tracks from the prediction module.

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iostream>
#include <limits>
#include <optional>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "intercept/estimation/estimator_registry.hpp"
#include "intercept/estimation/flight_prior.hpp"
#include "intercept/prediction/predictor.hpp"
#include "intercept/testing/matchers.hpp"
#include "intercept/testing/statistics.hpp"
#include "intercept/testing/synthetic_track.hpp"

namespace intercept::estimation {
namespace {

using testing::SyntheticTrackOptions;

std::optional<Estimate> run(Estimator& estimator, std::span<const Measurement> measurements) {
  for (const Measurement& m : measurements) estimator.update(m);
  return estimator.estimate();
}

// Equal up to floating-point summation order (Ceres keeps residual blocks in
// pointer-keyed sets, so two smoothers fed the same data may differ in the last bits).
void expect_same_estimate(const Estimate& a, const Estimate& b) {
  EXPECT_EQ(a.t_s, b.t_s);
  EXPECT_VEC_NEAR(a.p_world, b.p_world, 1e-12);
  EXPECT_VEC_NEAR(a.v_world, b.v_world, 1e-12);
  ASSERT_EQ(a.covariance.rows(), b.covariance.rows());
  EXPECT_VEC_NEAR(a.covariance, b.covariance, 1e-15);
  ASSERT_TRUE(a.drag_k && b.drag_k);
  EXPECT_NEAR(*a.drag_k, *b.drag_k, 1e-12);
}

// The truth the smoother assumes: constant-k drag (it estimates k with a
// Gaussian prior), white acceleration noise of its PSD, no spin.
SyntheticTrackOptions own_model_track(const EstimatorConfig& config, double k, std::uint32_t seed,
                                      double duration_s = 0.3) {
  SyntheticTrackOptions options;
  options.truth.drag = prediction::DragModel::direct_k(k);
  options.accel_noise_psd = config.smoother.accel_noise_psd;
  options.rate_hz = 100.0;
  options.duration_s = duration_s;
  options.seed = seed;
  return options;
}

// ---------------------------------------------------------------------------
TEST(Smoother, AverageNeesOfTheNewestStateInsideTheChiSquareBand) {
  // GIVEN 200 tracks (0.3 s at 100 Hz, 2 mm noise) whose truth is the
  // smoother's own model: white acceleration noise of its accel_noise_psd
  // (0.5 m^2/s^3) and a constant drag parameter drawn from its k prior. The
  // prior is narrowed to N(0.12, 0.02^2) so that every drawn k is physical
  // (>= 0); 0.3 s hardly observe k, so k must come from the assumed prior.
  EstimatorConfig config;
  config.smoother.k_prior_sigma = 0.02;
  std::mt19937 rng(2024);
  std::normal_distribution<double> k_prior(config.smoother.k_prior_mean,
                                           config.smoother.k_prior_sigma);
  constexpr int kRuns = 200;
  double nees_sum = 0.0;
  int marginalised_runs = 0;
  for (int run_index = 0; run_index < kRuns; ++run_index) {
    const double k = std::max(0.0, k_prior(rng));
    const testing::SyntheticTrack track = testing::make_synthetic_track(
        own_model_track(config, k, 1 + static_cast<std::uint32_t>(run_index)));
    // WHEN the smoother (20-state window: 31 frames slide it 11 times) runs
    const auto smoother = make_estimator("smoother", config);
    std::size_t last_accepted = 0;
    for (std::size_t i = 0; i < track.measurements.size(); ++i) {
      if (accepted(smoother->update(track.measurements[i]).status)) last_accepted = i;
    }
    const std::optional<Estimate> estimate = smoother->estimate();
    ASSERT_TRUE(estimate.has_value());
    ASSERT_DOUBLE_EQ(estimate->t_s, track.truth[last_accepted].t_s);
    if (track.measurements.size() > 20) ++marginalised_runs;
    // (NEES at the estimate's own time, in case the gate rejected the last sample)
    Eigen::VectorXd error(6);
    error << estimate->p_world - track.truth[last_accepted].p_world,
        estimate->v_world - track.truth[last_accepted].v_world;
    nees_sum += testing::nees(error, estimate->covariance.topLeftCorner(6, 6));
  }
  // THEN the average NEES of the newest [p, v] is inside the 95 % band of chi2(6)
  const double average = nees_sum / kRuns;
  const testing::ChiSquareBand band = testing::average_chi_square_band(6, kRuns);
  std::cout << "[ measured ] smoother average NEES over " << kRuns << " runs: " << average
            << " (band " << band.lower << " .. " << band.upper << ")\n";
  EXPECT_EQ(marginalised_runs, kRuns);
  EXPECT_GT(average, band.lower);
  EXPECT_LT(average, band.upper);
}

TEST(Smoother, MarginalisationKeepsWhatDroppingLoses) {
  // GIVEN a 0.5 s track at 100 Hz (51 frames) of a quiet flight (process
  // noise 0.01 m^2/s^3 in truth and smoother), so that old frames still
  // inform the newest velocity and k
  EstimatorConfig config;
  config.smoother.accel_noise_psd = 0.01;
  const std::vector<Measurement> frames =
      testing::make_synthetic_track(own_model_track(config, 0.12, 7, 0.5)).measurements;
  ASSERT_EQ(frames.size(), 51u);
  // WHEN it runs through a full-batch smoother (window >= all frames), a
  // 10-state smoother that marginalises what leaves its window, and one that
  // drops it (equivalently: a 10-state smoother that only saw the last 10 frames)
  EstimatorConfig batch_config = config;
  batch_config.smoother.window_states = 64;
  EstimatorConfig window_config = config;
  window_config.smoother.window_states = 10;
  const auto batch = make_estimator("smoother", batch_config);
  const auto marginalised = make_estimator("smoother", window_config);
  const auto dropped = make_estimator("smoother", window_config);
  const std::optional<Estimate> b = run(*batch, frames);
  const std::optional<Estimate> m = run(*marginalised, frames);
  const std::optional<Estimate> d = run(*dropped, std::span<const Measurement>(frames).last(10));
  ASSERT_TRUE(b && m && d);
  ASSERT_EQ(b->t_s, m->t_s);
  ASSERT_EQ(b->t_s, d->t_s);
  // THEN the marginalised smoother's newest-state covariance equals the batch
  // one within 2 % on every diagonal entry, while dropping inflates it
  for (int i = 0; i < 7; ++i) {
    EXPECT_NEAR(m->covariance(i, i), b->covariance(i, i), 0.02 * b->covariance(i, i)) << i;
  }
  std::cout << "[ measured ] newest sigma_vx: batch " << std::sqrt(b->covariance(3, 3))
            << ", marginalised " << std::sqrt(m->covariance(3, 3)) << ", dropped "
            << std::sqrt(d->covariance(3, 3)) << " m/s; sigma_k: batch "
            << std::sqrt(b->covariance(6, 6)) << ", marginalised " << std::sqrt(m->covariance(6, 6))
            << ", dropped " << std::sqrt(d->covariance(6, 6)) << "\n";
  for (int i = 3; i < 6; ++i) {
    EXPECT_GT(d->covariance(i, i), 1.3 * b->covariance(i, i)) << i;
  }
  EXPECT_GT(d->covariance(6, 6), 4.0 * b->covariance(6, 6));
  // AND the marginalised estimate is the batch one (to a tenth of a sigma)
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(m->p_world[i], b->p_world[i], 0.1 * std::sqrt(b->covariance(i, i)));
    EXPECT_NEAR(m->v_world[i], b->v_world[i], 0.1 * std::sqrt(b->covariance(3 + i, 3 + i)));
  }
  EXPECT_NEAR(*m->drag_k, *b->drag_k, 0.1 * std::sqrt(b->covariance(6, 6)));
}

TEST(Smoother, EstimateLayoutAndPredictorHandOff) {
  // GIVEN the smoother after a 200 Hz track
  SyntheticTrackOptions options;
  options.duration_s = 0.3;
  const testing::SyntheticTrack track = testing::make_synthetic_track(options);
  const auto smoother = make_estimator("smoother");
  EXPECT_EQ(smoother->name(), "smoother");
  // WHEN the first frame arrives THEN it initialises, without an estimate
  EXPECT_EQ(smoother->update(track.measurements[0]).status, UpdateStatus::kInitializing);
  EXPECT_FALSE(smoother->estimate().has_value());
  const std::optional<Estimate> estimate =
      run(*smoother, std::span<const Measurement>(track.measurements).subspan(1));
  // THEN the estimate is the newest state with a 7x7 [p, v, k] SPD covariance
  ASSERT_TRUE(estimate.has_value());
  EXPECT_DOUBLE_EQ(estimate->t_s, track.measurements.back().t_s);
  ASSERT_EQ(estimate->covariance.rows(), 7);
  ASSERT_TRUE(estimate->drag_k.has_value());
  EXPECT_FALSE(estimate->spin_world.has_value());
  EXPECT_VEC_NEAR(estimate->covariance, estimate->covariance.transpose(), 1e-18);
  EXPECT_EQ(Eigen::LLT<Eigen::MatrixXd>(estimate->covariance).info(), Eigen::Success);
  EXPECT_VEC_NEAR(estimate->p_world, track.truth.back().p_world, 0.005);
  EXPECT_VEC_NEAR(estimate->v_world, track.truth.back().v_world, 0.15);
  // AND the predictor takes it as it is
  const prediction::Predictor predictor;
  prediction::PredictedPath path;
  EXPECT_EQ(predictor.predict(estimate->to_ball_state(), path), prediction::PredictStatus::kOk);
}

TEST(Smoother, RejectsBadInputAndLeavesTheStateUnchanged) {
  // GIVEN a smoother past its first marginalisations (25 frames, window 20)
  EstimatorConfig config;
  const testing::SyntheticTrack track =
      testing::make_synthetic_track(own_model_track(config, 0.12, 11));
  const std::span<const Measurement> all(track.measurements);
  const auto reference = make_estimator("smoother", config);
  const auto tested = make_estimator("smoother", config);
  run(*reference, all.first(25));
  run(*tested, all.first(25));
  const std::optional<Estimate> before = tested->estimate();
  ASSERT_TRUE(before.has_value());
  // WHEN it receives a NaN, an infinite R, a duplicate, an out-of-order time and a 10 m outlier
  Measurement nan = all[25];
  nan.t_s = std::numeric_limits<double>::quiet_NaN();
  Measurement inf_r = all[25];
  inf_r.R(0, 2) = std::numeric_limits<double>::infinity();
  Measurement outlier = all[25];
  outlier.p_world.x() -= 10.0;
  EXPECT_EQ(tested->update(nan).status, UpdateStatus::kNotFinite);
  EXPECT_EQ(tested->update(inf_r).status, UpdateStatus::kNotFinite);
  EXPECT_EQ(tested->update(all[24]).status, UpdateStatus::kStale);
  EXPECT_EQ(tested->update(all[3]).status, UpdateStatus::kStale);
  const UpdateResult rejected = tested->update(outlier);
  // THEN each is rejected with its status, the outlier by the chi-square gate
  EXPECT_EQ(rejected.status, UpdateStatus::kOutlier);
  EXPECT_GT(rejected.innovation_nis, rejected.gate);
  // AND the state is untouched: the following estimates equal the reference's
  expect_same_estimate(*tested->estimate(), *before);
  for (std::size_t i = 25; i < all.size(); ++i) {
    const UpdateResult a = tested->update(all[i]);
    const UpdateResult b = reference->update(all[i]);
    EXPECT_EQ(a.status, b.status);
    EXPECT_TRUE(accepted(a.status));
    EXPECT_NEAR(a.innovation_nis, b.innovation_nis, 1e-9 * (1.0 + b.innovation_nis));
    expect_same_estimate(*tested->estimate(), *reference->estimate());
  }
}

TEST(Smoother, GapRestartsTheTrack) {
  // GIVEN a smoother with an estimate
  const testing::SyntheticTrack track = testing::make_synthetic_track(SyntheticTrackOptions{});
  const auto smoother = make_estimator("smoother");
  run(*smoother, std::span<const Measurement>(track.measurements).first(10));
  ASSERT_TRUE(smoother->estimate().has_value());
  // WHEN a measurement comes after a gap longer than gap_reset_s (0.25 s)
  Measurement late = track.measurements[10];
  late.t_s += 0.3;
  // THEN the smoother restarts from it
  EXPECT_EQ(smoother->update(late).status, UpdateStatus::kReset);
  EXPECT_FALSE(smoother->estimate().has_value());
  Measurement next = track.measurements[11];
  next.t_s += 0.3;
  EXPECT_EQ(smoother->update(next).status, UpdateStatus::kAccepted);
  ASSERT_TRUE(smoother->estimate().has_value());
  EXPECT_DOUBLE_EQ(smoother->estimate()->t_s, next.t_s);
}

TEST(Smoother, AbsurdMeasurementsAreOutliersAndKeepThePreviousEstimate) {
  // GIVEN a smoother with a good estimate (the shared recovery off: this is the
  // smoother's own gate)
  EstimatorConfig config;
  config.common.recovery.enabled = false;
  const testing::SyntheticTrack track =
      testing::make_synthetic_track(own_model_track(config, 0.12, 13));
  const std::span<const Measurement> all(track.measurements);
  const auto smoother = make_estimator("smoother", config);
  run(*smoother, all.first(15));
  const std::optional<Estimate> before = smoother->estimate();
  ASSERT_TRUE(before.has_value());
  // WHEN finite but absurd measurements arrive (1e154 m: their whitened squares overflow)
  std::vector<UpdateStatus> statuses;
  for (std::size_t i = 15; i < 22; ++i) {
    Measurement poisoned = all[i];
    poisoned.p_world = Eigen::Vector3d::Constant(-1e154);
    statuses.push_back(smoother->update(poisoned).status);
    // THEN the estimate stays the previous one, finite
    ASSERT_TRUE(smoother->estimate().has_value());
    expect_same_estimate(*smoother->estimate(), *before);
  }
  // AND the gate rejects every one of them (their NIS overflows: never a solve)
  for (const UpdateStatus status : statuses) EXPECT_EQ(status, UpdateStatus::kOutlier);
  // AND a good measurement is accepted again
  EXPECT_EQ(smoother->update(all[22]).status, UpdateStatus::kAccepted);
  EXPECT_GT(smoother->estimate()->t_s, before->t_s);
}

TEST(Smoother, ASolveThatRunsOutOfItsIterationBudgetIsRolledBack) {
  // GIVEN two smoothers on the same 15 frames, one with the default budget of
  // 10 Levenberg-Marquardt iterations and one with a single iteration
  // (the gate opened and the shared recovery off, so the jumped frames reach the solver)
  EstimatorConfig config;
  config.common.gate_chi2 = 1e12;
  config.common.recovery.enabled = false;
  EstimatorConfig one_iteration = config;
  one_iteration.smoother.max_iterations = 1;
  const testing::SyntheticTrack track =
      testing::make_synthetic_track(own_model_track(config, 0.12, 13));
  const std::span<const Measurement> all(track.measurements);
  const auto roomy = make_estimator("smoother", config);
  const auto tight = make_estimator("smoother", one_iteration);
  run(*roomy, all.first(15));
  run(*tight, all.first(15));
  const std::optional<Estimate> before = tight->estimate();
  ASSERT_TRUE(before.has_value());
  // WHEN a frame 1 m off the track arrives (the drag factors make that solve
  // strongly nonlinear)
  UpdateStatus roomy_status = UpdateStatus::kOutlier;
  UpdateStatus tight_status = UpdateStatus::kOutlier;
  std::size_t i = 15;
  for (; i < 25 && tight_status == UpdateStatus::kOutlier; ++i) {
    Measurement jumped = all[i];
    jumped.p_world += Eigen::Vector3d(1.0, 0.0, 0.0);
    roomy_status = roomy->update(jumped).status;
    tight_status = tight->update(jumped).status;
  }
  // THEN with ten iterations the solve converges and is taken
  EXPECT_EQ(roomy_status, UpdateStatus::kAccepted);
  // AND with one it stops unconverged (Ceres NO_CONVERGENCE) and is rolled
  // back: kNumericalFailure, the estimate exactly the previous one
  EXPECT_EQ(tight_status, UpdateStatus::kNumericalFailure);
  const std::optional<Estimate> after = tight->estimate();
  ASSERT_TRUE(after.has_value());
  EXPECT_EQ(after->t_s, before->t_s);
  EXPECT_EQ(after->p_world, before->p_world);
  EXPECT_EQ(after->v_world, before->v_world);
  EXPECT_EQ(after->covariance, before->covariance);
  EXPECT_EQ(after->drag_k, before->drag_k);
  // AND the next good frame is taken within the single iteration
  EXPECT_EQ(tight->update(all[i]).status, UpdateStatus::kAccepted);
}

// ---------------------------------------------------------------------------
// smoother-magnus: the same factor graph with the spin w in its shared parameters.

// A throw whose truth has the flight model's Magnus term: 100 rad/s of sidespin
// (about the vertical, so perpendicular to the velocity all flight long).
SyntheticTrackOptions sidespin_track(std::uint32_t seed, double duration_s) {
  SyntheticTrackOptions options;
  options.spin_world = Eigen::Vector3d(0.0, 0.0, 100.0);
  options.duration_s = duration_s;
  options.seed = seed;
  return options;
}

// The position error of the estimate after the frames with t <= observe_s,
// predicted horizon_s ahead with the estimators' flight model, against the truth.
struct Scored {
  double error_m = 0.0;
  Estimate estimate;
};
Scored predict_ahead(const std::string& name, const testing::SyntheticTrack& track,
                     double observe_s, double horizon_s, const EstimatorConfig& config = {}) {
  const auto estimator = make_estimator(name, config);
  for (const Measurement& m : track.measurements) {
    if (m.t_s > observe_s + 1e-9) break;
    estimator->update(m);
  }
  const std::optional<Estimate> estimate = estimator->estimate();
  EXPECT_TRUE(estimate.has_value()) << name;
  if (!estimate) return {};
  prediction::PredictorOptions options;
  options.stop = prediction::StopRule::horizon(observe_s + horizon_s - estimate->t_s);
  const prediction::Predictor predictor(prediction::FlightModel(config.common.model), options);
  prediction::PredictedPath path;
  EXPECT_EQ(predictor.predict(estimate->to_ball_state(), path), prediction::PredictStatus::kOk);
  const double t_target = observe_s + horizon_s;
  const auto truth =
      std::min_element(track.truth.begin(), track.truth.end(), [&](const auto& a, const auto& b) {
        return std::abs(a.t_s - t_target) < std::abs(b.t_s - t_target);
      });
  return {(path.at(t_target).p_world - truth->p_world).norm(), *estimate};
}

double median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  return values[values.size() / 2];
}

TEST(SmootherMagnus, OnASidespinThrowPredictsBetterThanSmootherAndRecoversTheSpin) {
  // GIVEN 15 throws (200 Hz, 2 mm noise) with 100 rad/s of sidespin in the
  // truth and no process noise, and both smoothers told so (accel_noise_psd
  // 0.01 m^2/s^3: with the default 0.5, white acceleration explains the
  // Magnus curve as well as the spin does, and 0.3 s hardly observe it)
  EstimatorConfig config;
  config.smoother.accel_noise_psd = 0.01;
  constexpr int kThrows = 15;
  std::vector<double> smoother_errors;
  std::vector<double> magnus_errors;
  std::vector<double> spin_errors;
  for (int i = 0; i < kThrows; ++i) {
    const testing::SyntheticTrack track =
        testing::make_synthetic_track(sidespin_track(100 + static_cast<std::uint32_t>(i), 0.5));
    // WHEN both smoothers see the first 0.3 s and predict 0.15 s ahead
    smoother_errors.push_back(predict_ahead("smoother", track, 0.3, 0.15, config).error_m);
    const Scored magnus = predict_ahead("smoother-magnus", track, 0.3, 0.15, config);
    magnus_errors.push_back(magnus.error_m);
    // (the spin perpendicular to the velocity: the part that curves the flight)
    ASSERT_TRUE(magnus.estimate.spin_world.has_value());
    const Eigen::Vector3d e_v = magnus.estimate.v_world.normalized();
    const Eigen::Vector3d error = *magnus.estimate.spin_world - Eigen::Vector3d(0.0, 0.0, 100.0);
    spin_errors.push_back((error - error.dot(e_v) * e_v).norm());
  }
  const double smoother_median = median(smoother_errors);
  const double magnus_median = median(magnus_errors);
  const double spin_median = median(spin_errors);
  std::cout << "[ measured ] sidespin 100 rad/s, observe 0.3 s, horizon 0.15 s, median error: "
            << "smoother " << 1e3 * smoother_median << " mm, smoother-magnus "
            << 1e3 * magnus_median << " mm; median perpendicular spin error " << spin_median
            << " rad/s\n";
  // THEN smoother-magnus's median error is under half the smoother's
  EXPECT_LT(magnus_median, 0.5 * smoother_median);
  // AND it recovers the perpendicular spin to within 25 rad/s (a quarter of it)
  // in median, 40 rad/s on every throw (the 50 rad/s spin prior pulls it towards 0)
  const double spin_max = *std::max_element(spin_errors.begin(), spin_errors.end());
  std::cout << "[ measured ] largest perpendicular spin error " << spin_max << " rad/s\n";
  EXPECT_LT(spin_median, 25.0);
  EXPECT_LT(spin_max, 40.0);
}

TEST(SmootherMagnus, EstimateLayoutIsPvKwWithASymmetricPositiveDefiniteCovariance) {
  // GIVEN smoother-magnus after a sidespin throw (0.3 s at 200 Hz)
  // (with the process noise of smoother, 0.1: at its own cross-validated 0.02 its
  // gate refuses some early frames of this 100 rad/s throw before it has learnt
  // the spin, and this test checks the layout at every frame)
  const testing::SyntheticTrack track = testing::make_synthetic_track(sidespin_track(3, 0.3));
  EstimatorConfig config;
  config.smoother.spin_accel_noise_psd = config.smoother.accel_noise_psd;
  const auto smoother = make_estimator("smoother-magnus", config);
  EXPECT_EQ(smoother->name(), "smoother-magnus");
  EXPECT_EQ(smoother->update(track.measurements[0]).status, UpdateStatus::kInitializing);
  EXPECT_FALSE(smoother->estimate().has_value());
  // WHEN the rest arrives, checked at every frame (the window slides after 20)
  for (std::size_t i = 1; i < track.measurements.size(); ++i) {
    ASSERT_TRUE(accepted(smoother->update(track.measurements[i]).status)) << i;
    const std::optional<Estimate> estimate = smoother->estimate();
    // THEN the estimate is the newest state with a 10x10 [p, v, k, w] covariance,
    // symmetric and positive definite, and spin_world set
    ASSERT_TRUE(estimate.has_value());
    ASSERT_EQ(estimate->covariance.rows(), 10);
    ASSERT_TRUE(estimate->drag_k.has_value());
    ASSERT_TRUE(estimate->spin_world.has_value());
    EXPECT_VEC_NEAR(estimate->covariance, estimate->covariance.transpose(), 1e-15);
    ASSERT_EQ(Eigen::LLT<Eigen::MatrixXd>(estimate->covariance).info(), Eigen::Success) << i;
  }
  const Estimate estimate = *smoother->estimate();
  EXPECT_DOUBLE_EQ(estimate.t_s, track.measurements.back().t_s);
  EXPECT_VEC_NEAR(estimate.p_world, track.truth.back().p_world, 0.005);
  EXPECT_VEC_NEAR(estimate.v_world, track.truth.back().v_world, 0.15);
  // AND the spin along the velocity, which no measurement sees, keeps the prior's sigma (50 rad/s)
  const Eigen::Vector3d e_v = estimate.v_world.normalized();
  const double sigma_along =
      std::sqrt(e_v.dot(estimate.covariance.bottomRightCorner<3, 3>() * e_v));
  EXPECT_NEAR(sigma_along, EstimatorConfig{}.smoother.spin_prior_sigma, 5.0);
  // AND the predictor takes it as it is
  const prediction::Predictor predictor;
  prediction::PredictedPath path;
  EXPECT_EQ(predictor.predict(estimate.to_ball_state(), path), prediction::PredictStatus::kOk);
}

TEST(SmootherMagnus, AverageNeesOfTheNewestStateInsideTheChiSquareBand) {
  // GIVEN 100 tracks (0.3 s at 100 Hz, 2 mm noise) whose truth is
  // smoother-magnus's own model: white acceleration noise of its PSD, k drawn
  // from a narrowed k prior N(0.12, 0.02^2) and each spin component from its
  // spin prior N(0, 50^2)
  EstimatorConfig config;
  config.smoother.k_prior_sigma = 0.02;
  config.smoother.spin_accel_noise_psd = config.smoother.accel_noise_psd;  // the truth's PSD
  config.common.recovery.enabled = false;  // white-acceleration truth: the smoother's own recursion
  std::mt19937 rng(2025);
  std::normal_distribution<double> k_prior(config.smoother.k_prior_mean,
                                           config.smoother.k_prior_sigma);
  std::normal_distribution<double> spin_prior(0.0, config.smoother.spin_prior_sigma);
  constexpr int kRuns = 100;
  double nees_sum = 0.0;
  for (int run_index = 0; run_index < kRuns; ++run_index) {
    const double k = std::max(0.0, k_prior(rng));
    SyntheticTrackOptions options =
        own_model_track(config, k, 500 + static_cast<std::uint32_t>(run_index));
    const double wx = spin_prior(rng), wy = spin_prior(rng), wz = spin_prior(rng);
    options.spin_world = Eigen::Vector3d(wx, wy, wz);
    const testing::SyntheticTrack track = testing::make_synthetic_track(options);
    // WHEN smoother-magnus (20-state window, slid 11 times) runs
    const auto smoother = make_estimator("smoother-magnus", config);
    std::size_t last_accepted = 0;
    for (std::size_t i = 0; i < track.measurements.size(); ++i) {
      if (accepted(smoother->update(track.measurements[i]).status)) last_accepted = i;
    }
    const std::optional<Estimate> estimate = smoother->estimate();
    ASSERT_TRUE(estimate.has_value());
    Eigen::VectorXd error(6);
    error << estimate->p_world - track.truth[last_accepted].p_world,
        estimate->v_world - track.truth[last_accepted].v_world;
    nees_sum += testing::nees(error, estimate->covariance.topLeftCorner(6, 6));
  }
  // THEN the average NEES of the newest [p, v] is inside the 95 % band of chi2(6)
  const double average = nees_sum / kRuns;
  const testing::ChiSquareBand band = testing::average_chi_square_band(6, kRuns);
  std::cout << "[ measured ] smoother-magnus average NEES over " << kRuns << " runs: " << average
            << " (band " << band.lower << " .. " << band.upper << ")\n";
  EXPECT_GT(average, band.lower);
  EXPECT_LT(average, band.upper);
}

TEST(SmootherMagnus, MarginalisationKeepsWhatDroppingLoses) {
  // GIVEN a quiet 0.5 s sidespin flight at 100 Hz (51 frames; process noise
  // 0.01 m^2/s^3 in the smoother)
  EstimatorConfig config;
  config.smoother.accel_noise_psd = 0.01;
  SyntheticTrackOptions options = sidespin_track(7, 0.5);
  options.rate_hz = 100.0;
  const std::vector<Measurement> frames = testing::make_synthetic_track(options).measurements;
  ASSERT_EQ(frames.size(), 51u);
  // WHEN it runs through a full batch, a 10-state window that marginalises and
  // one that drops (saw only the last 10 frames)
  EstimatorConfig batch_config = config;
  batch_config.smoother.window_states = 64;
  EstimatorConfig window_config = config;
  window_config.smoother.window_states = 10;
  const auto batch = make_estimator("smoother-magnus", batch_config);
  const auto marginalised = make_estimator("smoother-magnus", window_config);
  const auto dropped = make_estimator("smoother-magnus", window_config);
  const std::optional<Estimate> b = run(*batch, frames);
  const std::optional<Estimate> m = run(*marginalised, frames);
  const std::optional<Estimate> d = run(*dropped, std::span<const Measurement>(frames).last(10));
  ASSERT_TRUE(b && m && d);
  ASSERT_EQ(b->t_s, m->t_s);
  // THEN the marginalised covariance of [p, v, k, w] equals the batch one within
  // 3 % on the diagonal, while dropping inflates the velocity, k and spin variances
  for (int i = 0; i < 10; ++i) {
    EXPECT_NEAR(m->covariance(i, i), b->covariance(i, i), 0.03 * b->covariance(i, i)) << i;
  }
  for (int i = 3; i < 7; ++i) EXPECT_GT(d->covariance(i, i), 1.3 * b->covariance(i, i)) << i;
  const Eigen::Vector3d e_v = b->v_world.normalized();
  const auto spin_perp_variance = [&](const Estimate& e) {
    const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - e_v * e_v.transpose();
    return (P * e.covariance.bottomRightCorner<3, 3>() * P).trace();
  };
  std::cout << "[ measured ] smoother-magnus perpendicular spin sigma: batch "
            << std::sqrt(spin_perp_variance(*b)) << ", marginalised "
            << std::sqrt(spin_perp_variance(*m)) << ", dropped "
            << std::sqrt(spin_perp_variance(*d)) << " rad/s\n";
  EXPECT_GT(spin_perp_variance(*d), 2.0 * spin_perp_variance(*b));
  // AND the marginalised estimate is the batch one (to a tenth of a sigma)
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(m->p_world[i], b->p_world[i], 0.1 * std::sqrt(b->covariance(i, i)));
    EXPECT_NEAR(m->v_world[i], b->v_world[i], 0.1 * std::sqrt(b->covariance(3 + i, 3 + i)));
    EXPECT_NEAR((*m->spin_world)[i], (*b->spin_world)[i],
                0.1 * std::sqrt(b->covariance(7 + i, 7 + i)));
  }
  EXPECT_NEAR(*m->drag_k, *b->drag_k, 0.1 * std::sqrt(b->covariance(6, 6)));
}

void expect_same_spin_estimate(const Estimate& a, const Estimate& b) {
  expect_same_estimate(a, b);
  ASSERT_TRUE(a.spin_world && b.spin_world);
  EXPECT_VEC_NEAR(*a.spin_world, *b.spin_world, 1e-9);
}

TEST(SmootherMagnus, RejectedUpdatesLeaveTheEstimateUnchanged) {
  // GIVEN smoother-magnus past its first marginalisations (25 frames, window 20)
  const testing::SyntheticTrack track = testing::make_synthetic_track(sidespin_track(11, 0.3));
  const std::span<const Measurement> all(track.measurements);
  const auto reference = make_estimator("smoother-magnus");
  const auto tested = make_estimator("smoother-magnus");
  run(*reference, all.first(25));
  run(*tested, all.first(25));
  const std::optional<Estimate> before = tested->estimate();
  ASSERT_TRUE(before.has_value());
  // WHEN it receives a NaN, an infinite R, a duplicate, an out-of-order time and a 10 m outlier
  Measurement nan = all[25];
  nan.t_s = std::numeric_limits<double>::quiet_NaN();
  Measurement inf_r = all[25];
  inf_r.R(0, 2) = std::numeric_limits<double>::infinity();
  Measurement outlier = all[25];
  outlier.p_world.x() -= 10.0;
  EXPECT_EQ(tested->update(nan).status, UpdateStatus::kNotFinite);
  EXPECT_EQ(tested->update(inf_r).status, UpdateStatus::kNotFinite);
  EXPECT_EQ(tested->update(all[24]).status, UpdateStatus::kStale);
  EXPECT_EQ(tested->update(all[3]).status, UpdateStatus::kStale);
  const UpdateResult rejected = tested->update(outlier);
  // THEN each is rejected with its status, the outlier by the chi-square gate
  EXPECT_EQ(rejected.status, UpdateStatus::kOutlier);
  EXPECT_GT(rejected.innovation_nis, rejected.gate);
  // AND the state is untouched: the following estimates equal the reference's
  expect_same_spin_estimate(*tested->estimate(), *before);
  for (std::size_t i = 25; i < all.size(); ++i) {
    const UpdateResult a = tested->update(all[i]);
    const UpdateResult b = reference->update(all[i]);
    EXPECT_EQ(a.status, b.status);
    EXPECT_TRUE(accepted(a.status));
    expect_same_spin_estimate(*tested->estimate(), *reference->estimate());
  }
}

TEST(SmootherMagnus, AbsurdMeasurementsAndGapRestartAsTheSmoother) {
  // GIVEN smoother-magnus with a good estimate (the shared recovery off: the
  // smoother's own gate and gap rule)
  const testing::SyntheticTrack track = testing::make_synthetic_track(sidespin_track(13, 0.3));
  const std::span<const Measurement> all(track.measurements);
  EstimatorConfig config;
  config.common.recovery.enabled = false;
  const auto smoother = make_estimator("smoother-magnus", config);
  run(*smoother, all.first(15));
  const std::optional<Estimate> before = smoother->estimate();
  ASSERT_TRUE(before.has_value());
  // WHEN absurd measurements (1e154 m) arrive
  std::vector<UpdateStatus> statuses;
  for (std::size_t i = 15; i < 22; ++i) {
    Measurement poisoned = all[i];
    poisoned.p_world = Eigen::Vector3d::Constant(-1e154);
    statuses.push_back(smoother->update(poisoned).status);
    // THEN the estimate stays the previous one
    ASSERT_TRUE(smoother->estimate().has_value());
    expect_same_spin_estimate(*smoother->estimate(), *before);
  }
  // AND the gate rejects every one (their NIS overflows: never a solve)
  for (const UpdateStatus status : statuses) EXPECT_EQ(status, UpdateStatus::kOutlier);
  // AND a good one is accepted again
  EXPECT_EQ(smoother->update(all[22]).status, UpdateStatus::kAccepted);
  // AND after a gap longer than gap_reset_s the track restarts from the late frame
  Measurement late = all[23];
  late.t_s += 0.3;
  EXPECT_EQ(smoother->update(late).status, UpdateStatus::kReset);
  EXPECT_FALSE(smoother->estimate().has_value());
  Measurement next = all[24];
  next.t_s += 0.3;
  EXPECT_EQ(smoother->update(next).status, UpdateStatus::kAccepted);
  ASSERT_TRUE(smoother->estimate().has_value());
  EXPECT_DOUBLE_EQ(smoother->estimate()->track_start_s, late.t_s);
}

TEST(SmootherMagnus, ALearnedPriorInTheVelocityFrameBecomesTheWorldFramePriorOnKAndSpin) {
  // GIVEN a sidespin throw and a learned prior that knows its k and spin well
  // (the truth's spin in the velocity frame of its launch velocity, 5 rad/s sigma)
  const SyntheticTrackOptions options = sidespin_track(17, 0.5);
  const testing::SyntheticTrack track = testing::make_synthetic_track(options);
  const Eigen::Matrix3d V = velocity_frame(options.v0_world);
  FlightPrior prior;
  prior.model = "drag-magnus";
  prior.mean << 0.15, V.transpose() * options.spin_world;
  prior.covariance = Eigen::Vector4d(1e-4, 25.0, 25.0, 25.0).asDiagonal();
  EstimatorConfig with_prior;
  with_prior.prior = prior;
  // WHEN smoother-magnus sees 0.1 s of it with and without the prior
  const Scored without = predict_ahead("smoother-magnus", track, 0.1, 0.15);
  const Scored with = predict_ahead("smoother-magnus", track, 0.1, 0.15, with_prior);
  std::cout << "[ measured ] smoother-magnus observe 0.1 s, horizon 0.15 s: no prior "
            << 1e3 * without.error_m << " mm, good learned prior " << 1e3 * with.error_m << " mm\n";
  // THEN with the prior the spin and k stay near the truth (within 3 prior sigmas)
  ASSERT_TRUE(with.estimate.spin_world.has_value());
  EXPECT_VEC_NEAR(*with.estimate.spin_world, options.spin_world, 15.0);
  EXPECT_NEAR(*with.estimate.drag_k, 0.15, 0.03);
  // AND the prediction is better than without it
  EXPECT_LT(with.error_m, without.error_m);
  // AND smoother takes the prior's k marginal in place of k_prior_mean / sigma
  FlightPrior far_k = prior;
  far_k.mean[0] = 0.4;
  far_k.covariance(0, 0) = 1e-8;
  EstimatorConfig far_config;
  far_config.prior = far_k;
  EXPECT_NEAR(*predict_ahead("smoother", track, 0.1, 0.15, far_config).estimate.drag_k, 0.4, 1e-3);
  EXPECT_NEAR(*predict_ahead("smoother-magnus", track, 0.1, 0.15, far_config).estimate.drag_k, 0.4,
              1e-3);
}

TEST(SmootherMagnus, BothSmoothersKeepKOnItsBoundWithoutLosingFrames) {
  // GIVEN drag-free throws (truth k = 0) and a wide k prior centred on 0, so
  // that noise pushes about half the solves towards k < 0
  EstimatorConfig config;
  config.smoother.k_prior_mean = 0.0;
  config.smoother.k_prior_sigma = 0.5;
  for (const char* name : {"smoother", "smoother-magnus"}) {
    int on_bound = 0;
    for (std::uint32_t seed = 1; seed <= 5; ++seed) {
      SyntheticTrackOptions options = sidespin_track(seed, 0.3);
      options.truth.drag = prediction::DragModel::direct_k(0.0);
      options.spin_world.setZero();
      const testing::SyntheticTrack track = testing::make_synthetic_track(options);
      const auto smoother = make_estimator(name, config);
      // WHEN every frame is fed
      for (const Measurement& m : track.measurements) {
        // THEN each is accepted, and k is never negative (re-solved on k = 0,
        // for smoother-magnus with w still free)
        ASSERT_TRUE(accepted(smoother->update(m).status)) << name << " seed " << seed;
        const std::optional<Estimate> estimate = smoother->estimate();
        if (!estimate) continue;
        ASSERT_GE(*estimate->drag_k, 0.0) << name;
        if (*estimate->drag_k == 0.0) ++on_bound;
      }
    }
    std::cout << "[ measured ] " << name << ": " << on_bound << " estimates on k = 0\n";
    EXPECT_GT(on_bound, 0) << name;  // the bound was exercised
  }
}

}  // namespace
}  // namespace intercept::estimation
