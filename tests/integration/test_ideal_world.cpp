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
    {"D", "ekf-drag-magnus", "shortest", 1, 0.97999999999999998, 0.012966728135672147},
    {"E", "ekf-drag-magnus", "fastest", 1, 0.98599999999999999, 0.023333195617025494},
    {"plane", "ekf-drag-magnus", "fastest", 1, 0.97449999999999992, 0.017274247833849204},
};
const PinnedRow kRenderedTable[] = {
    {"A", "ekf-drag-magnus", "cat-mouse", 1, 2.3464999999999998, 0.15032996804316712},
    {"B", "ekf-drag-magnus", "cat-mouse", 0, kNaN, 5.5345887809580363},
    {"C", "ekf-drag-magnus", "cat-mouse-yaw", 1, 3.6734999999999998, 0.36682270381587567},
    {"D", "ekf-drag-magnus", "shortest", 1, 0.97350000000000003, 0.021846411354192484},
    {"E", "ekf-drag-magnus", "fastest", 1, 0.98849999999999993, 0.022850275452569128},
    {"plane", "ekf-drag-magnus", "fastest", 0.94999999999999996, 0.98099999999999998,
     0.022671907040879565},
};
const PinnedRow kThrowCampaign2026[] = {
    {"throw", "paper-queue", "fastest", 0, kNaN, 0.17871853338103402},
    {"throw", "ekf-ballistic", "fastest", 0.31, 0.93000000000000005, 0.12341685957415419},
    {"throw", "ekf-drag", "fastest", 0.53500000000000003, 0.94600000000000006, 0.1058550792356452},
    {"throw", "ekf-drag-k", "fastest", 0.86499999999999999, 0.95800000000000007,
     0.028710797222528769},
    {"throw", "ekf-drag-magnus", "fastest", 0.98499999999999999, 0.95900000000000007,
     0.0064728753773391377},
    {"throw", "ukf-drag", "fastest", 0.51500000000000001, 0.94400000000000006, 0.11203462406507846},
    {"throw", "ceres-drag", "fastest", 0.77000000000000002, 0.95700000000000007,
     0.14499524003103459},
    {"throw", "ceres-drag-magnus", "fastest", 0.92000000000000004, 0.95900000000000007,
     0.0017909985731674176},
    {"throw", "smoother", "fastest", 0.84499999999999997, 0.94900000000000007,
     0.030163561318314238},
    {"throw", "smoother-magnus", "fastest", 0.96999999999999997, 0.94550000000000001,
     0.0066387616518835037},
    {"throw", "oracle", "fastest", 0.995, 0.92800000000000005, 5.6049779948642855e-08},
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
