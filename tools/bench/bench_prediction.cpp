// Prediction benchmarks: one predicted second of a default throw.
//   BM_Predict/rk4_1s           rk4, dt 1 ms, Morrison drag (the defaults)
//   BM_Predict/paper_euler_1s   the paper's Eq. 6 update, dt 10 ms (its t_step)
//   BM_Predict/rk45_1s          adaptive Dormand-Prince, tolerance 1e-9
//   BM_Predict/rk4_1s_covariance  rk4 with a 6x6 covariance propagated
//   BM_Predict/rk4_1s_k_magnus    rk4, dt 1 ms, drag_k and spin set (ekf-drag-magnus's estimate:
//                                 the constant-k + Magnus model), no covariance
//   BM_PredictBatch/256x1s        256 such states at once (BatchPredictor, the kernel the CPU
//                                 supports; counter `simd`: 0 baseline, 1 AVX2+FMA, 2 AVX-512)
//   BM_PredictBatch/256x1s_<kernel>  the same with the kernel forced (only those the CPU has)
// Throughput ratio = 256 x BM_Predict/rk4_1s_k_magnus / BM_PredictBatch/256x1s (CPU time).

#include <benchmark/benchmark.h>

#include <random>

#include "intercept/prediction/batch_predictor.hpp"
#include "intercept/prediction/predictor.hpp"

namespace {

using intercept::prediction::BallState;
using intercept::prediction::BallStateBatch;
using intercept::prediction::BatchPath;
using intercept::prediction::BatchPredictor;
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

// A throw as ekf-drag-magnus estimates it: k and spin set.
BallState k_magnus_state(double jitter) {
  BallState state;
  state.p_world = Eigen::Vector3d(0, 0, 2);
  state.v_world = Eigen::Vector3d(6, 2, 5) * (1.0 + jitter);
  state.spin_world = Eigen::Vector3d(10, -20, 5) * (1.0 + jitter);
  state.drag_k = 0.15 * (1.0 + jitter);
  return state;
}

PredictorOptions rk4_one_second() {
  PredictorOptions options;
  options.integrator = IntegratorKind::kRk4;
  options.dt_s = 1e-3;
  options.stop = StopRule::horizon(1.0);
  return options;
}

void predict_k_magnus(benchmark::State& bench) {
  const Predictor predictor(FlightModel(), rk4_one_second());
  const BallState state = k_magnus_state(0.0);
  PredictedPath path;
  predictor.predict(state, path);
  for (auto _ : bench) {
    benchmark::DoNotOptimize(predictor.predict(state, path));
    benchmark::DoNotOptimize(path.points.back().p_world.data());
  }
  bench.counters["steps"] = path.steps;
}

// simd < 0: the kernel the dispatch picks; else that kernel (skipped if the CPU lacks it).
void predict_batch(benchmark::State& bench, int simd) {
  constexpr int kStates = 256;
  BatchPredictor predictor(FlightModel(), rk4_one_second());
  if (simd >= 0) {
    if (simd > static_cast<int>(BatchPredictor::best_supported_simd())) {
      bench.SkipWithError("kernel not supported by this CPU");
      return;
    }
    predictor.set_simd(static_cast<BatchPredictor::Simd>(simd));
  }
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> jitter(-0.1, 0.1);
  BallStateBatch states;
  states.resize(kStates);
  for (int i = 0; i < kStates; ++i) states.set(i, k_magnus_state(jitter(rng)));
  BatchPath path;
  predictor.predict(0.0, states, path);  // sizes the output: no allocation below
  for (auto _ : bench) {
    benchmark::DoNotOptimize(predictor.predict(0.0, states, path));
    benchmark::DoNotOptimize(path.final_state.px.data());
  }
  bench.counters["steps"] = path.steps;
  bench.counters["simd"] = static_cast<double>(predictor.simd());
  bench.counters["states"] = kStates;
}

}  // namespace

BENCHMARK(predict_k_magnus)->Name("BM_Predict/rk4_1s_k_magnus")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(predict_batch, auto, -1) -> Name("BM_PredictBatch/256x1s")
    -> Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(predict_batch, baseline, 0)
    ->Name("BM_PredictBatch/256x1s_baseline")
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(predict_batch, avx2_fma, 1)
    ->Name("BM_PredictBatch/256x1s_avx2_fma")
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(predict_batch, avx512, 2)
    ->Name("BM_PredictBatch/256x1s_avx512")
    ->Unit(benchmark::kMicrosecond);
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
