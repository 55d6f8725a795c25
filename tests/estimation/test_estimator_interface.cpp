// The estimator registry and the per-frame contract every registered
// estimator keeps (Estimator::update in estimator.hpp), through the public API.

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "intercept/estimation/estimator_registry.hpp"
#include "intercept/prediction/error.hpp"
#include "intercept/testing/estimator_runs.hpp"
#include "intercept/testing/matchers.hpp"
#include "intercept/testing/synthetic_track.hpp"

namespace intercept::estimation {
namespace {

// "ekf-drag" -> "ekf_drag" (test names allow no dashes).
std::string readable_test_name(const ::testing::TestParamInfo<std::string>& param_info) {
  std::string name = param_info.param;
  for (char& c : name) {
    if (c == '-') c = '_';
  }
  return name;
}

using testing::identical;

// ---------------------------------------------------------------------------
// Registry

TEST(EstimatorRegistry, ListsTheRecursiveEstimators) {
  const std::vector<std::string> names = estimator_names();
  for (const char* required :
       {"paper-queue", "ekf-ballistic", "ekf-drag", "ekf-drag-k", "ekf-drag-magnus", "ukf-drag"}) {
    EXPECT_NE(std::find(names.begin(), names.end(), required), names.end()) << required;
  }
}

TEST(EstimatorRegistry, EveryNameBuildsAndReportsItsName) {
  for (const std::string& name : estimator_names()) {
    const auto estimator = make_estimator(name);
    ASSERT_NE(estimator, nullptr) << name;
    EXPECT_EQ(estimator->name(), name);
    EXPECT_FALSE(estimator->estimate().has_value()) << name << " has an estimate before data";
  }
}

TEST(EstimatorRegistry, UnknownNameThrowsListingTheKnownOnes) {
  try {
    make_estimator("kalman-magic");
    FAIL() << "no exception";
  } catch (const Error& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find("kalman-magic"), std::string::npos) << message;
    for (const std::string& name : estimator_names()) {
      EXPECT_NE(message.find(name), std::string::npos) << message << " lacks " << name;
    }
  }
}

TEST(EstimatorRegistry, InvalidConfigThrowsNamingTheField) {
  struct Case {
    const char* field;
    std::function<void(EstimatorConfig&)> spoil;
  };
  const std::vector<Case> cases = {
      {"gap_reset_s", [](EstimatorConfig& c) { c.common.gap_reset_s = 0.0; }},
      {"gate_chi2", [](EstimatorConfig& c) { c.common.gate_chi2 = -1.0; }},
      {"queue_size", [](EstimatorConfig& c) { c.paper_queue.queue_size = 1; }},
      {"accel_noise_psd", [](EstimatorConfig& c) { c.kalman.accel_noise_psd = -0.5; }},
      {"max_substep_s",
       [](EstimatorConfig& c) {
         c.kalman.max_substep_s = std::numeric_limits<double>::quiet_NaN();
       }},
      {"ukf_alpha", [](EstimatorConfig& c) { c.kalman.ukf_alpha = 2.0; }},
      // absurd ball, air and step parameters
      {"mass", [](EstimatorConfig& c) { c.common.model.ball.mass_kg = -0.0027; }},
      {"mass", [](EstimatorConfig& c) { c.common.model.ball.mass_kg = 0.0; }},
      {"diameter", [](EstimatorConfig& c) { c.common.model.ball.diameter_m = -0.04; }},
      {"density",
       [](EstimatorConfig& c) {
         c.common.model.air.density_kg_m3 = std::numeric_limits<double>::quiet_NaN();
       }},
      {"gap_reset_s",
       [](EstimatorConfig& c) { c.common.gap_reset_s = std::numeric_limits<double>::infinity(); }},
      {"max_substep_s", [](EstimatorConfig& c) { c.kalman.max_substep_s = 0.0; }},
      {"integration_dt_s", [](EstimatorConfig& c) { c.window_fit.integration_dt_s = 0.0; }},
      {"max_iterations", [](EstimatorConfig& c) { c.window_fit.max_iterations = 0; }},
      {"max_iterations", [](EstimatorConfig& c) { c.smoother.max_iterations = -1; }},
      {"young_samples", [](EstimatorConfig& c) { c.common.recovery.young_samples = 33; }},
      {"guard_accel", [](EstimatorConfig& c) { c.common.recovery.guard_accel = -50.0; }},
      {"guard_accel",
       [](EstimatorConfig& c) {
         c.common.recovery.guard_accel = std::numeric_limits<double>::quiet_NaN();
       }},
      {"guard_after_samples",
       [](EstimatorConfig& c) { c.common.recovery.guard_after_samples = 3; }},
  };
  for (const std::string& name : estimator_names()) {
    for (const Case& c : cases) {
      EstimatorConfig config;
      c.spoil(config);
      try {
        make_estimator(name, config);
        ADD_FAILURE() << name << ": no exception for " << c.field;
      } catch (const Error& error) {
        EXPECT_NE(std::string(error.what()).find(c.field), std::string::npos)
            << name << ": '" << error.what() << "' does not name " << c.field;
      }
    }
  }
}

// ---------------------------------------------------------------------------
// Contract, parameterised over every registered name.

class EstimatorContract : public ::testing::TestWithParam<std::string> {
 protected:
  static constexpr std::size_t kPrefix = 30;  // good samples before the bad one

