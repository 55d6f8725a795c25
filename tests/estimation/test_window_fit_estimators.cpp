// ceres-drag and ceres-drag-magnus through the public API (make_estimator),
// driven by synthetic tracks from the prediction module.

#include <gtest/gtest.h>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "intercept/estimation/estimator_registry.hpp"
#include "intercept/estimation/trajectory_fit.hpp"
#include "intercept/prediction/predictor.hpp"
#include "intercept/testing/matchers.hpp"
#include "intercept/testing/statistics.hpp"
#include "intercept/testing/synthetic_track.hpp"

namespace intercept::estimation {
namespace {

using testing::SyntheticTrackOptions;

// A brisk throw (8.2 m/s): drag decelerates it by ~10 m/s^2, so 0.3 s of 2 mm
// data pin k down to ~1 % (the default 5 m/s throw only to ~3 %).
SyntheticTrackOptions brisk_throw(std::uint32_t seed, double duration_s) {
  SyntheticTrackOptions options;
  options.v0_world = {7.0, 1.5, 4.0};
  options.duration_s = duration_s;
  options.seed = seed;
  return options;
}

// Horizontal unit axis perpendicular to the horizontal flight direction: spin
// about it keeps the flight in its vertical plane, so it stays perpendicular
// to the velocity all along (and is the observable component).
Eigen::Vector3d side_axis(const Eigen::Vector3d& v0) {
  return Eigen::Vector3d(-v0.y(), v0.x(), 0.0).normalized();
}

// ceres-drag fitting the whole flight so far (drag_window_s = 0).
EstimatorConfig whole_flight_config() {
  EstimatorConfig config;
  config.window_fit.drag_window_s = 0.0;
  return config;
}

std::optional<Estimate> run(Estimator& estimator, std::span<const Measurement> measurements) {
  for (const Measurement& m : measurements) estimator.update(m);
  return estimator.estimate();
}

void expect_same_estimate(const Estimate& a, const Estimate& b) {
  EXPECT_EQ(a.t_s, b.t_s);
  EXPECT_VEC_NEAR(a.p_world, b.p_world, 1e-12);
  EXPECT_VEC_NEAR(a.v_world, b.v_world, 1e-12);
  ASSERT_EQ(a.covariance.rows(), b.covariance.rows());
  EXPECT_VEC_NEAR(a.covariance, b.covariance, 1e-15);
  ASSERT_TRUE(a.drag_k && b.drag_k);
  EXPECT_NEAR(*a.drag_k, *b.drag_k, 1e-12);
}

// ---------------------------------------------------------------------------
TEST(CeresDrag, RecoversDragParameterWithinFivePercentAfterPointThreeSeconds) {
  // GIVEN synthetic tracks (200 Hz, 2 mm noise, true k = 0.15, no spin) of a
  // brisk throw, seeds 1..5
  for (std::uint32_t seed = 1; seed <= 5; ++seed) {
    const testing::SyntheticTrack track = testing::make_synthetic_track(brisk_throw(seed, 0.3));
    // WHEN ceres-drag over the whole flight so far (drag_window_s = 0; its
    // default window, 0.065 s, is chosen for real spinning flights, not for k)
    // has seen 0.3 s
    const auto estimator = make_estimator("ceres-drag", whole_flight_config());
    const std::optional<Estimate> estimate = run(*estimator, track.measurements);
    ASSERT_TRUE(estimate.has_value());
    ASSERT_NEAR(estimate->t_s, 0.3, 1e-9);
    ASSERT_TRUE(estimate->drag_k.has_value());
    // THEN k is within 5 % of the truth, and within 4 of its own standard deviations
    const double error = *estimate->drag_k - 0.15;
    std::cout << "[ measured ] ceres-drag seed " << seed << ": k " << *estimate->drag_k
              << " (sigma " << std::sqrt(estimate->covariance(6, 6)) << ")\n";
    EXPECT_LT(std::abs(error), 0.05 * 0.15) << "seed " << seed;
    EXPECT_LT(std::abs(error), 4.0 * std::sqrt(estimate->covariance(6, 6))) << "seed " << seed;
  }
}

TEST(CeresDrag, DefaultThrowRecoversDragParameterWithinFivePercentRms) {
  // GIVEN the default synthetic throw (5 m/s) for 20 seeds: there 0.3 s of
  // 2 mm data carry sigma_k / k of about 3 % (the estimator's own figure), so
  // per seed 5 % is a 1.6-sigma bound no unbiased estimator meets every time
  std::vector<double> relative_errors;
  double squared_sum = 0.0;
  for (std::uint32_t seed = 1; seed <= 20; ++seed) {
    SyntheticTrackOptions options;
    options.duration_s = 0.3;
    options.seed = seed;
    const testing::SyntheticTrack track = testing::make_synthetic_track(options);
    // WHEN ceres-drag over the whole flight so far has seen 0.3 s
    const auto estimator = make_estimator("ceres-drag", whole_flight_config());
    const std::optional<Estimate> estimate = run(*estimator, track.measurements);
    ASSERT_TRUE(estimate.has_value());
    const double error = *estimate->drag_k - 0.15;
    relative_errors.push_back(error / 0.15);
    squared_sum += error * error;
    // THEN each seed lies within 3 of the estimator's own standard deviations
    EXPECT_LT(std::abs(error), 3.0 * std::sqrt(estimate->covariance(6, 6))) << "seed " << seed;
  }
  // AND the RMS relative error is below 5 % with a bias well below it
  const double rms = std::sqrt(squared_sum / static_cast<double>(relative_errors.size())) / 0.15;
  std::cout << "[ measured ] ceres-drag default throw, 20 seeds: RMS relative k error " << rms
            << ", mean " << testing::mean(relative_errors) << "\n";
  EXPECT_LT(rms, 0.05);
  EXPECT_LT(std::abs(testing::mean(relative_errors)), 0.02);
}

TEST(CeresDragMagnus, RecoversSpinPerpendicularToTheFlightWithinTenPercent) {
  // GIVEN tracks with 100 rad/s of spin about the horizontal axis
  // perpendicular to the flight direction (truth C_M = 1, the estimator's c_M)
  for (std::uint32_t seed = 1; seed <= 5; ++seed) {
    SyntheticTrackOptions options = brisk_throw(seed, 0.3);
    const Eigen::Vector3d axis = side_axis(options.v0_world);
    options.spin_world = 100.0 * axis;
    const testing::SyntheticTrack track = testing::make_synthetic_track(options);
    // WHEN ceres-drag-magnus has seen 0.3 s
    const auto estimator = make_estimator("ceres-drag-magnus");
    const std::optional<Estimate> estimate = run(*estimator, track.measurements);
    ASSERT_TRUE(estimate.has_value());
    ASSERT_TRUE(estimate->spin_world.has_value());
    ASSERT_EQ(estimate->covariance.rows(), 10);
    // THEN the spin component along that axis (perpendicular to the velocity
    // throughout, the observable one) is within 10 % of 100 rad/s
    const double spin = estimate->spin_world->dot(axis);
    const double sigma = std::sqrt(axis.dot(estimate->covariance.block<3, 3>(7, 7) * axis));
    std::cout << "[ measured ] ceres-drag-magnus seed " << seed << ": spin along the side axis "
              << spin << " rad/s (sigma " << sigma << "), k " << *estimate->drag_k << "\n";
    EXPECT_NEAR(spin, 100.0, 10.0) << "seed " << seed;
    EXPECT_LT(std::abs(spin - 100.0), 4.0 * sigma) << "seed " << seed;
    // AND k is still recovered with the spin free
    EXPECT_NEAR(*estimate->drag_k, 0.15, 0.05 * 0.15) << "seed " << seed;
  }
}

TEST(CeresDrag, EstimateLayoutAndPredictorHandOff) {
  // GIVEN a track
  const testing::SyntheticTrack track = testing::make_synthetic_track(brisk_throw(3, 0.2));
  for (const std::string name : {"ceres-drag", "ceres-drag-magnus"}) {
    // WHEN each estimator, fitting the whole flight so far, has seen it
    const auto estimator = make_estimator(name, whole_flight_config());
    EXPECT_EQ(estimator->name(), name);
    const std::optional<Estimate> estimate = run(*estimator, track.measurements);
    ASSERT_TRUE(estimate.has_value());
    // THEN the covariance is [p, v, k] or [p, v, k, w], symmetric positive definite
    const bool magnus = name == "ceres-drag-magnus";
    ASSERT_EQ(estimate->covariance.rows(), magnus ? 10 : 7);
    EXPECT_EQ(estimate->spin_world.has_value(), magnus);
    EXPECT_TRUE(estimate->drag_k.has_value());
    EXPECT_VEC_NEAR(estimate->covariance, estimate->covariance.transpose(), 1e-18);
    EXPECT_EQ(estimate->covariance.llt().info(), Eigen::Success);
    // AND it is the state at the newest measurement, close to the truth there
    EXPECT_DOUBLE_EQ(estimate->t_s, track.measurements.back().t_s);
    EXPECT_VEC_NEAR(estimate->p_world, track.truth.back().p_world, 0.004);
    EXPECT_VEC_NEAR(estimate->v_world, track.truth.back().v_world, 0.08);
    // AND the predictor takes it as it is
    const prediction::Predictor predictor;
    prediction::PredictedPath path;
    EXPECT_EQ(predictor.predict(estimate->to_ball_state(), path), prediction::PredictStatus::kOk);
  }
}

TEST(CeresDrag, SlidingWindowEqualsABatchFitOfTheLastFrames) {
  // GIVEN ceres-drag with a 30-frame window and a 0.3 s track (61 frames)
  EstimatorConfig config = whole_flight_config();
  config.window_fit.max_frames = 30;
  const testing::SyntheticTrack track = testing::make_synthetic_track(brisk_throw(4, 0.3));
  const auto estimator = make_estimator("ceres-drag", config);
  const std::optional<Estimate> estimate = run(*estimator, track.measurements);
  ASSERT_TRUE(estimate.has_value());
  // WHEN the same problem is fitted in one batch over the last 30 frames
  TrajectoryFitOptions options;
  options.k_prior_mean = config.window_fit.k_prior_mean;
  options.k_prior_sigma = config.window_fit.k_prior_sigma;
  options.huber_scale_sigma = config.window_fit.huber_scale_sigma;
  options.integration_dt_s = config.window_fit.integration_dt_s;
  const std::span<const Measurement> last(track.measurements.end() - 30, track.measurements.end());
  const TrajectoryFitResult batch = fit_trajectory(last, last.back().t_s, options);
  ASSERT_TRUE(batch.converged);
  // THEN the warm-started sliding window reached the same optimum (well
  // inside one standard deviation) and the same covariance
  const double sigma_p = std::sqrt(batch.covariance(0, 0));
  const double sigma_v = std::sqrt(batch.covariance(3, 3));
  EXPECT_VEC_NEAR(estimate->p_world, batch.p_world, 0.05 * sigma_p);
  EXPECT_VEC_NEAR(estimate->v_world, batch.v_world, 0.05 * sigma_v);
  EXPECT_NEAR(*estimate->drag_k, batch.drag_k, 0.05 * std::sqrt(batch.covariance(6, 6)));
  EXPECT_NEAR(estimate->covariance(6, 6), batch.covariance(6, 6), 0.01 * batch.covariance(6, 6));
  // AND a window that long sees far less of k than the whole flight does
  const auto whole = make_estimator("ceres-drag", whole_flight_config());
  const std::optional<Estimate> whole_estimate = run(*whole, track.measurements);
  ASSERT_TRUE(whole_estimate.has_value());
  EXPECT_GT(estimate->covariance(6, 6), 2.0 * whole_estimate->covariance(6, 6));
}

// ceres-drag under configs a and b, run over `measurements`, fitted the same
// window: the same position and the same variance of k.
void expect_same_ceres_drag_window(const EstimatorConfig& a, const EstimatorConfig& b,
                                   std::span<const Measurement> measurements) {
  const auto estimator_a = make_estimator("ceres-drag", a);
  const auto estimator_b = make_estimator("ceres-drag", b);
  const std::optional<Estimate> ea = run(*estimator_a, measurements);
  const std::optional<Estimate> eb = run(*estimator_b, measurements);
  ASSERT_TRUE(ea && eb);
  EXPECT_VEC_NEAR(ea->p_world, eb->p_world, 1e-7);
  EXPECT_NEAR(ea->covariance(6, 6), eb->covariance(6, 6), 1e-3 * eb->covariance(6, 6));
}

TEST(CeresDrag, ItsShortDefaultWindowHoldsAtLeastTenSamplesAtLowRates) {
  // GIVEN a 30 Hz track, where the default drag_window_s (0.065 s) spans 2 samples,
  // and the same estimator told to keep exactly the newest 10 frames
  SyntheticTrackOptions options = brisk_throw(4, 0.5);
  options.rate_hz = 30.0;
  const testing::SyntheticTrack track = testing::make_synthetic_track(options);
  EstimatorConfig by_frames = whole_flight_config();
  by_frames.window_fit.max_frames = 10;
  // WHEN both run over it
  // THEN the default fitted those 10 frames (drag_window_min_samples)
  expect_same_ceres_drag_window(EstimatorConfig{}, by_frames, track.measurements);
}

TEST(CeresDrag, WindowSecondsLimitsTheWindow) {
  // GIVEN drag_window_s = 0.1 s versus max_frames = 21 (the same frames at 200 Hz)
  EstimatorConfig by_time;
  by_time.window_fit.drag_window_s = 0.1;
  EstimatorConfig by_frames = whole_flight_config();
  by_frames.window_fit.max_frames = 21;
  const testing::SyntheticTrack track = testing::make_synthetic_track(brisk_throw(5, 0.25));
  // WHEN both run over the track
  // THEN they fitted the same window
  expect_same_ceres_drag_window(by_time, by_frames, track.measurements);
}

// ---------------------------------------------------------------------------
class CeresBadInput : public ::testing::TestWithParam<std::string> {};

TEST_P(CeresBadInput, RejectsWithTheRightStatusAndLeavesTheStateUnchanged) {
  // GIVEN an estimator that has seen 40 good frames
  const testing::SyntheticTrack track = testing::make_synthetic_track(brisk_throw(6, 0.3));
  const std::span<const Measurement> all(track.measurements);
  const auto reference = make_estimator(GetParam());
  const auto tested = make_estimator(GetParam());
  run(*reference, all.first(40));
  run(*tested, all.first(40));
  const std::optional<Estimate> before = tested->estimate();
  ASSERT_TRUE(before.has_value());

  // WHEN it receives a NaN, an infinite covariance, a duplicate time, an
  // out-of-order time and a 10 m outlier
  Measurement nan = all[40];
  nan.p_world.x() = std::numeric_limits<double>::quiet_NaN();
  Measurement inf_r = all[40];
  inf_r.R(1, 1) = std::numeric_limits<double>::infinity();
  Measurement not_spd = all[40];
  not_spd.R = -not_spd.R;
  Measurement duplicate = all[39];
  Measurement out_of_order = all[20];
  Measurement outlier = all[40];
  outlier.p_world.z() += 10.0;
  // THEN each is rejected with its status
  EXPECT_EQ(tested->update(nan).status, UpdateStatus::kNotFinite);
  EXPECT_EQ(tested->update(inf_r).status, UpdateStatus::kNotFinite);
  EXPECT_EQ(tested->update(not_spd).status, UpdateStatus::kNotFinite);
  EXPECT_EQ(tested->update(duplicate).status, UpdateStatus::kStale);
  EXPECT_EQ(tested->update(out_of_order).status, UpdateStatus::kStale);
  const UpdateResult rejected = tested->update(outlier);
  EXPECT_EQ(rejected.status, UpdateStatus::kOutlier);
  EXPECT_GT(rejected.innovation_nis, rejected.gate);
  EXPECT_DOUBLE_EQ(rejected.gate, EstimatorConfig{}.common.gate_chi2);
  // AND the estimate is untouched, and every following one equals that of
  // an estimator that never saw the bad measurements
  expect_same_estimate(*tested->estimate(), *before);
  for (std::size_t i = 40; i < all.size(); ++i) {
    const UpdateResult a = tested->update(all[i]);
    const UpdateResult b = reference->update(all[i]);
    EXPECT_EQ(a.status, UpdateStatus::kAccepted);
    EXPECT_EQ(a.status, b.status);
    EXPECT_NEAR(a.innovation_nis, b.innovation_nis, 1e-9 * (1.0 + b.innovation_nis));
    expect_same_estimate(*tested->estimate(), *reference->estimate());
  }
}

TEST_P(CeresBadInput, GapLongerThanTheLimitRestartsTheTrack) {
  // GIVEN an estimator that has seen 0.1 s of a flight
  const testing::SyntheticTrack track = testing::make_synthetic_track(brisk_throw(7, 0.3));
  const auto estimator = make_estimator(GetParam());
  run(*estimator, std::span<const Measurement>(track.measurements).first(21));
  ASSERT_TRUE(estimator->estimate().has_value());
  // WHEN the next measurement comes 0.3 s later (gap limit 0.25 s)
  Measurement late = track.measurements[21];
  late.t_s += 0.3;
  // THEN the track restarts from it: kReset, and no estimate until enough frames
  EXPECT_EQ(estimator->update(late).status, UpdateStatus::kReset);
  EXPECT_FALSE(estimator->estimate().has_value());
  // AND reset() forgets everything
  estimator->reset();
  EXPECT_FALSE(estimator->estimate().has_value());
  EXPECT_EQ(estimator->update(track.measurements[0]).status, UpdateStatus::kInitializing);
}

INSTANTIATE_TEST_SUITE_P(Estimators, CeresBadInput,
                         ::testing::Values("ceres-drag", "ceres-drag-magnus"),
                         [](const ::testing::TestParamInfo<std::string>& param_info) {
                           std::string name = param_info.param;
                           std::replace(name.begin(), name.end(), '-', '_');
                           return name;
                         });

// ---------------------------------------------------------------------------
TEST(CeresDrag, NonConvergenceNeverMakesUpAnEstimate) {
  // GIVEN ceres-drag allowed a single solver iteration: from the polynomial
  // start the fit cannot meet its convergence test
  EstimatorConfig config;
  config.window_fit.max_iterations = 1;
  const auto estimator = make_estimator("ceres-drag", config);
  const testing::SyntheticTrack track = testing::make_synthetic_track(brisk_throw(8, 0.1));
  // WHEN it is fed a track
  int unconverged = 0;
  for (std::size_t i = 0; i < track.measurements.size(); ++i) {
    const UpdateStatus status = estimator->update(track.measurements[i]).status;
    if (status == UpdateStatus::kAccepted) break;  // a fit converged (more data)
    // THEN until then, with no solution yet, every unconverged fit keeps its
    // measurement for the next, larger one (kInitializing), and no estimate is made up
    EXPECT_EQ(status, UpdateStatus::kInitializing) << i;
    EXPECT_FALSE(estimator->estimate().has_value()) << i;
    if (static_cast<int>(i) + 1 >= config.window_fit.min_measurements) ++unconverged;
  }
  EXPECT_GE(unconverged, 2);  // fits were tried and did not converge
}

TEST(CeresDrag, PoisonedMeasurementsAreOutliersAndKeepThePreviousEstimate) {
  // GIVEN ceres-drag-magnus with a good estimate after 30 frames (the shared
  // recovery off: this is the fit's own gate)
  const testing::SyntheticTrack track = testing::make_synthetic_track(brisk_throw(9, 0.3));
  const std::span<const Measurement> all(track.measurements);
  EstimatorConfig config;
  config.common.recovery.enabled = false;
  const auto estimator = make_estimator("ceres-drag-magnus", config);
  run(*estimator, all.first(30));
  const std::optional<Estimate> before = estimator->estimate();
  ASSERT_TRUE(before.has_value());
  // WHEN a run of finite but absurd measurements (1e154 m: their whitened
  // squares overflow) arrives
  std::vector<UpdateStatus> statuses;
  for (std::size_t i = 30; i < 38; ++i) {
    Measurement poisoned = all[i];
    poisoned.p_world = Eigen::Vector3d::Constant(1e154);
    statuses.push_back(estimator->update(poisoned).status);
    // THEN the estimate stays the previous one, finite
    const std::optional<Estimate> now = estimator->estimate();
    ASSERT_TRUE(now.has_value());
    expect_same_estimate(*now, *before);
    EXPECT_TRUE(now->p_world.allFinite() && now->covariance.allFinite());
  }
  // AND the gate rejects every one of them (never a fit on them)
  for (UpdateStatus s : statuses) EXPECT_EQ(s, UpdateStatus::kOutlier);
  // AND good measurements are taken in again afterwards
  EXPECT_EQ(estimator->update(all[38]).status, UpdateStatus::kAccepted);
  EXPECT_GT(estimator->estimate()->t_s, before->t_s);
}

// A fit that does not converge within its iteration budget mid-track: the
// update says kNumericalFailure and the estimate stays the previous one, bit
// for bit; it never hands out the unconverged iterate.
TEST(CeresDrag, ANonConvergedFitMidTrackFallsBackToThePreviousEstimate) {
  for (const char* name : {"ceres-drag", "ceres-drag-magnus"}) {
    SCOPED_TRACE(name);
    // GIVEN a tight iteration budget and a track with 8 cm kicks every 9th frame
    // (past the gate: after the outlier guard, the Huber-robust fit needs more
    // iterations than the budget). The budgets are measured to do both with GCC
    // and clang builds: with 3, ceres-drag failed 1 fit of 81 with GCC and none
    // with clang, with 2 it fails 8 (7); ceres-drag-magnus fails 30 (33) with 3
    // and ends 23 cm off the track with 2.
    EstimatorConfig config;
    config.window_fit.max_iterations = std::string(name) == "ceres-drag" ? 2 : 3;
    const auto estimator = make_estimator(name, config);
    std::vector<Measurement> track =
        testing::make_synthetic_track(brisk_throw(21, 0.4)).measurements;
    for (std::size_t i = 20; i < track.size(); i += 9) track[i].p_world.z() += 0.08;
    int failures = 0;
    int accepted_count = 0;
    for (const Measurement& m : track) {
      const std::optional<Estimate> before = estimator->estimate();
      const UpdateStatus status = estimator->update(m).status;
      const std::optional<Estimate> after = estimator->estimate();
      if (status == UpdateStatus::kNumericalFailure) {
        // THEN a failed fit leaves exactly the previous estimate (or none)
        ++failures;
        ASSERT_EQ(before.has_value(), after.has_value());
        if (before) {
          EXPECT_EQ(after->t_s, before->t_s);
          EXPECT_EQ(after->p_world, before->p_world);
          EXPECT_EQ(after->v_world, before->v_world);
          EXPECT_EQ(after->covariance, before->covariance);
        }
      } else if (status == UpdateStatus::kAccepted) {
        ++accepted_count;
        ASSERT_TRUE(after.has_value());
        EXPECT_EQ(after->t_s, m.t_s);
        EXPECT_TRUE(after->p_world.allFinite() && after->covariance.allFinite());
      }
    }
    // AND both happened: the budget is tight enough to fail, loose enough to track
    std::cout << "[ measured ] " << name << " budget " << config.window_fit.max_iterations << ": "
              << failures << " not converged, " << accepted_count << " accepted of " << track.size()
              << "\n";
    EXPECT_GT(failures, 0);
    EXPECT_GT(accepted_count, 10);
    ASSERT_TRUE(estimator->estimate().has_value());
    EXPECT_LT((estimator->estimate()->p_world - track.back().p_world).norm(), 0.1);
  }
}

// ---------------------------------------------------------------------------
// Covariance that admits model error and the learned prior (issue 16).

TEST(CeresDrag, WithoutAPriorTheEstimatesAreBitForBitThoseBeforeTheScaling) {
  // GIVEN 0.25 s brisk throws (ceres-drag: no spin; ceres-drag-magnus: 60 rad/s
  // about the side axis), which neither gate rejects a sample of
  // WHEN each estimator has seen them
  // THEN the state and k are exactly main's (085ab2b, printed with %.17g): the
  // scaled covariance changes no estimate where the gate decides nothing
  const std::vector<std::pair<std::string, std::vector<double>>> pinned = {
      {"ceres-drag",
       {1.5330757902730459, 0.32826015516250334, 2.0937378996262241, 5.4163515842371375,
        1.1599649828874898, 0.91706322248000183, 0.15424076189007069, 0.0, 0.0, 0.0}},
      {"ceres-drag-magnus",
       {1.5584573590664632, 0.33407913332249217, 2.0282741820724715, 5.557402621950299,
        1.2187696749399006, 0.42626175537567207, 0.15419092326526948, 73.544578124351077,
        78.948011515387108, 27.018157014178698}}};
  for (const auto& [name, values] : pinned) {
    SyntheticTrackOptions options = brisk_throw(9, 0.25);
    if (name == "ceres-drag-magnus") options.spin_world = 60.0 * side_axis(options.v0_world);
    const testing::SyntheticTrack track = testing::make_synthetic_track(options);
    // main's defaults of the time (085ab2b): the first fit at 4 measurements
    EstimatorConfig config = whole_flight_config();
    config.window_fit.min_measurements = 4;
    const auto estimator = make_estimator(name, config);
    int outliers = 0;
    for (const Measurement& m : track.measurements) {
      if (estimator->update(m).status == UpdateStatus::kOutlier) ++outliers;
    }
    EXPECT_EQ(outliers, 0) << name;
    const std::optional<Estimate> e = estimator->estimate();
    ASSERT_TRUE(e.has_value()) << name;
    const Eigen::Vector3d spin = e->spin_world.value_or(Eigen::Vector3d::Zero());
    for (int i = 0; i < 3; ++i) {
      EXPECT_EQ(e->p_world[i], values[static_cast<std::size_t>(i)]) << name << " p " << i;
      EXPECT_EQ(e->v_world[i], values[static_cast<std::size_t>(3 + i)]) << name << " v " << i;
      EXPECT_EQ(spin[i], values[static_cast<std::size_t>(7 + i)]) << name << " spin " << i;
    }
    EXPECT_EQ(*e->drag_k, values[6]) << name;
  }
}

TEST(CeresDrag, UnmodelledAccelerationAddsTheBiasOfTheWindowToThePositionAndVelocity) {
  // GIVEN a spin-free throw (no gate decision depends on the covariance) and
  // ceres-drag with and without an unmodelled acceleration of 2 m/s^2
  const testing::SyntheticTrack track = testing::make_synthetic_track(brisk_throw(13, 0.2));
  // (over the whole flight: T is then the track's span)
  EstimatorConfig none = whole_flight_config();
  none.window_fit.unmodelled_accel_sigma = 0.0;
  EstimatorConfig some = whole_flight_config();
  some.window_fit.unmodelled_accel_sigma = 2.0;
  const auto a = make_estimator("ceres-drag", none);
  const auto b = make_estimator("ceres-drag", some);
  const std::optional<Estimate> ea = run(*a, track.measurements);
  const std::optional<Estimate> eb = run(*b, track.measurements);
  ASSERT_TRUE(ea && eb);
  // THEN the state is the same, and the covariances differ by
  // s^2 [T^4/144, T^3/24; T^3/24, T^2/4] per axis on [p, v] only (T the window span)
  EXPECT_EQ(ea->p_world, eb->p_world);
  EXPECT_EQ(ea->v_world, eb->v_world);
  const double T = track.measurements.back().t_s - track.measurements.front().t_s;
  Eigen::MatrixXd expected = ea->covariance;
  for (int i = 0; i < 3; ++i) {
    expected(i, i) += 4.0 * std::pow(T, 4) / 144.0;
    expected(i, 3 + i) += 4.0 * std::pow(T, 3) / 24.0;
    expected(3 + i, i) += 4.0 * std::pow(T, 3) / 24.0;
    expected(3 + i, 3 + i) += 4.0 * T * T / 4.0;
  }
  EXPECT_VEC_NEAR(eb->covariance, expected, 1e-12);
  // AND ceres-drag-magnus (its model has the Magnus force) takes no such term
  const auto c = make_estimator("ceres-drag-magnus", none);
  const auto d = make_estimator("ceres-drag-magnus", some);
  const std::optional<Estimate> ec = run(*c, track.measurements);
  const std::optional<Estimate> ed = run(*d, track.measurements);
  ASSERT_TRUE(ec && ed);
  EXPECT_VEC_NEAR(ec->covariance, ed->covariance, 0.0);
}

TEST(CeresDrag, ATightPriorAtTheTruthShrinksTheKAndSpinErrorsOfAShortWindow) {
  // GIVEN 0.1 s of brisk throws spinning at 100 rad/s about the side axis (= e_side of
  // the velocity frame), and a tight prior at that truth
  FlightPrior prior;
  prior.model = "drag-magnus";
  prior.mean << 0.15, 0.0, 100.0, 0.0;
  prior.covariance = Eigen::Vector4d(0.005 * 0.005, 25.0, 25.0, 25.0).asDiagonal();
  EstimatorConfig with_prior;
  with_prior.prior = prior;
  for (const std::string name : {"ceres-drag", "ceres-drag-magnus"}) {
    const bool magnus = name == "ceres-drag-magnus";
    double k_sq_free = 0.0, k_sq_prior = 0.0, w_sq_free = 0.0, w_sq_prior = 0.0;
    constexpr int kSeeds = 5;
    for (int seed = 0; seed < kSeeds; ++seed) {
      SyntheticTrackOptions options = brisk_throw(300 + static_cast<std::uint32_t>(seed), 0.1);
      if (magnus) options.spin_world = 100.0 * side_axis(options.v0_world);
      const testing::SyntheticTrack track = testing::make_synthetic_track(options);
      // WHEN the estimator has seen them without and with the prior
      const auto free = make_estimator(name);
      const auto tight = make_estimator(name, with_prior);
      const std::optional<Estimate> a = run(*free, track.measurements);
      const std::optional<Estimate> b = run(*tight, track.measurements);
      ASSERT_TRUE(a && b) << name << " seed " << seed;
      k_sq_free += std::pow(*a->drag_k - 0.15, 2);
      k_sq_prior += std::pow(*b->drag_k - 0.15, 2);
      if (magnus) {
        w_sq_free += (*a->spin_world - options.spin_world).squaredNorm();
        w_sq_prior += (*b->spin_world - options.spin_world).squaredNorm();
      }
    }
    const double k_free = std::sqrt(k_sq_free / kSeeds);
    const double k_prior = std::sqrt(k_sq_prior / kSeeds);
    std::cout << "[ measured ] " << name << " 0.1 s, RMS error without / with the prior: k "
              << k_free << " / " << k_prior;
    // THEN k's error shrinks (and the spin's, for ceres-drag-magnus)
    EXPECT_LT(k_prior, 0.5 * k_free) << name;
    if (magnus) {
      const double w_free = std::sqrt(w_sq_free / kSeeds);
      const double w_prior = std::sqrt(w_sq_prior / kSeeds);
      std::cout << " 1/m, spin " << w_free << " / " << w_prior << " rad/s";
      EXPECT_LT(w_prior, 0.5 * w_free) << name;
    }
    std::cout << "\n";
  }
}

}  // namespace
}  // namespace intercept::estimation
