// `intercept detect`: PCD files written through PCL's writer (ASCII, binary,
// binary-compressed) give the library's centroid and centre; the JSON document of
// ARCHITECTURE.md; not found; exit 2 with an `error:` line naming the file or the
// config field for unreadable, truncated or wrong input.

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "intercept/detection/detector.hpp"
#include "intercept/detection/pcd_io.hpp"
#include "intercept/testing/run_command.hpp"

namespace intercept {
namespace {

namespace fs = std::filesystem;
using detection::ColoredCloud;
using testing::CommandResult;

CommandResult intercept_cli(const std::vector<std::string>& args) {
  return testing::run_command(INTERCEPT_CLI, args);
}

/// An organized 320 x 240 cloud (f = 277.1 px): a grey wall 3 m ahead and, unless
/// `with_ball`, nothing else; with it, a 40 mm orange ball centred at `center`.
/// Exact ray casts at pixel centres, no noise; a few NaN pixels.
ColoredCloud make_cloud(bool with_ball, const Eigen::Vector3d& center = {0.05, -0.02, 0.8}) {
  const int width = 320;
  const int height = 240;
  const double f = 277.128;
  const double r = 0.02;
  ColoredCloud cloud;
  cloud.resize(width, height);
  for (int row = 0; row < height; ++row) {
    for (int col = 0; col < width; ++col) {
      const Eigen::Vector3d m((col + 0.5 - 0.5 * width) / f, (row + 0.5 - 0.5 * height) / f, 1.0);
      detection::ColoredPoint& p = cloud.points[static_cast<std::size_t>(row * width + col)];
      if ((row * width + col) % 97 == 0) continue;  // NaN hole
      double depth = 3.0;
      p.r = p.g = p.b = 128;
      if (with_ball) {
        const Eigen::Vector3d u = m.normalized();
        const double b = u.dot(center);
        const double disc = b * b - center.squaredNorm() + r * r;
        if (disc >= 0.0) {
          depth = (b - std::sqrt(disc)) * u.z();
          p.r = 255;
          p.g = 100;
          p.b = 40;
        }
      }
      p.x = static_cast<float>(m.x() * depth);
      p.y = static_cast<float>(m.y() * depth);
      p.z = static_cast<float>(depth);
    }
  }
  return cloud;
}

class CliDetect : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing::make_temp_dir("intercept-cli-detect"); }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (fs::path(dir_) / name).string(); }
  std::string write_text(const std::string& name, const std::string& text) const {
    std::ofstream(path(name)) << text;
    return path(name);
  }
  std::string dir_;
};

TEST_F(CliDetect, RoundTripThroughPclWritersGivesTheLibrarysCentroid) {
  // GIVEN a ball cloud written by PCL's writer in each format
  const ColoredCloud cloud = make_cloud(true);
  const detection::Detection expected = detection::Detector().detect(cloud);
  ASSERT_TRUE(expected.found());
  detection::write_pcd(path("ascii.pcd"), cloud, detection::PcdFormat::kAscii);
  detection::write_pcd(path("binary.pcd"), cloud, detection::PcdFormat::kBinary);
  detection::write_pcd(path("compressed.pcd"), cloud, detection::PcdFormat::kBinaryCompressed);
  // WHEN `intercept detect` reads them
  const CommandResult result = intercept_cli(
      {"detect", path("ascii.pcd"), path("binary.pcd"), path("compressed.pcd"), "--json"});
  // THEN each gives the library's centroid, centre and point count
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const auto doc = nlohmann::json::parse(result.out);
  ASSERT_EQ(doc["detections"].size(), 3u);
  for (const auto& d : doc["detections"]) {
    EXPECT_TRUE(d["found"].get<bool>()) << d.dump();
    EXPECT_EQ(d["points"].get<std::size_t>(), expected.points);
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(d["centroid"][k].get<double>(), expected.centroid_camera(k), 1e-12) << d.dump();
      EXPECT_NEAR(d["center"][k].get<double>(), expected.center_camera(k), 1e-12) << d.dump();
    }
  }
  EXPECT_EQ(doc["detections"][0]["file"].get<std::string>(), path("ascii.pcd"));
  // The corrected centre is the true one (noise-free cloud); the paper's centroid lies
  // more than r/2 short of it.
  const Eigen::Vector3d truth(0.05, -0.02, 0.8);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(doc["detections"][1]["center"][k].get<double>(), truth(k), 1e-3);
  }
  EXPECT_LT(doc["detections"][1]["centroid"][2].get<double>(), truth.z() - 0.01);
}