  EstimatorContract() {
    testing::SyntheticTrackOptions options;
    options.duration_s = 0.3;
    options.seed = 11;
    track_ = testing::make_synthetic_track(options).measurements;
  }

  // GIVEN an estimator and its twin fed the same kPrefix good samples
  // WHEN only the subject gets `bad`
  // THEN it returns `expected`, and its estimates equal the twin's exactly,
  //      right away and after every following good sample.
  void expect_rejected_without_trace(const Measurement& bad, UpdateStatus expected) {
    const auto subject = make_estimator(GetParam());
    const auto twin = make_estimator(GetParam());
    for (std::size_t i = 0; i < kPrefix; ++i) {
      const UpdateStatus a = subject->update(track_[i]).status;
      const UpdateStatus b = twin->update(track_[i]).status;
      ASSERT_EQ(a, b);
    }
    // (both get the same calls, estimate() included, except for `bad`)
    ASSERT_TRUE(subject->estimate().has_value());
    ASSERT_TRUE(twin->estimate().has_value());
    const UpdateStatus status = subject->update(bad).status;
    EXPECT_EQ(status, expected) << "got " << to_string(status);
    EXPECT_TRUE(identical(subject->estimate(), twin->estimate()));
    for (std::size_t i = kPrefix; i < track_.size(); ++i) {
      const UpdateStatus a = subject->update(track_[i]).status;
      const UpdateStatus b = twin->update(track_[i]).status;
      ASSERT_EQ(a, b) << "sample " << i;
      ASSERT_TRUE(identical(subject->estimate(), twin->estimate())) << "sample " << i;
    }
  }

