// The sim's ball truth: the prediction module's dynamics and integrators, on the sim's clock.
#include <gtest/gtest.h>

#include <cmath>

#include "intercept/prediction/error.hpp"
#include "intercept/prediction/predictor.hpp"
#include "intercept/sim/ball.hpp"
#include "intercept/testing/matchers.hpp"

namespace intercept::sim {
namespace {

using prediction::DragModel;
using prediction::IntegratorKind;
using prediction::Predictor;
using prediction::PredictorOptions;
using prediction::StopRule;

// Steps the truth n times and predicts the same horizon with Predictor.
void expect_matches_predictor(const BallTruthOptions& truth_options, const BallLaunch& launch,
                              double dt, int n) {
  BallTruth ball(truth_options);
  ball.launch(launch);
  for (int i = 0; i < n; ++i) ball.step(dt);

  PredictorOptions options;
  options.integrator = truth_options.integrator;
  options.dt_s = dt;
  options.stop = StopRule::horizon(static_cast<double>(n) * dt);
  const Predictor predictor(prediction::FlightModel(truth_options.model), options);
  prediction::BallState state;
  state.t_s = launch.t_s;
  state.p_world = launch.p_world;
  state.v_world = launch.v_world;
  state.spin_world = launch.spin_world;
  const auto path = predictor.predict(state);
  ASSERT_EQ(path.steps, n);
  // Same dynamics, same integrator, same time grid: the same bits.
  EXPECT_EQ(ball.p_world(), path.final().p_world);
  EXPECT_EQ(ball.v_world(), path.final().v_world);
  EXPECT_DOUBLE_EQ(ball.t_s(), path.final().t_s);
}

TEST(BallTruth, DefaultTruthIsARealBallNotMorrison) {
  const BallTruthOptions options;
  EXPECT_EQ(options.model.drag.kind, DragModel::Kind::kConstantCd);
  EXPECT_DOUBLE_EQ(options.model.drag.cd, 0.50);
  // k = rho Cd A / (2 m) = 1.225 * 0.5 * pi 0.02^2 / (2 * 0.0027) = 0.1425 1/m (NOTES: 0.14-0.15).
  const BallTruth ball(options);
  EXPECT_NEAR(ball.drag_parameter(), 0.14254, 1e-4);
}

TEST(BallTruth, DragFreeParabolaIsExact) {
  // GIVEN a vacuum truth (Cd = 0) and a throw
  BallTruthOptions options;
  options.model.drag = DragModel::constant_cd(0.0);
  const BallLaunch launch{0.0, {0.0, 0.0, 1.5}, {3.0, -1.0, 6.0}, Eigen::Vector3d::Zero()};
  BallTruth ball(options);
  ball.launch(launch);
  // WHEN it flies 1.2 s on the 1 ms clock
  for (int i = 0; i < 1200; ++i) ball.step(1e-3);
  // THEN it is on the parabola p0 + v0 t - g t^2 / 2
  const double t = 1.2;
  const Eigen::Vector3d expected =
      launch.p_world + launch.v_world * t + 0.5 * t * t * Eigen::Vector3d(0.0, 0.0, -9.81);
  EXPECT_VEC_NEAR(ball.p_world(), expected, 1e-12);
  EXPECT_NEAR(ball.t_s(), 1.2, 1e-15);
  // and matches the prediction module step for step
  expect_matches_predictor(options, launch, 1e-3, 1200);
}

TEST(BallTruth, MatchesPredictorWithDragSpinAndEitherIntegrator) {
  const BallLaunch launch{12.345, {0.5, 0.0, 1.0}, {5.0, 1.0, 4.0}, {0.0, 0.0, 150.0}};
  for (const auto integrator : {IntegratorKind::kRk4, IntegratorKind::kPaperEuler}) {
    BallTruthOptions options;
    options.integrator = integrator;
    expect_matches_predictor(options, launch, 1e-3, 900);
    options.model.drag = DragModel::morrison();
    expect_matches_predictor(options, launch, 2e-3, 400);
  }
}

TEST(BallTruth, ReachesTheTerminalSpeedOfItsDrag) {
  // GIVEN a ball dropped from rest; WHEN it falls 12 s (no ground in the truth itself)
  BallTruth ball;
  ball.launch({0.0, {0.0, 0.0, 100.0}, {0.0, 0.0, 0.0}, Eigen::Vector3d::Zero()});
  for (int i = 0; i < 12000; ++i) ball.step(1e-3);
  // THEN it falls at sqrt(g / k), 8.30 m/s for Cd = 0.50 (NOTES: 8.5-9.5 for Cd 0.47-0.51 with
  // rounder constants), with a(v) = 0
  const double k = ball.drag_parameter();
  EXPECT_NEAR(-ball.v_world().z(), std::sqrt(9.81 / k), 1e-6);
  EXPECT_NEAR(ball.a_world().norm(), 0.0, 1e-6);
}

TEST(BallTruth, RefusesAnAdaptiveIntegratorAndBadModels) {
  BallTruthOptions options;
  options.integrator = IntegratorKind::kRk45;
  EXPECT_THROW(BallTruth{options}, Error);
  options = {};
  options.model.ball.mass_kg = -1.0;
  EXPECT_THROW(BallTruth{options}, Error);
}

}  // namespace
}  // namespace intercept::sim
