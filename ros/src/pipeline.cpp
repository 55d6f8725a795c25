#include "intercept/ros/pipeline.hpp"

#include <chrono>
#include <cmath>

#include "intercept/detection/detection_config.hpp"
#include "intercept/estimation/estimator_registry.hpp"
#include "intercept/prediction/error.hpp"
#include "intercept/prediction/flight_model.hpp"

namespace intercept::ros {
namespace {

double yaw_of(const Eigen::Quaterniond& q_world_body) {
  const Eigen::Matrix3d R = q_world_body.normalized().toRotationMatrix();
  return std::atan2(R(1, 0), R(0, 0));
}

bool same_fields(const std::vector<PointField>& a, const std::vector<PointField>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i].name != b[i].name || a[i].offset != b[i].offset || a[i].datatype != b[i].datatype) {
      return false;
    }
  }
  return true;
}

using Clock = std::chrono::steady_clock;

// Predicted path points reserved up front (rk45 to the ground: 15-25 points on the test's bag).
constexpr std::size_t kPathReserve = 1024;

double seconds_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

}  // namespace

CameraModel CameraModel::from_fov(int width, int height, double hfov_rad) {
  CameraModel camera;
  camera.width = width;
  camera.height = height;
  camera.fx = 0.5 * width / std::tan(0.5 * hfov_rad);
  camera.fy = camera.fx;
  camera.cx = 0.5 * width;
  camera.cy = 0.5 * height;
  return camera;
}

planning::ImageObservation CameraModel::observe(const Eigen::Vector3d& p_camera) const {
  planning::ImageObservation image;
  if (!(p_camera.z() > 0.0) || !p_camera.allFinite()) return image;
  const double u = fx * p_camera.x() / p_camera.z() + cx;
  const double v = fy * p_camera.y() / p_camera.z() + cy;
  if (!(u >= 0.0 && u < width && v >= 0.0 && v < height)) return image;
  image.offset_normalized = Eigen::Vector2d((u - cx) / (0.5 * width), (v - cy) / (0.5 * height));
  return image;
}

void CameraModel::validate() const {
  if (width <= 0) throw Error("camera width must be > 0, got " + std::to_string(width));
  if (height <= 0) throw Error("camera height must be > 0, got " + std::to_string(height));
  if (!(std::isfinite(fx) && fx > 0.0)) {
    throw Error("camera fx must be finite and > 0, got " + std::to_string(fx));
  }
  if (!(std::isfinite(fy) && fy > 0.0)) {
    throw Error("camera fy must be finite and > 0, got " + std::to_string(fy));
  }
  if (!(std::isfinite(cx) && cx > 0.0 && cx < width)) {
    throw Error("camera cx must be in (0, width " + std::to_string(width) + "), got " +
                std::to_string(cx));
  }
  if (!(std::isfinite(cy) && cy > 0.0 && cy < height)) {
    throw Error("camera cy must be in (0, height " + std::to_string(height) + "), got " +
                std::to_string(cy));
  }
}

Eigen::Isometry3d world_camera(const OdometrySample& pose, const Eigen::Isometry3d& T_body_camera) {
  Eigen::Isometry3d T_world_body = Eigen::Isometry3d::Identity();
  T_world_body.linear() = pose.q_world_body.normalized().toRotationMatrix();
  T_world_body.translation() = pose.p_world;
  return T_world_body * T_body_camera;
}

std::optional<estimation::Measurement> world_measurement(const detection::Detection& detection,
                                                         const OdometrySample& pose,
                                                         const Eigen::Isometry3d& T_body_camera,
                                                         double t_s) {
  const Eigen::Isometry3d T_world_camera = world_camera(pose, T_body_camera);
  std::optional<estimation::Measurement> measurement =
      detection::to_world_measurement(detection, T_world_camera, t_s);
  if (!measurement) return measurement;
  if (pose.position_sigma_m == 0.0 && pose.attitude_sigma_rad == 0.0) return measurement;
  const Eigen::Vector3d r = measurement->p_world - T_world_camera.translation();
  const double s_p2 = pose.position_sigma_m * pose.position_sigma_m;
  const double s_a2 = pose.attitude_sigma_rad * pose.attitude_sigma_rad;
  measurement->R += s_p2 * Eigen::Matrix3d::Identity() +
                    s_a2 * (r.squaredNorm() * Eigen::Matrix3d::Identity() - r * r.transpose());
  return measurement;
}

void PipelineOptions::validate() const {
  detector.validate();
  camera.validate();
  planner_config.validate();
  predictor.validate();
  if (!T_body_camera.matrix().allFinite()) throw Error("extrinsics: not finite");
  if (!(std::isfinite(max_pose_gap_s) && max_pose_gap_s >= 0.0)) {
    throw Error("max_pose_gap_s must be finite and >= 0, got " + std::to_string(max_pose_gap_s));
  }
  if (pose_capacity < 2) throw Error("pose_capacity must be >= 2");
  if (hold_world && !hold_world->allFinite()) throw Error("hold position not finite");
}

