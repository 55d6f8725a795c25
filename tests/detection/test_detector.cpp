// Detector (intercept/detection/detector.hpp) on clouds rendered by the sim's
// DepthCamera: thresholds, the paper's filter and its sample variance, the
// bias-corrected centre's accuracy and covariance, robustness (no ball, NaN,
// stray colour points, a ball cut by the image border), the world-frame
// measurement, and no allocation in steady state.

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <numbers>
#include <vector>

#include "ball_scene.hpp"
#include "intercept/detection/detector.hpp"
#include "intercept/detection/pcl_reference_pipeline.hpp"
#include "intercept/prediction/error.hpp"
#include "intercept/testing/matchers.hpp"

// Counts heap allocations while g_count_allocations is set (the steady-state test).
namespace {
std::atomic<bool> g_count_allocations{false};
std::atomic<long> g_allocations{0};
}  // namespace

void* operator new(std::size_t size) {
  if (g_count_allocations.load(std::memory_order_relaxed)) ++g_allocations;
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
// (GCC cannot see that this operator new is malloc-based.)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop

namespace intercept {
namespace {

using detection::CenterMethod;
using detection::ColoredCloud;
using detection::ColoredPoint;
using detection::Detection;
using detection::DetectionStatus;
using detection::Detector;
using detection::DetectorOptions;
using detection::OutlierRejection;

DetectorOptions options_for(const sim::DepthCamera& camera) {
  DetectorOptions options;
  options.depth_noise = camera.options().noise;
  options.pixel_dropout = camera.options().dropout_probability;
  return options;
}

void expect_all_zero(const Detection& d) {
  EXPECT_FALSE(d.found());
  EXPECT_TRUE(d.centroid_camera.isZero(0.0));
  EXPECT_TRUE(d.center_camera.isZero(0.0));
  EXPECT_TRUE(d.covariance_camera.isZero(0.0));
  EXPECT_TRUE(d.sample_variance.isZero(0.0));
  EXPECT_EQ(d.points, 0u);
  EXPECT_EQ(d.confidence, 0.0);
}

TEST(DetectorThresholds, DefaultRgbBoxTakesThePapersOrangeAndRejectsBackgrounds) {
  const detection::RgbThreshold rgb;
  for (const auto& c : std::vector<std::array<int, 3>>{
           {255, 100, 40}, {255, 165, 0}, {255, 130, 20}, {240, 110, 50}}) {
    EXPECT_TRUE(rgb.contains(c[0], c[1], c[2])) << c[0] << "," << c[1] << "," << c[2];
  }
  for (const auto& c : std::vector<std::array<int, 3>>{{128, 128, 128},  // grey
                                                       {200, 200, 200},  // light grey
                                                       {255, 255, 255},  // white
                                                       {0, 0, 0},
                                                       {0, 128, 0},  // greens
                                                       {34, 139, 34},
                                                       {0, 255, 0},
                                                       {139, 69, 19},  // browns
                                                       {150, 75, 0},
                                                       {165, 42, 42},
                                                       {101, 67, 33},
                                                       {255, 255, 0},  // yellow
                                                       {255, 0, 0}}) {
    EXPECT_FALSE(rgb.contains(c[0], c[1], c[2])) << c[0] << "," << c[1] << "," << c[2];
  }
}

TEST(DetectorThresholds, DefaultHsvRangeTakesTheOrangeAndAShadowedOne) {
  const detection::HsvThreshold hsv;
  EXPECT_TRUE(hsv.contains(255, 100, 40));
  EXPECT_TRUE(hsv.contains(255, 165, 0));
  EXPECT_TRUE(hsv.contains(180, 70, 28));  // the paper's orange at 70% brightness
  for (const auto& c : std::vector<std::array<int, 3>>{{128, 128, 128},
                                                       {255, 255, 255},
                                                       {0, 128, 0},
                                                       {139, 69, 19},
                                                       {150, 75, 0},
                                                       {165, 42, 42},
                                                       {255, 255, 0},
                                                       {255, 0, 0}}) {
    EXPECT_FALSE(hsv.contains(c[0], c[1], c[2])) << c[0] << "," << c[1] << "," << c[2];
  }
  detection::HsvThreshold reds;  // a range through 0 deg
  reds.hue_min_deg = 340.0;
  reds.hue_max_deg = 15.0;
  EXPECT_TRUE(reds.contains(255, 0, 0));
  EXPECT_TRUE(reds.contains(255, 0, 40));
  EXPECT_FALSE(reds.contains(255, 165, 0));
}

TEST(DetectorOptions, ValidateNamesTheFieldAndValue) {
  const auto message = [](const DetectorOptions& options) -> std::string {
    try {
      options.validate();
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_EQ(message(DetectorOptions{}), "");
  DetectorOptions o;
  o.fringe_sigma = 0.0;
  EXPECT_NE(message(o).find("fringe_sigma"), std::string::npos) << message(o);
  o = {};
  o.rgb.min[1] = 200;
  EXPECT_NE(message(o).find("rgb.min.g"), std::string::npos) << message(o);
  o = {};
  o.rgb.max[2] = 256;
  EXPECT_NE(message(o).find("rgb.max.b"), std::string::npos) << message(o);
  o = {};
  o.ball_radius_m = -0.02;
  EXPECT_NE(message(o).find("ball_radius_m"), std::string::npos) << message(o);
  EXPECT_NE(message(o).find("-0.02"), std::string::npos) << message(o);
  o = {};
  o.min_points = 0;
  EXPECT_NE(message(o).find("min_points"), std::string::npos) << message(o);
  o = {};
  o.hsv.value_min = 2.0;
  EXPECT_NE(message(o).find("hsv.value_min"), std::string::npos) << message(o);
  o = {};
  o.depth_noise.baseline_m = 0.0;
  EXPECT_NE(message(o).find("baseline_m"), std::string::npos) << message(o);
  o = {};
  o.pixel_dropout = 1.0;
  EXPECT_NE(message(o).find("pixel_dropout"), std::string::npos) << message(o);
  o = {};
  o.gate_sigma = std::nan("");
  EXPECT_THROW(Detector{o}, Error);
}

TEST(Detector, EmptyAndAllNaNCloudsAreNotFoundWithoutNaN) {
  Detector detector;
  const Detection empty = detector.detect(ColoredCloud{});
  EXPECT_EQ(empty.status, DetectionStatus::kNotFound);
  expect_all_zero(empty);
  EXPECT_EQ(detector.detect(detection::ColoredCloudView{}).status, DetectionStatus::kNotFound);

  ColoredCloud nan_cloud;
  nan_cloud.resize(640, 480);  // ColoredPoint defaults to NaN, black
  const Detection all_nan = detector.detect(nan_cloud);
  EXPECT_EQ(all_nan.status, DetectionStatus::kNotFound);
  expect_all_zero(all_nan);

  for (ColoredPoint& p : nan_cloud.points) {  // orange but invalid: still nothing
    p.r = 255;
    p.g = 100;
    p.b = 40;
  }
  const Detection orange_nan = detector.detect(nan_cloud);
  EXPECT_EQ(orange_nan.status, DetectionStatus::kNotFound);
  EXPECT_EQ(orange_nan.color_points, 0u);
  expect_all_zero(orange_nan);
}

TEST(Detector, DegenerateCloudsGiveFiniteResults) {
  // Every pixel orange and at one point (touches the border: kAuto tries the sphere fit,
  // whose information matrix is singular here): found, finite, covariance positive
  // semi-definite. And a flat orange wall filling the image.
  ColoredCloud cloud;
  cloud.resize(64, 48);
  for (ColoredPoint& p : cloud.points) {
    p.x = 0.1f;
    p.y = 0.2f;
    p.z = 1.0f;
    p.r = 255;
    p.g = 100;
    p.b = 40;
  }
  ColoredCloud wall = cloud;
  for (std::size_t i = 0; i < wall.points.size(); ++i) {
    wall.points[i].x = 0.001f * static_cast<float>(i % 64) - 0.03f;
    wall.points[i].y = 0.001f * static_cast<float>(i / 64) - 0.02f;
  }
  for (const ColoredCloud* c : {&cloud, &wall}) {
    for (const CenterMethod method :
         {CenterMethod::kAuto, CenterMethod::kRayShift, CenterMethod::kSphereFit}) {
      DetectorOptions options;
      options.center = method;
      const Detection d = Detector(options).detect(*c);
      ASSERT_TRUE(d.found());
      EXPECT_TRUE(d.center_camera.allFinite());
      EXPECT_TRUE(d.covariance_camera.allFinite());
      EXPECT_GE(Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(d.covariance_camera)
                    .eigenvalues()
                    .minCoeff(),
                0.0);
    }
  }
}

TEST(Detector, NaNPointsInsideTheBallAreSkipped) {
  // GIVEN a rendered ball at 1 m, and the same cloud with every other ball point NaN
  sim::DepthCamera camera;
  sim::Rng rng(11);
  const testing::BallShot shot = testing::ball_on_floor(1.0, rng);
  ColoredCloud cloud;
  camera.render(shot.scene, shot.T_world_camera, rng, cloud);
  Detector detector(options_for(camera));
  const Detection whole = detector.detect(cloud);
  ASSERT_TRUE(whole.found());
  std::size_t blanked = 0;
  bool odd = false;
  for (ColoredPoint& p : cloud.points) {
    if (p.r == 255 && p.g == 100 && std::isfinite(p.z) && (odd = !odd)) {
      p.x = p.y = p.z = std::numeric_limits<float>::quiet_NaN();
      ++blanked;
    }
  }
  // WHEN detecting on the holed cloud
  const Detection holed = detector.detect(cloud);
  // THEN the NaN points are skipped and the centre hardly moves
  ASSERT_TRUE(holed.found());
  EXPECT_EQ(holed.color_points, whole.color_points - blanked);
  EXPECT_TRUE(holed.center_camera.allFinite());
  EXPECT_VEC_NEAR(holed.center_camera, shot.center_camera, 1e-3);
}

TEST(Detector, PaperFilterAndSampleVarianceByHand) {
  // Five points at z = 1 m (mm offsets): four corners of a 2 mm square and one at x = +10.
  // Mean (2, 0) mm; squared distances 10, 2, 10, 2, 64 mm^2, so s^2 = 88 / 4 = 22 mm^2,
  // s = 4.69 mm: the fringe filter (N = 1) drops only the far point (8 mm); the kept four
  // have centroid (0, 0, 1 m) and x and y variance 4 / 3 mm^2 (n - 1 = 3).
  ColoredCloud cloud;
  const double mm = 1e-3;
  for (const auto& [x, y] :
       std::vector<std::pair<double, double>>{{-1, -1}, {1, -1}, {-1, 1}, {1, 1}, {10, 0}}) {
    ColoredPoint p;
    p.x = static_cast<float>(x * mm);
    p.y = static_cast<float>(y * mm);
    p.z = 1.0f;
    p.r = 255;
    p.g = 100;
    p.b = 40;
    cloud.points.push_back(p);
  }
  cloud.width = cloud.points.size();
  cloud.height = 1;
  DetectorOptions options;
  options.outliers = OutlierRejection::kPaper;
  options.min_points = 1;
  Detector paper(options);
  const Detection d = paper.detect(cloud);
  ASSERT_TRUE(d.found());
  EXPECT_EQ(d.color_points, 5u);
  EXPECT_EQ(d.cluster_points, 5u);
  EXPECT_EQ(d.points, 4u);
  EXPECT_VEC_NEAR(d.centroid_camera, Eigen::Vector3d(0, 0, 1), 1e-9);
  EXPECT_NEAR(d.sample_variance.x(), 4.0 / 3.0 * mm * mm, 1e-11);
  EXPECT_NEAR(d.sample_variance.y(), 4.0 / 3.0 * mm * mm, 1e-11);
  EXPECT_NEAR(d.sample_variance.z(), 0.0, 1e-15);

  options.fringe_sigma = 2.0;  // 2 s = 9.38 mm: the far point (8 mm) stays
  const Detection wide = Detector(options).detect(cloud);
  EXPECT_EQ(wide.points, 5u);
  EXPECT_NEAR(wide.centroid_camera.x(), 2.0 * mm, 1e-9);
  // x deviations -3, -1, -3, -1, 8 mm: (9 + 1 + 9 + 1 + 64) / 4 = 21 mm^2.
  EXPECT_NEAR(wide.sample_variance.x(), 21.0 * mm * mm, 1e-11);
  EXPECT_NEAR(wide.sample_variance.y(), 1.0 * mm * mm, 1e-11);
}

TEST(Detector, PaperModeMatchesThePclStockFilterPipeline) {
  // GIVEN a rendered ball at 1.5 m with 20 stray orange points
  sim::DepthCamera camera;
  sim::Rng rng(5);
  const testing::BallShot shot = testing::ball_on_floor(1.5, rng, 0.0, 0.2);
  ColoredCloud cloud;
  camera.render(shot.scene, shot.T_world_camera, rng, cloud);
  ASSERT_EQ(testing::add_stray_points(camera, shot.center_camera, 20, 1.0, cloud), 20);
  DetectorOptions options = options_for(camera);
  options.outliers = OutlierRejection::kPaper;
  // WHEN the Detector in paper mode and the PCL filter chain run on it
  const Detection ours = Detector(options).detect(cloud);
  detection::PclReferencePipeline reference(options);
  reference.set_input(cloud);
  const detection::ReferenceDetection theirs = reference.run();
  // THEN they keep the same points and give the same centroid
  ASSERT_TRUE(ours.found());
  ASSERT_TRUE(theirs.found);
  EXPECT_EQ(ours.color_points, theirs.color_points);
  EXPECT_EQ(ours.points, theirs.points);
  EXPECT_VEC_NEAR(ours.centroid_camera, theirs.centroid_camera, 1e-6);
}

struct AccuracyStats {
  int frames = 0;
  double mean_points = 0.0;
  Eigen::Vector3d mean_error = Eigen::Vector3d::Zero();        ///< center - truth
  Eigen::Matrix3d error_covariance = Eigen::Matrix3d::Zero();  ///< sample, n - 1
  Eigen::Matrix3d mean_reported = Eigen::Matrix3d::Zero();     ///< mean covariance_camera
  double centroid_shortfall = 0.0;  ///< mean of (truth - centroid) . truth direction
};

AccuracyStats run_accuracy(double range_m, const DetectorOptions& options, int frames,
                           std::uint64_t seed, double aim_offset_m = 0.0) {
  sim::DepthCamera camera;
  Detector detector(options);
  sim::Rng rng(seed);
  ColoredCloud cloud;
  std::vector<Eigen::Vector3d> errors;
  AccuracyStats stats;
  for (int i = 0; i < frames; ++i) {
    const testing::BallShot shot = testing::ball_on_floor(range_m, rng, 0.01, aim_offset_m);
    camera.render(shot.scene, shot.T_world_camera, rng, cloud);
    const Detection d = detector.detect(cloud);
    EXPECT_TRUE(d.found()) << "range " << range_m << " frame " << i;
    if (!d.found()) continue;
    errors.push_back(d.center_camera - shot.center_camera);
    stats.mean_reported += d.covariance_camera;
    stats.mean_points += static_cast<double>(d.cluster_points);
    stats.centroid_shortfall +=
        (shot.center_camera - d.centroid_camera).dot(shot.center_camera.normalized());
  }
  const double n = static_cast<double>(errors.size());
  stats.frames = static_cast<int>(errors.size());
  for (const auto& e : errors) stats.mean_error += e / n;
  for (const auto& e : errors) {
    stats.error_covariance += (e - stats.mean_error) * (e - stats.mean_error).transpose() / (n - 1);
  }
  stats.mean_reported /= n;
  stats.mean_points /= n;
  stats.centroid_shortfall /= n;
  return stats;
}

/// Measured / reported standard deviation along each principal axis of the reported covariance.
Eigen::Vector3d spread_ratios(const AccuracyStats& stats) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(stats.mean_reported);
  Eigen::Vector3d ratios;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d axis = eigen.eigenvectors().col(k);
    ratios(k) = std::sqrt(axis.dot(stats.error_covariance * axis) / eigen.eigenvalues()(k));
  }
  return ratios;
}

void print_stats(const char* label, double range, const AccuracyStats& stats) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(stats.mean_reported);
  const Eigen::Vector3d ratios = spread_ratios(stats);
  std::printf(
      "%s %.0f m: %3.0f points, mean error %.3f mm, reported sigma %.3f/%.3f/%.3f mm, "
      "measured/reported %.3f/%.3f/%.3f; paper centroid short by %.2f mm\n",
      label, range, stats.mean_points, 1e3 * stats.mean_error.norm(),
      1e3 * std::sqrt(eigen.eigenvalues()(0)), 1e3 * std::sqrt(eigen.eigenvalues()(1)),
      1e3 * std::sqrt(eigen.eigenvalues()(2)), ratios(0), ratios(1), ratios(2),
      1e3 * stats.centroid_shortfall);
}

TEST(DetectorAccuracy, BiasCorrectedCentreIsUnbiasedAndItsCovarianceHonestAt1To3m) {
  // GIVEN the paper's 40 mm orange ball on a grey floor, rendered by the sim's depth camera
  // (640 x 480, D435-class depth noise, 1% holes) at 1, 2 and 3 m, 400 frames each, with
  // the ball and the aim jittered by up to 1 cm (random sub-pixel phase)
  // WHEN the default detector (robust cluster, ray shift) finds it
  // THEN the centre's mean error is < 2 mm and the measured spread matches the reported
  // covariance within 25% along each of its principal axes (along the ray and across);
  // the paper's plain centroid falls short along the viewing ray by the near-cap bias.
  sim::DepthCamera camera;
  const DetectorOptions options = options_for(camera);
  std::uint64_t seed = 100;
  for (const double range : {1.0, 2.0, 3.0}) {
    const AccuracyStats stats = run_accuracy(range, options, 400, seed++);
    ASSERT_EQ(stats.frames, 400);
    print_stats("centred", range, stats);
    EXPECT_LT(stats.mean_error.norm(), 2e-3) << "range " << range;
    const Eigen::Vector3d ratios = spread_ratios(stats);
    for (int k = 0; k < 3; ++k) {
      EXPECT_GT(ratios(k), 0.75) << "range " << range << " axis " << k;
      EXPECT_LT(ratios(k), 1.25) << "range " << range << " axis " << k;
    }
    // The paper's centroid after its 1-sigma fringe filter, which keeps the middle of the
    // cap: about 0.85 r = 17 mm short at 1 m, falling towards 2r/3 = 13.3 mm at 3 m as depth
    // noise takes over the standard deviation (measured 16.9, 14.8 and 13.8 mm).
    EXPECT_GT(stats.centroid_shortfall, 12e-3) << "range " << range;
    EXPECT_LT(stats.centroid_shortfall, 18e-3) << "range " << range;
  }
}

TEST(DetectorAccuracy, OffTheImageCentreTheCentreStaysUnbiasedAndTheCovarianceSafe) {
  // GIVEN the same ball about 17 deg off the optical axis
  // THEN the centre stays unbiased (each pixel's ray is weighted by its solid angle), the
  // spread along the ray matches within 25%, and across the ray the reported sigma is not
  // too small (the pixel-grid term is a fit; measured 0.73..0.99 of it here).
  sim::DepthCamera camera;
  const DetectorOptions options = options_for(camera);
  std::uint64_t seed = 200;
  for (const double range : {1.0, 2.0, 3.0}) {
    const AccuracyStats stats = run_accuracy(range, options, 400, seed++, 0.3 * range);
    ASSERT_EQ(stats.frames, 400);
    print_stats("off-axis", range, stats);
    EXPECT_LT(stats.mean_error.norm(), 2e-3) << "range " << range;
    const Eigen::Vector3d ratios = spread_ratios(stats);  // ascending: across, across, along
    EXPECT_GT(ratios(2), 0.75) << "range " << range;
    EXPECT_LT(ratios(2), 1.25) << "range " << range;
    EXPECT_LT(ratios(0), 1.25) << "range " << range;
    EXPECT_LT(ratios(1), 1.25) << "range " << range;
  }
}

TEST(DetectorAccuracy, WithoutTheFringeFilterThePlainCentroidIsTwoThirdsOfARadiusShort) {
  // The near-cap bias with every ball pixel kept: 2r/3 = 13.3 mm for pixel-uniform
  // sampling, plus about r^2 / 2D from perspective (NOTES.md); the centre stays unbiased.
  sim::DepthCamera camera;
  DetectorOptions options = options_for(camera);
  options.fringe_filter = false;
  const AccuracyStats stats = run_accuracy(2.0, options, 200, 7);
  std::printf("no fringe filter, 2 m: centroid short by %.2f mm, centre error %.3f mm\n",
              1e3 * stats.centroid_shortfall, 1e3 * stats.mean_error.norm());
  EXPECT_NEAR(stats.centroid_shortfall, 2.0 / 3.0 * 0.02 + 0.02 * 0.02 / 4.0, 0.5e-3);
  EXPECT_LT(stats.mean_error.norm(), 1e-3);
}

TEST(DetectorAccuracy, SphereFitOptionIsUnbiasedUpCloseButNoisierAcrossTheRayFarOut) {
  // Why kSphereFit is only used for a ball cut by the border: at 1 m it is as good as the ray
  // shift; at 3 m its error across the ray is several times the ray shift's.
  sim::DepthCamera camera;
  DetectorOptions fit = options_for(camera);
  fit.center = CenterMethod::kSphereFit;
  DetectorOptions shift = options_for(camera);
  shift.center = CenterMethod::kRayShift;
  const AccuracyStats near_fit = run_accuracy(1.0, fit, 200, 21);
  EXPECT_LT(near_fit.mean_error.norm(), 0.5e-3);
  const AccuracyStats far_fit = run_accuracy(3.0, fit, 200, 22);
  const AccuracyStats far_shift = run_accuracy(3.0, shift, 200, 22);
  const double across_fit = std::sqrt(far_fit.error_covariance.topLeftCorner<2, 2>().trace());
  const double across_shift = std::sqrt(far_shift.error_covariance.topLeftCorner<2, 2>().trace());
  std::printf("3 m, error across the ray (x, y): sphere fit %.2f mm, ray shift %.2f mm\n",
              1e3 * across_fit, 1e3 * across_shift);
  EXPECT_GT(across_fit, 3.0 * across_shift);
}

TEST(DetectorRobustness, TwentyStrayOrangePointsOneMetreAwayMoveNothing) {
  // GIVEN a rendered ball at 1, 2 and 3 m, and the same cloud plus 20 orange points 1 m away
  sim::DepthCamera camera;
  sim::Rng rng(31);
  ColoredCloud cloud;
  for (const double range : {1.0, 2.0, 3.0}) {
    const testing::BallShot shot = testing::ball_on_floor(range, rng, 0.0, 0.2 * range);
    camera.render(shot.scene, shot.T_world_camera, rng, cloud);
    Detector robust(options_for(camera));
    DetectorOptions paper_options = options_for(camera);
    paper_options.outliers = OutlierRejection::kPaper;
    Detector paper(paper_options);
    const Detection clean = robust.detect(cloud);
    const Detection paper_clean = paper.detect(cloud);
    ASSERT_EQ(testing::add_stray_points(camera, shot.center_camera, 20, 1.0, cloud), 20);
    // WHEN detecting with strays
    const Detection stray = robust.detect(cloud);
    const Detection paper_stray = paper.detect(cloud);
    // THEN the robust result moves by less than 5 mm (not at all: the cluster is the same).
    // The paper's filter drops these strays too (they inflate s, and lie far beyond it),
    // but its centroid still moves: the inflated s no longer trims the ball's own fringe
    // (measured 3.5, 2.3 and 2.9 mm at 1, 2 and 3 m).
    ASSERT_TRUE(clean.found());
    ASSERT_TRUE(stray.found());
    EXPECT_EQ(stray.color_points, clean.color_points + 20);
    EXPECT_EQ(stray.cluster_points, clean.cluster_points);
    EXPECT_LT((stray.center_camera - clean.center_camera).norm(), 5e-3);
    EXPECT_LT((stray.centroid_camera - clean.centroid_camera).norm(), 5e-3);
    EXPECT_LT(stray.confidence, clean.confidence);
    const double paper_shift = (paper_stray.centroid_camera - paper_clean.centroid_camera).norm();
    std::printf(
        "range %.0f m: %zu ball points; paper's centroid moved by %.1f mm, robust by %.3f mm\n",
        range, clean.cluster_points, 1e3 * paper_shift,
        1e3 * (stray.centroid_camera - clean.centroid_camera).norm());
    EXPECT_EQ(stray.center_camera, clean.center_camera);
    EXPECT_GT(paper_shift, 1e-3) << "range " << range;
  }
}

TEST(DetectorRobustness, BallPartlyOutsideTheImage) {
  // GIVEN a ball at 1 m whose centre lies on the image's left edge (about half of it visible)
  sim::DepthCamera camera;
  const double range = 1.0;
  sim::Rng rng(41);
  ColoredCloud cloud;
  DetectorOptions shift_options = options_for(camera);
  shift_options.center = CenterMethod::kRayShift;
  Detector automatic(options_for(camera));
  Detector shift(shift_options);
  double worst_auto = 0.0;
  double mean_shift_error = 0.0;
  const int frames = 50;
  for (int i = 0; i < frames; ++i) {
    testing::BallShot shot = testing::ball_on_floor(range, rng, 0.005, 0.0);
    // Turn the camera about its y axis so the ball's centre projects onto u = 0, the left edge.
    const double angle = std::atan2(shot.center_camera.x(), shot.center_camera.z()) +
                         std::atan(camera.intrinsics().cx() / camera.intrinsics().fx());
    shot.T_world_camera = shot.T_world_camera * Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitY());
    shot.center_camera = shot.T_world_camera.inverse() * shot.scene.ball.p_world;
    camera.render(shot.scene, shot.T_world_camera, rng, cloud);
    // WHEN detecting
    const Detection a = automatic.detect(cloud);
    const Detection s = shift.detect(cloud);
    // THEN it is found, flagged as touching the border with a confidence near the visible
    // fraction, and the default (sphere fit for a cut ball) stays within 1 mm while the
    // ray shift's mean ray is pulled towards the visible half.
    ASSERT_TRUE(a.found()) << i;
    EXPECT_TRUE(a.touches_border);
    EXPECT_GT(a.confidence, 0.35);
    EXPECT_LT(a.confidence, 0.65);
    worst_auto = std::max(worst_auto, (a.center_camera - shot.center_camera).norm());
    mean_shift_error += (s.center_camera - shot.center_camera).norm() / frames;
    const Eigen::Vector3d e = a.center_camera - shot.center_camera;
    EXPECT_LT(e.dot(a.covariance_camera.ldlt().solve(e)), 16.3);  // 99.9% of chi2(3)
  }
  std::printf("half outside at 1 m: default worst error %.2f mm, ray shift mean error %.2f mm\n",
              1e3 * worst_auto, 1e3 * mean_shift_error);
  EXPECT_LT(worst_auto, 1e-3);
  EXPECT_GT(mean_shift_error, 3e-3);
}

TEST(DetectorRobustness, TooFewPointsIsNotAFind) {
  sim::DepthCamera camera;
  sim::Rng rng(51);
  const testing::BallShot shot = testing::ball_on_floor(6.0, rng);
  ColoredCloud cloud;
  camera.render(shot.scene, shot.T_world_camera, rng, cloud);
  DetectorOptions options = options_for(camera);
  const Detection far = Detector(options).detect(cloud);
  ASSERT_TRUE(far.found());  // about 10 pixels at 6 m
  options.min_points = far.cluster_points + 1;
  const Detection strict = Detector(options).detect(cloud);
  EXPECT_EQ(strict.status, DetectionStatus::kTooFewPoints);
  EXPECT_EQ(strict.cluster_points, far.cluster_points);
  expect_all_zero(strict);
}

TEST(DetectorColour, HsvModeFindsAShadowedBallTheRgbBoxMisses) {
  sim::DepthCamera camera;
  sim::Rng rng(61);
  testing::BallShot shot = testing::ball_on_floor(1.5, rng);
  shot.scene.ball.colour = {180, 70, 28};  // the paper's orange at 70% brightness
  ColoredCloud cloud;
  camera.render(shot.scene, shot.T_world_camera, rng, cloud);
  DetectorOptions options = options_for(camera);
  EXPECT_EQ(Detector(options).detect(cloud).status, DetectionStatus::kNotFound);
  options.color_space = detection::ColorSpace::kHsv;
  const Detection hsv = Detector(options).detect(cloud);
  ASSERT_TRUE(hsv.found());
  EXPECT_VEC_NEAR(hsv.center_camera, shot.center_camera, 2e-3);
}

TEST(DetectionToWorld, RotatesPositionAndCovarianceThroughTheCameraMount) {
  Detection d;
  d.status = DetectionStatus::kFound;
  d.center_camera = Eigen::Vector3d(0.1, -0.2, 2.0);
  d.centroid_camera = Eigen::Vector3d(0.1, -0.2, 1.98);
  d.covariance_camera = Eigen::Vector3d(1e-6, 4e-6, 9e-6).asDiagonal();
  // Body 1 m up, yawed 90 deg; camera forward-looking (optical z = body x, x = -body y).
  Eigen::Isometry3d T_world_body = Eigen::Isometry3d::Identity();
  T_world_body.translate(Eigen::Vector3d(0, 0, 1));
  T_world_body.rotate(Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitZ()));
  const Eigen::Isometry3d T_body_camera = sim::DepthCameraOptions::forward_mount(0.0);
  const auto m = detection::to_world_measurement(d, T_world_body, T_body_camera, 1.25);
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(m->t_s, 1.25);
  // Camera z (2 m forward) -> body x -> world y; camera x (right) -> body -y -> world +x;
  // camera y (down) -> world -z.
  EXPECT_VEC_NEAR(m->p_world, Eigen::Vector3d(0.1, 2.0, 1.2), 1e-12);
  EXPECT_VEC_NEAR(m->R.diagonal(), Eigen::Vector3d(1e-6, 9e-6, 4e-6), 1e-18);
  const auto centroid = detection::to_world_measurement(d, T_world_body * T_body_camera, 1.25,
                                                        detection::DetectionPoint::kCentroid);
  ASSERT_TRUE(centroid.has_value());
  EXPECT_NEAR(centroid->p_world.y(), 1.98, 1e-12);
  EXPECT_FALSE(detection::to_world_measurement(Detection{}, T_world_body, T_body_camera, 0.0));
}

