// The `evaluate --online` protocol (online_evaluation.hpp) on a synthetic
// stream with known segments: a free flight, a bounce, a second flight after
// a hit. Hand-made estimators that know the truth isolate the scorer's rules:
// which updates are scorable, which are covered, the reference sample, the
// reacquisition time and the normalised error.

#include <gtest/gtest.h>

#include <Eigen/Cholesky>

#include <cmath>
#include <iostream>
#include <random>

#include "intercept/estimation/estimator_registry.hpp"
#include "intercept/estimation/online_evaluation.hpp"
#include "intercept/prediction/error.hpp"
#include "intercept/testing/statistics.hpp"

namespace intercept::estimation {
namespace {

constexpr double kRateHz = 200.0;  // observe 0.05 s = 10 frames, horizon 0.15 s = 30 frames

prediction::FlightModel::Options truth_model() {
  prediction::FlightModel::Options options;
  options.drag = prediction::DragModel::direct_k(0.15);
  return options;
}

prediction::PredictedPath fly(double t0, const Eigen::Vector3d& p0, const Eigen::Vector3d& v0,
                              double duration_s) {
  prediction::PredictorOptions options;
  options.dt_s = 1e-4;
  options.stop = prediction::StopRule::horizon(duration_s);
  const prediction::Predictor predictor(prediction::FlightModel(truth_model()), options);
  prediction::BallState state;
  state.t_s = t0;
  state.p_world = p0;
  state.v_world = v0;
  return predictor.predict(state);
}

// Three flights sampled at 200 Hz: 90 samples, then a table bounce (v_z
// reversed, damped), 70 samples, then a racket hit (a new velocity), 80
// samples. Each flight's first sample is one frame after the impact.
struct BounceStream {
  std::vector<prediction::PredictedPath> flights;
  std::vector<FlightSegment> segments;
  Track track;
  std::vector<std::size_t> flight_of;  ///< per sample

  explicit BounceStream(double sigma_m = 0.0, unsigned seed = 1) {
    const int counts[3] = {90, 70, 80};
    flights.push_back(fly(0.0, {0.0, 3.0, 1.0}, {0.5, -4.0, 2.5}, 1.0));
    std::mt19937 rng(seed);
    std::normal_distribution<double> noise(0.0, sigma_m);
    track.source = "bounce-stream";
    std::size_t index = 0;
    for (int f = 0; f < 3; ++f) {
      FlightSegment segment;
      segment.begin = index;
      for (int k = 0; k < counts[f]; ++k, ++index) {
        const double t = static_cast<double>(index) / kRateHz;
        Eigen::Vector3d p = flights[f].at(t).p_world;
        if (sigma_m > 0.0) p += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
        TrackSample sample{t, p, std::nullopt};
        if (sigma_m > 0.0) sample.sigma_m = Eigen::Vector3d::Constant(sigma_m);
        track.samples.push_back(sample);
        flight_of.push_back(static_cast<std::size_t>(f));
      }
      segment.end = index;
      segment.t_start_s = track.samples[segment.begin].t_s;
      segment.t_end_s = track.samples[segment.end - 1].t_s;
      segments.push_back(segment);
      if (f == 2) break;
      // The impact half a frame before the next sample.
      const double t_impact = (static_cast<double>(index) - 0.5) / kRateHz;
      const prediction::PathPoint at = flights[f].at(t_impact);
      Eigen::Vector3d v = at.v_world;
      if (f == 0) {
        v.z() = -0.8 * v.z();  // a bounce
      } else {
        v = Eigen::Vector3d(-0.3, 4.5, 2.0);  // a hit back
      }
      flights.push_back(fly(t_impact, at.p_world, v, 1.0));
    }
  }
  /// The sample indices of segment s with t - t_start >= S and t + H <= t_end (an
  /// independent count of the scorable rule on a gap-free 200 Hz segment: frames).
  static std::size_t expected_scorable(const FlightSegment& s, int observe_frames,
                                       int horizon_frames) {
    const int n = static_cast<int>(s.end - s.begin);
    return static_cast<std::size_t>(std::max(0, n - observe_frames - horizon_frames));
  }
};

// Knows the true flights. Its estimate after sample i is the truth at t_i; the
// flight it describes starts `lag` frames after each impact (until then it
// still describes the previous flight), or never changes (restarts = false).
class TruthEstimator : public Estimator {
 public:
  TruthEstimator(const BounceStream& stream, bool restarts, int lag_frames = 0)
      : stream_(stream), restarts_(restarts), lag_(lag_frames) {}
  UpdateResult update(const Measurement& m) override {
    ++seen_;
    index_ = nearest_index(m.t_s);
    const std::size_t flight = stream_.flight_of[index_];
    const FlightSegment& segment = stream_.segments[flight];
    UpdateResult result;
    if (restarts_ && (flight == 0 || index_ >= segment.begin + static_cast<std::size_t>(lag_))) {
      if (flight != current_flight_) result.status = UpdateStatus::kReset;
      current_flight_ = flight;
      track_start_ = segment.t_start_s;
    }
    if (!restarts_ && seen_ == 1) track_start_ = m.t_s;
    return result;
  }
  std::optional<Estimate> estimate() const override {
    if (seen_ < 2) return std::nullopt;
    const double t = stream_.track.samples[index_].t_s;
    const prediction::PathPoint truth = stream_.flights[current_flight_].at(t);
    Estimate e;
    e.t_s = t;
    e.p_world = truth.p_world;
    e.v_world = truth.v_world;
    e.drag_k = 0.15;
    e.track_start_s = track_start_;
    return e;
  }
  void reset() override {
    seen_ = 0;
    current_flight_ = 0;
    track_start_ = std::nan("");
  }
  std::string name() const override { return "truth"; }

