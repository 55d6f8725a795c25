#pragma once
// Segmentation of a recorded track into free flights.
//
// A track (a ball launcher's shot, table bounces, racket hits) is split at
// impacts and at time gaps. Impacts are velocity discontinuities, found by a
// residual test against the flight model, not by a threshold on z:
//
//   1. A segment starts with `min_fit_samples` consecutive samples whose
//      joint fit is consistent (fit chi-square below its 99.9% quantile,
//      Wilson-Hilferty); otherwise its first sample is dropped and the test
//      repeated.
//   2. The reference model is fitted to the newest samples of the segment
//      (a sliding window of `window_s`) by Gauss-Newton: unknowns the state
//      [p, v] at the newest sample and a constant acceleration bias b, which
//      absorbs the Magnus force and any drag error over the window (Gaussian
//      prior, sigma `accel_bias_prior_sigma`):
//          dp/dt = v,   dv/dt = a_model(v) + b,   a_model = g - k(|v|)|v| v
//      (prediction::FlightModel, Jacobians by automatic differentiation).
//   3. Each new sample z_j is tested against the prediction h_j with
//          d2 = r^T S^-1 r,   r = z_j - h_j,   S = R_j + s_m^2 I + J_j P J_j^T
//      (R_j the measurement noise, s_m `model_sigma_m`, P the fit's parameter
//      covariance). d2 <= gate_chi2 (3 dof) accepts it and the window is
//      re-fitted. `confirm_samples` consecutive failures are an impact: the
//      segment ends before the first failing sample, then up to
//      `max_refine_samples` earlier samples move to the next segment when the
//      next segment's fit explains them better (an impact just before a
//      sample deviates too little to fail). Fewer consecutive failures
//      followed by a pass are noise (kept) or, with d2 > outlier_chi2,
//      isolated outliers (left out of the segment).
//   4. A gap longer than `max_gap_s` between samples ends the segment.
//   5. Segments with fewer than `min_segment_samples` samples are dropped.
//
// Time column check (check_time_column, run by segment_free_flights and
// stream_free_flights before any segmenting): a track whose median sample
// period lies outside [min_median_period_s, max_median_period_s] (0.1 ms, 1 s)
// or whose 95th-percentile speed |p_i+1 - p_i| / (t_i+1 - t_i) exceeds
// max_p95_speed_m_s (100 m/s) is an intercept::Error naming `--time-scale S`
// (it multiplies the time column, ReadOptions::time_scale) with the power of
// 1000 that brings the median period nearest 10 ms (1e-9 for nanoseconds). The
// check costs O(N log N) on the samples and runs before the segmentation, so a
// file in the wrong unit fails at reading speed.
//
// Bounded work. Each sample costs at most a fit over max_window_samples
// observations (the window is capped by samples as well as by window_s), and
// each model propagation at most max_propagation_steps RK4 steps (beyond that
// the step grows past max_step_s): a span of many seconds between samples
// (max_gap_s huge) or a time column in the wrong unit cannot make the
// segmentation run unbounded. Neither cap binds on tracks that pass the time
// column check with the default window and a max_gap_s up to 0.5 s (a 0.15 s
// window holds at most 1500 samples at 10 kHz; a propagation spans at most
// (min_fit_samples - 1) max_gap_s = 2.5 s). The pam-o80 segmentations are
// bit-for-bit those without the caps.
//
// Noise R_j: the track's sx, sy, sz when present, else noise_sigma_m when > 0,
// else per-axis sigma estimated from the track (estimate_noise_sigma()).
// Frame and units: ENU world frame, z up; SI units.

#include <Eigen/Core>

#include <cstddef>
#include <functional>
#include <optional>
#include <span>
#include <vector>

#include "intercept/estimation/measurement.hpp"
#include "intercept/estimation/track.hpp"
#include "intercept/estimation/track_io.hpp"
#include "intercept/prediction/flight_model.hpp"

