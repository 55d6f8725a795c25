// fit_trajectory (batch Ceres fit of one free-flight segment) on synthetic
// tracks from the prediction module.

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include <cmath>
#include <iostream>
#include <limits>
#include <span>
#include <vector>

#include "intercept/estimation/trajectory_fit.hpp"
#include "intercept/prediction/error.hpp"
#include "intercept/prediction/predictor.hpp"
#include "intercept/testing/matchers.hpp"
#include "intercept/testing/statistics.hpp"
#include "intercept/testing/synthetic_track.hpp"

namespace intercept::estimation {
namespace {

using testing::SyntheticTrackOptions;

// Horizontal axis perpendicular to the horizontal flight direction: spin about
// it stays perpendicular to the velocity throughout the flight.
Eigen::Vector3d side_axis(const Eigen::Vector3d& v0) {
  return Eigen::Vector3d(-v0.y(), v0.x(), 0.0).normalized();
}

SyntheticTrackOptions spinning_track(std::uint32_t seed) {
  SyntheticTrackOptions options;  // 200 Hz, 2 mm, k = 0.15, v0 = (4, 1, 3)
  options.duration_s = 0.5;
  options.seed = seed;
  options.spin_world = 100.0 * side_axis(options.v0_world);
  return options;
}

TrajectoryFitOptions magnus_options() {
  TrajectoryFitOptions options;
  options.fit_spin = true;
  return options;
}

double sigma(const TrajectoryFitResult& fit, int i) { return std::sqrt(fit.covariance(i, i)); }

// ---------------------------------------------------------------------------
TEST(TrajectoryFit, RecoversStateDragAndSpinOfASpinningBall) {
  // GIVEN a 0.5 s drag + Magnus track (100 rad/s about the side axis)
  const SyntheticTrackOptions options = spinning_track(1);
  const testing::SyntheticTrack track = testing::make_synthetic_track(options);
  // WHEN it is fitted with the spin free, at the first sample's time
  const TrajectoryFitResult fit =
      fit_trajectory(track.measurements, track.measurements.front().t_s, magnus_options());
  // THEN the fit converged with a 10x10 symmetric positive-definite covariance
  ASSERT_TRUE(fit.converged) << fit.message;
  ASSERT_EQ(fit.covariance.rows(), 10);
  EXPECT_VEC_NEAR(fit.covariance, fit.covariance.transpose(), 1e-15);
  EXPECT_EQ(Eigen::LLT<Eigen::MatrixXd>(fit.covariance).info(), Eigen::Success);
  // AND p0, v0, k and the spin are recovered (within 4 sigma and sensible absolute bounds)
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(fit.p_world[i], options.p0_world[i], std::min(4.0 * sigma(fit, i), 0.004));
    EXPECT_NEAR(fit.v_world[i], options.v0_world[i], std::min(4.0 * sigma(fit, 3 + i), 0.05));
  }
  EXPECT_NEAR(fit.drag_k, 0.15, std::min(4.0 * sigma(fit, 6), 0.05 * 0.15));
  const Eigen::Vector3d axis = side_axis(options.v0_world);
  EXPECT_NEAR(fit.spin_world.dot(axis), 100.0, 10.0);
  EXPECT_LT(std::abs(fit.spin_world.dot(axis) - 100.0),
            4.0 * std::sqrt(axis.dot(fit.covariance.block<3, 3>(7, 7) * axis)));
  std::cout << "[ measured ] fit: k " << fit.drag_k << " (sigma " << sigma(fit, 6) << "), spin "
            << fit.spin_world.transpose() << ", rms " << fit.rms_m << " m, " << fit.iterations
            << " iterations\n";
  // AND the residuals are the measurement noise: RMS of 3-D norms ~ sqrt(3) * 2 mm
  ASSERT_EQ(fit.residuals_m.size(), track.measurements.size());
  EXPECT_NEAR(fit.rms_m, std::sqrt(3.0) * 0.002, 0.15 * std::sqrt(3.0) * 0.002);
  EXPECT_LT(fit.max_residual_m, 6.0 * 0.002);
  EXPECT_GE(fit.max_residual_m, fit.rms_m);
  // AND to_estimate() carries it all, ready for the predictor
  const Estimate estimate = fit.to_estimate();
  EXPECT_EQ(estimate.t_s, fit.t_ref_s);
  ASSERT_TRUE(estimate.spin_world.has_value());
  EXPECT_VEC_NEAR(*estimate.spin_world, fit.spin_world, 0.0);
  EXPECT_EQ(estimate.drag_k, fit.drag_k);
  const prediction::Predictor predictor;
  prediction::PredictedPath path;
  EXPECT_EQ(predictor.predict(estimate.to_ball_state(), path), prediction::PredictStatus::kOk);
}

TEST(TrajectoryFit, CovarianceOfKMatchesTheMonteCarloSpread) {
  // GIVEN 50 noisy realisations of the same drag + spin flight
  constexpr int kRuns = 50;
  std::vector<double> k_values;
  std::vector<double> k_sigmas;
  for (int run = 0; run < kRuns; ++run) {
    const testing::SyntheticTrack track =
        testing::make_synthetic_track(spinning_track(100 + static_cast<std::uint32_t>(run)));
    // WHEN each is fitted
    const TrajectoryFitResult fit =
        fit_trajectory(track.measurements, track.measurements.front().t_s, magnus_options());
    ASSERT_TRUE(fit.converged) << "run " << run << ": " << fit.message;
    ASSERT_EQ(fit.covariance.rows(), 10);
    k_values.push_back(fit.drag_k);
    k_sigmas.push_back(sigma(fit, 6));
  }
  // THEN the reported standard deviation of k matches the spread of the fitted
  // k within 25 % (the sample spread of 50 runs is itself uncertain by ~10 %)
  const double spread = testing::standard_deviation(k_values);
  const double reported = testing::mean(k_sigmas);
  std::cout << "[ measured ] fitted k over " << kRuns << " runs: mean " << testing::mean(k_values)
            << ", spread " << spread << ", reported sigma " << reported << "\n";
  EXPECT_NEAR(reported, spread, 0.25 * spread);
  // AND the fit is unbiased: the mean lies within 3 standard errors of the truth
  EXPECT_NEAR(testing::mean(k_values), 0.15, 3.0 * spread / std::sqrt(kRuns));
}

TEST(TrajectoryFit, DragOnlyFitHasNoSpinAndASevenWideCovariance) {
  // GIVEN a track without spin
  SyntheticTrackOptions options;
  options.seed = 2;
  const testing::SyntheticTrack track = testing::make_synthetic_track(options);
  // WHEN it is fitted without spin, at the last sample's time (backwards integration)
  const TrajectoryFitResult fit =
      fit_trajectory(track.measurements, track.measurements.back().t_s, TrajectoryFitOptions{});
  // THEN the state at the end, k and a 7x7 covariance come out, and no spin
  ASSERT_TRUE(fit.converged) << fit.message;
  ASSERT_EQ(fit.covariance.rows(), 7);
  EXPECT_FALSE(fit.spin_fitted);
  EXPECT_FALSE(fit.to_estimate().spin_world.has_value());
  EXPECT_VEC_NEAR(fit.spin_world, Eigen::Vector3d::Zero(), 0.0);
  EXPECT_VEC_NEAR(fit.p_world, track.truth.back().p_world, 0.004);
  EXPECT_VEC_NEAR(fit.v_world, track.truth.back().v_world, 0.05);
  EXPECT_NEAR(fit.drag_k, 0.15, std::min(4.0 * sigma(fit, 6), 0.05 * 0.15));
}

TEST(TrajectoryFit, WarmStartFromAnotherReferenceTimeGivesTheSameTrajectory) {
  // GIVEN a fit at the first sample's time
  const testing::SyntheticTrack track = testing::make_synthetic_track(spinning_track(3));
  const std::span<const Measurement> all(track.measurements);
  const TrajectoryFitResult first = fit_trajectory(all, all.front().t_s, magnus_options());
  ASSERT_TRUE(first.converged);
  // WHEN the same samples are fitted at a mid-flight time, warm-started from it
  const double t_mid = all[50].t_s;
  const TrajectoryFitResult mid = fit_trajectory(all, t_mid, magnus_options(), &first);
  ASSERT_TRUE(mid.converged) << mid.message;
  // THEN both describe the same trajectory: the first fit propagated to t_mid
  // is the mid fit (to a small fraction of a standard deviation)
  prediction::PredictorOptions predictor_options;
  predictor_options.dt_s = 1e-4;
  predictor_options.stop = prediction::StopRule::horizon(t_mid - first.t_ref_s);
  const prediction::Predictor predictor(prediction::FlightModel(magnus_options().model),
                                        predictor_options);
  prediction::BallState start = first.to_estimate().to_ball_state();
  start.covariance.resize(0, 0);
  const prediction::PathPoint end = predictor.predict(start).final();
  EXPECT_VEC_NEAR(mid.p_world, end.p_world, 0.05 * sigma(mid, 0));
  EXPECT_VEC_NEAR(mid.v_world, end.v_world, 0.05 * sigma(mid, 3));
  EXPECT_NEAR(mid.drag_k, first.drag_k, 0.05 * sigma(mid, 6));
  EXPECT_NEAR(mid.rms_m, first.rms_m, 1e-6);
  // AND the warm start needed few iterations
  EXPECT_LE(mid.iterations, 4);
}

TEST(TrajectoryFit, HuberLossLimitsThePullOfOutliers) {
  // GIVEN a track and a copy with three samples off by 5 cm
  const testing::SyntheticTrack track = testing::make_synthetic_track(spinning_track(4));
  std::vector<Measurement> corrupted = track.measurements;
  corrupted[20].p_world.x() += 0.05;
  corrupted[40].p_world.z() -= 0.05;
  corrupted[60].p_world.y() += 0.05;
  const double t0 = track.measurements.front().t_s;
  TrajectoryFitOptions robust = magnus_options();
  TrajectoryFitOptions plain = magnus_options();
  plain.huber_scale_sigma = 0.0;
  // WHEN all are fitted with and without the robust loss
  const TrajectoryFitResult clean = fit_trajectory(track.measurements, t0, robust);
  const TrajectoryFitResult huber = fit_trajectory(corrupted, t0, robust);
  const TrajectoryFitResult least_squares = fit_trajectory(corrupted, t0, plain);
  ASSERT_TRUE(clean.converged && huber.converged && least_squares.converged);
  // THEN the Huber fit moves much less from the clean one than plain least squares
  const double huber_shift = (huber.v_world - clean.v_world).norm();
  const double plain_shift = (least_squares.v_world - clean.v_world).norm();
  std::cout << "[ measured ] v0 shift from 3 outliers: Huber " << huber_shift
            << " m/s, least squares " << plain_shift << " m/s\n";
  EXPECT_LT(huber_shift, 0.5 * plain_shift);
  EXPECT_LT(std::abs(huber.drag_k - clean.drag_k),
            0.5 * std::abs(least_squares.drag_k - clean.drag_k));
  // AND the outliers stand out in the residuals
  EXPECT_NEAR(huber.residuals_m[40].z(), -0.05, 0.01);
}

TEST(TrajectoryFit, NonConvergenceIsFlaggedNotHidden) {
  // GIVEN a single allowed iteration
  const testing::SyntheticTrack track = testing::make_synthetic_track(spinning_track(5));
  TrajectoryFitOptions options = magnus_options();
  options.max_iterations = 1;
  // WHEN fitting
  const TrajectoryFitResult fit =
      fit_trajectory(track.measurements, track.measurements.front().t_s, options);
  // THEN it is reported as not converged, with Ceres' message, and stays finite
  EXPECT_FALSE(fit.converged);
  EXPECT_FALSE(fit.message.empty());
  EXPECT_TRUE(fit.p_world.allFinite() && fit.v_world.allFinite() && std::isfinite(fit.drag_k));
}

TEST(TrajectoryFit, BadInputThrowsNamingTheProblem) {
  const testing::SyntheticTrack track = testing::make_synthetic_track(spinning_track(6));
  const std::span<const Measurement> all(track.measurements);
  const TrajectoryFitOptions options;
  // GIVEN too few samples, a NaN, a repeated time, or an invalid option
  EXPECT_THROW(fit_trajectory(all.first(2), 0.0, options), Error);
  std::vector<Measurement> nan(all.begin(), all.begin() + 10);
  nan[4].p_world.y() = std::numeric_limits<double>::quiet_NaN();
  std::vector<Measurement> repeated(all.begin(), all.begin() + 10);
  repeated[5].t_s = repeated[4].t_s;
  TrajectoryFitOptions bad = options;
  bad.k_prior_sigma = 0.0;
  // THEN each throws intercept::Error whose message names it
  try {
    fit_trajectory(nan, 0.0, options);
    ADD_FAILURE() << "no throw for NaN";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("measurement 4"), std::string::npos) << e.what();
  }
  try {
    fit_trajectory(repeated, 0.0, options);
    ADD_FAILURE() << "no throw for a repeated time";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("measurement 5"), std::string::npos) << e.what();
  }
  try {
    fit_trajectory(all, 0.0, bad);
    ADD_FAILURE() << "no throw for k_prior_sigma = 0";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("k_prior_sigma"), std::string::npos) << e.what();
  }
}

