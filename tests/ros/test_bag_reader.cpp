// The bag reader (intercept::ros::read_bag_track and `intercept bag`) on bags written here with
// rosbag's C++ writer (bag_fixtures.hpp): organised and unorganised clouds, rgb and rgba, point
// steps 16 and 32, a yawed and moving UAV, odometry at 30 and 200 Hz (Odometry and PoseStamped),
// uncompressed, bz2 and lz4 chunks, a /tf_static chain. Every in-view ball is detected and its
// world centre lies within the detector's own sigma (the RMS of error / sigma over the frames'
// axes <= 1.5, no single axis beyond 4 sigma). The error cases exit 2 with their message.

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "bag_fixtures.hpp"
#include "intercept/detection/detection_config.hpp"
#include "intercept/estimation/track_io.hpp"
#include "intercept/ros/bag_track.hpp"
#include "intercept/ros/point_cloud.hpp"
#include "intercept/ros/pose_history.hpp"
#include "intercept/testing/run_command.hpp"

namespace intercept {
namespace {

namespace fs = std::filesystem;
using ros::BagCompression;
using testing::BagCase;

testing::CommandResult intercept_cli(const std::vector<std::string>& args) {
  return testing::run_command(INTERCEPT_CLI, args);
}

class BagReader : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { dir_ = testing::make_temp_dir("intercept_bag_reader"); }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static std::string path(const std::string& name) { return dir_ + "/" + name; }
  static std::string dir_;
};
std::string BagReader::dir_;

std::vector<BagCase> robustness_cases() {
  std::vector<BagCase> cases;
  BagCase c;
  c.name = "organised_rgb_32_odom200";
  cases.push_back(c);
  c = BagCase{};
  c.name = "unorganised_rgba_16_odom30_bz2";
  c.organized = false;
  c.rgba = true;
  c.point_step = 16;
  c.odometry_hz = 30.0;
  c.compression = BagCompression::kBz2;
  cases.push_back(c);
  c = BagCase{};
  c.name = "organised_rgba_16_pose30_lz4_chain";
  c.rgba = true;
  c.point_step = 16;
  c.odometry_hz = 30.0;
  c.pose_stamped = true;
  c.tf_chain = true;
  c.compression = BagCompression::kLz4;
  cases.push_back(c);
  c = BagCase{};
  c.name = "unorganised_rgb_32_odom200_lz4";
  c.organized = false;
  c.compression = BagCompression::kLz4;
  cases.push_back(c);
  return cases;
}

TEST_F(BagReader, EveryInViewBallIsDetectedWithinItsReportedSigma) {
  for (const BagCase& c : robustness_cases()) {
    SCOPED_TRACE(c.name);
    // GIVEN a bag of this layout, compression and odometry
    const std::string bag = path(c.name + ".bag");
    const testing::BagTruth truth = testing::write_fixture_bag(bag, c);
    ros::BagTrackOptions options;
    options.detector = testing::fixture_detector();
    if (c.pose_stamped) options.odometry_topic = "/mavros/local_position/pose";
    // WHEN it is read
    const ros::BagTrackReport report = ros::read_bag_track({bag}, options);
    // THEN every cloud gives a sample at its stamp, near the truth by its own sigma
    EXPECT_EQ(report.clouds, c.frames);
    ASSERT_EQ(report.detected, c.frames);
    ASSERT_EQ(report.track.size(), truth.t_s.size());
    double sum_z2 = 0.0;
    int axes = 0;
    for (std::size_t i = 0; i < truth.t_s.size(); ++i) {
      const estimation::TrackSample& sample = report.track.samples[i];
      EXPECT_NEAR(sample.t_s, truth.t_s[i], 1e-9);  // ROS time: whole nanoseconds
      ASSERT_TRUE(sample.sigma_m.has_value());
      for (int a = 0; a < 3; ++a) {
        const double z = (sample.p_world[a] - truth.ball_world[i][a]) / (*sample.sigma_m)[a];
        EXPECT_LT(std::abs(z), 4.0) << "frame " << i << " axis " << a;
        sum_z2 += z * z;
        axes += 1;
      }
    }
    const double rms = std::sqrt(sum_z2 / axes);
    std::printf("[ bag ] %s: %d clouds, RMS error / sigma %.2f\n", c.name.c_str(), report.clouds,
                rms);
    EXPECT_LE(rms, 1.5);
  }
}

TEST_F(BagReader, TheCommandLineWritesTheTrackAndSummarises) {
  BagCase c;
  c.name = "cli";
  c.compression = BagCompression::kLz4;  // bz2 (slow on organised clouds) is covered above
  const std::string bag = path("cli.bag");
  testing::write_fixture_bag(bag, c);
  const std::string config = path("detector.json");
  std::ofstream(config) << detection::detector_config_json(testing::fixture_detector());
  const std::string track = path("cli.csv");
  const auto result = intercept_cli({"bag", bag, "--out", track, "--config", config, "--json"});
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const auto json = nlohmann::json::parse(result.out);
  EXPECT_EQ(json["frames"], c.frames);
  EXPECT_EQ(json["detected"], c.frames);
  EXPECT_EQ(json["skipped"], 0);
  EXPECT_EQ(json["cloud_frame"], "camera_depth_optical_frame");
  const estimation::Track read = estimation::read_track(track);
  EXPECT_EQ(read.size(), static_cast<std::size_t>(c.frames));
  EXPECT_TRUE(read.has_sigma());
  // The track is what fit reads.
  const auto fit = intercept_cli({"fit", track, "--json"});
  EXPECT_EQ(fit.exit_code, 0) << fit.err;
}

TEST_F(BagReader, ExtrinsicsReplaceAMissingTfStatic) {
  BagCase c;
  c.name = "no_tf";
  c.write_tf = false;
  c.frames = 4;
  const std::string bag = path("no_tf.bag");
  testing::write_fixture_bag(bag, c);
  const std::string track = path("no_tf.csv");
  // GIVEN no /tf_static THEN exit 2 naming the cloud's frame
  const auto missing = intercept_cli({"bag", bag, "--out", track});
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.err.find("error:"), std::string::npos);
  EXPECT_NE(missing.err.find("no /tf_static transform"), std::string::npos) << missing.err;
  EXPECT_NE(missing.err.find("'camera_depth_optical_frame'"), std::string::npos) << missing.err;
  // WHEN the mount is given THEN it is read (the default forward mount as X,Y,Z,QX,QY,QZ,QW)
  const Eigen::Isometry3d mount = testing::fixture_camera().T_body_camera;
  const Eigen::Quaterniond q(mount.linear());
  const Eigen::Vector3d p = mount.translation();
  char extrinsics[256];
  std::snprintf(extrinsics, sizeof extrinsics, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g", p.x(),
                p.y(), p.z(), q.x(), q.y(), q.z(), q.w());
  const auto given =
      intercept_cli({"bag", bag, "--out", track, "--extrinsics", extrinsics, "--json"});
  ASSERT_EQ(given.exit_code, 0) << given.err;
  EXPECT_EQ(nlohmann::json::parse(given.out)["detected"], c.frames);
}

