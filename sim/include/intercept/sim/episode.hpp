#pragma once
// One closed-loop episode: a World (world.hpp: the ball's true path, the quadrotor, the
// camera's exposures, the odometry) and an Agent (agent.hpp: detector, estimator, predictor,
// planner, controller) that sees only what the sensors deliver; until the ball is caught, its
// flight ends (it lands, or a recorded flight reaches its impact), or the episode times out.
//
// Clock: a fixed physics step (default 1 ms). Camera frame k is exposed at the first physics
// tick at or after k / rate_hz and delivered latency_s later, with the camera clock's timing
// errors (camera_clock.hpp). At delivery: detection -> world-frame measurement (with the
// odometry's pose at the frame's stamp) -> estimator update -> prediction -> plan; every tick
// the controller flies to the latest setpoint from the UAV's estimated state. Every random draw
// comes from streams split off the episode's seed, so one seed gives the same log, byte for
// byte, and different seeds differ.
//
// Frames: world ENU (z up), body FLU, camera optical (x right, y down, z forward). Caught: the
// ball's centre within catch_radius_m of the UAV's centre (0.2 m, as in the seed paper's own
// code), tested every physics step. Landed: the ball's centre reaches ground_height + radius.
// Miss distance: the closest approach on the physics grid of the ball's true path to the UAV's
// centre, the ball going on along its path after a catch and the UAV held at its pose at the
// catch (for the metric only); caught <=> miss_distance_m <= catch_radius_m.

#include <Eigen/Core>

#include <cstdint>
#include <iosfwd>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "intercept/detection/detector.hpp"
#include "intercept/estimation/estimator_config.hpp"
#include "intercept/estimation/measurement.hpp"
#include "intercept/planning/planner.hpp"
#include "intercept/prediction/predictor.hpp"
#include "intercept/sim/controller.hpp"
#include "intercept/sim/depth_camera.hpp"
#include "intercept/sim/episode_config.hpp"
#include "intercept/sim/odometry.hpp"
#include "intercept/sim/quadrotor.hpp"
#include "intercept/sim/sensor_messages.hpp"

namespace intercept::sim {

enum class EpisodeOutcome {
  kCaught,      ///< ball centre within the catch radius of the UAV centre
  kBallLanded,  ///< the ball reached the ground first
  kTimeout,     ///< neither before timeout_s
  kFault        ///< the simulation left the finite range (reported, not thrown)
};
const char* to_string(EpisodeOutcome outcome);

/// One camera frame, as delivered (NaN where something is absent).
struct FrameRecord {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  int frame = 0;
  double t_capture_s = 0.0;
  double t_delivered_s = 0.0;
  // Truth at capture.
  Eigen::Vector3d ball_p_world = Eigen::Vector3d::Constant(kNaN);
  Eigen::Vector3d ball_v_world = Eigen::Vector3d::Constant(kNaN);
  // Detection (world frame, through the odometry pose).
  bool detected = false;
  Eigen::Vector3d detection_p_world = Eigen::Vector3d::Constant(kNaN);
  int detection_points = 0;
  bool clipped = false;   ///< the ball touched the image border
  bool withheld = false;  ///< clipped and kept from the estimator (reject_clipped_detections)
  Eigen::Vector2d detection_pixel = Eigen::Vector2d::Constant(kNaN);  ///< (u, v) [px]
  estimation::UpdateStatus update_status = estimation::UpdateStatus::kNotFinite;
  // Estimate after the update.
  bool has_estimate = false;
  Eigen::Vector3d estimate_p_world = Eigen::Vector3d::Constant(kNaN);
  Eigen::Vector3d estimate_v_world = Eigen::Vector3d::Constant(kNaN);
  // Prediction from that estimate: where its path ends (the predictor's stop rule).
  bool has_prediction = false;
  double predicted_end_t_s = kNaN;
  Eigen::Vector3d predicted_end_world = Eigen::Vector3d::Constant(kNaN);
  // UAV (truth) at delivery and the setpoint the planner gave.
  Eigen::Vector3d uav_p_world = Eigen::Vector3d::Constant(kNaN);
  Eigen::Vector3d uav_v_world = Eigen::Vector3d::Constant(kNaN);
  double uav_yaw_rad = kNaN;
  double uav_tilt_rad = kNaN;
  planning::Setpoint setpoint;
};

struct EpisodeSummary {
  EpisodeOutcome outcome = EpisodeOutcome::kTimeout;
  bool intercepted = false;
  /// Closest approach of the ball's true path to the UAV's centre, going on past a catch (see
  /// the header) [m].
  double miss_distance_m = std::numeric_limits<double>::infinity();
  /// From the release (the path's first free-flight sample) to the catch [s]; NaN when not caught.
  double time_to_intercept_s = std::numeric_limits<double>::quiet_NaN();
  /// Error of the last prediction made before the end, at the end time:
  /// |path(t_end) - p_true(t_end)| [m]; NaN when there was no prediction.
  double final_prediction_error_m = std::numeric_limits<double>::quiet_NaN();
  double t_end_s = 0.0;
  int frames = 0;            ///< camera frames delivered
  int detections = 0;        ///< of those, with the ball detected
  int accepted_updates = 0;  ///< measurements the estimator took in
  std::string fault;         ///< what went wrong, for kFault
};

struct EpisodeResult {
  EpisodeSummary summary;
  std::vector<FrameRecord> log;  ///< empty unless record_log
};

/// Sees the sensors' messages as the agent receives them, in delivery order (`scenario --bag`
/// records them). The cloud of a rendered frame is valid only during the call.
class EpisodeObserver {
 public:
  virtual ~EpisodeObserver() = default;
  virtual void on_pose(const PoseMessage& pose) = 0;
  virtual void on_frame(const CameraMessage& frame) = 0;
};

/// Runs one episode; reusable (keeps its buffers between runs). Throws
/// intercept::Error only for an invalid config or an unknown estimator name;
/// everything that goes wrong inside the episode is reported in the summary.
class EpisodeRunner {
 public:
  EpisodeRunner();
  ~EpisodeRunner();
  EpisodeRunner(const EpisodeRunner&) = delete;
  EpisodeRunner& operator=(const EpisodeRunner&) = delete;

  EpisodeResult run(const EpisodeConfig& config, planning::Planner& planner,
                    EpisodeObserver* observer = nullptr);

 private:
  struct Buffers;
  std::unique_ptr<Buffers> buffers_;
};

/// The log as CSV, one row per frame, every number with 17 significant digits
/// (so equal logs give equal bytes); the header row names the columns.
void write_log_csv(std::ostream& out, const std::vector<FrameRecord>& log);

/// Convenience: one run with a fresh runner.
EpisodeResult run_episode(const EpisodeConfig& config, planning::Planner& planner);

}  // namespace intercept::sim