// ---------------------------------------------------------------------------
// Reduced chi-square, covariance scaling and the learned prior (issue 16).

// Fitted [p, v, k, w] of fit_trajectory before the covariance scaling and the
// learned prior existed (main at 085ab2b, printed with %.17g): without a prior
// the estimates must not move by a single bit.
TEST(TrajectoryFit, WithoutAPriorTheEstimatesAreBitForBitThoseBeforeTheScaling) {
  // GIVEN the drag track of seed 7 and the spinning track of seed 8
  SyntheticTrackOptions drag;
  drag.seed = 7;
  SyntheticTrackOptions spin;
  spin.seed = 8;
  spin.spin_world = 100.0 * side_axis(spin.v0_world);
  const testing::SyntheticTrack drag_track = testing::make_synthetic_track(drag);
  const testing::SyntheticTrack spin_track = testing::make_synthetic_track(spin);
  // WHEN fitted with the default options
  const TrajectoryFitResult a = fit_trajectory(
      drag_track.measurements, drag_track.measurements.front().t_s, TrajectoryFitOptions{});
  const TrajectoryFitResult b = fit_trajectory(
      spin_track.measurements, spin_track.measurements.front().t_s, magnus_options());
  // THEN p, v, k and the spin are exactly main's
  const auto expect_exact = [](const TrajectoryFitResult& fit, const std::vector<double>& pinned) {
    for (int i = 0; i < 3; ++i) {
      EXPECT_EQ(fit.p_world[i], pinned[static_cast<std::size_t>(i)]) << "p " << i;
      EXPECT_EQ(fit.v_world[i], pinned[static_cast<std::size_t>(3 + i)]) << "v " << i;
      EXPECT_EQ(fit.spin_world[i], pinned[static_cast<std::size_t>(7 + i)]) << "spin " << i;
    }
    EXPECT_EQ(fit.drag_k, pinned[6]);
  };
  expect_exact(
      a, {-0.00072292058231703113, 0.00013636293924551882, 1.5007437389845473, 4.0033852249695645,
          1.0003786391664222, 2.9977289444692605, 0.15027220594201507, 0.0, 0.0, 0.0});
  expect_exact(b, {0.00013394350773866483, -0.00054178565390310812, 1.5004377380247154,
                   3.9995156268003353, 1.0086967748634357, 2.9966513396166437, 0.15023757620368383,
                   -23.392999353741605, 96.651846136709679, -1.1091895714778355});
}

