// PCD files (pcd_io.hpp), the PCL entry points (pcl_cloud.hpp) and detector
// config files (detection_config.hpp).

#include <gtest/gtest.h>
#include <pcl/common/io.h>
#include <pcl/io/pcd_io.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include "ball_scene.hpp"
#include "intercept/detection/detection_config.hpp"
#include "intercept/detection/pcd_io.hpp"
#include "intercept/detection/pcl_cloud.hpp"
#include "intercept/prediction/error.hpp"
#include "intercept/testing/run_command.hpp"

namespace intercept {
namespace {

namespace fs = std::filesystem;
using detection::ColoredCloud;
using detection::ColoredPoint;
using detection::DetectorOptions;

/// A rendered ball at 1.2 m (organized 640 x 480, with NaN holes and sky).
ColoredCloud rendered_cloud() {
  sim::DepthCamera camera;
  sim::Rng rng(3);
  const testing::BallShot shot = testing::ball_on_floor(1.2, rng, 0.0, 0.1);
  ColoredCloud cloud;
  camera.render(shot.scene, shot.T_world_camera, rng, cloud);
  return cloud;
}

::testing::AssertionResult same_cloud(const ColoredCloud& a, const ColoredCloud& b) {
  if (a.width != b.width || a.height != b.height || a.points.size() != b.points.size()) {
    return ::testing::AssertionFailure() << "sizes differ";
  }
  for (std::size_t i = 0; i < a.points.size(); ++i) {
    const ColoredPoint& p = a.points[i];
    const ColoredPoint& q = b.points[i];
    const auto same = [](float u, float v) { return (std::isnan(u) && std::isnan(v)) || u == v; };
    if (!same(p.x, q.x) || !same(p.y, q.y) || !same(p.z, q.z) || p.r != q.r || p.g != q.g ||
        p.b != q.b) {
      return ::testing::AssertionFailure() << "point " << i << " differs";
    }
  }
  return ::testing::AssertionSuccess();
}

class DetectionIo : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing::make_temp_dir("intercept-detection-io"); }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (fs::path(dir_) / name).string(); }
  std::string write_text(const std::string& name, const std::string& text) const {
    std::ofstream(path(name)) << text;
    return path(name);
  }
  static std::string error_of(const std::function<void()>& f) {
    try {
      f();
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  }
  std::string dir_;
};

TEST_F(DetectionIo, PcdRoundTripKeepsEveryPointInEachFormat) {
  const ColoredCloud cloud = rendered_cloud();
  for (const auto format : {detection::PcdFormat::kAscii, detection::PcdFormat::kBinary,
                            detection::PcdFormat::kBinaryCompressed}) {
    const std::string file = path("cloud" + std::to_string(static_cast<int>(format)) + ".pcd");
    detection::write_pcd(file, cloud, format);
    EXPECT_TRUE(same_cloud(detection::read_pcd(file), cloud)) << static_cast<int>(format);
  }
}

TEST_F(DetectionIo, FilesWrittenByPclItselfAreRead) {
  // PCL's own writer and point types: PointXYZRGB (field "rgb") and PointXYZRGBA ("rgba").
  const ColoredCloud cloud = rendered_cloud();
  const pcl::PointCloud<pcl::PointXYZRGB> xyzrgb = detection::to_pcl(cloud);
  ASSERT_EQ(pcl::io::savePCDFileBinary(path("rgb.pcd"), xyzrgb), 0);
  EXPECT_TRUE(same_cloud(detection::read_pcd(path("rgb.pcd")), cloud));
  pcl::PointCloud<pcl::PointXYZRGBA> xyzrgba;
  pcl::copyPointCloud(xyzrgb, xyzrgba);
  ASSERT_EQ(pcl::PCDWriter().writeASCII(path("rgba.pcd"), xyzrgba, 9), 0);  // 9 digits: exact
  EXPECT_TRUE(same_cloud(detection::read_pcd(path("rgba.pcd")), cloud));
  EXPECT_TRUE(same_cloud(detection::from_pcl(xyzrgb), cloud));
}

