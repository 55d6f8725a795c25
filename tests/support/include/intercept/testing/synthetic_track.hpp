#pragma once
// Synthetic ball tracks for tests: the truth integrated by the prediction
// module (rk4, fine step), optionally driven by white acceleration noise,
// sampled at a camera rate, with Gaussian measurement noise.

#include <Eigen/Core>

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "intercept/estimation/measurement.hpp"
#include "intercept/prediction/flight_model.hpp"
#include "intercept/prediction/predictor.hpp"

namespace intercept::testing {

struct SyntheticTrackOptions {
  /// Truth model; the default is a real ball with k = 0.15 1/m and no spin.
  prediction::FlightModel::Options truth = default_truth();
  Eigen::Vector3d p0_world{0.0, 0.0, 1.5};
  Eigen::Vector3d v0_world{4.0, 1.0, 3.0};
  Eigen::Vector3d spin_world = Eigen::Vector3d::Zero();  ///< [rad/s]
  double rate_hz = 200.0;
  double duration_s = 0.5;
  double noise_sigma_m = 0.002;  ///< per axis, isotropic
  std::uint32_t seed = 1;
  double truth_dt_s = 1e-4;
  /// Continuous white acceleration noise PSD per axis [m^2/s^3] driving the
  /// truth (the process noise of the filters' white-acceleration model). With
  /// q > 0 the truth is integrated with rk4 steps of truth_dt_s, each followed
  /// by the exact Brownian increments of that step: dv ~ N(0, q h),
  /// dp ~ N(0, q h^3/3), cov(dp, dv) = q h^2/2 per axis (own RNG stream from
  /// `seed`, so the measurement noise stays the same). 0 = deterministic truth.
  double accel_noise_psd = 0.0;

  static prediction::FlightModel::Options default_truth() {
    prediction::FlightModel::Options options;
    options.drag = prediction::DragModel::direct_k(0.15);
    return options;
  }
};

struct SyntheticTrack {
  std::vector<estimation::Measurement> measurements;  ///< noisy, R = sigma^2 I
  std::vector<prediction::PathPoint> truth;           ///< at the measurement times
};

SyntheticTrack make_synthetic_track(const SyntheticTrackOptions& options);

/// Writes measurements as a `t,x,y,z` track file (estimation::write_track: no
/// sigma columns, round-trip number formatting). Throws what write_track throws.
void write_measurements(const std::string& path,
                        std::span<const estimation::Measurement> measurements);

}  // namespace intercept::testing
