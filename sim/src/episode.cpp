#include "intercept/sim/episode.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <ostream>
#include <sstream>

#include "intercept/prediction/error.hpp"
#include "intercept/sim/oracle_estimator.hpp"
#include "intercept/sim/random.hpp"

namespace intercept::sim {
namespace {

void require(bool ok, const char* field, double value, const char* rule) {
  if (ok) return;
  std::ostringstream message;
  message << "episode: " << field << " must be " << rule << ", got " << value;
  throw Error(message.str());
}

// Random streams split off the episode seed, one per consumer, so adding draws
// in one sub-system never shifts another's.
enum Stream : std::uint64_t { kCameraStream = 1, kOdometryStream = 2 };

struct PendingFrame {
  int frame = 0;
  std::int64_t deliver_tick = 0;
  double t_capture_s = 0.0;
  Eigen::Vector3d ball_p_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d ball_v_world = Eigen::Vector3d::Zero();
  bool detected = false;
  bool clipped = false;
  int points = 0;
  estimation::Measurement measurement;
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
};

double tilt_of(const Eigen::Quaterniond& q_world_body) {
  const double cos_tilt = q_world_body.toRotationMatrix()(2, 2);
  return std::acos(std::clamp(cos_tilt, -1.0, 1.0));
}

double yaw_of(const Eigen::Quaterniond& q_world_body) {
  const Eigen::Matrix3d R = q_world_body.toRotationMatrix();
  return std::atan2(R(1, 0), R(0, 0));
}

bool finite_state(const QuadrotorState& s) {
  return s.p_world.allFinite() && s.v_world.allFinite() && s.q_world_body.coeffs().allFinite() &&
         s.w_body.allFinite() && s.rotor_speed.allFinite();
}

}  // namespace

prediction::PredictorOptions EpisodeConfig::default_predictor_options() {
  prediction::PredictorOptions options;
  options.integrator = prediction::IntegratorKind::kRk45;
  options.rk45_tolerance = 1e-6;  // ~1e-5 m over a 1 s path: far below the estimate's error
  options.dt_s = 0.01;
  options.max_horizon_s = 5.0;
  options.stop = prediction::StopRule::ground(0.0);
  return options;
}

void EpisodeConfig::validate() const {
  require(std::isfinite(physics_dt_s) && physics_dt_s > 0.0 && physics_dt_s <= 0.0025,
          "physics_dt_s", physics_dt_s, "in (0, 0.0025] s");
  require(std::isfinite(timeout_s) && timeout_s > 0.0 && timeout_s <= 600.0, "timeout_s", timeout_s,
          "in (0, 600] s");
  require(carry_duration_s >= 0.0, "carry_duration_s", carry_duration_s, ">= 0");
  require(std::isfinite(catch_radius_m) && catch_radius_m > 0.0, "catch_radius_m", catch_radius_m,
          "finite and > 0");
  require(uav_start_world.allFinite(), "uav_start_world", uav_start_world.norm(), "finite");
  require(std::isfinite(uav_start_yaw_rad), "uav_start_yaw_rad", uav_start_yaw_rad, "finite");
  require(std::isfinite(ball_launch.t_s) && ball_launch.p_world.allFinite() &&
              ball_launch.v_world.allFinite() && ball_launch.spin_world.allFinite(),
          "ball_launch", ball_launch.p_world.norm() + ball_launch.v_world.norm(), "finite");
  ball_truth.validate();
  quadrotor.validate();
  controller.validate();
  camera.validate();
  scene.validate();
  detector.validate();
  odometry.validate();
  estimator_config.validate();
  predictor_model.validate();
  predictor.validate();
  require(camera.rate_hz * physics_dt_s <= 1.0, "camera.rate_hz", camera.rate_hz,
          "at most one frame per physics step (<= 1 / physics_dt_s)");
  const double frames_in_flight = std::ceil(camera.latency_s * camera.rate_hz) + 2.0;
  require(frames_in_flight <= 64.0, "camera.latency_s", camera.latency_s,
          "at most 62 frame periods");
}

const char* to_string(EpisodeOutcome outcome) {
  switch (outcome) {
    case EpisodeOutcome::kCaught:
      return "caught";
    case EpisodeOutcome::kBallLanded:
      return "ball-landed";
    case EpisodeOutcome::kTimeout:
      return "timeout";
    case EpisodeOutcome::kFault:
      return "fault";
  }
  return "unknown";
}

struct EpisodeRunner::Buffers {
  detection::ColoredCloud cloud;
  prediction::PredictedPath path;
  prediction::PredictedPath last_path;
  BallTruthLog truth_log;
  std::vector<PendingFrame> pending = std::vector<PendingFrame>(64);
};

EpisodeRunner::EpisodeRunner() : buffers_(std::make_unique<Buffers>()) {}
EpisodeRunner::~EpisodeRunner() = default;

EpisodeResult EpisodeRunner::run(const EpisodeConfig& config, planning::Planner& planner) {
  config.validate();
  Buffers& buffers = *buffers_;
  EpisodeResult result;
  EpisodeSummary& summary = result.summary;

  // --- set up ---------------------------------------------------------------------------------
  Rng master(config.seed);
  Rng camera_rng = master.split(kCameraStream);
  Rng odometry_rng = master.split(kOdometryStream);

  BallTruth ball(config.ball_truth);
  ball.launch(config.ball_launch);
  const double ball_radius = ball.radius_m();
  Eigen::Vector3d ball_p = config.ball_launch.p_world;
  Eigen::Vector3d ball_v = config.ball_motion == BallMotion::kHeld ? Eigen::Vector3d::Zero()
                                                                   : config.ball_launch.v_world;

  QuadrotorState uav_start;
  uav_start.p_world = config.uav_start_world;
  uav_start.q_world_body =
      Eigen::Quaterniond(Eigen::AngleAxisd(config.uav_start_yaw_rad, Eigen::Vector3d::UnitZ()));
  Quadrotor uav(config.quadrotor, uav_start);
  {
    QuadrotorState hovering = uav.state();
    hovering.rotor_speed = Eigen::Vector4d::Constant(uav.hover_rotor_speed());
    uav.set_state(hovering);
  }
  PositionController controller(config.controller, config.quadrotor);
  controller.reset(uav.state());

  DepthCamera camera(config.camera);
  const bool rendered = config.camera.mode == CameraMode::kRendered;
  detection::DetectorOptions detector_options = config.detector;
  detector_options.depth_noise = config.camera.noise;
  detection::Detector detector(detector_options);
  Scene scene = config.scene;
  scene.ball.radius_m = ball_radius;
  scene.ball.present = true;
  const Odometry odometry(config.odometry);

  buffers.truth_log.clear();
  const auto frames_expected =
      static_cast<std::size_t>(std::ceil(config.timeout_s * config.camera.rate_hz)) + 2;
  buffers.truth_log.reserve(frames_expected);
  const std::unique_ptr<estimation::Estimator> estimator =
      make_episode_estimator(config.estimator, config.estimator_config, buffers.truth_log);
  const prediction::Predictor predictor(prediction::FlightModel(config.predictor_model),
                                        config.predictor);
  prediction::PredictedPath& path = buffers.path;
  prediction::PredictedPath& last_path = buffers.last_path;
  last_path.clear();
  bool has_last_path = false;

  planning::Setpoint setpoint;
  setpoint.p_world = config.uav_start_world;
  setpoint.yaw_rad = config.uav_start_yaw_rad;
  planner.reset(setpoint);

  if (config.record_log) result.log.reserve(frames_expected);
  std::optional<Eigen::Vector3d> latest_detection;
  double latest_detection_t = 0.0;

  const double dt = config.physics_dt_s;
  const double t0 = config.ball_launch.t_s;
  const auto total_ticks = static_cast<std::int64_t>(std::llround(config.timeout_s / dt));
  const auto latency_ticks = static_cast<std::int64_t>(std::llround(config.camera.latency_s / dt));
  const double frame_period = 1.0 / config.camera.rate_hz;
  int next_frame = 0;
  const auto capture_tick = [&](int frame) {
    // The first tick at or after frame / rate (1e-9 guards the rounding of exact multiples).
    return static_cast<std::int64_t>(std::ceil(frame * frame_period / dt - 1e-9));
  };
  std::int64_t next_capture = capture_tick(0);
  std::size_t pending_head = 0, pending_count = 0;
  const std::size_t pending_capacity = buffers.pending.size();

  const auto fault = [&](const char* what, double t) {
    summary.outcome = EpisodeOutcome::kFault;
    summary.fault = what;
    summary.t_end_s = t;
  };

  // --- per-frame processing at delivery -----------------------------------------------------
  const auto deliver = [&](const PendingFrame& frame, double t_now) {
    FrameRecord record;
    record.frame = frame.frame;
    record.t_capture_s = frame.t_capture_s;
    record.t_delivered_s = t_now;
    record.ball_p_world = frame.ball_p_world;
    record.ball_v_world = frame.ball_v_world;
    record.detected = frame.detected;
    record.detection_points = frame.points;
    if (frame.detected) record.detection_pixel = frame.pixel;
    record.clipped = frame.clipped;
    summary.frames += 1;

    planning::PlannerInput input;
    input.t_s = t_now;
    const QuadrotorState& state = uav.state();
    input.uav.p_world = state.p_world;
    input.uav.v_world = state.v_world;
    input.uav.yaw_rad = yaw_of(state.q_world_body);

    if (frame.detected) {
      summary.detections += 1;
      record.detection_p_world = frame.measurement.p_world;
      // A clipped ball still tells the planner where to look; only the estimator is spared it.
      record.withheld = frame.clipped && config.reject_clipped_detections;
      if (!record.withheld) {
        const estimation::UpdateResult update = estimator->update(frame.measurement);
        record.update_status = update.status;
        if (estimation::accepted(update.status)) summary.accepted_updates += 1;
      }
      latest_detection = frame.measurement.p_world;
      latest_detection_t = frame.t_capture_s;
      planning::ImageObservation image;
      const auto& intrinsics = camera.intrinsics();
      image.offset_normalized =
          Eigen::Vector2d((frame.pixel.x() - intrinsics.cx()) / intrinsics.cx(),
                          (frame.pixel.y() - intrinsics.cy()) / intrinsics.cy());
      input.image = image;
    }
    input.latest_detection_world = latest_detection;
    input.latest_detection_t_s = latest_detection_t;

    const std::optional<estimation::Estimate> estimate = estimator->estimate();
    prediction::BallState ball_state;
    if (estimate) {
      record.has_estimate = true;
      record.estimate_p_world = estimate->p_world;
      record.estimate_v_world = estimate->v_world;
      if (config.predict_covariance) {
        ball_state = estimate->to_ball_state();
      } else {  // the mean only: no covariance copied per frame just to be dropped
        ball_state.t_s = estimate->t_s;
        ball_state.p_world = estimate->p_world;
        ball_state.v_world = estimate->v_world;
        ball_state.drag_k = estimate->drag_k;
        ball_state.spin_world = estimate->spin_world.value_or(Eigen::Vector3d::Zero());
      }
      input.ball = &ball_state;
      if (predictor.predict(ball_state, path) == prediction::PredictStatus::kOk) {
        record.has_prediction = true;
        record.predicted_end_t_s = path.final().t_s;
        record.predicted_end_world = path.final().p_world;
        input.path = &path;
      }
    }
    const planning::Setpoint planned = planner.plan(input);
    if (planned.finite()) setpoint = planned;  // a planner fault never reaches the controller
    if (record.has_prediction) {
      std::swap(path, last_path);
      has_last_path = true;
    }
    record.uav_p_world = state.p_world;
    record.uav_v_world = state.v_world;
    record.uav_yaw_rad = input.uav.yaw_rad;
    record.uav_tilt_rad = tilt_of(state.q_world_body);
    record.setpoint = setpoint;
    if (config.record_log) result.log.push_back(record);
  };

  // --- the clock ------------------------------------------------------------------------------
  summary.outcome = EpisodeOutcome::kTimeout;
  std::int64_t tick = 0;
  double t = t0;
  bool done = false;
  for (; tick < total_ticks && !done; ++tick) {
    t = t0 + static_cast<double>(tick) * dt;

    // Capture.
    if (tick == next_capture) {
      PendingFrame frame;
      frame.frame = next_frame;
      frame.t_capture_s = t;
      frame.deliver_tick = tick + latency_ticks;
      frame.ball_p_world = ball_p;
      frame.ball_v_world = ball_v;
      BallTruthLog::Entry truth;
      truth.t_s = t;
      truth.p_world = ball_p;
      truth.v_world = ball_v;
      truth.spin_world =
          config.ball_motion == BallMotion::kFree ? ball.spin_world() : Eigen::Vector3d::Zero();
      truth.drag_k = config.ball_motion == BallMotion::kFree ? ball.drag_parameter() : 0.0;
      buffers.truth_log.record(truth);

      const QuadrotorState& state = uav.state();
      const Eigen::Isometry3d T_world_camera =
          camera.world_camera_pose(state.p_world, state.q_world_body);
      const Pose reported = odometry.sample({state.p_world, state.q_world_body}, odometry_rng);
      const Eigen::Isometry3d T_world_camera_reported =
          camera.world_camera_pose(reported.p_world, reported.q_world_body);
      scene.ball.p_world = ball_p;
      if (rendered) {
        camera.render(scene, T_world_camera, camera_rng, buffers.cloud);
        const detection::Detection detection = detector.detect(buffers.cloud);
        frame.clipped = detection.found() && detection.touches_border;
        if (detection.found()) {
          const auto measurement = detection::to_world_measurement(
              detection, T_world_camera_reported, t, config.measurement_point);
          if (measurement) {
            frame.detected = true;
            frame.measurement = *measurement;
            frame.points = static_cast<int>(detection.points);
            const auto pixel = camera.project(detection.center_camera);
            frame.pixel = pixel
                              ? *pixel
                              : Eigen::Vector2d(camera.intrinsics().cx(), camera.intrinsics().cy());
          }
        }
      } else {
        const CapMeasurement cap = camera.measure(scene, T_world_camera, camera_rng);
        frame.clipped = cap.status == CapStatus::kClipped && cap.pixel_count > 0;
        if (cap.visible() && cap.pixel_count > 0) {
          Eigen::Vector3d p_camera = cap.centroid_camera;
          if (config.measurement_point == detection::DetectionPoint::kCenter) {
            p_camera += cap.center_camera - cap.expected_centroid_camera;
          }
          const Eigen::Matrix3d R_wc = T_world_camera_reported.linear();
          frame.detected = true;
          frame.measurement.t_s = t;
          frame.measurement.p_world = T_world_camera_reported * p_camera;
          frame.measurement.R = R_wc * cap.covariance * R_wc.transpose();
          frame.points = cap.pixel_count;
          frame.pixel = cap.pixel;
        }
      }
      if (pending_count == pending_capacity) {
        fault("camera frame queue overflow", t);
        break;
      }
      buffers.pending[(pending_head + pending_count) % pending_capacity] = frame;
      pending_count += 1;
      next_frame += 1;
      next_capture = capture_tick(next_frame);
    }

    // Delivery, in capture order.
    while (pending_count > 0 && buffers.pending[pending_head].deliver_tick <= tick) {
      deliver(buffers.pending[pending_head], t);
      pending_head = (pending_head + 1) % pending_capacity;
      pending_count -= 1;
    }

    // Control and physics.
    const Eigen::Vector4d command = controller.update(uav.state(), setpoint, dt);
    uav.step(command, dt);
    switch (config.ball_motion) {
      case BallMotion::kFree:
        ball.step(dt);
        ball_p = ball.p_world();
        ball_v = ball.v_world();
        break;
      case BallMotion::kHeld:
        break;
      case BallMotion::kConstantVelocity: {
        const double carried =
            std::min(static_cast<double>(tick + 1) * dt, config.carry_duration_s);
        ball_p = config.ball_launch.p_world + config.ball_launch.v_world * carried;
        if (static_cast<double>(tick + 1) * dt >= config.carry_duration_s) ball_v.setZero();
        break;
      }
    }
    const double t_next = t0 + static_cast<double>(tick + 1) * dt;

    // Outcome.
    if (!finite_state(uav.state())) {
      fault("the quadrotor state left the finite range", t_next);
      break;
    }
    if (!ball_p.allFinite()) {
      fault("the ball state left the finite range", t_next);
      break;
    }
    const double distance = (ball_p - uav.state().p_world).norm();
    summary.miss_distance_m = std::min(summary.miss_distance_m, distance);
    summary.t_end_s = t_next;
    if (distance <= config.catch_radius_m) {
      summary.outcome = EpisodeOutcome::kCaught;
      summary.intercepted = true;
      summary.time_to_intercept_s = t_next - t0;
      done = true;
    } else if (scene.has_ground && ball_p.z() <= scene.ground_height_m + ball_radius) {
      summary.outcome = EpisodeOutcome::kBallLanded;
      done = true;
    }
  }

  if (has_last_path && summary.outcome != EpisodeOutcome::kFault) {
    summary.final_prediction_error_m = (last_path.at(summary.t_end_s).p_world - ball_p).norm();
  }
  return result;
}

void write_log_csv(std::ostream& out, const std::vector<FrameRecord>& log) {
  out << "frame,t_capture_s,t_delivered_s,ball_x,ball_y,ball_z,ball_vx,ball_vy,ball_vz,"
         "detected,clipped,detection_x,detection_y,detection_z,detection_points,detection_u,"
         "detection_v,"
         "update_status,has_estimate,estimate_x,estimate_y,estimate_z,estimate_vx,estimate_vy,"
         "estimate_vz,has_prediction,predicted_end_t_s,predicted_end_x,predicted_end_y,"
         "predicted_end_z,uav_x,uav_y,uav_z,uav_vx,uav_vy,uav_vz,uav_yaw_rad,uav_tilt_rad,"
         "setpoint_x,setpoint_y,setpoint_z,setpoint_yaw_rad\n";
  char buffer[32];
  const auto number = [&](double value) {
    std::snprintf(buffer, sizeof buffer, "%.17g", value);
    out << buffer;
  };
  const auto vec = [&](const auto& v) {
    for (int i = 0; i < v.size(); ++i) {
      out << ',';
      number(v[i]);
    }
  };
  for (const FrameRecord& r : log) {
    out << r.frame << ',';
    number(r.t_capture_s);
    out << ',';
    number(r.t_delivered_s);
    vec(r.ball_p_world);
    vec(r.ball_v_world);
    out << ',' << (r.detected ? 1 : 0) << ',' << (r.clipped ? 1 : 0);
    vec(r.detection_p_world);
    out << ',' << r.detection_points;
    vec(r.detection_pixel);
    out << ','
        << (!r.detected  ? "none"
            : r.withheld ? "withheld"
                         : estimation::to_string(r.update_status))
        << ',' << (r.has_estimate ? 1 : 0);
    vec(r.estimate_p_world);
    vec(r.estimate_v_world);
    out << ',' << (r.has_prediction ? 1 : 0) << ',';
    number(r.predicted_end_t_s);
    vec(r.predicted_end_world);
    vec(r.uav_p_world);
    vec(r.uav_v_world);
    out << ',';
    number(r.uav_yaw_rad);
    out << ',';
    number(r.uav_tilt_rad);
    vec(r.setpoint.p_world);
    out << ',';
    number(r.setpoint.yaw_rad);
    out << '\n';
  }
}

EpisodeResult run_episode(const EpisodeConfig& config, planning::Planner& planner) {
  EpisodeRunner runner;
  return runner.run(config, planner);
}

}  // namespace intercept::sim
