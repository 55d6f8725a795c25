// intercept study: every estimator on the same simulated measurement streams of random throws,
// recorded per update (prediction error at several horizons and at the intercept time, NEES of
// the [p, v] estimate, update latency), as tidy CSV files for the notebooks.
//
// Protocol. Trial i throws the ball of `scenario throw` with the seed
// sim::trial_seed(seed, "throw", i) (the very throws of `compare --scenarios throw --seed S`):
// release, velocity, spin and the truth model (Cd 0.50) of the scenario. The UAV hovers still
// at the scenario's start pose (0, 0, 2), facing +x; its forward camera in measurement mode
// (the cap centroid with the rendered mode's statistics, bias-corrected to the centre, 30 Hz,
// the episode's camera stream of that seed) gives Measurement{t, p_world, R}; detections of a
// ball cut by the image border are withheld, as in episodes. Every estimator gets the same
// stream. After each update with an estimate, the predictor (the estimators' flight model,
// rk45) extrapolates the estimate's mean; its position at t + h is compared with the truth's
// (1 ms rk4) for each horizon h, and at the intercept time t_c, the truth's closest approach
// to the UAV's centre (time to go = t_c - t).
//
// NEES = e^T P^-1 e (solved by Cholesky, no inverse) of e = [p, v]_estimate - [p, v]_true at
// the estimate's time, P the estimate's 6x6 [p, v] block; nan without a covariance
// (paper-queue, oracle). A consistent estimator's NEES follows chi-square with 6 dof (mean 6).
// Everything but latency_us is deterministic for a seed.

#include <Eigen/Cholesky>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "cli_common.hpp"
#include "intercept/estimation/estimator_config.hpp"
#include "intercept/planning/hover_planner.hpp"
#include "intercept/prediction/error.hpp"
#include "intercept/prediction/predictor.hpp"
#include "intercept/sim/agent.hpp"
#include "intercept/sim/ball.hpp"
#include "intercept/sim/campaign.hpp"
#include "intercept/sim/depth_camera.hpp"
#include "intercept/sim/oracle_estimator.hpp"
#include "intercept/sim/random.hpp"
#include "intercept/sim/scenario.hpp"
#include "intercept/sim/world.hpp"