PipelineOptions pipeline_options(const NodeSettings& settings) {
  PipelineOptions options;
  options.estimator = settings.estimator;
  options.planner = settings.planner;
  if (!settings.detector_config.empty()) {
    options.detector = detection::read_detector_config(settings.detector_config);
  }
  detection::DetectorOptions& d = options.detector;
  if (settings.rgb_min) d.rgb.min = *settings.rgb_min;
  if (settings.rgb_max) d.rgb.max = *settings.rgb_max;
  if (settings.ball_radius_m) d.ball_radius_m = *settings.ball_radius_m;
  if (settings.fringe_sigma) d.fringe_sigma = *settings.fringe_sigma;
  if (settings.gate_sigma) d.gate_sigma = *settings.gate_sigma;
  if (settings.min_points) {
    if (*settings.min_points < 1) {
      throw Error("~detection/min_points must be >= 1, got " +
                  std::to_string(*settings.min_points));
    }
    d.min_points = static_cast<std::size_t>(*settings.min_points);
  }
  try {
    d.validate();
  } catch (const Error& e) {
    throw Error(std::string("~detection: ") + e.what());
  }
  if (settings.extrinsics) {
    const auto& e = *settings.extrinsics;
    const Eigen::Quaterniond q(e[6], e[3], e[4], e[5]);
    if (!(q.norm() > 1e-9) || !std::isfinite(q.norm())) {
      throw Error("~extrinsics: the quaternion QX,QY,QZ,QW must be finite and non-zero");
    }
    options.T_body_camera.linear() = q.normalized().toRotationMatrix();
    options.T_body_camera.translation() = Eigen::Vector3d(e[0], e[1], e[2]);
  }
  if (settings.catch_radius_m) {
    // Checked on its own so that the message names this parameter, not ~uav.
    planning::PlannerConfig check;
    check.catch_radius_m = *settings.catch_radius_m;
    try {
      check.validate();
    } catch (const Error& e) {
      throw Error(std::string("~catch_radius: ") + e.what());
    }
    options.planner_config.catch_radius_m = *settings.catch_radius_m;
  }
  const double hfov = settings.camera_hfov_rad.value_or(CameraModel::kSimHfovRad);
  if (!(std::isfinite(hfov) && hfov > 0.0 && hfov < M_PI)) {
    throw Error("~camera/hfov must be in (0, pi) rad, got " + std::to_string(hfov));
  }
  CameraModel& camera = options.camera;
  camera = CameraModel::from_fov(settings.camera_width.value_or(camera.width),
                                 settings.camera_height.value_or(camera.height), hfov);
  if (settings.camera_fx) camera.fx = *settings.camera_fx;
  if (settings.camera_fy) camera.fy = *settings.camera_fy;
  if (settings.camera_cx) camera.cx = *settings.camera_cx;
  if (settings.camera_cy) camera.cy = *settings.camera_cy;
  try {
    camera.validate();
  } catch (const Error& e) {
    throw Error(std::string("~camera: ") + e.what());
  }
  planning::UavLimits& limits = options.planner_config.reach.limits;
  if (settings.max_horizontal_speed_m_s)
    limits.max_horizontal_speed_m_s = *settings.max_horizontal_speed_m_s;
  if (settings.max_horizontal_acceleration_m_s2) {
    limits.max_horizontal_acceleration_m_s2 = *settings.max_horizontal_acceleration_m_s2;
  }
  if (settings.max_speed_up_m_s) limits.max_speed_up_m_s = *settings.max_speed_up_m_s;
  if (settings.max_speed_down_m_s) limits.max_speed_down_m_s = *settings.max_speed_down_m_s;
  if (settings.max_acceleration_up_m_s2)
    limits.max_acceleration_up_m_s2 = *settings.max_acceleration_up_m_s2;
  if (settings.max_acceleration_down_m_s2) {
    limits.max_acceleration_down_m_s2 = *settings.max_acceleration_down_m_s2;
  }
  if (settings.max_tilt_deg)
    limits.max_tilt_rad = *settings.max_tilt_deg * planning::UavLimits::kDeg;
  if (settings.min_height_m) options.planner_config.min_height_m = *settings.min_height_m;
  if (settings.max_height_m) options.planner_config.max_height_m = *settings.max_height_m;
  try {
    options.planner_config.validate();
  } catch (const Error& e) {
    throw Error(std::string("~uav: ") + e.what());
  }
  options.max_pose_gap_s = settings.max_pose_gap_s;
  options.predictor.integrator = prediction::IntegratorKind::kRk45;  // the sim agent's predictor
  options.predictor.rk45_tolerance = 1e-6;
  options.predictor.dt_s = 0.01;
  options.predictor.max_horizon_s = 5.0;
  options.validate();
  return options;
}

