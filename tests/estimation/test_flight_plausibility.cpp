// Plausibility of fitted segments (flight_plausibility.hpp), the time column
// check before segmenting and the segmentation's bounded work
// (segmentation.hpp), and ReadOptions::time_scale (track_io.hpp).

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "intercept/estimation/flight_plausibility.hpp"
#include "intercept/estimation/segmentation.hpp"
#include "intercept/estimation/track_io.hpp"
#include "intercept/estimation/trajectory_fit.hpp"
#include "intercept/prediction/error.hpp"
#include "intercept/testing/synthetic_track.hpp"

namespace intercept::estimation {
namespace {

namespace fs = std::filesystem;

// A ball rolling on a table: `speed` along x, z constant, 2 mm noise, 180 Hz, 1 s.
std::vector<Measurement> rolling_ball(double speed_m_s = 1.0) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.002);
  std::vector<Measurement> out;
  for (int i = 0; i <= 180; ++i) {
    Measurement m;
    m.t_s = i / 180.0;
    m.p_world = Eigen::Vector3d(speed_m_s * m.t_s, 0.5, 0.76) +
                Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    m.R = Eigen::Matrix3d::Identity() * 0.002 * 0.002;
    out.push_back(m);
  }
  return out;
}

FlightPlausibility fit_and_check(const std::vector<Measurement>& ms, bool fit_spin,
                                 TrajectoryFitResult* fit_out = nullptr) {
  TrajectoryFitOptions options;
  options.fit_spin = fit_spin;
  const TrajectoryFitResult fit = fit_trajectory(ms, ms.front().t_s, options);
  if (fit_out) *fit_out = fit;
  return check_flight_plausibility(fit, ms);
}

TEST(FlightPlausibility, ARollingBallIsNotBallisticWithEitherModel) {
  // GIVEN a ball rolling at 1 m/s without gravity's curvature
  const std::vector<Measurement> ms = rolling_ball();
  for (const bool spin : {false, true}) {
    // WHEN it is fitted with drag (spin false) or drag + Magnus (spin true)
    TrajectoryFitResult fit;
    const FlightPlausibility p = fit_and_check(ms, spin, &fit);
    // THEN it is flagged, with a reason
    EXPECT_FALSE(p.ballistic) << (spin ? "drag-magnus" : "drag") << ": chi2 " << p.reduced_chi2
                              << ", g " << p.gravity_m_s2 << ", spin " << fit.spin_world.norm();
    EXPECT_FALSE(p.reason.empty());
    std::cout << (spin ? "drag-magnus" : "drag") << ": " << p.reason << "\n";
  }
}

TEST(FlightPlausibility, AFasterRollingBallFailsTheLiftTest) {
  // GIVEN a ball rolling at 2 m/s: the lift that cancels gravity needs ~860 rad/s (< 1000)
  const std::vector<Measurement> ms = rolling_ball(2.0);
  // WHEN fitted with drag + Magnus
  const FlightPlausibility p = fit_and_check(ms, true);
  // THEN the Magnus lift cancelling gravity at a huge spin ratio flags it
  EXPECT_FALSE(p.ballistic);
  EXPECT_GT(p.lift_fraction, 0.5);
  EXPECT_NE(p.reason.find("lift"), std::string::npos) << p.reason;
}

TEST(FlightPlausibility, ASpinningSyntheticFlightIsBallistic) {
  // GIVEN clean flights (k = 0.15 1/m, 2 mm noise, 200 Hz), one with 80 rad/s of topspin
  for (const double spin : {0.0, 80.0}) {
    testing::SyntheticTrackOptions track;
    track.spin_world = Eigen::Vector3d(0.0, spin, 0.0);
    track.duration_s = 0.6;
    const std::vector<Measurement> ms = testing::make_synthetic_track(track).measurements;
    // WHEN fitted with drag + Magnus
    const FlightPlausibility p = fit_and_check(ms, true);
    // THEN it is a free flight: chi-square near 1 and gravity near 9.81
    EXPECT_TRUE(p.ballistic) << "spin " << spin << ": " << p.reason;
    EXPECT_LT(p.reduced_chi2, 2.0);
    EXPECT_NEAR(p.gravity_m_s2, 9.81, 5.0 * p.gravity_sigma_m_s2 + 0.1);
  }
}

