#pragma once
// The on-board pipeline of intercept_node, without ROS: odometry and clouds in, a setpoint per
// cloud out. Per cloud (in the camera optical frame, stamped t):
//   decode (point_cloud.hpp) -> detect (detection::Detector) -> world-frame measurement with
//   the odometry pose at t (world_measurement below) -> estimator update (by name) ->
//   prediction (prediction::Predictor) -> plan (planning::Planner, by name) -> Setpoint.
// The planner's time is the cloud's stamp and its UAV state the odometry at that stamp
// (position, velocity, yaw), so the same frames and odometry give the same setpoints whether
// they come from a live node or a bag read offline.
//
// Frames: world ENU (z up, MAVROS's local frame), body FLU, camera optical. Units SI.
// The per-frame path (on_odometry, on_cloud) never throws; its cloud and path buffers are sized
// at construction (the decode buffer to CameraModel's width x height, every page touched; a
// larger cloud grows it once) and reused, but the estimate it returns is a copy (Estimate's
// covariance is a dynamic matrix: one small allocation per frame).

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>
#include <memory>
#include <optional>
#include <string>

#include "intercept/detection/detection.hpp"
#include "intercept/detection/detector.hpp"
#include "intercept/estimation/estimator.hpp"
#include "intercept/estimation/estimator_config.hpp"
#include "intercept/estimation/measurement.hpp"
#include "intercept/planning/planner.hpp"
#include "intercept/planning/planner_config.hpp"
#include "intercept/prediction/predictor.hpp"
#include "intercept/ros/node_settings.hpp"
#include "intercept/ros/point_cloud.hpp"
#include "intercept/ros/pose_history.hpp"

namespace intercept::ros {

/// T_world_camera = T_world_body(pose) T_body_camera (the quaternion normalised).
Eigen::Isometry3d world_camera(const OdometrySample& pose, const Eigen::Isometry3d& T_body_camera);

/// The detection as a world-frame measurement at t_s with the pose's own uncertainty added:
///   R = R_wc C R_wc^T + sigma_p^2 I + sigma_th^2 (|r|^2 I - r r^T),
/// r = p_world - the camera centre (a small rotation dth moves the ball by dth x r). Empty when
/// nothing was found.
std::optional<estimation::Measurement> world_measurement(const detection::Detection& detection,
                                                         const OdometrySample& pose,
                                                         const Eigen::Isometry3d& T_body_camera,
                                                         double t_s);

/// The depth camera's pinhole intrinsics, for the planners' image observation (where the
/// detection sits in the image; cat-mouse-yaw yaws on it). For the detected centre p_camera =
/// (x, y, z) in the optical frame (x right, y down, z forward):
///   u = fx x / z + cx,  v = fy y / z + cy,
///   offset_normalized = ((u - cx) / (width / 2), (v - cy) / (height / 2))
/// (planning::ImageObservation: the offset from the principal point over half the image size),
/// zero when the centre does not project inside the image (as the sim's agent does). Defaults:
/// the sim's camera (sim::CameraIntrinsics: 640 x 480, horizontal FOV 1.047 rad, square pixels,
/// principal point at the image centre; fx = fy = (width / 2) / tan(hfov / 2) = 554.38 px).
struct CameraModel {
  static constexpr double kSimHfovRad = 1.047;      ///< sim::CameraIntrinsics::hfov_rad
  int width = 640;                                  ///< [px]
  int height = 480;                                 ///< [px]
  double fx = 320.0 / std::tan(0.5 * kSimHfovRad);  ///< [px]
  double fy = 320.0 / std::tan(0.5 * kSimHfovRad);  ///< [px]
  double cx = 320.0;                                ///< [px]
  double cy = 240.0;                                ///< [px]

