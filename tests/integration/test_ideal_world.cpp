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
    {"A", "ekf-drag-magnus", "cat-mouse", 1.0, 2.3465, 0.10678312943955087},
    {"B", "ekf-drag-magnus", "cat-mouse", 0.0, kNaN, 2.2670969786034556},
    {"C", "ekf-drag-magnus", "cat-mouse-yaw", 1.0, 3.6745, 0.22010729243372854},
    {"D", "ekf-drag-magnus", "shortest", 1.0, 0.9855, 0.026036003932618887},
    {"E", "ekf-drag-magnus", "fastest", 1.0, 0.989, 0.02324540237236665},
    {"plane", "ekf-drag-magnus", "fastest", 1.0, 0.9724999999999999, 0.03283172721147932},
};
const PinnedRow kRenderedTable[] = {
    {"A", "ekf-drag-magnus", "cat-mouse", 1.0, 2.3465, 0.10465261306583445},
    {"B", "ekf-drag-magnus", "cat-mouse", 0.0, kNaN, 2.263882343790982},
    {"C", "ekf-drag-magnus", "cat-mouse-yaw", 1.0, 3.6734999999999998, 0.21835014029872235},
    {"D", "ekf-drag-magnus", "shortest", 1.0, 0.976, 0.027372206289195865},
    {"E", "ekf-drag-magnus", "fastest", 1.0, 0.9955, 0.030838804800340534},
    {"plane", "ekf-drag-magnus", "fastest", 1.0, 0.9724999999999999, 0.03127972871970818},
};
const PinnedRow kThrowCampaign2026[] = {
    {"throw", "paper-queue", "fastest", 0.0, kNaN, 0.17871853338103402},
    {"throw", "ekf-ballistic", "fastest", 0.33, 0.9704999999999999, 0.11539069195129946},
    {"throw", "ekf-drag", "fastest", 0.575, 0.9550000000000001, 0.10184482414869617},
    {"throw", "ekf-drag-k", "fastest", 0.835, 0.9590000000000001, 0.03939478011815935},
    {"throw", "ekf-drag-magnus", "fastest", 0.965, 0.9540000000000001, 0.015080131479267697},
    {"throw", "ukf-drag", "fastest", 0.55, 0.9395, 0.10562141285173283},
    {"throw", "ceres-drag", "fastest", 0.605, 0.967, 0.24441343810524377},
    {"throw", "ceres-drag-magnus", "fastest", 0.855, 0.968, 0.002239058539284821},
    {"throw", "smoother", "fastest", 0.81, 0.9410000000000001, 0.03397804350173208},
    {"throw", "smoother-magnus", "fastest", 0.955, 0.9460000000000001, 0.017431727284740465},
    {"throw", "oracle", "fastest", 0.995, 0.928, 5.6049779948642855e-08},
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
