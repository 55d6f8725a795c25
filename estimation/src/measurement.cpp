#include "intercept/estimation/measurement.hpp"

#include <Eigen/Cholesky>

#include <cmath>

namespace intercept::estimation {

bool is_admissible(const Measurement& measurement) {
  if (!std::isfinite(measurement.t_s) || !measurement.p_world.allFinite() ||
      !measurement.R.allFinite()) {
    return false;
  }
  const Eigen::Matrix3d& R = measurement.R;
  const double scale = R.cwiseAbs().maxCoeff();
  if (!(scale > 0.0) || (R - R.transpose()).cwiseAbs().maxCoeff() > 1e-9 * scale) return false;
  return Eigen::LLT<Eigen::Matrix3d>(R).info() == Eigen::Success;
}

prediction::BallState Estimate::to_ball_state() const {
  prediction::BallState state;
  state.t_s = t_s;
  state.p_world = p_world;
  state.v_world = v_world;
  state.drag_k = drag_k;
  if (spin_world) state.spin_world = *spin_world;
  state.covariance = covariance;
  return state;
}

const char* to_string(UpdateStatus status) {
  switch (status) {
    case UpdateStatus::kAccepted:
      return "accepted";
    case UpdateStatus::kReset:
      return "reset";
    case UpdateStatus::kInitializing:
      return "initializing";
    case UpdateStatus::kOutlier:
      return "outlier";
    case UpdateStatus::kStale:
      return "stale";
    case UpdateStatus::kNotFinite:
      return "not-finite";
    case UpdateStatus::kNumericalFailure:
      return "numerical-failure";
  }
  return "?";
}

}  // namespace intercept::estimation
