// The simulated depth camera: projection, range and FOV limits, the stereo depth noise, dropouts,
// the fast normal table, determinism, and the agreement of the rendered and measurement modes.

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <iostream>
#include <numbers>
#include <vector>

#include "intercept/prediction/error.hpp"
#include "intercept/sim/depth_camera.hpp"
#include "intercept/testing/matchers.hpp"
#include "intercept/testing/statistics.hpp"

namespace intercept::sim {
namespace {

using detection::ColoredCloud;
using detection::ColoredPoint;

// The camera of the default mount on a level body at `p_world_body`, facing world +x
// (optical z = world x, optical x = world -y, optical y = world -z).
Eigen::Isometry3d level_camera(const DepthCamera& camera, const Eigen::Vector3d& p_world_body) {
  return camera.world_camera_pose(p_world_body, Eigen::Quaterniond::Identity());
}

Eigen::Vector3d to_world(const Eigen::Isometry3d& T_world_camera, const Eigen::Vector3d& p_camera) {
  return T_world_camera * p_camera;
}

bool is_valid(const ColoredPoint& p) { return std::isfinite(p.z); }

bool has_colour(const ColoredPoint& p, Rgb c) { return p.r == c.r && p.g == c.g && p.b == c.b; }

struct BallPixels {
  std::vector<int> columns;
  std::vector<int> rows;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  // plain centroid of the ball's points
  int count() const { return static_cast<int>(columns.size()); }
};

BallPixels ball_pixels(const ColoredCloud& cloud, Rgb colour) {
  BallPixels out;
  for (std::size_t j = 0; j < cloud.height; ++j) {
    for (std::size_t i = 0; i < cloud.width; ++i) {
      const ColoredPoint& p = cloud.points[j * cloud.width + i];
      if (!is_valid(p) || !has_colour(p, colour)) continue;
      out.columns.push_back(static_cast<int>(i));
      out.rows.push_back(static_cast<int>(j));
      out.centroid += Eigen::Vector3d(p.x, p.y, p.z);
    }
  }
  if (out.count() > 0) out.centroid /= out.count();
  return out;
}

Scene scene_without_ground() {
  Scene scene;
  scene.has_ground = false;
  scene.ball.present = false;
  return scene;
}

TEST(DepthCameraOptions, DefaultsAreThePaperCameraOnAForwardMount) {
  const DepthCameraOptions options;
  EXPECT_EQ(options.intrinsics.width, 640);
  EXPECT_EQ(options.intrinsics.height, 480);
  EXPECT_NEAR(options.intrinsics.fx(), 320.0 / std::tan(0.5235), 1e-9);
  EXPECT_NEAR(options.intrinsics.fx(), 554.383, 0.001);
  EXPECT_DOUBLE_EQ(options.noise.focal_px, options.intrinsics.fx());
  EXPECT_DOUBLE_EQ(options.noise.baseline_m, 0.05);
  EXPECT_DOUBLE_EQ(options.noise.subpixel_px, 0.08);
  EXPECT_DOUBLE_EQ(options.rate_hz, 30.0);
  EXPECT_DOUBLE_EQ(options.min_range_m, 0.2);
  EXPECT_DOUBLE_EQ(options.max_range_m, 10.0);
  const Eigen::Matrix3d R = options.T_body_camera.linear();
  EXPECT_VEC_NEAR(R * Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX(), 1e-15);
  EXPECT_VEC_NEAR(R * Eigen::Vector3d::UnitX(), -Eigen::Vector3d::UnitY(), 1e-15);
  EXPECT_VEC_NEAR(R * Eigen::Vector3d::UnitY(), -Eigen::Vector3d::UnitZ(), 1e-15);
  EXPECT_VEC_NEAR(options.T_body_camera.translation(), Eigen::Vector3d(0.1, 0.0, 0.0), 1e-15);
  EXPECT_NO_THROW(options.validate());
  EXPECT_EQ(parse_camera_mode("measurement"), CameraMode::kMeasurement);
  EXPECT_EQ(parse_camera_mode(camera_mode_name(CameraMode::kRendered)), CameraMode::kRendered);
  EXPECT_FALSE(parse_camera_mode("gazebo").has_value());
}

TEST(DepthCameraOptions, ValidateNamesTheBadField) {
  auto expect_error = [](const DepthCameraOptions& options, const std::string& field) {
    try {
      options.validate();
      ADD_FAILURE() << "no error for " << field;
    } catch (const Error& error) {
      EXPECT_NE(std::string(error.what()).find(field), std::string::npos) << error.what();
    }
  };
  DepthCameraOptions options;
  options.intrinsics.width = 0;
  expect_error(options, "intrinsics.width");
  options = DepthCameraOptions{};
  options.intrinsics.hfov_rad = 3.2;
  expect_error(options, "intrinsics.hfov_rad");
  options = DepthCameraOptions{};
  options.max_range_m = 0.1;
  expect_error(options, "max_range_m");
  options = DepthCameraOptions{};
  options.dropout_probability = 1.0;
  expect_error(options, "dropout_probability");
  options = DepthCameraOptions{};
  options.rate_hz = 0.0;
  expect_error(options, "rate_hz");
  options = DepthCameraOptions{};
  options.latency_s = -0.01;
  expect_error(options, "latency_s");
  options = DepthCameraOptions{};
  options.T_body_camera.linear() *= 2.0;
  expect_error(options, "T_body_camera");
  options = DepthCameraOptions{};
  options.intrinsics.width = 848;  // focal length changes, the noise model's does not
  expect_error(options, "noise.focal_px");
  EXPECT_NO_THROW(DepthCamera(DepthCameraOptions::for_intrinsics(options.intrinsics)));
  EXPECT_THROW(DepthCamera{options}, Error);
}

TEST(DepthCamera, ProjectsKnownPointsAndInvertsItsRays) {
  const DepthCamera camera;
  const double f = camera.intrinsics().fx();
  const auto pixel = camera.project({0.3, -0.2, 2.0});
  ASSERT_TRUE(pixel.has_value());
  EXPECT_VEC_NEAR(*pixel, Eigen::Vector2d(320.0 + 0.15 * f, 240.0 - 0.1 * f), 1e-9);
  EXPECT_VEC_NEAR(2.0 * camera.ray(*pixel), Eigen::Vector3d(0.3, -0.2, 2.0), 1e-12);
  EXPECT_VEC_NEAR(camera.pixel_ray(0, 0), Eigen::Vector3d(-319.5 / f, -239.5 / f, 1.0), 1e-12);
  // The optical axis passes through the image centre, a pixel corner.
  EXPECT_VEC_NEAR(*camera.project({0.0, 0.0, 1.0}), Eigen::Vector2d(320.0, 240.0), 1e-12);
  EXPECT_FALSE(camera.project({0.0, 0.0, -1.0}).has_value());  // behind
  EXPECT_FALSE(camera.project({0.6, 0.0, 1.0}).has_value());   // x/z > tan(hfov/2) = 0.577
  EXPECT_FALSE(camera.project({0.0, 0.45, 1.0}).has_value());  // y/z > 240/f = 0.433
  EXPECT_TRUE(camera.project({0.57, 0.43, 1.0}).has_value());
}

TEST(DepthCamera, RenderedBallLandsOnItsProjectedPixels) {
  // GIVEN the default camera on a level body at 2 m and balls at known camera-frame positions
  DepthCamera camera;
  const Eigen::Isometry3d T_world_camera = level_camera(camera, {0.0, 0.0, 2.0});
  const double f = camera.intrinsics().fx();
  Rng rng(7);
  ColoredCloud cloud;
  for (const Eigen::Vector3d& c :
       {Eigen::Vector3d(0.0, 0.0, 2.0), Eigen::Vector3d(0.3, -0.2, 2.0),
        Eigen::Vector3d(-0.9, 0.5, 3.0), Eigen::Vector3d(0.05, 0.1, 0.6)}) {
    Scene scene;
    scene.ball.p_world = to_world(T_world_camera, c);
    // WHEN it renders a frame
    ASSERT_EQ(camera.render(scene, T_world_camera, rng, cloud), RenderStatus::kOk);
    // THEN the ball's pixels form a disk around the projected centre, of the projected size
    const BallPixels ball = ball_pixels(cloud, scene.ball.colour);
    const auto centre = camera.project(c);
    ASSERT_TRUE(centre.has_value());
    const double radius_px = f * scene.ball.radius_m / c.z();
    ASSERT_GT(ball.count(), 0);
    EXPECT_NEAR(ball.count(), std::numbers::pi * radius_px * radius_px,
                0.12 * std::numbers::pi * radius_px * radius_px);
    Eigen::Vector2d mean_pixel = Eigen::Vector2d::Zero();
    for (int k = 0; k < ball.count(); ++k) {
      const Eigen::Vector2d pixel_centre(ball.columns[k] + 0.5, ball.rows[k] + 0.5);
      mean_pixel += pixel_centre;
      EXPECT_LE((pixel_centre - *centre).norm(), radius_px * 1.05 + 0.01);
      // and every point lies on its own pixel's ray (the noise is along the ray)
      const ColoredPoint& p = cloud.points[ball.rows[k] * cloud.width + ball.columns[k]];
      const auto projected = camera.project(Eigen::Vector3d(p.x, p.y, p.z));
      ASSERT_TRUE(projected.has_value());
      EXPECT_VEC_NEAR(*projected, pixel_centre, 1e-3);
    }
    mean_pixel /= ball.count();
    EXPECT_VEC_NEAR(mean_pixel, *centre, 0.5);
    // and measure() counts the same pixels (before dropouts) around the same centroid
    const CapMeasurement measured = camera.measure(scene, T_world_camera, rng);
    ASSERT_EQ(measured.status, CapStatus::kVisible);
    EXPECT_VEC_NEAR(measured.pixel, mean_pixel, 0.5);
    EXPECT_NEAR(measured.pixel_count, ball.count(), 0.05 * ball.count() + 3);
    EXPECT_VEC_NEAR(measured.center_camera, c, 1e-12);
  }
}

TEST(DepthCamera, BodyPoseAndMountPlaceTheImage) {
  // GIVEN a body at 2 m yawed by 90 degrees (facing world +y; its right is world +x)
  const DepthCamera camera;
  const Eigen::Quaterniond yaw90(Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitZ()));
  const Eigen::Isometry3d T_world_camera = camera.world_camera_pose({0.0, 0.0, 2.0}, yaw90);
  // THEN the camera sits 0.1 m ahead of the body and a ball straight ahead is at the image centre
  EXPECT_VEC_NEAR(T_world_camera.translation(), Eigen::Vector3d(0.0, 0.1, 2.0), 1e-12);
  const Eigen::Isometry3d T_camera_world = T_world_camera.inverse();
  EXPECT_VEC_NEAR(*camera.project(T_camera_world * Eigen::Vector3d(0.0, 3.1, 2.0)),
                  Eigen::Vector2d(320.0, 240.0), 1e-9);
  // and a ball to the body's right and above shows right of and above the centre
  const auto right_up = camera.project(T_camera_world * Eigen::Vector3d(0.5, 3.1, 2.4));
  ASSERT_TRUE(right_up.has_value());
  EXPECT_GT(right_up->x(), 320.0 + 50.0);
  EXPECT_LT(right_up->y(), 240.0 - 50.0);
  // and a pitched-down body (nose down 20 deg) moves a fixed ball up in the image
  const Eigen::Quaterniond pitch_down(Eigen::AngleAxisd(0.35, Eigen::Vector3d::UnitY()));
  const Eigen::Vector3d ball(3.1, 0.0, 2.0);
  const auto level =
      camera.project(camera.world_camera_pose({0, 0, 2}, {1, 0, 0, 0}).inverse() * ball);
  const auto pitched =
      camera.project(camera.world_camera_pose({0, 0, 2}, pitch_down).inverse() * ball);
  ASSERT_TRUE(level.has_value() && pitched.has_value());
  EXPECT_LT(pitched->y(), level->y() - 100.0);
}

TEST(DepthCamera, PointsOutsideTheFovOrRangeAreAbsent) {
  DepthCamera camera;
  const Eigen::Isometry3d T_world_camera = level_camera(camera, {0.0, 0.0, 2.0});
  Rng rng(3);
  ColoredCloud cloud;
  const Rgb orange = SceneBall{}.colour;

  // GIVEN only the ground, 2.0 m below the camera's optical centre (at body height 2 m)
  Scene ground;
  ground.ball.present = false;
  camera.render(ground, T_world_camera, rng, cloud);
  // THEN the sky rows are NaN, rows seeing the ground nearer than 10 m are valid (up to
  // dropouts), and rows seeing it farther than 10 m (y/z < 0.2) are NaN
  const double f = camera.intrinsics().fx();
  std::size_t sky_valid = 0;
  std::size_t far_valid = 0;
  std::size_t near_valid = 0;
  std::size_t near_total = 0;
  for (std::size_t j = 0; j < cloud.height; ++j) {
    const double y = (j + 0.5 - 240.0) / f;
    for (std::size_t i = 0; i < cloud.width; ++i) {
      const bool valid = is_valid(cloud.points[j * cloud.width + i]);
      if (y < 0.0) sky_valid += valid;
      if (y > 0.0 && y < 0.195) far_valid += valid;
      if (y > 0.205) {
        ++near_total;
        near_valid += valid;
      }
    }
  }
  EXPECT_EQ(sky_valid, 0u);
  EXPECT_EQ(far_valid, 0u);
  EXPECT_GT(near_valid, 0.97 * near_total);

  // GIVEN a ball outside the horizontal FOV, one beyond max range, one nearer than min range
  for (const Eigen::Vector3d& c : {Eigen::Vector3d(1.4, 0.0, 2.0), Eigen::Vector3d(0.0, 0.0, 12.0),
                                   Eigen::Vector3d(0.0, 0.0, 0.15)}) {
    Scene scene = scene_without_ground();
    scene.ball.present = true;
    scene.ball.p_world = to_world(T_world_camera, c);
    camera.render(scene, T_world_camera, rng, cloud);
    // THEN no ball point is in the cloud, and measure() says why
    EXPECT_EQ(ball_pixels(cloud, orange).count(), 0) << c.transpose();
    const CapStatus status = camera.measure(scene, T_world_camera, rng).status;
    EXPECT_EQ(status, c.x() > 1.0 ? CapStatus::kOutsideImage : CapStatus::kOutOfRange);
  }

  // GIVEN a wall facing the camera at 11 m or at 0.15 m: THEN every pixel is NaN
  for (const double distance : {11.0, 0.15}) {
    Scene scene = scene_without_ground();
    scene.walls.push_back(ScenePlane::vertical_wall(to_world(T_world_camera, {0.0, 0.0, distance}),
                                                    {-1.0, 0.0, 0.0}));
    camera.render(scene, T_world_camera, rng, cloud);
    EXPECT_TRUE(std::none_of(cloud.points.begin(), cloud.points.end(), is_valid)) << distance;
    EXPECT_EQ(cloud.points.size(), 640u * 480u);
  }
}

// A wall perpendicular to the optical axis at `distance`: the depth errors of its pixels.
std::vector<double> wall_depth_errors(DepthCamera& camera, double distance, std::uint64_t seed,
                                      std::size_t* nan_count) {
  const Eigen::Isometry3d T_world_camera = level_camera(camera, {0.0, 0.0, 2.0});
  Scene scene = scene_without_ground();
  scene.walls.push_back(
      ScenePlane::vertical_wall(to_world(T_world_camera, {0.0, 0.0, distance}), {1.0, 0.0, 0.0}));
  Rng rng(seed);
  ColoredCloud cloud;
  camera.render(scene, T_world_camera, rng, cloud);
  std::vector<double> errors;
  *nan_count = 0;
  for (const ColoredPoint& p : cloud.points) {
    if (is_valid(p)) {
      errors.push_back(p.z - distance);
    } else {
      ++*nan_count;
    }
  }
  return errors;
}

TEST(DepthCamera, DepthNoiseMatchesTheStereoModelAt1To3m) {
  DepthCamera camera;
  for (const double distance : {1.0, 2.0, 3.0}) {
    // GIVEN a wall perpendicular to the optical axis; WHEN one frame is rendered
    std::size_t nan_count = 0;
    const std::vector<double> errors = wall_depth_errors(camera, distance, 11, &nan_count);
    // THEN the depth errors have mean 0 and sigma_z(z) = z^2 subpixel / (f baseline)
    const double model = camera.options().noise.sigma_z(distance);
    const double measured = testing::standard_deviation(errors);
    std::cout << "[ measured ] depth noise at " << distance << " m: " << measured * 1e3
              << " mm, model " << model * 1e3 << " mm, ratio " << measured / model << " over "
              << errors.size() << " pixels\n";
    EXPECT_NEAR(measured / model, 1.0, 0.10);
    EXPECT_NEAR(testing::mean(errors), 0.0, 0.02 * model);
    EXPECT_GT(errors.size(), 290000u);
  }
}

TEST(DepthCamera, DropoutFractionMatches) {
  for (const double p : {0.0, 0.05, 0.2}) {
    DepthCameraOptions options;
    options.dropout_probability = p;
    DepthCamera camera(options);
    std::size_t nan_count = 0;
    wall_depth_errors(camera, 2.0, 5, &nan_count);
    const double fraction = static_cast<double>(nan_count) / (640.0 * 480.0);
    std::cout << "[ measured ] dropout " << p << ": NaN fraction " << fraction << "\n";
    // 5 binomial standard deviations (0.002 at p = 0.05)
    EXPECT_NEAR(fraction, p, 5.0 * std::sqrt(p * (1.0 - p) / (640.0 * 480.0)) + 1e-12);
  }
}

TEST(DepthCameraNormalTable, HasStandardNormalMoments) {
  const auto& table = NormalTable::values();
  // The table itself: increasing, symmetric, variance exactly 1, tails at about 3.55.
  double sum = 0.0;
  double sum_sq = 0.0;
  for (std::uint32_t k = 0; k < NormalTable::kSize; ++k) {
    if (k > 0) {
      EXPECT_LT(table[k - 1], table[k]);
    }
    EXPECT_EQ(table[k], -table[NormalTable::kSize - 1 - k]);
    sum += table[k];
    sum_sq += double{table[k]} * table[k];
  }
  EXPECT_NEAR(sum, 0.0, 1e-9);
  EXPECT_NEAR(sum_sq / NormalTable::kSize, 1.0, 1e-6);
  EXPECT_NEAR(table.back(), 3.669, 0.001);  // Phi^-1(1 - 2^-13), rescaled
  // Draws indexed by random bits: moments and the one-sigma mass of a standard normal.
  Rng rng(99);
  const int n = 1000000;
  double m1 = 0.0, m2 = 0.0, m4 = 0.0, within_one = 0.0;
  for (int k = 0; k < n; ++k) {
    const double x = NormalTable::sample(rng.next());
    m1 += x;
    m2 += x * x;
    m4 += x * x * x * x;
    within_one += std::abs(x) < 1.0;
  }
  m1 /= n;
  m2 /= n;
  m4 /= n;
  within_one /= n;
  std::cout << "[ measured ] normal table over 1e6 draws: mean " << m1 << ", std " << std::sqrt(m2)
            << ", kurtosis " << m4 / (m2 * m2) << ", P(|x| < 1) " << within_one << "\n";
  EXPECT_NEAR(m1, 0.0, 0.005);  // 5 standard errors
  EXPECT_NEAR(std::sqrt(m2), 1.0, 0.004);
  EXPECT_NEAR(m4 / (m2 * m2), 3.0, 0.06);
  EXPECT_NEAR(within_one, 0.682689, 0.0025);
}

// The two modes' centroid error (centroid - true centre, camera frame) over `frames` frames,
// the ball at camera-frame depth `depth` and ray (x/z, y/z) = `ray_xy`, with its sub-pixel
// position drawn uniformly per frame so the pixel quantisation averages out.
struct ModeErrors {
  std::vector<Eigen::Vector3d> rendered;
  std::vector<Eigen::Vector3d> measured;
};

ModeErrors mode_errors(double depth, const Eigen::Vector2d& ray_xy, int frames) {
  DepthCamera camera;
  const Eigen::Isometry3d T_world_camera = level_camera(camera, {0.0, 0.0, 2.0});
  const double pixel_m = depth / camera.intrinsics().fx();
  Rng placement(2024);
  Rng render_rng(1);
  Rng measure_rng(2);
  ColoredCloud cloud;
  ModeErrors out;
  for (int k = 0; k < frames; ++k) {
    const Eigen::Vector3d c(depth * ray_xy.x() + placement.uniform(-0.5, 0.5) * pixel_m,
                            depth * ray_xy.y() + placement.uniform(-0.5, 0.5) * pixel_m, depth);
    Scene scene;
    scene.ball.p_world = to_world(T_world_camera, c);
    camera.render(scene, T_world_camera, render_rng, cloud);
    const BallPixels ball = ball_pixels(cloud, scene.ball.colour);
    const CapMeasurement measured = camera.measure(scene, T_world_camera, measure_rng);
    if (ball.count() > 0) out.rendered.push_back(ball.centroid - c);
    if (measured.visible()) out.measured.push_back(measured.centroid_camera - c);
  }
  return out;
}

void expect_modes_agree(double depth, const Eigen::Vector2d& ray_xy) {
  // GIVEN 200 frames of the ball at `depth`; WHEN both modes observe each
  const int frames = 200;
  const ModeErrors errors = mode_errors(depth, ray_xy, frames);
  ASSERT_EQ(errors.rendered.size(), static_cast<std::size_t>(frames));
  ASSERT_EQ(errors.measured.size(), static_cast<std::size_t>(frames));
  // THEN per camera-frame component, means agree within 20% of the rendered mean, or of the
  // rendered standard deviation where that is larger (a mean near 0), and the standard
  // deviations within 20%
  const char* axes = "xyz";
  for (int axis = 0; axis < 3; ++axis) {
    std::vector<double> rendered, measured;
    for (const auto& e : errors.rendered) rendered.push_back(e[axis]);
    for (const auto& e : errors.measured) measured.push_back(e[axis]);
    const double mean_r = testing::mean(rendered);
    const double mean_m = testing::mean(measured);
    const double std_r = testing::standard_deviation(rendered);
    const double std_m = testing::standard_deviation(measured);
    std::cout << "[ measured ] modes at " << depth << " m, ray (" << ray_xy.transpose() << "), "
              << axes[axis] << ": mean rendered " << mean_r * 1e3 << " mm, measurement "
              << mean_m * 1e3 << " mm; std rendered " << std_r * 1e3 << " mm, measurement "
              << std_m * 1e3 << " mm (ratio " << std_m / std_r << ")\n";
    EXPECT_LE(std::abs(mean_m - mean_r), 0.2 * std::max(std::abs(mean_r), std_r))
        << axes[axis] << " at " << depth << " m";
    EXPECT_NEAR(std_m / std_r, 1.0, 0.2) << axes[axis] << " at " << depth << " m";
  }
}

TEST(DepthCameraModes, CentroidErrorsAgreeAt1m) { expect_modes_agree(1.0, {0.0, 0.0}); }
TEST(DepthCameraModes, CentroidErrorsAgreeAt2m) { expect_modes_agree(2.0, {0.0, 0.0}); }
TEST(DepthCameraModes, CentroidErrorsAgreeAt4m) { expect_modes_agree(4.0, {0.0, 0.0}); }
TEST(DepthCameraModes, CentroidErrorsAgreeOffAxisAt2m) { expect_modes_agree(2.0, {0.4, -0.3}); }

TEST(DepthCameraModes, CapCentroidLiesShortOfTheCentreByAbout2rOver3) {
  // GIVEN a ball on the optical axis at 1 m; THEN the expected centroid is 2r/3 + r^2/(2D)
  // short of its centre (image-uniform sampling of the visible cap)
  DepthCameraOptions options;
  options.dropout_probability = 0.0;
  const DepthCamera camera(options);
  const Eigen::Isometry3d T_world_camera = level_camera(camera, {0.0, 0.0, 2.0});
  Scene scene;
  scene.ball.p_world = to_world(T_world_camera, {0.0, 0.0, 1.0});
  Rng rng(4);
  const CapMeasurement m = camera.measure(scene, T_world_camera, rng);
  ASSERT_EQ(m.status, CapStatus::kVisible);
  const double r = scene.ball.radius_m;
  EXPECT_NEAR(1.0 - m.expected_centroid_camera.z(), 2.0 * r / 3.0 + r * r / 2.0, 2e-5);
  EXPECT_NEAR(m.expected_centroid_camera.head<2>().norm(), 0.0, 1e-4);  // pixel grid only
  EXPECT_GT(m.covariance(2, 2), 0.0);
  EXPECT_NEAR(m.pixel_count, std::numbers::pi * std::pow(camera.intrinsics().fx() * r, 2), 20.0);
}

TEST(DepthCamera, MeasureReportsClippedAndOccludedBalls) {
  DepthCameraOptions options;
  options.dropout_probability = 0.0;
  DepthCamera camera(options);
  const Eigen::Isometry3d T_world_camera = level_camera(camera, {0.0, 0.0, 2.0});
  Rng rng(8);
  ColoredCloud cloud;
  const double f = camera.intrinsics().fx();
  // GIVEN a ball at 1 m whose centre projects onto the image's right edge
  Scene scene;
  scene.ball.p_world = to_world(T_world_camera, {319.9 / f, 0.0, 1.0});
  camera.render(scene, T_world_camera, rng, cloud);
  const BallPixels rendered = ball_pixels(cloud, scene.ball.colour);
  const CapMeasurement clipped = camera.measure(scene, T_world_camera, rng);
  // THEN it is clipped: about half its pixels, the same ones the rendered mode shows
  EXPECT_EQ(clipped.status, CapStatus::kClipped);
  EXPECT_EQ(clipped.pixel_count, rendered.count());
  // (an ellipse at 30 degrees off-axis: semi-axes f r / cos(psi) and f r)
  const double cos_psi = 1.0 / std::hypot(1.0, 319.9 / f);
  EXPECT_NEAR(clipped.pixel_count, 0.5 * std::numbers::pi * std::pow(f * 0.02, 2) / cos_psi, 8.0);
  EXPECT_NEAR(clipped.centroid_camera.x(), rendered.centroid.x(), 1e-3);
  EXPECT_LT(clipped.pixel.x(), 640.0);

  // GIVEN a wall between the camera and a ball straight ahead
  scene.ball.p_world = to_world(T_world_camera, {0.0, 0.0, 3.0});
  scene.walls.push_back(
      ScenePlane::vertical_wall(to_world(T_world_camera, {0.0, 0.0, 2.0}), {1.0, 0.0, 0.0}));
  // THEN measure() reports it occluded and the rendered cloud has no ball point
  EXPECT_EQ(camera.measure(scene, T_world_camera, rng).status, CapStatus::kOccluded);
  camera.render(scene, T_world_camera, rng, cloud);
  EXPECT_EQ(ball_pixels(cloud, scene.ball.colour).count(), 0);
  EXPECT_GT(ball_pixels(cloud, scene.walls[0].colour).count(), 300000);
}

TEST(DepthCamera, SameSeedGivesIdenticalBytesDifferentSeedsDiffer) {
  DepthCamera camera;
  const Eigen::Isometry3d T_world_camera = level_camera(camera, {0.0, 0.0, 2.0});
  Scene scene;
  scene.ball.p_world = to_world(T_world_camera, {0.1, 0.05, 1.5});
  scene.walls.push_back(
      ScenePlane::vertical_wall(to_world(T_world_camera, {0.0, 0.0, 6.0}), {1.0, 0.0, 0.0}));
  auto frame = [&](std::uint64_t seed) {
    Rng rng(seed);
    ColoredCloud cloud;
    camera.render(scene, T_world_camera, rng, cloud);
    camera.render(scene, T_world_camera, rng, cloud);  // second frame of the stream
    return cloud;
  };
  const ColoredCloud a = frame(42);
  const ColoredCloud b = frame(42);
  const ColoredCloud c = frame(43);
  ASSERT_EQ(a.points.size(), b.points.size());
  EXPECT_EQ(std::memcmp(a.points.data(), b.points.data(), a.points.size() * sizeof(ColoredPoint)),
            0);
  EXPECT_NE(std::memcmp(a.points.data(), c.points.data(), a.points.size() * sizeof(ColoredPoint)),
            0);
  Rng m1(5), m2(5), m3(6);
  EXPECT_EQ(camera.measure(scene, T_world_camera, m1).centroid_camera,
            camera.measure(scene, T_world_camera, m2).centroid_camera);
  EXPECT_NE(camera.measure(scene, T_world_camera, m1).centroid_camera,
            camera.measure(scene, T_world_camera, m3).centroid_camera);
}

TEST(DepthCamera, KeepsItsCloudAfterTheFirstFrame) {
  DepthCamera camera;
  const Eigen::Isometry3d T_world_camera = level_camera(camera, {0.0, 0.0, 2.0});
  Scene scene;
  scene.ball.p_world = to_world(T_world_camera, {0.0, 0.0, 2.0});
  Rng rng(1);
  ColoredCloud cloud;
  camera.render(scene, T_world_camera, rng, cloud);
  const ColoredPoint* storage = cloud.points.data();
  for (int k = 0; k < 3; ++k) camera.render(scene, T_world_camera, rng, cloud);
  EXPECT_EQ(cloud.points.data(), storage);
  EXPECT_EQ(cloud.width, 640u);
  EXPECT_EQ(cloud.height, 480u);
  EXPECT_TRUE(cloud.organized());
}

TEST(DepthCamera, InvalidInputsGiveAStatusNotAnException) {
  DepthCamera camera;
  Eigen::Isometry3d T_bad = level_camera(camera, {0.0, 0.0, 2.0});
  T_bad.translation().x() = std::numeric_limits<double>::quiet_NaN();
  Scene scene;
  Rng rng(1);
  ColoredCloud cloud;
  EXPECT_EQ(camera.render(scene, T_bad, rng, cloud), RenderStatus::kInvalidPose);
  EXPECT_TRUE(std::none_of(cloud.points.begin(), cloud.points.end(), is_valid));
  EXPECT_EQ(camera.measure(scene, T_bad, rng).status, CapStatus::kInvalidInput);
  const Eigen::Isometry3d T_ok = level_camera(camera, {0.0, 0.0, 2.0});
  scene.walls.resize(Scene::kMaxWalls + 1, ScenePlane{});
  EXPECT_EQ(camera.render(scene, T_ok, rng, cloud), RenderStatus::kInvalidScene);
  EXPECT_THROW(scene.validate(), Error);
  Scene no_ball;
  no_ball.ball.present = false;
  EXPECT_EQ(camera.measure(no_ball, T_ok, rng).status, CapStatus::kInvalidInput);
  EXPECT_EQ(camera.render(no_ball, T_ok, rng, cloud), RenderStatus::kOk);
}

}  // namespace
}  // namespace intercept::sim