TEST(FlightPlausibility, FlagsParametersOutsidePhysicalRanges) {
  const std::vector<Measurement> ms = testing::make_synthetic_track({}).measurements;
  TrajectoryFitOptions options;
  options.fit_spin = true;
  const TrajectoryFitResult good = fit_trajectory(ms, ms.front().t_s, options);
  ASSERT_TRUE(check_flight_plausibility(good, ms).ballistic);
  TrajectoryFitResult heavy = good;
  heavy.drag_k = 1.5;
  EXPECT_NE(check_flight_plausibility(heavy, ms).reason.find("drag k"), std::string::npos);
  TrajectoryFitResult spun = good;
  spun.spin_world = Eigen::Vector3d(0.0, 1500.0, 0.0);
  EXPECT_NE(check_flight_plausibility(spun, ms).reason.find("spin"), std::string::npos);
  TrajectoryFitResult fast = good;
  fast.v_world = Eigen::Vector3d(150.0, 0.0, 0.0);
  EXPECT_NE(check_flight_plausibility(fast, ms).reason.find("speed"), std::string::npos);
  // Mismatched residuals and bad options are errors.
  EXPECT_THROW(check_flight_plausibility(good, std::span(ms).first(5)), Error);
  PlausibilityOptions bad;
  bad.max_reduced_chi2 = -1.0;
  EXPECT_THROW(check_flight_plausibility(good, ms, bad), Error);
}

Track track_from(const std::vector<Measurement>& ms, double time_factor) {
  Track track;
  track.source = "scaled.csv";
  for (const Measurement& m : ms) track.samples.push_back({m.t_s * time_factor, m.p_world, {}});
  return track;
}

