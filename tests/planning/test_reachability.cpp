// UavLimits and the reachability model: the minimum time to come to rest at a
// point, checked against closed forms (NOTES.md's rest-to-rest formula and its
// extensions to an initial velocity), and the paper's constant-speed model.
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

ReachabilityOptions without_latency() {
  ReachabilityOptions options;
  options.limits.response_latency_s = 0.0;
  return options;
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
  EXPECT_NEAR(limits.response_latency_s, 0.1, 1e-12);
  // g tan 45 deg = 9.81 > 5: MPC_ACC_HOR_MAX binds; at 20 deg the tilt does.
  EXPECT_NEAR(limits.horizontal_acceleration_m_s2(), 5.0, 1e-12);
  UavLimits low_tilt;
  low_tilt.max_tilt_rad = 20.0 * std::numbers::pi / 180.0;
  EXPECT_NEAR(low_tilt.horizontal_acceleration_m_s2(), 9.81 * std::tan(low_tilt.max_tilt_rad),
              1e-12);
  EXPECT_NO_THROW(limits.validate());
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
  ReachabilityOptions options;  // latency 0.1 s
  const ReachabilityModel model(options);
  const ReachabilityModel instant(without_latency());
  const Eigen::Vector3d target = kStart + Eigen::Vector3d(3, -1, 0.5);
  EXPECT_NEAR(model.min_time(kStart, kRest, target), instant.min_time(kStart, kRest, target) + 0.1,
              1e-9);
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
