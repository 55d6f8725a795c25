#pragma once
// Track: the samples of one recorded (or simulated) ball track, as read from
// a track file (track_io.hpp, ARCHITECTURE.md "Track files").
//
// Frame and units: positions p_world in the ENU world frame, z up [m] (a y-up
// file is rotated on reading); time t [s], strictly increasing; optional
// per-axis standard deviation sigma [m] of each position (the file's
// sx, sy, sz columns). A sample becomes an estimator Measurement with
// R = diag(sigma^2), or sigma = default_sigma_m on every axis when the track
// carries none.

#include <Eigen/Core>

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "intercept/estimation/measurement.hpp"

namespace intercept::estimation {

struct TrackSample {
  double t_s = 0.0;
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();
  std::optional<Eigen::Vector3d> sigma_m;  ///< per-axis standard deviation [m], if known
};

struct Track {
  /// Where the samples came from (the file name); used in messages.
  std::string source;
  std::vector<TrackSample> samples;

  std::size_t size() const { return samples.size(); }
  bool empty() const { return samples.empty(); }
  /// True when every sample carries a sigma (and there is at least one sample).
  bool has_sigma() const;
  /// Median of the intervals between consecutive samples [s] (the frame
  /// period); 0 with fewer than two samples.
  double median_period_s() const;

  /// Sample i as a Measurement: R = diag(sigma^2), or default_sigma_m^2 I
  /// when the sample has no sigma.
  Measurement measurement(std::size_t i, double default_sigma_m) const;
  std::vector<Measurement> measurements(double default_sigma_m) const;

  /// Throws intercept::Error naming the source and sample index unless every
  /// time and position is finite, every sigma finite and > 0, and time is
  /// strictly increasing.
  void validate() const;
};

}  // namespace intercept::estimation
