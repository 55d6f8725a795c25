// BatchPredictor: the same numbers as Predictor (every SIMD kernel this CPU has), snapshots,
// refused and diverged lanes, bad options.

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <limits>
#include <random>
#include <vector>

#include "intercept/prediction/batch_predictor.hpp"
#include "intercept/prediction/error.hpp"
#include "intercept/prediction/predictor.hpp"

namespace intercept::prediction {
namespace {

PredictorOptions horizon_options(IntegratorKind kind, double dt, double horizon) {
  PredictorOptions options;
  options.integrator = kind;
  options.dt_s = dt;
  options.stop = StopRule::horizon(horizon);
  return options;
}

// Random throws: 3-25 m/s, with and without spin, half with an estimated k (both drag kinds).
std::vector<BallState> random_states(int count, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::vector<BallState> states;
  for (int i = 0; i < count; ++i) {
    BallState s;
    s.t_s = 0.25;
    s.p_world = Eigen::Vector3d(3.0 * unit(rng), 3.0 * unit(rng), 1.5 + unit(rng));
    const double speed = 14.0 + 11.0 * unit(rng);
    s.v_world = Eigen::Vector3d(unit(rng), unit(rng), 0.5 + 0.5 * unit(rng)).normalized() * speed;
    if (i % 3 != 0) s.spin_world = Eigen::Vector3d(unit(rng), unit(rng), unit(rng)) * 150.0;
    if (i % 2 == 0) s.drag_k = 0.1 + 0.05 * unit(rng);
    states.push_back(s);
  }
  return states;
}

TEST(BatchPredictor, SameNumbersAsPredictorOnEveryKernel) {
  const std::vector<double> snapshots = {0.0, 0.1, 0.25, 0.3337, 0.5, 0.999, 1.0};
  const std::vector<BallState> states = random_states(150, 5);  // 3 blocks, the last partial
  BallStateBatch batch;
  batch.resize(static_cast<Eigen::Index>(states.size()));
  for (std::size_t i = 0; i < states.size(); ++i)
    batch.set(static_cast<Eigen::Index>(i), states[i]);
  std::vector<BatchPredictor::Simd> kernels = {BatchPredictor::Simd::kBaseline};
  for (const auto simd : {BatchPredictor::Simd::kAvx2Fma, BatchPredictor::Simd::kAvx512}) {
    if (static_cast<int>(simd) <= static_cast<int>(BatchPredictor::best_supported_simd())) {
      kernels.push_back(simd);
    }
  }
  for (const IntegratorKind kind : {IntegratorKind::kRk4, IntegratorKind::kPaperEuler}) {
    const double dt = kind == IntegratorKind::kRk4 ? 1e-3 : 1e-2;
    const PredictorOptions options = horizon_options(kind, dt, 1.0);
    // GIVEN the predictor's Morrison drag (lanes without k) and the batch of states
    const Predictor predictor(FlightModel(), options);
    BatchPredictor batch_predictor(FlightModel(), options, snapshots);
    for (const auto simd : kernels) {
      batch_predictor.set_simd(simd);
      // WHEN predicted at once
      BatchPath out;
      ASSERT_EQ(batch_predictor.predict(0.25, batch, out), static_cast<int>(states.size()));
      // THEN every state and snapshot equals the single-state prediction to 1e-12 m
      double max_p = 0.0, max_v = 0.0;
      PredictedPath path;
      for (std::size_t i = 0; i < states.size(); ++i) {
        ASSERT_EQ(predictor.predict(states[i], path), PredictStatus::kOk);
        const auto lane = static_cast<Eigen::Index>(i);
        EXPECT_EQ(out.steps, path.steps);
        max_p = std::max(max_p, (out.final_state.p_world(lane) - path.final().p_world).norm());
        max_v = std::max(max_v, (out.final_state.v_world(lane) - path.final().v_world).norm());
        for (std::size_t j = 0; j < snapshots.size(); ++j) {
          const PathPoint at = path.at(out.snapshot_t_s[j]);
          max_p = std::max(max_p, (out.snapshots[j].p_world(lane) - at.p_world).norm());
          max_v = std::max(max_v, (out.snapshots[j].v_world(lane) - at.v_world).norm());
        }
      }
      std::cout << "[ measured ] " << to_string(kind) << " kernel " << to_string(simd)
                << ": max |dp| " << max_p << " m, max |dv| " << max_v << " m/s\n";
      EXPECT_LT(max_p, 1e-12) << to_string(simd);
      EXPECT_LT(max_v, 1e-11) << to_string(simd);
    }
  }
}

TEST(BatchPredictor, AConstantDragModelTakesTheFastPathWithTheSameNumbers) {
  FlightModel::Options model_options;
  model_options.drag = DragModel::constant_cd(0.5);
  const FlightModel model(model_options);
  const PredictorOptions options = horizon_options(IntegratorKind::kRk4, 1e-3, 0.7);
  std::vector<BallState> states = random_states(20, 9);
  for (BallState& s : states) s.drag_k.reset();
  BallStateBatch batch;
  batch.resize(20);
  for (std::size_t i = 0; i < states.size(); ++i)
    batch.set(static_cast<Eigen::Index>(i), states[i]);
  BatchPath out;
  ASSERT_EQ(BatchPredictor(model, options).predict(0.0, batch, out), 20);
  const Predictor predictor(model, options);
  for (std::size_t i = 0; i < states.size(); ++i) {
    const PredictedPath path = predictor.predict(states[i]);
    EXPECT_LT((out.final_state.p_world(static_cast<Eigen::Index>(i)) - path.final().p_world).norm(),
              1e-12);
  }
}

TEST(BatchPredictor, RefusedAndDivergedLanesAreFlaggedAndTheOthersUntouched) {
  const PredictorOptions options = horizon_options(IntegratorKind::kRk4, 1e-3, 0.5);
  std::vector<BallState> states = random_states(4, 3);
  BallStateBatch batch;
  batch.resize(4);
  for (std::size_t i = 0; i < states.size(); ++i)
    batch.set(static_cast<Eigen::Index>(i), states[i]);
  batch.vx[1] = std::numeric_limits<double>::quiet_NaN();
  batch.drag_k[2] = -0.1;
  // A ball at 1e6 m/s under drag: the explicit step is unstable (Predictor says diverged).
  BallState fast = states[3];
  fast.v_world = Eigen::Vector3d(1e6, 0, 0);
  fast.drag_k = 0.15;
  batch.set(3, fast);
  const BatchPredictor batch_predictor(FlightModel(), options);
  PredictedPath diverged;
  EXPECT_EQ(Predictor(FlightModel(), options).predict(fast, diverged), PredictStatus::kDiverged);
  BatchPath out;
  EXPECT_EQ(batch_predictor.predict(0.0, batch, out), 1);
  EXPECT_EQ(out.status[0], PredictStatus::kOk);
  EXPECT_EQ(out.status[1], PredictStatus::kNotFinite);
  EXPECT_EQ(out.status[2], PredictStatus::kNotFinite);
  EXPECT_EQ(out.status[3], PredictStatus::kDiverged);
  EXPECT_TRUE(std::isnan(out.final_state.px[1]) && std::isnan(out.final_state.px[3]));
  const PredictedPath path = Predictor(FlightModel(), options).predict(states[0]);
  EXPECT_LT((out.final_state.p_world(0) - path.final().p_world).norm(), 1e-12);
}

TEST(BatchPredictor, BadOptionsThrowNamingTheField) {
  PredictorOptions options = horizon_options(IntegratorKind::kRk45, 1e-3, 1.0);
  EXPECT_THROW(BatchPredictor(FlightModel(), options), Error);
  options = horizon_options(IntegratorKind::kRk4, 1e-3, 1.0);
  options.stop = StopRule::ground();
  EXPECT_THROW(BatchPredictor(FlightModel(), options), Error);
  options = horizon_options(IntegratorKind::kRk4, 1e-3, 1.0);
  EXPECT_THROW(BatchPredictor(FlightModel(), options, {0.5, 0.2}), Error);
  EXPECT_THROW(BatchPredictor(FlightModel(), options, {1.5}), Error);
  EXPECT_NO_THROW(BatchPredictor(FlightModel(), options, {0.0, 1.0}));
}

}  // namespace
}  // namespace intercept::prediction