std::string segmentation_error(const Track& track) {
  try {
    (void)segment_free_flights(track);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(TimeColumnCheck, NanosecondsAndTinyTimesAreErrorsNamingTimeScale) {
  const std::vector<Measurement> ms = testing::make_synthetic_track({}).measurements;
  // GIVEN the same 200 Hz flight with its time column in nanoseconds, and 1e9 too small
  const std::string ns = segmentation_error(track_from(ms, 1e9));
  const std::string tiny = segmentation_error(track_from(ms, 1e-9));
  // THEN segmenting either is an error naming --time-scale with the factor that fixes it
  EXPECT_NE(ns.find("--time-scale"), std::string::npos) << ns;
  EXPECT_NE(ns.find("1e-09"), std::string::npos) << ns;
  EXPECT_NE(ns.find("scaled.csv"), std::string::npos) << ns;
  EXPECT_NE(tiny.find("--time-scale"), std::string::npos) << tiny;
  EXPECT_NE(tiny.find("1e+09"), std::string::npos) << tiny;
  // AND the unscaled flight segments as one free flight
  EXPECT_EQ(segmentation_error(track_from(ms, 1.0)), "");
  EXPECT_EQ(segment_free_flights(track_from(ms, 1.0)).size(), 1u);
}

TEST(TimeColumnCheck, ASpeedAbove100MetresPerSecondIsAnError) {
  // GIVEN a 200 Hz track whose positions jump 1 m per sample (200 m/s)
  Track track;
  track.source = "fast.csv";
  for (int i = 0; i < 50; ++i) {
    track.samples.push_back({i / 200.0, Eigen::Vector3d(1.0 * i, 0.0, 1.0), {}});
  }
  const std::string error = segmentation_error(track);
  EXPECT_NE(error.find("95th-percentile speed"), std::string::npos) << error;
  EXPECT_NE(error.find("--time-scale"), std::string::npos) << error;
}

TEST(TimeColumnCheck, TheStreamingSegmentationChecksBeforeSegmenting) {
  const std::vector<Measurement> ms = testing::make_synthetic_track({}).measurements;
  std::ostringstream text;
  write_track(text, track_from(ms, 1e9));
  std::istringstream in(text.str());
  TrackReader reader(in, "ns.csv");
  bool called = false;
  try {
    stream_free_flights(reader, {}, {},
                        [&](const Track&, std::span<const FlightSegment>) { called = true; });
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("--time-scale"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(called);
}

TEST(TrackIo, TimeScaleMultipliesTheTimeColumn) {
  const std::vector<Measurement> ms = testing::make_synthetic_track({}).measurements;
  std::ostringstream text;
  write_track(text, track_from(ms, 1e9));
  std::istringstream in(text.str());
  ReadOptions options;
  options.time_scale = 1e-9;
  const Track track = read_track(in, "ns.csv", options);
  ASSERT_EQ(track.size(), ms.size());
  for (std::size_t i = 0; i < ms.size(); ++i) EXPECT_NEAR(track.samples[i].t_s, ms[i].t_s, 1e-12);
  EXPECT_EQ(segment_free_flights(track).size(), 1u);
  for (const double bad : {0.0, -1.0, std::numeric_limits<double>::infinity()}) {
    std::istringstream again(text.str());
    options.time_scale = bad;
    EXPECT_THROW(read_track(again, "ns.csv", options), Error) << bad;
  }
}

TEST(SegmentationBounds, AHugeGapWithAHugeMaxGapEndsTheFlightAndReturns) {
  // GIVEN two 200 Hz flights 1e7 s apart and max_gap_s = 1e12, so no gap ends a segment
  const std::vector<Measurement> ms = testing::make_synthetic_track({}).measurements;
  Track track = track_from(ms, 1.0);
  const std::size_t first = track.size();
  for (const Measurement& m : ms) track.samples.push_back({m.t_s + 1e7, m.p_world, {}});
  SegmentationOptions options;
  options.max_gap_s = 1e12;
  // WHEN segmented (each propagation capped at max_propagation_steps RK4 steps)
  const std::vector<FlightSegment> segments = segment_free_flights(track, options);
  // THEN the jump across the gap is an impact: the first flight ends before it
  ASSERT_GE(segments.size(), 2u);
  EXPECT_LE(segments.front().end, first);
  EXPECT_GE(segments.back().begin, first);
}

// Every pam-o80 segment the drag-magnus fit explains at the noise level
// (reduced chi-square <= the bound; 2 mm, the files have no sigma) stays
// ballistic; prints how many segments each model's fit flags.
TEST(FlightPlausibilityRecorded, PamO80FlightsExplainedAtTheNoiseLevelStayBallistic) {
  const fs::path dir = fs::path(INTERCEPT_SHARED_DIR) / "data/tracks/pam-o80";
  if (!fs::is_directory(dir)) {
    GTEST_SKIP() << "recorded tracks not found in " << dir
                 << " (set INTERCEPT_SHARED_DIR to the shared/ folder to run this test)";
  }
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() == ".csv") files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  std::size_t segments = 0, explained = 0, flagged_magnus = 0, flagged_drag = 0;
  for (const fs::path& file : files) {
    const Track track = read_track(file.string());
    for (const FlightSegment& segment : segment_free_flights(track)) {
      const std::vector<Measurement> ms = segment_measurements(track, segment, 0.002);
      ++segments;
      const FlightPlausibility magnus = fit_and_check(ms, true);
      if (!magnus.ballistic) ++flagged_magnus;
      if (!fit_and_check(ms, false).ballistic) ++flagged_drag;
      if (magnus.reduced_chi2 <= PlausibilityOptions{}.max_reduced_chi2) {
        ++explained;
        EXPECT_TRUE(magnus.ballistic)
            << file << " t " << segment.t_start_s << ": " << magnus.reason;
      }
    }
  }
  std::cout << "[ measured ] pam-o80: " << segments << " segments, " << explained
            << " explained by drag-magnus at the noise level; flagged not ballistic: drag-magnus "
            << flagged_magnus << ", drag " << flagged_drag << "\n";
  EXPECT_GT(explained, segments / 2);
}

TEST(SegmentationBounds, CapsAreValidated) {
  SegmentationOptions options;
  options.max_window_samples = 2;
  EXPECT_THROW(options.validate(), Error);
  options = {};
  options.max_propagation_steps = 0;
  EXPECT_THROW(options.validate(), Error);
  options = {};
  options.min_median_period_s = 2.0;
  EXPECT_THROW(options.validate(), Error);
}

}  // namespace
}  // namespace intercept::estimation
