// Issue 8, bad input at the library level: streamed segmentation of tracks
// too long to hold (blocks, the per-flight sample cap), absurd estimator
// configurations, and estimates the predictor must refuse. The rows of the
// README's bad-input table name these tests.

#include <gtest/gtest.h>

#include <Eigen/Core>

#include <cmath>
#include <fstream>
#include <functional>
#include <limits>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "intercept/estimation/estimator_registry.hpp"
#include "intercept/estimation/measurement.hpp"
#include "intercept/estimation/segmentation.hpp"
#include "intercept/estimation/track_io.hpp"
#include "intercept/prediction/error.hpp"
#include "intercept/prediction/predictor.hpp"
#include "intercept/testing/synthetic_track.hpp"

namespace intercept::estimation {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// `flights` synthetic 0.5 s flights at 200 Hz (101 samples each, 2 mm noise),
// each followed by `idle` lone samples 0.2 s apart (gaps: never a segment).
std::string flights_text(int flights, int idle) {
  std::ostringstream out;
  out.precision(17);
  out << "t,x,y,z\n";
  double t0 = 0.0;
  for (int f = 0; f < flights; ++f) {
    testing::SyntheticTrackOptions options;
    options.seed = 100 + static_cast<std::uint32_t>(f);
    options.v0_world = Eigen::Vector3d(4.0 + 0.1 * f, 1.0, 3.0);
    const testing::SyntheticTrack track = testing::make_synthetic_track(options);
    for (const Measurement& m : track.measurements) {
      out << t0 + m.t_s << "," << m.p_world.x() << "," << m.p_world.y() << "," << m.p_world.z()
          << "\n";
    }
    t0 += track.measurements.back().t_s;
    for (int i = 0; i < idle; ++i) {
      t0 += 0.2;
      out << t0 << ",0.5,0.25," << 0.02 + 1e-4 * (i % 7) << "\n";
    }
    t0 += 0.2;
  }
  return out.str();
}

struct Streamed {
  SegmentStreamStats stats;
  std::vector<FlightSegment> segments;  // with t_start_s, t_end_s, sample counts
  std::vector<std::size_t> samples;
};

Streamed stream(const std::string& text, const SegmentationOptions& options, std::size_t cap) {
  std::istringstream in(text);
  TrackReader reader(in, "mem.csv");
  SegmentStreamOptions stream_options;
  stream_options.max_block_samples = cap;
  Streamed out;
  out.stats = stream_free_flights(reader, options, stream_options,
                                  [&](const Track& block, std::span<const FlightSegment> segments) {
                                    EXPECT_LE(block.size(), cap);
                                    for (const FlightSegment& s : segments) {
                                      EXPECT_LE(s.end, block.size());
                                      out.segments.push_back(s);
                                      out.samples.push_back(s.sample_count());
                                    }
                                  });
  return out;
}

TEST(StreamSegmentation, ATrackWithinOneBlockGivesExactlyTheWholeTrackSegments) {
  // GIVEN three flights with idle samples between them (noise estimated)
  const std::string text = flights_text(3, 20);
  std::istringstream in(text);
  const Track track = read_track(in, "mem.csv");
  const std::vector<FlightSegment> whole = segment_free_flights(track);
  ASSERT_EQ(whole.size(), 3u);
  // WHEN streamed with the default block
  const Streamed streamed = stream(text, {}, SegmentStreamOptions{}.max_block_samples);
  // THEN the segments are the same, sample for sample
  EXPECT_EQ(streamed.stats.blocks, 1u);
  EXPECT_EQ(streamed.stats.samples, track.size());
  ASSERT_EQ(streamed.segments.size(), whole.size());
  for (std::size_t i = 0; i < whole.size(); ++i) {
    EXPECT_EQ(streamed.segments[i].begin, whole[i].begin);
    EXPECT_EQ(streamed.segments[i].end, whole[i].end);
    EXPECT_EQ(streamed.segments[i].outliers, whole[i].outliers);
    EXPECT_EQ(streamed.segments[i].end_reason, whole[i].end_reason);
  }
  ASSERT_TRUE(streamed.stats.noise_sigma_m.has_value());
  EXPECT_NEAR(streamed.stats.noise_sigma_m->x(), 0.002, 0.0006);
}

TEST(StreamSegmentation, SmallBlocksFindTheSameFlightsAsTheWholeTrack) {
  // GIVEN twelve flights (101 samples) and idle samples, the noise fixed so both
  // paths test against the same sigma
  SegmentationOptions options;
  options.noise_sigma_m = 0.002;
  const std::string text = flights_text(12, 37);
  std::istringstream in(text);
  const Track track = read_track(in, "mem.csv");
  const std::vector<FlightSegment> whole = segment_free_flights(track, options);
  ASSERT_EQ(whole.size(), 12u);
  // WHEN streamed in blocks of 256 samples (every flight crosses or nears a block edge
  // somewhere in the run; held back when it starts in a block's second half)
  const Streamed streamed = stream(text, options, 256);
  // THEN the same twelve flights come out, with the same times and sample counts
  EXPECT_GT(streamed.stats.blocks, 5u);
  EXPECT_EQ(streamed.stats.split_segments, 0u);
  ASSERT_EQ(streamed.segments.size(), whole.size());
  for (std::size_t i = 0; i < whole.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_DOUBLE_EQ(streamed.segments[i].t_start_s, whole[i].t_start_s);
    EXPECT_DOUBLE_EQ(streamed.segments[i].t_end_s, whole[i].t_end_s);
    EXPECT_EQ(streamed.samples[i], whole[i].sample_count());
    EXPECT_EQ(streamed.segments[i].end_reason, whole[i].end_reason);
  }
}

TEST(StreamSegmentation, ATrackOfExactlyOneBlockIsOneFinalBlockNotASplit) {
  // GIVEN a flight track streamed with a block exactly as long as the track
  SegmentationOptions options;
  options.noise_sigma_m = 0.002;
  const std::string text = flights_text(1, 40);
  std::istringstream in(text);
  const Track track = read_track(in, "mem.csv");
  ASSERT_GE(track.size(), 80u);
  const std::vector<FlightSegment> whole = segment_free_flights(track, options);
  ASSERT_EQ(whole.size(), 1u);
  // WHEN streamed
  const Streamed streamed = stream(text, options, track.size());
  // THEN it is one block, the flight ends with the track (not split at a cap)
  EXPECT_EQ(streamed.stats.blocks, 1u);
  EXPECT_EQ(streamed.stats.split_segments, 0u);
  ASSERT_EQ(streamed.segments.size(), 1u);
  EXPECT_EQ(streamed.segments[0].end_reason, whole[0].end_reason);
  EXPECT_EQ(streamed.samples[0], whole[0].sample_count());
}

TEST(StreamSegmentation, AFlightLongerThanHalfABlockIsSplitAtTheCapAndSaysSo) {
  // GIVEN one 101-sample flight streamed in blocks of 80 (the cap per flight is 40)
  SegmentationOptions options;
  options.noise_sigma_m = 0.002;
  const Streamed streamed = stream(flights_text(1, 40), options, 80);
  // THEN it comes out in pieces, the first ending at the cap (kSampleCap), and
  // together they hold (nearly) every sample: nothing is silently lost
  ASSERT_GE(streamed.segments.size(), 2u);
  EXPECT_EQ(streamed.segments.front().end_reason, SegmentEnd::kSampleCap);
  EXPECT_EQ(streamed.stats.split_segments, 1u);
  EXPECT_STREQ(to_string(SegmentEnd::kSampleCap), "sample-cap");
  std::size_t total = 0;
  for (std::size_t n : streamed.samples) {
    EXPECT_LE(n, 80u);
    total += n;
  }
  EXPECT_GE(total, 95u);
  EXPECT_LE(total, 101u);
}

TEST(StreamSegmentation, BadOptionsAndEmptyStreamsThrowNamingThem) {
  const auto error = [](const std::string& text, std::size_t cap) {
    std::istringstream in(text);
    try {
      TrackReader reader(in, "mem.csv");
      SegmentStreamOptions stream_options;
      stream_options.max_block_samples = cap;
      stream_free_flights(reader, {}, stream_options, [](const Track&, auto) {});
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(error("t,x,y,z\n0,1,2,3\n", 10).find("max_block_samples"), std::string::npos);
  {
    // a tail (confirm_samples) that would not fit in half a block
    std::istringstream in("t,x,y,z\n0,1,2,3\n");
    TrackReader reader(in, "mem.csv");
    SegmentationOptions options;
    options.confirm_samples = 100;
    SegmentStreamOptions stream_options;
    stream_options.max_block_samples = 80;
    EXPECT_THROW(stream_free_flights(reader, options, stream_options, [](const Track&, auto) {}),
                 Error);
  }
  EXPECT_NE(error("t,x,y,z\n", 1024).find("mem.csv:1: header only"), std::string::npos);
  EXPECT_NE(error("", 1024).find("mem.csv:1: empty"), std::string::npos);
  EXPECT_NE(error("t,x,y,z\n0,1,2,3\n0.1,1,x,3\n", 1024).find("mem.csv:3:"), std::string::npos);
}

TEST(TrackScan, ScansWithoutKeepingAndThrowsLikeTheReader) {
  const std::string dir = ::testing::TempDir();
  const std::string good = dir + "/intercept_scan_good.csv";
  const std::string bad = dir + "/intercept_scan_bad.csv";
  {
    Track track;
    for (int i = 0; i < 50; ++i) track.samples.push_back({0.01 * i, Eigen::Vector3d::Zero(), {}});
    write_track(good, track);
    std::ofstream(bad) << "t,x,y,z\n0,1,2,3\n0.1;1;2;3\n";
  }
  EXPECT_EQ(scan_track(good).rows_read, 50u);
  try {
    scan_track(bad);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(bad + ":3:"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("delimiter"), std::string::npos) << e.what();
  }
  ReadOptions skip;
  skip.skip_bad_rows = true;
  EXPECT_EQ(scan_track(bad, skip).rows_skipped, 1u);
}

// ---------------------------------------------------------------------------
// An Estimate with a non-finite entry, handed to the predictor through
// to_ball_state(), is refused with kNotFinite (or kBadCovariance for the
// covariance), never integrated.

TEST(EstimateToPredictor, NonFiniteEstimatesAreRefusedWithAStatus) {
  Estimate good;
  good.t_s = 1.0;
  good.p_world = Eigen::Vector3d(0, 0, 2);
  good.v_world = Eigen::Vector3d(4, 0, 3);
  good.covariance = Eigen::MatrixXd::Identity(10, 10) * 1e-4;
  good.drag_k = 0.12;
  good.spin_world = Eigen::Vector3d(0, -50, 0);
  const prediction::Predictor predictor;
  prediction::PredictedPath path;
  ASSERT_EQ(predictor.predict(good.to_ball_state(), path), prediction::PredictStatus::kOk);
  struct Case {
    const char* what;
    std::function<void(Estimate&)> spoil;
    prediction::PredictStatus expected;
  };
  using prediction::PredictStatus;
  const std::vector<Case> cases = {
      {"t NaN", [](Estimate& e) { e.t_s = kNaN; }, PredictStatus::kNotFinite},
      {"t inf", [](Estimate& e) { e.t_s = kInf; }, PredictStatus::kNotFinite},
      {"p NaN", [](Estimate& e) { e.p_world.y() = kNaN; }, PredictStatus::kNotFinite},
      {"v inf", [](Estimate& e) { e.v_world.z() = -kInf; }, PredictStatus::kNotFinite},
      {"k NaN", [](Estimate& e) { e.drag_k = kNaN; }, PredictStatus::kNotFinite},
      {"k inf", [](Estimate& e) { e.drag_k = kInf; }, PredictStatus::kNotFinite},
      {"spin NaN", [](Estimate& e) { e.spin_world->x() = kNaN; }, PredictStatus::kNotFinite},
      {"covariance NaN", [](Estimate& e) { e.covariance(3, 4) = kNaN; },
       PredictStatus::kBadCovariance},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    Estimate bad = good;
    c.spoil(bad);
    EXPECT_EQ(predictor.predict(bad.to_ball_state(), path), c.expected);
    EXPECT_TRUE(path.points.empty());
    EXPECT_THROW(predictor.predict(bad.to_ball_state()), Error);
  }
}

}  // namespace
}  // namespace intercept::estimation
