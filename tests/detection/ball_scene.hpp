#pragma once
// Test scenes for the detection suite, rendered by the sim's DepthCamera (the
// paper's 640 x 480 camera, D435-class depth noise, 1% dropout): the paper's
// 40 mm orange ball resting on a grey floor, seen from a camera 0.5 m above
// the floor that looks at the ball (or past it, `offset_px`).

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>
#include <cstdint>

#include "intercept/detection/colored_point.hpp"
#include "intercept/sim/depth_camera.hpp"
#include "intercept/sim/random.hpp"
#include "intercept/sim/scene.hpp"

namespace intercept::testing {

/// Camera optical frame (z forward, x right, y down) at `eye_world` looking at `target_world`.
inline Eigen::Isometry3d look_at(const Eigen::Vector3d& eye_world,
                                 const Eigen::Vector3d& target_world) {
  const Eigen::Vector3d z = (target_world - eye_world).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = y;
  T.linear().col(2) = z;
  T.translation() = eye_world;
  return T;
}

struct BallShot {
  sim::Scene scene;
  Eigen::Isometry3d T_world_camera = Eigen::Isometry3d::Identity();
  Eigen::Vector3d center_camera = Eigen::Vector3d::Zero();  ///< the truth
};

/// The ball on the floor at `range_m` from a camera 0.5 m above the floor.
/// `jitter_m` moves the ball on the floor and the camera's aim point by up to
/// that much (random sub-pixel phase),
/// `aim_offset_m` aims the camera that far beside the ball (to the ball's left
/// in the image for positive values), so the ball sits off the image centre.
inline BallShot ball_on_floor(double range_m, sim::Rng& rng, double jitter_m = 0.0,
                              double aim_offset_m = 0.0) {
  BallShot shot;
  const double radius = shot.scene.ball.radius_m;
  const double height = 0.5;
  const double ground = std::sqrt(range_m * range_m - (height - radius) * (height - radius));
  const Eigen::Vector3d eye(0.0, 0.0, height);
  const Eigen::Vector3d aim(ground, 0.0, radius);
  shot.scene.ball.p_world =
      aim + Eigen::Vector3d(rng.uniform(-jitter_m, jitter_m), rng.uniform(-jitter_m, jitter_m), 0);
  // The aim moves too, so the sub-pixel phase varies in both image axes.
  const Eigen::Vector3d aim_jitter(0.0, rng.uniform(-jitter_m, jitter_m),
                                   rng.uniform(-jitter_m, jitter_m));
  shot.T_world_camera = look_at(eye, aim + aim_jitter + Eigen::Vector3d(0.0, -aim_offset_m, 0.0));
  shot.center_camera = shot.T_world_camera.inverse() * shot.scene.ball.p_world;
  return shot;
}

/// Overwrites `count` pixels of `cloud` with orange points in a compact patch
/// (1 cm apart) about `distance_m` from `center_camera`, up and to the right of
/// it in the camera frame and behind it, each on its own pixel's ray. Returns how many
/// landed inside the image.
inline int add_stray_points(const sim::DepthCamera& camera, const Eigen::Vector3d& center_camera,
                            int count, double distance_m, detection::ColoredCloud& cloud) {
  const Eigen::Vector3d direction = Eigen::Vector3d(0.5, -0.2, 0.84).normalized();
  int placed = 0;
  for (int k = 0; k < count; ++k) {
    const Eigen::Vector3d p = center_camera + distance_m * direction +
                              Eigen::Vector3d(0.01 * (k % 5), 0.01 * (k / 5), 0.0);
    const auto pixel = camera.project(p);
    if (!pixel) continue;
    const int column = static_cast<int>(pixel->x());
    const int row = static_cast<int>(pixel->y());
    const Eigen::Vector3d q = camera.pixel_ray(column, row) * p.z();
    detection::ColoredPoint& point =
        cloud
            .points[static_cast<std::size_t>(row) * cloud.width + static_cast<std::size_t>(column)];
    point.x = static_cast<float>(q.x());
    point.y = static_cast<float>(q.y());
    point.z = static_cast<float>(q.z());
    point.r = 255;
    point.g = 100;
    point.b = 40;
    ++placed;
  }
  return placed;
}

}  // namespace intercept::testing