const char* to_string(FrameStatus status) {
  switch (status) {
    case FrameStatus::kPlanned:
      return "planned";
    case FrameStatus::kBadCloud:
      return "bad-cloud";
    case FrameStatus::kNoOdometry:
      return "no-odometry";
  }
  return "unknown";
}

Pipeline::Pipeline(const PipelineOptions& options)
    : options_((options.validate(), options)),
      poses_(options.pose_capacity),
      detector_(options.detector),
      estimator_(estimation::make_estimator(options.estimator, options.estimator_config)),
      planner_(planning::make_planner(options.planner, options.planner_config)),
      predictor_(prediction::FlightModel(), options.predictor) {
  // The decode buffer at the camera's size, every page touched now: growing and first touching
  // it (32 bytes a point, 9.8 MB at 640 x 480) cost the first cloud 24-34 ms of CPU time.
  cloud_.resize(static_cast<std::size_t>(options_.camera.width),
                static_cast<std::size_t>(options_.camera.height));
  path_.points.reserve(kPathReserve);
  path_.covariance.reserve(kPathReserve);
}

Pipeline::~Pipeline() = default;

void Pipeline::on_odometry(const OdometrySample& pose) { poses_.add(pose); }

FrameResult Pipeline::on_cloud(const PointCloudMessage& cloud) {
  FrameResult result;
  const Clock::time_point t0 = Clock::now();
  if (!layout_ || layout_point_step_ != cloud.point_step ||
      !same_fields(layout_fields_, cloud.fields)) {
    std::string error;
    layout_ = cloud_layout(cloud, error);
    layout_fields_ = cloud.fields;
    layout_point_step_ = cloud.point_step;
  }
  if (!layout_) {
    result.decode = DecodeStatus::kBadLayout;
    return result;
  }
  result.decode = decode_cloud(cloud, *layout_, cloud_);
  const Clock::time_point t_decoded = Clock::now();
  result.times.decode_s = seconds_between(t0, t_decoded);
  if (result.decode != DecodeStatus::kOk) return result;
  const std::optional<OdometrySample> pose = poses_.at(cloud.t_stamp_s, options_.max_pose_gap_s);
  if (!pose) {
    result.status = FrameStatus::kNoOdometry;
    return result;
  }
  result.status = FrameStatus::kPlanned;

  planning::PlannerInput input;
  input.t_s = cloud.t_stamp_s;
  input.uav.p_world = pose->p_world;
  input.uav.v_world = pose->v_world.value_or(Eigen::Vector3d::Zero());
  input.uav.yaw_rad = yaw_of(pose->q_world_body);
  if (!planner_reset_) {
    planning::Setpoint hold;
    hold.p_world = options_.hold_world.value_or(pose->p_world);
    hold.yaw_rad = options_.hold_world ? options_.hold_yaw_rad : input.uav.yaw_rad;
    planner_->reset(hold);
    planner_reset_ = true;
  }

  const detection::Detection detection = detector_.detect(cloud_);
  const Clock::time_point t_detected = Clock::now();
  result.times.detect_s = seconds_between(t_decoded, t_detected);  // with the pose look-up
  result.detection = detection.status;
  result.measurement = world_measurement(detection, *pose, options_.T_body_camera, cloud.t_stamp_s);
  if (result.measurement) {
    result.update = estimator_->update(*result.measurement).status;
    latest_detection_ = result.measurement->p_world;
    latest_detection_t_ = cloud.t_stamp_s;
    result.image = options_.camera.observe(detection.center_camera);
    input.image = result.image;
  }
  input.latest_detection_world = latest_detection_;
  input.latest_detection_t_s = latest_detection_t_;
  const Clock::time_point t_updated = Clock::now();
  result.times.update_s = seconds_between(t_detected, t_updated);

  result.estimate = estimator_->estimate();
  prediction::BallState ball;
  if (result.estimate) {
    ball = result.estimate->to_ball_state();
    input.ball = &ball;
    if (predictor_.predict(ball, path_) == prediction::PredictStatus::kOk) {
      input.path = &path_;
      result.path = &path_;
    }
  }
  const Clock::time_point t_predicted = Clock::now();
  result.times.predict_s = seconds_between(t_updated, t_predicted);
  result.setpoint = planner_->plan(input);
  result.has_setpoint = result.setpoint.finite();
  result.times.plan_s = seconds_between(t_predicted, Clock::now());
  return result;
}

}  // namespace intercept::ros
