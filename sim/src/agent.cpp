#include "intercept/sim/agent.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include "intercept/detection/detection.hpp"

namespace intercept::sim {
namespace {

double yaw_of(const Eigen::Quaterniond& q_world_body) {
  const Eigen::Matrix3d R = q_world_body.toRotationMatrix();
  return std::atan2(R(1, 0), R(0, 0));
}

std::unique_ptr<estimation::Estimator> make_agent_estimator(const EpisodeConfig& config,
                                                            const OracleFeed& oracle,
                                                            const BallTruthLog& no_truth) {
  const BallTruthLog& truth = oracle.states != nullptr ? *oracle.states : no_truth;
  return make_episode_estimator(config.estimator, config.estimator_config, truth);
}

const BallTruthLog& empty_truth_log() {
  static const BallTruthLog empty;
  return empty;
}

}  // namespace

Agent::Agent(const EpisodeConfig& config, planning::Planner& planner, AgentBuffers& buffers,
             const OracleFeed& oracle, const QuadrotorState& uav_estimate)
    : config_(config),
      planner_(planner),
      buffers_(buffers),
      oracle_(config.estimator == "oracle" ? oracle : OracleFeed{}),
      calibration_(config.camera),
      // The camera's calibration (noise model, matcher) known on board, as the detector's model.
      detector_(detector_options_for(config.camera, config.detector)),
      estimator_(make_agent_estimator(config, oracle_, empty_truth_log())),
      predictor_(prediction::FlightModel(config.predictor_model), config.predictor),
      controller_(config.controller, config.quadrotor) {
  if (!config.oracle_sees_true_path) oracle_.path = nullptr;
  controller_.reset(uav_estimate);
  setpoint_.p_world = config.uav_start_world;
  setpoint_.yaw_rad = config.uav_start_yaw_rad;
  planner_.reset(setpoint_);
  buffers_.path.clear();
  buffers_.last_path.clear();
}

Agent::~Agent() = default;

void Agent::on_pose(const PoseMessage& pose) {
  std::vector<PoseMessage>& ring = buffers_.poses;
  ring[(pose_head_ + pose_count_) % ring.size()] = pose;
  if (pose_count_ < ring.size()) {
    pose_count_ += 1;
  } else {
    pose_head_ = (pose_head_ + 1) % ring.size();
  }
}

std::optional<Agent::CameraPose> Agent::world_camera_at(double t_stamp_s) const {
  if (pose_count_ == 0) return std::nullopt;
  const std::vector<PoseMessage>& ring = buffers_.poses;
  const auto at = [&](std::size_t i) -> const PoseMessage& {
    return ring[(pose_head_ + i) % ring.size()];
  };
  const auto pose_of = [&](const Eigen::Vector3d& p, const Eigen::Quaterniond& q,
                           const PoseMessage& m) {
    return CameraPose{calibration_.world_camera_pose(p, q), m.position_sigma_m,
                      m.attitude_sigma_rad};
  };
  // Newest first: a frame's pose is usually among the latest.
  for (std::size_t k = pose_count_; k-- > 0;) {
    const PoseMessage& later = at(k);
    if (later.t_stamp_s == t_stamp_s) return pose_of(later.p_world, later.q_world_body, later);
    if (later.t_stamp_s < t_stamp_s) {
      if (k + 1 == pose_count_) {  // newer than every pose: the newest, at constant velocity
        return pose_of(later.p_world + (t_stamp_s - later.t_stamp_s) * later.v_world,
                       later.q_world_body, later);
      }
      const PoseMessage& next = at(k + 1);
      const double s = (t_stamp_s - later.t_stamp_s) / (next.t_stamp_s - later.t_stamp_s);
      return pose_of(later.p_world + s * (next.p_world - later.p_world),
                     later.q_world_body.slerp(s, next.q_world_body), later);
    }
  }
  return pose_of(at(0).p_world, at(0).q_world_body, at(0));  // older than every message kept
}

void Agent::add_pose_uncertainty(const CameraPose& pose, estimation::Measurement& measurement) {
  if (pose.position_sigma_m == 0.0 && pose.attitude_sigma_rad == 0.0) return;
  const Eigen::Vector3d r = measurement.p_world - pose.T_world_camera.translation();
  const double s_p2 = pose.position_sigma_m * pose.position_sigma_m;
  const double s_a2 = pose.attitude_sigma_rad * pose.attitude_sigma_rad;
  measurement.R += s_p2 * Eigen::Matrix3d::Identity() +
                   s_a2 * (r.squaredNorm() * Eigen::Matrix3d::Identity() - r * r.transpose());
}

bool Agent::measure(const CameraMessage& frame, const CameraPose& pose, AgentFrameReport& report,
                    estimation::Measurement& measurement) {
  const Eigen::Isometry3d& T_world_camera = pose.T_world_camera;
  if (frame.cloud != nullptr) {
    const detection::Detection detection = detector_.detect(*frame.cloud);
    report.clipped = detection.found() && detection.touches_border;
    if (!detection.found()) return false;
    const auto world = detection::to_world_measurement(detection, T_world_camera, frame.t_stamp_s,
                                                       config_.measurement_point);
    if (!world) return false;
    measurement = *world;
    add_pose_uncertainty(pose, measurement);
    report.detection_points = static_cast<int>(detection.points);
    const auto pixel = calibration_.project(detection.center_camera);
    report.pixel =
        pixel ? *pixel
              : Eigen::Vector2d(calibration_.intrinsics().cx(), calibration_.intrinsics().cy());
    return true;
  }
  const BlobReport& blob = frame.blob;
  report.clipped = blob.clipped;
  if (!blob.found) return false;
  const Eigen::Matrix3d R_wc = T_world_camera.linear();
  measurement.t_s = frame.t_stamp_s;
  measurement.p_world = T_world_camera * blob.p_camera;
  measurement.R = R_wc * blob.R_camera * R_wc.transpose();
  add_pose_uncertainty(pose, measurement);
  report.detection_points = blob.pixel_count;
  report.pixel = blob.pixel;
  return true;
}

bool Agent::true_path_from(double t_stamp_s) {
  const BallTruthLog::Entry* entry = oracle_.states->find(t_stamp_s);
  if (entry == nullptr || oracle_.path->empty()) return false;
  const BallTrajectory& truth = *oracle_.path;
  const prediction::StopRule& stop = predictor_.options().stop;
  const auto surface = [&](const Eigen::Vector3d& p) { return stop.normal.dot(p) - stop.offset_m; };
  const bool has_surface = stop.kind != prediction::StopRule::Kind::kHorizon;
  const double horizon = stop.kind == prediction::StopRule::Kind::kHorizon
                             ? std::min(stop.horizon_s, predictor_.options().max_horizon_s)
                             : predictor_.options().max_horizon_s;
  const auto n0 = static_cast<std::size_t>(entry->tick);
  if (n0 >= truth.size()) return false;
  // The surface's side at the start (the ground rule waits until the ball is above it).
  const double g0 = surface(truth[n0].p_world);
  double side =
      g0 > 0.0 ? 1.0 : (g0 < 0.0 && stop.kind == prediction::StopRule::Kind::kPlane ? -1.0 : 0.0);
  const auto stride = static_cast<std::size_t>(std::max(1.0, std::round(0.01 / truth.dt_s())));
  prediction::PredictedPath& path = buffers_.path;
  path.clear();
  path.stop_reason = prediction::StopReason::kHorizon;
  const auto point = [&](std::size_t n) {
    return prediction::PathPoint{truth.t_of(n), truth[n].p_world, truth[n].v_world};
  };
  path.points.push_back(point(n0));
  double g_prev = g0;
  for (std::size_t n = n0 + 1; n < truth.size(); ++n) {
    if (truth.t_of(n) - truth.t_of(n0) > horizon) {
      path.stop_reason = prediction::StopReason::kMaxHorizon;
      break;
    }
    const double g = surface(truth[n].p_world);
    if (has_surface && side != 0.0 && g * side <= 0.0) {
      const double s = g_prev / (g_prev - g);  // linear crossing between samples n-1 and n
      const prediction::PathPoint a = point(n - 1), b = point(n);
      path.points.push_back({a.t_s + s * (b.t_s - a.t_s), a.p_world + s * (b.p_world - a.p_world),
                             a.v_world + s * (b.v_world - a.v_world)});
      path.stop_reason = prediction::StopReason::kCrossing;
      break;
    }
    if (side == 0.0 && g > 0.0) side = 1.0;
    g_prev = g;
    if ((n - n0) % stride == 0 || n + 1 == truth.size()) path.points.push_back(point(n));
  }
  path.steps = static_cast<int>(path.points.size()) - 1;
  return path.points.size() >= 2;
}

std::optional<estimation::Measurement> Agent::measurement_of(const CameraMessage& frame,
                                                             bool& clipped) {
  AgentFrameReport report;
  estimation::Measurement measurement;
  const std::optional<CameraPose> pose = world_camera_at(frame.t_stamp_s);
  const bool found = pose && measure(frame, *pose, report, measurement);
  clipped = report.clipped;
  if (!found) return std::nullopt;
  return measurement;
}

AgentFrameReport Agent::on_frame(const CameraMessage& frame, const QuadrotorState& uav_estimate,
                                 double t_now) {
  AgentFrameReport report;
  planning::PlannerInput input;
  input.t_s = t_now;
  input.uav.p_world = uav_estimate.p_world;
  input.uav.v_world = uav_estimate.v_world;
  input.uav.yaw_rad = yaw_of(uav_estimate.q_world_body);

  estimation::Measurement measurement;
  const std::optional<CameraPose> pose = world_camera_at(frame.t_stamp_s);
  if (pose && measure(frame, *pose, report, measurement)) {
    report.detected = true;
    report.detection_p_world = measurement.p_world;
    // A clipped ball still tells the planner where to look; only the estimator is spared it.
    report.withheld = report.clipped && config_.reject_clipped_detections;
    if (!report.withheld) {
      const estimation::UpdateResult update = estimator_->update(measurement);
      report.updated = true;
      report.update_status = update.status;
      if (estimation::accepted(update.status)) accepted_updates_ += 1;
    }
    latest_detection_ = measurement.p_world;
    latest_detection_t_ = frame.t_stamp_s;
    planning::ImageObservation image;
    const CameraIntrinsics& intrinsics = calibration_.intrinsics();
    image.offset_normalized =
        Eigen::Vector2d((report.pixel.x() - intrinsics.cx()) / intrinsics.cx(),
                        (report.pixel.y() - intrinsics.cy()) / intrinsics.cy());
    input.image = image;
  }
  input.latest_detection_world = latest_detection_;
  input.latest_detection_t_s = latest_detection_t_;

  const std::optional<estimation::Estimate> estimate = estimator_->estimate();
  prediction::BallState ball_state;
  prediction::PredictedPath& path = buffers_.path;
  if (estimate) {
    report.has_estimate = true;
    report.estimate_p_world = estimate->p_world;
    report.estimate_v_world = estimate->v_world;
    if (config_.predict_covariance || planner_.uses_covariance()) {
      ball_state = estimate->to_ball_state();
    } else {  // the mean only: no covariance copied per frame just to be dropped
      ball_state.t_s = estimate->t_s;
      ball_state.p_world = estimate->p_world;
      ball_state.v_world = estimate->v_world;
      ball_state.drag_k = estimate->drag_k;
      ball_state.spin_world = estimate->spin_world.value_or(Eigen::Vector3d::Zero());
    }
    input.ball = &ball_state;
    const bool predicted = oracle_.path != nullptr ? true_path_from(estimate->t_s)
                                                   : predictor_.predict(ball_state, path) ==
                                                         prediction::PredictStatus::kOk;
    if (predicted) {
      report.has_prediction = true;
      report.predicted_end_t_s = path.final().t_s;
      report.predicted_end_world = path.final().p_world;
      input.path = &path;
    }
  }
  const planning::Setpoint planned = planner_.plan(input);
  if (planned.finite()) setpoint_ = planned;  // a planner fault never reaches the controller
  if (report.has_prediction) {
    std::swap(buffers_.path, buffers_.last_path);
    has_last_path_ = true;
  }
  report.setpoint = setpoint_;
  return report;
}

Eigen::Vector4d Agent::control(const QuadrotorState& uav_estimate, double dt_s) {
  return controller_.update(uav_estimate, setpoint_, dt_s);
}

}  // namespace intercept::sim