TEST(DetectionToWorld, RenderedBallLandsOnItsWorldPosition) {
  sim::DepthCamera camera;
  sim::Rng rng(71);
  const testing::BallShot shot = testing::ball_on_floor(2.0, rng, 0.0, 0.3);
  ColoredCloud cloud;
  camera.render(shot.scene, shot.T_world_camera, rng, cloud);
  const Detection d = Detector(options_for(camera)).detect(cloud);
  const auto m = detection::to_world_measurement(d, shot.T_world_camera, 0.0);
  ASSERT_TRUE(m.has_value());
  const Eigen::Vector3d e = m->p_world - shot.scene.ball.p_world;
  EXPECT_LT(e.dot(m->R.ldlt().solve(e)), 16.3);  // 99.9% of chi2(3)
  EXPECT_LT(e.norm(), 5e-3);
}

TEST(Detector, NoAllocationInSteadyState) {
  sim::DepthCamera camera;
  sim::Rng rng(81);
  ColoredCloud cloud;
  const testing::BallShot shot = testing::ball_on_floor(0.5, rng);  // about 1500 ball points
  camera.render(shot.scene, shot.T_world_camera, rng, cloud);
  testing::add_stray_points(camera, shot.center_camera, 20, 1.0, cloud);
  for (const CenterMethod method :
       {CenterMethod::kAuto, CenterMethod::kRayShift, CenterMethod::kSphereFit}) {
    DetectorOptions options = options_for(camera);
    options.center = method;
    Detector detector(options);
    ASSERT_TRUE(detector.detect(cloud).found());  // grows the buffers
    g_allocations = 0;
    g_count_allocations = true;
    const Detection again = detector.detect(cloud);
    g_count_allocations = false;
    EXPECT_TRUE(again.found());
    EXPECT_EQ(g_allocations.load(), 0) << detection::to_string(method);
  }
}

}  // namespace
}  // namespace intercept