TEST(TrajectoryFit, ReducedChiSquareIsNearOneWhenRIsRightAndScalesTheCovarianceWhenNot) {
  // GIVEN a spinning track with 2 mm noise, and the same samples whose R claims 1 mm
  const testing::SyntheticTrack track = testing::make_synthetic_track(spinning_track(11));
  std::vector<Measurement> overconfident = track.measurements;
  for (Measurement& m : overconfident) m.R /= 4.0;
  const double t0 = track.measurements.front().t_s;
  TrajectoryFitOptions plain = magnus_options();
  plain.huber_scale_sigma = 0.0;  // chi2 of plain least squares: 4x with R / 4
  TrajectoryFitOptions unscaled = plain;
  unscaled.scale_covariance_by_residual = false;
  // WHEN each is fitted, with and without the scaling
  const TrajectoryFitResult right = fit_trajectory(track.measurements, t0, plain);
  const TrajectoryFitResult wrong = fit_trajectory(overconfident, t0, plain);
  const TrajectoryFitResult wrong_unscaled = fit_trajectory(overconfident, t0, unscaled);
  const TrajectoryFitResult right_unscaled = fit_trajectory(track.measurements, t0, unscaled);
  ASSERT_TRUE(right.converged && wrong.converged && wrong_unscaled.converged);
  ASSERT_EQ(wrong.covariance.rows(), 10);
  ASSERT_EQ(wrong_unscaled.covariance.rows(), 10);
  std::cout << "[ measured ] reduced chi2: R right " << right.reduced_chi2 << ", R / 4 "
            << wrong.reduced_chi2 << " (" << track.measurements.size() << " samples)\n";
  // THEN chi2_red is ~1 with the right R (3N - 10 = 293 dof: sd ~ 0.08) and 4x that with
  // R / 4 (to 1e-3: the priors, which do not scale with R, move the optimum a little)
  EXPECT_NEAR(right.reduced_chi2, 1.0, 0.25);
  EXPECT_NEAR(wrong.reduced_chi2, 4.0 * right.reduced_chi2, 1e-3 * wrong.reduced_chi2);
  // AND the overconfident fit's covariance is its (J^T J)^-1 times chi2_red ...
  EXPECT_VEC_NEAR(wrong.covariance, wrong.reduced_chi2 * wrong_unscaled.covariance,
                  1e-9 * wrong.covariance.cwiseAbs().maxCoeff());
  // ... which is (nearly; the priors do not scale with R) the honest fit's covariance
  EXPECT_NEAR(sigma(wrong, 3) / sigma(right, 3), 1.0, 0.15);
  EXPECT_NEAR(sigma(wrong, 6) / sigma(right, 6), 1.0, 0.15);
  // AND the scaling never shrinks: chi2_red < 1 leaves (J^T J)^-1 as it is
  if (right.reduced_chi2 < 1.0) {
    EXPECT_VEC_NEAR(right.covariance, right_unscaled.covariance, 0.0);
  } else {
    EXPECT_VEC_NEAR(right.covariance, right.reduced_chi2 * right_unscaled.covariance,
                    1e-9 * right.covariance.cwiseAbs().maxCoeff());
  }
  // AND with the Huber loss the chi2 is of the robustified residuals (smaller, > 1)
  const TrajectoryFitResult huber = fit_trajectory(overconfident, t0, magnus_options());
  EXPECT_GT(huber.reduced_chi2, 1.5);
  EXPECT_LT(huber.reduced_chi2, wrong.reduced_chi2);
}

