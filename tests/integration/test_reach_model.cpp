// The reach model against the sim's closed loop: 500 random flights to a point, each flown by
// the planners' ReferenceTracker (PlannerConfig defaults, Feedforward::kTracking) on the sim's
// Quadrotor + PositionController, the setpoint renewed at the camera rate as an episode does.
// The controller's actual time to come within 0.05 m of the point must be neither more than 5%
// longer than ReachabilityModel::min_time (the model is not optimistic) nor more than 25%
// shorter (it is not wastefully conservative).
//
// The cases (fixed seed 20260417):
//  * initial velocity: speed uniform in [0, 5] m/s, direction uniform on the sphere, its
//    vertical part then clamped to [-1.4, 2.8] m/s (inside the controller's -1.5 / +3 m/s);
//  * target: horizontal distance uniform in [0.3, 8] m at a bearing uniform in [0, 2 pi)
//    (so at a random angle to the velocity), height offset uniform in [-1.5, 1.5] m.
// Steady flight at the initial velocity: the body is set at that velocity, 20 m up, tilted so
// that its hover thrust balances gravity and the linear drag (rotors at that speed), the
// controller reset there and flown for 2 s along p0 + v0 t with the feed-forward v0 and the drag
// acceleration c v0 (so its integrators hold nothing and the attitude has settled). The flight
// then starts from the state reached (the model is evaluated from that state, latency included);
// the tracker is reset and plans at t = 0, then every camera frame (first physics tick at or after
// k / 30 s); the controller runs on the truth at 1 kHz.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <vector>

#include "intercept/planning/planner_config.hpp"
#include "intercept/planning/reachability.hpp"
#include "intercept/planning/reference_tracker.hpp"
#include "intercept/sim/controller.hpp"
#include "intercept/sim/quadrotor.hpp"

namespace intercept::sim {
namespace {

constexpr double kDt = 1e-3;
constexpr double kCameraHz = 30.0;
constexpr double kArrivalM = 0.05;
constexpr double kPreflightS = 2.0;
constexpr int kCases = 500;

struct Case {
  Eigen::Vector3d v0 = Eigen::Vector3d::Zero();
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
};

struct Outcome {
  int index = 0;
  Case c;
  Eigen::Vector3d v_start = Eigen::Vector3d::Zero();
  double model_s = 0.0;
  double actual_s = 0.0;  // +inf: never arrived
  double ratio() const { return actual_s / model_s; }
};

std::vector<Case> make_cases() {
  std::mt19937_64 rng(20260417);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<Case> cases(kCases);
  for (Case& c : cases) {
    Eigen::Vector3d direction(normal(rng), normal(rng), normal(rng));
    direction.normalize();
    c.v0 = 5.0 * unit(rng) * direction;
    c.v0.z() = std::clamp(c.v0.z(), -1.4, 2.8);
    const double distance = 0.3 + 7.7 * unit(rng);
    const double bearing = 2.0 * std::numbers::pi * unit(rng);
    c.offset = Eigen::Vector3d(distance * std::cos(bearing), distance * std::sin(bearing),
                               -1.5 + 3.0 * unit(rng));
  }
  return cases;
}

// The hover-in-flight state at velocity v: thrust along g z + c v.
QuadrotorState steady_state(const QuadrotorParams& body, const Eigen::Vector3d& v) {
  const double c = body.linear_drag_n_s_m.x() / body.mass_kg;
  const Eigen::Vector3d specific_thrust = Eigen::Vector3d(0, 0, body.gravity_m_s2) + c * v;
  QuadrotorState s;
  s.p_world = Eigen::Vector3d(0, 0, 20);
  s.v_world = v;
  s.q_world_body = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), specific_thrust);
  const double rotor_thrust = 0.25 * body.mass_kg * specific_thrust.norm();
  s.rotor_speed.setConstant(std::sqrt(rotor_thrust / body.motor_constant));
  return s;
}

double yaw_of_state(const QuadrotorState& s) {
  const Eigen::Vector3d x = s.q_world_body * Eigen::Vector3d::UnitX();
  return std::atan2(x.y(), x.x());
}

