#pragma once
// The configuration of one closed-loop episode (see episode.hpp for the loop and world.hpp /
// agent.hpp for who may know what). Frames: world ENU (z up), body FLU, camera optical.

#include <Eigen/Core>

#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>

#include "intercept/detection/detector.hpp"
#include "intercept/estimation/estimator_config.hpp"
#include "intercept/prediction/predictor.hpp"
#include "intercept/sim/ball.hpp"
#include "intercept/sim/ball_trajectory.hpp"
#include "intercept/sim/camera_clock.hpp"
#include "intercept/sim/controller.hpp"
#include "intercept/sim/depth_camera.hpp"
#include "intercept/sim/odometry.hpp"
#include "intercept/sim/quadrotor.hpp"
#include "intercept/sim/vio_odometry.hpp"

namespace intercept::sim {

/// How the ball moves: a free flight (gravity, drag, Magnus), held still
/// (the paper's scenario A), or at a constant velocity (a ball carried across
/// the view, scenario B/C).
enum class BallMotion { kFree, kHeld, kConstantVelocity };

struct EpisodeConfig {
  std::uint64_t seed = 1;
  double physics_dt_s = 1e-3;
  double timeout_s = 4.0;
  double catch_radius_m = 0.2;

  // The ball: truth model (Cd 0.50 by default, not the estimators' Morrison), launch, motion.
  BallTruthOptions ball_truth;
  BallLaunch ball_launch;
  BallMotion ball_motion = BallMotion::kFree;
  /// kConstantVelocity: the ball moves for this long, then stays where it is [s].
  double carry_duration_s = std::numeric_limits<double>::infinity();
  /// The ball's whole true path, given (the real world's synthetic throws and replayed flights).
  /// When set it replaces ball_truth, ball_launch and ball_motion: the episode starts at its
  /// t0_s, its grid step must be physics_dt_s, and the ball's flight ends where the path ends.
  std::shared_ptr<const BallTrajectory> ball_path;
  /// The oracle estimator's reach. false (ideal world): it reports the true state at each
  /// detection and the predictor extrapolates it with the predictor's model. true (real world):
  /// the planner also gets the ball's true future path from the world's truth, looked up by
  /// camera frame, so the oracle is the ceiling of estimation and prediction together.
  bool oracle_sees_true_path = false;

  // The UAV: Iris, PX4 defaults, starting at rest (hovering) at this pose.
  QuadrotorParams quadrotor = QuadrotorParams::iris();
  ControllerParams controller = ControllerParams::px4_defaults();
  Eigen::Vector3d uav_start_world = Eigen::Vector3d(0.0, 0.0, 2.0);
  double uav_start_yaw_rad = 0.0;

  // Sensing: camera (mode rendered or measurement), scene, detection, odometry.
  DepthCameraOptions camera;
  Scene scene;  ///< ground and walls; its ball is set from the truth every frame
  detection::DetectorOptions detector;  ///< its depth noise is taken from the camera's
  /// What the estimator is given: the bias-corrected ball centre (default) or the paper's plain
  /// cap centroid. In measurement mode the centre is the cap centroid minus its expected bias
  /// (CapMeasurement::expected_centroid_camera - the true centre), i.e. an ideal bias correction.
  detection::DetectionPoint measurement_point = detection::DetectionPoint::kCenter;
  /// Withhold detections of a ball cut by the image border from the estimator (the planner still
  /// gets them): their centre is biased towards the visible part (13 mm seen at 1 m), enough to
  /// spoil a velocity estimate.
  bool reject_clipped_detections = true;
  /// Measurement mode: hand the estimator the centre and covariance the detector would compute
  /// from the drawn blob (CapMeasurement::detector_center_camera, detector_covariance_camera;
  /// the real world) instead of the ideal correction from the truth and the drawn covariance.
  bool measurement_as_detector = false;
  OdometryOptions odometry;
  /// The camera's timing errors: timestamp jitter, delivery jitter and dropped frames. Its
  /// rate_hz and latency_s are not read: the camera's (camera.rate_hz, camera.latency_s) are.
  CameraClockOptions camera_clock;
  /// The UAV's odometry as a VIO-like estimator (the real world): poses at its own rate and
  /// latency, with noise and drift; detections go into the world frame with its pose at their
  /// stamp, and the planner and controller work on the estimated UAV state. Empty (the ideal
  /// world): a pose sampled at each exposure from `odometry`, and the true UAV state.
  std::optional<VioOdometryOptions> vio;

  // Estimation and prediction.
  std::string estimator = "ekf-drag-magnus";
  estimation::EstimatorConfig estimator_config;
  /// The predictor's model (the estimators' assumption: Morrison drag by default).
  prediction::FlightModel::Options predictor_model;
  /// Adaptive rk45 to the ground by default: a 1 s path in ~5 us (rk4 at 1 ms
  /// takes ~90 us, too slow to replan at 30 Hz inside a fast Monte Carlo).
  prediction::PredictorOptions predictor = default_predictor_options();

  /// Propagate the estimate's covariance along the predicted path. Propagation costs ~1 us per
  /// step, 5x the prediction itself: off by default, and on regardless of this flag for a
  /// planner that reads it (Planner::uses_covariance(): catch-probability).
  bool predict_covariance = false;

  /// Keep the per-frame log (EpisodeResult::log); off for campaigns that need only summaries.
  bool record_log = true;

  static prediction::PredictorOptions default_predictor_options();
  /// Throws intercept::Error naming the first invalid field (every sub-config included).
  void validate() const;
};

}  // namespace intercept::sim
