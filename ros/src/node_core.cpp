#include "intercept/ros/node_core.hpp"

#include "intercept/ros/pipeline.hpp"

namespace intercept::ros {

struct NodeCore::Impl {
  explicit Impl(const PipelineOptions& options) : pipeline(options) {}
  Pipeline pipeline;
};

NodeCore::NodeCore(const NodeSettings& settings)
    : impl_(std::make_unique<Impl>(pipeline_options(settings))),
      has_mount_(settings.extrinsics.has_value()) {
  frame_.path.reserve(1024);  // the predicted path's points, as the pipeline's own buffer
}

NodeCore::~NodeCore() = default;

void NodeCore::set_mount(const Eigen::Isometry3d& T_body_camera) {
  impl_->pipeline.set_mount(T_body_camera);
  has_mount_ = true;
}

void NodeCore::on_odometry(const OdometrySample& pose) { impl_->pipeline.on_odometry(pose); }

const NodeFrame& NodeCore::on_cloud(const PointCloudMessage& cloud) {
  frame_.detected = false;
  frame_.has_setpoint = false;
  frame_.has_estimate = false;
  frame_.path.clear();
  frame_.decode_s = frame_.detect_s = frame_.update_s = frame_.predict_s = frame_.plan_s = 0.0;
  if (!has_mount_) {
    frame_.status = "no-mount";
    return frame_;
  }
  const FrameResult result = impl_->pipeline.on_cloud(cloud);
  frame_.decode_s = result.times.decode_s;
  frame_.detect_s = result.times.detect_s;
  frame_.update_s = result.times.update_s;
  frame_.predict_s = result.times.predict_s;
  frame_.plan_s = result.times.plan_s;
  frame_.status = to_string(result.status);
  frame_.detected = result.measurement.has_value();
  frame_.has_setpoint = result.status == FrameStatus::kPlanned && result.has_setpoint;
  if (frame_.has_setpoint) {
    frame_.setpoint_world = result.setpoint.p_world;
    frame_.setpoint_yaw_rad = result.setpoint.yaw_rad;
  }
  if (result.estimate) {
    frame_.has_estimate = true;
    frame_.estimate_t_s = result.estimate->t_s;
    frame_.estimate_world = result.estimate->p_world;
    if (result.estimate->covariance.rows() >= 3) {
      frame_.estimate_covariance = result.estimate->covariance.topLeftCorner<3, 3>();
    } else {
      frame_.estimate_covariance.setZero();
    }
  }
  if (result.path != nullptr) {
    for (const prediction::PathPoint& point : result.path->points) {
      frame_.path.emplace_back(point.t_s, point.p_world);
    }
  }
  return frame_;
}

}  // namespace intercept::ros