namespace intercept::cli {
namespace {

constexpr int kMaxTrials = 100000;
constexpr std::size_t kMaxHorizons = 32;
constexpr double kMaxHorizonS = 3.0;
constexpr int kNeesDof = 6;
// The episode's camera stream id (Rng(seed).split(1)), so the sensor noise is the episode's.
constexpr std::uint64_t kCameraStream = 1;
// Longest simulated flight [s] (throws land well before).
constexpr double kMaxFlightS = 5.0;

struct StudyArgs {
  std::string estimators = "all";
  int trials = 20;
  std::uint64_t seed = 1;
  std::string horizons = "0.1,0.2,0.3,0.5";
  std::string world = "real";
  std::string prior;
  std::string out_dir;
  bool json = false;
};

std::vector<double> parse_horizons(const std::string& text) {
  const auto count = static_cast<std::size_t>(std::count(text.begin(), text.end(), ',')) + 1;
  std::vector<double> horizons = parse_numbers(text, count, "--horizons");
  if (horizons.size() > kMaxHorizons) {
    throw Error("--horizons: at most " + std::to_string(kMaxHorizons) + " values, got " +
                std::to_string(horizons.size()));
  }
  for (const double h : horizons) {
    if (!(h > 0.0 && h <= kMaxHorizonS)) {
      std::ostringstream message;
      message << "--horizons: each must be in (0, " << kMaxHorizonS << "] s, got " << h;
      throw Error(message.str());
    }
  }
  return horizons;
}

// The truth on the 1 ms grid from the launch until the ball's centre reaches the ground.
struct TruthFlight {
  double t0_s = 0.0;
  double dt_s = 1e-3;
  std::vector<Eigen::Vector3d> p;
  std::vector<Eigen::Vector3d> v;
  double t_closest_s = 0.0;  ///< closest approach to the UAV's centre
  double closest_m = 0.0;    ///< its distance [m]
  double t_end_s() const { return t0_s + dt_s * static_cast<double>(p.size() - 1); }
  /// Linear interpolation on the grid (error < a dt^2 / 8 ~ 1.3 um); nullopt outside the flight.
  std::optional<Eigen::Vector3d> position(double t_s) const {
    const double u = (t_s - t0_s) / dt_s;
    if (p.size() < 2 || !(u >= 0.0) || u > static_cast<double>(p.size() - 1)) return std::nullopt;
    const auto i = std::min(static_cast<std::size_t>(u), p.size() - 2);
    const double f = u - static_cast<double>(i);
    return (1.0 - f) * p[i] + f * p[i + 1];
  }
};

struct Frame {
  double t_s = 0.0;
  std::size_t tick = 0;
  estimation::Measurement measurement;
};

struct Trial {
  int index = 0;
  std::uint64_t seed = 0;
  sim::BallLaunch launch;
  TruthFlight truth;
  std::vector<Frame> frames;  ///< detections given to the estimators, in time order
  sim::BallTruthLog truth_log;
  int camera_frames = 0;
};

// The real world: the scenario's own world (synthetic truth, stereo camera, latency, jitter,
// drops, VIO odometry) with the UAV hovering (the hover planner); the frames are the agent's own
// measurements of what the world delivers, stamped as delivered.
Trial simulate_real_trial(Trial trial, sim::EpisodeConfig episode) {
  episode.camera.mode = sim::CameraMode::kMeasurement;
  episode.record_log = false;
  episode.validate();
  sim::WorldBuffers world_buffers;
  sim::AgentBuffers agent_buffers;
  sim::World world(episode, world_buffers);
  planning::HoverPlanner hover;
  sim::Agent agent(episode, hover, agent_buffers, sim::OracleFeed{}, world.uav_estimate());

  const sim::BallTrajectory& path = world.ball_path();
  TruthFlight& truth = trial.truth;
  truth.t0_s = path.t0_s();
  truth.dt_s = path.dt_s();
  truth.closest_m = std::numeric_limits<double>::infinity();
  for (std::size_t n = 0; n < path.size(); ++n) {
    truth.p.push_back(path[n].p_world);
    truth.v.push_back(path[n].v_world);
    const double d = (path[n].p_world - episode.uav_start_world).norm();
    if (d < truth.closest_m) {
      truth.closest_m = d;
      truth.t_closest_s = path.t_of(n);
    }
  }
  const auto last_tick = static_cast<std::int64_t>(path.size()) - 1;
  for (std::int64_t tick = 0; tick < std::min(world.total_ticks(), last_tick); ++tick) {
    world.sense(tick);
    while (const sim::PoseMessage* pose = world.next_pose(tick)) agent.on_pose(*pose);
    while (const sim::FrameInFlight* delivered = world.next_frame(tick)) {
      trial.camera_frames += 1;
      bool clipped = false;
      const auto m = agent.measurement_of(delivered->message, clipped);
      if (!m || (clipped && episode.reject_clipped_detections)) continue;
      Frame frame;
      frame.t_s = m->t_s;
      frame.tick = static_cast<std::size_t>(delivered->truth.tick);
      frame.measurement = *m;
      trial.frames.push_back(frame);
    }
    world.step(agent.control(world.uav_estimate(), world.dt_s()));
  }
  trial.truth_log = world.oracle_truth();
  return trial;
}

Trial simulate_trial(int index, std::uint64_t campaign_seed, sim::WorldKind world) {
  Trial trial;
  trial.index = index;
  trial.seed = sim::trial_seed(campaign_seed, "throw", index);
  sim::ScenarioOptions options;
  options.world = world;
  const sim::Scenario scenario = sim::make_scenario("throw", trial.seed, options);
  if (world == sim::WorldKind::kReal) {
    trial.launch = scenario.episode.ball_launch;
    return simulate_real_trial(std::move(trial), scenario.episode);
  }
  const sim::EpisodeConfig& episode = scenario.episode;
  trial.launch = episode.ball_launch;

  sim::BallTruth ball(episode.ball_truth);
  ball.launch(episode.ball_launch);
  TruthFlight& truth = trial.truth;
  truth.t0_s = episode.ball_launch.t_s;
  truth.dt_s = episode.physics_dt_s;
  const double radius = ball.radius_m();
  const auto max_ticks = static_cast<std::size_t>(std::llround(kMaxFlightS / truth.dt_s));
  truth.p.push_back(ball.p_world());
  truth.v.push_back(ball.v_world());
  while (truth.p.size() <= max_ticks && truth.p.back().z() > radius) {
    ball.step(truth.dt_s);
    truth.p.push_back(ball.p_world());
    truth.v.push_back(ball.v_world());
  }
  truth.closest_m = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < truth.p.size(); ++i) {
    const double d = (truth.p[i] - episode.uav_start_world).norm();
    if (d < truth.closest_m) {
      truth.closest_m = d;
      truth.t_closest_s = truth.t0_s + truth.dt_s * static_cast<double>(i);
    }
  }

