// Predictor: stop rules, exact crossings, covariance propagation, bad input.

#include <gtest/gtest.h>

#include <Eigen/Cholesky>

#include <cmath>
#include <functional>
#include <iostream>
#include <limits>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "intercept/prediction/error.hpp"
#include "intercept/prediction/predictor.hpp"
#include "intercept/testing/matchers.hpp"

namespace intercept::prediction {
namespace {

BallState throw_state() {
  BallState state;
  state.t_s = 0.25;
  state.p_world = Eigen::Vector3d(0.0, 0.0, 1.8);
  state.v_world = Eigen::Vector3d(6.0, 2.0, 4.0);
  state.spin_world = Eigen::Vector3d(0.0, 80.0, 0.0);
  return state;
}

Predictor make(IntegratorKind kind, double dt, const StopRule& stop,
               const FlightModel& model = FlightModel()) {
  PredictorOptions options;
  options.integrator = kind;
  options.dt_s = dt;
  options.stop = stop;
  return Predictor(model, options);
}

struct CrossingCase {
  const char* name;
  StopRule rule;
};

class Crossing : public ::testing::TestWithParam<CrossingCase> {};

TEST_P(Crossing, AgreesWithAFineStepReference) {
  const StopRule rule = GetParam().rule;
  const PathPoint reference = make(IntegratorKind::kRk4, 1e-5, rule).predict(throw_state()).final();
  for (const auto& [kind, dt] :
       {std::pair{IntegratorKind::kRk4, 1e-3}, std::pair{IntegratorKind::kRk4, 1e-2},
        std::pair{IntegratorKind::kRk45, 1e-3}}) {
    const PredictedPath path = make(kind, dt, rule).predict(throw_state());
    ASSERT_EQ(path.stop_reason, StopReason::kCrossing);
    const PathPoint& end = path.final();
    EXPECT_VEC_NEAR(end.p_world, reference.p_world, 1e-6) << to_string(kind) << " dt " << dt;
    EXPECT_NEAR(end.t_s, reference.t_s, 1e-6);
    // The final point lies on the plane: a root, not the last step.
    const Eigen::Vector3d n = rule.normal.normalized();
    EXPECT_NEAR(n.dot(end.p_world), rule.offset_m / rule.normal.norm(), 1e-9);
    // It is not just a step end: the crossing time is off the step grid in general.
    EXPECT_GT(std::abs(std::remainder(end.t_s - 0.25, 1e-2)), 1e-6);
  }
}

INSTANTIATE_TEST_SUITE_P(
    StopRules, Crossing,
    ::testing::Values(CrossingCase{"ground", StopRule::ground(0.0)},
                      CrossingCase{"raised_ground", StopRule::ground(0.76)},
                      CrossingCase{"vertical_plane", StopRule::plane({1, 0, 0}, 2.5)},
                      CrossingCase{"tilted_plane", StopRule::plane({2, 1, 0.5}, 6.0)}),
    [](const auto& test_info) { return std::string(test_info.param.name); });

TEST(Predictor, GroundIsCrossedDownwardsOnly) {
  // Thrown up from the ground: the start (z = 0) is not a landing.
  BallState state;
  state.v_world = Eigen::Vector3d(2, 0, 5);
  const PredictedPath path = make(IntegratorKind::kRk4, 1e-3, StopRule::ground()).predict(state);
  EXPECT_EQ(path.stop_reason, StopReason::kCrossing);
  EXPECT_GT(path.final().t_s, 0.8);
  EXPECT_LT(path.final().v_world.z(), 0.0);
}

TEST(Predictor, ABallOnOrBelowTheGroundAndNotRisingHasLanded) {
  const Predictor predictor = make(IntegratorKind::kRk4, 1e-3, StopRule::ground());
  for (const double z : {0.0, -0.1}) {
    BallState state;
    state.p_world = Eigen::Vector3d(1, 2, z);
    state.v_world = Eigen::Vector3d(1, 0, -1);
    const PredictedPath path = predictor.predict(state);
    EXPECT_EQ(path.stop_reason, StopReason::kCrossing) << "z = " << z;
    EXPECT_EQ(path.steps, 0);
    EXPECT_DOUBLE_EQ(path.final().t_s, 0.0);
  }
  // Rising from below: it comes up through the ground, then lands.
  BallState state;
  state.p_world = Eigen::Vector3d(0, 0, -0.1);
  state.v_world = Eigen::Vector3d(1, 0, 4);
  const PredictedPath path = predictor.predict(state);
  EXPECT_EQ(path.stop_reason, StopReason::kCrossing);
  EXPECT_GT(path.final().t_s, 0.7);
  EXPECT_NEAR(path.final().p_world.z(), 0.0, 1e-9);
}

TEST(Predictor, APlaneTouchedAndLeftWithinOneLongStepIsStillCrossed) {
  // GIVEN a plane just 1 mm (then 0.1 mm) below the apex and long rk45 steps
  BallState state;
  state.p_world = Eigen::Vector3d(0, 0, 0.5);
  state.v_world = Eigen::Vector3d(3, 0, 1.4);
  double top = 0.0;
  for (const auto& q :
       make(IntegratorKind::kRk4, 1e-5, StopRule::horizon(0.3)).predict(state).points) {
    top = std::max(top, q.p_world.z());
  }
  for (const double below : {1e-3, 1e-4}) {
    // The ground rule (ball starts below it: armed once above, crossed on the way
    // down) and a plane facing down (ball starts on its positive side, touches it).
    for (const StopRule& rule :
         {StopRule::ground(top - below), StopRule::plane({0, 0, -1}, -(top - below))}) {
      const PathPoint reference = make(IntegratorKind::kRk4, 1e-5, rule).predict(state).final();
      for (const double dt : {1e-3, 1e-2}) {
        // WHEN rk45 takes steps longer than the excursion across the plane
        const PredictedPath path = make(IntegratorKind::kRk45, dt, rule).predict(state);
        // THEN the first crossing is found, not a plane crossing far later (or none)
        ASSERT_EQ(path.stop_reason, StopReason::kCrossing) << below << " " << dt;
        EXPECT_NEAR(path.final().t_s, reference.t_s, 1e-6) << below << " " << dt;
        EXPECT_VEC_NEAR(path.final().p_world, reference.p_world, 1e-6);
      }
    }
  }
}

TEST(Predictor, EpochSizedStartTimesKeepTheStepGrid) {
  BallState state = throw_state();
  const Predictor predictor = make(IntegratorKind::kRk4, 1e-3, StopRule::horizon(1.0));
  const PredictedPath at_zero = predictor.predict(state);
  state.t_s = 1.7e9;  // a UNIX time stamp
  const PredictedPath at_epoch = predictor.predict(state);
  EXPECT_EQ(at_epoch.steps, 1000);
  EXPECT_EQ(at_zero.steps, 1000);
  EXPECT_VEC_NEAR(at_epoch.final().p_world, at_zero.final().p_world, 1e-12);
  EXPECT_NEAR(at_epoch.final().t_s - 1.7e9, 1.0, 1e-6);
}

TEST(Predictor, AKnownDragParameterMayComeWithoutItsVariance) {
  BallState state = throw_state();
  state.drag_k = 0.15;
  state.covariance = Eigen::MatrixXd::Identity(6, 6) * 1e-4;  // p, v only: k taken as exact
  PredictedPath path;
  EXPECT_EQ(Predictor().predict(state, path), PredictStatus::kOk);
  state.covariance = Eigen::MatrixXd::Identity(9, 9) * 1e-4;  // p, v, w
  EXPECT_EQ(Predictor().predict(state, path), PredictStatus::kOk);
  EXPECT_EQ(path.final_covariance.rows(), 9);
}

TEST(Predictor, HorizonLongerThanTheMaximumIsCutAndSaysSo) {
  PredictorOptions options;
  options.stop = StopRule::horizon(20.0);
  options.max_horizon_s = 3.0;
  const PredictedPath path = Predictor(FlightModel(), options).predict(throw_state());
  EXPECT_EQ(path.stop_reason, StopReason::kMaxHorizon);
  EXPECT_NEAR(path.final().t_s, 3.25, 1e-12);
}

TEST(Predictor, HorizonEndsExactlyAtTheHorizon) {
  const PredictedPath path =
      make(IntegratorKind::kRk4, 3e-3, StopRule::horizon(0.5)).predict(throw_state());
  EXPECT_EQ(path.stop_reason, StopReason::kHorizon);
  EXPECT_DOUBLE_EQ(path.final().t_s, 0.75);
  for (std::size_t i = 1; i < path.points.size(); ++i) {
    ASSERT_GT(path.points[i].t_s, path.points[i - 1].t_s);
  }
}

TEST(Predictor, AnUnreachablePlaneStopsAtTheMaximumHorizon) {
  PredictorOptions options;
  options.stop = StopRule::plane({0, 0, 1}, 50.0);  // 50 m up: never reached
  options.max_horizon_s = 2.0;
  const PredictedPath path = Predictor(FlightModel(), options).predict(throw_state());
  EXPECT_EQ(path.stop_reason, StopReason::kMaxHorizon);
  EXPECT_NEAR(path.final().t_s, 2.25, 1e-12);
}

TEST(Predictor, InterpolatesBetweenPathPoints) {
  const Predictor coarse = make(IntegratorKind::kRk4, 1e-3, StopRule::horizon(0.6));
  const PredictedPath path = coarse.predict(throw_state());
  const Predictor to_time = make(IntegratorKind::kRk4, 1e-4, StopRule::horizon(0.3337));
  const PathPoint direct = to_time.predict(throw_state()).final();
  const PathPoint interpolated = path.at(0.25 + 0.3337);
  EXPECT_VEC_NEAR(interpolated.p_world, direct.p_world, 1e-8);
  EXPECT_VEC_NEAR(interpolated.v_world, direct.v_world, 1e-5);
}

TEST(Predictor, EstimatedDragParameterReplacesTheModelsDrag) {
  BallState state = throw_state();
  state.drag_k = 0.15;
  FlightModel::Options options;
  options.drag = DragModel::direct_k(0.15);
  const PathPoint with_k =
      make(IntegratorKind::kRk4, 1e-3, StopRule::ground()).predict(state).final();
  state.drag_k.reset();
  const PathPoint model_k =
      make(IntegratorKind::kRk4, 1e-3, StopRule::ground(), FlightModel(options))
          .predict(state)
          .final();
  EXPECT_VEC_NEAR(with_k.p_world, model_k.p_world, 1e-12);
}

// Sample covariance of 10,000 perturbed initial states, propagated one by one.
Eigen::MatrixXd monte_carlo_covariance(const Predictor& predictor, const BallState& mean, int runs,
                                       int seed) {
  const auto n = mean.covariance.rows();
  const Eigen::MatrixXd L = mean.covariance.llt().matrixL();
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  Eigen::MatrixXd samples(6, runs);
  PredictedPath path;
  for (int r = 0; r < runs; ++r) {
    Eigen::VectorXd z(n);
    for (Eigen::Index i = 0; i < n; ++i) z[i] = normal(rng);
    const Eigen::VectorXd dx = L * z;
    BallState state = mean;
    state.covariance.resize(0, 0);
    state.p_world += dx.segment<3>(0);
    state.v_world += dx.segment<3>(3);
    if (mean.drag_k) state.drag_k = *mean.drag_k + dx[6];
    if (n >= 9) state.spin_world += dx.tail<3>();
    EXPECT_EQ(predictor.predict(state, path), PredictStatus::kOk);
    samples.col(r) << path.final().p_world, path.final().v_world;
  }
  const Eigen::VectorXd mu = samples.rowwise().mean();
  const Eigen::MatrixXd centered = samples.colwise() - mu;
  return centered * centered.transpose() / (runs - 1);
}

TEST(Covariance, MatchesMonteCarloAfterHalfASecond) {
  const Predictor predictor = make(IntegratorKind::kRk4, 1e-3, StopRule::horizon(0.5));
  // GIVEN 1 cm / 0.1 m/s uncertainty on p, v; then also k (7x7) and spin (10x10).
  for (const int n : {6, 7, 10}) {
    BallState state = throw_state();
    if (n >= 7) state.drag_k = 0.14;
    state.covariance = Eigen::MatrixXd::Zero(n, n);
    state.covariance.diagonal().head<3>().setConstant(1e-4);
    state.covariance.diagonal().segment<3>(3).setConstant(1e-2);
    state.covariance(0, 3) = state.covariance(3, 0) = 0.5e-3;  // some correlation
    if (n >= 7) state.covariance(6, 6) = 0.02 * 0.02;
    if (n == 10) state.covariance.diagonal().tail<3>().setConstant(30.0 * 30.0);
    // WHEN propagated linearly
    const PredictedPath path = predictor.predict(state);
    ASSERT_EQ(path.covariance.size(), path.points.size());
    ASSERT_EQ(path.final_covariance.rows(), n);
    const Eigen::Matrix<double, 6, 6> linear = path.covariance.back();
    // THEN it matches 10,000 nonlinear propagations within 5% (trace)
    const Eigen::MatrixXd sampled = monte_carlo_covariance(predictor, state, 10000, 11 + n);
    EXPECT_NEAR(linear.trace() / sampled.trace(), 1.0, 0.05) << "n = " << n;
    const double position_ratio =
        linear.topLeftCorner<3, 3>().trace() / sampled.topLeftCorner(3, 3).trace();
    EXPECT_NEAR(position_ratio, 1.0, 0.05);
    // and stays symmetric positive definite
    EXPECT_LT((linear - linear.transpose()).cwiseAbs().maxCoeff(), 1e-15);
    const Eigen::LLT<Eigen::Matrix<double, 6, 6>> cholesky(linear);
    EXPECT_EQ(cholesky.info(), Eigen::Success);
  }
}

TEST(Covariance, AtACrossingIsProjectedOntoThePlane) {
  BallState state = throw_state();
  state.covariance = Eigen::MatrixXd::Identity(6, 6) * 1e-4;
  const PredictedPath path = make(IntegratorKind::kRk4, 1e-2, StopRule::ground()).predict(state);
  ASSERT_EQ(path.stop_reason, StopReason::kCrossing);
  // GIVEN the covariance at the nominal crossing time (a horizon rule to the same time)
  const double horizon = path.final().t_s - state.t_s;
  const PredictedPath same =
      make(IntegratorKind::kRk4, 1e-2, StopRule::horizon(horizon)).predict(state);
  const Eigen::Matrix<double, 6, 6> at_time = same.covariance.back();
  // THEN the crossing's covariance is its projection onto the ground plane
  const Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d v = path.final().v_world;
  const Eigen::Vector3d a = FlightModel().acceleration(v, state.spin_world);
  Eigen::Matrix<double, 6, 6> phi = Eigen::Matrix<double, 6, 6>::Identity();
  Eigen::Matrix<double, 6, 1> f;
  f << v, a;
  phi.leftCols<3>() -= f * n.transpose() / n.dot(v);
  const Eigen::Matrix<double, 6, 6> expected = phi * at_time * phi.transpose();
  EXPECT_LT((path.covariance.back() - expected).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((project_covariance_onto_plane(at_time, v, a, n) - expected).cwiseAbs().maxCoeff(),
            1e-15);
  EXPECT_LT((path.final_covariance - expected).cwiseAbs().maxCoeff(), 1e-9);
  // AND has no spread across the plane, more along it than at the nominal time
  EXPECT_LT(std::abs(path.covariance.back()(2, 2)), 1e-15);
  EXPECT_GT(path.covariance.back()(0, 0), at_time(0, 0));
  const double sigma_t = std::sqrt(crossing_time_variance(at_time, v, n));
  EXPECT_NEAR(sigma_t, std::sqrt(at_time(2, 2)) / std::abs(v.z()), 1e-12);
}

TEST(Covariance, AtACrossingMatchesMonteCarloCrossings) {
  // GIVEN a throw with 2 cm / 0.2 m/s sigmas, predicted to a tilted plane
  const Predictor predictor = make(IntegratorKind::kRk4, 1e-3, StopRule::plane({1, 0.3, 0}, 4.0));
  BallState state = throw_state();
  state.covariance = Eigen::MatrixXd::Zero(6, 6);
  state.covariance.diagonal() << 4e-4, 4e-4, 4e-4, 0.04, 0.04, 0.04;
  const PredictedPath path = predictor.predict(state);
  ASSERT_EQ(path.stop_reason, StopReason::kCrossing);
  // WHEN 4000 perturbed states are flown to their own crossings
  const Eigen::MatrixXd L = state.covariance.llt().matrixL();
  std::mt19937 rng(4);
  std::normal_distribution<double> normal;
  constexpr int kRuns = 4000;
  Eigen::MatrixXd samples(6, kRuns);
  PredictedPath sample_path;
  for (int r = 0; r < kRuns; ++r) {
    Eigen::VectorXd z(6);
    for (int i = 0; i < 6; ++i) z[i] = normal(rng);
    const Eigen::VectorXd dx = L * z;
    BallState s = state;
    s.covariance.resize(0, 0);
    s.p_world += dx.head<3>();
    s.v_world += dx.tail<3>();
    ASSERT_EQ(predictor.predict(s, sample_path), PredictStatus::kOk);
    samples.col(r) << sample_path.final().p_world, sample_path.final().v_world;
  }
  const Eigen::VectorXd mu = samples.rowwise().mean();
  const Eigen::MatrixXd centered = samples.colwise() - mu;
  const Eigen::MatrixXd sampled = centered * centered.transpose() / (kRuns - 1);
  // THEN the projected covariance matches theirs (position and velocity traces within 8%)
  const Eigen::Matrix<double, 6, 6>& projected = path.covariance.back();
  const double position_ratio =
      projected.topLeftCorner(3, 3).trace() / sampled.topLeftCorner(3, 3).trace();
  const double velocity_ratio =
      projected.bottomRightCorner(3, 3).trace() / sampled.bottomRightCorner(3, 3).trace();
  const Eigen::Matrix3d unprojected =
      path.covariance.size() > 1
          ? Eigen::Matrix3d(Predictor(predictor.model(),
                                      [&] {
                                        PredictorOptions o = predictor.options();
                                        o.stop = StopRule::horizon(path.final().t_s - state.t_s);
                                        return o;
                                      }())
                                .predict(state)
                                .covariance.back()
                                .topLeftCorner(3, 3))
          : Eigen::Matrix3d::Zero();
  std::cout << "[ measured ] crossing position trace ratio to MC: projected " << position_ratio
            << ", at the nominal time " << unprojected.trace() / sampled.topLeftCorner(3, 3).trace()
            << "; velocity " << velocity_ratio << "\n";
  EXPECT_NEAR(position_ratio, 1.0, 0.08);
  EXPECT_NEAR(velocity_ratio, 1.0, 0.08);
}

TEST(BadInput, NonFiniteStatesAndBadCovariancesAreRefusedWithAStatus) {
  const Predictor predictor;
  PredictedPath path;
  BallState state = throw_state();
  state.v_world.x() = std::nan("");
  EXPECT_EQ(predictor.predict(state, path), PredictStatus::kNotFinite);
  EXPECT_TRUE(path.points.empty());
  state = throw_state();
  state.p_world.z() = std::numeric_limits<double>::infinity();
  EXPECT_EQ(predictor.predict(state, path), PredictStatus::kNotFinite);
  state = throw_state();
  state.drag_k = -0.1;
  EXPECT_EQ(predictor.predict(state, path), PredictStatus::kNotFinite);
  state = throw_state();
  state.covariance = Eigen::MatrixXd::Identity(5, 5);
  EXPECT_EQ(predictor.predict(state, path), PredictStatus::kBadCovariance);
  state.covariance = Eigen::MatrixXd::Identity(7, 7);  // 7 needs drag_k
  EXPECT_EQ(predictor.predict(state, path), PredictStatus::kBadCovariance);
  state.covariance = Eigen::MatrixXd::Identity(8, 8);  // no such layout
  EXPECT_EQ(predictor.predict(state, path), PredictStatus::kBadCovariance);
  state.covariance = Eigen::MatrixXd::Identity(6, 6);
  state.covariance(2, 2) = std::nan("");
  EXPECT_EQ(predictor.predict(state, path), PredictStatus::kBadCovariance);
  EXPECT_THROW(predictor.predict(state), Error);
}

TEST(BadInput, EveryEntryPointRefusesEveryNonFiniteField) {
  // Entry points: predict(state, path) without a covariance and with each
  // covariance layout (6, 7 with k, 9 with spin, 10), and the throwing
  // overload; under every integrator. Fields: t, each component of p, v and
  // w, and k; values NaN, +inf, -inf.
  const double values[] = {std::nan(""), std::numeric_limits<double>::infinity(),
                           -std::numeric_limits<double>::infinity()};
  using Spoil = std::function<void(BallState&, double)>;
  std::vector<std::pair<std::string, Spoil>> fields = {
      {"t", [](BallState& s, double x) { s.t_s = x; }},
      {"k", [](BallState& s, double x) { s.drag_k = x; }}};
  for (int i = 0; i < 3; ++i) {
    fields.push_back({"p" + std::to_string(i), [i](BallState& s, double x) { s.p_world[i] = x; }});
    fields.push_back({"v" + std::to_string(i), [i](BallState& s, double x) { s.v_world[i] = x; }});
    fields.push_back(
        {"w" + std::to_string(i), [i](BallState& s, double x) { s.spin_world[i] = x; }});
  }
  int refused = 0;
  for (const IntegratorKind kind :
       {IntegratorKind::kPaperEuler, IntegratorKind::kRk4, IntegratorKind::kRk45}) {
    const Predictor predictor = make(kind, 1e-3, StopRule::ground());
    for (const int layout : {0, 6, 7, 9, 10}) {
      for (const auto& [field, spoil] : fields) {
        for (const double value : values) {
          SCOPED_TRACE(to_string(kind) + std::string(" layout ") + std::to_string(layout) + " " +
                       field + " = " + std::to_string(value));
          BallState state = throw_state();
          if (layout == 7 || layout == 10) state.drag_k = 0.12;
          if (layout > 0) state.covariance = Eigen::MatrixXd::Identity(layout, layout) * 1e-4;
          ASSERT_EQ(predictor.predict(state).stop_reason, StopReason::kCrossing);  // fine before
          spoil(state, value);
          PredictedPath path;
          path.points.resize(3);  // cleared on refusal
          EXPECT_EQ(predictor.predict(state, path), PredictStatus::kNotFinite);
          EXPECT_TRUE(path.points.empty() && path.covariance.empty());
          try {
            predictor.predict(state);
            ADD_FAILURE() << "no exception";
          } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find("not-finite"), std::string::npos) << e.what();
          }
          ++refused;
        }
      }
    }
  }
  EXPECT_EQ(refused, 3 * 5 * 11 * 3);
}

TEST(BadInput, AbsurdSpeedsDivergeWithAStatusNotGarbage) {
  // 1e9 m/s under Morrison drag: k |v|^2 ~ 1e17 m/s^2; a fixed 1 ms step is
  // unstable (k |v| h ~ 1e5): kDiverged and an empty path, not a finite
  // garbage landing point. (rk45 shrinks its steps and may integrate it.)
  for (const IntegratorKind kind : {IntegratorKind::kPaperEuler, IntegratorKind::kRk4}) {
    SCOPED_TRACE(to_string(kind));
    const Predictor predictor = make(kind, 1e-3, StopRule::ground());
    PredictedPath path;
    BallState state = throw_state();
    state.v_world = Eigen::Vector3d(1e9, 0, 0);
    EXPECT_EQ(predictor.predict(state, path), PredictStatus::kDiverged);
    EXPECT_TRUE(path.points.empty());
    state.covariance = Eigen::MatrixXd::Identity(6, 6);
    EXPECT_EQ(predictor.predict(state, path), PredictStatus::kDiverged);
    EXPECT_TRUE(path.points.empty());
  }
  // Finite but huge positions (1e300 m) are no better: refused or diverged, never garbage.
  const Predictor predictor;
  PredictedPath path;
  BallState far = throw_state();
  far.p_world = Eigen::Vector3d(1e300, -1e300, 1e300);
  const PredictStatus status = predictor.predict(far, path);
  if (status == PredictStatus::kOk) {
    for (const auto& q : path.points) ASSERT_TRUE(q.p_world.allFinite() && q.v_world.allFinite());
  } else {
    EXPECT_EQ(status, PredictStatus::kDiverged);
    EXPECT_TRUE(path.points.empty());
  }
}

TEST(BadInput, InvalidOptionsThrowAtConstructionNamingTheField) {
  const auto message = [](PredictorOptions options) {
    try {
      Predictor predictor(FlightModel(), options);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  PredictorOptions options;
  options.dt_s = 0.0;
  EXPECT_NE(message(options).find("dt"), std::string::npos);
  options = {};
  options.dt_s = -1e-3;
  EXPECT_NE(message(options).find("dt"), std::string::npos);
  options = {};
  options.stop = StopRule::plane(Eigen::Vector3d::Zero(), 1.0);
  EXPECT_NE(message(options).find("normal"), std::string::npos);
  options = {};
  options.stop = StopRule::horizon(-1.0);
  EXPECT_NE(message(options).find("horizon"), std::string::npos);
  options = {};
  options.rk45_tolerance = 0.0;
  EXPECT_NE(message(options).find("tolerance"), std::string::npos);
  options = {};
  options.dt_s = 1e-7;  // 1e8 stored steps over the 10 s limit
  EXPECT_NE(message(options).find("steps"), std::string::npos);
  // Finite but absurd ball parameters whose coefficients overflow throw at construction.
  FlightModel::Options huge;
  huge.ball.diameter_m = 1e200;
  EXPECT_THROW(FlightModel{huge}, Error);
  FlightModel::Options tiny;
  tiny.ball.mass_kg = 1e-320;
  EXPECT_THROW(FlightModel{tiny}, Error);
}

}  // namespace
}  // namespace intercept::prediction
