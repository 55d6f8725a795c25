// UavLimits and the reachability model: the minimum time to come to rest at a
// point, checked against closed forms without drag (NOTES.md's rest-to-rest formula
// and its extensions to an initial velocity), against an independent integration of
// the drag, and the paper's constant-speed model.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <string>

#include "intercept/planning/reachability.hpp"
#include "intercept/planning/uav_limits.hpp"
#include "intercept/prediction/error.hpp"
#include "intercept/testing/matchers.hpp"

namespace intercept::planning {
namespace {

// NOTES.md: rest to rest over d with acceleration a and speed v.
double notes_rest_to_rest(double d, double a, double v) {
  return d <= v * v / a ? 2.0 * std::sqrt(d / a) : d / v + v / a;
}

// The drag-free closed forms at the bare limits: no latency, no drag, no acceleration scale.
ReachabilityOptions without_latency() {
  ReachabilityOptions options;
  options.limits.response_latency_s = 0.0;
  options.limits.linear_drag_per_s = 0.0;
  options.acceleration_scale = 1.0;
  options.vertical_acceleration_scale = 1.0;
  return options;
}

ReachabilityOptions with_drag(double c) {
  ReachabilityOptions options = without_latency();
  options.limits.linear_drag_per_s = c;
  return options;
}

// Independent check of a 1-D rest-to-rest time with drag: RK4 (dt 1e-4 s) of dv/dt = u - c v,
// accelerating at a for t1 then braking at a until at rest; t1 by bisection so that it stops
// at d (no speed limit reached). Returns t1 + the braking time.
double integrated_rest_to_rest(double d, double a, double c) {
  const double dt = 1e-4;
  const auto stop_point = [&](double t1, double* t_total) {
    double x = 0.0, v = 0.0, t = 0.0;
    const auto step = [&](double u, double h) {
      const auto f = [&](double vv) { return u - c * vv; };
      const double k1 = f(v), k2 = f(v + 0.5 * h * k1), k3 = f(v + 0.5 * h * k2),
                   k4 = f(v + h * k3);
      x += h * (v + h * (k1 + k2 + k3) / 6.0);
      v += h * (k1 + 2 * k2 + 2 * k3 + k4) / 6.0;
      t += h;
    };
    while (t + dt <= t1) step(a, dt);
    step(a, t1 - t);
    // Brake until v reaches 0 (the last step cut to land on it).
    while (v > 0.0) {
      const double v_before = v, x_before = x, t_before = t;
      step(-a, dt);
      if (v <= 0.0) {
        const double f = v_before / (v_before - v);
        x = x_before + f * (x - x_before);
        t = t_before + f * dt;
        v = 0.0;
      }
    }
    *t_total = t;
    return x;
  };
  double lo = 0.0, hi = 20.0, t_total = 0.0;
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    (stop_point(mid, &t_total) < d ? lo : hi) = mid;
  }
  stop_point(0.5 * (lo + hi), &t_total);
  return t_total;
}

const Eigen::Vector3d kStart(1.0, -2.0, 2.0);
const Eigen::Vector3d kRest = Eigen::Vector3d::Zero();

TEST(UavLimits, DefaultsArePx4sAndTheTiltCapsTheAcceleration) {
  const UavLimits limits;
  EXPECT_EQ(limits.max_horizontal_speed_m_s, 12.0);
  EXPECT_EQ(limits.max_horizontal_acceleration_m_s2, 5.0);
  EXPECT_EQ(limits.max_speed_up_m_s, 3.0);
  EXPECT_EQ(limits.max_speed_down_m_s, 1.5);
  EXPECT_EQ(limits.max_acceleration_up_m_s2, 4.0);
  EXPECT_EQ(limits.max_acceleration_down_m_s2, 3.0);
  EXPECT_NEAR(limits.max_yaw_rate_rad_s, 60.0 * std::numbers::pi / 180.0, 1e-12);
  EXPECT_NEAR(limits.response_latency_s, 0.12, 1e-12);
  // The sim's Iris: 0.2 N s/m on 1.535 kg, 28.27 N of full thrust.
  EXPECT_NEAR(limits.linear_drag_per_s, 0.1303, 1e-4);
  EXPECT_NEAR(limits.max_thrust_acceleration_m_s2, 18.414, 1e-3);
  // tan 45 deg (g - 3) = 6.81 > 5: MPC_ACC_HOR_MAX binds; at 20 deg the tilt does, taken
  // while accelerating down at the full 3 m/s^2 (the controller's F_xy <= F_z tan(tilt)).
  EXPECT_NEAR(limits.horizontal_acceleration_m_s2(), 5.0, 1e-12);
  UavLimits low_tilt;
  low_tilt.max_tilt_rad = 20.0 * std::numbers::pi / 180.0;
  EXPECT_NEAR(low_tilt.horizontal_acceleration_m_s2(),
              (9.81 - 3.0) * std::tan(low_tilt.max_tilt_rad), 1e-12);
  // Full climb and full horizontal fit in the thrust (|(5, 13.81)| = 14.7 < 18.4): PX4's 4.
  EXPECT_NEAR(limits.vertical_acceleration_up_m_s2(), 4.0, 1e-12);
  EXPECT_NO_THROW(limits.validate());
}

TEST(UavLimits, TheThrustIsSharedBetweenClimbAndHorizontal) {
  UavLimits weak;
  weak.max_thrust_acceleration_m_s2 = 14.0;  // |(5, 9.81 + a_up)| <= 14: a_up <= 3.27
  EXPECT_NEAR(weak.vertical_acceleration_up_m_s2(), std::sqrt(14.0 * 14.0 - 25.0) - 9.81, 1e-12);
  EXPECT_NEAR(weak.horizontal_acceleration_m_s2(), 5.0, 1e-12);
  EXPECT_NO_THROW(weak.validate());
  // Climbing takes longer with the weaker airframe; the horizontal is unchanged.
  ReachabilityOptions strong_options = with_drag(0.0), weak_options = with_drag(0.0);
  weak_options.limits = weak;
  weak_options.limits.response_latency_s = 0.0;
  weak_options.limits.linear_drag_per_s = 0.0;
  const ReachabilityModel strong(strong_options), weak_model(weak_options);
  const Eigen::Vector3d up = kStart + Eigen::Vector3d(0, 0, 1),
                        across = kStart + Eigen::Vector3d(3, 0, 0);
  EXPECT_GT(weak_model.min_time(kStart, kRest, up), strong.min_time(kStart, kRest, up) + 0.02);
  EXPECT_NEAR(weak_model.min_time(kStart, kRest, across), strong.min_time(kStart, kRest, across),
              1e-12);
}

TEST(UavLimits, ValidateNamesTheBadField) {
  const auto message_of = [](const UavLimits& limits) {
    try {
      limits.validate();
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  UavLimits a;
  a.max_speed_down_m_s = -1.0;
  EXPECT_NE(message_of(a).find("max_speed_down_m_s"), std::string::npos) << message_of(a);
  UavLimits b;
  b.max_tilt_rad = 2.0;
  EXPECT_NE(message_of(b).find("max_tilt_rad"), std::string::npos) << message_of(b);
  UavLimits c;
  c.response_latency_s = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(message_of(c).find("response_latency_s"), std::string::npos) << message_of(c);
  UavLimits drag;
  drag.linear_drag_per_s = -0.1;
  EXPECT_NE(message_of(drag).find("linear_drag_per_s"), std::string::npos) << message_of(drag);
  UavLimits thrust;
  thrust.max_thrust_acceleration_m_s2 = 10.0;  // cannot climb while accelerating at 5
  EXPECT_NE(message_of(thrust).find("max_thrust_acceleration_m_s2"), std::string::npos)
      << message_of(thrust);
  UavLimits down;
  down.max_acceleration_down_m_s2 = 9.81;
  EXPECT_NE(message_of(down).find("max_acceleration_down_m_s2"), std::string::npos)
      << message_of(down);
  UavLimits d;
  d.max_horizontal_acceleration_m_s2 = 0.0;
  EXPECT_THROW(ReachabilityModel(ReachabilityOptions{ReachModelKind::kBangCoastBang, d, 5.0}),
               Error);
  ReachabilityOptions e;
  e.paper_speed_m_s = 0.0;
  EXPECT_THROW(ReachabilityModel{e}, Error);
}

TEST(Reachability, RestToRestMatchesTheNotesFormulaInBothRegimes) {
  const ReachabilityModel model(without_latency());
  // v^2 / a = 144 / 5 = 28.8 m: below it the speed limit is never reached.
  for (const double d : {0.3, 1.0, 5.0, 28.0, 28.8, 30.0, 60.0}) {
    const double expected = notes_rest_to_rest(d, 5.0, 12.0);
    // Along x, along y and diagonally (the horizontal limits are on the norm).
    EXPECT_NEAR(model.min_time(kStart, kRest, kStart + Eigen::Vector3d(d, 0, 0)), expected, 1e-9)
        << d;
    EXPECT_NEAR(model.min_time(kStart, kRest, kStart + Eigen::Vector3d(0, -d, 0)), expected, 1e-9)
        << d;
    const Eigen::Vector3d diagonal = Eigen::Vector3d(1, 1, 0).normalized() * d;
    EXPECT_NEAR(model.min_time(kStart, kRest, kStart + diagonal), expected, 1e-9) << d;
  }
  // Coast regime, explicitly: 60 m at 12 m/s and 5 m/s^2 is 60/12 + 12/5 = 7.4 s.
  EXPECT_NEAR(model.min_time(kStart, kRest, kStart + Eigen::Vector3d(60, 0, 0)), 7.4, 1e-9);
  // Triangle regime: 5 m is 2 sqrt(1) = 2 s.
  EXPECT_NEAR(model.min_time(kStart, kRest, kStart + Eigen::Vector3d(5, 0, 0)), 2.0, 1e-9);
  // Already there, at rest.
  EXPECT_EQ(model.min_time(kStart, kRest, kStart), 0.0);
}

TEST(Reachability, TheLatencyIsAddedFromRest) {
  ReachabilityOptions options;  // latency 0.12 s
  ReachabilityOptions instant_options = options;
  instant_options.limits.response_latency_s = 0.0;
  const ReachabilityModel model(options), instant(instant_options);
  const Eigen::Vector3d target = kStart + Eigen::Vector3d(3, -1, 0.5);
  EXPECT_NEAR(model.min_time(kStart, kRest, target), instant.min_time(kStart, kRest, target) + 0.12,
              1e-9);
}

TEST(Reachability, TheAccelerationScalesSlowTheProfileAsTheClosedFormsSay) {
  // Rest to rest over 2 m, horizontal, no drag, no latency: 2 sqrt(d / (s a)).
  ReachabilityOptions scaled = without_latency();
  scaled.acceleration_scale = 0.6;
  scaled.vertical_acceleration_scale = 0.5;
  const ReachabilityModel model(scaled);
  EXPECT_NEAR(model.min_time(kStart, kRest, kStart + Eigen::Vector3d(2, 0, 0)),
              2.0 * std::sqrt(2.0 / (0.6 * 5.0)), 1e-9);
  // 0.5 m down from rest: down at a1 = 0.5 x 3, braking at a2 = 0.5 x 4 (up), drag-free:
  // peak vp = sqrt(2 d a1 a2 / (a1 + a2)) = 0.93 m/s (under 1.5), t = vp / a1 + vp / a2.
  const double a1 = 1.5, a2 = 2.0, vp = std::sqrt(2.0 * 0.5 * a1 * a2 / (a1 + a2));
  EXPECT_NEAR(model.min_time(kStart, kRest, kStart + Eigen::Vector3d(0, 0, -0.5)),
              vp / a1 + vp / a2, 1e-9);
  ReachabilityOptions bad = without_latency();
  bad.acceleration_scale = 0.0;
  EXPECT_THROW(ReachabilityModel{bad}, Error);
  bad = without_latency();
  bad.vertical_acceleration_scale = 1.5;
  EXPECT_THROW(ReachabilityModel{bad}, Error);
}

TEST(Reachability, MovingAwayTakesLongerThanFromRestByTheBrakingDetour) {
  const ReachabilityModel model(without_latency());
  const double d = 4.0, a = 5.0, v0 = 3.0;
  const Eigen::Vector3d target = kStart + Eigen::Vector3d(d, 0, 0);
  const double from_rest = model.min_time(kStart, kRest, target);
  const double away = model.min_time(kStart, Eigen::Vector3d(-v0, 0, 0), target);
  EXPECT_GT(away, from_rest + 0.5);
  // Brake (v0 / a, drifting v0^2 / 2a further away), then rest to rest.
  EXPECT_NEAR(away, v0 / a + notes_rest_to_rest(d + v0 * v0 / (2 * a), a, 12.0), 1e-9);
}

TEST(Reachability, MovingTowardsAtTheRightSpeedIsShorter) {
  const ReachabilityModel model(without_latency());
  const double d = 4.0, a = 5.0;
  const Eigen::Vector3d target = kStart + Eigen::Vector3d(d, 0, 0);
  const double from_rest = model.min_time(kStart, kRest, target);
  // A little speed towards it helps ...
  EXPECT_LT(model.min_time(kStart, Eigen::Vector3d(2, 0, 0), target), from_rest);
  // ... and exactly the braking speed sqrt(2 a d) makes it pure braking: v / a (up to
  // the square root of the rounding of v^2 / 2a against d).
  const double v_brake = std::sqrt(2 * a * d);
  EXPECT_NEAR(model.min_time(kStart, Eigen::Vector3d(v_brake, 0, 0), target), v_brake / a, 1e-6);
  // Too fast overshoots: brake past it, come back over the overshoot.
  const double v_fast = 8.0;
  const double overshoot = v_fast * v_fast / (2 * a) - d;
  EXPECT_NEAR(model.min_time(kStart, Eigen::Vector3d(v_fast, 0, 0), target),
              v_fast / a + notes_rest_to_rest(overshoot, a, 12.0), 1e-9);
}

TEST(Reachability, CrossTrackVelocityCostsTime) {
  const ReachabilityModel model(without_latency());
  // Only a sideways velocity, no distance: null it and come back, (1 + sqrt 2) v / a.
  EXPECT_NEAR(model.min_time(kStart, Eigen::Vector3d(0, 2, 0), kStart),
              (1 + std::numbers::sqrt2) * 2.0 / 5.0, 1e-9);
  const Eigen::Vector3d target = kStart + Eigen::Vector3d(3, 0, 0);
  const double straight = model.min_time(kStart, kRest, target);
  const double sideways = model.min_time(kStart, Eigen::Vector3d(0, 2, 0), target);
  EXPECT_GT(sideways, straight);
  // Bounded by splitting the acceleration evenly between the two axes.
  const double a_half = 5.0 / std::numbers::sqrt2;
  EXPECT_LE(sideways, std::max(notes_rest_to_rest(3.0, a_half, 12.0),
                               (1 + std::numbers::sqrt2) * 2.0 / a_half) +
                          1e-9);
}

TEST(Reachability, VerticalLimitsAreAsymmetric) {
  const ReachabilityModel model(without_latency());
  // Up 1 m: accelerate at 4, brake at 3, peak sqrt(2 d a1 a2 / (a1 + a2)) = 1.85 m/s < 3.
  const double v_up = std::sqrt(2.0 * 1.0 * 4.0 * 3.0 / 7.0);
  const double up = v_up / 4.0 + v_up / 3.0;
  EXPECT_NEAR(model.min_time(kStart, kRest, kStart + Eigen::Vector3d(0, 0, 1)), up, 1e-9);
  // Down 1 m: accelerate at 3, brake at 4, the same peak would exceed 1.5 m/s: coast at 1.5.
  const double vm = 1.5;
  const double down = vm / 3.0 + vm / 4.0 + (1.0 - vm * vm / 6.0 - vm * vm / 8.0) / vm;
  EXPECT_NEAR(model.min_time(kStart, kRest, kStart + Eigen::Vector3d(0, 0, -1)), down, 1e-9);
  // Over 3 m both reach their speed limits, and going down takes much longer:
  // up 3/4 + 3/3 + (3 - 9/8 - 9/6) / 3 = 1.875 s, down 1.5/3 + 1.5/4 + (3 - 3/8 - 9/32) / 1.5.
  const double up3 = model.min_time(kStart, kRest, kStart + Eigen::Vector3d(0, 0, 3));
  const double down3 = model.min_time(kStart, kRest, kStart + Eigen::Vector3d(0, 0, -3));
  EXPECT_NEAR(up3, 1.875, 1e-9);
  EXPECT_NEAR(down3, 0.5 + 0.375 + (3.0 - 0.375 - 0.28125) / 1.5, 1e-9);
  EXPECT_GT(down3, up3 + 0.5);
  // The slower axis group decides: 1 m up and 0.3 m across is the vertical time.
  EXPECT_NEAR(model.min_time(kStart, kRest, kStart + Eigen::Vector3d(0.3, 0, 1)), up, 1e-9);
}

TEST(Reachability, PapersModelIsConstantFiveMetresPerSecond) {
  ReachabilityOptions options;
  options.kind = ReachModelKind::kPaperConstantSpeed;
  const ReachabilityModel model(options);
  const Eigen::Vector3d target = kStart + Eigen::Vector3d(3, -4, 0);  // 5 m
  EXPECT_NEAR(model.min_time(kStart, kRest, target), 1.0, 1e-12);
  // No acceleration limit, no latency: the velocity does not matter.
  EXPECT_NEAR(model.min_time(kStart, Eigen::Vector3d(-10, 3, 1), target), 1.0, 1e-12);
  EXPECT_NEAR(model.min_time(kStart, kRest, kStart + Eigen::Vector3d(0, 0, -2)), 0.4, 1e-12);
  EXPECT_TRUE(model.can_reach(kStart, kRest, target, 1.0 + 1e-9));
  EXPECT_FALSE(model.can_reach(kStart, kRest, target, 1.0 - 1e-9));
  // It is far more optimistic than the bang-coast-bang model over short hops.
  const ReachabilityModel real;
  EXPECT_GT(real.min_time(kStart, kRest, target), 1.5);
}

TEST(Reachability, CanReachAgreesWithMinTimeOverRandomStates) {
  std::mt19937 rng(20240601);
  std::uniform_real_distribution<double> pos(-8.0, 8.0), vel(-6.0, 6.0), vz(-2.0, 2.0);
  const ReachabilityModel model;
  int checked = 0;
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3d p(pos(rng), pos(rng), 2.0 + 0.2 * pos(rng));
    const Eigen::Vector3d v(vel(rng), vel(rng), vz(rng));
    const Eigen::Vector3d q(pos(rng), pos(rng), 2.0 + 0.2 * pos(rng));
    const double t = model.min_time(p, v, q);
    ASSERT_TRUE(std::isfinite(t)) << i;
    ASSERT_GE(t, 0.1);  // the latency
    EXPECT_TRUE(model.can_reach(p, v, q, t * (1 + 1e-9) + 1e-9)) << i;
    EXPECT_FALSE(model.can_reach(p, v, q, t * (1 - 1e-6) - 1e-6)) << i;
    ++checked;
  }
  EXPECT_EQ(checked, 2000);
}

TEST(Reachability, TheProfileEndsAtRestOnTheTargetWithinTheLimits) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> pos(-6.0, 6.0), vel(-5.0, 5.0), vz(-1.5, 1.5);
  const ReachabilityModel model;
  const UavLimits& limits = model.options().limits;
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector3d p(pos(rng), pos(rng), 2.0 + 0.3 * pos(rng));
    const Eigen::Vector3d v(vel(rng), vel(rng), vz(rng));
    const Eigen::Vector3d q(pos(rng), pos(rng), 2.0 + 0.3 * pos(rng));
    const ReachProfile profile = model.profile(p, v, q);
    ASSERT_NEAR(profile.time_s, model.min_time(p, v, q), 1e-9) << i;
    Eigen::Vector3d p_t, v_t, a_t;
    profile.sample(0.0, &p_t, &v_t, &a_t);
    EXPECT_VEC_NEAR(p_t, p, 1e-12);
    EXPECT_VEC_NEAR(v_t, v, 1e-12);
    profile.sample(profile.time_s, &p_t, &v_t, &a_t);
    EXPECT_VEC_NEAR(p_t, q, 1e-6) << i;
    EXPECT_VEC_NEAR(v_t, Eigen::Vector3d::Zero(), 1e-6) << i;
    // Within the limits all along (speed: once down to the limit, when starting above it).
    for (double t = 0.0; t < profile.time_s; t += 0.01) {
      profile.sample(t, &p_t, &v_t, &a_t);
      ASSERT_LE(a_t.head<2>().norm(), limits.max_horizontal_acceleration_m_s2 + 1e-9) << i;
      ASSERT_LE(a_t.z(), limits.max_acceleration_up_m_s2 + 1e-9) << i;
      ASSERT_GE(a_t.z(), -limits.max_acceleration_down_m_s2 - 1e-9) << i;
      ASSERT_LE(v_t.z(), std::max(limits.max_speed_up_m_s, v.z()) + 1e-9) << i;
      ASSERT_GE(v_t.z(), std::min(-limits.max_speed_down_m_s, v.z()) - 1e-9) << i;
    }
  }
}