  // The hovering UAV's camera, measurement mode, the episode's camera stream for this seed.
  sim::DepthCameraOptions camera_options = episode.camera;
  camera_options.mode = sim::CameraMode::kMeasurement;
  const sim::DepthCamera camera(camera_options);
  const Eigen::Quaterniond q_world_body(
      Eigen::AngleAxisd(episode.uav_start_yaw_rad, Eigen::Vector3d::UnitZ()));
  const Eigen::Isometry3d T_world_camera =
      camera.world_camera_pose(episode.uav_start_world, q_world_body);
  const Eigen::Matrix3d R_wc = T_world_camera.linear();
  sim::Scene scene = episode.scene;
  scene.ball.radius_m = radius;
  scene.ball.present = true;
  sim::Rng camera_rng = sim::Rng(trial.seed).split(kCameraStream);

  const double frame_period = 1.0 / camera_options.rate_hz;
  for (int k = 0;; ++k) {
    const auto tick = static_cast<std::size_t>(std::ceil(k * frame_period / truth.dt_s - 1e-9));
    if (tick >= truth.p.size()) break;
    trial.camera_frames += 1;
    const double t = truth.t0_s + truth.dt_s * static_cast<double>(tick);
    sim::BallTruthLog::Entry entry;
    entry.t_s = t;
    entry.p_world = truth.p[tick];
    entry.v_world = truth.v[tick];
    entry.spin_world = episode.ball_launch.spin_world;
    entry.drag_k = ball.model().drag_parameter(truth.v[tick].norm());
    trial.truth_log.record(entry);
    scene.ball.p_world = truth.p[tick];
    const sim::CapMeasurement cap = camera.measure(scene, T_world_camera, camera_rng);
    if (!cap.visible() || cap.pixel_count <= 0) continue;
    if (cap.status == sim::CapStatus::kClipped && episode.reject_clipped_detections) continue;
    Eigen::Vector3d p_camera = cap.centroid_camera;
    if (episode.measurement_point == detection::DetectionPoint::kCenter) {
      p_camera += cap.center_camera - cap.expected_centroid_camera;
    }
    Frame frame;
    frame.t_s = t;
    frame.tick = tick;
    frame.measurement.t_s = t;
    frame.measurement.p_world = T_world_camera * p_camera;
    frame.measurement.R = R_wc * cap.covariance * R_wc.transpose();
    trial.frames.push_back(frame);
  }
  return trial;
}

// "%.9g", or "nan" for a non-finite value (pandas reads both).
void put(std::ostream& out, double value) {
  if (!std::isfinite(value)) {
    out << "nan";
    return;
  }
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.9g", value);
  out << buffer;
}

double nees_of(const estimation::Estimate& estimate, const Eigen::Vector3d& p_true,
               const Eigen::Vector3d& v_true) {
  if (estimate.covariance.rows() < kNeesDof || estimate.covariance.cols() < kNeesDof) {
    return std::nan("");
  }
  const Eigen::Matrix<double, 6, 6> P = estimate.covariance.topLeftCorner<6, 6>();
  if (!P.allFinite()) return std::nan("");
  Eigen::Matrix<double, 6, 1> e;
  e << estimate.p_world - p_true, estimate.v_world - v_true;
  const Eigen::LLT<Eigen::Matrix<double, 6, 6>> llt(P);
  if (llt.info() != Eigen::Success) return std::nan("");
  return e.dot(llt.solve(e));
}

double quantile(std::vector<double> values, double q) {
  values.erase(
      std::remove_if(values.begin(), values.end(), [](double x) { return !std::isfinite(x); }),
      values.end());
  if (values.empty()) return std::nan("");
  std::sort(values.begin(), values.end());
  const double position = q * static_cast<double>(values.size() - 1);
  const auto i = static_cast<std::size_t>(position);
  const double f = position - static_cast<double>(i);
  return i + 1 < values.size() ? (1.0 - f) * values[i] + f * values[i + 1] : values[i];
}

double finite_mean(const std::vector<double>& values) {
  double sum = 0.0;
  std::size_t n = 0;
  for (const double x : values) {
    if (!std::isfinite(x)) continue;
    sum += x;
    n += 1;
  }
  return n > 0 ? sum / static_cast<double>(n) : std::nan("");
}

nlohmann::json number(double value) {
  return std::isfinite(value) ? nlohmann::json(value) : nlohmann::json(nullptr);
}

struct EstimatorSummary {
  std::size_t updates = 0;
  std::size_t estimates = 0;
  std::vector<double> nees;
  std::vector<double> latency_us;
  std::vector<double> intercept_error_m;
  std::vector<std::vector<double>> horizon_error_m;  ///< per horizon
};

int run_study(const StudyArgs& args, std::ostream& os) {
  if (args.trials < 1 || args.trials > kMaxTrials) {
    throw Error("--trials: must be in [1, " + std::to_string(kMaxTrials) + "], got " +
                std::to_string(args.trials));
  }
  const std::vector<double> horizons = parse_horizons(args.horizons);
  const auto parsed_world = sim::parse_world(args.world);
  if (!parsed_world) throw Error("--world: expected real or ideal, got '" + args.world + "'");
  const sim::WorldKind world = *parsed_world;
  const std::vector<std::string> names =
      split_names(args.estimators, "--estimators", sim::episode_estimator_names());
  estimation::EstimatorConfig config;
  {
    const sim::BallTruthLog empty;
    for (const std::string& name : names) {
      try {
        (void)sim::make_episode_estimator(name, config, empty);  // unknown names fail first
      } catch (const Error& e) {
        throw Error(std::string("--estimators: ") + e.what());
      }
    }
  }
  config.prior = read_prior_option(args.prior, names);

  std::ofstream updates_csv, predictions_csv, trials_csv;
  if (!args.out_dir.empty()) {  // checked before the work
    std::error_code error;
    std::filesystem::create_directories(args.out_dir, error);
    const auto open = [&](std::ofstream& file, const std::string& name) {
      const std::string path = args.out_dir + "/" + name;
      file.open(path);
      if (error || !file) throw Error("--out: cannot write " + path);
    };
    open(updates_csv, "updates.csv");
    open(predictions_csv, "predictions.csv");
    open(trials_csv, "trials.csv");
    updates_csv << "estimator,trial,update,t_s,time_to_go_s,status,has_estimate,"
                   "position_error_m,velocity_error_m,nees,nis,intercept_error_m,latency_us\n";
    predictions_csv << "estimator,trial,update,t_s,time_to_go_s,horizon_s,error_m\n";
    trials_csv << "trial,seed,release_x,release_y,release_z,release_vx,release_vy,release_vz,"
                  "spin_x,spin_y,spin_z,t_closest_s,closest_m,t_land_s,camera_frames,"
                  "detections,t_first_s,t_last_s\n";
  }
  const bool write = !args.out_dir.empty();

  prediction::PredictorOptions predictor_options = sim::EpisodeConfig::default_predictor_options();
  const double max_h = *std::max_element(horizons.begin(), horizons.end());
  std::vector<EstimatorSummary> summaries(names.size());
  for (auto& s : summaries) s.horizon_error_m.resize(horizons.size());
  prediction::PredictedPath path;

  for (int t = 0; t < args.trials; ++t) {
    const Trial trial = simulate_trial(t, args.seed, world);
    const TruthFlight& truth = trial.truth;
    if (write) {
      trials_csv << t << ',' << trial.seed;
      for (const auto& v : {trial.launch.p_world, trial.launch.v_world, trial.launch.spin_world}) {
        for (int i = 0; i < 3; ++i) {
          trials_csv << ',';
          put(trials_csv, v[i]);
        }
      }
      for (const double x : {truth.t_closest_s, truth.closest_m, truth.t_end_s()}) {
        trials_csv << ',';
        put(trials_csv, x);
      }
      trials_csv << ',' << trial.camera_frames << ',' << trial.frames.size() << ',';
      put(trials_csv, trial.frames.empty() ? std::nan("") : trial.frames.front().t_s);
      trials_csv << ',';
      put(trials_csv, trial.frames.empty() ? std::nan("") : trial.frames.back().t_s);
      trials_csv << '\n';
    }
    if (trial.frames.empty()) continue;
    const double t_first = trial.frames.front().t_s;
    // Far enough for every target of this trial: t_target - t_estimate <= reach.
    const double reach =
        std::max(truth.t_closest_s, trial.frames.back().t_s) - t_first + max_h + 0.05;
    predictor_options.stop = prediction::StopRule::horizon(reach);
    const prediction::Predictor predictor(prediction::FlightModel(config.common.model),
                                          predictor_options);

    for (std::size_t e = 0; e < names.size(); ++e) {
      EstimatorSummary& summary = summaries[e];
      const std::unique_ptr<estimation::Estimator> estimator =
          sim::make_episode_estimator(names[e], config, trial.truth_log);
      for (std::size_t u = 0; u < trial.frames.size(); ++u) {
        const Frame& frame = trial.frames[u];
        const auto start = std::chrono::steady_clock::now();
        const estimation::UpdateResult result = estimator->update(frame.measurement);
        const auto stop = std::chrono::steady_clock::now();
        const double latency_us = std::chrono::duration<double, std::micro>(stop - start).count();
        const double time_to_go = truth.t_closest_s - frame.t_s;
        summary.updates += 1;
        summary.latency_us.push_back(latency_us);

        const std::optional<estimation::Estimate> estimate = estimator->estimate();
        double position_error = std::nan(""), velocity_error = std::nan(""), nees = std::nan(""),
               intercept_error = std::nan("");
        if (estimate) {
          summary.estimates += 1;
          const double u_est = (estimate->t_s - truth.t0_s) / truth.dt_s;
          const auto i_est = static_cast<std::size_t>(std::llround(std::max(u_est, 0.0)));
          if (i_est < truth.p.size()) {
            position_error = (estimate->p_world - truth.p[i_est]).norm();
            velocity_error = (estimate->v_world - truth.v[i_est]).norm();
            nees = nees_of(*estimate, truth.p[i_est], truth.v[i_est]);
          }
          summary.nees.push_back(nees);
          // The mean only (covariance propagation is not needed here and costs 5x the path).
          prediction::BallState state;
          state.t_s = estimate->t_s;
          state.p_world = estimate->p_world;
          state.v_world = estimate->v_world;
          state.drag_k = estimate->drag_k;
          state.spin_world = estimate->spin_world.value_or(Eigen::Vector3d::Zero());
          if (predictor.predict(state, path) == prediction::PredictStatus::kOk) {
            if (time_to_go > 0.0) {
              const auto p_true = truth.position(truth.t_closest_s);
              if (p_true) intercept_error = (path.at(truth.t_closest_s).p_world - *p_true).norm();
              summary.intercept_error_m.push_back(intercept_error);
            }
            for (std::size_t h = 0; h < horizons.size(); ++h) {
              const double t_target = frame.t_s + horizons[h];
              const auto p_true = truth.position(t_target);
              if (!p_true) continue;  // the ball has landed by then
              const double error = (path.at(t_target).p_world - *p_true).norm();
              summary.horizon_error_m[h].push_back(error);
              if (write) {
                predictions_csv << names[e] << ',' << t << ',' << u << ',';
                put(predictions_csv, frame.t_s - t_first);
                predictions_csv << ',';
                put(predictions_csv, time_to_go);
                predictions_csv << ',';
                put(predictions_csv, horizons[h]);
                predictions_csv << ',';
                put(predictions_csv, error);
                predictions_csv << '\n';
              }
            }
          }
        }
        if (write) {
          updates_csv << names[e] << ',' << t << ',' << u << ',';
          put(updates_csv, frame.t_s - t_first);
          updates_csv << ',';
          put(updates_csv, time_to_go);
          updates_csv << ',' << estimation::to_string(result.status) << ',' << (estimate ? 1 : 0);
          for (const double x : {position_error, velocity_error, nees, result.innovation_nis,
                                 intercept_error, latency_us}) {
            updates_csv << ',';
            put(updates_csv, x);
          }
          updates_csv << '\n';
        }
      }
    }
  }
  if (write) {
    for (auto* file : {&updates_csv, &predictions_csv, &trials_csv}) {
      file->flush();
      if (!*file) throw std::runtime_error("--out: writing to " + args.out_dir + " failed");
    }
  }

  nlohmann::json out = {{"trials", args.trials},
                        {"seed", args.seed},
                        {"horizons_s", horizons},
                        {"nees_dof", kNeesDof},
                        {"estimators", nlohmann::json::array()}};
  if (write) out["out"] = args.out_dir;
  if (!args.json) {
    std::printf("study: %d throws (seed %llu), %zu estimators; prediction error medians [m]\n",
                args.trials, static_cast<unsigned long long>(args.seed), names.size());
    std::printf("%-18s %8s %10s %11s %10s", "estimator", "updates", "mean_nees", "latency_us",
                "intercept");
    for (const double h : horizons) std::printf("   h=%-5g", h);
    std::printf("\n");
  }
  for (std::size_t e = 0; e < names.size(); ++e) {
    const EstimatorSummary& s = summaries[e];
    nlohmann::json row = {{"estimator", names[e]},
                          {"updates", s.updates},
                          {"estimates", s.estimates},
                          {"mean_nees", number(finite_mean(s.nees))},
                          {"median_nees", number(quantile(s.nees, 0.5))},
                          {"median_latency_us", number(quantile(s.latency_us, 0.5))},
                          {"mean_latency_us", number(finite_mean(s.latency_us))},
                          {"median_intercept_error_m", number(quantile(s.intercept_error_m, 0.5))},
                          {"horizons", nlohmann::json::array()}};
    for (std::size_t h = 0; h < horizons.size(); ++h) {
      row["horizons"].push_back({{"horizon_s", horizons[h]},
                                 {"predictions", s.horizon_error_m[h].size()},
                                 {"median_error_m", number(quantile(s.horizon_error_m[h], 0.5))},
                                 {"p90_error_m", number(quantile(s.horizon_error_m[h], 0.9))}});
    }
    out["estimators"].push_back(row);
    if (!args.json) {
      std::printf("%-18s %8zu %10.3g %11.3g %10.4f", names[e].c_str(), s.updates,
                  finite_mean(s.nees), quantile(s.latency_us, 0.5),
                  quantile(s.intercept_error_m, 0.5));
      for (std::size_t h = 0; h < horizons.size(); ++h) {
        std::printf(" %9.4f", quantile(s.horizon_error_m[h], 0.5));
      }
      std::printf("\n");
    }
  }
  if (args.json) os << out.dump(2) << "\n";
  return 0;
}

}  // namespace