TEST_F(CliDetect, NotFoundAndHumanReadableOutput) {
  detection::write_pcd(path("wall.pcd"), make_cloud(false));
  detection::write_pcd(path("ball.pcd"), make_cloud(true));
  const CommandResult json = intercept_cli({"detect", path("wall.pcd"), "--json"});
  ASSERT_EQ(json.exit_code, 0) << json.err;
  const auto doc = nlohmann::json::parse(json.out);
  EXPECT_FALSE(doc["detections"][0]["found"].get<bool>());
  EXPECT_EQ(doc["detections"][0]["points"].get<int>(), 0);
  EXPECT_TRUE(doc["detections"][0]["centroid"].is_null());
  EXPECT_TRUE(doc["detections"][0]["center"].is_null());

  const CommandResult text = intercept_cli({"detect", path("wall.pcd"), path("ball.pcd")});
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_NE(text.out.find(path("wall.pcd") + ": not found"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find(path("ball.pcd") + ": found"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("centroid (paper)"), std::string::npos) << text.out;
  EXPECT_EQ(intercept_cli({"detect", "--help"}).exit_code, 0);
}

TEST_F(CliDetect, ConfigChangesTheThresholds) {
  detection::write_pcd(path("ball.pcd"), make_cloud(true));
  // A box that excludes the ball's green channel (100): nothing found.
  const std::string config = write_text("cfg.json", R"({"rgb": {"min": [200, 120, 0]}})");
  const CommandResult result =
      intercept_cli({"detect", path("ball.pcd"), "--config", config, "--json"});
  ASSERT_EQ(result.exit_code, 0) << result.err;
  EXPECT_FALSE(nlohmann::json::parse(result.out)["detections"][0]["found"].get<bool>());
}

TEST_F(CliDetect, BadInputExitsTwoWithAnErrorLineNamingIt) {
  detection::write_pcd(path("ball.pcd"), make_cloud(true));
  const auto expect_error = [](const CommandResult& r, const std::string& needle) {
    EXPECT_EQ(r.exit_code, 2) << r.out << r.err;
    EXPECT_EQ(r.err.rfind("error:", 0), 0u) << r.err;
    EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  };
  expect_error(intercept_cli({"detect", path("missing.pcd")}), "missing.pcd");
  expect_error(intercept_cli({"detect", write_text("junk.pcd", "not a point cloud\n")}),
               "junk.pcd");
  // Truncated binary and ASCII files.
  detection::write_pcd(path("ascii.pcd"), make_cloud(true), detection::PcdFormat::kAscii);
  for (const std::string name : {"ball.pcd", "ascii.pcd"}) {
    const auto size = fs::file_size(path(name));
    fs::copy_file(path(name), path("cut_" + name));
    fs::resize_file(path("cut_" + name), size * 2 / 3);
    expect_error(intercept_cli({"detect", path("cut_" + name)}), "cut_" + name);
  }
  expect_error(intercept_cli({"detect", path("ball.pcd"), "--config", path("none.json")}),
               "none.json");
  expect_error(intercept_cli({"detect", path("ball.pcd"), "--config",
                              write_text("bad.json", R"({"fringe_sigma": -1})")}),
               "fringe_sigma");
  expect_error(intercept_cli({"detect", path("ball.pcd"), "--config",
                              write_text("typo.json", R"({"rgb": {"mni": [0, 0, 0]}})")}),
               "rgb.mni");
  EXPECT_EQ(intercept_cli({"detect"}).exit_code, 2);  // no file
}

}  // namespace
}  // namespace intercept
