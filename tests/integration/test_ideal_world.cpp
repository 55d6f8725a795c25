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
    {"D", "ekf-drag-magnus", "shortest", 1, 0.97950000000000004, 0.018392897381018944},
    {"E", "ekf-drag-magnus", "fastest", 1, 0.98699999999999999, 0.018989845595414299},
    {"plane", "ekf-drag-magnus", "fastest", 1, 0.97399999999999998, 0.017824791424478022},
};
const PinnedRow kRenderedTable[] = {
    {"A", "ekf-drag-magnus", "cat-mouse", 1, 2.3464999999999998, 0.15032996804316712},
    {"B", "ekf-drag-magnus", "cat-mouse", 0, kNaN, 5.5345887809580363},
    {"C", "ekf-drag-magnus", "cat-mouse-yaw", 1, 3.6734999999999998, 0.36682270381587567},
    {"D", "ekf-drag-magnus", "shortest", 1, 0.96999999999999997, 0.019189998488426188},
    {"E", "ekf-drag-magnus", "fastest", 1, 0.98950000000000005, 0.025982919213082871},
    {"plane", "ekf-drag-magnus", "fastest", 0.94999999999999996, 0.96999999999999997,
     0.021282649808274306},
};
const PinnedRow kThrowCampaign2026[] = {
    {"throw", "paper-queue", "fastest", 0, kNaN, 0.17622032068657506},
    {"throw", "ekf-ballistic", "fastest", 0.32500000000000001, 0.93500000000000005,
     0.11146935893786511},
    {"throw", "ekf-drag", "fastest", 0.53500000000000003, 0.94100000000000006, 0.10860389425103933},
    {"throw", "ekf-drag-k", "fastest", 0.84499999999999997, 0.95200000000000007,
     0.034811126106504005},
    {"throw", "ekf-drag-magnus", "fastest", 0.97999999999999998, 0.94900000000000007,
     0.00616726521034861},
    {"throw", "ukf-drag", "fastest", 0.53500000000000003, 0.93000000000000005, 0.10515283692408216},
    {"throw", "ceres-drag", "fastest", 0.79500000000000004, 0.95700000000000007,
     0.14648612080091902},
    {"throw", "ceres-drag-magnus", "fastest", 0.93000000000000005, 0.95600000000000007,
     0.0017455480066642685},
    {"throw", "smoother", "fastest", 0.875, 0.94700000000000006, 0.029607339023159183},
    {"throw", "smoother-magnus", "fastest", 0.97499999999999998, 0.95200000000000007,
     0.0057118910500519593},
    {"throw", "oracle", "fastest", 0.995, 0.92600000000000005, 5.4528219068250709e-08},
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