TEST(Reachability, DragSlowsRestToRestAsAnIndependentIntegrationDoes) {
  const double c = 0.2 / 1.535;
  const ReachabilityModel model(with_drag(c));
  const ReachabilityModel drag_free(without_latency());
  // Below the 12 m/s limit (no coast): against RK4 of dv/dt = +-5 - c v.
  for (const double d : {0.3, 1.0, 3.0, 8.0, 20.0}) {
    const Eigen::Vector3d target = kStart + Eigen::Vector3d(d, 0, 0);
    const double t = model.min_time(kStart, kRest, target);
    EXPECT_NEAR(t, integrated_rest_to_rest(d, 5.0, c), 2e-4) << d;
    EXPECT_GT(t, drag_free.min_time(kStart, kRest, target)) << d;
  }
  // 8 m: 2.530 s without drag (2 sqrt(8 / 5)), 2.536 s with it: the drag slows the
  // acceleration and helps the braking nearly as much.
  EXPECT_NEAR(model.min_time(kStart, kRest, kStart + Eigen::Vector3d(8, 0, 0)), 2.5356, 1e-4);
  // A vanishing drag gives the drag-free times (the closed forms stay exact as c -> 0).
  const ReachabilityModel tiny(with_drag(1e-12));
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> pos(-8.0, 8.0), vel(-6.0, 6.0), vz(-2.0, 2.0);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d v(vel(rng), vel(rng), vz(rng));
    const Eigen::Vector3d q = kStart + Eigen::Vector3d(pos(rng), pos(rng), 0.2 * pos(rng));
    EXPECT_NEAR(tiny.min_time(kStart, v, q), drag_free.min_time(kStart, v, q), 1e-8) << i;
  }
}

