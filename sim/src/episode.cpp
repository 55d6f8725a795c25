#include "intercept/sim/episode.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <ostream>
#include <sstream>

#include "intercept/prediction/error.hpp"
#include "intercept/sim/agent.hpp"
#include "intercept/sim/world.hpp"

namespace intercept::sim {
namespace {

void require(bool ok, const char* field, double value, const char* rule) {
  if (ok) return;
  std::ostringstream message;
  message << "episode: " << field << " must be " << rule << ", got " << value;
  throw Error(message.str());
}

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
  if (ball_path) {
    require(!ball_path->empty(), "ball_path", 0.0, "non-empty");
    require(std::abs(ball_path->dt_s() - physics_dt_s) <= 1e-12 * physics_dt_s, "ball_path.dt_s",
            ball_path->dt_s(), "equal to physics_dt_s");
    require(std::isfinite(ball_path->t0_s()) && (*ball_path)[0].p_world.allFinite(),
            "ball_path.t0_s", ball_path->t0_s(), "finite, with a finite first sample");
  }
  ball_truth.validate();
  quadrotor.validate();
  controller.validate();
  camera.validate();
  scene.validate();
  detector.validate();
  odometry.validate();
  camera_clock.validate();
  if (vio) vio->validate();
  estimator_config.validate();
  predictor_model.validate();
  predictor.validate();
  require(camera.rate_hz * physics_dt_s <= 1.0, "camera.rate_hz", camera.rate_hz,
          "at most one frame per physics step (<= 1 / physics_dt_s)");
  const double frames_in_flight =
      std::ceil((camera.latency_s + 4.0 * camera_clock.latency_jitter_sigma_s) * camera.rate_hz) +
      2.0;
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
  WorldBuffers world;
  AgentBuffers agent;
};

EpisodeRunner::EpisodeRunner() : buffers_(std::make_unique<Buffers>()) {}
EpisodeRunner::~EpisodeRunner() = default;

EpisodeResult EpisodeRunner::run(const EpisodeConfig& config, planning::Planner& planner,
                                 EpisodeObserver* observer) {
  config.validate();
  EpisodeResult result;
  EpisodeSummary& summary = result.summary;

  World world(config, buffers_->world);
  const OracleFeed oracle{&world.oracle_truth(), &world.ball_path()};
  Agent agent(config, planner, buffers_->agent, oracle, world.uav_estimate());
  if (config.record_log) {
    result.log.reserve(
        static_cast<std::size_t>(std::ceil(config.timeout_s * config.camera.rate_hz)) + 2);
  }

  const auto fault = [&](const char* what, double t) {
    summary.outcome = EpisodeOutcome::kFault;
    summary.fault = what;
    summary.t_end_s = t;
  };
  const auto deliver = [&](const FrameInFlight& frame, double t_now) {
    const QuadrotorState& uav = world.uav();
    const AgentFrameReport report = agent.on_frame(frame.message, world.uav_estimate(), t_now);
    summary.frames += 1;
    if (report.detected) summary.detections += 1;
    if (!config.record_log) return;
    FrameRecord record;
    record.frame = frame.message.frame;
    record.t_capture_s = frame.truth.t_exposure_s;
    record.t_delivered_s = t_now;
    record.ball_p_world = frame.truth.ball_p_world;
    record.ball_v_world = frame.truth.ball_v_world;
    record.detected = report.detected;
    record.clipped = report.clipped;
    if (report.detected) {
      record.detection_p_world = report.detection_p_world;
      record.detection_points = report.detection_points;
      record.detection_pixel = report.pixel;
      record.withheld = report.withheld;
    }
    if (report.updated) record.update_status = report.update_status;
    if (report.has_estimate) {
      record.has_estimate = true;
      record.estimate_p_world = report.estimate_p_world;
      record.estimate_v_world = report.estimate_v_world;
    }
    if (report.has_prediction) {
      record.has_prediction = true;
      record.predicted_end_t_s = report.predicted_end_t_s;
      record.predicted_end_world = report.predicted_end_world;
    }
    record.uav_p_world = uav.p_world;
    record.uav_v_world = uav.v_world;
    record.uav_yaw_rad = yaw_of(uav.q_world_body);
    record.uav_tilt_rad = tilt_of(uav.q_world_body);
    record.setpoint = report.setpoint;
    result.log.push_back(record);
  };

  // --- the clock ------------------------------------------------------------------------------
  summary.outcome = EpisodeOutcome::kTimeout;
  const std::int64_t total_ticks = world.total_ticks();
  std::int64_t tick = 0;
  std::int64_t end_tick = 0;
  for (; tick < total_ticks; ++tick) {
    const double t = world.t_of(tick);
    if (!world.sense(tick)) {
      fault("camera frame queue overflow", t);
      break;
    }
    while (const PoseMessage* pose = world.next_pose(tick)) {
      if (observer != nullptr) observer->on_pose(*pose);
      agent.on_pose(*pose);
    }
    while (const FrameInFlight* frame = world.next_frame(tick)) {
      if (observer != nullptr) observer->on_frame(frame->message);
      deliver(*frame, t);
    }

    world.step(agent.control(world.uav_estimate(), world.dt_s()));
    const double t_next = world.t_of(tick + 1);
    end_tick = tick + 1;

    // Outcome.
    if (!finite_state(world.uav())) {
      fault("the quadrotor state left the finite range", t_next);
      break;
    }
    const Eigen::Vector3d& ball_p = world.ball(tick + 1).p_world;
    if (!ball_p.allFinite()) {
      fault("the ball state left the finite range", t_next);
      break;
    }
    const double distance = (ball_p - world.uav().p_world).norm();
    summary.miss_distance_m = std::min(summary.miss_distance_m, distance);
    summary.t_end_s = t_next;
    if (distance <= config.catch_radius_m) {
      summary.outcome = EpisodeOutcome::kCaught;
      summary.intercepted = true;
      summary.time_to_intercept_s = t_next - world.release_t_s();
      break;
    }
    if (world.ball_flight_over(tick + 1)) {
      summary.outcome = EpisodeOutcome::kBallLanded;
      break;
    }
  }

  if (summary.outcome == EpisodeOutcome::kCaught) {
    // The closest approach: the ball goes on along its true path, the UAV held where it caught
    // it (for the metric only), until the path ends or the episode would have timed out.
    const Eigen::Vector3d uav_at_catch = world.uav().p_world;
    for (std::int64_t n = end_tick + 1; n <= total_ticks; ++n) {
      if (static_cast<std::size_t>(n) >= world.ball_path().size()) break;
      const Eigen::Vector3d& p = world.ball(n).p_world;
      summary.miss_distance_m = std::min(summary.miss_distance_m, (p - uav_at_catch).norm());
      if (world.ball_flight_over(n)) break;
    }
  }
  summary.accepted_updates = agent.accepted_updates();
  if (agent.last_path() != nullptr && summary.outcome != EpisodeOutcome::kFault) {
    summary.final_prediction_error_m =
        (agent.last_path()->at(summary.t_end_s).p_world - world.ball(end_tick).p_world).norm();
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
