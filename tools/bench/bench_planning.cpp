// Planner benchmarks: one plan() on a 1000-point predicted path (rk4 at 1 ms over
// 1 s of a throw towards the UAV), the planner's steady state (replanning every frame).
//   BM_Plan/<planner>              the ball is reachable (shortest scans every sample)
//   BM_Plan/<planner>/unreachable  the same throw 6 m to the side: nothing is reachable,
//                                  every sample is tested, then the least-late one is
//                                  searched (best_effort_when_unreachable, as the throw
//                                  scenario flies): the planners' worst case
//   BM_Plan/<planner>/plane        with PlannerConfig::plane (scenario `plane`)
// catch-probability plans on the path's covariance: its ball carries an ekf-drag-magnus-like
// 10x10 covariance (path predicted with it) and is seen in flight before the timed loop.
// Reachability benchmarks: one call on 256 random (UAV state, point) pairs in turn (positions
// within 8 m, velocities within 6 m/s horizontally and 2 m/s vertically), the planners' model.
//   BM_ReachCanReach   can_reach at the pair's own min_time (the test every candidate gets)
//   BM_ReachMinTime    min_time
//   BM_ReachProfile    profile (what the reference tracker plans every frame)

#include <benchmark/benchmark.h>

#include <random>
#include <string>
#include <vector>

#include "intercept/planning/planner.hpp"
#include "intercept/planning/reachability.hpp"
#include "intercept/prediction/predictor.hpp"

namespace {

using intercept::planning::PlannerConfig;
using intercept::planning::PlannerInput;
using intercept::planning::Setpoint;
namespace prediction = intercept::prediction;

enum class Variant { kReachable, kUnreachable, kPlane };

void BM_Plan(benchmark::State& bench, const std::string& name, Variant variant) {
  prediction::PredictorOptions options;
  options.integrator = prediction::IntegratorKind::kRk4;
  options.dt_s = 1e-3;
  options.stop = prediction::StopRule::horizon(1.0);
  const prediction::Predictor predictor(prediction::FlightModel(), options);
  prediction::BallState ball;
  ball.t_s = 10.0;
  ball.p_world = Eigen::Vector3d(6.0, 0.5, 1.2);
  ball.v_world = Eigen::Vector3d(-6.5, -0.3, 5.5);
  PlannerConfig config;
  if (variant == Variant::kUnreachable) {
    ball.p_world.y() += 6.0;
    config.best_effort_when_unreachable = true;
  }
  if (variant == Variant::kPlane) {
    config.plane = intercept::planning::PlaneConstraint{Eigen::Vector3d::UnitX(), 0.5};
  }
  const auto planner = intercept::planning::make_planner(name, config);
  if (planner->uses_covariance()) {
    // An ekf-drag-magnus-like 10x10 covariance (p, v, k, spin): the tube catch-probability plans
    // on.
    Eigen::VectorXd sigma(10);
    sigma << 0.02, 0.02, 0.02, 0.3, 0.3, 0.3, 0.01, 20.0, 20.0, 20.0;
    ball.covariance = sigma.array().square().matrix().asDiagonal();
    ball.drag_k = 0.1;
  }
  prediction::PredictedPath path;
  predictor.predict(ball, path);

  Setpoint hold;
  hold.p_world = Eigen::Vector3d(0.0, 0.0, 2.0);
  planner->reset(hold);
  PlannerInput input;
  input.t_s = ball.t_s + 0.03;
  input.uav.p_world = hold.p_world;
  input.ball = &ball;
  input.path = &path;
  input.latest_detection_world = ball.p_world;
  input.latest_detection_t_s = ball.t_s;
  intercept::planning::ImageObservation image;
  image.offset_normalized = Eigen::Vector2d(0.7, 0.1);
  input.image = image;
  if (planner->uses_covariance()) {
    // Two earlier detections, 0.033 s apart: the ball is seen in flight (9 m/s), as in an
    // episode (the flight test fits its speed over >= 3 detections).
    for (const double back : {0.066, 0.033}) {
      PlannerInput earlier = input;
      earlier.t_s -= back;
      earlier.latest_detection_world = ball.p_world - back * ball.v_world;
      earlier.latest_detection_t_s = ball.t_s - back;
      planner->plan(earlier);
    }
  }
  for (auto _ : bench) {
    const Setpoint setpoint = planner->plan(input);
    benchmark::DoNotOptimize(setpoint.p_world.data());
  }
  bench.counters["path_points"] = static_cast<double>(path.points.size());
}

struct ReachCase {
  Eigen::Vector3d p, v, q;
  double t;
};

std::vector<ReachCase> reach_cases(const intercept::planning::ReachabilityModel& model) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> pos(-8.0, 8.0), vel(-6.0, 6.0), vz(-2.0, 2.0);
  std::vector<ReachCase> cases(256);
  for (ReachCase& c : cases) {
    c.p = Eigen::Vector3d(pos(rng), pos(rng), 2.0 + 0.2 * pos(rng));
    c.v = Eigen::Vector3d(vel(rng), vel(rng), vz(rng));
    c.q = Eigen::Vector3d(pos(rng), pos(rng), 2.0 + 0.2 * pos(rng));
    c.t = model.min_time(c.p, c.v, c.q);
  }
  return cases;
}

// One call of `call(model, case)` per iteration, over the 256 cases in turn.
template <typename Call>
void reach_benchmark(benchmark::State& bench, Call call) {
  const intercept::planning::ReachabilityModel model;
  const std::vector<ReachCase> cases = reach_cases(model);
  std::size_t i = 0;
  for (auto _ : bench) call(model, cases[i++ & 255]);
}

void BM_ReachCanReach(benchmark::State& bench) {
  reach_benchmark(bench, [](const auto& model, const ReachCase& c) {
    benchmark::DoNotOptimize(model.can_reach(c.p, c.v, c.q, c.t));
  });
}
BENCHMARK(BM_ReachCanReach);

void BM_ReachMinTime(benchmark::State& bench) {
  reach_benchmark(bench, [](const auto& model, const ReachCase& c) {
    benchmark::DoNotOptimize(model.min_time(c.p, c.v, c.q));
  });
}
BENCHMARK(BM_ReachMinTime);

void BM_ReachProfile(benchmark::State& bench) {
  reach_benchmark(bench, [](const auto& model, const ReachCase& c) {
    const intercept::planning::ReachProfile profile = model.profile(c.p, c.v, c.q);
    benchmark::DoNotOptimize(profile.time_s);
  });
}
BENCHMARK(BM_ReachProfile);

const bool registered = [] {
  for (const auto& name : intercept::planning::planner_names()) {
    benchmark::RegisterBenchmark(("BM_Plan/" + name).c_str(), BM_Plan, name, Variant::kReachable)
        ->Unit(benchmark::kMicrosecond);
  }
  for (const char* name : {"shortest", "fastest", "catch-probability"}) {
    benchmark::RegisterBenchmark((std::string("BM_Plan/") + name + "/unreachable").c_str(), BM_Plan,
                                 std::string(name), Variant::kUnreachable)
        ->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark((std::string("BM_Plan/") + name + "/plane").c_str(), BM_Plan,
                                 std::string(name), Variant::kPlane)
        ->Unit(benchmark::kMicrosecond);
  }
  return true;
}();

}  // namespace
