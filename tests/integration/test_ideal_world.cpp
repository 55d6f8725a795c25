// The ideal world pinned: `--world ideal` must keep reproducing, trial for trial, the scenario
// table and the seed-2026 throw campaign of the releases before the real world existed (their
// success rates, median times to intercept and median final prediction errors, exactly).
// Later changes to estimators or planners may move these numbers: then re-pin them here, with
// the reason in the commit.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "intercept/sim/campaign.hpp"
#include "intercept/sim/oracle_estimator.hpp"

namespace intercept::sim {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct PinnedRow {
  const char* scenario;
  const char* estimator;
  const char* planner;
  double success_rate;
  double median_time_to_intercept_s;
  double median_final_prediction_error_m;
};

const PinnedRow kMeasurementTable[] = {
    {"A", "ekf-drag-magnus", "cat-mouse", 1, 2.3464999999999998, 0.15060263016701014},
    {"B", "ekf-drag-magnus", "cat-mouse", 0, kNaN, 5.5017835097062644},
    {"C", "ekf-drag-magnus", "cat-mouse-yaw", 1, 3.6745000000000001, 0.37483006162101495},
    {"D", "ekf-drag-magnus", "shortest", 1, 1.0674999999999999, 0.0039709734592763904},
    {"E", "ekf-drag-magnus", "fastest", 0.94999999999999996, 0.996, 0.018061937762360446},
    {"plane", "ekf-drag-magnus", "fastest", 1, 0.97049999999999992, 0.012783460442063658},
};
const PinnedRow kRenderedTable[] = {
    {"A", "ekf-drag-magnus", "cat-mouse", 1, 2.3464999999999998, 0.15032996804316712},
    {"B", "ekf-drag-magnus", "cat-mouse", 0, kNaN, 5.5345887809580363},
    {"C", "ekf-drag-magnus", "cat-mouse-yaw", 1, 3.6734999999999998, 0.36682270381587567},
    {"D", "ekf-drag-magnus", "shortest", 1, 1.0249999999999999, 0.0069653555195210506},
    {"E", "ekf-drag-magnus", "fastest", 1, 0.998, 0.026749767166799606},
    {"plane", "ekf-drag-magnus", "fastest", 1, 0.96950000000000003, 0.023711631574147303},
};
const PinnedRow kThrowCampaign2026[] = {
    {"throw", "paper-queue", "fastest", 0, kNaN, 0.13648430002216602},
    {"throw", "ekf-ballistic", "fastest", 0.51500000000000001, 0.93300000000000005,
     0.13630059667983466},
    {"throw", "ekf-drag", "fastest", 0.75, 0.93400000000000005, 0.091140484506689642},
    {"throw", "ekf-drag-k", "fastest", 0.89000000000000001, 0.94000000000000006,
     0.040923350271033998},
    {"throw", "ekf-drag-magnus", "fastest", 0.98999999999999999, 0.94750000000000001,
     0.0092001742804552998},
    {"throw", "ukf-drag", "fastest", 0.73499999999999999, 0.92700000000000005,
     0.088571798784707848},
    {"throw", "ceres-drag", "fastest", 0.86499999999999999, 0.95200000000000007,
     0.16328835763842939},
    {"throw", "ceres-drag-magnus", "fastest", 0.93500000000000005, 0.95400000000000007,
     0.0016083109372222609},
    {"throw", "smoother", "fastest", 0.84999999999999998, 0.9375, 0.044416542767363204},
    {"throw", "smoother-magnus", "fastest", 0.97499999999999998, 0.93700000000000006,
     0.0066908487240856847},
    {"throw", "oracle", "fastest", 0.98499999999999999, 0.93300000000000005,
     4.3281651022279244e-08},
};

void expect_exactly(double pinned, double actual, const char* what) {
  if (std::isnan(pinned)) {
    EXPECT_TRUE(std::isnan(actual)) << what << ": " << actual;
  } else {
    EXPECT_EQ(pinned, actual) << what;
  }
}

template <std::size_t N>
std::vector<CampaignRow> expect_pinned(const CampaignSpec& spec, const PinnedRow (&pinned)[N]) {
  const std::vector<CampaignRow> rows = summarize(spec, run_trials(spec, campaign_trials(spec), 0));
  EXPECT_EQ(rows.size(), N);
  if (rows.size() != N) return rows;
  for (std::size_t i = 0; i < N; ++i) {
    SCOPED_TRACE(std::string(pinned[i].scenario) + " " + pinned[i].estimator);
    EXPECT_EQ(rows[i].scenario, pinned[i].scenario);
    EXPECT_EQ(rows[i].estimator, pinned[i].estimator);
    EXPECT_EQ(rows[i].planner, pinned[i].planner);
    EXPECT_EQ(rows[i].faults, 0);
    expect_exactly(pinned[i].success_rate, rows[i].success_rate, "success_rate");
    expect_exactly(pinned[i].median_time_to_intercept_s, rows[i].median_time_to_intercept_s,
                   "median_time_to_intercept_s");
    expect_exactly(pinned[i].median_final_prediction_error_m,
                   rows[i].median_final_prediction_error_m, "median_final_prediction_error_m");
  }
  return rows;
}

CampaignSpec ideal_spec(std::vector<std::string> scenarios, std::vector<std::string> estimators,
                        int trials, std::uint64_t seed, CameraMode mode) {
  CampaignSpec spec;
  spec.world = WorldKind::kIdeal;
  spec.baseline = false;
  spec.scenarios = std::move(scenarios);
  spec.estimators = std::move(estimators);
  spec.trials = trials;
  spec.seed = seed;
  spec.mode = mode;
  return spec;
}

const std::vector<std::string> kPaperScenarios = {"A", "B", "C", "D", "E", "plane"};

TEST(IdealWorld, ReproducesTheScenarioTableInMeasurementMode) {
  expect_pinned(ideal_spec(kPaperScenarios, {"ekf-drag-magnus"}, 20, 1, CameraMode::kMeasurement),
                kMeasurementTable);
}

TEST(IdealWorld, ReproducesTheScenarioTableInRenderedMode) {
  expect_pinned(ideal_spec(kPaperScenarios, {"ekf-drag-magnus"}, 20, 1, CameraMode::kRendered),
                kRenderedTable);
}

TEST(IdealWorld, ReproducesTheSeed2026ThrowCampaign) {
  const std::vector<CampaignRow> rows = expect_pinned(
      ideal_spec({"throw"}, episode_estimator_names(), 200, 2026, CameraMode::kMeasurement),
      kThrowCampaign2026);
  // Issue 6's must-hold on these throws: the best real estimator reaches 95% of the oracle.
  double oracle = 0.0, best = 0.0;
  for (const CampaignRow& row : rows) {
    double& slot = row.estimator == "oracle" ? oracle : best;
    slot = std::max(slot, row.success_rate);
  }
  EXPECT_GT(oracle, 0.5);
  EXPECT_GE(best, 0.95 * oracle);
}

}  // namespace
}  // namespace intercept::sim