 private:
  std::size_t nearest_index(double t) const {
    return static_cast<std::size_t>(std::lround(t * kRateHz));
  }
  const BounceStream& stream_;
  bool restarts_;
  int lag_;
  int seen_ = 0;
  std::size_t index_ = 0;
  std::size_t current_flight_ = 0;
  double track_start_ = std::nan("");
};

TEST(OnlineEvaluation, ScorableUpdatesFollowTheSegmentsObserveAndHorizon) {
  // GIVEN the three-flight stream and an estimator that restarts at every impact
  const BounceStream stream;
  TruthEstimator estimator(stream, true);
  OnlineEvaluationOptions options;  // observe 0.05 s, horizon 0.15 s
  // WHEN it is streamed
  const OnlineEvaluationResult r =
      evaluate_online(estimator, truth_model(), stream.track, stream.segments, options);
  // THEN every sample was one update and the scorable ones per segment are the
  // samples 10 frames or more after its start and 30 or more before its end
  EXPECT_EQ(r.updates, stream.track.size());
  ASSERT_EQ(r.records.size(), stream.track.size());
  std::size_t expected = 0;
  for (std::size_t s = 0; s < stream.segments.size(); ++s) {
    const FlightSegment& segment = stream.segments[s];
    const std::size_t want = BounceStream::expected_scorable(segment, 10, 30);
    expected += want;
    std::size_t got = 0;
    for (std::size_t i = segment.begin; i < segment.end; ++i) {
      EXPECT_EQ(r.records[i].segment, s);
      if (!r.records[i].scorable) continue;
      ++got;
      EXPECT_GE(i, segment.begin + 10);
      EXPECT_LE(i + 30, segment.end - 1);
      // AND the reference is the sample 30 frames later
      EXPECT_NEAR(r.records[i].t_reference_s, stream.track.samples[i + 30].t_s, 1e-12);
    }
    EXPECT_EQ(got, want) << "segment " << s;
  }
  EXPECT_EQ(r.scorable, expected);
  // AND the truth predicts exactly, each segment is covered from its first sample on
  EXPECT_DOUBLE_EQ(r.coverage, 1.0);
  EXPECT_EQ(r.scored, expected);
  EXPECT_LT(r.p90_error_m, 1e-6);
  EXPECT_LT(r.reacquire_s, 1e-12);
  EXPECT_EQ(r.segments_not_reacquired, 0u);
  EXPECT_EQ(r.resets, 2u);
  EXPECT_EQ(r.numerical_failures, 0u);
  EXPECT_TRUE(std::isnan(r.median_nees));  // no covariance
  EXPECT_GT(r.mean_update_us, 0.0);
}

TEST(OnlineEvaluation, ObserveZeroScoresFromTheSegmentStart) {
  const BounceStream stream;
  TruthEstimator estimator(stream, true);
  OnlineEvaluationOptions options;
  options.observe_s = 0.0;
  const OnlineEvaluationResult r =
      evaluate_online(estimator, truth_model(), stream.track, stream.segments, options);
  std::size_t expected = 0;
  for (const FlightSegment& s : stream.segments)
    expected += BounceStream::expected_scorable(s, 0, 30);
  EXPECT_EQ(r.scorable, expected);
}

TEST(OnlineEvaluation, AnEstimatorThatNeverRestartsCoversOnlyTheFirstFlight) {
  // GIVEN an estimator whose estimate always describes the flight it started on
  const BounceStream stream;
  TruthEstimator estimator(stream, false);
  const OnlineEvaluationResult r =
      evaluate_online(estimator, truth_model(), stream.track, stream.segments, {});
  // THEN only the first segment's scorable updates are covered: coverage is its share
  const double first =
      static_cast<double>(BounceStream::expected_scorable(stream.segments[0], 10, 30));
  EXPECT_NEAR(r.coverage, first / static_cast<double>(r.scorable), 1e-12);
  EXPECT_EQ(r.covered, r.scored);
  // AND the two later segments are never reacquired: their durations count
  EXPECT_EQ(r.segments_not_reacquired, 2u);
  ASSERT_EQ(r.reacquire_per_segment_s.size(), 3u);
  EXPECT_NEAR(r.reacquire_per_segment_s[1], stream.segments[1].duration_s(), 1e-12);
  EXPECT_NEAR(r.reacquire_per_segment_s[2], stream.segments[2].duration_s(), 1e-12);
  for (const OnlineUpdateRecord& record : r.records) {
    if (record.segment > 0) {
      EXPECT_FALSE(record.covered);
    }
  }
}

TEST(OnlineEvaluation, ReacquisitionIsTheTimeToTheFirstCoveredUpdate) {
  // GIVEN an estimator that restarts 4 frames after each impact
  const BounceStream stream;
  TruthEstimator estimator(stream, true, 4);
  const OnlineEvaluationResult r =
      evaluate_online(estimator, truth_model(), stream.track, stream.segments, {});
  // THEN the first segment is covered from its second sample (an estimate needs two)
  // and the later ones 4 frames after their start; the median is 4 frames
  ASSERT_EQ(r.reacquire_per_segment_s.size(), 3u);
  EXPECT_NEAR(r.reacquire_per_segment_s[0], 1.0 / kRateHz, 1e-12);
  EXPECT_NEAR(r.reacquire_per_segment_s[1], 4.0 / kRateHz, 1e-12);
  EXPECT_NEAR(r.reacquire_per_segment_s[2], 4.0 / kRateHz, 1e-12);
  EXPECT_NEAR(r.reacquire_s, 4.0 / kRateHz, 1e-12);
  // AND with observe 0.05 s (10 frames) the lag does not cost coverage
  EXPECT_DOUBLE_EQ(r.coverage, 1.0);
  // WHILE with observe 0 the 4 lagging frames of the two later segments are uncovered
  OnlineEvaluationOptions options;
  options.observe_s = 0.0;
  const OnlineEvaluationResult r0 =
      evaluate_online(estimator, truth_model(), stream.track, stream.segments, options);
  EXPECT_EQ(r0.scorable - r0.covered, 1u + 4u + 4u);  // sample 0 has no estimate yet
  EXPECT_NEAR(r0.reacquire_s, r.reacquire_s, 1e-12);  // whatever S is
}

TEST(OnlineEvaluation, TheErrorIsAgainstTheNearestSampleOfTheSegment) {
  // GIVEN sample 50 of the first flight moved 3 cm up
  BounceStream stream;
  stream.track.samples[50].p_world.z() += 0.03;
  TruthEstimator estimator(stream, true);
  const OnlineEvaluationResult r =
      evaluate_online(estimator, truth_model(), stream.track, stream.segments, {});
  // THEN exactly the update 30 frames earlier (its reference) has a 3 cm error
  EXPECT_NEAR(r.records[20].error_m, 0.03, 1e-6);
  EXPECT_LT(r.records[19].error_m, 1e-6);
  EXPECT_LT(r.records[21].error_m, 1e-6);
  // AND the moved sample's own update is scored as usual
  EXPECT_TRUE(r.records[50].scorable);
  EXPECT_LT(r.records[50].error_m, 1e-6);
}

TEST(OnlineEvaluation, OutliersAndSamplesOutsideSegmentsAreFedButNeverScorable) {
  // GIVEN sample 60 an outlier of segment 0 and segment 1 starting 5 samples late
  BounceStream stream;
  stream.segments[0].outliers = {60};
  stream.segments[1].begin += 5;
  stream.segments[1].t_start_s = stream.track.samples[stream.segments[1].begin].t_s;
  TruthEstimator estimator(stream, true);
  const OnlineEvaluationResult r =
      evaluate_online(estimator, truth_model(), stream.track, stream.segments, {});
  // THEN every sample is still an update
  EXPECT_EQ(r.updates, stream.track.size());
  // AND the outlier and the samples outside every segment have no segment, no score
  for (const std::size_t i : {std::size_t{60}, std::size_t{90}, std::size_t{94}}) {
    EXPECT_EQ(r.records[i].segment, OnlineUpdateRecord::kNoSegment) << i;
    EXPECT_FALSE(r.records[i].scorable) << i;
  }
  // AND the update whose target is the outlier has no reference within half a frame
  EXPECT_FALSE(r.records[30].scorable);
  EXPECT_TRUE(r.records[29].scorable);
  EXPECT_TRUE(r.records[31].scorable);
  // AND segment 1 counts from its own (later) start, where the estimator restarted
  EXPECT_NEAR(r.reacquire_per_segment_s[1], 0.0, 1e-12);
  // AND its scorable count follows its shorter length
  std::size_t scorable_1 = 0;
  for (const OnlineUpdateRecord& record : r.records)
    scorable_1 += record.segment == 1 && record.scorable;
  EXPECT_EQ(scorable_1, BounceStream::expected_scorable(stream.segments[1], 10, 30));
}

TEST(OnlineEvaluation, AnEstimateOfThePreviousFlightIsNotCovered) {
  // GIVEN an estimator that restarts 15 frames after each impact (after observe = 10 frames)
  const BounceStream stream;
  TruthEstimator estimator(stream, true, 15);
  const OnlineEvaluationResult r =
      evaluate_online(estimator, truth_model(), stream.track, stream.segments, {});
  // THEN frames 10..14 of segments 1 and 2 are scorable but not covered, and not scored
  EXPECT_EQ(r.scorable - r.covered, 2u * 5u);
  for (std::size_t s = 1; s < 3; ++s) {
    const std::size_t begin = stream.segments[s].begin;
    EXPECT_TRUE(r.records[begin + 12].scorable);
    EXPECT_FALSE(r.records[begin + 12].covered);
    EXPECT_TRUE(std::isnan(r.records[begin + 12].error_m));
    EXPECT_TRUE(r.records[begin + 15].covered);
  }
}

// The truth of the stream plus Gaussian noise of a known covariance P (p, v),
// drawn afresh at every update, reported with that covariance (or a scaled one).
class GaussianEstimator : public Estimator {
 public:
  GaussianEstimator(const BounceStream& stream, const Eigen::Matrix<double, 6, 6>& P,
                    double reported_scale, unsigned seed)
      : stream_(stream), P_(P), scale_(reported_scale), L_(P.llt().matrixL()), rng_(seed) {}
  UpdateResult update(const Measurement& m) override {
    index_ = static_cast<std::size_t>(std::lround(m.t_s * kRateHz));
    for (int j = 0; j < 6; ++j) noise_(j) = normal_(rng_);
    noise_ = L_ * noise_;
    return {};
  }
  std::optional<Estimate> estimate() const override {
    const std::size_t flight = stream_.flight_of[index_];
    const double t = stream_.track.samples[index_].t_s;
    const prediction::PathPoint truth = stream_.flights[flight].at(t);
    Estimate e;
    e.t_s = t;
    e.p_world = truth.p_world + noise_.head<3>();
    e.v_world = truth.v_world + noise_.tail<3>();
    e.covariance = scale_ * P_;
    e.track_start_s = stream_.segments[flight].t_start_s;
    return e;
  }
  void reset() override {}
  std::string name() const override { return "gaussian"; }