TEST_F(DetectionIo, BadFilesThrowNamingTheFile) {
  const ColoredCloud cloud = rendered_cloud();
  detection::write_pcd(path("binary.pcd"), cloud, detection::PcdFormat::kBinary);
  detection::write_pcd(path("ascii.pcd"), cloud, detection::PcdFormat::kAscii);
  for (const std::string name : {"binary.pcd", "ascii.pcd"}) {
    fs::copy_file(path(name), path("cut_" + name));
    fs::resize_file(path("cut_" + name), fs::file_size(path(name)) / 2);
  }
  pcl::PointCloud<pcl::PointXYZ> xyz;
  xyz.push_back({1.0f, 2.0f, 3.0f});
  ASSERT_EQ(pcl::io::savePCDFileASCII(path("xyz.pcd"), xyz), 0);
  for (const auto& [file, needle] : std::vector<std::pair<std::string, std::string>>{
           {path("missing.pcd"), "no such file"},
           {write_text("junk.pcd", "hello\n"), "not a PCD file"},
           {write_text("empty.pcd", ""), "not a PCD file"},
           {path("cut_binary.pcd"), "not a readable PCD file"},
           {path("cut_ascii.pcd"), "not a readable PCD file"},
           {path("xyz.pcd"), "no 'rgb' or 'rgba' field"},
           {write_text("count0.pcd",
                       "VERSION .7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 0 1 0 1\n"
                       "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3 0\n"),
            "COUNT 0 is not a count"},
           {write_text("size3.pcd",
                       "VERSION .7\nFIELDS x y z rgb\nSIZE 4 3 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n"
                       "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3 0\n"),
            "SIZE 3 is not"},
           {write_text("few_sizes.pcd",
                       "VERSION .7\nFIELDS x y z rgb\nSIZE 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n"
                       "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3 0\n"),
            "2 SIZE values for 4 FIELDS"},
           // fuzz_pcd_detect: 1-byte fields without a TYPE line; PCL read 4 bytes for each.
           {write_text("size1_no_type.pcd",
                       "VERSION .7\nFIELDS x y z rgba\nSIZE 1 1 1 1\nWIDTH 2\nHEIGHT 1\n"
                       "POINTS 2\nDATA ascii\n0 0 1 4294935060\n0 0 1 4294935060\n"),
            "field 'y' (4 bytes at offset 1) does not fit the point's 4 bytes"},
           // fuzz_pcd_detect: a second SIZE line after POINTS grew the point from 14 to 16
           // bytes but not PCL's buffer; readBodyASCII wrote past it.
           {write_text("layout_after_points.pcd",
                       "VERSION .7\nFIELDS x y z rgba\nSIZE 2 4 4 4\nTYPE I F F U\n"
                       "COUNT 1 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n"
                       "SIZE 4 4 4 4\n0 0 1 4294935060\n0 0 1 4294935060\n"),
            "POINTS gave 28 bytes, but 2 points of the final layout (16 bytes each) need 32"}}) {
    const std::string message = error_of([&file = file] { detection::read_pcd(file); });
    EXPECT_EQ(message.rfind(file + ": ", 0), 0u) << message;
    EXPECT_NE(message.find(needle), std::string::npos) << message;
  }
  EXPECT_NE(error_of([&] { detection::write_pcd(path("no/such/dir/x.pcd"), cloud); }).find("x.pcd"),
            std::string::npos);
}

TEST_F(DetectionIo, FieldsRedefinedAfterWidthAreReadAtTheFinalLayout) {
  // fuzz_pcd_detect: WIDTH fixed PCL's row step at the 20-byte point of COUNT 2; the second
  // FIELDS line made the point 16 bytes, and rows were then read 40 bytes apart, the second
  // past the data.
  const std::string file =
      write_text("fields_after_width.pcd",
                 "VERSION .7\nFIELDS x y z rgba\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 2 1 1 1\n"
                 "WIDTH 2\nHEIGHT 2\nFIELDS x y z rgba\nSIZE 4 4 4 4\nTYPE F F F U\n"
                 "COUNT 1 1 1 1\nPOINTS 4\nDATA ascii\n"
                 "1 10 100 4294901760\n2 20 200 4278255360\n3 30 300 4278190335\n"
                 "4 40 400 4294967295\n");
  const ColoredCloud cloud = detection::read_pcd(file);
  ASSERT_EQ(cloud.width, 2u);
  ASSERT_EQ(cloud.height, 2u);
  ASSERT_EQ(cloud.points.size(), 4u);
  const std::uint8_t red[] = {255, 0, 0, 255};
  const std::uint8_t green[] = {0, 255, 0, 255};
  const std::uint8_t blue[] = {0, 0, 255, 255};
  for (std::size_t i = 0; i < 4; ++i) {
    const ColoredPoint& p = cloud.points[i];
    const float n = static_cast<float>(i + 1);
    EXPECT_EQ(p.x, n) << i;
    EXPECT_EQ(p.y, 10.0f * n) << i;
    EXPECT_EQ(p.z, 100.0f * n) << i;
    EXPECT_EQ(p.r, red[i]) << i;
    EXPECT_EQ(p.g, green[i]) << i;
    EXPECT_EQ(p.b, blue[i]) << i;
  }
}