namespace intercept::estimation {

struct SegmentationOptions {
  /// Gravity and drag of the reference model (Morrison drag by default).
  prediction::FlightModel::Options model;
  /// A larger time step between consecutive samples ends a segment [s].
  double max_gap_s = 0.1;
  /// Per-axis position noise [m] for tracks without sx, sy, sz; 0 = estimate it.
  double noise_sigma_m = 0.0;
  /// Floor of the estimated noise sigma [m].
  double min_noise_sigma_m = 5e-4;
  /// Model-error allowance added in quadrature to the noise [m].
  double model_sigma_m = 1e-3;
  /// Sliding window of the reference fit [s] (at least min_fit_samples samples).
  double window_s = 0.15;
  /// Samples of the initial fit of a segment, before testing starts.
  int min_fit_samples = 6;
  /// Chi-square gate (3 dof) on the new sample's residual; 16.27 = 99.9%.
  double gate_chi2 = 16.27;
  /// Consecutive failing samples that make an impact.
  int confirm_samples = 3;
  /// A failing sample followed by a pass is left out as an outlier when its
  /// d2 exceeds this (30: p = 1e-6 for 3 dof), else it is kept (noise).
  double outlier_chi2 = 30.0;
  /// Shorter segments are dropped.
  int min_segment_samples = 10;
  /// Prior sigma of the acceleration bias b [m/s^2].
  double accel_bias_prior_sigma = 3.0;
  /// Samples before the first failing one that may move to the next segment.
  int max_refine_samples = 2;
  /// Largest RK4 step of the reference model [s].
  double max_step_s = 0.005;
  /// Most RK4 steps of one propagation (2.5 s at max_step_s); beyond, the step grows.
  int max_propagation_steps = 500;
  /// Most observations in the sliding window, whatever window_s holds.
  int max_window_samples = 2048;
  /// Time column check (header): range of the median sample period [s] ...
  double min_median_period_s = 1e-4;
  double max_median_period_s = 1.0;
  /// ... and the largest 95th-percentile speed between consecutive samples [m/s].
  double max_p95_speed_m_s = 100.0;
  /// Throws intercept::Error naming the first invalid field.
  void validate() const;
};

/// kSampleCap: a free flight longer than the streaming cap, split there
/// (stream_free_flights; never from segment_free_flights).
enum class SegmentEnd { kImpact, kGap, kTrackEnd, kSampleCap };
const char* to_string(SegmentEnd end);

/// One free flight: the samples [begin, end) of the track minus `outliers`.
struct FlightSegment {
  std::size_t begin = 0;
  std::size_t end = 0;
  /// Indices in [begin, end) left out as isolated outliers (sorted).
  std::vector<std::size_t> outliers;
  SegmentEnd end_reason = SegmentEnd::kTrackEnd;
  double t_start_s = 0.0;  ///< time of the first sample
  double t_end_s = 0.0;    ///< time of the last sample

  std::size_t sample_count() const { return end - begin - outliers.size(); }
  double duration_s() const { return t_end_s - t_start_s; }
  /// The track indices of the segment's samples (outliers left out), increasing.
  std::vector<std::size_t> sample_indices() const;
};

/// The time column check of the header; does nothing for fewer than 2 samples.
/// Throws intercept::Error naming the track's source, the median period or the
/// speed, and `--time-scale S` with a suggested S.
void check_time_column(const Track& track, const SegmentationOptions& options = {});

/// Splits `track` into free-flight segments (in time order). Throws
/// intercept::Error for invalid options, a track that does not validate, or
/// one that fails check_time_column.
std::vector<FlightSegment> segment_free_flights(const Track& track,
                                                const SegmentationOptions& options = {});

// ---------------------------------------------------------------------------
// Streaming: tracks too long to hold (a 10-million-row file), bounded memory.
//
// The reader's samples are collected into blocks of at most max_block_samples
// and each block is segmented as above; only the block is held. A track of at
// most max_block_samples samples is one block: exactly segment_free_flights.
// Longer tracks: the block's last segment, when it starts in the block's second
// half, is held back and segmented again at the start of the next block (with
// the samples after it); otherwise the next block starts after the last
// segment, or a short tail (to catch a segment starting there) before the end.
// A free flight still open at the end of a block it started in the first half
// of (longer than max_block_samples / 2 samples) is split there: its end is
// SegmentEnd::kSampleCap and the flight continues as a new segment.
// The noise sigma (when estimated) comes from the first block and is kept for
// the whole track, so every block is tested against the same noise.
//
// Memory: the block (max_block_samples samples, ~120 bytes each with the
// segmenter's buffers) plus what on_block keeps; the default 2^17 = 131072
// samples is 12 minutes at 180 Hz, ~16 MB.

struct SegmentStreamOptions {
  std::size_t max_block_samples = std::size_t{1} << 17;
  /// Throws intercept::Error unless max_block_samples >= 64 and >= 8 * min_segment_samples.
  void validate(const SegmentationOptions& segmentation) const;
};

struct SegmentStreamStats {
  std::size_t samples = 0;         ///< samples read
  std::size_t blocks = 0;          ///< blocks segmented
  std::size_t segments = 0;        ///< segments handed to on_block
  std::size_t split_segments = 0;  ///< of them, ended by kSampleCap
  /// The per-axis noise sigma the segmentation used [m] (nullopt: the track's sx, sy, sz).
  std::optional<Eigen::Vector3d> noise_sigma_m;
};

/// Called once per block with the block (a Track of consecutive samples of
/// the file, source set) and its segments in time order, indices into the
/// block. Both are valid only during the call.
using SegmentBlockHandler =
    std::function<void(const Track& block, std::span<const FlightSegment> segments)>;

/// Reads `reader` to its end, segmenting as described above. Throws
/// intercept::Error for invalid options, for what the reader throws, when the
/// first block fails check_time_column (before it is segmented), and when the
/// stream has no good row (TrackReader::require_rows).
SegmentStreamStats stream_free_flights(TrackReader& reader, const SegmentationOptions& options,
                                       const SegmentStreamOptions& stream,
                                       const SegmentBlockHandler& on_block);

/// The segment's samples as Measurements (Track::measurement with default_sigma_m).
std::vector<Measurement> segment_measurements(const Track& track, const FlightSegment& segment,
                                              double default_sigma_m);

/// Robust per-axis position noise [m]: residuals of local quadratic fits over
/// 7 consecutive samples (no gap above max_gap_s), at the centre sample,
/// scaled by 1 / sqrt(1 - leverage); sigma = 1.4826 median |residual|.
/// Returns NaN components when the track has no such window.
Eigen::Vector3d estimate_noise_sigma(const Track& track, double max_gap_s);

}  // namespace intercept::estimation
