#include "intercept/sim/odometry.hpp"

#include <cmath>
#include <sstream>

#include "intercept/prediction/error.hpp"

namespace intercept::sim {

void OdometryOptions::validate() const {
  const auto check = [](const char* field, double value) {
    if (!std::isfinite(value) || value < 0.0) {
      std::ostringstream message;
      message << "odometry: " << field << " must be finite and >= 0, got " << value;
      throw Error(message.str());
    }
  };
  check("position_sigma_m", position_sigma_m);
  check("attitude_sigma_rad", attitude_sigma_rad);
}

Eigen::Isometry3d Pose::T_world_body() const {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q_world_body.toRotationMatrix();
  T.translation() = p_world;
  return T;
}

Odometry::Odometry(const OdometryOptions& options) : options_((options.validate(), options)) {}

Pose Odometry::sample(const Pose& truth, Rng& rng) const {
  Pose reported = truth;
  if (options_.position_sigma_m > 0.0) {
    for (int i = 0; i < 3; ++i) reported.p_world[i] += rng.normal(0.0, options_.position_sigma_m);
  }
  if (options_.attitude_sigma_rad > 0.0) {
    Eigen::Vector3d dtheta;
    for (int i = 0; i < 3; ++i) dtheta[i] = rng.normal(0.0, options_.attitude_sigma_rad);
    const double angle = dtheta.norm();
    if (angle > 0.0) {
      reported.q_world_body =
          (truth.q_world_body * Eigen::Quaterniond(Eigen::AngleAxisd(angle, dtheta / angle)))
              .normalized();
    }
  }
  return reported;
}

}  // namespace intercept::sim
