// BM_Update/<estimator>: the cost of one Estimator::update in steady state for
// the Ceres-based estimators:
//   ceres-drag, ceres-drag-magnus  sliding window of 30 frames (max_frames = 30)
//   smoother, smoother-magnus       20-state window (marginalising one state per update)
//
// The measurement stream (1 s of a throw at 200 Hz, 2 mm noise, truth k = 0.15
// and, for -magnus, 100 rad/s of side spin) is computed before the timed loop.
// The first frames that fill the window are fed untimed; when the stream runs
// out, the estimator is reset and re-filled with the timer paused.

#include <benchmark/benchmark.h>

#include <Eigen/Core>

#include <random>
#include <string>
#include <vector>

#include "intercept/estimation/estimator_registry.hpp"
#include "intercept/prediction/predictor.hpp"
#include "update_benchmark.hpp"

namespace {

using intercept::estimation::EstimatorConfig;
using intercept::estimation::Measurement;

std::vector<Measurement> stream_for(const std::string& estimator_name) {
  namespace prediction = intercept::prediction;
  prediction::FlightModel::Options truth;
  truth.drag = prediction::DragModel::direct_k(0.15);
  prediction::BallState start;
  start.p_world = Eigen::Vector3d(0.0, 0.0, 1.0);
  start.v_world = Eigen::Vector3d(6.0, 1.0, 5.0);
  if (estimator_name.ends_with("-magnus")) {
    start.spin_world = 100.0 * Eigen::Vector3d(-1.0, 6.0, 0.0).normalized();
  }
  return intercept::bench::noisy_stream(truth, start, 201);
}

void BM_Update(benchmark::State& state, const std::string& estimator_name) {
  EstimatorConfig config;
  config.window_fit.max_frames = 30;
  config.smoother.window_states = 20;
  const std::size_t warm_frames = estimator_name.starts_with("smoother") ? 20 : 30;
  const std::vector<Measurement> stream = stream_for(estimator_name);
  const auto estimator = intercept::estimation::make_estimator(estimator_name, config);
  intercept::bench::time_updates(state, *estimator, stream, warm_frames);
}

[[maybe_unused]] const bool kRegistered = [] {
  for (const char* name : {"ceres-drag", "ceres-drag-magnus", "smoother", "smoother-magnus"}) {
    benchmark::RegisterBenchmark((std::string("BM_Update/") + name).c_str(), BM_Update,
                                 std::string(name))
        ->Unit(benchmark::kMicrosecond);
  }
  return true;
}();

}  // namespace
