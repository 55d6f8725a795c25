#pragma once
// Scene: what the simulated depth camera sees, in the world frame (ENU, z up, metres).
//
// A ground plane z = ground_height_m, optional extra planes ("walls": n . p_world = offset, n a
// unit normal, seen from both sides) and the ball, a sphere of radius radius_m centred at
// p_world. Every surface has one flat colour; the defaults make the ball the paper's orange
// (RGB 255, 100, 40; its Gazebo colour 1, 0.392, 0.156) on a grey ground, so a colour threshold
// separates it.

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace intercept::sim {

struct Rgb {
  std::uint8_t r = 0;
  std::uint8_t g = 0;
  std::uint8_t b = 0;
};

/// An infinite plane n . p_world = offset_m (n is normalised by the camera).
struct ScenePlane {
  Eigen::Vector3d normal_world = Eigen::Vector3d::UnitX();
  double offset_m = 0.0;
  Rgb colour{170, 170, 190};

  /// A vertical wall through `point_world` facing `normal_world` (its z is dropped).
  static ScenePlane vertical_wall(const Eigen::Vector3d& point_world,
                                  const Eigen::Vector3d& normal_world,
                                  Rgb colour = {170, 170, 190});
};

struct SceneBall {
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();
  double radius_m = 0.02;
  Rgb colour{255, 100, 40};
  bool present = true;
};

struct Scene {
  /// Planes the camera handles besides the ground (its per-frame storage is fixed).
  static constexpr std::size_t kMaxWalls = 7;

  bool has_ground = true;
  double ground_height_m = 0.0;
  Rgb ground_colour{128, 128, 128};
  std::vector<ScenePlane> walls;
  SceneBall ball;

  /// Throws intercept::Error naming the first invalid field (non-finite values, a zero wall
  /// normal, a non-positive ball radius, more than kMaxWalls walls).
  void validate() const;
};

}  // namespace intercept::sim