TEST_F(BagReader, ErrorCasesExitTwoWithTheirMessage) {
  BagCase good;
  good.name = "good";
  good.frames = 3;
  const std::string bag = path("errors_good.bag");
  testing::write_fixture_bag(bag, good);
  const std::string track = path("errors.csv");

  // A missing topic: the bag's topics and types are listed.
  auto r = intercept_cli({"bag", bag, "--out", track, "--cloud-topic", "/nope"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("no topic '/nope'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("/camera/depth/color/points [sensor_msgs/PointCloud2]"), std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("/mavros/local_position/odom [nav_msgs/Odometry]"), std::string::npos)
      << r.err;
  // A topic of the wrong type.
  r = intercept_cli({"bag", bag, "--out", track, "--odom-topic", "/camera/depth/color/points"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("is sensor_msgs/PointCloud2, expected nav_msgs/Odometry or "
                       "geometry_msgs/PoseStamped"),
            std::string::npos)
      << r.err;

  // A cloud without colour fields: its fields are named.
  BagCase grey = good;
  grey.colour = false;
  const std::string grey_bag = path("errors_grey.bag");
  testing::write_fixture_bag(grey_bag, grey);
  r = intercept_cli({"bag", grey_bag, "--out", track});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("no rgb or rgba field (fields: x, y, z, intensity)"), std::string::npos)
      << r.err;

  // No odometry within 50 ms of a cloud (one odometry message at 1.0 s; the clouds at 1.037,
  // 1.070 and 1.104 s).
  BagCase stale = good;
  stale.odometry_end_s = 1.0;
  stale.odometry_hz = 30.0;
  const std::string stale_bag = path("errors_stale.bag");
  testing::write_fixture_bag(stale_bag, stale);
  r = intercept_cli({"bag", stale_bag, "--out", track});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("no odometry on /mavros/local_position/odom within 50 ms"),
            std::string::npos)
      << r.err;

  // Not a bag.
  const std::string junk = path("junk.bag");
  std::ofstream(junk) << "not a bag\n";
  r = intercept_cli({"bag", junk, "--out", track});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("junk.bag: cannot read the bag"), std::string::npos) << r.err;
}

TEST(PointCloud, DecodeRefusesTruncatedAndBigEndianData) {
  detection::ColoredCloud cloud;
  cloud.resize(4, 1);
  for (auto& p : cloud.points) p.x = p.y = p.z = 1.0f;
  std::vector<std::uint8_t> bytes;
  ros::PointCloudMessage message;
  ros::encode_cloud(cloud, {16, false, true}, bytes, message);
  std::string error;
  const auto layout = ros::cloud_layout(message, error);
  ASSERT_TRUE(layout) << error;
  detection::ColoredCloud out;
  EXPECT_EQ(ros::decode_cloud(message, *layout, out), ros::DecodeStatus::kOk);
  EXPECT_EQ(out.points.size(), 4u);
  message.data_size -= 1;
  EXPECT_EQ(ros::decode_cloud(message, *layout, out), ros::DecodeStatus::kTruncated);
  message.data_size += 1;
  message.is_bigendian = true;
  EXPECT_EQ(ros::decode_cloud(message, *layout, out), ros::DecodeStatus::kBigEndian);
}

TEST(PoseHistory, InterpolatesSlerpsAndRefusesFarStamps) {
  ros::PoseHistory history;
  for (double t : {1.0, 1.2}) history.add(testing::fixture_pose(t));
  const auto mid = history.at(1.04, 0.05);
  ASSERT_TRUE(mid);
  const ros::OdometrySample truth = testing::fixture_pose(1.04);
  EXPECT_LT((mid->p_world - truth.p_world).norm(), 1e-12);
  EXPECT_LT(mid->q_world_body.angularDistance(truth.q_world_body), 1e-12);
  EXPECT_FALSE(history.at(1.1, 0.05));  // 100 ms from both neighbours
  EXPECT_FALSE(history.at(0.9, 0.05));
  const auto ahead = history.at(1.23, 0.05);  // past the newest: at its velocity
  ASSERT_TRUE(ahead);
  EXPECT_LT((ahead->p_world - testing::fixture_pose(1.23).p_world).norm(), 1e-12);
}

}  // namespace
}  // namespace intercept