TEST(Reachability, CoastingAtTheSpeedLimitCostsThrustAgainstTheDrag) {
  // 100 m: coasts at 12 m/s; holding it costs c vm = 1.56 m/s^2 of the 5.
  const double c = 0.2 / 1.535;
  const ReachabilityModel model(with_drag(c));
  const ReachProfile profile = model.profile(kStart, kRest, kStart + Eigen::Vector3d(100, 0, 0));
  ASSERT_GT(profile.along.t2, 1.0);
  Eigen::Vector3d p, v, a;
  profile.sample(profile.along.t1 + 0.5 * profile.along.t2, &p, &v, &a);
  EXPECT_NEAR(v.x(), 12.0, 1e-9);
  EXPECT_NEAR(a.x(), c * 12.0, 1e-9);
  // Accelerating to 12 m/s takes (1/c) ln(5 / (5 - 12 c)) = 2.88 s (2.4 s without drag).
  EXPECT_NEAR(profile.along.t1, std::log(5.0 / (5.0 - 12.0 * c)) / c, 1e-9);
  // With a drag too strong for the limit (c vm >= a) the top speed a / c = 5 m/s is never
  // reached: no coast, and the time exceeds d / (a / c).
  const ReachabilityModel draggy(with_drag(1.0));
  const ReachProfile slow = draggy.profile(kStart, kRest, kStart + Eigen::Vector3d(50, 0, 0));
  EXPECT_EQ(slow.along.t2, 0.0);
  EXPECT_GT(slow.time_s, 50.0 / 5.0);
  EXPECT_TRUE(std::isfinite(slow.time_s));
}

