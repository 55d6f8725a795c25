// ekf-ballistic, ekf-drag, ekf-drag-k, ekf-drag-magnus through the public API (make_estimator),
// driven by synthetic tracks from the prediction module.

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include "intercept/estimation/estimator_registry.hpp"
#include "intercept/estimation/flight_prior.hpp"
#include "intercept/prediction/predictor.hpp"
#include "intercept/testing/estimator_runs.hpp"
#include "intercept/testing/matchers.hpp"
#include "intercept/testing/statistics.hpp"
#include "intercept/testing/synthetic_track.hpp"

namespace intercept::estimation {
namespace {

// The filters' own model: one white-acceleration PSD for every filter (so
// ekf-drag-magnus's own spin_accel_noise_psd is set to it) and the shared
// recovery off (a white-acceleration truth is not a smooth free flight; these
// tests check the filters' own recursion).
EstimatorConfig own_model_config() {
  EstimatorConfig config;
  config.kalman.spin_accel_noise_psd = config.kalman.accel_noise_psd;
  config.common.recovery.enabled = false;
  return config;
}

// "ekf-drag" -> "ekf_drag" (test names allow no dashes).
std::string readable_test_name(const ::testing::TestParamInfo<std::string>& param_info) {
  std::string name = param_info.param;
  for (char& c : name) {
    if (c == '-') c = '_';
  }
  return name;
}

using testing::SyntheticTrackOptions;

// The truth model each filter assumes: gravity only, Morrison drag, or a constant k
// (ekf-drag-magnus: a constant k and the spin of own_truth_spin).
prediction::FlightModel::Options own_truth_model(const std::string& name) {
  prediction::FlightModel::Options truth;  // Morrison, the estimators' default model
  if (name == "ekf-ballistic") truth.drag = prediction::DragModel::direct_k(0.0);
  if (name == "ekf-drag-k" || name == "ekf-drag-magnus") {
    truth.drag = prediction::DragModel::direct_k(0.15);
  }
  return truth;
}

// A spin of the size the filter's prior allows (about one sigma per axis).
Eigen::Vector3d own_truth_spin(const std::string& name) {
  return name == "ekf-drag-magnus" ? Eigen::Vector3d(30.0, -50.0, 40.0)
                                   : Eigen::Vector3d::Zero().eval();
}

// The estimate as the state vector [p, v, k?, w?] of its covariance's layout.
Eigen::VectorXd state_vector(const Estimate& estimate) {
  const auto n = estimate.covariance.rows();
  Eigen::VectorXd x(n);
  x.head<3>() = estimate.p_world;
  x.segment<3>(3) = estimate.v_world;
  if (n >= 7) x(6) = *estimate.drag_k;
  if (n == 10) x.tail<3>() = *estimate.spin_world;
  return x;
}

// ---------------------------------------------------------------------------
TEST(EkfDragK, RecoversDragParameterWithinFivePercentAfterPointThreeSeconds) {
  // GIVEN the default synthetic tracks (200 Hz, 2 mm, true k = 0.15, no spin)
  // for 20 seeds, and ekf-drag-k told the truth about its process noise: the
  // synthetic truth has no random acceleration (accel_noise_psd = 0). With the
  // default 0.5 m^2/s^3 the white noise absorbs most of the drag signal and k
  // stays near its prior (measured: -14 % on average).
  EstimatorConfig config;
  config.kalman.accel_noise_psd = 0.0;
  std::vector<double> relative_errors;
  double squared_sum = 0.0;
  for (std::uint32_t seed = 1; seed <= 20; ++seed) {
    SyntheticTrackOptions options;
    options.duration_s = 0.3;
    options.seed = seed;
    const testing::SyntheticTrack track = testing::make_synthetic_track(options);
    // WHEN ekf-drag-k has seen 0.3 s of the track
    const auto filter = make_estimator("ekf-drag-k", config);
    for (const Measurement& m : track.measurements) filter->update(m);
    const auto estimate = filter->estimate();
    ASSERT_TRUE(estimate.has_value());
    ASSERT_TRUE(estimate->drag_k.has_value());
    ASSERT_NEAR(estimate->t_s, 0.3, 1e-9);
    const double error = *estimate->drag_k - 0.15;
    relative_errors.push_back(error / 0.15);
    squared_sum += error * error;
    // THEN each seed's k lies within 3 of the filter's own standard deviations
    EXPECT_LT(std::abs(error), 3.0 * std::sqrt(estimate->covariance(6, 6))) << "seed " << seed;
  }
  // AND k is recovered within 5 %: RMS relative error over the seeds below 5 %,
  // with a bias well below that. (Per seed 5 % is not attainable: 0.3 s of 2 mm
  // data carry sigma_k / k = 3.3 %, the filter's own figure, so about one seed
  // in eight lies beyond 5 % for any unbiased estimator.)
  const double rms = std::sqrt(squared_sum / relative_errors.size()) / 0.15;
  const double bias = testing::mean(relative_errors);
  std::cout << "[ measured ] ekf-drag-k (k - 0.15) / 0.15 after 0.3 s over 20 seeds: RMS " << rms
            << ", mean " << bias << ", largest |error| "
            << std::abs(
                   *std::max_element(relative_errors.begin(), relative_errors.end(),
                                     [](double a, double b) { return std::abs(a) < std::abs(b); }))
            << "\n";
  EXPECT_LT(rms, 0.05);
  EXPECT_LT(std::abs(bias), 0.02);
}

TEST(EkfDragK, DragParameterStaysNonNegativeOnADragFreeTruth) {
  // GIVEN drag-free throws (k = 0: half of the unconstrained estimates would be < 0)
  EstimatorConfig config;
  config.kalman.accel_noise_psd = 0.0;
  const prediction::Predictor predictor(prediction::FlightModel(), [] {
    prediction::PredictorOptions o;
    o.stop = prediction::StopRule::horizon(0.1);
    return o;
  }());
  int at_zero = 0;  // estimates with k on the bound, over every update of every seed
  int estimates = 0;
  for (std::uint32_t seed = 1; seed <= 10; ++seed) {
    SyntheticTrackOptions options;
    options.truth.drag = prediction::DragModel::direct_k(0.0);
    options.duration_s = 0.5;
    options.seed = seed;
    const testing::SyntheticTrack track = testing::make_synthetic_track(options);
    // WHEN ekf-drag-k follows them
    const auto filter = make_estimator("ekf-drag-k", config);
    for (const Measurement& m : track.measurements) {
      filter->update(m);
      const auto estimate = filter->estimate();
      if (!estimate) continue;
      // THEN k never goes negative, and every estimate is one the predictor takes
      ASSERT_GE(*estimate->drag_k, 0.0) << "seed " << seed << " t " << m.t_s;
      ++estimates;
      at_zero += *estimate->drag_k == 0.0 ? 1 : 0;
      prediction::PredictedPath path;
      ASSERT_EQ(predictor.predict(estimate->to_ball_state(), path), prediction::PredictStatus::kOk);
    }
    const double k = *filter->estimate()->drag_k;
    // AND it ends near the true 0
    EXPECT_LT(k, 0.01) << "seed " << seed;
  }
  // (Counting only the final estimates, GCC's build had some at 0 and clang's none.)
  std::cout << "[ measured ] ekf-drag-k on drag-free throws: " << at_zero << " of " << estimates
            << " estimates with k on the bound 0\n";
  EXPECT_GT(at_zero, 0) << "the constraint was never active: the test proves nothing";
}

// ---------------------------------------------------------------------------
// ekf-drag-magnus: spin about the horizontal axis perpendicular to a brisk
// throw (the observable component: it stays perpendicular to v all along).
SyntheticTrackOptions spinning_throw(std::uint32_t seed, double spin_rad_s) {
  SyntheticTrackOptions options;
  options.v0_world = Eigen::Vector3d(7.0, 2.0, 4.0);
  options.duration_s = 0.3;
  options.seed = seed;
  const Eigen::Vector3d side =
      Eigen::Vector3d(-options.v0_world.y(), options.v0_world.x(), 0.0).normalized();
  options.spin_world = spin_rad_s * side;
  return options;
}

TEST(EkfDragMagnus, RecoversSpinPerpendicularToTheFlight) {
  // GIVEN 0.3 s tracks (200 Hz, 2 mm) of a 8.3 m/s throw with 100 rad/s of side spin, k = 0.15,
  // and the filter told the truth has no random acceleration or spin drift
  EstimatorConfig config;
  config.kalman.accel_noise_psd = 0.0;
  config.kalman.spin_noise_psd = 0.0;
  for (std::uint32_t seed = 1; seed <= 5; ++seed) {
    const SyntheticTrackOptions options = spinning_throw(seed, 100.0);
    const Eigen::Vector3d axis = options.spin_world.normalized();
    const testing::SyntheticTrack track = testing::make_synthetic_track(options);
    // WHEN ekf-drag-magnus has seen them
    const auto filter = make_estimator("ekf-drag-magnus", config);
    for (const Measurement& m : track.measurements) filter->update(m);
    const auto estimate = filter->estimate();
    ASSERT_TRUE(estimate.has_value());
    ASSERT_TRUE(estimate->spin_world.has_value());
    ASSERT_EQ(estimate->covariance.rows(), 10);
    // THEN the side spin is within 10 % and 4 sigma of the truth, and k within 10 %
    const double spin = estimate->spin_world->dot(axis);
    const double sigma = std::sqrt(axis.dot(estimate->covariance.block<3, 3>(7, 7) * axis));
    std::cout << "[ measured ] ekf-drag-magnus seed " << seed << ": side spin " << spin
              << " rad/s (sigma " << sigma << "), k " << *estimate->drag_k << "\n";
    EXPECT_NEAR(spin, 100.0, 10.0) << "seed " << seed;
    EXPECT_LT(std::abs(spin - 100.0), 4.0 * sigma) << "seed " << seed;
    EXPECT_NEAR(*estimate->drag_k, 0.15, 0.1 * 0.15) << "seed " << seed;
  }
}

TEST(EkfDragMagnus, PredictsASpinningBallBetterThanEkfDragK) {
  // GIVEN 0.3 s of a throw with 60 rad/s of side spin, and its truth 0.4 s later
  double magnus_error = 0.0, drag_k_error = 0.0;
  for (std::uint32_t seed = 1; seed <= 10; ++seed) {
    SyntheticTrackOptions options = spinning_throw(seed, 60.0);
    options.duration_s = 0.7;
    const testing::SyntheticTrack track = testing::make_synthetic_track(options);
    const std::size_t observed = 60;  // t = 0.3 s
    const prediction::PathPoint& later = track.truth.back();
    for (const std::string name : {"ekf-drag-magnus", "ekf-drag-k"}) {
      // WHEN each filter has seen 0.3 s and predicts to the end of the track with its own k and w
      const auto filter = make_estimator(name);
      for (std::size_t i = 0; i <= observed; ++i) filter->update(track.measurements[i]);
      const auto estimate = filter->estimate();
      ASSERT_TRUE(estimate.has_value()) << name;
      prediction::PredictorOptions predictor_options;
      predictor_options.integrator = prediction::IntegratorKind::kRk4;
      predictor_options.stop = prediction::StopRule::horizon(later.t_s - estimate->t_s);
      const prediction::Predictor predictor(prediction::FlightModel(EstimatorConfig{}.common.model),
                                            predictor_options);
      prediction::BallState state = estimate->to_ball_state();
      state.covariance.resize(0, 0);
      const double error = (predictor.predict(state).final().p_world - later.p_world).norm();
      (name == "ekf-drag-k" ? drag_k_error : magnus_error) += error / 10.0;
    }
  }
  // THEN modelling the spin at least halves the mean prediction error
  std::cout << "[ measured ] mean error 0.4 s ahead of a 60 rad/s spinning throw: ekf-drag-magnus "
            << magnus_error << " m, ekf-drag-k " << drag_k_error << " m\n";
  EXPECT_LT(magnus_error, 0.5 * drag_k_error);
}

// ---------------------------------------------------------------------------
// Consistency: average NEES over 200 Monte-Carlo runs of the filter's own
// model and noise inside the two-sided 95 % chi-square band.
class EkfConsistency : public ::testing::TestWithParam<std::string> {};

TEST_P(EkfConsistency, AverageNeesInsideTheChiSquareBand) {
  const std::string name = GetParam();
  // GIVEN tracks whose truth is the filter's own model driven by the white
  // acceleration noise it assumes, measured with the R it is given
  const EstimatorConfig config = own_model_config();
  SyntheticTrackOptions options;
  options.truth = own_truth_model(name);
  options.spin_world = own_truth_spin(name);
  options.accel_noise_psd = config.kalman.accel_noise_psd;
  options.duration_s = 0.4;
  constexpr int kRuns = 200;
  const std::vector<double> check_times = {0.1, 0.2, 0.4};
  // WHEN the filter runs on 200 of them
  const std::vector<double> average =
      testing::average_pv_nees(name, config, options, kRuns, check_times);
  ASSERT_EQ(average.size(), check_times.size());
  // THEN the average [p, v] NEES lies in the band of chi2(6) averaged over 200
  // runs, at a family-wise 95 %: 12 checks (4 filters x 3 times), so each at
  // 1 - 0.05 / 12 (Bonferroni; at 95 % each, 12 checks of a consistent filter
  // would fail about 46 % of the time)
  const testing::ChiSquareBand band = testing::average_chi_square_band(6, kRuns, 0.05 / 12.0);
  for (std::size_t i = 0; i < check_times.size(); ++i) {
    std::cout << "[ measured ] " << name << " average NEES at " << check_times[i]
              << " s: " << average[i] << " (band " << band.lower << " .. " << band.upper << ")\n";
    EXPECT_GT(average[i], band.lower) << "t = " << check_times[i];
    EXPECT_LT(average[i], band.upper) << "t = " << check_times[i];
  }
}

INSTANTIATE_TEST_SUITE_P(OwnModel, EkfConsistency,
                         ::testing::Values("ekf-ballistic", "ekf-drag", "ekf-drag-k",
                                           "ekf-drag-magnus"),
                         readable_test_name);

// ---------------------------------------------------------------------------
// The linearisation: after a measurement with an enormous R (it carries no
// information), the filter's state and covariance must be the prediction
// x' = f(x), P' = F P F^T + Q with f the rk4 flight step and F its Jacobian.
// Here f comes from the public Predictor (rk4, the filter's sub-step) and F
// from central finite differences of it, over random and tiny states.
class EkfLinearisation : public ::testing::TestWithParam<std::string> {};

TEST_P(EkfLinearisation, PredictionMatchesFiniteDifferencesOfTheRk4Step) {
  const std::string name = GetParam();
  const EstimatorConfig config = own_model_config();
  const double substep = config.kalman.max_substep_s;
  const double q = config.kalman.accel_noise_psd;
  prediction::FlightModel::Options model_options = config.common.model;
  if (name == "ekf-ballistic") model_options.drag = prediction::DragModel::direct_k(0.0);
  const prediction::FlightModel model(model_options);

  std::mt19937 rng(2024);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  std::uniform_int_distribution<int> steps_of(1, 12);
  for (int trial = 0; trial < 60; ++trial) {
    // GIVEN a filter initialised (two points, tiny R) at a random state;
    // every tenth trial nearly at rest (the Stokes end of the drag law)
    Eigen::Vector3d v_wanted(uniform(rng), uniform(rng), uniform(rng));
    v_wanted *= (trial % 10 == 0 ? 0.02 : 15.0) / std::max(v_wanted.norm(), 1e-3);
    Measurement first, second;
    first.t_s = 1.0;
    second.t_s = 1.01;
    second.p_world = Eigen::Vector3d(uniform(rng), uniform(rng), 2.0 + uniform(rng));
    first.p_world = second.p_world - 0.01 * v_wanted;
    first.R = second.R = Eigen::Matrix3d::Identity() * 1e-10;
    const auto filter = make_estimator(name, config);
    filter->update(first);
    filter->update(second);
    const auto prior = filter->estimate();
    ASSERT_TRUE(prior.has_value());
    const int n = static_cast<int>(prior->covariance.rows());

    // The expected prediction through the public Predictor.
    const double dt = steps_of(rng) * substep;
    prediction::PredictorOptions predictor_options;
    predictor_options.integrator = prediction::IntegratorKind::kRk4;
    predictor_options.dt_s = substep;
    predictor_options.stop = prediction::StopRule::horizon(dt);
    const prediction::Predictor predictor(model, predictor_options);
    const auto propagate = [&](const Eigen::VectorXd& x) {
      prediction::BallState state;
      state.p_world = x.head<3>();
      state.v_world = x.segment<3>(3);
      if (n >= 7) state.drag_k = x(6);
      if (n == 10) state.spin_world = x.tail<3>();
      const prediction::PathPoint end = predictor.predict(state).final();
      Eigen::VectorXd out = x;
      out.head<3>() = end.p_world;
      out.segment<3>(3) = end.v_world;
      return out;
    };
    Eigen::VectorXd x0 = state_vector(*prior);
    const Eigen::VectorXd x_expected = propagate(x0);
    Eigen::MatrixXd F(n, n);
    for (int j = 0; j < n; ++j) {
      const double h = 1e-5 * std::max(1.0, std::abs(x0(j)));
      Eigen::VectorXd plus = x0, minus = x0;
      plus(j) += h;
      minus(j) -= h;
      F.col(j) = (propagate(plus) - propagate(minus)) / (2.0 * h);
    }
    Eigen::MatrixXd P_expected = F * prior->covariance * F.transpose();
    for (int i = 0; i < 3; ++i) {
      P_expected(i, i) += q * dt * dt * dt / 3.0;
      P_expected(i, i + 3) += q * dt * dt / 2.0;
      P_expected(i + 3, i) += q * dt * dt / 2.0;
      P_expected(i + 3, i + 3) += q * dt;
    }
    if (n >= 7) P_expected(6, 6) += config.kalman.k_noise_psd * dt;
    if (n == 10) {
      P_expected.bottomRightCorner<3, 3>().diagonal().array() += config.kalman.spin_noise_psd * dt;
    }

    // WHEN a measurement without information arrives dt later
    Measurement blind;
    blind.t_s = second.t_s + dt;
    blind.p_world = x_expected.head<3>() + Eigen::Vector3d(0.3, -0.2, 0.1);
    blind.R = Eigen::Matrix3d::Identity() * 1e8;
    ASSERT_EQ(filter->update(blind).status, UpdateStatus::kAccepted);
    const auto posterior = filter->estimate();
    ASSERT_TRUE(posterior.has_value());

    // THEN mean and covariance are the finite-difference prediction
    const Eigen::VectorXd x1 = state_vector(*posterior);
    EXPECT_VEC_NEAR(x1, x_expected, 1e-7) << name << " trial " << trial << " dt " << dt;
    const double scale = P_expected.cwiseAbs().maxCoeff();
    EXPECT_LT((posterior->covariance - P_expected).cwiseAbs().maxCoeff(), 1e-6 * scale)
        << name << " trial " << trial << "\nfilter\n"
        << posterior->covariance << "\nfinite differences\n"
        << P_expected;
  }
}

INSTANTIATE_TEST_SUITE_P(AllEkfs, EkfLinearisation,
                         ::testing::Values("ekf-ballistic", "ekf-drag", "ekf-drag-k",
                                           "ekf-drag-magnus"),
                         readable_test_name);

// ---------------------------------------------------------------------------
// Long runs: 1e5 consecutive accepted-or-gated updates (500 s of a ball that
// never lands, the filter's own model and noise), covariance checked every
// 1000 updates and at the end.
class FilterLongRun : public ::testing::TestWithParam<std::string> {};

TEST_P(FilterLongRun, CovarianceStaysSymmetricPositiveDefiniteOver1e5Updates) {
  const std::string name = GetParam();
  // The truth below carries the filters' white acceleration noise: not a smooth
  // free flight, so the shared recovery (which would restart on it) is off;
  // this is the filter's own recursion.
  const EstimatorConfig config = own_model_config();
  // GIVEN 1e5 + 1 samples of one gap-free flight
  SyntheticTrackOptions options;
  options.truth = own_truth_model(name);
  options.spin_world = own_truth_spin(name);
  options.accel_noise_psd = config.kalman.accel_noise_psd;
  options.duration_s = 500.0;
  options.truth_dt_s = 1e-3;
  options.seed = 5;
  const testing::SyntheticTrack track = testing::make_synthetic_track(options);
  ASSERT_EQ(track.measurements.size(), 100001u);
  // WHEN the filter takes them all
  const auto filter = make_estimator(name, config);
  int outliers = 0;
  int checks = 0;
  for (std::size_t i = 0; i < track.measurements.size(); ++i) {
    const UpdateStatus status = filter->update(track.measurements[i]).status;
    if (status == UpdateStatus::kOutlier) {
      ++outliers;
    } else if (i > 0) {
      ASSERT_EQ(status, UpdateStatus::kAccepted) << "update " << i << ": " << to_string(status);
    }
    if (i % 1000 == 0 && i > 0) {
      // THEN the covariance is finite, exactly symmetric and positive definite throughout
      const auto estimate = filter->estimate();
      ASSERT_TRUE(estimate.has_value());
      const Eigen::MatrixXd& P = estimate->covariance;
      ASSERT_TRUE(P.allFinite()) << "update " << i;
      ASSERT_EQ(P, P.transpose()) << "update " << i;
      const Eigen::LLT<Eigen::MatrixXd> llt(P);
      ASSERT_EQ(llt.info(), Eigen::Success) << "update " << i << "\n" << P;
      // and stays a sensible steady state: position better than the 2 mm noise
      EXPECT_LT(std::sqrt(P.topLeftCorner(3, 3).diagonal().maxCoeff()), 0.002);
      ++checks;
    }
  }
  EXPECT_EQ(checks, 100);
  // AND the gate only dropped about its 0.1 % false-alarm rate
  EXPECT_LT(outliers, 300) << outliers << " outliers";
  const auto estimate = filter->estimate();
  ASSERT_TRUE(estimate.has_value());
  const std::size_t last = track.measurements.size() - 1;
  EXPECT_NEAR(estimate->t_s, track.truth[last].t_s, 1e-9);
  EXPECT_LT((estimate->p_world - track.truth[last].p_world).norm(), 0.01);
  std::cout << "[ measured ] " << name << " after 1e5 updates: " << outliers << " gated, |v err| "
            << (estimate->v_world - track.truth[last].v_world).norm() << " m/s\n";
}

INSTANTIATE_TEST_SUITE_P(AllEkfs, FilterLongRun,
                         ::testing::Values("ekf-ballistic", "ekf-drag", "ekf-drag-k",
                                           "ekf-drag-magnus"),
                         readable_test_name);

// ---------------------------------------------------------------------------
TEST(RecursiveEstimators, EstimateGoesStraightIntoThePredictor) {
  // GIVEN 0.2 s of the default synthetic track (true k = 0.15) and its truth 0.15 s later
  SyntheticTrackOptions options;
  options.duration_s = 0.35;
  options.seed = 3;
  const testing::SyntheticTrack track = testing::make_synthetic_track(options);
  const std::size_t observed = 40;  // t = 0.2 s
  const prediction::PathPoint& truth_later = track.truth.back();
  const prediction::Predictor predictor(prediction::FlightModel(), [] {
    prediction::PredictorOptions o;
    o.stop = prediction::StopRule::horizon(0.15);
    return o;
  }());
  for (const std::string name :
       {"paper-queue", "ekf-ballistic", "ekf-drag", "ekf-drag-k", "ekf-drag-magnus", "ukf-drag"}) {
    const auto estimator = make_estimator(name);
    for (std::size_t i = 0; i <= observed; ++i) estimator->update(track.measurements[i]);
    const auto estimate = estimator->estimate();
    ASSERT_TRUE(estimate.has_value()) << name;
    // WHEN its estimate is handed to the predictor
    prediction::PredictedPath path;
    ASSERT_EQ(predictor.predict(estimate->to_ball_state(), path), prediction::PredictStatus::kOk)
        << name;
    // THEN the prediction lands near the truth: the filters' velocity sigma is
    // about 0.1 m/s with the default process noise, i.e. about 2.5 cm (3-D)
    // after 0.15 s; the five-sample regression is noisier.
    EXPECT_NEAR(path.final().t_s, truth_later.t_s, 1e-9) << name;
    const Eigen::Vector3d error = path.final().p_world - truth_later.p_world;
    std::cout << "[ measured ] " << name << " 0.15 s prediction error " << error.norm() << " m\n";
    EXPECT_LT(error.norm(), name == "paper-queue" ? 0.10 : 0.05) << name;
    if (name == "paper-queue") {
      EXPECT_EQ(path.final_covariance.size(), 0);
      continue;
    }
    // AND, for the filters, inside the propagated covariance (99.9 % of chi2(3))
    ASSERT_EQ(path.final_covariance.rows(), estimate->covariance.rows()) << name;
    ASSERT_TRUE(path.final_covariance.allFinite()) << name;
    const Eigen::LLT<Eigen::MatrixXd> llt(path.final_covariance);
    ASSERT_EQ(llt.info(), Eigen::Success) << name;
    const Eigen::Matrix3d P_position = path.final_covariance.topLeftCorner(3, 3);
    EXPECT_LT(error.dot(P_position.ldlt().solve(error)), 16.27) << name;
  }
}

// ---------------------------------------------------------------------------
TEST(KalmanFilters, NonPositiveDefiniteMeasurementCovarianceIsRefusedAndKeepsTheState) {
  SyntheticTrackOptions options;
  options.duration_s = 0.2;
  const testing::SyntheticTrack track = testing::make_synthetic_track(options);
  for (const std::string name :
       {"ekf-ballistic", "ekf-drag", "ekf-drag-k", "ekf-drag-magnus", "ukf-drag"}) {
    // GIVEN a filter and its twin after 20 samples
    const auto subject = make_estimator(name);
    const auto twin = make_estimator(name);
    for (std::size_t i = 0; i < 20; ++i) {
      subject->update(track.measurements[i]);
      twin->update(track.measurements[i]);
    }
    // WHEN a measurement claims a negative-definite R (finite, but no covariance)
    Measurement broken = track.measurements[20];
    broken.R = -Eigen::Matrix3d::Identity();
    // THEN it is refused as not admissible (is_admissible) and nothing changed
    EXPECT_FALSE(is_admissible(broken));
    EXPECT_EQ(subject->update(broken).status, UpdateStatus::kNotFinite) << name;
    EXPECT_TRUE(testing::identical(subject->estimate(), twin->estimate())) << name;
    for (std::size_t i = 20; i < track.measurements.size(); ++i) {
      EXPECT_EQ(subject->update(track.measurements[i]).status,
                twin->update(track.measurements[i]).status);
    }
    EXPECT_TRUE(testing::identical(subject->estimate(), twin->estimate())) << name;
  }
}

TEST(KalmanFilters, NormalisedInnovationSquaredAveragesThreeOnTheOwnModel) {
  // GIVEN 50 tracks of ekf-drag's own model and noise
  const EstimatorConfig config;
  SyntheticTrackOptions options;
  options.truth = own_truth_model("ekf-drag");
  options.accel_noise_psd = config.kalman.accel_noise_psd;
  options.duration_s = 0.4;
  double sum = 0.0;
  int count = 0;
  for (std::uint32_t seed = 1000; seed < 1050; ++seed) {
    options.seed = seed;
    const testing::SyntheticTrack track = testing::make_synthetic_track(options);
    const auto filter = make_estimator("ekf-drag", config);
    for (std::size_t i = 0; i < track.measurements.size(); ++i) {
      const UpdateResult result = filter->update(track.measurements[i]);
      // WHEN the innovations after a short settling (20 samples) are collected
      if (i >= 20 && result.status == UpdateStatus::kAccepted) {
        EXPECT_EQ(result.gate, config.common.gate_chi2);
        sum += result.innovation_nis;
        ++count;
      }
    }
  }
  // THEN their NIS averages to the 3 of chi2(3), inside the 95 % band
  const testing::ChiSquareBand band = testing::average_chi_square_band(3, count);
  const double average = sum / count;
  std::cout << "[ measured ] ekf-drag average NIS " << average << " over " << count
            << " innovations (band " << band.lower << " .. " << band.upper << ")\n";
  EXPECT_GT(average, band.lower);
  EXPECT_LT(average, band.upper);
}

// ---------------------------------------------------------------------------
// The learned prior (EstimatorConfig::prior) in ekf-drag-k and ekf-drag-magnus.

// A sidespin throw (100 rad/s about z, truth k = 0.15) of duration_s.
SyntheticTrackOptions sidespin_throw(std::uint32_t seed, double duration_s) {
  SyntheticTrackOptions options;
  options.spin_world = Eigen::Vector3d(0.0, 0.0, 100.0);
  options.duration_s = duration_s;
  options.seed = seed;
  return options;
}

TEST(EkfLearnedPrior, WithoutAPriorTheFiltersGiveTheValuesPinnedBeforeThePriorExisted) {
  // GIVEN a sidespin throw (seed 7, 0.3 s) and the default configuration (no prior)
  const testing::SyntheticTrack track = testing::make_synthetic_track(sidespin_throw(7, 0.3));
  // (values printed with %.17g by this test on the code before the learned prior)
  struct Pinned {
    std::string name;
    Eigen::Vector3d p, v;
    double k, P66;
    Eigen::Vector3d w;
  };
  const std::vector<Pinned> pinned = {
      {"ekf-drag-k",
       {1.0631353464496036, 0.36263870600235915, 1.9012625379431072},
       {3.1618371840938235, 1.3667346615101428, -0.19094749728414639},
       0.13799066736041252,
       0.00094171114878919984,
       Eigen::Vector3d::Zero()},
      {"ekf-drag-magnus",
       {1.0632573821342068, 0.36297457825240381, 1.9008512927371131},
       {3.1591308126997073, 1.3985470734746552, -0.21155832447158651},
       0.14329748516218527,
       0.00031116703518824408,
       {-5.0688623627399991, -0.8562529726956094, 87.773587036793941}}};
  for (const Pinned& expected : pinned) {
    // WHEN the filter sees the whole throw
    const auto filter = make_estimator(expected.name);
    for (const Measurement& m : track.measurements) filter->update(m);
    const std::optional<Estimate> estimate = filter->estimate();
    ASSERT_TRUE(estimate.has_value()) << expected.name;
    // THEN its estimate is bit for bit the pinned one
    for (int i = 0; i < 3; ++i) {
      EXPECT_EQ(estimate->p_world[i], expected.p[i]) << expected.name << " p" << i;
      EXPECT_EQ(estimate->v_world[i], expected.v[i]) << expected.name << " v" << i;
    }
    EXPECT_EQ(*estimate->drag_k, expected.k) << expected.name;
    EXPECT_EQ(estimate->covariance(6, 6), expected.P66) << expected.name;
    if (expected.name == "ekf-drag-magnus") {
      ASSERT_TRUE(estimate->spin_world.has_value());
      for (int i = 0; i < 3; ++i) EXPECT_EQ((*estimate->spin_world)[i], expected.w[i]) << "w" << i;
    }
  }
}

// A drag-magnus prior with the given k and velocity-frame spin means, diagonal
// covariance (k sigma, spin sigma) and a k-spin correlation on spin_side.
FlightPrior make_prior(double k, const Eigen::Vector3d& spin_v_frame, double k_sigma,
                       double spin_sigma, double k_side_correlation = 0.0) {
  FlightPrior prior;
  prior.model = "drag-magnus";
  prior.mean << k, spin_v_frame;
  prior.covariance = Eigen::Vector4d(k_sigma * k_sigma, spin_sigma * spin_sigma,
                                     spin_sigma * spin_sigma, spin_sigma * spin_sigma)
                         .asDiagonal();
  prior.covariance(0, 2) = prior.covariance(2, 0) = k_side_correlation * k_sigma * spin_sigma;
  prior.validate();
  return prior;
}

TEST(EkfLearnedPrior, EkfDragKStartsFromThePriorsKMarginal) {
  // GIVEN a prior whose k (0.4, far from k_initial and the truth's 0.15) is nearly certain
  const testing::SyntheticTrack track = testing::make_synthetic_track(sidespin_throw(3, 0.2));
  EstimatorConfig config;
  config.prior = make_prior(0.4, Eigen::Vector3d(1.0, 2.0, 3.0), 1e-4, 20.0, 0.5);
  const auto filter = make_estimator("ekf-drag-k", config);
  // WHEN it starts (two points)
  filter->update(track.measurements[0]);
  filter->update(track.measurements[1]);
  const std::optional<Estimate> start = filter->estimate();
  ASSERT_TRUE(start.has_value());
  // THEN k has the prior's mean and variance in place of k_initial / k_sigma
  EXPECT_EQ(*start->drag_k, 0.4);
  EXPECT_EQ(start->covariance(6, 6), config.prior->covariance(0, 0));
  EXPECT_NE(config.kalman.k_initial, 0.4);
  // AND after the whole throw k has stayed at the prior's (within 3 sigma)
  for (std::size_t i = 2; i < track.measurements.size(); ++i) filter->update(track.measurements[i]);
  EXPECT_NEAR(*filter->estimate()->drag_k, 0.4, 3e-4);
}

TEST(EkfLearnedPrior, EkfDragMagnusStartsFromThePriorInTheWorldFrameOfItsFirstVelocity) {
  // GIVEN a drag-magnus prior with spin in all three velocity-frame axes and a
  // k-spin correlation
  const testing::SyntheticTrack track = testing::make_synthetic_track(sidespin_throw(4, 0.2));
  EstimatorConfig config;
  config.prior = make_prior(0.2, Eigen::Vector3d(10.0, -20.0, 60.0), 0.03, 15.0, 0.6);
  const auto filter = make_estimator("ekf-drag-magnus", config);
  // WHEN it starts (two points)
  filter->update(track.measurements[0]);
  filter->update(track.measurements[1]);
  const std::optional<Estimate> start = filter->estimate();
  ASSERT_TRUE(start.has_value());
  // THEN [k, w] carry the prior converted at the start's velocity
  const WorldSpinPrior world = spin_prior_in_world(*config.prior, start->v_world);
  EXPECT_EQ(*start->drag_k, 0.2);
  EXPECT_EQ(start->covariance(6, 6), config.prior->covariance(0, 0));
  EXPECT_VEC_NEAR(*start->spin_world, world.mean, 1e-12);
  const Eigen::Matrix3d spin_block = start->covariance.block<3, 3>(7, 7);
  const Eigen::RowVector3d k_spin = start->covariance.block<1, 3>(6, 7);
  const Eigen::RowVector3d spin_k = start->covariance.block<3, 1>(7, 6).transpose();
  EXPECT_TRUE(spin_block.isApprox(world.covariance, 1e-12));
  EXPECT_TRUE(k_spin.isApprox(world.k_cross, 1e-12));
  EXPECT_TRUE(spin_k.isApprox(world.k_cross, 1e-12));
  EXPECT_GT(k_spin.norm(), 0.0);
  // (the spin's up component 60 rad/s lies near the world's z for this flat throw)
  EXPECT_GT(start->spin_world->z(), 40.0);
  // AND a "drag" prior gives k only: w starts at zero with spin_sigma
  config.prior->model = "drag";
  const auto drag_only = make_estimator("ekf-drag-magnus", config);
  drag_only->update(track.measurements[0]);
  drag_only->update(track.measurements[1]);
  const std::optional<Estimate> k_only = drag_only->estimate();
  ASSERT_TRUE(k_only.has_value());
  EXPECT_EQ(*k_only->drag_k, 0.2);
  EXPECT_EQ(*k_only->spin_world, Eigen::Vector3d::Zero());
  EXPECT_EQ(k_only->covariance(7, 7), config.kalman.spin_sigma * config.kalman.spin_sigma);
  EXPECT_EQ(k_only->covariance(6, 7), 0.0);
}

// Position error of the filter after observe_s, predicted horizon_s ahead, against the truth.
double error_ahead(const std::string& name, const testing::SyntheticTrack& track, double observe_s,
                   double horizon_s, const EstimatorConfig& config) {
  const auto filter = make_estimator(name, config);
  for (const Measurement& m : track.measurements) {
    if (m.t_s > observe_s + 1e-9) break;
    filter->update(m);
  }
  const std::optional<Estimate> estimate = filter->estimate();
  EXPECT_TRUE(estimate.has_value()) << name;
  if (!estimate) return 0.0;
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
  return (path.at(t_target).p_world - truth->p_world).norm();
}

TEST(EkfLearnedPrior, AGoodPriorImprovesTheShortObservationPredictionsOfBothFilters) {
  // GIVEN sidespin throws (100 rad/s about z, k = 0.15; ekf-drag-k: no spin) and a prior that knows
  // k and the spin in the launch velocity's frame (k sigma 0.01, spin sigma 10 rad/s)
  const SyntheticTrackOptions first = sidespin_throw(1, 0.3);
  const Eigen::Matrix3d V = velocity_frame(first.v0_world);
  EstimatorConfig with_prior;
  with_prior.prior = make_prior(0.15, V.transpose() * first.spin_world, 0.01, 10.0);
  for (const std::string name : {"ekf-drag-k", "ekf-drag-magnus"}) {
    std::vector<double> without_errors;
    std::vector<double> with_errors;
    for (std::uint32_t seed = 1; seed <= 15; ++seed) {
      // (ekf-drag-k on throws without spin: its own model)
      SyntheticTrackOptions options = sidespin_throw(seed, 0.3);
      if (name == "ekf-drag-k") options.spin_world.setZero();
      const testing::SyntheticTrack track = testing::make_synthetic_track(options);
      // WHEN each filter sees 0.1 s and predicts 0.15 s ahead, with and without the prior
      without_errors.push_back(error_ahead(name, track, 0.1, 0.15, EstimatorConfig{}));
      with_errors.push_back(error_ahead(name, track, 0.1, 0.15, with_prior));
    }
    const double without = testing::median(without_errors);
    const double with = testing::median(with_errors);
    std::cout << "[ measured ] " << name << ", observe 0.1 s, horizon 0.15 s, median "
              << "over 15 seeds: no prior " << 1e3 * without << " mm, good prior " << 1e3 * with
              << " mm\n";
    // THEN the median error is lower with the prior
    EXPECT_LT(with, without) << name;
  }
}

}  // namespace
}  // namespace intercept::estimation
