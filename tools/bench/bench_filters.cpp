// BM_Update/<estimator>: the cost of one accepted Estimator::update in steady
// state, for the recursive estimators (paper-queue, ekf-*, ukf-drag).
// BM_UpdateWithoutRecovery/<estimator>: the same with the shared recovery
// (RecoveryOptions::enabled = false) switched off, so the pair shows what the
// recovery costs.
//
// The measurement stream (2 s of a throw at 200 Hz, 2 mm noise, truth from
// each estimator's own model so the gate accepts it) is computed before the
// timed loop. The first kWarmup samples of the stream (initialisation and the
// first transients) are fed untimed; when the stream runs out, the estimator
// is reset and re-warmed with the timer paused.

#include <benchmark/benchmark.h>

#include <Eigen/Core>

#include <random>
#include <string>
#include <vector>

#include "intercept/estimation/estimator_registry.hpp"
#include "intercept/prediction/predictor.hpp"
#include "update_benchmark.hpp"

namespace {

using intercept::estimation::Measurement;

constexpr std::size_t kWarmup = 20;

std::vector<Measurement> stream_for(const std::string& estimator_name) {
  namespace prediction = intercept::prediction;
  prediction::FlightModel::Options truth;  // Morrison drag, the estimators' default model
  if (estimator_name == "ekf-ballistic") truth.drag = prediction::DragModel::direct_k(0.0);
  if (estimator_name == "ekf-drag-k") truth.drag = prediction::DragModel::direct_k(0.15);
  prediction::BallState start;
  start.p_world = Eigen::Vector3d(0.0, 0.0, 1.5);
  start.v_world = Eigen::Vector3d(4.0, 1.0, 3.0);
  return intercept::bench::noisy_stream(truth, start, 401);
}

void BM_Update(benchmark::State& state, const std::string& estimator_name, bool recovery) {
  const std::vector<Measurement> stream = stream_for(estimator_name);
  intercept::estimation::EstimatorConfig config;
  config.common.recovery.enabled = recovery;
  const auto estimator = intercept::estimation::make_estimator(estimator_name, config);
  intercept::bench::time_updates(state, *estimator, stream, kWarmup);
}

[[maybe_unused]] const bool kRegistered = [] {
  for (const char* name :
       {"paper-queue", "ekf-ballistic", "ekf-drag", "ekf-drag-k", "ekf-drag-magnus", "ukf-drag"}) {
    benchmark::RegisterBenchmark((std::string("BM_Update/") + name).c_str(), BM_Update,
                                 std::string(name), true);
    benchmark::RegisterBenchmark((std::string("BM_UpdateWithoutRecovery/") + name).c_str(),
                                 BM_Update, std::string(name), false);
  }
  return true;
}();

}  // namespace
