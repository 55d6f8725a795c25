#include "intercept/detection/detection.hpp"

namespace intercept::detection {

const char* to_string(DetectionStatus status) {
  switch (status) {
    case DetectionStatus::kFound:
      return "found";
    case DetectionStatus::kNotFound:
      return "not-found";
    case DetectionStatus::kTooFewPoints:
      return "too-few-points";
  }
  return "unknown";
}

std::optional<estimation::Measurement> to_world_measurement(const Detection& detection,
                                                            const Eigen::Isometry3d& T_world_camera,
                                                            double t_s, DetectionPoint which) {
  if (!detection.found()) return std::nullopt;
  const Eigen::Vector3d& p_camera =
      which == DetectionPoint::kCenter ? detection.center_camera : detection.centroid_camera;
  const Eigen::Matrix3d R_world_camera = T_world_camera.linear();
  estimation::Measurement measurement;
  measurement.t_s = t_s;
  measurement.p_world = T_world_camera * p_camera;
  measurement.R = R_world_camera * detection.covariance_camera * R_world_camera.transpose();
  measurement.R = 0.5 * (measurement.R + measurement.R.transpose());
  return measurement;
}

std::optional<estimation::Measurement> to_world_measurement(const Detection& detection,
                                                            const Eigen::Isometry3d& T_world_body,
                                                            const Eigen::Isometry3d& T_body_camera,
                                                            double t_s, DetectionPoint which) {
  return to_world_measurement(detection, T_world_body * T_body_camera, t_s, which);
}

}  // namespace intercept::detection