TEST_F(DetectionIo, PclOverloadGivesTheSameDetection) {
  // The templated per-frame path on pcl::PointXYZRGB, no copy: bit-identical results.
  const ColoredCloud cloud = rendered_cloud();
  const pcl::PointCloud<pcl::PointXYZRGB> pcl_cloud = detection::to_pcl(cloud);
  detection::Detector detector;
  const detection::Detection ours = detector.detect(cloud);
  const detection::Detection via_pcl = detection::detect(detector, pcl_cloud);
  ASSERT_TRUE(ours.found());
  EXPECT_EQ(via_pcl.status, ours.status);
  EXPECT_EQ(via_pcl.points, ours.points);
  EXPECT_EQ(via_pcl.centroid_camera, ours.centroid_camera);
  EXPECT_EQ(via_pcl.center_camera, ours.center_camera);
  EXPECT_EQ(via_pcl.covariance_camera, ours.covariance_camera);
  EXPECT_EQ(via_pcl.touches_border, ours.touches_border);
  // An unorganized PCL cloud of the same points (height 1): same positions, no border test.
  pcl::PointCloud<pcl::PointXYZRGB> flat = pcl_cloud;
  flat.width = static_cast<std::uint32_t>(flat.size());
  flat.height = 1;
  const detection::Detection unorganized = detection::detect(detector, flat);
  EXPECT_EQ(unorganized.centroid_camera, ours.centroid_camera);
}

TEST_F(DetectionIo, ConfigRoundTripsAndOverridesDefaults) {
  DetectorOptions options;
  options.color_space = detection::ColorSpace::kHsv;
  options.rgb.min = {180, 50, 10};
  options.hsv.hue_max_deg = 40.0;
  options.outliers = detection::OutlierRejection::kPaper;
  options.fringe_filter = false;
  options.fringe_sigma = 1.5;
  options.ball_radius_m = 0.0375;
  options.depth_noise.focal_px = 610.0;
  options.center = detection::CenterMethod::kSphereFit;
  options.min_points = 9;
  const std::string text = detection::detector_config_json(options);
  const DetectorOptions back = detection::read_detector_config(write_text("all.json", text));
  EXPECT_EQ(detection::detector_config_json(back), text);
  EXPECT_EQ(back.rgb.min, options.rgb.min);
  EXPECT_EQ(back.center, options.center);
  EXPECT_EQ(back.min_points, 9u);

  const DetectorOptions partial = detection::parse_detector_config(R"({"fringe_sigma": 2})");
  EXPECT_EQ(partial.fringe_sigma, 2.0);
  EXPECT_EQ(partial.rgb.max, DetectorOptions{}.rgb.max);  // untouched keys keep their defaults
}

TEST_F(DetectionIo, ConfigErrorsNameTheFileAndField) {
  const auto error_for = [this](const std::string& name, const std::string& text) {
    const std::string file = write_text(name, text);
    return error_of([&] { detection::read_detector_config(file); });
  };
  const auto expect_mentions = [this](const std::string& message, const std::string& name,
                                      const std::string& field) {
    EXPECT_EQ(message.rfind(path(name) + ": ", 0), 0u) << message;
    EXPECT_NE(message.find(field), std::string::npos) << message;
  };
  expect_mentions(error_for("a.json", R"({"fringe_sigma": "one"})"), "a.json", "fringe_sigma");
  expect_mentions(error_for("b.json", R"({"rgb": {"min": [0, 300, 0]}})"), "b.json", "rgb.min");
  expect_mentions(error_for("c.json", R"({"depth_noise": {"focal": 600}})"), "c.json",
                  "depth_noise.focal");
  expect_mentions(error_for("d.json", R"({"ball_radius_m": -1})"), "d.json", "ball_radius_m");
  expect_mentions(error_for("e.json", R"({"center": "middle"})"), "e.json", "center");
  expect_mentions(error_for("f.json", R"({"min_points": -3})"), "f.json", "min_points");
  expect_mentions(error_for("g.json", R"({"rgb": {"min": [0, 200, 0], "max": [255, 190, 90]}})"),
                  "g.json", "rgb.min.g");
  expect_mentions(error_for("h.json", "{\"fringe_sigma\": 1,"), "h.json", "not valid JSON");
  expect_mentions(error_for("i.json", "[1, 2]"), "i.json", "object");
  EXPECT_NE(
      error_of([this] { detection::read_detector_config(path("none.json")); }).find("none.json"),
      std::string::npos);
}

}  // namespace
}  // namespace intercept
