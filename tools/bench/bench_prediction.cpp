// Prediction benchmarks: one predicted second of a default throw.
//   BM_Predict/rk4_1s           rk4, dt 1 ms, Morrison drag (the defaults)
//   BM_Predict/paper_euler_1s   the paper's Eq. 6 update, dt 10 ms (its t_step)
//   BM_Predict/rk45_1s          adaptive Dormand-Prince, tolerance 1e-9
//   BM_Predict/rk4_1s_covariance  rk4 with a 6x6 covariance propagated

#include <benchmark/benchmark.h>

#include "intercept/prediction/predictor.hpp"

namespace {

using intercept::prediction::BallState;
using intercept::prediction::FlightModel;
using intercept::prediction::IntegratorKind;
using intercept::prediction::PredictedPath;
using intercept::prediction::Predictor;
using intercept::prediction::PredictorOptions;
using intercept::prediction::StopRule;

void predict_one_second(benchmark::State& bench, IntegratorKind kind, double dt,
                        bool with_covariance) {
  PredictorOptions options;
  options.integrator = kind;
  options.dt_s = dt;
  options.stop = StopRule::horizon(1.0);
  const Predictor predictor(FlightModel(), options);
  BallState state;
  state.p_world = Eigen::Vector3d(0, 0, 2);
  state.v_world = Eigen::Vector3d(6, 2, 5);
  if (with_covariance) state.covariance = Eigen::MatrixXd::Identity(6, 6) * 1e-4;
  PredictedPath path;  // reused: no allocation in steady state
  predictor.predict(state, path);
  for (auto _ : bench) {
    benchmark::DoNotOptimize(predictor.predict(state, path));
    benchmark::DoNotOptimize(path.points.back().p_world.data());
  }
  bench.counters["steps"] = path.steps;
}

}  // namespace

BENCHMARK_CAPTURE(predict_one_second, rk4_1s, IntegratorKind::kRk4, 1e-3, false)
    ->Name("BM_Predict/rk4_1s")
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(predict_one_second, paper_euler_1s, IntegratorKind::kPaperEuler, 1e-2, false)
    ->Name("BM_Predict/paper_euler_1s")
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(predict_one_second, rk45_1s, IntegratorKind::kRk45, 1e-3, false)
    ->Name("BM_Predict/rk45_1s")
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(predict_one_second, rk4_1s_covariance, IntegratorKind::kRk4, 1e-3, true)
    ->Name("BM_Predict/rk4_1s_covariance")
    ->Unit(benchmark::kMicrosecond);
