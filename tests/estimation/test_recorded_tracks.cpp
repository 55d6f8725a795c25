// The must-holds of issue 3 on the recorded pam-o80 tracks (real, 180 Hz):
//  - over the free-flight segments longer than 0.2 s, the median per-segment
//    RMS residual of the drag-magnus fit is <= 4 mm and below the drag-only fit's;
//  - evaluate with observe 0.1 s, horizon 0.15 s: the best estimator's median
//    error is well below paper-queue's (we require at most 60% of it).
// Skipped with a message when the shared data folder is absent.

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <limits>

#include "intercept/estimation/estimator_registry.hpp"
#include "intercept/estimation/evaluation.hpp"
#include "intercept/estimation/segmentation.hpp"
#include "intercept/estimation/track_io.hpp"
#include "intercept/estimation/trajectory_fit.hpp"
#include "intercept/testing/statistics.hpp"

namespace intercept::estimation {
namespace {

namespace fs = std::filesystem;

constexpr double kDefaultSigmaM = 0.002;  // the tracks have no sigma columns

struct Recorded {
  std::vector<Track> tracks;
  std::vector<std::vector<FlightSegment>> segments;  // per track
};

fs::path recorded_dir() { return fs::path(INTERCEPT_SHARED_DIR) / "data/tracks/pam-o80"; }

// Read and segmented once for every test in this file.
const Recorded& recorded() {
  static const Recorded data = [] {
    Recorded r;
    if (!fs::is_directory(recorded_dir())) return r;
    std::vector<fs::path> files;
    for (const auto& entry : fs::directory_iterator(recorded_dir())) {
      if (entry.path().extension() == ".csv") files.push_back(entry.path());
    }
    std::sort(files.begin(), files.end());
    for (const fs::path& file : files) {
      r.tracks.push_back(read_track(file.string()));
      r.segments.push_back(segment_free_flights(r.tracks.back()));
    }
    return r;
  }();
  return data;
}

#define SKIP_WITHOUT_RECORDED_TRACKS()                                                    \
  if (recorded().tracks.empty()) {                                                        \
    GTEST_SKIP() << "recorded tracks not found in " << recorded_dir()                     \
                 << " (set INTERCEPT_SHARED_DIR to the shared/ folder to run this test)"; \
  }

// Per-segment RMS of the fit over the segments longer than 0.2 s.
std::vector<double> segment_rms(bool fit_spin) {
  TrajectoryFitOptions options;
  options.fit_spin = fit_spin;
  options.compute_covariance = false;
  std::vector<double> rms;
  const Recorded& data = recorded();
  for (std::size_t t = 0; t < data.tracks.size(); ++t) {
    for (const FlightSegment& segment : data.segments[t]) {
      if (!(segment.duration_s() > 0.2)) continue;
      const std::vector<Measurement> ms =
          segment_measurements(data.tracks[t], segment, kDefaultSigmaM);
      rms.push_back(fit_trajectory(ms, segment.t_start_s, options).rms_m);
    }
  }
  return rms;
}

TEST(RecordedTracks, EveryTrackHasFreeFlightsLongerThanAFifthOfASecond) {
  SKIP_WITHOUT_RECORDED_TRACKS();
  const Recorded& data = recorded();
  EXPECT_EQ(data.tracks.size(), 50u);
  for (std::size_t t = 0; t < data.tracks.size(); ++t) {
    const auto& segments = data.segments[t];
    EXPECT_TRUE(std::any_of(segments.begin(), segments.end(), [](const FlightSegment& s) {
      return s.duration_s() > 0.2;
    })) << data.tracks[t].source;
  }
}

TEST(RecordedTracks, DragMagnusFitLeavesMeasurementNoiseAndBeatsDragOnly) {
  SKIP_WITHOUT_RECORDED_TRACKS();
  // GIVEN every free flight longer than 0.2 s of the 50 recorded tracks
  // WHEN each is fitted with gravity + drag, and with gravity + drag + Magnus
  const std::vector<double> drag = segment_rms(false);
  const std::vector<double> magnus = segment_rms(true);
  ASSERT_EQ(drag.size(), magnus.size());
  ASSERT_GE(drag.size(), 100u);
  const double median_drag = testing::median(drag);
  const double median_magnus = testing::median(magnus);
  std::cout << "[ recorded ] " << drag.size() << " segments > 0.2 s: median RMS drag "
            << 1e3 * median_drag << " mm, drag-magnus " << 1e3 * median_magnus << " mm\n";
  // THEN the Magnus fit leaves about the measurement noise, and less than drag alone
  EXPECT_LE(median_magnus, 0.004);
  EXPECT_LT(median_magnus, median_drag);
}

TEST(RecordedTracks, TheBestEstimatorPredictsFarBetterThanThePaperQueue) {
  SKIP_WITHOUT_RECORDED_TRACKS();
  const std::vector<std::string> names = estimator_names();
  if (std::find(names.begin(), names.end(), "paper-queue") == names.end() || names.size() < 2) {
    GTEST_SKIP() << "paper-queue and at least one other estimator must be registered";
  }
  // GIVEN the evaluation cases of every recorded track (observe 0.1 s, horizon 0.15 s)
  EvaluationOptions options;
  options.observe_s = 0.1;
  options.horizon_s = 0.15;
  options.default_sigma_m = kDefaultSigmaM;
  std::vector<EvaluationCase> cases;
  const Recorded& data = recorded();
  for (std::size_t t = 0; t < data.tracks.size(); ++t) {
    for (auto& c : make_evaluation_cases(data.tracks[t], data.segments[t], options)) {
      cases.push_back(std::move(c));
    }
  }
  ASSERT_GE(cases.size(), 100u);
  // WHEN every registered estimator runs the protocol
  const EstimatorConfig config;
  double paper_queue = 0.0;
  double best = std::numeric_limits<double>::infinity();
  std::string best_name;
  for (const std::string& name : names) {
    const EvaluationResult r = evaluate_estimator(name, config, cases, options);
    std::cout << "[ recorded ] " << name << ": " << r.segments << " segments, median "
              << 1e3 * r.median_error_m << " mm, p90 " << 1e3 * r.p90_error_m << " mm\n";
    // Every estimator gives an estimate on almost every segment.
    EXPECT_GE(r.segments, cases.size() * 95 / 100) << name;
    if (name == "paper-queue") {
      paper_queue = r.median_error_m;
    } else if (r.median_error_m < best) {
      best = r.median_error_m;
      best_name = name;
    }
  }
  // THEN the best one's median error is well below the paper's baseline
  EXPECT_LE(best, 0.6 * paper_queue)
      << "best " << best_name << " " << best << " m, paper-queue " << paper_queue << " m";
}

}  // namespace
}  // namespace intercept::estimation
