// smoother (fixed-lag factor graph in Ceres) through the public API
// (make_estimator), driven by synthetic tracks from the prediction module.

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <optional>
#include <random>
#include <span>
#include <vector>

#include "intercept/estimation/estimator_registry.hpp"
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

TEST(Smoother, NumericalFailureKeepsThePreviousEstimate) {
  // GIVEN a smoother with a good estimate
  EstimatorConfig config;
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
  // AND they are outliers until the lock-out guard lets one through, whose
  // solve then fails and is rolled back (kNumericalFailure)
  EXPECT_EQ(statuses.front(), UpdateStatus::kOutlier);
  EXPECT_EQ(statuses.back(), UpdateStatus::kNumericalFailure);
  // AND a good measurement is accepted again
  EXPECT_EQ(smoother->update(all[22]).status, UpdateStatus::kAccepted);
  EXPECT_GT(smoother->estimate()->t_s, before->t_s);
}

TEST(Smoother, ASolveThatRunsOutOfItsIterationBudgetIsRolledBack) {
  // GIVEN two smoothers on the same 15 frames, one with the default budget of
  // 10 Levenberg-Marquardt iterations and one with a single iteration
  EstimatorConfig config;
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
  // WHEN frames 1 m off the track arrive until the lock-out guard lets one
  // through (the drag factors make that solve strongly nonlinear)
  UpdateStatus roomy_status = UpdateStatus::kOutlier;
  UpdateStatus tight_status = UpdateStatus::kOutlier;
  std::size_t i = 15;
  for (; i < 25 && tight_status == UpdateStatus::kOutlier; ++i) {
    Measurement jumped = all[i];
    jumped.p_world += Eigen::Vector3d(1.0, 0.0, 0.0);
    roomy_status = roomy->update(jumped).status;
    tight_status = tight->update(jumped).status;
  }
  // THEN with ten iterations the let-through solve converges and is taken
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

}  // namespace
}  // namespace intercept::estimation