// The prior at the truth of a spinning_track: k = 0.15 and 100 rad/s about the
// side axis, which is e_side of the velocity frame of an in-plane flight.
FlightPrior prior_at_truth(double k_sigma, double spin_sigma) {
  FlightPrior prior;
  prior.model = "drag-magnus";
  prior.mean << 0.15, 0.0, 100.0, 0.0;
  prior.covariance = Eigen::Vector4d(k_sigma * k_sigma, spin_sigma * spin_sigma,
                                     spin_sigma * spin_sigma, spin_sigma * spin_sigma)
                         .asDiagonal();
  return prior;
}

TEST(TrajectoryFit, ATightPriorAtTheTruthShrinksTheKAndSpinErrorsOfAShortFit) {
  // GIVEN 0.1 s of spinning tracks (21 samples: k and spin poorly observed)
  double k_sq_free = 0.0, k_sq_prior = 0.0, w_sq_free = 0.0, w_sq_prior = 0.0;
  constexpr int kSeeds = 6;
  for (int seed = 0; seed < kSeeds; ++seed) {
    SyntheticTrackOptions options = spinning_track(200 + static_cast<std::uint32_t>(seed));
    options.duration_s = 0.1;
    const testing::SyntheticTrack track = testing::make_synthetic_track(options);
    const Eigen::Vector3d w_true = options.spin_world;
    // WHEN fitted without and with a tight prior at the truth
    TrajectoryFitOptions with_prior = magnus_options();
    with_prior.prior = prior_at_truth(0.005, 5.0);
    const double t0 = track.measurements.front().t_s;
    const TrajectoryFitResult free = fit_trajectory(track.measurements, t0, magnus_options());
    const TrajectoryFitResult tight = fit_trajectory(track.measurements, t0, with_prior);
    ASSERT_TRUE(free.converged && tight.converged) << "seed " << seed;
    k_sq_free += std::pow(free.drag_k - 0.15, 2);
    k_sq_prior += std::pow(tight.drag_k - 0.15, 2);
    w_sq_free += (free.spin_world - w_true).squaredNorm();
    w_sq_prior += (tight.spin_world - w_true).squaredNorm();
    // AND the prior's spin is where the fit ends up (the prior dominates 0.1 s)
    EXPECT_LT((tight.spin_world - w_true).norm(), 4.0 * std::sqrt(3.0) * 5.0) << "seed " << seed;
  }
  const double k_rms_free = std::sqrt(k_sq_free / kSeeds);
  const double k_rms_prior = std::sqrt(k_sq_prior / kSeeds);
  const double w_rms_free = std::sqrt(w_sq_free / kSeeds);
  const double w_rms_prior = std::sqrt(w_sq_prior / kSeeds);
  std::cout << "[ measured ] 0.1 s fits, RMS error without / with the prior: k " << k_rms_free
            << " / " << k_rms_prior << " 1/m, spin " << w_rms_free << " / " << w_rms_prior
            << " rad/s\n";
  // THEN both errors shrink, by a wide margin
  EXPECT_LT(k_rms_prior, 0.5 * k_rms_free);
  EXPECT_LT(w_rms_prior, 0.5 * w_rms_free);
}

