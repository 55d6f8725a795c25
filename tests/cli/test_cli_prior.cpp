// Issue 16, item 4 on the command line: --prior PRIOR.json on evaluate (both
// protocols), scenario, compare (and its shards' merge) and study; a bad file
// exits 2 naming it; estimators without k or spin get one note each.

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "intercept/estimation/flight_prior.hpp"
#include "intercept/testing/run_command.hpp"
#include "intercept/testing/synthetic_track.hpp"

namespace intercept {
namespace {

namespace fs = std::filesystem;
using testing::CommandResult;

CommandResult intercept_cli(const std::vector<std::string>& args) {
  return testing::run_command(INTERCEPT_CLI, args);
}

// How often `text` occurs in `haystack`.
int count_of(const std::string& haystack, const std::string& text) {
  int n = 0;
  for (std::size_t at = haystack.find(text); at != std::string::npos;
       at = haystack.find(text, at + 1)) {
    ++n;
  }
  return n;
}

const std::string kPaperQueueNote = "note: paper-queue ignores --prior (no k or spin in its model)";

class CliPrior : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::make_temp_dir("intercept-cli-prior");
    // Two synthetic sidespin flights (k 0.15, 80 rad/s about z, 200 Hz, 2 mm, 0.6 s)
    // and the prior `fit --prior-out` learns from them.
    tracks_ = {flight("a.csv", {4.0, 1.0, 3.0}, 1), flight("b.csv", {3.0, -1.0, 3.5}, 2)};
    prior_ = path("prior.json");
    const CommandResult fit = intercept_cli(
        {"fit", tracks_[0], tracks_[1], "--model", "drag-magnus", "--prior-out", prior_});
    ASSERT_EQ(fit.exit_code, 0) << fit.err;
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string path(const std::string& name) const { return (fs::path(dir_) / name).string(); }
  std::string flight(const std::string& name, const Eigen::Vector3d& v0, std::uint32_t seed) const {
    testing::SyntheticTrackOptions options;
    options.spin_world = Eigen::Vector3d(0.0, 0.0, 80.0);
    options.v0_world = v0;
    options.duration_s = 0.6;
    options.seed = seed;
    const std::string file = path(name);
    testing::write_measurements(file, testing::make_synthetic_track(options).measurements);
    return file;
  }
  std::string write(const std::string& name, const std::string& text) const {
    const std::string file = path(name);
    std::ofstream(file) << text;
    return file;
  }
  // evaluate of both tracks, optionally with the prior; the JSON result rows by name.
  nlohmann::json evaluate(const std::vector<std::string>& extra, bool with_prior,
                          CommandResult* raw = nullptr) const {
    std::vector<std::string> args = {"evaluate",
                                     tracks_[0],
                                     tracks_[1],
                                     "--estimator",
                                     "ekf-drag-magnus,paper-queue,ekf-drag-k",
                                     "--horizon",
                                     "0.15",
                                     "--json"};
    args.insert(args.end(), extra.begin(), extra.end());
    if (with_prior) args.insert(args.end(), {"--prior", prior_});
    const CommandResult r = intercept_cli(args);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    if (raw != nullptr) *raw = r;
    nlohmann::json rows;
    const nlohmann::json doc = nlohmann::json::parse(r.out);
    for (const auto& row : doc.at("results")) rows[row.at("estimator").get<std::string>()] = row;
    return rows;
  }