TEST(Reachability, TheProfileSampleIntegratesTheDragDynamics) {
  // Finite differences of sample(): dx/dt = v and dv/dt = u - c v, with u the sampled acceleration.
  const double c = 0.2 / 1.535;
  const ReachabilityModel model(with_drag(c));
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> pos(-6.0, 6.0), vel(-5.0, 5.0), vz(-1.5, 1.5);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d v0(vel(rng), vel(rng), vz(rng));
    const Eigen::Vector3d q = kStart + Eigen::Vector3d(pos(rng), pos(rng), 0.3 * pos(rng));
    const ReachProfile profile = model.profile(kStart, v0, q);
    const double h = 1e-5;
    for (double t = 0.013; t < profile.time_s - 2 * h; t += 0.05) {
      Eigen::Vector3d p_minus, v_minus, p_plus, v_plus, p_t, v_t, a_t;
      profile.sample(t - h, &p_minus, &v_minus, nullptr);
      profile.sample(t + h, &p_plus, &v_plus, nullptr);
      profile.sample(t, &p_t, &v_t, &a_t);
      const Eigen::Vector3d dv = (v_plus - v_minus) / (2 * h);
      const Eigen::Vector3d dx = (p_plus - p_minus) / (2 * h);
      ASSERT_LT((dx - v_t).norm(), 1e-5) << i << " t " << t;
      // Away from the switches (a jump in u spoils the central difference).
      if ((dv - (a_t - c * v_t)).norm() > 1e-3) {
        Eigen::Vector3d a_minus, a_plus;
        profile.sample(t - h, nullptr, nullptr, &a_minus);
        profile.sample(t + h, nullptr, nullptr, &a_plus);
        ASSERT_FALSE(a_minus.isApprox(a_plus, 1e-12)) << i << " t " << t;
      }
    }
    Eigen::Vector3d p_end, v_end;
    profile.sample(profile.time_s, &p_end, &v_end, nullptr);
    EXPECT_VEC_NEAR(p_end, q, 1e-6) << i;
    EXPECT_VEC_NEAR(v_end, Eigen::Vector3d::Zero(), 1e-6) << i;
  }
}

