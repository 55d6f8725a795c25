// paper-queue: the seed paper's Step 1 (Eq. 1), through the public API.

#include <gtest/gtest.h>

#include <Eigen/Core>

#include <cmath>
#include <random>
#include <vector>

#include "intercept/estimation/estimator_registry.hpp"
#include "intercept/testing/matchers.hpp"

namespace intercept::estimation {
namespace {

Measurement at(double t, const Eigen::Vector3d& p) {
  Measurement m;
  m.t_s = t;
  m.p_world = p;
  return m;
}

// Paper Eq. 1 written literally: (n sum(t i) - sum(i) sum(t)) / (n sum(t^2) - (sum t)^2).
Eigen::Vector3d paper_equation_1(const std::vector<Measurement>& samples) {
  const double n = static_cast<double>(samples.size());
  double sum_t = 0.0, sum_tt = 0.0;
  Eigen::Vector3d sum_i = Eigen::Vector3d::Zero(), sum_ti = Eigen::Vector3d::Zero();
  for (const Measurement& m : samples) {
    sum_t += m.t_s;
    sum_tt += m.t_s * m.t_s;
    sum_i += m.p_world;
    sum_ti += m.t_s * m.p_world;
  }
  return (n * sum_ti - sum_i * sum_t) / (n * sum_tt - sum_t * sum_t);
}

TEST(PaperQueue, SlopeEqualsHandComputedEquation1) {
  // GIVEN five detections at t = 1.00 .. 1.04 s with
  //   x = 0, 0.1, 0.25, 0.3, 0.45 (by hand: (5*1.133 - 1.10*5.10) / (5*5.203 - 5.10^2)
  //       = 0.055 / 0.005 = 11.0 m/s),
  //   y = 2 - 3 t (a line: -3 m/s), z = t^2 (symmetric times: slope 2 * 1.02 = 2.04 m/s).
  const std::vector<double> t = {1.00, 1.01, 1.02, 1.03, 1.04};
  const std::vector<double> x = {0.0, 0.1, 0.25, 0.3, 0.45};
  auto estimator = make_estimator("paper-queue");
  for (std::size_t i = 0; i < t.size(); ++i) {
    estimator->update(at(t[i], Eigen::Vector3d(x[i], 2.0 - 3.0 * t[i], t[i] * t[i])));
  }
  // WHEN the estimate is read THEN its velocity is the hand-computed slope.
  const auto estimate = estimator->estimate();
  ASSERT_TRUE(estimate.has_value());
  EXPECT_NEAR(estimate->v_world.x(), 11.0, 1e-9);
  EXPECT_NEAR(estimate->v_world.y(), -3.0, 1e-9);
  EXPECT_NEAR(estimate->v_world.z(), 2.04, 1e-9);
}

TEST(PaperQueue, QueueKeepsOnlyTheLatestFive) {
  // GIVEN eight noisy detections, the first three far off the others' line.
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.01);
  std::vector<Measurement> samples;
  for (int i = 0; i < 8; ++i) {
    const double t = 0.3 + i / 30.0;
    Eigen::Vector3d p(1.0 + 2.0 * t + noise(rng), -0.5 * t + noise(rng),
                      1.5 + 3.0 * t + noise(rng));
    if (i < 3) p += Eigen::Vector3d(0.5, -0.3, 0.8) * (3 - i);
    samples.push_back(at(t, p));
  }
  auto estimator = make_estimator("paper-queue");
  for (const Measurement& m : samples) {
    EXPECT_TRUE(accepted(estimator->update(m).status));
  }
  // THEN the velocity is Eq. 1 over the last five, not over all eight.
  const auto estimate = estimator->estimate();
  ASSERT_TRUE(estimate.has_value());
  const std::vector<Measurement> last_five(samples.end() - 5, samples.end());
  EXPECT_VEC_NEAR(estimate->v_world, paper_equation_1(last_five), 1e-9);
  EXPECT_GT((paper_equation_1(samples) - paper_equation_1(last_five)).norm(), 1.0);
  // AND the position is the latest raw detection, exactly; no covariance, no drag.
  EXPECT_EQ(estimate->p_world, samples.back().p_world);
  EXPECT_EQ(estimate->t_s, samples.back().t_s);
  EXPECT_EQ(estimate->covariance.size(), 0);
  EXPECT_FALSE(estimate->drag_k.has_value());
}

TEST(PaperQueue, ConfiguredQueueSizeIsUsed) {
  EstimatorConfig config;
  config.paper_queue.queue_size = 3;
  auto estimator = make_estimator("paper-queue", config);
  std::vector<Measurement> samples;
  for (int i = 0; i < 6; ++i) {
    const double t = 0.01 * i;
    samples.push_back(at(t, Eigen::Vector3d(t * t * 40.0, std::sin(20.0 * t), 0.1 * i * i * i)));
    estimator->update(samples.back());
  }
  const std::vector<Measurement> last_three(samples.end() - 3, samples.end());
  EXPECT_VEC_NEAR(estimator->estimate()->v_world, paper_equation_1(last_three), 1e-9);
}

TEST(PaperQueue, InitialisesFromTwoSamples) {
  // GIVEN a fresh queue WHEN the first detection arrives THEN no estimate yet.
  auto estimator = make_estimator("paper-queue");
  EXPECT_EQ(estimator->update(at(2.0, {1.0, 2.0, 3.0})).status, UpdateStatus::kInitializing);
  EXPECT_FALSE(estimator->estimate().has_value());
  // WHEN the second arrives THEN the slope of two points is their difference quotient.
  EXPECT_EQ(estimator->update(at(2.02, {1.1, 1.9, 3.04})).status, UpdateStatus::kAccepted);
  const auto estimate = estimator->estimate();
  ASSERT_TRUE(estimate.has_value());
  EXPECT_VEC_NEAR(estimate->v_world, Eigen::Vector3d(5.0, -5.0, 2.0), 1e-9);
}

TEST(PaperQueue, GapRestartsTheQueue) {
  // GIVEN a full queue on one line
  auto estimator = make_estimator("paper-queue");
  for (int i = 0; i < 5; ++i) estimator->update(at(0.01 * i, Eigen::Vector3d(i, 0, 0)));
  // WHEN a detection comes after more than gap_reset_s (0.25 s)
  EXPECT_EQ(estimator->update(at(0.5, {0.0, 0.0, 1.0})).status, UpdateStatus::kReset);
  // THEN the old samples are gone: one sample, no estimate; the next pair alone sets v.
  EXPECT_FALSE(estimator->estimate().has_value());
  EXPECT_EQ(estimator->update(at(0.51, {0.0, 0.02, 1.0})).status, UpdateStatus::kAccepted);
  EXPECT_VEC_NEAR(estimator->estimate()->v_world, Eigen::Vector3d(0.0, 2.0, 0.0), 1e-9);
}

TEST(PaperQueue, ResetForgetsEverything) {
  auto estimator = make_estimator("paper-queue");
  estimator->update(at(1.0, {0, 0, 0}));
  estimator->update(at(1.1, {1, 0, 0}));
  estimator->reset();
  EXPECT_FALSE(estimator->estimate().has_value());
  // An earlier time is fine after reset (a new throw), and starts initialising.
  EXPECT_EQ(estimator->update(at(0.5, {0, 0, 0})).status, UpdateStatus::kInitializing);
}

// Found by fuzz_estimator_stream: a finite but absurd detection made the
// regression overflow and the accepted estimate carry an infinite velocity.
TEST(PaperQueue, AFiniteDetectionThatOverflowsTheRegressionIsRefusedAndKeepsTheQueue) {
  // GIVEN a full queue on the line x = 2 t
  auto estimator = make_estimator("paper-queue");
  for (int i = 0; i < 5; ++i) estimator->update(at(0.01 * i, Eigen::Vector3d(0.02 * i, 0, 0)));
  const auto before = estimator->estimate();
  ASSERT_TRUE(before.has_value());
  // WHEN a detection 1.5e308 m away arrives (finite; the slope, ~1e309 m/s, is not)
  const UpdateStatus status = estimator->update(at(0.05, {0.1, 1.5e308, 0.0})).status;
  // THEN it is a numerical failure, the estimate is the previous one bit for bit,
  EXPECT_EQ(status, UpdateStatus::kNumericalFailure);
  const auto after = estimator->estimate();
  ASSERT_TRUE(after.has_value());
  EXPECT_EQ(after->t_s, before->t_s);
  EXPECT_EQ(after->p_world, before->p_world);
  EXPECT_EQ(after->v_world, before->v_world);
  // AND the queue goes on as if the detection had not come (0.05 s is not stale now)
  EXPECT_EQ(estimator->update(at(0.05, {0.1, 0.0, 0.0})).status, UpdateStatus::kAccepted);
  EXPECT_VEC_NEAR(estimator->estimate()->v_world, Eigen::Vector3d(2.0, 0.0, 0.0), 1e-9);
}

}  // namespace
}  // namespace intercept::estimation
