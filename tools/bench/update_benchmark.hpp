#pragma once
// The timed loop shared by the BM_Update/<estimator> benchmarks: per accepted
// measurement in steady state. The stream is precomputed; when it runs out the
// estimator is reset and warmed up again outside the timing.

#include <benchmark/benchmark.h>

#include <cstddef>
#include <cstdint>
#include <vector>

#include "intercept/estimation/estimator.hpp"

namespace intercept::bench {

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