TEST(Reachability, NonFiniteInputIsNeverReachable) {
  const ReachabilityModel model;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const Eigen::Vector3d bad(nan, 0, 2);
  EXPECT_FALSE(model.can_reach(kStart, kRest, bad, 10.0));
  EXPECT_FALSE(model.can_reach(bad, kRest, kStart, 10.0));
  EXPECT_FALSE(model.can_reach(kStart, kRest, kStart, nan));
  EXPECT_FALSE(std::isfinite(model.min_time(kStart, Eigen::Vector3d(0, nan, 0), kStart)));
}

TEST(AxisProfile, TimeOptimalProfileHandlesBothSignsAndAStartAboveTheLimit) {
  const AxisLimits limits{3.0, 1.5, 4.0, 3.0};  // the vertical axis
  // Down 2 m starting at 2.5 m/s downwards (faster than the 1.5 m/s limit).
  const AxisProfile profile = time_optimal_profile(-2.0, -2.5, limits);
  double x, v, a;
  profile.sample(profile.duration(), &x, &v, &a);
  EXPECT_NEAR(x, -2.0, 1e-9);
  EXPECT_EQ(v, 0.0);
  profile.sample(0.0, &x, &v, &a);
  EXPECT_EQ(v, -2.5);
  EXPECT_GT(a, 0.0);  // braking (upwards) first
  // Braking from 2.5 to 1.5 at 4, coasting, braking to rest at 4: distance 2 exactly covered.
  const double brake1 = 1.0 / 4.0, brake2 = 1.5 / 4.0;
  const double coast = (2.0 - (2.5 * 2.5) / 8.0) / 1.5;
  EXPECT_NEAR(profile.duration(), brake1 + coast + brake2, 1e-9);
}

}  // namespace
}  // namespace intercept::planning
