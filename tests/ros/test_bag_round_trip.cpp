// Round trip through a bag: `intercept scenario D --seed 3 --bag B --out DIR` (the real world:
// D435-class stereo errors, camera latency and jitter, VIO-grade odometry at 50 Hz), then
// `intercept bag B`: the track's centres equal the episode's own detections (world frame,
// DIR/log.csv) to 1e-6 m, frame by frame, and so the median distance to the ball's truth at
// 2-6 m from the UAV equals the episode's detection error there.

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "intercept/estimation/track_io.hpp"
#include "intercept/testing/run_command.hpp"

namespace intercept {
namespace {

testing::CommandResult intercept_cli(const std::vector<std::string>& args) {
  return testing::run_command(INTERCEPT_CLI, args);
}

/// The episode log's rows as column name -> text.
std::vector<std::map<std::string, std::string>> read_log(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> names;
  std::stringstream header(line);
  for (std::string name; std::getline(header, name, ',');) names.push_back(name);
  std::vector<std::map<std::string, std::string>> rows;
  while (std::getline(in, line)) {
    std::stringstream fields(line);
    std::map<std::string, std::string> row;
    std::size_t i = 0;
    for (std::string field; std::getline(fields, field, ',') && i < names.size(); ++i) {
      row[names[i]] = field;
    }
    rows.push_back(row);
  }
  return rows;
}

Eigen::Vector3d vec(const std::map<std::string, std::string>& row, const std::string& prefix) {
  return {std::stod(row.at(prefix + "_x")), std::stod(row.at(prefix + "_y")),
          std::stod(row.at(prefix + "_z"))};
}

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

TEST(BagRoundTrip, ScenarioDSeed3BagGivesTheEpisodesDetections) {
  const testing::ScopedTempDir temp_dir("intercept_bag_round_trip");
  const std::string& dir = temp_dir.path();
  const std::string bag = dir + "/d3.bag";
  // GIVEN the episode written as a bag, with its own log
  const auto scenario =
      intercept_cli({"scenario", "D", "--seed", "3", "--bag", bag, "--out", dir, "--json"});
  ASSERT_EQ(scenario.exit_code, 0) << scenario.err;
  const auto summary = nlohmann::json::parse(scenario.out);
  // WHEN the bag is read back
  const std::string track_path = dir + "/d3.csv";
  const auto read = intercept_cli({"bag", bag, "--out", track_path, "--json"});
  ASSERT_EQ(read.exit_code, 0) << read.err;
  const auto report = nlohmann::json::parse(read.out);
  EXPECT_EQ(report["frames"], summary["frames"]);
  EXPECT_EQ(report["detected"], summary["detections"]);

  // THEN sample i is the episode's i-th detection
  const estimation::Track track = estimation::read_track(track_path);
  std::vector<std::map<std::string, std::string>> detected;
  for (const auto& row : read_log(dir + "/log.csv")) {
    const std::string& d = row.at("detected");
    if (d == "1" || d == "true") detected.push_back(row);
  }
  ASSERT_EQ(track.size(), detected.size());
  ASSERT_GT(track.size(), 10u);
  double worst = 0.0;
  std::vector<double> track_error, episode_error;
  for (std::size_t i = 0; i < track.size(); ++i) {
    const Eigen::Vector3d episode = vec(detected[i], "detection");
    const Eigen::Vector3d truth = vec(detected[i], "ball");
    const Eigen::Vector3d uav = vec(detected[i], "uav");
    const double distance = (track.samples[i].p_world - episode).norm();
    worst = std::max(worst, distance);
    EXPECT_LE(distance, 1e-6) << "detection " << i;
    const double range = (truth - uav).norm();
    if (range >= 2.0 && range <= 6.0) {
      track_error.push_back((track.samples[i].p_world - truth).norm());
      episode_error.push_back((episode - truth).norm());
    }
  }
  ASSERT_GE(track_error.size(), 5u) << "too few detections at 2-6 m";
  const double track_median = median(track_error), episode_median = median(episode_error);
  std::printf(
      "[ round trip ] %zu detections, largest |bag - episode| %.3g m; at 2-6 m (%zu): "
      "median error to truth %.6f m (bag) vs %.6f m (episode)\n",
      track.size(), worst, track_error.size(), track_median, episode_median);
  EXPECT_NEAR(track_median, episode_median, 1e-6);
}

}  // namespace
}  // namespace intercept
