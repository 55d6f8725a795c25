// Segmentation into free flights: synthetic tracks with known impacts and
// gaps, and the recorded pam-o80 tracks.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <random>
#include <vector>

#include "intercept/estimation/segmentation.hpp"
#include "intercept/estimation/track_io.hpp"
#include "intercept/estimation/trajectory_fit.hpp"
#include "intercept/prediction/error.hpp"
#include "intercept/prediction/predictor.hpp"
#include "intercept/testing/statistics.hpp"
#include "intercept/testing/synthetic_track.hpp"

namespace intercept::estimation {
namespace {

namespace fs = std::filesystem;

// A flight leg: initial state at t_start, flown until the next leg starts.
struct Leg {
  double t_start_s = 0.0;
  prediction::PredictedPath path;
};

prediction::FlightModel::Options truth_model() {
  return testing::SyntheticTrackOptions::default_truth();  // real ball, k = 0.15 1/m
}

prediction::PredictedPath fly(const Eigen::Vector3d& p, const Eigen::Vector3d& v,
                              const Eigen::Vector3d& spin, const prediction::StopRule& stop) {
  prediction::PredictorOptions options;
  options.dt_s = 1e-4;
  options.stop = stop;
  const prediction::Predictor predictor(prediction::FlightModel(truth_model()), options);
  prediction::BallState state;
  state.p_world = p;
  state.v_world = v;
  state.spin_world = spin;
  return predictor.predict(state);
}

// Samples the legs at `rate_hz` until t_end with Gaussian noise.
Track sample_legs(const std::vector<Leg>& legs, double t_end_s, double rate_hz, double sigma_m,
                  unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma_m);
  Track track;
  track.source = "synthetic";
  for (int i = 0;; ++i) {
    const double t = i / rate_hz;
    if (t > t_end_s) break;
    std::size_t leg = 0;
    while (leg + 1 < legs.size() && legs[leg + 1].t_start_s <= t) ++leg;
    const prediction::PathPoint point = legs[leg].path.at(t - legs[leg].t_start_s);
    TrackSample sample;
    sample.t_s = t;
    sample.p_world = point.p_world + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    track.samples.push_back(sample);
  }
  return track;
}

// Index of the first sample at or after time t.
std::size_t first_sample_after(const Track& track, double t_s) {
  std::size_t i = 0;
  while (i < track.size() && track.samples[i].t_s < t_s) ++i;
  return i;
}

struct BounceAndHit {
  Track track;
  double t_bounce_s = 0.0;
  double t_hit_s = 0.0;
};

// Launch, table bounce (restitution 0.9 on v_z, 0.85 friction on v_xy), a
// racket hit that sends the ball back, then free flight.
BounceAndHit make_bounce_and_hit(double rate_hz, double sigma_m, unsigned seed,
                                 const Eigen::Vector3d& spin) {
  BounceAndHit out;
  std::vector<Leg> legs(3);
  legs[0].path = fly({0.0, 3.0, 1.4}, {0.6, -4.5, 1.2}, spin, prediction::StopRule::ground(0.78));
  out.t_bounce_s = legs[0].path.final().t_s;
  Eigen::Vector3d v = legs[0].path.final().v_world;
  v.x() *= 0.85;
  v.y() *= 0.85;
  v.z() = -0.9 * v.z();
  legs[1].t_start_s = out.t_bounce_s;
  legs[1].path = fly(legs[0].path.final().p_world, v, -spin, prediction::StopRule::horizon(0.33));
  out.t_hit_s = out.t_bounce_s + 0.33;
  const prediction::PathPoint before_hit = legs[1].path.final();
  legs[2].t_start_s = out.t_hit_s;
  legs[2].path =
      fly(before_hit.p_world, {-0.4, 4.0, 2.0}, spin, prediction::StopRule::horizon(0.5));
  out.track = sample_legs(legs, out.t_hit_s + 0.45, rate_hz, sigma_m, seed);
  return out;
}

TEST(Segmentation, BounceAndRacketHitSplitAtTheRightSamples) {
  for (unsigned seed = 1; seed <= 5; ++seed) {
    SCOPED_TRACE(seed);
    // GIVEN a synthetic track at 200 Hz, 2 mm noise: flight, table bounce, flight, racket hit,
    // flight
    const BounceAndHit data = make_bounce_and_hit(200.0, 0.002, seed, Eigen::Vector3d::Zero());
    // WHEN it is segmented
    const std::vector<FlightSegment> segments = segment_free_flights(data.track);
    // THEN there are three free flights, cut within 2 samples of each impact
    ASSERT_EQ(segments.size(), 3u);
    const std::size_t bounce = first_sample_after(data.track, data.t_bounce_s);
    const std::size_t hit = first_sample_after(data.track, data.t_hit_s);
    EXPECT_EQ(segments[0].begin, 0u);
    EXPECT_EQ(segments[0].end_reason, SegmentEnd::kImpact);
    EXPECT_NEAR(static_cast<double>(segments[0].end), static_cast<double>(bounce), 2.0);
    EXPECT_NEAR(static_cast<double>(segments[1].begin), static_cast<double>(bounce), 2.0);
    EXPECT_EQ(segments[1].end_reason, SegmentEnd::kImpact);
    EXPECT_NEAR(static_cast<double>(segments[1].end), static_cast<double>(hit), 2.0);
    EXPECT_NEAR(static_cast<double>(segments[2].begin), static_cast<double>(hit), 2.0);
    EXPECT_EQ(segments[2].end, data.track.size());
    EXPECT_EQ(segments[2].end_reason, SegmentEnd::kTrackEnd);
    // AND no sample of a clean track is thrown away as an outlier
    for (const FlightSegment& s : segments) EXPECT_TRUE(s.outliers.empty());
  }
}

TEST(Segmentation, RecordedRateAndSpinDoNotChangeTheCuts) {
  // GIVEN the same kind of track at 180 Hz with a 150 rad/s spinning ball (Magnus)
  const Eigen::Vector3d spin(150.0, 0.0, 0.0);
  const BounceAndHit data = make_bounce_and_hit(180.0, 0.001, 7, spin);
  const std::vector<FlightSegment> segments = segment_free_flights(data.track);
  ASSERT_EQ(segments.size(), 3u);
  EXPECT_NEAR(static_cast<double>(segments[0].end),
              static_cast<double>(first_sample_after(data.track, data.t_bounce_s)), 2.0);
  EXPECT_NEAR(static_cast<double>(segments[2].begin),
              static_cast<double>(first_sample_after(data.track, data.t_hit_s)), 2.0);
}

Track clean_flight(const Eigen::Vector3d& spin, unsigned seed) {
  std::vector<Leg> legs(1);
  legs[0].path = fly({0.0, 3.0, 1.0}, {0.5, -5.0, 3.5}, spin, prediction::StopRule::horizon(0.8));
  return sample_legs(legs, 0.7, 200.0, 0.002, seed);
}

TEST(Segmentation, ACleanFlightIsNotSplit) {
  for (const Eigen::Vector3d& spin : {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(200, 0, 50)}) {
    for (unsigned seed = 1; seed <= 3; ++seed) {
      SCOPED_TRACE(seed);
      // GIVEN one 0.7 s free flight (with and without spin)
      const Track track = clean_flight(spin, seed);
      // WHEN segmented  THEN it is one segment holding every sample
      const std::vector<FlightSegment> segments = segment_free_flights(track);
      ASSERT_EQ(segments.size(), 1u);
      EXPECT_EQ(segments[0].begin, 0u);
      EXPECT_EQ(segments[0].end, track.size());
      EXPECT_EQ(segments[0].sample_count(), track.size());
      EXPECT_DOUBLE_EQ(segments[0].duration_s(), track.samples.back().t_s);
    }
  }
}

TEST(Segmentation, AGapSplits) {
  // GIVEN a clean flight with the samples of 0.30 s .. 0.45 s missing
  Track track = clean_flight(Eigen::Vector3d::Zero(), 4);
  const std::size_t gap_begin = first_sample_after(track, 0.30);
  const std::size_t gap_end = first_sample_after(track, 0.45);
  track.samples.erase(track.samples.begin() + static_cast<std::ptrdiff_t>(gap_begin),
                      track.samples.begin() + static_cast<std::ptrdiff_t>(gap_end));
  // WHEN segmented with a 0.1 s gap limit
  SegmentationOptions options;
  options.max_gap_s = 0.1;
  const std::vector<FlightSegment> segments = segment_free_flights(track, options);
  // THEN the gap is the only cut
  ASSERT_EQ(segments.size(), 2u);
  EXPECT_EQ(segments[0].end, gap_begin);
  EXPECT_EQ(segments[0].end_reason, SegmentEnd::kGap);
  EXPECT_EQ(segments[1].begin, gap_begin);
  EXPECT_EQ(segments[1].end, track.size());
  // AND with a longer gap limit the flight stays whole (no impact in the gap)
  options.max_gap_s = 0.2;
  EXPECT_EQ(segment_free_flights(track, options).size(), 1u);
}

TEST(Segmentation, AnIsolatedOutlierIsLeftOutNotCut) {
  // GIVEN a clean flight with one sample 5 cm off
  Track track = clean_flight(Eigen::Vector3d::Zero(), 5);
  const std::size_t bad = 60;
  track.samples[bad].p_world.z() += 0.05;
  const std::vector<FlightSegment> segments = segment_free_flights(track);
  // THEN it is one segment with that sample as its only outlier
  ASSERT_EQ(segments.size(), 1u);
  EXPECT_EQ(segments[0].outliers, std::vector<std::size_t>{bad});
  EXPECT_EQ(segments[0].sample_count(), track.size() - 1);
  const std::vector<std::size_t> indices = segments[0].sample_indices();
  EXPECT_EQ(std::count(indices.begin(), indices.end(), bad), 0);
}

TEST(Segmentation, EstimatesTheNoiseLevel) {
  // GIVEN a clean 2 mm flight  THEN the robust noise estimate is 2 mm within 15%
  const Track track = clean_flight(Eigen::Vector3d::Zero(), 6);
  const Eigen::Vector3d sigma = estimate_noise_sigma(track, 0.1);
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(sigma[a], 0.002, 0.0003);
}

TEST(Segmentation, OptionsAreValidated) {
  SegmentationOptions options;
  options.max_gap_s = 0.0;
  EXPECT_THROW(options.validate(), Error);
  options = {};
  options.min_segment_samples = 2;
  EXPECT_THROW(options.validate(), Error);
  options = {};
  options.gate_chi2 = std::nan("");
  EXPECT_THROW(options.validate(), Error);
  EXPECT_NO_THROW(SegmentationOptions{}.validate());
}

// ---------------------------------------------------------------------------
fs::path recorded_dir() { return fs::path(INTERCEPT_SHARED_DIR) / "data/tracks/pam-o80"; }

std::vector<fs::path> recorded_tracks() {
  std::vector<fs::path> files;
  if (!fs::is_directory(recorded_dir())) return files;
  for (const auto& entry : fs::directory_iterator(recorded_dir())) {
    if (entry.path().extension() == ".csv") files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

TEST(SegmentationRecorded, EveryTrackGivesFreeFlightSegments) {
  const std::vector<fs::path> files = recorded_tracks();
  if (files.empty()) GTEST_SKIP() << "no recorded tracks in " << recorded_dir();
  // Gravity + drag + Magnus, k and spin free: a drag-only fit leaves centimetres on
  // the spinning balls after racket hits (NOTES), so it cannot tell a free flight.
  TrajectoryFitOptions fit_options;
  fit_options.fit_spin = true;
  fit_options.compute_covariance = false;
  std::vector<double> rms;
  for (const fs::path& file : files) {
    SCOPED_TRACE(file.string());
    // GIVEN a recorded pam-o80 track (launcher shot, bounces, racket hits)
    const Track track = read_track(file.string());
    // WHEN it is segmented
    const std::vector<FlightSegment> segments = segment_free_flights(track);
    // THEN it has at least one free flight, and each is a free flight: the flight
    // model leaves millimetres RMS, 35 mm at most (an impact inside would leave decimetres)
    ASSERT_FALSE(segments.empty());
    for (const FlightSegment& segment : segments) {
      const std::vector<Measurement> ms = segment_measurements(track, segment, 0.002);
      const TrajectoryFitResult fit = fit_trajectory(ms, segment.t_start_s, fit_options);
      EXPECT_LT(fit.rms_m, 0.01) << "segment " << segment.t_start_s << ".." << segment.t_end_s;
      EXPECT_LT(fit.max_residual_m, 0.035)
          << "segment " << segment.t_start_s << ".." << segment.t_end_s;
      rms.push_back(fit.rms_m);
    }
  }
  EXPECT_LT(testing::median(rms), 0.004);
}

}  // namespace
}  // namespace intercept::estimation