  std::vector<Measurement> track_;
};

TEST_P(EstimatorContract, IsDeterministic) {
  // GIVEN two fresh estimators WHEN both get the same samples
  // THEN their estimates are bitwise identical after every one (the premise of
  // the "unchanged by a rejected sample" checks below)
  const auto a = make_estimator(GetParam());
  const auto b = make_estimator(GetParam());
  for (std::size_t i = 0; i < track_.size(); ++i) {
    ASSERT_EQ(a->update(track_[i]).status, b->update(track_[i]).status) << "sample " << i;
    ASSERT_TRUE(identical(a->estimate(), b->estimate())) << "sample " << i;
  }
}

TEST_P(EstimatorContract, OutOfOrderIsStale) {
  Measurement bad = track_[kPrefix - 3];
  bad.p_world += Eigen::Vector3d(0.01, 0.0, 0.0);
  expect_rejected_without_trace(bad, UpdateStatus::kStale);
}

TEST_P(EstimatorContract, DuplicateTimeIsStale) {
  Measurement bad = track_[kPrefix - 1];
  bad.p_world += Eigen::Vector3d(0.0, 0.003, -0.002);
  expect_rejected_without_trace(bad, UpdateStatus::kStale);
}

TEST_P(EstimatorContract, NanPositionIsNotFinite) {
  Measurement bad = track_[kPrefix];
  bad.p_world.y() = std::numeric_limits<double>::quiet_NaN();
  expect_rejected_without_trace(bad, UpdateStatus::kNotFinite);
}

TEST_P(EstimatorContract, NanTimeIsNotFinite) {
  Measurement bad = track_[kPrefix];
  bad.t_s = std::numeric_limits<double>::quiet_NaN();
  expect_rejected_without_trace(bad, UpdateStatus::kNotFinite);
}

TEST_P(EstimatorContract, InfiniteCovarianceIsNotFinite) {
  Measurement bad = track_[kPrefix];
  bad.R(2, 2) = std::numeric_limits<double>::infinity();
  expect_rejected_without_trace(bad, UpdateStatus::kNotFinite);
}

TEST_P(EstimatorContract, TenMetreOutlierIsRejected) {
  if (GetParam() == "paper-queue") {
    GTEST_SKIP() << "paper-queue is the paper's baseline: it has no outlier gate";
  }
  Measurement bad = track_[kPrefix];
  bad.p_world += Eigen::Vector3d(6.0, -8.0, 0.0);  // 10 m off
  expect_rejected_without_trace(bad, UpdateStatus::kOutlier);
}

TEST_P(EstimatorContract, AnIllScaledCovarianceIsRefusedOrGivesAPositiveDefiniteEstimate) {
  // fuzz_estimator_stream: R = diag(4.9e-10, 1.8e299, 3.4e-229) m^2 is finite, symmetric and
  // positive definite, but its variances span 528 decades. The smoother accepted it as the
  // second sample of a track (the first 0.07 mm sharp) with a covariance that did not factor.
  const Eigen::Matrix3d ill_scaled =
      Eigen::Vector3d(4.947651196110447e-10, 1.7788717111262829e+299, 3.403735117849711e-229)
          .asDiagonal();
  const auto truth = [](double t) {
    return Eigen::Vector3d(3.0 * t, 1.0 * t, 4.0 * t - 0.5 * 9.81 * t * t);
  };
  Measurement sharp;
  sharp.t_s = 0.005;
  sharp.p_world = truth(0.005) + Eigen::Vector3d(-8e-4, -6e-4, -4e-4);
  const double sigma = 1e-3 * std::exp2(0.25 - 4.0);
  sharp.R = Eigen::Matrix3d::Identity() * sigma * sigma;
  Measurement fuzzed;
  fuzzed.t_s = 0.01;
  fuzzed.p_world = truth(0.01) + Eigen::Vector3d(-0.0216, -0.0256, 6e-4);
  fuzzed.R = ill_scaled;
  Measurement late = track_[kPrefix];
  late.R = ill_scaled;
  const std::vector<Measurement> fuzzed_prefix = {sharp};
  const std::vector<Measurement> good_prefix(track_.begin(), track_.begin() + kPrefix);
  for (const auto& [prefix, bad] :
       {std::pair{fuzzed_prefix, fuzzed}, std::pair{good_prefix, late}}) {
    const std::string where = "after " + std::to_string(prefix.size()) + " samples";
    const auto subject = make_estimator(GetParam());
    const auto twin = make_estimator(GetParam());
    for (const Measurement& m : prefix) {
      ASSERT_EQ(subject->update(m).status, twin->update(m).status) << where;
    }
    const UpdateStatus status = subject->update(bad).status;
    if (!accepted(status)) {
      EXPECT_TRUE(identical(subject->estimate(), twin->estimate())) << where;
      continue;
    }
    const auto estimate = subject->estimate();
    if (!estimate || estimate->covariance.size() == 0) continue;  // none yet, or paper-queue
    const Eigen::MatrixXd& P = estimate->covariance;
    ASSERT_TRUE(P.allFinite()) << where << " (" << to_string(status) << ")";
    EXPECT_EQ(P, P.transpose()) << where;
    EXPECT_EQ(Eigen::LLT<Eigen::MatrixXd>(P).info(), Eigen::Success)
        << where << " (" << to_string(status) << "):\n"
        << P;
  }
}

TEST_P(EstimatorContract, GapResetsAndForgetsTheOldTrack) {
  // GIVEN an estimator that followed one throw
  const auto subject = make_estimator(GetParam());
  for (std::size_t i = 0; i < kPrefix; ++i) subject->update(track_[i]);
  ASSERT_TRUE(subject->estimate().has_value());
  // WHEN a new throw starts more than gap_reset_s after the last sample
  testing::SyntheticTrackOptions options;
  options.duration_s = 0.2;
  options.seed = 12;
  options.p0_world = Eigen::Vector3d(1.0, -2.0, 1.0);
  options.v0_world = Eigen::Vector3d(-3.0, 2.0, 4.0);
  std::vector<Measurement> next = testing::make_synthetic_track(options).measurements;
  const double shift = track_[kPrefix - 1].t_s + EstimatorConfig{}.common.gap_reset_s + 0.05;
  for (Measurement& m : next) m.t_s += shift;
  EXPECT_EQ(subject->update(next.front()).status, UpdateStatus::kReset);
  // THEN it behaves like a fresh estimator given only the new throw.
  const auto fresh = make_estimator(GetParam());
  fresh->update(next.front());
  for (std::size_t i = 1; i < next.size(); ++i) {
    const UpdateStatus a = subject->update(next[i]).status;
    const UpdateStatus b = fresh->update(next[i]).status;
    ASSERT_EQ(a, b) << "sample " << i;
  }
  const auto a = subject->estimate();
  const auto b = fresh->estimate();
  ASSERT_TRUE(a.has_value());
  ASSERT_TRUE(b.has_value());
  EXPECT_EQ(a->t_s, b->t_s);
  EXPECT_VEC_NEAR(a->p_world, b->p_world, 1e-9);
  EXPECT_VEC_NEAR(a->v_world, b->v_world, 1e-9);
}

INSTANTIATE_TEST_SUITE_P(AllRegistered, EstimatorContract, ::testing::ValuesIn(estimator_names()),
                         readable_test_name);

}  // namespace
}  // namespace intercept::estimation
