// Uncertainty tubes against a 20,000-sample Monte Carlo (fixed seed) at 1 s: the unscented
// tube's position covariance within 10% (trace) over a grid of initial covariances; the
// linearised tube's per-axis, trace and mean errors printed next to it.

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "intercept/prediction/error.hpp"
#include "intercept/prediction/predictor.hpp"
#include "intercept/prediction/unscented_tube.hpp"

#if defined(__SANITIZE_ADDRESS__)
#define INTERCEPT_TUBES_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define INTERCEPT_TUBES_SANITIZED 1
#endif
#endif

namespace intercept::prediction {
namespace {

#ifdef INTERCEPT_TUBES_SANITIZED
constexpr int kSamples = 4000;  // the sanitizer build: ~5x slower, the sampling noise ~2%
#else
constexpr int kSamples = 20000;
#endif

PredictorOptions one_second() {
  PredictorOptions options;
  options.integrator = IntegratorKind::kRk4;
  options.dt_s = 1e-3;
  options.stop = StopRule::horizon(1.0);
  return options;
}

struct GridPoint {
  std::string name;
  BallState state;
};

// sigma: p [m], v [m/s], k [1/m] (< 0: no k in the covariance), w [rad/s] (< 0: none).
BallState with_covariance(BallState s, double sp, double sv, double sk, double sw) {
  const int n = 6 + (sk >= 0 ? 1 : 0) + (sw >= 0 ? 3 : 0);
  s.covariance = Eigen::MatrixXd::Zero(n, n);
  s.covariance.diagonal().head<3>().setConstant(sp * sp);
  s.covariance.diagonal().segment<3>(3).setConstant(sv * sv);
  for (int i = 0; i < 3; ++i) {  // an estimate's p-v correlation
    s.covariance(i, 3 + i) = s.covariance(3 + i, i) = 0.3 * sp * sv;
  }
  if (sk >= 0) s.covariance(6, 6) = sk * sk;
  if (sw >= 0) s.covariance.diagonal().tail<3>().setConstant(sw * sw);
  return s;
}

std::vector<GridPoint> grid() {
  // A `throw` scenario release (sim/src/scenario.cpp: 5-7 m in ~1 s, spin U(-30, 30)) and a
  // 20 m/s throw; both as ekf-drag-magnus estimates them (k and spin set).
  BallState slow;
  slow.p_world = Eigen::Vector3d(6.0, 0.5, 1.2);
  slow.v_world = Eigen::Vector3d(-6.0, -0.5, 5.0);
  slow.spin_world = Eigen::Vector3d(10.0, -20.0, 5.0);
  slow.drag_k = 0.15;
  BallState fast = slow;
  fast.p_world = Eigen::Vector3d(15.0, 2.0, 1.5);
  fast.v_world = Eigen::Vector3d(-17.0, -2.0, 10.0);  // 19.8 m/s
  BallState morrison = slow;                          // no k: the model's Morrison drag
  morrison.drag_k.reset();
  std::vector<GridPoint> points;
  for (const auto& [label, base] : {std::pair{"7.8m/s", slow}, std::pair{"19.8m/s", fast}}) {
    const std::string l = label;
    points.push_back({l + " small pv, k, w0", with_covariance(base, 0.01, 0.1, 0.005, -1)});
    points.push_back({l + " large pv, k, w0", with_covariance(base, 0.1, 1.0, 0.03, -1)});
    points.push_back({l + " small pv, k, w50", with_covariance(base, 0.01, 0.1, 0.005, 50)});
    points.push_back({l + " small pv, k, w150", with_covariance(base, 0.01, 0.1, 0.005, 150)});
    points.push_back({l + " large pv, k, w150", with_covariance(base, 0.1, 1.0, 0.03, 150)});
  }
  points.push_back({"7.8m/s morrison large pv", with_covariance(morrison, 0.1, 1.0, -1, -1)});
  points.push_back({"7.8m/s morrison pv, w150", with_covariance(morrison, 0.01, 0.1, -1, 150)});
  return points;
}

double relative(double value, double reference) { return value / reference - 1.0; }

TEST(Tubes, UnscentedMatchesMonteCarloAtOneSecondLinearisedErrorReported) {
  const FlightModel model;
  const PredictorOptions options = one_second();
  const Predictor linearised(model, options);
  UnscentedTube unscented(model, options, {1.0});
  SigmaPointParameters merwe;  // the UKF default of Wan & van der Merwe, for comparison
  merwe.alpha = 1e-3;
  merwe.beta = 2.0;
  merwe.kappa = 0.0;
  UnscentedTube unscented_merwe(model, options, {1.0}, merwe);
  SigmaPointParameters spread;
  spread.alpha = 1.0;
  spread.beta = 2.0;
  spread.kappa = 0.0;
  UnscentedTube unscented_spread(model, options, {1.0}, spread);
  MonteCarloTube monte_carlo(model, options, {1.0}, kSamples, 20240601);
  std::printf("%-28s %10s | %7s %7s %7s | %7s %7s %7s %7s %8s | %7s\n", "grid point (1 s)",
              "MC tr m^2", "UT tr%", "UT a=1e-3", "UT k=0", "lin x%", "lin y%", "lin z%", "lin tr%",
              "lin mean", "UT mean");
  for (const GridPoint& point : grid()) {
    // GIVEN an initial covariance; WHEN propagated 1 s by each method
    Tube mc, ut, ut_merwe, ut_spread;
    ASSERT_EQ(monte_carlo.propagate(point.state, mc), PredictStatus::kOk) << point.name;
    ASSERT_EQ(unscented.propagate(point.state, ut), PredictStatus::kOk) << point.name;
    ASSERT_EQ(unscented_merwe.propagate(point.state, ut_merwe), PredictStatus::kOk);
    ASSERT_EQ(unscented_spread.propagate(point.state, ut_spread), PredictStatus::kOk);
    const PredictedPath path = linearised.predict(point.state);
    const Eigen::Matrix3d P_mc = mc.covariance[0].topLeftCorner<3, 3>();
    const Eigen::Matrix3d P_ut = ut.covariance[0].topLeftCorner<3, 3>();
    const Eigen::Matrix3d P_lin = path.covariance.back().topLeftCorner<3, 3>();
    const double ut_error = relative(P_ut.trace(), P_mc.trace());
    const double lin_mean_error = (path.final().p_world - mc.mean[0].head<3>()).norm();
    const double ut_mean_error = (ut.mean[0].head<3>() - mc.mean[0].head<3>()).norm();
    std::printf(
        "%-28s %10.4g | %+6.1f%% %+8.1f%% %+6.1f%% | %+6.1f%% %+6.1f%% %+6.1f%% %+6.1f%% %6.3f m |"
        " %5.3f m\n",
        point.name.c_str(), P_mc.trace(), 100 * ut_error,
        100 * relative(ut_merwe.covariance[0].topLeftCorner<3, 3>().trace(), P_mc.trace()),
        100 * relative(ut_spread.covariance[0].topLeftCorner<3, 3>().trace(), P_mc.trace()),
        100 * relative(P_lin(0, 0), P_mc(0, 0)), 100 * relative(P_lin(1, 1), P_mc(1, 1)),
        100 * relative(P_lin(2, 2), P_mc(2, 2)), 100 * relative(P_lin.trace(), P_mc.trace()),
        lin_mean_error, ut_mean_error);
    // THEN the unscented position covariance is within 10% (trace) of the Monte Carlo's
    EXPECT_LT(std::abs(ut_error), 0.10) << point.name;
    // AND positive semi-definite (W_0 < 0 for n > 3 does not break it here)
    using Matrix6 = Eigen::Matrix<double, 6, 6>;
    const double min_eigenvalue =
        Eigen::SelfAdjointEigenSolver<Matrix6>(ut.covariance[0]).eigenvalues().minCoeff();
    EXPECT_GE(min_eigenvalue, -1e-12 * ut.covariance[0].trace()) << point.name;
  }
}

TEST(Tubes, TheTubeAlongAPathHasItsTimesAndStartsAtTheInitialCovariance) {
  BallState state;
  state.p_world = Eigen::Vector3d(0, 0, 2);
  state.v_world = Eigen::Vector3d(6, 1, 4);
  state.t_s = 3.0;
  state.drag_k = 0.15;
  state = with_covariance(state, 0.02, 0.2, 0.01, 20.0);
  UnscentedTube tube_predictor(FlightModel(), one_second(), {0.0, 0.25, 0.5, 1.0});
  Tube tube;
  ASSERT_EQ(tube_predictor.propagate(state, tube), PredictStatus::kOk);
  ASSERT_EQ(tube.t_s.size(), 4u);
  EXPECT_DOUBLE_EQ(tube.t_s[1], 3.25);
  // At t0 the sigma points reproduce the input's mean and (p, v) covariance.
  EXPECT_LT((tube.mean[0].head<3>() - state.p_world).norm(), 1e-12);
  EXPECT_LT((tube.covariance[0] - state.covariance.topLeftCorner(6, 6)).cwiseAbs().maxCoeff(),
            1e-12);
  // The position spread grows along the path.
  for (std::size_t j = 1; j < tube.t_s.size(); ++j) {
    EXPECT_GT(tube.covariance[j].topLeftCorner(3, 3).trace(),
              tube.covariance[j - 1].topLeftCorner(3, 3).trace());
  }
}

TEST(Tubes, BadInputIsRefusedWithAStatusAndBadOptionsThrow) {
  UnscentedTube tube_predictor(FlightModel(), one_second(), {1.0});
  Tube tube;
  BallState state;
  state.v_world = Eigen::Vector3d(5, 0, 5);
  state.p_world.z() = 1.0;
  state.covariance = Eigen::MatrixXd::Identity(5, 5);
  EXPECT_EQ(tube_predictor.propagate(state, tube), PredictStatus::kBadCovariance);
  state.covariance = -Eigen::MatrixXd::Identity(6, 6);
  EXPECT_EQ(tube_predictor.propagate(state, tube), PredictStatus::kBadCovariance);
  state.covariance = Eigen::MatrixXd::Identity(7, 7);  // a k variance without a k
  EXPECT_EQ(tube_predictor.propagate(state, tube), PredictStatus::kBadCovariance);
  state.covariance = Eigen::MatrixXd::Identity(6, 6) * 1e-4;
  state.v_world.x() = std::nan("");
  EXPECT_EQ(tube_predictor.propagate(state, tube), PredictStatus::kNotFinite);
  SigmaPointParameters bad;
  bad.alpha = 0.0;
  EXPECT_THROW(UnscentedTube(FlightModel(), one_second(), {1.0}, bad), Error);
  EXPECT_THROW(MonteCarloTube(FlightModel(), one_second(), {1.0}, 1, 0), Error);
}

}  // namespace
}  // namespace intercept::prediction
