// Recovery from releases and impacts (issue 16): every estimator, streamed a
// whole synthetic camera stream (a ball held still, carried by the hand,
// released, two bounces), must restart on each new free flight quickly. The
// scoring here is written out independently of evaluate_online() (the
// online protocol of evaluation.hpp), from the generator's own flight starts.

#include <gtest/gtest.h>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "intercept/estimation/estimator_registry.hpp"
#include "intercept/estimation/evaluation.hpp"
#include "intercept/estimation/segmentation.hpp"
#include "intercept/estimation/track.hpp"
#include "intercept/prediction/flight_model.hpp"
#include "intercept/prediction/integrator.hpp"

namespace intercept::estimation {
namespace {

struct SyntheticStream {
  std::vector<Measurement> samples;
  std::vector<double> flight_starts_s;  // release, first bounce, second bounce
  double period_s = 0.0;
};

// Truth: held still 0.15 s at (0, 0, 1.2); carried by the hand with 40 m/s^2
// for 0.2 s (released at 8 m/s, up and forward); free flight under a constant
// Cd 0.5 (not any estimator's Morrison drag) and Magnus with a spin of about
// 40 rad/s; bounces on z = 0 (normal restitution 0.85, tangential 0.8, spin
// halved); the stream ends 0.4 s after the second bounce. Samples at rate_hz
// (phase 0.3 frame), Gaussian noise sigma_m per axis.
SyntheticStream hand_release_two_bounces(double rate_hz, double sigma_m, unsigned seed) {
  prediction::FlightModel::Options truth_options;
  truth_options.drag = prediction::DragModel::constant_cd(0.5);
  const prediction::FlightModel truth(truth_options);
  const Eigen::Vector3d p_hand(0.0, 0.0, 1.2);
  const Eigen::Vector3d hand_acceleration = 40.0 * Eigen::Vector3d(1.0, 0.2, 0.8).normalized();
  constexpr double kHeld = 0.15;
  constexpr double kCarried = 0.2;
  constexpr double kDt = 1e-4;

  // Dense truth: (t, p), with flight starts recorded.
  std::vector<double> t_dense;
  std::vector<Eigen::Vector3d> p_dense;
  SyntheticStream stream;
  stream.period_s = 1.0 / rate_hz;
  for (double t = 0.0; t < kHeld + kCarried; t += kDt) {
    const double tc = std::max(0.0, t - kHeld);
    t_dense.push_back(t);
    p_dense.push_back(p_hand + 0.5 * tc * tc * hand_acceleration);
  }
  double t = kHeld + kCarried;
  Eigen::Vector3d p = p_hand + 0.5 * kCarried * kCarried * hand_acceleration;
  Eigen::Vector3d v = kCarried * hand_acceleration;
  Eigen::Vector3d spin(10.0, -38.0, 5.0);
  stream.flight_starts_s.push_back(t);
  int bounces = 0;
  double end_s = 1e9;
  while (t < end_s) {
    t_dense.push_back(t);
    p_dense.push_back(p);
    prediction::rk4_step(p, v, kDt, [&](const Eigen::Vector3d& velocity) {
      return truth.acceleration(velocity, spin);
    });
    t += kDt;
    if (p.z() < 0.0 && v.z() < 0.0) {
      p.z() = -p.z();
      v.z() = -0.85 * v.z();
      v.x() *= 0.8;
      v.y() *= 0.8;
      spin *= 0.5;
      ++bounces;
      stream.flight_starts_s.push_back(t);
      if (bounces == 2) end_s = t + 0.4;
    }
  }
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma_m);
  for (double ts = 0.3 * stream.period_s; ts < t_dense.back(); ts += stream.period_s) {
    const auto it = std::upper_bound(t_dense.begin(), t_dense.end(), ts);
    const std::size_t i = static_cast<std::size_t>(it - t_dense.begin());
    const double w = (ts - t_dense[i - 1]) / (t_dense[i] - t_dense[i - 1]);
    Measurement m;
    m.t_s = ts;
    m.p_world = (1.0 - w) * p_dense[i - 1] + w * p_dense[i];
    for (int a = 0; a < 3; ++a) m.p_world[a] += noise(rng);
    m.R = Eigen::Matrix3d::Identity() * sigma_m * sigma_m;
    stream.samples.push_back(m);
  }
  return stream;
}

struct Score {
  std::size_t scorable = 0;
  std::size_t covered = 0;
  std::size_t scorable_after_bounces = 0;  // in segments that start after the first bounce
  std::size_t covered_after_bounces = 0;
  std::vector<double> segment_start_s;
  std::vector<double> reacquire_s;  // per segment
  // Per true flight (the generator's): its estimate's track_start_s at the last
  // update before the next flight, less the flight's first sample time.
  std::vector<double> late_start_s;
  std::size_t numerical_failures = 0;
  double coverage() const { return scorable == 0 ? 0.0 : double(covered) / double(scorable); }
  double coverage_after_bounces() const {
    return scorable_after_bounces == 0
               ? 0.0
               : double(covered_after_bounces) / double(scorable_after_bounces);
  }
};

// The online protocol's rules (evaluation.hpp), written out here: the offline
// segmentation of the stream is the scorer's truth. An update is scorable 0.05 s
// after its segment's first sample while t + 0.15 s is still in that segment;
// covered when its estimate's track_start_s is at or after the segment's first
// sample (less half a frame). Samples outside every segment are fed, not scored.
Score stream_through(Estimator& estimator, const SyntheticStream& stream) {
  Track track;
  for (const Measurement& m : stream.samples) {
    track.samples.push_back({m.t_s, m.p_world, Eigen::Vector3d::Constant(std::sqrt(m.R(0, 0)))});
  }
  const std::vector<FlightSegment> segments = segment_free_flights(track);
  const double half = 0.5 * stream.period_s;
  const auto segment_of = [&](std::size_t i) {
    for (std::size_t s = 0; s < segments.size(); ++s) {
      const auto& seg = segments[s];
      if (i >= seg.begin && i < seg.end &&
          !std::binary_search(seg.outliers.begin(), seg.outliers.end(), i)) {
        return static_cast<int>(s);
      }
    }
    return -1;
  };
  Score score;
  std::vector<double> first_covered(segments.size(), NAN);
  const std::size_t flights = stream.flight_starts_s.size();
  std::vector<double> first_sample_s(flights, NAN), last_track_start_s(flights, NAN);
  estimator.reset();
  for (std::size_t i = 0; i < stream.samples.size(); ++i) {
    const Measurement& m = stream.samples[i];
    const UpdateResult result = estimator.update(m);
    if (result.status == UpdateStatus::kNumericalFailure) ++score.numerical_failures;
    const auto next =
        std::upper_bound(stream.flight_starts_s.begin(), stream.flight_starts_s.end(), m.t_s);
    if (next != stream.flight_starts_s.begin()) {
      const auto f = static_cast<std::size_t>(next - stream.flight_starts_s.begin()) - 1;
      if (std::isnan(first_sample_s[f])) first_sample_s[f] = m.t_s;
      const std::optional<Estimate> estimate = estimator.estimate();
      last_track_start_s[f] = estimate ? estimate->track_start_s : NAN;
    }
    const int s = segment_of(i);
    if (s < 0) continue;
    const FlightSegment& seg = segments[static_cast<std::size_t>(s)];
    const std::optional<Estimate> estimate = estimator.estimate();
    const bool covered = estimate && estimate->track_start_s >= seg.t_start_s - half;
    if (covered && std::isnan(first_covered[s])) first_covered[s] = m.t_s;
    const bool scorable =
        m.t_s >= seg.t_start_s + 0.05 - 1e-9 && m.t_s + 0.15 <= seg.t_end_s + 1e-9;
    if (scorable) {
      ++score.scorable;
      if (covered) ++score.covered;
      if (seg.t_start_s >= stream.flight_starts_s[1] - stream.period_s) {
        ++score.scorable_after_bounces;
        if (covered) ++score.covered_after_bounces;
      }
    }
  }
  for (std::size_t f = 0; f < flights; ++f) {
    score.late_start_s.push_back(last_track_start_s[f] - first_sample_s[f]);
  }
  for (std::size_t s = 0; s < segments.size(); ++s) {
    score.segment_start_s.push_back(segments[s].t_start_s);
    score.reacquire_s.push_back(std::isnan(first_covered[s])
                                    ? segments[s].duration_s()
                                    : first_covered[s] - segments[s].t_start_s);
  }
  return score;
}

std::string joined(const std::vector<double>& values) {
  std::string text;
  char buffer[32];
  for (double v : values) {
    std::snprintf(buffer, sizeof buffer, "%s%.4f", text.empty() ? "" : " ", v);
    text += buffer;
  }
  return text;
}

class FlightRecovery : public ::testing::TestWithParam<std::string> {};

// What holds for every estimator (issue 16's targets): over the segments of
// three streams (seeds 1-3, pooled as `evaluate --online` pools the segments of
// all tracks), the release's included, coverage >= 0.95, the median
// reacquisition within 0.03 s, no numerical failure. The release is the hard
// part: the hand's last samples before it differ from the free flight by less
// than the noise, and an estimate whose track_start_s lies before the scorer's
// segment start is not covered (rules 2 and 3 of the recovery, flight_recovery.hpp).
// The flights after the bounces alone are asserted too, so that a release
// covered well cannot hide a bounce that is not.
TEST_P(FlightRecovery, RestartsAfterReleaseAndBouncesAt180Hz) {
  const auto estimator = make_estimator(GetParam(), EstimatorConfig{});
  std::size_t scorable = 0, covered = 0, failures = 0;
  std::size_t scorable_after_bounces = 0, covered_after_bounces = 0;
  std::vector<double> reacquire_s, late_start_s;
  for (unsigned seed = 1; seed <= 3; ++seed) {
    const SyntheticStream stream = hand_release_two_bounces(180.0, 0.002, seed);
    const Score score = stream_through(*estimator, stream);
    scorable += score.scorable;
    covered += score.covered;
    scorable_after_bounces += score.scorable_after_bounces;
    covered_after_bounces += score.covered_after_bounces;
    failures += score.numerical_failures;
    reacquire_s.insert(reacquire_s.end(), score.reacquire_s.begin(), score.reacquire_s.end());
    std::printf(
        "[ measured ] %s 180 Hz seed %u: coverage %.3f of %zu (after the bounces %.3f of "
        "%zu); segments start %s s, reacquire %s s; flights' track start after their first "
        "sample %s s\n",
        GetParam().c_str(), seed, score.coverage(), score.scorable, score.coverage_after_bounces(),
        score.scorable_after_bounces, joined(score.segment_start_s).c_str(),
        joined(score.reacquire_s).c_str(), joined(score.late_start_s).c_str());
    late_start_s.insert(late_start_s.end(), score.late_start_s.begin(), score.late_start_s.end());
  }
  EXPECT_GT(scorable_after_bounces, 450u);
  EXPECT_GT(scorable, 1000u);
  EXPECT_GE(double(covered) / double(scorable), 0.95);
  EXPECT_GE(double(covered_after_bounces) / double(scorable_after_bounces), 0.95);
  EXPECT_LE(median_of(reacquire_s), 0.03);
  EXPECT_EQ(failures, 0u);
  // Coverage rewards a late track start; the estimators must not buy it by
  // dropping much of each flight (rule 3 drops about 3 frames). paper-queue (its
  // queue) and ceres-drag (its 0.065 s window) have a finite memory, and their
  // track_start_s is its oldest sample (measurement.hpp), not the flight's.
  if (GetParam() != "paper-queue" && GetParam() != "ceres-drag") {
    EXPECT_LE(median_of(late_start_s), 0.03);
    EXPECT_LE(*std::max_element(late_start_s.begin(), late_start_s.end()), 0.1);
  }
}

TEST_P(FlightRecovery, ReacquiresWithinThreeFramesAt30Hz) {
  const auto estimator = make_estimator(GetParam(), EstimatorConfig{});
  std::size_t failures = 0;
  std::vector<double> reacquire_s;
  double period_s = 0.0;
  for (unsigned seed = 1; seed <= 3; ++seed) {
    const SyntheticStream stream = hand_release_two_bounces(30.0, 0.005, seed);
    const Score score = stream_through(*estimator, stream);
    period_s = stream.period_s;
    failures += score.numerical_failures;
    reacquire_s.insert(reacquire_s.end(), score.reacquire_s.begin(), score.reacquire_s.end());
    std::printf("[ measured ] %s 30 Hz seed %u: coverage %.3f of %zu, reacquire per segment %s s\n",
                GetParam().c_str(), seed, score.coverage(), score.scorable,
                joined(score.reacquire_s).c_str());
  }
  EXPECT_LE(median_of(reacquire_s), 3.0 * period_s + 1e-9);
  EXPECT_EQ(failures, 0u);
}

INSTANTIATE_TEST_SUITE_P(EveryEstimator, FlightRecovery, ::testing::ValuesIn(estimator_names()),
                         [](const ::testing::TestParamInfo<std::string>& param) {
                           std::string name = param.param;
                           std::replace(name.begin(), name.end(), '-', '_');
                           return name;
                         });

}  // namespace
}  // namespace intercept::estimation