  /// Square pixels, principal point at the centre: fx = fy = (width / 2) / tan(hfov / 2).
  static CameraModel from_fov(int width, int height, double hfov_rad);
  /// The image observation of p_camera (above).
  planning::ImageObservation observe(const Eigen::Vector3d& p_camera) const;
  /// Throws intercept::Error naming the field: width, height > 0; fx, fy finite and > 0;
  /// cx in (0, width), cy in (0, height).
  void validate() const;
};

/// Wall-clock time of each stage of one Pipeline::on_cloud call (steady_clock) [s].
struct StageTimes {
  double decode_s = 0.0;   ///< PointCloud2 bytes -> ColoredCloud
  double detect_s = 0.0;   ///< detection::Detector
  double update_s = 0.0;   ///< world measurement and estimator update
  double predict_s = 0.0;  ///< estimate and prediction
  double plan_s = 0.0;     ///< planner
};

struct PipelineOptions {
  detection::DetectorOptions detector;
  /// The camera's intrinsics, for the planners' image observation.
  CameraModel camera;
  /// The camera optical frame in the body frame (the /tf_static mount or the ~extrinsics).
  Eigen::Isometry3d T_body_camera = Eigen::Isometry3d::Identity();
  std::string estimator = "ekf-drag-magnus";  ///< the project's best (sim::default_estimator)
  estimation::EstimatorConfig estimator_config;
  std::string planner = "fastest";
  planning::PlannerConfig planner_config;
  prediction::PredictorOptions predictor;
  /// Odometry further than this from a cloud's stamp: the frame is skipped [s].
  double max_pose_gap_s = 0.05;
  /// Odometry samples kept.
  std::size_t pose_capacity = 512;
  /// Where the planner holds the UAV before it has seen anything (world ENU) and its yaw.
  std::optional<Eigen::Vector3d> hold_world;
  double hold_yaw_rad = 0.0;
  /// Throws intercept::Error naming the first invalid field (the library's own validation).
  void validate() const;
};

/// The node's parameters as pipeline options (T_body_camera from settings.extrinsics when set,
/// else identity: the node then takes it from /tf_static). Throws intercept::Error naming the
/// parameter for a bad value (the library's validation messages).
PipelineOptions pipeline_options(const NodeSettings& settings);

enum class FrameStatus {
  kPlanned,     ///< detected (or not) and planned
  kBadCloud,    ///< the cloud could not be decoded (layout, byte order, size)
  kNoOdometry,  ///< no odometry within max_pose_gap_s of the stamp
};
const char* to_string(FrameStatus status);

struct FrameResult {
  FrameStatus status = FrameStatus::kBadCloud;
  DecodeStatus decode = DecodeStatus::kOk;
  detection::DetectionStatus detection = detection::DetectionStatus::kNotFound;
  std::optional<estimation::Measurement> measurement;
  /// Where the detection sits in the image (with a measurement; CameraModel::observe).
  std::optional<planning::ImageObservation> image;
  estimation::UpdateStatus update = estimation::UpdateStatus::kNotFinite;
  std::optional<estimation::Estimate> estimate;
  /// The predicted path (valid until the next on_cloud); nullptr when there is none.
  const prediction::PredictedPath* path = nullptr;
  planning::Setpoint setpoint;
  bool has_setpoint = false;
  StageTimes times;
};

class Pipeline {
 public:
  /// Validates the options and builds the estimator and planner (throws intercept::Error).
  explicit Pipeline(const PipelineOptions& options);
  ~Pipeline();
  Pipeline(const Pipeline&) = delete;
  Pipeline& operator=(const Pipeline&) = delete;

  void on_odometry(const OdometrySample& pose);
  /// Replaces the camera mount (the node learns it from /tf_static after construction).
  void set_mount(const Eigen::Isometry3d& T_body_camera) { options_.T_body_camera = T_body_camera; }
  FrameResult on_cloud(const PointCloudMessage& cloud);

  const PipelineOptions& options() const { return options_; }

 private:
  PipelineOptions options_;
  PoseHistory poses_;
  detection::Detector detector_;
  std::unique_ptr<estimation::Estimator> estimator_;
  std::unique_ptr<planning::Planner> planner_;
  prediction::Predictor predictor_;
  prediction::PredictedPath path_;
  detection::ColoredCloud cloud_;
  std::optional<CloudLayout> layout_;
  std::vector<PointField> layout_fields_;
  std::uint32_t layout_point_step_ = 0;
  bool planner_reset_ = false;
  std::optional<Eigen::Vector3d> latest_detection_;
  double latest_detection_t_ = 0.0;
};

}  // namespace intercept::ros