TEST(TrajectoryFit, ADragFitUsesOnlyThePriorsKMarginal) {
  // GIVEN a drag-magnus prior with a k-spin correlation and a far-off spin mean
  FlightPrior prior = prior_at_truth(0.02, 50.0);
  prior.mean[3] = 400.0;
  prior.covariance(0, 2) = prior.covariance(2, 0) = 0.5 * 0.02 * 50.0;
  SyntheticTrackOptions options;
  options.seed = 12;
  options.duration_s = 0.15;
  const testing::SyntheticTrack track = testing::make_synthetic_track(options);
  // WHEN a drag-only fit takes it, and another takes k_prior = its k marginal
  TrajectoryFitOptions learned;
  learned.prior = prior;
  TrajectoryFitOptions marginal;
  marginal.k_prior_mean = prior.mean[0];
  marginal.k_prior_sigma = std::sqrt(prior.covariance(0, 0));
  const double t0 = track.measurements.front().t_s;
  const TrajectoryFitResult a = fit_trajectory(track.measurements, t0, learned);
  const TrajectoryFitResult b = fit_trajectory(track.measurements, t0, marginal);
  // THEN the two fits are the same
  ASSERT_TRUE(a.converged && b.converged);
  EXPECT_VEC_NEAR(a.p_world, b.p_world, 1e-12);
  EXPECT_VEC_NEAR(a.v_world, b.v_world, 1e-12);
  EXPECT_NEAR(a.drag_k, b.drag_k, 1e-12);
  EXPECT_VEC_NEAR(a.covariance, b.covariance, 1e-15);
  // AND an invalid prior is refused naming it
  TrajectoryFitOptions bad;
  bad.prior = prior;
  bad.prior->covariance(0, 0) = -1.0;
  try {
    fit_trajectory(track.measurements, t0, bad);
    ADD_FAILURE() << "no throw for a prior whose covariance is not positive definite";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("covariance"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace intercept::estimation
