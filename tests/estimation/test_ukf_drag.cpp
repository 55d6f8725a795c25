// ukf-drag (square-root UKF) through the public API (make_estimator).

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include <cmath>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include "intercept/estimation/estimator_registry.hpp"
#include "intercept/prediction/predictor.hpp"
#include "intercept/testing/estimator_runs.hpp"
#include "intercept/testing/matchers.hpp"
#include "intercept/testing/statistics.hpp"
#include "intercept/testing/synthetic_track.hpp"

namespace intercept::estimation {
namespace {

using testing::SyntheticTrackOptions;

// ukf-drag's own truth: the estimators' default model (Morrison drag), with
// the white acceleration noise the filter assumes.
SyntheticTrackOptions own_model_track(const EstimatorConfig& config) {
  SyntheticTrackOptions options;
  options.truth = config.common.model;
  options.accel_noise_psd = config.kalman.accel_noise_psd;
  return options;
}

TEST(UkfDrag, AverageNeesInsideTheChiSquareBand) {
  // GIVEN 200 tracks of the filter's own model and noise
  const EstimatorConfig config;
  SyntheticTrackOptions options = own_model_track(config);
  options.duration_s = 0.4;
  constexpr int kRuns = 200;
  const std::vector<double> check_times = {0.1, 0.2, 0.4};
  // WHEN ukf-drag runs on each
  const std::vector<double> average =
      testing::average_pv_nees("ukf-drag", config, options, kRuns, check_times);
  ASSERT_EQ(average.size(), check_times.size());
  // THEN the average [p, v] NEES is inside the 95 % band of chi2(6) over 200 runs
  const testing::ChiSquareBand band = testing::average_chi_square_band(6, kRuns);
  for (std::size_t i = 0; i < check_times.size(); ++i) {
    std::cout << "[ measured ] ukf-drag average NEES at " << check_times[i] << " s: " << average[i]
              << " (band " << band.lower << " .. " << band.upper << ")\n";
    EXPECT_GT(average[i], band.lower) << "t = " << check_times[i];
    EXPECT_LT(average[i], band.upper) << "t = " << check_times[i];
  }
}

TEST(UkfDrag, CovarianceStaysSymmetricPositiveDefiniteOver1e5Updates) {
  // GIVEN 1e5 + 1 samples of one gap-free 500 s flight of the filter's own model
  // (white acceleration noise: not a smooth free flight, so the shared recovery,
  // which would restart on it, is off; this is the filter's own recursion)
  EstimatorConfig config;
  config.common.recovery.enabled = false;
  SyntheticTrackOptions options = own_model_track(config);
  options.duration_s = 500.0;
  options.truth_dt_s = 1e-3;
  options.seed = 6;
  const testing::SyntheticTrack track = testing::make_synthetic_track(options);
  ASSERT_EQ(track.measurements.size(), 100001u);
  // WHEN the filter takes them all
  const auto filter = make_estimator("ukf-drag", config);
  int outliers = 0;
  for (std::size_t i = 0; i < track.measurements.size(); ++i) {
    const UpdateStatus status = filter->update(track.measurements[i]).status;
    if (status == UpdateStatus::kOutlier) {
      ++outliers;
    } else if (i > 0) {
      ASSERT_EQ(status, UpdateStatus::kAccepted) << "update " << i << ": " << to_string(status);
    }
    if (i % 1000 == 0 && i > 0) {
      // THEN the covariance is finite, symmetric and positive definite throughout
      const auto estimate = filter->estimate();
      ASSERT_TRUE(estimate.has_value());
      const Eigen::MatrixXd& P = estimate->covariance;
      ASSERT_TRUE(P.allFinite()) << "update " << i;
      ASSERT_EQ(P, P.transpose()) << "update " << i;
      ASSERT_EQ(Eigen::LLT<Eigen::MatrixXd>(P).info(), Eigen::Success) << "update " << i;
      EXPECT_LT(std::sqrt(P.topLeftCorner(3, 3).diagonal().maxCoeff()), 0.002);
    }
  }
  EXPECT_LT(outliers, 300) << outliers << " outliers";
  const auto estimate = filter->estimate();
  ASSERT_TRUE(estimate.has_value());
  EXPECT_LT((estimate->p_world - track.truth.back().p_world).norm(), 0.01);
  std::cout << "[ measured ] ukf-drag after 1e5 updates: " << outliers << " gated\n";
}

TEST(UkfDrag, PredictionOfATinyCovarianceIsTheLinearisedOne) {
  // GIVEN ukf-drag without process noise, initialised with a tiny covariance at
  // random states (a small spread makes the unscented transform the linear one)
  EstimatorConfig config;
  config.kalman.accel_noise_psd = 0.0;
  config.kalman.initial_velocity_sigma = 1e-3;
  const double substep = config.kalman.max_substep_s;
  const prediction::FlightModel model(config.common.model);
  std::mt19937 rng(77);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    Eigen::Vector3d v_wanted(uniform(rng), uniform(rng), uniform(rng));
    v_wanted *= 12.0 / std::max(v_wanted.norm(), 1e-3);
    Measurement first, second;
    first.t_s = 0.0;
    second.t_s = 0.01;
    second.p_world = Eigen::Vector3d(uniform(rng), uniform(rng), 2.0);
    first.p_world = second.p_world - 0.01 * v_wanted;
    first.R = second.R = Eigen::Matrix3d::Identity() * 1e-10;
    const auto filter = make_estimator("ukf-drag", config);
    filter->update(first);
    filter->update(second);
    const auto prior = filter->estimate();
    ASSERT_TRUE(prior.has_value());

    // Expected: f through the public Predictor (rk4, the filter's sub-step), F by
    // central differences, P' = F P F^T.
    const double dt = 4 * substep;
    prediction::PredictorOptions predictor_options;
    predictor_options.dt_s = substep;
    predictor_options.stop = prediction::StopRule::horizon(dt);
    const prediction::Predictor predictor(model, predictor_options);
    const auto propagate = [&](const Eigen::Matrix<double, 6, 1>& x) {
      prediction::BallState state;
      state.p_world = x.head<3>();
      state.v_world = x.tail<3>();
      const prediction::PathPoint end = predictor.predict(state).final();
      Eigen::Matrix<double, 6, 1> out;
      out << end.p_world, end.v_world;
      return out;
    };
    Eigen::Matrix<double, 6, 1> x0;
    x0 << prior->p_world, prior->v_world;
    Eigen::Matrix<double, 6, 6> F;
    for (int j = 0; j < 6; ++j) {
      const double h = 1e-5 * std::max(1.0, std::abs(x0(j)));
      Eigen::Matrix<double, 6, 1> plus = x0, minus = x0;
      plus(j) += h;
      minus(j) -= h;
      F.col(j) = (propagate(plus) - propagate(minus)) / (2.0 * h);
    }
    const Eigen::Matrix<double, 6, 1> x_expected = propagate(x0);
    const Eigen::Matrix<double, 6, 6> P_expected = F * prior->covariance * F.transpose();

    // WHEN a measurement without information (R = 1e8 m^2) arrives
    Measurement blind;
    blind.t_s = second.t_s + dt;
    blind.p_world = x_expected.head<3>();
    blind.R = Eigen::Matrix3d::Identity() * 1e8;
    ASSERT_EQ(filter->update(blind).status, UpdateStatus::kAccepted);
    const auto posterior = filter->estimate();
    // THEN mean and covariance are those of the linearised rk4 step (the
    // unscented mean adds the second-order term tr(f'' P) / 2, about 1e-8 here)
    Eigen::Matrix<double, 6, 1> x1;
    x1 << posterior->p_world, posterior->v_world;
    EXPECT_VEC_NEAR(x1, x_expected, 1e-7);
    const double scale = P_expected.cwiseAbs().maxCoeff();
    EXPECT_LT((posterior->covariance - P_expected).cwiseAbs().maxCoeff(), 1e-5 * scale)
        << "trial " << trial << "\nukf\n"
        << posterior->covariance << "\nlinearised\n"
        << P_expected;
  }
}

TEST(UkfDrag, AgreesWithEkfDragForAnySigmaPointSpread) {
  // GIVEN the default synthetic track (real ball, k = 0.15) observed for 0.3 s
  SyntheticTrackOptions options;
  options.duration_s = 0.3;
  options.seed = 9;
  const testing::SyntheticTrack track = testing::make_synthetic_track(options);
  const auto ekf = make_estimator("ekf-drag");
  for (const Measurement& m : track.measurements) ekf->update(m);
  const auto reference = ekf->estimate();
  ASSERT_TRUE(reference.has_value());
  Eigen::Matrix<double, 6, 1> x_ekf;
  x_ekf << reference->p_world, reference->v_world;
  const Eigen::VectorXd sigma = reference->covariance.diagonal().cwiseSqrt();
  // WHEN ukf-drag (same model) runs with small, medium and unit alpha
  // (negative and positive zeroth covariance weight: downdate and update)
  for (const double alpha : {0.1, 0.5, 1.0}) {
    EstimatorConfig config;
    config.kalman.ukf_alpha = alpha;
    const auto ukf = make_estimator("ukf-drag", config);
    for (const Measurement& m : track.measurements) {
      ASSERT_TRUE(accepted(ukf->update(m).status)) << "alpha " << alpha;
    }
    const auto estimate = ukf->estimate();
    ASSERT_TRUE(estimate.has_value());
    Eigen::Matrix<double, 6, 1> x_ukf;
    x_ukf << estimate->p_world, estimate->v_world;
    // THEN both agree to a small fraction of the EKF's own standard deviation
    const double worst = ((x_ukf - x_ekf).array() / sigma.array()).abs().maxCoeff();
    std::cout << "[ measured ] ukf-drag alpha " << alpha << " vs ekf-drag: max |diff| / sigma "
              << worst << "\n";
    EXPECT_LT(worst, 0.05) << "alpha " << alpha;
    EXPECT_VEC_NEAR(estimate->covariance.diagonal().cwiseSqrt(), sigma, 0.02 * sigma.maxCoeff());
    // and the truth is within 3 sigma per component
    Eigen::Matrix<double, 6, 1> truth;
    truth << track.truth.back().p_world, track.truth.back().v_world;
    EXPECT_LT(((x_ukf - truth).array() / sigma.array()).abs().maxCoeff(), 3.0);
  }
}

}  // namespace
}  // namespace intercept::estimation