  std::string dir_;
  std::vector<std::string> tracks_;
  std::string prior_;
};

TEST_F(CliPrior, EvaluateFeedsThePriorToTheEstimatorsThatUseItInBothProtocols) {
  for (const std::vector<std::string>& protocol :
       {std::vector<std::string>{"--observe", "0.1"}, std::vector<std::string>{"--online"}}) {
    // GIVEN the prior learned from the two tracks
    // WHEN evaluate runs with and without --prior
    CommandResult with_run;
    const nlohmann::json without = evaluate(protocol, false);
    const nlohmann::json with = evaluate(protocol, true, &with_run);
    // THEN paper-queue gets one note and the same numbers; the filters with k get none
    EXPECT_EQ(count_of(with_run.err, kPaperQueueNote), 1) << with_run.err;
    EXPECT_EQ(count_of(with_run.err, "ekf-drag-magnus ignores"), 0) << with_run.err;
    EXPECT_EQ(count_of(with_run.err, "ekf-drag-k ignores"), 0) << with_run.err;
    EXPECT_EQ(with["paper-queue"]["median_error_m"], without["paper-queue"]["median_error_m"]);
    // AND ekf-drag-magnus and ekf-drag-k predict differently with it (they use it)
    EXPECT_NE(with["ekf-drag-magnus"]["median_error_m"],
              without["ekf-drag-magnus"]["median_error_m"])
        << protocol[0];
    EXPECT_NE(with["ekf-drag-k"]["median_error_m"], without["ekf-drag-k"]["median_error_m"])
        << protocol[0];
  }
}

TEST_F(CliPrior, ABadPriorFileExitsTwoNamingItOnEveryCommand) {
  const std::string broken = write("broken.json", "{\"model\": \"drag-magnus\", \"mean\": [1, 2");
  const std::string missing = path("missing.json");
  const std::string not_spd = write(
      "not_spd.json",
      R"({"model": "drag-magnus", "frame": "velocity", "parameters": ["k", "spin_v", "spin_side",
          "spin_up"], "mean": [0.1, 0, 0, 0], "covariance": [[1, 0, 0, 0], [0, -1, 0, 0],
          [0, 0, 1, 0], [0, 0, 0, 1]], "segments": 2, "files": 1})");
  for (const std::string& file : {broken, missing, not_spd}) {
    const std::vector<std::vector<std::string>> commands = {
        {"evaluate", tracks_[0], "--estimator", "ekf-drag-k", "--observe", "0.1", "--horizon",
         "0.15", "--prior", file},
        {"evaluate", tracks_[0], "--estimator", "ekf-drag-k", "--online", "--horizon", "0.15",
         "--prior", file},
        {"scenario", "throw", "--mode", "measurement", "--prior", file},
        {"compare", "--trials", "1", "--estimators", "ekf-drag-k", "--prior", file},
        {"study", "--trials", "1", "--estimators", "ekf-drag-k", "--prior", file}};
    for (const std::vector<std::string>& args : commands) {
      const CommandResult r = intercept_cli(args);
      EXPECT_EQ(r.exit_code, 2) << args[0] << " " << file << ": " << r.err;
      EXPECT_EQ(r.err.rfind("error:", 0), 0u) << r.err;
      EXPECT_NE(r.err.find(file), std::string::npos) << args[0] << ": " << r.err;
    }
  }
}

TEST_F(CliPrior, AHandWrittenPriorIsReadAndTheSimCommandsNoteTheEstimatorsThatIgnoreIt) {
  // GIVEN a hand-written prior (the schema's first six keys)
  const std::string hand = write(
      "hand.json",
      R"({"model": "drag-magnus", "frame": "velocity", "parameters": ["k", "spin_v", "spin_side",
          "spin_up"], "mean": [0.12, 0, 0, 20], "covariance": [[0.0004, 0, 0, 0], [0, 400, 0, 0],
          [0, 0, 400, 0], [0, 0, 0, 400]], "segments": 10, "files": 2})");
  // WHEN scenario and study run with it and paper-queue
  const CommandResult scenario =
      intercept_cli({"scenario", "throw", "--mode", "measurement", "--estimator", "paper-queue",
                     "--prior", hand, "--json"});
  ASSERT_EQ(scenario.exit_code, 0) << scenario.err;
  // THEN each notes once that paper-queue ignores it
  EXPECT_EQ(count_of(scenario.err, kPaperQueueNote), 1) << scenario.err;
  const CommandResult study =
      intercept_cli({"study", "--trials", "1", "--estimators", "paper-queue,ekf-drag-magnus",
                     "--prior", hand, "--json"});
  ASSERT_EQ(study.exit_code, 0) << study.err;
  EXPECT_EQ(count_of(study.err, kPaperQueueNote), 1) << study.err;
  EXPECT_EQ(count_of(study.err, "ekf-drag-magnus ignores"), 0) << study.err;
  // AND ekf-drag-magnus runs a scenario with it without a note
  const CommandResult magnus = intercept_cli({"scenario", "throw", "--mode", "measurement",
                                              "--estimator", "ekf-drag-magnus", "--prior", hand});
  ASSERT_EQ(magnus.exit_code, 0) << magnus.err;
  EXPECT_EQ(count_of(magnus.err, "ignores --prior"), 0) << magnus.err;
}