 private:
  const BounceStream& stream_;
  Eigen::Matrix<double, 6, 6> P_;
  double scale_;
  Eigen::Matrix<double, 6, 6> L_;
  std::mt19937 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  std::size_t index_ = 0;
  Eigen::Matrix<double, 6, 1> noise_ = Eigen::Matrix<double, 6, 1>::Zero();
};

Eigen::Matrix<double, 6, 6> example_covariance() {
  Eigen::Matrix<double, 6, 6> P = Eigen::Matrix<double, 6, 6>::Zero();
  P.diagonal() << 9e-6, 4e-6, 6e-6, 2.5e-3, 1.6e-3, 3.6e-3;  // 2-3 mm, 40-60 mm/s
  P(0, 3) = P(3, 0) = 0.5 * std::sqrt(9e-6 * 2.5e-3);        // p-v correlation
  P(2, 5) = P(5, 2) = -0.3 * std::sqrt(6e-6 * 3.6e-3);
  return P;
}

TEST(OnlineEvaluation, TheNormalisedErrorOfACorrectGaussianEstimateAveragesOne) {
  // GIVEN the stream with 2 mm measurement noise, and estimates that are the truth
  // plus Gaussian noise of covariance P, reported with P
  const BounceStream stream(0.002, 7);
  GaussianEstimator estimator(stream, example_covariance(), 1.0, 11);
  // WHEN scored online (the prediction propagates P; R of the reference is added)
  const OnlineEvaluationResult r =
      evaluate_online(estimator, truth_model(), stream.track, stream.segments, {});
  ASSERT_GT(r.scored, 100u);
  // THEN 3 e is chi-square with 3 dof: its mean lies in the 99% band of the mean
  // of `scored` such draws, and the median near 0.79 (chi2_3 median / 3)
  std::vector<double> three_e;
  for (const double e : r.nees) three_e.push_back(3.0 * e);
  const testing::ChiSquareBand band =
      testing::average_chi_square_band(3, static_cast<int>(three_e.size()), 0.01);
  EXPECT_GE(testing::mean(three_e), band.lower);
  EXPECT_LE(testing::mean(three_e), band.upper);
  EXPECT_NEAR(r.median_nees, 0.79, 0.15);
  std::cout << "[ measured ] online: " << three_e.size() << " scored, mean 3e "
            << testing::mean(three_e) << " (band " << band.lower << ".." << band.upper
            << "), median e " << r.median_nees << "\n";
  // AND an estimator that reports a 10x too small covariance is flagged (e ~ 10 for the
  // estimate's part)
  GaussianEstimator overconfident(stream, example_covariance(), 0.1, 11);
  const OnlineEvaluationResult bad =
      evaluate_online(overconfident, truth_model(), stream.track, stream.segments, {});
  EXPECT_GT(bad.median_nees, 3.0);
  std::cout << "[ measured ] overconfident: median e " << bad.median_nees << "\n";
}

TEST(OnlineEvaluation, RealEstimatorsRunOnTheStreamWithoutThrowing) {
  // GIVEN every registered estimator on the noisy three-flight stream
  const BounceStream stream(0.002, 3);
  EstimatorConfig config;
  config.common.model = truth_model();
  for (const std::string& name : estimator_names()) {
    SCOPED_TRACE(name);
    const OnlineEvaluationResult r =
        evaluate_online(name, config, stream.track, stream.segments, {});
    // THEN the counts are consistent (what each achieves is measured on recorded tracks)
    EXPECT_EQ(r.estimator, name);
    EXPECT_EQ(r.updates, stream.track.size());
    EXPECT_LE(r.covered, r.scorable);
    EXPECT_LE(r.scored, r.covered);
    EXPECT_EQ(r.reacquire_per_segment_s.size(), 3u);
    // AND the first flight, which starts the stream, is covered after the start-up
    EXPECT_GT(r.covered, 0u);
  }
}

TEST(OnlineEvaluation, CombiningPoolsCountsAndValues) {
  const BounceStream stream;
  TruthEstimator restarts(stream, true, 4);
  TruthEstimator never(stream, false);
  const OnlineEvaluationResult parts[2] = {
      evaluate_online(restarts, truth_model(), stream.track, stream.segments, {}),
      evaluate_online(never, truth_model(), stream.track, stream.segments, {})};
  const OnlineEvaluationResult total = combine_online_results(parts);
  EXPECT_EQ(total.scorable, parts[0].scorable + parts[1].scorable);
  EXPECT_EQ(total.covered, parts[0].covered + parts[1].covered);
  EXPECT_EQ(total.segments, 6u);
  EXPECT_EQ(total.segments_not_reacquired, 2u);
  EXPECT_DOUBLE_EQ(total.coverage,
                   static_cast<double>(total.covered) / static_cast<double>(total.scorable));
  EXPECT_EQ(total.reacquire_per_segment_s.size(), 6u);
  EXPECT_TRUE(total.records.empty());
}

TEST(OnlineEvaluation, CommonErrorsAreAtTheUpdatesEveryEstimatorScored) {
  // GIVEN, on the same stream with sample 50 moved 3 cm, one estimator that restarts
  // at every impact and one that never does
  BounceStream stream;
  stream.track.samples[50].p_world.z() += 0.03;
  TruthEstimator restarts(stream, true);
  TruthEstimator never(stream, false);
  const OnlineEvaluationResult results[2] = {
      evaluate_online(restarts, truth_model(), stream.track, stream.segments, {}),
      evaluate_online(never, truth_model(), stream.track, stream.segments, {})};
  // WHEN their errors are taken on the updates both scored
  const std::vector<std::vector<double>> common = common_scored_errors(results);
  // THEN those are the first segment's scorable updates, for both, in order
  ASSERT_EQ(common.size(), 2u);
  const std::size_t first = BounceStream::expected_scorable(stream.segments[0], 10, 30);
  EXPECT_EQ(common[0].size(), first);
  EXPECT_EQ(common[1].size(), first);
  EXPECT_LT(common[0].size(), results[0].errors_m.size());
  // AND the update whose reference is the moved sample (update 20, the 11th scorable) is
  // the one 3 cm off in both
  EXPECT_NEAR(common[0][10], 0.03, 1e-6);
  EXPECT_NEAR(common[1][10], 0.03, 1e-6);
  // AND results without records are refused
  OnlineEvaluationOptions options;
  options.keep_records = false;
  const OnlineEvaluationResult bare[1] = {
      evaluate_online(never, truth_model(), stream.track, stream.segments, options)};
  EXPECT_THROW(common_scored_errors(bare), Error);
}

TEST(OnlineEvaluation, BadOptionsAndSegmentsThrow) {
  const BounceStream stream;
  TruthEstimator estimator(stream, true);
  OnlineEvaluationOptions options;
  options.horizon_s = 0.0;
  EXPECT_THROW(evaluate_online(estimator, truth_model(), stream.track, stream.segments, options),
               Error);
  options = {};
  options.observe_s = -0.1;
  EXPECT_THROW(evaluate_online(estimator, truth_model(), stream.track, stream.segments, options),
               Error);
  std::vector<FlightSegment> segments = stream.segments;
  segments.back().end = stream.track.size() + 1;
  EXPECT_THROW(evaluate_online(estimator, truth_model(), stream.track, segments, {}), Error);
}

}  // namespace
}  // namespace intercept::estimation
