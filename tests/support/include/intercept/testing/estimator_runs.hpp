#pragma once
// Test helpers that drive an estimator (built by name) over synthetic tracks:
// the Monte-Carlo average NEES of the [p, v] block at chosen times, and
// estimate comparison.

#include <gtest/gtest.h>

#include <Eigen/Core>

#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "intercept/estimation/estimator_registry.hpp"
#include "intercept/testing/statistics.hpp"
#include "intercept/testing/synthetic_track.hpp"

namespace intercept::testing {

/// NEES of the [p, v] block (first 6 entries of the covariance) of `estimate`
/// against the truth point at the estimate's time.
inline double pv_nees(const estimation::Estimate& estimate, const prediction::PathPoint& truth) {
  Eigen::VectorXd error(6);
  error << estimate.p_world - truth.p_world, estimate.v_world - truth.v_world;
  return nees(error, estimate.covariance.topLeftCorner(6, 6));
}

/// Average over `runs` tracks (seeds first_seed, first_seed + 1, ...) of the
/// [p, v] NEES of `estimator_name` right after the sample at each check time.
/// When that sample was rejected, the NEES is taken at the estimate's own time
/// (the last accepted sample). Runs with no estimate yet at a check time fail
/// the calling test.
inline std::vector<double> average_pv_nees(const std::string& estimator_name,
                                           const estimation::EstimatorConfig& config,
                                           SyntheticTrackOptions track_options, int runs,
                                           const std::vector<double>& check_times_s,
                                           std::uint32_t first_seed = 1) {
  std::vector<double> sums(check_times_s.size(), 0.0);
  for (int run = 0; run < runs; ++run) {
    track_options.seed = first_seed + static_cast<std::uint32_t>(run);
    const SyntheticTrack track = make_synthetic_track(track_options);
    const auto estimator = estimation::make_estimator(estimator_name, config);
    std::size_t last_accepted = 0;
    std::size_t next_check = 0;
    for (std::size_t i = 0; i < track.measurements.size() && next_check < check_times_s.size();
         ++i) {
      if (estimation::accepted(estimator->update(track.measurements[i]).status)) {
        last_accepted = i;
      }
      if (std::abs(track.measurements[i].t_s - check_times_s[next_check]) < 1e-9) {
        const std::optional<estimation::Estimate> estimate = estimator->estimate();
        EXPECT_TRUE(estimate.has_value()) << estimator_name << " run " << run;
        if (!estimate) return {};
        sums[next_check] += pv_nees(*estimate, track.truth[last_accepted]);
        ++next_check;
      }
    }
    EXPECT_EQ(next_check, check_times_s.size()) << "check times must be sample times";
  }
  for (double& sum : sums) sum /= runs;
  return sums;
}

/// Exact (bitwise) equality of two optional estimates, with a readable failure.
inline ::testing::AssertionResult identical(const std::optional<estimation::Estimate>& a,
                                            const std::optional<estimation::Estimate>& b) {
  if (a.has_value() != b.has_value()) {
    return ::testing::AssertionFailure() << "one estimate is missing";
  }
  if (!a) return ::testing::AssertionSuccess();
  if (a->t_s != b->t_s) return ::testing::AssertionFailure() << "t " << a->t_s << " vs " << b->t_s;
  if (a->p_world != b->p_world) {
    return ::testing::AssertionFailure()
           << "p [" << a->p_world.transpose() << "] vs [" << b->p_world.transpose() << "]";
  }
  if (a->v_world != b->v_world) {
    return ::testing::AssertionFailure()
           << "v [" << a->v_world.transpose() << "] vs [" << b->v_world.transpose() << "]";
  }
  if (a->covariance.rows() != b->covariance.rows() ||
      a->covariance.cols() != b->covariance.cols() || a->covariance != b->covariance) {
    return ::testing::AssertionFailure() << "covariances differ";
  }
  if (a->drag_k != b->drag_k) return ::testing::AssertionFailure() << "drag_k differs";
  if (a->spin_world.has_value() != b->spin_world.has_value() ||
      (a->spin_world && *a->spin_world != *b->spin_world)) {
    return ::testing::AssertionFailure() << "spin differs";
  }
  return ::testing::AssertionSuccess();
}

}  // namespace intercept::testing
