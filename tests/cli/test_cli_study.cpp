// The command-line contract of `study` (issue 7): bad input exits 2 with one `error:` line,
// the CSV schema, and the same files for the same seed (all but the latency column).

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "intercept/testing/run_command.hpp"

namespace intercept {
namespace {

using testing::CommandResult;
using testing::run_command;

CommandResult intercept_cli(const std::vector<std::string>& args) {
  return run_command(INTERCEPT_CLI, args);
}

void expect_usage_error(const std::vector<std::string>& args, const std::string& mentions) {
  testing::expect_usage_error(INTERCEPT_CLI, args, mentions);
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> fields;
  std::stringstream stream(line);
  std::string field;
  while (std::getline(stream, field, ',')) fields.push_back(field);
  return fields;
}

// A CSV file as its header and rows of fields.
struct Table {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::size_t column(const std::string& name) const {
    const auto it = std::find(header.begin(), header.end(), name);
    return static_cast<std::size_t>(it - header.begin());
  }
};

Table read_table(const std::string& path) {
  Table table;
  std::ifstream file(path);
  std::string line;
  if (!std::getline(file, line)) return table;
  table.header = split(line);
  while (std::getline(file, line)) table.rows.push_back(split(line));
  return table;
}

const std::vector<std::string> kUpdateColumns = {
    "estimator",        "trial",  "update",       "t_s",
    "time_to_go_s",     "status", "has_estimate", "position_error_m",
    "velocity_error_m", "nees",   "nis",          "intercept_error_m",
    "latency_us"};
const std::vector<std::string> kPredictionColumns = {"estimator",    "trial",     "update", "t_s",
                                                     "time_to_go_s", "horizon_s", "error_m"};

TEST(CliStudy, BadInputExitsTwoNamingTheFlag) {
  expect_usage_error({"study", "--trials", "0"}, "--trials");
  expect_usage_error({"study", "--trials", "-3"}, "--trials");
  expect_usage_error({"study", "--horizons", "0.1,-0.2"}, "--horizons");
  expect_usage_error({"study", "--horizons", "0.1,,0.2"}, "--horizons");
  expect_usage_error({"study", "--horizons", "9"}, "--horizons");
  expect_usage_error({"study", "--estimators", "ekf-drag,"}, "--estimators");
  expect_usage_error({"study", "--seed", "x"}, "--seed");
}

TEST(CliStudy, UnknownEstimatorListsTheValidOnes) {
  const CommandResult result = intercept_cli({"study", "--estimators", "ekf-drag-k,magic"});
  EXPECT_EQ(result.exit_code, 2);
  EXPECT_EQ(result.err.rfind("error: --estimators:", 0), 0u) << result.err;
  for (const char* name : {"magic", "paper-queue", "ekf-drag-k", "smoother", "oracle"}) {
    EXPECT_NE(result.err.find(name), std::string::npos) << name << " in " << result.err;
  }
}

TEST(CliStudy, HelpDocumentsTheColumns) {
  const CommandResult result = intercept_cli({"study", "--help"});
  ASSERT_EQ(result.exit_code, 0) << result.err;
  for (const char* text : {"updates.csv", "predictions.csv", "trials.csv", "time_to_go_s", "nees",
                           "latency_us", "--horizons", "--trials"}) {
    EXPECT_NE(result.out.find(text), std::string::npos) << text;
  }
}

TEST(CliStudy, WritesTidyCsvsThatRepeatForTheSameSeed) {
  const std::vector<std::string> base = {"study",
                                         "--estimators",
                                         "ekf-drag-k,paper-queue",
                                         "--trials",
                                         "3",
                                         "--seed",
                                         "5",
                                         "--horizons",
                                         "0.1,0.3",
                                         "--json"};
  auto run_into = [&](const std::string& dir, const std::string& seed) {
    std::vector<std::string> args = base;
    args[6] = seed;
    args.push_back("--out");
    args.push_back(dir);
    return intercept_cli(args);
  };
  const std::string a = testing::make_temp_dir("intercept-study-a");
  const std::string b = testing::make_temp_dir("intercept-study-b");
  const std::string c = testing::make_temp_dir("intercept-study-c");
  const CommandResult first = run_into(a, "5");
  ASSERT_EQ(first.exit_code, 0) << first.err;
  const CommandResult second = run_into(b, "5");
  ASSERT_EQ(second.exit_code, 0) << second.err;
  const CommandResult other = run_into(c, "6");
  ASSERT_EQ(other.exit_code, 0) << other.err;

  // GIVEN the JSON summary
  const auto doc = nlohmann::json::parse(first.out);
  EXPECT_EQ(doc["trials"], 3);
  EXPECT_EQ(doc["seed"], 5);
  EXPECT_EQ(doc["nees_dof"], 6);
  ASSERT_EQ(doc["estimators"].size(), 2u);
  std::map<std::string, nlohmann::json> rows;
  std::size_t updates = 0, predictions = 0;
  for (const auto& row : doc["estimators"]) {
    for (const char* key :
         {"estimator", "updates", "estimates", "mean_nees", "median_nees", "median_latency_us",
          "mean_latency_us", "median_intercept_error_m", "horizons"}) {
      EXPECT_TRUE(row.contains(key)) << key;
    }
    ASSERT_EQ(row["horizons"].size(), 2u);
    rows[row["estimator"].get<std::string>()] = row;
    updates += row["updates"].get<std::size_t>();
    for (const auto& h : row["horizons"]) predictions += h["predictions"].get<std::size_t>();
  }
  ASSERT_EQ(rows.count("ekf-drag-k"), 1u);
  ASSERT_EQ(rows.count("paper-queue"), 1u);
  // THEN the filter has a finite NEES, paper-queue (no covariance) none, and the filter predicts
  // 0.3 s ahead better than the paper's baseline (the point of the comparison)
  EXPECT_TRUE(rows["ekf-drag-k"]["mean_nees"].is_number());
  EXPECT_TRUE(rows["paper-queue"]["mean_nees"].is_null());
  const double filter_err = rows["ekf-drag-k"]["horizons"][1]["median_error_m"].get<double>();
  const double paper_err = rows["paper-queue"]["horizons"][1]["median_error_m"].get<double>();
  EXPECT_GT(filter_err, 0.0);
  EXPECT_LT(filter_err, paper_err);

  // AND the CSVs: the documented columns, one row per update / per prediction
  const Table up = read_table(a + "/updates.csv");
  const Table pred = read_table(a + "/predictions.csv");
  const Table trials = read_table(a + "/trials.csv");
  EXPECT_EQ(up.header, kUpdateColumns);
  EXPECT_EQ(pred.header, kPredictionColumns);
  EXPECT_EQ(up.rows.size(), updates);
  EXPECT_EQ(pred.rows.size(), predictions);
  EXPECT_EQ(trials.rows.size(), 3u);
  std::set<std::string> horizons, estimators;
  for (const auto& row : pred.rows) {
    ASSERT_EQ(row.size(), kPredictionColumns.size());
    horizons.insert(row[pred.column("horizon_s")]);
    estimators.insert(row[pred.column("estimator")]);
    const double error = std::stod(row[pred.column("error_m")]);
    EXPECT_TRUE(std::isfinite(error) && error >= 0.0) << row[pred.column("error_m")];
  }
  EXPECT_EQ(horizons, (std::set<std::string>{"0.1", "0.3"}));
  EXPECT_EQ(estimators, (std::set<std::string>{"ekf-drag-k", "paper-queue"}));
  int finite_nees = 0;
  for (const auto& row : up.rows) {
    ASSERT_EQ(row.size(), kUpdateColumns.size());
    const double t = std::stod(row[up.column("t_s")]);
    EXPECT_GE(t, 0.0);
    const double nees = std::stod(row[up.column("nees")]);
    if (row[up.column("estimator")] == "paper-queue") {
      EXPECT_TRUE(std::isnan(nees));
    } else if (std::isfinite(nees)) {
      finite_nees += 1;
      EXPECT_GE(nees, 0.0);
    }
    EXPECT_GE(std::stod(row[up.column("latency_us")]), 0.0);
  }
  EXPECT_GT(finite_nees, 10);

  // AND the same seed gives the same files, but for the wall-clock latency column
  const auto without_latency = [](Table table) {
    const std::size_t latency = table.column("latency_us");
    for (auto& row : table.rows) row.erase(row.begin() + static_cast<std::ptrdiff_t>(latency));
    return table.rows;
  };
  EXPECT_EQ(without_latency(up), without_latency(read_table(b + "/updates.csv")));
  EXPECT_EQ(pred.rows, read_table(b + "/predictions.csv").rows);
  EXPECT_EQ(trials.rows, read_table(b + "/trials.csv").rows);
  // AND another seed gives other throws
  EXPECT_NE(trials.rows, read_table(c + "/trials.csv").rows);
  EXPECT_NE(pred.rows, read_table(c + "/predictions.csv").rows);
}

TEST(CliStudy, RefusesAnOutputDirectoryItCannotWrite) {
  const std::string dir = testing::make_temp_dir("intercept-study-file");
  const std::string file = dir + "/not-a-dir";
  std::ofstream(file) << "x";
  expect_usage_error({"study", "--trials", "1", "--out", file}, "--out");
}

TEST(CliStudy, CeresDragsCovarianceAdmitsTheUnmodelledSpin) {
  // GIVEN the study's 60 throws of seed 2026 (spin up to 30 rad/s per axis in the
  // truth; ceres-drag's model has none)
  const CommandResult result = intercept_cli(
      {"study", "--estimators", "ceres-drag", "--trials", "60", "--seed", "2026", "--json"});
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const auto doc = nlohmann::json::parse(result.out);
  ASSERT_EQ(doc["estimators"].size(), 1u);
  const auto& row = doc["estimators"][0];
  ASSERT_TRUE(row["median_nees"].is_number()) << row.dump();
  const double median = row["median_nees"].get<double>();
  std::cout << "[ measured ] ceres-drag study (60 throws, seed 2026): median NEES " << median
            << ", mean " << row["mean_nees"] << " (6 dof)\n";
  // THEN its [p, v] NEES is within 5x of the 6 expected (issue 16: <= 30), and not
  // an overcautious covariance either (median of chi-square with 6 dof: 5.35)
  EXPECT_LE(median, 30.0);
  EXPECT_GE(median, 1.0);
}

}  // namespace
}  // namespace intercept