Command add_study_command(CLI::App& root) {
  auto args = std::make_shared<StudyArgs>();
  CLI::App* app = root.add_subcommand(
      "study",
      "Every estimator on the same simulated measurement streams of random throws (the throws of "
      "`compare --scenarios throw --seed S`, seen by the hovering UAV's camera in measurement "
      "mode, 30 Hz), recorded per update: prediction error at each --horizons h (predicted vs "
      "true position at t + h) and at the intercept time (the truth's closest approach to the "
      "UAV; time_to_go_s is the time left to it), NEES of the [p, v] estimate against the truth "
      "with the estimate's covariance (6 dof; nan without one), update latency (steady_clock, "
      "the only column that is not deterministic for a seed). With --out DIR: "
      "DIR/updates.csv (estimator,trial,update,t_s,time_to_go_s,status,has_estimate,"
      "position_error_m,velocity_error_m,nees,nis,intercept_error_m,latency_us), "
      "DIR/predictions.csv (estimator,trial,update,t_s,time_to_go_s,horizon_s,error_m) and "
      "DIR/trials.csv (one row per throw); t_s is the time since the trial's first "
      "measurement [s]. stdout: a summary table, or with --json {trials,seed,horizons_s,nees_dof,"
      "estimators:[{estimator,updates,estimates,mean_nees,median_nees,median_latency_us,"
      "mean_latency_us,median_intercept_error_m,horizons:[{horizon_s,predictions,"
      "median_error_m,p90_error_m}]}]}");
  app->add_option("--estimators", args->estimators,
                  "Estimator names, comma-separated (intercept list estimators), or all (with "
                  "oracle)")
      ->capture_default_str();
  app->add_option("--trials", args->trials, "Number of throws")->capture_default_str();
  app->add_option("--seed", args->seed, "Campaign seed (trial i: trial_seed(seed, throw, i))")
      ->check(unsigned_integer())
      ->capture_default_str();
  app->add_option("--horizons", args->horizons,
                  "Prediction horizons [s], comma-separated, each in (0, 3]")
      ->capture_default_str();
  app->add_option("--world", args->world,
                  "real (synthetic aerodynamics, stereo camera errors, latency, odometry error) "
                  "or ideal (the first releases' world)")
      ->capture_default_str();
  app->add_option("--prior", args->prior,
                  "A prior over k and spin learned by `fit --prior-out`, for estimators that "
                  "estimate them")
      ->type_name("PRIOR.json");
  app->add_option("--out", args->out_dir, "Write DIR/updates.csv, predictions.csv, trials.csv");
  app->add_flag("--json", args->json, "One JSON document on stdout");
  return {app, [args](std::ostream& os) { return run_study(*args, os); }};
}

}  // namespace intercept::cli
