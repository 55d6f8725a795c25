#pragma once
// Detection: one frame's ball detection in the camera optical frame (x right,
// y down, z forward) [m], and its conversion to a world-frame Measurement.
//
// Two positions are reported (ARCHITECTURE.md, `intercept detect`):
//   centroid_camera: the seed paper's ball position, the plain centroid of the
//     points kept by the colour threshold and the fringe filter. A camera sees
//     only the near cap of the ball, so this lies short of the centre along the
//     viewing ray, by r/2 to 2r/3 (about 13 mm for a 40 mm ball; NOTES.md);
//     after the paper's 1-sigma fringe filter, which keeps the middle of the cap,
//     by about 0.86 r.
//   center_camera: the bias-corrected ball centre (DetectorOptions::center).
// The covariance is that of center_camera, from the point count, the range and
// the depth-noise model (see detector.hpp). When nothing is found every vector
// and matrix is zero (never NaN) and found() is false.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstddef>
#include <optional>

#include "intercept/estimation/measurement.hpp"

namespace intercept::detection {

enum class DetectionStatus {
  kFound,
  kNotFound,      ///< no finite point passed the colour threshold
  kTooFewPoints,  ///< colour points found, but fewer than min_points in the ball cluster
};

const char* to_string(DetectionStatus status);

struct Detection {
  DetectionStatus status = DetectionStatus::kNotFound;
  /// The paper's plain centroid of the kept points [m].
  Eigen::Vector3d centroid_camera = Eigen::Vector3d::Zero();
  /// Bias-corrected ball centre [m].
  Eigen::Vector3d center_camera = Eigen::Vector3d::Zero();
  /// Covariance of center_camera [m^2].
  Eigen::Matrix3d covariance_camera = Eigen::Matrix3d::Zero();
  /// Per-axis sample variance of the kept points about their centroid, with
  /// Bessel's n - 1 (zero for fewer than two points) [m^2].
  Eigen::Vector3d sample_variance = Eigen::Vector3d::Zero();
  std::size_t color_points = 0;    ///< finite points that passed the colour threshold
  std::size_t cluster_points = 0;  ///< of those, the ball's (outlier rejection)
  std::size_t points = 0;          ///< of those, kept by the fringe filter (the centroid's)
  /// In [0, 1]: (cluster points / expected pixel count of a whole ball at this
  /// range and angle off the axis, organized clouds only, capped at 1) x
  /// (cluster / colour points). About 1 for a fully visible ball and no stray
  /// colour points; about the visible fraction for a ball cut by the border.
  double confidence = 0.0;
  /// An organized cloud's ball cluster reaches the image border (ball partly
  /// outside the image; CenterMethod::kAuto then fits the sphere).
  bool touches_border = false;

  bool found() const { return status == DetectionStatus::kFound; }
};

/// Which of a detection's two positions to turn into a measurement.
enum class DetectionPoint { kCenter, kCentroid };

/// The detection as a world-frame (ENU) measurement at time t_s:
///   p_world = T_world_camera * p_camera,  R = R_wc C R_wc^T,
/// with T_world_camera = T_world_body * T_body_camera (UAV pose times camera
/// mount). Empty when the detection was not found.
std::optional<estimation::Measurement> to_world_measurement(
    const Detection& detection, const Eigen::Isometry3d& T_world_camera, double t_s,
    DetectionPoint which = DetectionPoint::kCenter);

/// The same, from the UAV pose (body FLU in world) and the camera mount (camera optical in body).
std::optional<estimation::Measurement> to_world_measurement(
    const Detection& detection, const Eigen::Isometry3d& T_world_body,
    const Eigen::Isometry3d& T_body_camera, double t_s,
    DetectionPoint which = DetectionPoint::kCenter);

}  // namespace intercept::detection
