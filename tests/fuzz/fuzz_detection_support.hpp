#pragma once
// Detection pieces of the fuzz targets: a small fixed ball cloud and the
// invariants every Detection must satisfy.

#include <cmath>
#include <cstdint>
#include <string>

#include "fuzz_support.hpp"
#include "intercept/detection/detection.hpp"
#include "intercept/detection/detector.hpp"

namespace intercept::fuzz {

/// A small unorganized cloud (camera optical frame): the visible cap of a
/// 40 mm orange ball 0.6 m ahead on a 2 mm grid, a grey backdrop behind it,
/// a few stray orange points and NaN holes.
inline detection::ColoredCloud small_ball_cloud() {
  detection::ColoredCloud cloud;
  const auto add = [&cloud](double x, double y, double z, int r, int g, int b) {
    detection::ColoredPoint p;
    p.x = static_cast<float>(x);
    p.y = static_cast<float>(y);
    p.z = static_cast<float>(z);
    p.r = static_cast<std::uint8_t>(r);
    p.g = static_cast<std::uint8_t>(g);
    p.b = static_cast<std::uint8_t>(b);
    cloud.points.push_back(p);
  };
  const double radius = 0.02;
  const double center_z = 0.6;
  for (int i = -10; i <= 10; ++i) {
    for (int j = -10; j <= 10; ++j) {
      const double x = 0.002 * i;
      const double y = 0.002 * j;
      const double h2 = radius * radius - x * x - y * y;
      if (h2 > 0.0) {
        add(x, y, center_z - std::sqrt(h2), 255, 130, 20);
      } else {
        add(x, y, 0.9, 128, 128, 128);
      }
    }
  }
  add(0.3, -0.2, 1.5, 255, 120, 30);  // stray orange points
  add(-0.25, 0.1, 2.0, 250, 140, 10);
  cloud.points.emplace_back();  // NaN hole
  cloud.width = cloud.points.size();
  cloud.height = 1;
  return cloud;
}

/// What every detection must satisfy (detection.hpp): found -> finite
/// positions, symmetric positive semi-definite finite covariance, counts
/// ordered, confidence in [0, 1]; not found -> every vector and matrix zero.
inline void check_detection(const detection::Detection& d, const detection::DetectorOptions& o) {
  check(d.points <= d.cluster_points && d.cluster_points <= d.color_points,
        "detection counts not ordered (points <= cluster_points <= color_points)");
  check(std::isfinite(d.confidence) && d.confidence >= 0.0 && d.confidence <= 1.0,
        "detection confidence outside [0, 1]", std::to_string(d.confidence));
  if (d.found()) {
    check(d.centroid_camera.allFinite() && d.center_camera.allFinite(),
          "found detection with a non-finite position");
    check(d.covariance_camera.allFinite(), "found detection with a non-finite covariance");
    check(symmetric(d.covariance_camera), "detection covariance not symmetric");
    check(positive_semidefinite(d.covariance_camera), "detection covariance not PSD");
    check(d.sample_variance.allFinite() && (d.sample_variance.array() >= 0.0).all(),
          "detection sample variance negative or not finite");
    check(d.cluster_points >= o.min_points, "found with fewer cluster points than min_points");
  } else {
    check(d.centroid_camera.isZero(0.0) && d.center_camera.isZero(0.0) &&
              d.covariance_camera.isZero(0.0),
          "detection not found but its vectors/matrices are not zero");
  }
}

}  // namespace intercept::fuzz
