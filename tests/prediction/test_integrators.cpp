// Integrators against analytic solutions, convergence order and physics.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "intercept/prediction/predictor.hpp"
#include "intercept/testing/matchers.hpp"

namespace intercept::prediction {
namespace {

FlightModel vacuum() {
  FlightModel::Options options;
  options.air.density_kg_m3 = 0.0;  // no drag, no Magnus
  return FlightModel(options);
}

FlightModel constant_k(double k) {
  FlightModel::Options options;
  options.drag = DragModel::direct_k(k);
  return FlightModel(options);
}

PredictedPath run(const FlightModel& model, IntegratorKind kind, double dt, double horizon,
                  const Eigen::Vector3d& p0, const Eigen::Vector3d& v0) {
  PredictorOptions options;
  options.integrator = kind;
  options.dt_s = dt;
  options.stop = StopRule::horizon(horizon);
  BallState state;
  state.p_world = p0;
  state.v_world = v0;
  return Predictor(model, options).predict(state);
}

class VacuumParabola : public ::testing::TestWithParam<IntegratorKind> {};

TEST_P(VacuumParabola, ReproducesTheAnalyticParabola) {
  const Eigen::Vector3d p0(0.5, -1.0, 2.0), v0(4.0, 1.5, 6.0), g(0, 0, -9.81);
  const PredictedPath path = run(vacuum(), GetParam(), 0.01, 1.3, p0, v0);
  ASSERT_GT(path.points.size(), 10u);
  // rk4 and rk45 to 1e-9 m; paper-euler is exact for constant acceleration (rounding only).
  const double tolerance = GetParam() == IntegratorKind::kPaperEuler ? 1e-12 : 1e-9;
  for (const PathPoint& q : path.points) {
    const Eigen::Vector3d p = p0 + v0 * q.t_s + 0.5 * g * q.t_s * q.t_s;
    ASSERT_VEC_NEAR(q.p_world, p, tolerance);
    ASSERT_VEC_NEAR(q.v_world, v0 + g * q.t_s, tolerance);
  }
  EXPECT_NEAR(path.final().t_s, 1.3, 1e-12);
}

INSTANTIATE_TEST_SUITE_P(AllIntegrators, VacuumParabola,
                         ::testing::Values(IntegratorKind::kPaperEuler, IntegratorKind::kRk4,
                                           IntegratorKind::kRk45),
                         [](const auto& test_info) {
                           std::string name = to_string(test_info.param);
                           name.erase(std::remove(name.begin(), name.end(), '-'), name.end());
                           return name;
                         });

TEST(Drag, FallingBallReachesTheTerminalSpeed) {
  // GIVEN constant k: terminal speed sqrt(g / k) (8.09 m/s for k = 0.15).
  for (const double k : {0.15, 0.3}) {
    const PredictedPath path = run(constant_k(k), IntegratorKind::kRk4, 1e-3, 10.0,
                                   Eigen::Vector3d(0, 0, 100), Eigen::Vector3d(1, 0, 0));
    EXPECT_NEAR(path.final().v_world.norm(), std::sqrt(9.81 / k), 1e-6) << "k = " << k;
    EXPECT_NEAR(path.final().v_world.z(), -std::sqrt(9.81 / k), 1e-6);
  }
  // Morrison drag: the terminal speed solves k(v) v^2 = g.
  const FlightModel morrison;
  const PredictedPath path = run(morrison, IntegratorKind::kRk4, 1e-3, 10.0,
                                 Eigen::Vector3d(0, 0, 100), Eigen::Vector3d::Zero());
  const double speed = path.final().v_world.norm();
  EXPECT_NEAR(morrison.drag_parameter(speed) * speed * speed, 9.81, 1e-5);
}

TEST(Drag, MechanicalEnergyNeverIncreases) {
  for (const IntegratorKind kind :
       {IntegratorKind::kPaperEuler, IntegratorKind::kRk4, IntegratorKind::kRk45}) {
    const PredictedPath path =
        run(FlightModel(), kind, 1e-3, 2.0, Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(10, 3, 8));
    double previous = std::numeric_limits<double>::infinity();
    for (const PathPoint& q : path.points) {
      const double energy = 0.5 * q.v_world.squaredNorm() + 9.81 * q.p_world.z();
      ASSERT_LE(energy, previous + 1e-12) << "t = " << q.t_s;
      previous = energy;
    }
    EXPECT_LT(previous, 0.5 * (100 + 9 + 64) + 9.81 - 1.0);  // drag took energy out
  }
}

TEST(Convergence, Rk4IsFourthOrder) {
  const FlightModel model;  // Morrison drag, with spin below
  const Eigen::Vector3d p0(0, 0, 1), v0(12, -3, 9);
  const auto final_state = [&](double dt) {
    PredictorOptions options;
    options.integrator = IntegratorKind::kRk4;
    options.dt_s = dt;
    options.stop = StopRule::horizon(1.0);
    BallState state;
    state.p_world = p0;
    state.v_world = v0;
    state.spin_world = Eigen::Vector3d(0, 150, 40);
    const PathPoint end = Predictor(model, options).predict(state).final();
    Eigen::Matrix<double, 6, 1> x;
    x << end.p_world, end.v_world;
    return x;
  };
  const auto reference = final_state(1.0 / 3200);
  const double coarse = (final_state(0.05) - reference).norm();
  const double fine = (final_state(0.025) - reference).norm();
  const double finer = (final_state(0.0125) - reference).norm();
  EXPECT_NEAR(coarse / fine, 16.0, 2.0) << coarse << " " << fine;
  EXPECT_NEAR(fine / finer, 16.0, 2.0) << fine << " " << finer;
}

TEST(Convergence, Rk45RejectsAndShrinksATooLongFirstStep) {
  PredictorOptions options;
  options.integrator = IntegratorKind::kRk45;
  options.dt_s = 0.05;  // the largest step, far too long for 1e-12
  options.rk45_tolerance = 1e-12;
  options.stop = StopRule::horizon(1.0);
  BallState state;
  state.p_world = Eigen::Vector3d(0, 0, 1);
  state.v_world = Eigen::Vector3d(15, 4, 10);
  const PredictedPath path = Predictor(FlightModel(), options).predict(state);
  EXPECT_GT(path.rejected_steps, 0);
  const PathPoint reference =
      run(FlightModel(), IntegratorKind::kRk4, 1e-5, 1.0, state.p_world, state.v_world).final();
  EXPECT_VEC_NEAR(path.final().p_world, reference.p_world, 1e-9);
}

TEST(Convergence, PaperEulerIsFirstOrderWithDrag) {
  const auto final_z = [](double dt) {
    return run(FlightModel(), IntegratorKind::kPaperEuler, dt, 1.0, Eigen::Vector3d(0, 0, 1),
               Eigen::Vector3d(12, 0, 9))
        .final()
        .p_world;
  };
  const Eigen::Vector3d reference = run(FlightModel(), IntegratorKind::kRk4, 1e-4, 1.0,
                                        Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(12, 0, 9))
                                        .final()
                                        .p_world;
  const double ratio = (final_z(0.02) - reference).norm() / (final_z(0.01) - reference).norm();
  EXPECT_NEAR(ratio, 2.0, 0.2);
}

TEST(Convergence, Rk45MeetsItsToleranceAgainstAFineRk4Reference) {
  const Eigen::Vector3d p0(0, 0, 1), v0(15, 4, 10);
  const PathPoint reference = run(FlightModel(), IntegratorKind::kRk4, 1e-5, 1.5, p0, v0).final();
  for (const double tolerance : {1e-6, 1e-8, 1e-10}) {
    PredictorOptions options;
    options.integrator = IntegratorKind::kRk45;
    options.rk45_tolerance = tolerance;
    options.stop = StopRule::horizon(1.5);
    BallState state;
    state.p_world = p0;
    state.v_world = v0;
    const PredictedPath path = Predictor(FlightModel(), options).predict(state);
    // Global error of each component within the per-step tolerance tol (1 + |x_i|).
    for (int i = 0; i < 3; ++i) {
      EXPECT_LT(std::abs(path.final().p_world[i] - reference.p_world[i]),
                tolerance * (1.0 + std::abs(reference.p_world[i])))
          << "tolerance " << tolerance << ", axis " << i << ", " << path.steps << " steps";
      EXPECT_LT(std::abs(path.final().v_world[i] - reference.v_world[i]),
                tolerance * (1.0 + std::abs(reference.v_world[i])));
    }
    // Adaptive: looser tolerance, fewer steps than the fixed 1 ms default.
    if (tolerance == 1e-6) {
      EXPECT_LT(path.steps, 100);
    }
  }
}

}  // namespace
}  // namespace intercept::prediction