Outcome fly(int index, const Case& c, const planning::ReachabilityModel& model,
            const planning::PlannerConfig& config) {
  const QuadrotorParams body = QuadrotorParams::iris();
  Quadrotor uav(body, steady_state(body, c.v0));
  PositionController controller;
  controller.reset(uav.state());
  const double drag = body.linear_drag_n_s_m.x() / body.mass_kg;
  // Steady flight at v0.
  const Eigen::Vector3d p0 = uav.state().p_world;
  const int preflight_ticks = static_cast<int>(std::lround(kPreflightS / kDt));
  planning::Setpoint setpoint;
  setpoint.yaw_rad = yaw_of_state(uav.state());
  for (int n = 0; n < preflight_ticks; ++n) {
    setpoint.p_world = p0 + c.v0 * (n * kDt);
    setpoint.v_world = c.v0;
    setpoint.a_world = drag * c.v0;
    uav.step(controller.update(uav.state(), setpoint, kDt), kDt);
  }
  Outcome out;
  out.index = index;
  out.c = c;
  const QuadrotorState start = uav.state();
  out.v_start = start.v_world;
  const Eigen::Vector3d target = start.p_world + c.offset;
  out.model_s = model.min_time(start.p_world, start.v_world, target);
  out.actual_s = std::numeric_limits<double>::infinity();

  planning::ReferenceTracker tracker(config);
  setpoint = planning::Setpoint{};
  setpoint.p_world = target;
  setpoint.yaw_rad = yaw_of_state(start);
  const int max_ticks = static_cast<int>(std::ceil((3.0 * out.model_s + 3.0) / kDt));
  int frame = 0;
  for (int n = 0; n < max_ticks; ++n) {
    const double t = n * kDt;
    if (n >= static_cast<int>(std::ceil(frame * (1.0 / kCameraHz) / kDt - 1e-9))) {
      const QuadrotorState& s = uav.state();
      const planning::UavState state{s.p_world, s.v_world, yaw_of_state(s)};
      tracker.apply(planning::Feedforward::kTracking, t, state, setpoint);
      ++frame;
    }
    uav.step(controller.update(uav.state(), setpoint, kDt), kDt);
    if ((uav.state().p_world - target).norm() <= kArrivalM) {
      out.actual_s = (n + 1) * kDt;
      break;
    }
  }
  return out;
}

double quantile(std::vector<double> values, double q) {
  std::sort(values.begin(), values.end());
  const double position = q * static_cast<double>(values.size() - 1);
  const auto i = static_cast<std::size_t>(position);
  const double f = position - static_cast<double>(i);
  return i + 1 < values.size() ? values[i] * (1 - f) + values[i + 1] * f : values[i];
}

void print(const char* what, const Outcome& o) {
  std::printf(
      "  %s #%d: actual %.3f s, model %.3f s, ratio %.3f; v0 (%.2f, %.2f, %.2f) m/s, target "
      "(%.2f, %.2f, %.2f) m (%.2f m horizontal)\n",
      what, o.index, o.actual_s, o.model_s, o.ratio(), o.v_start.x(), o.v_start.y(), o.v_start.z(),
      o.c.offset.x(), o.c.offset.y(), o.c.offset.z(), o.c.offset.head<2>().norm());
}

TEST(ReachModel, TheClosedLoopArrivesWithinFivePercentOfTheModelAndNotAQuarterEarlier) {
  const planning::PlannerConfig config;  // the planners' defaults
  const planning::ReachabilityModel model(config.reach);
  const std::vector<Case> cases = make_cases();
  std::vector<Outcome> outcomes;
  outcomes.reserve(cases.size());
  for (int i = 0; i < static_cast<int>(cases.size()); ++i) {
    outcomes.push_back(fly(i, cases[i], model, config));
  }
  std::vector<double> ratios;
  for (const Outcome& o : outcomes) ratios.push_back(o.ratio());
  std::printf(
      "actual / model over %zu cases: min %.3f, p05 %.3f, median %.3f, p95 %.3f, max %.3f\n",
      ratios.size(), quantile(ratios, 0.0), quantile(ratios, 0.05), quantile(ratios, 0.5),
      quantile(ratios, 0.95), quantile(ratios, 1.0));
  std::vector<Outcome> sorted = outcomes;
  std::sort(sorted.begin(), sorted.end(),
            [](const Outcome& a, const Outcome& b) { return a.ratio() < b.ratio(); });
  std::printf("the slowest (actual longest against the model):\n");
  for (std::size_t i = 0; i < 5; ++i) print("slow", sorted[sorted.size() - 1 - i]);
  std::printf("the fastest (the model most conservative):\n");
  for (std::size_t i = 0; i < 5; ++i) print("fast", sorted[i]);
  int too_slow = 0, too_fast = 0;
  for (const Outcome& o : outcomes) {
    ASSERT_TRUE(std::isfinite(o.model_s)) << o.index;
    if (!(o.actual_s <= 1.05 * o.model_s)) ++too_slow;
    if (!(o.actual_s >= 0.75 * o.model_s)) ++too_fast;
    EXPECT_LE(o.actual_s, 1.05 * o.model_s) << "case " << o.index;
    EXPECT_GE(o.actual_s, 0.75 * o.model_s) << "case " << o.index;
  }
  std::printf("cases over 1.05: %d, under 0.75: %d (of %d)\n", too_slow, too_fast, kCases);
}

}  // namespace
}  // namespace intercept::sim
