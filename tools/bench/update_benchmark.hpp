#pragma once
// The timed loop shared by the BM_Update/<estimator> benchmarks: per accepted
// measurement in steady state. The stream is precomputed; when it runs out the
// estimator is reset and warmed up again outside the timing.

#include <benchmark/benchmark.h>

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <random>
#include <vector>

#include "intercept/estimation/estimator.hpp"
#include "intercept/prediction/predictor.hpp"

namespace intercept::bench {

/// A 200 Hz measurement stream of `samples` positions of the flight from
/// `start` under `truth` (rk4, 0.1 ms), with 2 mm Gaussian noise per axis (seed 1).
inline std::vector<estimation::Measurement> noisy_stream(
    const prediction::FlightModel::Options& truth, const prediction::BallState& start,
    int samples) {
  constexpr double kRateHz = 200.0;
  constexpr double kSigma = 0.002;
  prediction::PredictorOptions options;
  options.dt_s = 1e-4;
  options.stop = prediction::StopRule::horizon((samples - 1) / kRateHz);
  const prediction::Predictor predictor(prediction::FlightModel(truth), options);
  const prediction::PredictedPath path = predictor.predict(start);
  std::mt19937 rng(1);
  std::normal_distribution<double> noise(0.0, kSigma);
  std::vector<estimation::Measurement> stream;
  for (int i = 0; i < samples; ++i) {
    const prediction::PathPoint truth_point = path.at(i / kRateHz);
    estimation::Measurement m;
    m.t_s = truth_point.t_s;
    const double nx = noise(rng), ny = noise(rng), nz = noise(rng);
    m.p_world = truth_point.p_world + Eigen::Vector3d(nx, ny, nz);
    m.R = Eigen::Matrix3d::Identity() * kSigma * kSigma;
    stream.push_back(m);
  }
  return stream;
}

inline void time_updates(benchmark::State& state, estimation::Estimator& estimator,
                         const std::vector<estimation::Measurement>& stream,
                         std::size_t warm_frames) {
  const auto warm_up = [&] {
    estimator.reset();
    for (std::size_t i = 0; i < warm_frames; ++i) estimator.update(stream[i]);
  };
  warm_up();
  std::size_t next = warm_frames;
  std::int64_t accepted = 0;
  for (auto _ : state) {
    if (next == stream.size()) {
      state.PauseTiming();
      warm_up();
      next = warm_frames;
      state.ResumeTiming();
    }
    const estimation::UpdateResult result = estimator.update(stream[next++]);
    benchmark::DoNotOptimize(result);
    accepted += estimation::accepted(result.status) ? 1 : 0;
  }
  state.counters["accepted_fraction"] =
      static_cast<double>(accepted) / static_cast<double>(state.iterations());
}

}  // namespace intercept::bench
