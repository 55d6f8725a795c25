#pragma once
// What flows into and out of an estimator.
//
// Measurement: a ball position in the ENU world frame (z up) at time t, with
// its 3x3 covariance R [m^2] (camera detections turned into the world frame
// with the UAV pose, or samples of a recorded track).
// Estimate: the estimator's belief at time t. Its covariance follows the
// predictor's layout, [p (3), v (3), k (1, if estimated), w (3, if
// estimated)], so `to_ball_state()` hands it straight to
// intercept::prediction::Predictor.

#include <Eigen/Core>

#include <limits>
#include <optional>

#include "intercept/prediction/predictor.hpp"

namespace intercept::estimation {

struct Measurement {
  double t_s = 0.0;
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity() * 1e-6;  ///< [m^2]
};

/// True when t, p and R are finite and R is symmetric (to 1e-9 of its largest
/// entry) and positive definite: what every estimator accepts. Anything else is
/// rejected as UpdateStatus::kNotFinite.
bool is_admissible(const Measurement& measurement);

struct Estimate {
  double t_s = 0.0;
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_world = Eigen::Vector3d::Zero();
  /// Layout [p, v, k?, w?]; empty when the estimator has no covariance (paper-queue).
  Eigen::MatrixXd covariance;
  std::optional<double> drag_k;               ///< [1/m], when estimated
  std::optional<Eigen::Vector3d> spin_world;  ///< [rad/s], when estimated
  /// Time of the first measurement of the flight this estimate describes [s]:
  /// the start of the track (the first sample after a reset, a gap restart or
  /// a detected impact or release), or for estimators with a finite memory
  /// (paper-queue's queue) the oldest measurement the estimate depends on.
  double track_start_s = std::numeric_limits<double>::quiet_NaN();

  /// The predictor's input. The covariance keeps its layout; spin is set when estimated.
  prediction::BallState to_ball_state() const;
};

/// Outcome of one Estimator::update. Only kAccepted (and kReset, which also
/// accepts the measurement as the first of a new track) change the state.
enum class UpdateStatus {
  kAccepted,
  kReset,            ///< gap longer than the configured limit: state restarted from this one
  kInitializing,     ///< accepted, but too few measurements for an estimate yet
  kOutlier,          ///< innovation failed the chi-square gate
  kStale,            ///< time not after the last accepted one (out of order or duplicate)
  kNotFinite,        ///< NaN or inf in t, p or R, or an R not symmetric positive definite
  kNumericalFailure  ///< the update failed numerically; state kept as before
};

const char* to_string(UpdateStatus status);
/// True for the statuses that took the measurement in.
inline bool accepted(UpdateStatus status) {
  return status == UpdateStatus::kAccepted || status == UpdateStatus::kReset ||
         status == UpdateStatus::kInitializing;
}

/// Status plus what PX4-ECL-style logging wants: the normalised innovation
/// squared and the gate it was tested against (NaN where not applicable).
struct UpdateResult {
  UpdateStatus status = UpdateStatus::kAccepted;
  double innovation_nis = std::numeric_limits<double>::quiet_NaN();
  double gate = std::numeric_limits<double>::quiet_NaN();
};

}  // namespace intercept::estimation