TEST_F(CliPrior, CompareCarriesThePriorInItsSpecSoShardsAndMergeAgree) {
  const std::vector<std::string> base = {"compare",
                                         "--scenarios",
                                         "throw",
                                         "--estimators",
                                         "ekf-drag-magnus,paper-queue",
                                         "--planners",
                                         "fastest",
                                         "--trials",
                                         "4",
                                         "--seed",
                                         "5",
                                         "--json"};
  const auto with = [&](std::vector<std::string> extra) {
    std::vector<std::string> args = base;
    args.insert(args.end(), extra.begin(), extra.end());
    return intercept_cli(args);
  };
  // GIVEN compare with the prior, whole and in two shards
  const CommandResult whole = with({"--prior", prior_});
  ASSERT_EQ(whole.exit_code, 0) << whole.err;
  EXPECT_EQ(count_of(whole.err, kPaperQueueNote), 1) << whole.err;
  const nlohmann::json table = nlohmann::json::parse(whole.out);
  // THEN its campaign spec carries the prior (what was read)
  ASSERT_TRUE(table["campaign"].contains("prior"));
  const estimation::FlightPrior read = estimation::read_flight_prior(prior_);
  const estimation::FlightPrior carried =
      estimation::flight_prior_from_json(table["campaign"]["prior"].dump(), "campaign");
  EXPECT_EQ(carried.mean, read.mean);
  EXPECT_EQ(carried.covariance, read.covariance);
  // AND without --prior the spec has no prior and the fingerprint differs
  const CommandResult plain = with({});
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  const nlohmann::json plain_table = nlohmann::json::parse(plain.out);
  EXPECT_FALSE(plain_table["campaign"].contains("prior"));
  EXPECT_NE(plain_table["campaign"]["fingerprint"], table["campaign"]["fingerprint"]);
  // WHEN the two shards with the prior are merged
  std::vector<std::string> merge = {"merge"};
  for (int i = 0; i < 2; ++i) {
    const std::string out = path("shard" + std::to_string(i));
    const CommandResult shard =
        with({"--prior", prior_, "--shard", std::to_string(i) + "/2", "--out", out});
    ASSERT_EQ(shard.exit_code, 0) << shard.err;
    merge.push_back(out);
  }
  merge.push_back("--json");
  const CommandResult merged = intercept_cli(merge);
  ASSERT_EQ(merged.exit_code, 0) << merged.err;
  // THEN merge gives the whole run's rows and spec (prior included)
  const nlohmann::json merged_table = nlohmann::json::parse(merged.out);
  EXPECT_EQ(merged_table["rows"], table["rows"]);
  EXPECT_EQ(merged_table["campaign"]["prior"], table["campaign"]["prior"]);
  EXPECT_EQ(merged_table["campaign"]["fingerprint"], table["campaign"]["fingerprint"]);
  // AND a shard without the prior is another campaign
  const std::string other = path("other");
  ASSERT_EQ(with({"--shard", "1/2", "--out", other}).exit_code, 0);
  const CommandResult mixed = intercept_cli({"merge", path("shard0"), other});
  EXPECT_EQ(mixed.exit_code, 2);
  EXPECT_NE(mixed.err.find("another campaign"), std::string::npos) << mixed.err;
}

}  // namespace
}  // namespace intercept
