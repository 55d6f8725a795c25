// The learned prior's conditional part (flight_prior.hpp): the kernel mixture
// over the recorded shot kinds, its JSON, its validation, and issue 16's
// must-hold on the recorded pam-o80 tracks: cross-validated by track (the
// prior fitted on one half of the files, evaluated on the other, both ways),
// at observe 0.1 s the best estimator with the prior improves its median
// error by at least 15% over no prior. That test skips with a message when
// the shared data folder is absent.

#include <gtest/gtest.h>

#include <Eigen/Cholesky>

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "intercept/estimation/estimator_registry.hpp"
#include "intercept/estimation/evaluation.hpp"
#include "intercept/estimation/flight_plausibility.hpp"
#include "intercept/estimation/flight_prior.hpp"
#include "intercept/estimation/segmentation.hpp"
#include "intercept/estimation/track_io.hpp"
#include "intercept/estimation/trajectory_fit.hpp"
#include "intercept/prediction/error.hpp"
#include "intercept/testing/synthetic_track.hpp"

namespace intercept::estimation {
namespace {

namespace fs = std::filesystem;

// A sample whose velocity is v_world and whose spin is [k, spin in the velocity frame].
PriorSample sample_at(const Eigen::Vector3d& v_world, const Eigen::Vector4d& y,
                      double spin_sigma = 5.0) {
  PriorSample s;
  s.k = y[0];
  s.spin_world = velocity_frame(v_world) * y.tail<3>();
  s.v_world = v_world;
  s.spin_side_sigma = spin_sigma;
  s.spin_up_sigma = spin_sigma;
  return s;
}

// Two shot kinds: a flat launch (|v_h| 4.5, v_up 0.5) with backspin, and a
// steep bounce (|v_h| 2, v_up 3.5) with topspin; 20 samples each, jittered.
std::vector<PriorSample> two_kinds(std::mt19937& rng) {
  std::normal_distribution<double> jitter(0.0, 1.0);
  std::uniform_real_distribution<double> heading(-3.14159, 3.14159);
  std::vector<PriorSample> samples;
  for (int i = 0; i < 40; ++i) {
    const bool launch = i % 2 == 0;
    const double h = launch ? 4.5 : 2.0;
    const double psi = heading(rng);
    const Eigen::Vector3d v(h * std::cos(psi), h * std::sin(psi), launch ? 0.5 : 3.5);
    const Eigen::Vector4d y = launch ? Eigen::Vector4d(0.10, -10.0, 20.0, 5.0)
                                     : Eigen::Vector4d(0.16, -30.0, -50.0, -10.0);
    const Eigen::Vector4d noise(0.002 * jitter(rng), 2.0 * jitter(rng), 2.0 * jitter(rng),
                                2.0 * jitter(rng));
    samples.push_back(
        sample_at(v + 0.05 * Eigen::Vector3d(jitter(rng), jitter(rng), 0.0), y + noise));
  }
  return samples;
}

TEST(FlightPriorConditional, NearAShotKindTheConditionedPriorIsThatKindsParametersAndNarrow) {
  // GIVEN a prior fitted on two shot kinds
  std::mt19937 rng(7);
  const FlightPrior prior = fit_flight_prior(two_kinds(rng), "drag-magnus");
  ASSERT_TRUE(prior.conditional.has_value());
  EXPECT_EQ(prior.conditional->components.size(), 40u);
  // WHEN it is conditioned on a launch's and a bounce's velocity (any heading)
  for (const double psi : {0.3, 2.0, -2.5}) {
    const Eigen::Vector3d v_launch(4.5 * std::cos(psi), 4.5 * std::sin(psi), 0.5);
    const Eigen::Vector3d v_bounce(2.0 * std::cos(psi), 2.0 * std::sin(psi), 3.5);
    const FlightPrior launch = condition_on_velocity(prior, v_launch, 0.12, 0.05, 50.0);
    const FlightPrior bounce = condition_on_velocity(prior, v_bounce, 0.12, 0.05, 50.0);
    // THEN each is (nearly) its own kind's parameters, not the pooled mean: the
    // background (weight w0, spin 0, k 0.12) against the kind's 20 components
    // (weights near 1: their jitter is a tenth of the bandwidth) pulls w0 / (20 + w0)
    // of the way towards it
    const double w0 = prior.conditional->background_weight;
    const double pull = w0 / (20.0 + w0);
    EXPECT_FALSE(launch.conditional.has_value());
    EXPECT_NEAR(launch.mean[0], 0.10 + pull * (0.12 - 0.10), 0.003);
    EXPECT_NEAR(launch.mean[2], 20.0 * (1.0 - pull), 2.0);
    EXPECT_NEAR(bounce.mean[0], 0.16 + pull * (0.12 - 0.16), 0.003);
    EXPECT_NEAR(bounce.mean[2], -50.0 * (1.0 - pull), 2.0);
    // and far narrower than the one Gaussian over both kinds (the background,
    // 50 rad/s, keeps about w0 / (20 + w0) of its 2500 rad^2/s^2)
    EXPECT_LT(launch.covariance(2, 2), 0.1 * prior.covariance(2, 2));
    EXPECT_LT(bounce.covariance(2, 2), 0.1 * prior.covariance(2, 2));
    EXPECT_NO_THROW(launch.validate());
    EXPECT_NO_THROW(bounce.validate());
  }
}

TEST(FlightPriorConditional, FarFromEveryComponentTheEstimatorsOwnPriorComesBack) {
  std::mt19937 rng(11);
  const FlightPrior prior = fit_flight_prior(two_kinds(rng), "drag-magnus");
  // A 9 m/s throw: 9 bandwidths from the nearest component.
  const FlightPrior far =
      condition_on_velocity(prior, Eigen::Vector3d(9.0, 0.0, 2.0), 0.12, 0.05, 50.0);
  EXPECT_NEAR(far.mean[0], 0.12, 1e-6);
  for (int i = 1; i < 4; ++i) EXPECT_NEAR(far.mean[i], 0.0, 1e-6);
  EXPECT_NEAR(std::sqrt(far.covariance(0, 0)), 0.05, 1e-6);
  for (int i = 1; i < 4; ++i) EXPECT_NEAR(std::sqrt(far.covariance(i, i)), 50.0, 1e-4);
}

TEST(FlightPriorConditional, TheMixturesMomentsAreThoseOfItsWeightedComponents) {
  // GIVEN a hand-built prior: one component at x = (2, 1), unit bandwidth,
  // background weight 1
  FlightPrior prior;
  prior.covariance = Eigen::Matrix4d::Identity();
  ConditionalPrior c;
  c.bandwidth = Eigen::Vector2d(1.0, 1.0);
  c.background_weight = 1.0;
  PriorComponent component;
  component.features = Eigen::Vector2d(2.0, 1.0);
  component.parameters = Eigen::Vector4d(0.2, 10.0, 20.0, 30.0);
  c.components.push_back(component);
  prior.conditional = c;
  prior.validate();
  // WHEN conditioned one bandwidth away in |v_h| (w = exp(-1/2))
  const Eigen::Vector4d m0(0.1, 0.0, 0.0, 0.0);
  const Eigen::Matrix4d S0 = Eigen::Vector4d(0.01, 100.0, 100.0, 100.0).asDiagonal();
  const FlightPrior g = condition_on_velocity(prior, Eigen::Vector3d(0.0, 3.0, 1.0), m0, S0);
  // THEN mean and covariance are the two-component mixture's
  const double w = std::exp(-0.5);
  const double a = 1.0 / (1.0 + w);
  const double b = w / (1.0 + w);
  const Eigen::Vector4d mean = a * m0 + b * component.parameters;
  const Eigen::Vector4d d0 = m0 - mean;
  const Eigen::Vector4d d1 = component.parameters - mean;
  const Eigen::Matrix4d covariance = a * (S0 + d0 * d0.transpose()) + b * (d1 * d1.transpose());
  EXPECT_LT((g.mean - mean).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((g.covariance - covariance).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(FlightPriorConditional, WithoutAConditionalPartThePriorIsReturnedAsItIs) {
  FlightPrior prior;
  prior.mean = Eigen::Vector4d(0.13, -5.0, 10.0, 2.0);
  prior.covariance = Eigen::Vector4d(1e-4, 400.0, 900.0, 100.0).asDiagonal();
  const FlightPrior g =
      condition_on_velocity(prior, Eigen::Vector3d(3.0, 1.0, 2.0), 0.12, 0.05, 50.0);
  EXPECT_EQ(g.mean, prior.mean);
  EXPECT_EQ(g.covariance, prior.covariance);
}

TEST(FlightPriorConditional, OnlyWellDeterminedSegmentsBecomeComponentsAndDragPriorsHaveNone) {
  std::mt19937 rng(3);
  std::vector<PriorSample> samples = two_kinds(rng);
  samples[0].spin_side_sigma = 31.0;  // above component_max_spin_sigma (30)
  samples[1].spin_up_sigma = std::numeric_limits<double>::infinity();
  const FlightPrior prior = fit_flight_prior(samples, "drag-magnus");
  ASSERT_TRUE(prior.conditional.has_value());
  EXPECT_EQ(prior.conditional->components.size(), samples.size() - 2);
  EXPECT_EQ(prior.segments, samples.size());
  EXPECT_FALSE(fit_flight_prior(samples, "drag").conditional.has_value());
  PriorOptions off;
  off.conditional = false;
  EXPECT_FALSE(fit_flight_prior(samples, "drag-magnus", off).conditional.has_value());
  // No qualifying sample: the one Gaussian only.
  for (PriorSample& s : samples) s.spin_side_sigma = 100.0;
  EXPECT_FALSE(fit_flight_prior(samples, "drag-magnus").conditional.has_value());
}

TEST(FlightPriorConditional, TheConditionalPartRoundTripsThroughJson) {
  std::mt19937 rng(5);
  const FlightPrior prior = fit_flight_prior(two_kinds(rng), "drag-magnus");
  const FlightPrior back = flight_prior_from_json(to_json(prior), "test");
  ASSERT_TRUE(back.conditional.has_value());
  ASSERT_EQ(back.conditional->components.size(), prior.conditional->components.size());
  EXPECT_EQ(back.conditional->bandwidth, prior.conditional->bandwidth);
  EXPECT_EQ(back.conditional->background_weight, prior.conditional->background_weight);
  for (std::size_t i = 0; i < back.conditional->components.size(); ++i) {
    EXPECT_LT(
        (back.conditional->components[i].parameters - prior.conditional->components[i].parameters)
            .cwiseAbs()
            .maxCoeff(),
        1e-12);
    EXPECT_LT((back.conditional->components[i].features - prior.conditional->components[i].features)
                  .cwiseAbs()
                  .maxCoeff(),
              1e-12);
  }
}

TEST(FlightPriorConditional, BadConditionalPartsAreRefusedNamingTheField) {
  std::mt19937 rng(9);
  const FlightPrior good = fit_flight_prior(two_kinds(rng), "drag-magnus");
  const auto refuses = [](FlightPrior p, const std::string& needle) {
    try {
      p.validate();
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      return;
    }
    ADD_FAILURE() << "accepted; expected an error naming " << needle;
  };
  FlightPrior p = good;
  p.conditional->bandwidth[1] = 0.0;
  refuses(p, "bandwidth");
  p = good;
  p.conditional->background_weight = -1.0;
  refuses(p, "background_weight");
  p = good;
  p.conditional->background_weight = 0.0;  // the mixture could lose rank
  refuses(p, "background_weight");
  p = good;
  p.conditional->components[3].parameters[0] = -0.1;
  refuses(p, "component 3");
  p = good;
  p.conditional->components.clear();
  refuses(p, "no components");
  p = good;
  p.model = "drag";
  refuses(p, "conditional");
  PriorOptions options;
  options.bandwidth[0] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(fit_flight_prior(two_kinds(rng), "drag-magnus", options), Error);
  // A JSON row of the wrong width names the field.
  std::string text = to_json(good);
  const std::size_t at = text.find("\"components\": [");
  ASSERT_NE(at, std::string::npos);
  text.insert(at + std::string("\"components\": [").size(), "[1, 2, 3],");
  try {
    flight_prior_from_json(text, "bad.json");
    ADD_FAILURE() << "a 3-number component row was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("rows of 6 numbers"), std::string::npos) << e.what();
  }
}

TEST(FlightPriorConditional, EveryEstimatorConditionsOnTheFlightsFirstVelocity) {
  // GIVEN a flight launched at v0 = (4, 1, 3) m/s with 60 rad/s of side spin
  // (about z), observed for 0.15 s, and a prior with two kinds of shot: kind A
  // at the launch's features with that spin, kind B with the opposite spin at
  // the features the flight has when the observation ends (v_up 1.5 m/s lower:
  // 3 bandwidths away)
  testing::SyntheticTrackOptions options;
  options.v0_world = Eigen::Vector3d(4.0, 1.0, 3.0);
  options.spin_world = Eigen::Vector3d(0.0, 0.0, 60.0);
  options.duration_s = 0.15;
  options.seed = 21;
  const testing::SyntheticTrack track = testing::make_synthetic_track(options);
  const Eigen::Vector3d v_late = track.truth.back().v_world;
  ASSERT_GT(options.v0_world.z() - v_late.z(), 1.2);
  const auto kind = [](const Eigen::Vector3d& v, const Eigen::Vector3d& spin) {
    PriorComponent c;
    c.features = prior_features(v);
    c.parameters << 0.15, velocity_frame(v).transpose() * spin;
    return c;
  };
  FlightPrior prior;
  prior.mean = Eigen::Vector4d(0.15, 0.0, 0.0, 0.0);
  prior.covariance = Eigen::Vector4d(1e-4, 3600.0, 3600.0, 3600.0).asDiagonal();
  ConditionalPrior conditional;
  for (int i = 0; i < 20; ++i) {
    conditional.components.push_back(kind(options.v0_world, options.spin_world));
    conditional.components.push_back(kind(v_late, -options.spin_world));
  }
  prior.conditional = conditional;
  prior.validate();
  EstimatorConfig config;
  config.prior = prior;
  // WHEN each spin estimator runs the flight
  for (const std::string name : {"ekf-drag-magnus", "ceres-drag-magnus", "smoother-magnus"}) {
    const auto estimator = make_estimator(name, config);
    for (const Measurement& m : track.measurements) estimator->update(m);
    const std::optional<Estimate> estimate = estimator->estimate();
    ASSERT_TRUE(estimate.has_value() && estimate->spin_world.has_value()) << name;
    // THEN its spin is kind A's (the launch's), not kind B's: the component
    // along v is unobservable, so compare the parts perpendicular to v0
    const Eigen::Vector3d u = options.v0_world.normalized();
    const auto perpendicular = [&](const Eigen::Vector3d& w) { return w - w.dot(u) * u; };
    const Eigen::Vector3d w = perpendicular(*estimate->spin_world);
    EXPECT_LT((w - perpendicular(options.spin_world)).norm(), 20.0)
        << name << " spin " << estimate->spin_world->transpose();
    EXPECT_GT((w - perpendicular(-options.spin_world)).norm(), 80.0) << name;
  }
}

// ---------------------------------------------------------------------------
// Issue 16's must-hold on the recorded tracks.

fs::path recorded_dir() { return fs::path(INTERCEPT_SHARED_DIR) / "data/tracks/pam-o80"; }

constexpr double kDefaultSigmaM = 0.002;  // the tracks have no sigma columns

struct Half {
  std::vector<PriorSample> samples;  // the converged ballistic fits, as `fit --prior-out` pools
  std::vector<EvaluationCase> cases;
};

TEST(FlightPriorRecorded,
     CrossValidatedByTrackThePriorCutsTheBestEstimatorsErrorByAtLeast15Percent) {
  if (!fs::is_directory(recorded_dir())) {
    GTEST_SKIP() << "recorded tracks not found in " << recorded_dir()
                 << " (set INTERCEPT_SHARED_DIR to the shared/ folder to run this test)";
  }
  // GIVEN the pam-o80 files split into halves by their sorted index (odd / even)
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(recorded_dir())) {
    if (entry.path().extension() == ".csv") files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  ASSERT_GE(files.size(), 10u);
  EvaluationOptions options;  // observe 0.1 s, horizon 0.15 s
  options.default_sigma_m = kDefaultSigmaM;
  TrajectoryFitOptions fit;
  fit.fit_spin = true;
  Half halves[2];
  for (std::size_t f = 0; f < files.size(); ++f) {
    const Track track = read_track(files[f].string());
    const std::vector<FlightSegment> flights =
        ballistic_segments(track, segment_free_flights(track), kDefaultSigmaM);
    Half& half = halves[f % 2];
    for (const FlightSegment& segment : flights) {
      const TrajectoryFitResult r = fit_trajectory(
          segment_measurements(track, segment, kDefaultSigmaM), segment.t_start_s, fit);
      if (r.converged) half.samples.push_back(r.to_prior_sample());
    }
    for (auto& c : make_evaluation_cases(track, flights, options)) half.cases.push_back(c);
  }
  // WHEN every estimator that reads a prior runs each half without and with
  // the prior fitted on the other half
  std::vector<std::string> names;
  for (const std::string& name : estimator_names()) {
    if (uses_flight_prior(name)) names.push_back(name);
  }
  ASSERT_FALSE(names.empty());
  double best_with[2] = {std::numeric_limits<double>::infinity(),
                         std::numeric_limits<double>::infinity()};
  double best_without_same[2] = {0.0, 0.0};
  std::string best_name[2];
  for (int h = 0; h < 2; ++h) {
    EstimatorConfig with_prior;
    with_prior.prior = fit_flight_prior(halves[1 - h].samples, "drag-magnus");
    for (const std::string& name : names) {
      const EvaluationResult without =
          evaluate_estimator(name, EstimatorConfig{}, halves[h].cases, options);
      const EvaluationResult with = evaluate_estimator(name, with_prior, halves[h].cases, options);
      std::cout << "[ prior cv ] half " << h << " " << name << ": " << with.segments
                << " segments, median " << 1e3 * without.median_error_m << " -> "
                << 1e3 * with.median_error_m << " mm (NEES " << without.median_nees << " -> "
                << with.median_nees << ")\n";
      if (with.median_error_m < best_with[h]) {
        best_with[h] = with.median_error_m;
        best_without_same[h] = without.median_error_m;
        best_name[h] = name;
      }
    }
  }
  // THEN on both halves the best estimator with the prior is at least 15% better than without
  for (int h = 0; h < 2; ++h) {
    EXPECT_LE(best_with[h], 0.85 * best_without_same[h])
        << "half " << h << ": " << best_name[h] << " " << best_without_same[h] << " -> "
        << best_with[h] << " m";
  }
}

}  // namespace
}  // namespace intercept::estimation
