// BM_Update/<estimator>: the cost of one accepted Estimator::update in steady
// state, for the recursive estimators (paper-queue, ekf-*, ukf-drag).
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
  prediction::PredictorOptions options;
  options.dt_s = 1e-4;
  options.stop = prediction::StopRule::horizon(2.0);
  const prediction::Predictor predictor(prediction::FlightModel(truth), options);
  prediction::BallState start;
  start.p_world = Eigen::Vector3d(0.0, 0.0, 1.5);
  start.v_world = Eigen::Vector3d(4.0, 1.0, 3.0);
  const prediction::PredictedPath path = predictor.predict(start);

  std::mt19937 rng(1);
  std::normal_distribution<double> noise(0.0, 0.002);
  std::vector<Measurement> stream;
  for (int i = 0; i <= 400; ++i) {
    const prediction::PathPoint truth_point = path.at(i / 200.0);
    Measurement m;
    m.t_s = truth_point.t_s;
    const double nx = noise(rng), ny = noise(rng), nz = noise(rng);
    m.p_world = truth_point.p_world + Eigen::Vector3d(nx, ny, nz);
    m.R = Eigen::Matrix3d::Identity() * 0.002 * 0.002;
    stream.push_back(m);
  }
  return stream;
}

void BM_Update(benchmark::State& state, const std::string& estimator_name) {
  const std::vector<Measurement> stream = stream_for(estimator_name);
  const auto estimator = intercept::estimation::make_estimator(estimator_name);
  intercept::bench::time_updates(state, *estimator, stream, kWarmup);
}

[[maybe_unused]] const bool kRegistered = [] {
  for (const char* name : {"paper-queue", "ekf-ballistic", "ekf-drag", "ekf-drag-k", "ukf-drag"}) {
    benchmark::RegisterBenchmark((std::string("BM_Update/") + name).c_str(), BM_Update,
                                 std::string(name));
  }
  return true;
}();

}  // namespace
