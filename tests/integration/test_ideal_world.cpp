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
    {"D", "ekf-drag-magnus", "shortest", 1, 1.0514999999999999, 0.0052291496266750441},
    {"E", "ekf-drag-magnus", "fastest", 1, 1.0005000000000002, 0.01689343279666921},
    {"plane", "ekf-drag-magnus", "fastest", 1, 0.97049999999999992, 0.012783460442063658},
};
const PinnedRow kRenderedTable[] = {
    {"A", "ekf-drag-magnus", "cat-mouse", 1, 2.3464999999999998, 0.15032996804316712},
    {"B", "ekf-drag-magnus", "cat-mouse", 0, kNaN, 5.5345887809580363},
    {"C", "ekf-drag-magnus", "cat-mouse-yaw", 1, 3.6734999999999998, 0.36682270381587567},
    {"D", "ekf-drag-magnus", "shortest", 1, 1.0354999999999999, 0.012854007068739536},
    {"E", "ekf-drag-magnus", "fastest", 1, 0.99350000000000005, 0.036230349659606399},
    {"plane", "ekf-drag-magnus", "fastest", 1, 0.96950000000000003, 0.023711631574147303},
};
const PinnedRow kThrowCampaign2026[] = {
    {"throw", "paper-queue", "fastest", 0, kNaN, 0.13273059670714613},
    {"throw", "ekf-ballistic", "fastest", 0.53000000000000003, 0.9355, 0.14023299442922854},
    {"throw", "ekf-drag", "fastest", 0.755, 0.93300000000000005, 0.093703796045742388},
    {"throw", "ekf-drag-k", "fastest", 0.91500000000000004, 0.94200000000000006,
     0.038181967260862724},
    {"throw", "ekf-drag-magnus", "fastest", 0.98999999999999999, 0.94950000000000001,
     0.0069056458279403519},
    {"throw", "ukf-drag", "fastest", 0.77500000000000002, 0.93700000000000006,
     0.080244101044935998},
    {"throw", "ceres-drag", "fastest", 0.84999999999999998, 0.95000000000000007,
     0.14301956139142896},
    {"throw", "ceres-drag-magnus", "fastest", 0.93000000000000005, 0.95150000000000001,
     0.001987702222157372},
    {"throw", "smoother", "fastest", 0.84999999999999998, 0.93650000000000011, 0.04196344151967786},
    {"throw", "smoother-magnus", "fastest", 0.98499999999999999, 0.93800000000000006,
     0.0066749898988954668},
    {"throw", "oracle", "fastest", 0.995, 0.93700000000000006, 3.6526401197882604e-08},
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
