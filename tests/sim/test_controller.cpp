// The PX4-style cascade flying the simulated Iris (closed loop, 1 kHz):
// hover, 3 m horizontal and vertical steps against the PX4 limits and the
// rest-to-rest bang-bang time, yaw steps against the yaw-rate limit, mixer
// priorities, bad inputs, parameter validation, and the multi-rate cascade
// (outer loops every N-th update) against the single-rate one.

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "intercept/planning/setpoint.hpp"
#include "intercept/prediction/error.hpp"
#include "intercept/sim/controller.hpp"
#include "intercept/sim/quadrotor.hpp"
#include "intercept/sim/random.hpp"
#include "intercept/testing/matchers.hpp"

namespace intercept::sim {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kDt = 1e-3;

// NOTES.md: rest-to-rest time over d with acceleration a and speed v limits.
double bang_bang_time(double d, double a, double v) {
  return d <= v * v / a ? 2.0 * std::sqrt(d / a) : d / v + v / a;
}

QuadrotorState hovering_at(const Eigen::Vector3d& p_world, double yaw_rad = 0.0) {
  QuadrotorState state;
  state.p_world = p_world;
  state.q_world_body = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ());
  state.rotor_speed.setConstant(QuadrotorParams::iris().hover_rotor_speed());
  return state;
}

planning::Setpoint setpoint_at(const Eigen::Vector3d& p_world, double yaw_rad = 0.0) {
  planning::Setpoint setpoint;
  setpoint.p_world = p_world;
  setpoint.yaw_rad = yaw_rad;
  return setpoint;
}

double tilt_of(const Eigen::Quaterniond& q) {
  return std::acos(std::clamp((q * Eigen::Vector3d::UnitZ()).z(), -1.0, 1.0));
}

double yaw_of(const Eigen::Quaterniond& q) {
  const Eigen::Vector3d x = q * Eigen::Vector3d::UnitX();
  return std::atan2(x.y(), x.x());
}

// The body and its controller at the physics rate; the controller sees the truth
// (or the truth plus white noise when odometry_noise is set).
struct ClosedLoop {
  explicit ClosedLoop(const QuadrotorState& start, const ControllerParams& controller = {},
                      const QuadrotorParams& body = {}, const QuadrotorParams& model = {})
      : quad(body, start), ctl(controller, model) {
    ctl.reset(quad.state());
  }

  using Observer = std::function<void(double t_s, const Quadrotor&, const PositionController&)>;
  void run(double seconds, const planning::Setpoint& setpoint, const Observer& observe) {
    const int steps = static_cast<int>(std::lround(seconds / kDt));
    for (int k = 0; k < steps; ++k) {
      QuadrotorState odometry = quad.state();
      if (position_noise_m > 0.0 || velocity_noise_m_s > 0.0) {
        for (int i = 0; i < 3; ++i) {
          odometry.p_world[i] += position_noise_m * rng.normal();
          odometry.v_world[i] += velocity_noise_m_s * rng.normal();
        }
      }
      quad.step(ctl.update(odometry, setpoint, kDt), kDt);
      t_s += kDt;
      if (observe) observe(t_s, quad, ctl);
    }
  }

  Quadrotor quad;
  PositionController ctl;
  double t_s = 0.0;
  double position_noise_m = 0.0;
  double velocity_noise_m_s = 0.0;
  Rng rng{11};
};

// Peaks and the settling time of a step response.
struct StepResponse {
  double settle_s = 0.0;  // last time outside (tolerance_m, tolerance_m_s)
  double peak_speed_xy = 0.0;
  double peak_speed_up = 0.0;
  double peak_speed_down = 0.0;
  double peak_accel_xy = 0.0;         // of the body (thrust and drag)
  double peak_thrust_accel_xy = 0.0;  // of the rotor thrust alone, without the drag
  double peak_tilt_rad = 0.0;
  double peak_overshoot_m = 0.0;  // past the target along the step
  // Of the setpoint chain (ControllerDebug).
  double peak_v_sp_xy = 0.0;
  double peak_a_sp_xy = 0.0;
  double peak_v_sp_up = 0.0;
  double peak_v_sp_down = 0.0;
  double peak_thrust_tilt_rad = 0.0;
};

StepResponse fly_step(ClosedLoop& loop, const planning::Setpoint& target, double seconds,
                      double tolerance_m = 0.05, double tolerance_m_s = 0.1,
                      const ClosedLoop::Observer& also = nullptr) {
  StepResponse r;
  const Eigen::Vector3d start = loop.quad.state().p_world;
  const Eigen::Vector3d direction = (target.p_world - start).normalized();
  loop.run(seconds, target, [&](double t, const Quadrotor& quad, const PositionController& ctl) {
    const QuadrotorState& s = quad.state();
    if ((s.p_world - target.p_world).norm() > tolerance_m || s.v_world.norm() > tolerance_m_s) {
      r.settle_s = t;
    }
    r.peak_speed_xy = std::max(r.peak_speed_xy, s.v_world.head<2>().norm());
    r.peak_speed_up = std::max(r.peak_speed_up, s.v_world.z());
    r.peak_speed_down = std::max(r.peak_speed_down, -s.v_world.z());
    r.peak_accel_xy = std::max(r.peak_accel_xy, quad.acceleration_world().head<2>().norm());
    const Eigen::Vector3d thrust_accel = s.q_world_body * Eigen::Vector3d::UnitZ() *
                                         (quad.wrench(s.rotor_speed)[0] / quad.params().mass_kg);
    r.peak_thrust_accel_xy = std::max(r.peak_thrust_accel_xy, thrust_accel.head<2>().norm());
    r.peak_tilt_rad = std::max(r.peak_tilt_rad, tilt_of(s.q_world_body));
    r.peak_overshoot_m = std::max(r.peak_overshoot_m, (s.p_world - target.p_world).dot(direction));
    const ControllerDebug& d = ctl.last();
    r.peak_v_sp_xy = std::max(r.peak_v_sp_xy, d.v_sp_world.head<2>().norm());
    r.peak_a_sp_xy = std::max(r.peak_a_sp_xy, d.a_sp_world.head<2>().norm());
    r.peak_v_sp_up = std::max(r.peak_v_sp_up, d.v_sp_world.z());
    r.peak_v_sp_down = std::max(r.peak_v_sp_down, -d.v_sp_world.z());
    const Eigen::Vector3d& f = d.thrust_sp_world;
    r.peak_thrust_tilt_rad =
        std::max(r.peak_thrust_tilt_rad, std::atan2(f.head<2>().norm(), f.z()));
    if (also) also(t, quad, ctl);
  });
  return r;
}

TEST(ControllerParams, Px4Defaults) {
  const ControllerParams p = ControllerParams::px4_defaults();
  EXPECT_DOUBLE_EQ(p.xy_p, 0.95);
  EXPECT_DOUBLE_EQ(p.xy_vel_p_acc, 1.8);
  EXPECT_DOUBLE_EQ(p.z_vel_i_acc, 2.0);
  EXPECT_DOUBLE_EQ(p.xy_vel_max_m_s, 12.0);
  EXPECT_DOUBLE_EQ(p.acc_hor_max_m_s2, 5.0);
  EXPECT_NEAR(p.tilt_max_air_rad, std::numbers::pi / 4.0, 1e-15);
  EXPECT_NEAR(p.yaw_rate_auto_max_rad_s, 60.0 * kDeg, 1e-15);
  EXPECT_NEAR(p.roll_rate_max_rad_s, 220.0 * kDeg, 1e-15);
  EXPECT_NEAR(p.yaw_rate_max_rad_s, 200.0 * kDeg, 1e-15);
  EXPECT_DOUBLE_EQ(p.roll_p, 6.5);
  EXPECT_DOUBLE_EQ(p.yaw_p, 2.8);
  EXPECT_EQ(p.outer_loop_divider, 4);  // 250 Hz outer loops at the 1 kHz physics
  EXPECT_NO_THROW(p.validate());
}

TEST(ControllerParams, ValidateNamesTheBadField) {
  struct Case {
    std::string field;
    std::function<void(ControllerParams&)> spoil;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<Case> cases = {
      {"xy_p", [](ControllerParams& p) { p.xy_p = 0.0; }},
      {"z_p", [nan](ControllerParams& p) { p.z_p = nan; }},
      {"xy_vel_p_acc", [](ControllerParams& p) { p.xy_vel_p_acc = -1.8; }},
      {"xy_vel_i_acc", [](ControllerParams& p) { p.xy_vel_i_acc = -0.4; }},
      {"z_vel_d_acc", [](ControllerParams& p) { p.z_vel_d_acc = -1.0; }},
      {"vel_deriv_cutoff_hz", [](ControllerParams& p) { p.vel_deriv_cutoff_hz = 0.0; }},
      {"xy_vel_max_m_s", [](ControllerParams& p) { p.xy_vel_max_m_s = 0.0; }},
      {"z_vel_max_up_m_s", [](ControllerParams& p) { p.z_vel_max_up_m_s = -3.0; }},
      {"z_vel_max_dn_m_s", [](ControllerParams& p) { p.z_vel_max_dn_m_s = 0.0; }},
      {"acc_hor_max_m_s2", [](ControllerParams& p) { p.acc_hor_max_m_s2 = 0.0; }},
      {"acc_up_max_m_s2", [nan](ControllerParams& p) { p.acc_up_max_m_s2 = nan; }},
      {"tilt_max_air_rad", [](ControllerParams& p) { p.tilt_max_air_rad = 1.6; }},
      {"yaw_rate_auto_max_rad_s", [](ControllerParams& p) { p.yaw_rate_auto_max_rad_s = 0.0; }},
      {"thr_min", [](ControllerParams& p) { p.thr_min = -0.1; }},
      {"thr_max", [](ControllerParams& p) { p.thr_max = 1.2; }},
      {"thr_xy_marg", [](ControllerParams& p) { p.thr_xy_marg = 1.0; }},
      {"roll_p", [](ControllerParams& p) { p.roll_p = 0.0; }},
      {"yaw_p", [](ControllerParams& p) { p.yaw_p = -2.8; }},
      {"pitch_rate_max_rad_s", [](ControllerParams& p) { p.pitch_rate_max_rad_s = 0.0; }},
      {"yaw_rate_max_rad_s", [nan](ControllerParams& p) { p.yaw_rate_max_rad_s = nan; }},
      {"rate_p_n_m_s", [](ControllerParams& p) { p.rate_p_n_m_s.z() = 0.0; }},
      {"rate_i_n_m", [](ControllerParams& p) { p.rate_i_n_m.x() = -0.1; }},
      {"rate_int_lim_n_m", [nan](ControllerParams& p) { p.rate_int_lim_n_m.y() = nan; }},
      {"rate_deriv_cutoff_hz", [](ControllerParams& p) { p.rate_deriv_cutoff_hz = -30.0; }},
      {"outer_loop_divider", [](ControllerParams& p) { p.outer_loop_divider = 0; }},
      {"outer_loop_divider", [](ControllerParams& p) { p.outer_loop_divider = -4; }},
  };
  for (const Case& c : cases) {
    ControllerParams params;
    c.spoil(params);
    try {
      params.validate();
      ADD_FAILURE() << c.field << ": no throw";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(c.field), std::string::npos) << e.what();
    }
    EXPECT_THROW((PositionController{params, QuadrotorParams::iris()}), Error) << c.field;
  }
  // The vehicle's parameters are validated too, and acc_down_max must stay below g.
  QuadrotorParams heavy;
  heavy.mass_kg = -1.0;
  EXPECT_THROW((PositionController{ControllerParams{}, heavy}), Error);
  ControllerParams plunge;
  plunge.acc_down_max_m_s2 = 9.81;
  try {
    PositionController ctl(plunge, QuadrotorParams::iris());
    ADD_FAILURE() << "no throw";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("acc_down_max_m_s2"), std::string::npos) << e.what();
  }
}

TEST(ControllerHover, HoldsPositionWithin2cmFor10s) {
  // GIVEN the Iris at rest at 2 m (rotors at hover speed), holding that point
  const Eigen::Vector3d hold(1.0, -1.0, 2.0);
  for (const double noise : {0.0, 1.0}) {
    SCOPED_TRACE(noise > 0.0 ? "noisy odometry" : "true odometry");
    ClosedLoop loop(hovering_at(hold, 0.3));
    // (noisy: white 5 mm on position and 2 cm/s on velocity, every millisecond)
    loop.position_noise_m = 0.005 * noise;
    loop.velocity_noise_m_s = 0.02 * noise;
    double worst = 0.0, worst_tilt = 0.0;
    // WHEN it flies for 10 s
    loop.run(10.0, setpoint_at(hold, 0.3),
             [&](double, const Quadrotor& quad, const PositionController&) {
               worst = std::max(worst, (quad.state().p_world - hold).norm());
               worst_tilt = std::max(worst_tilt, tilt_of(quad.state().q_world_body));
             });
    // THEN it never leaves a 2 cm ball around the hold point
    std::printf("[ measured ] hover (%s): max position error %.2e m, max tilt %.2f deg\n",
                noise > 0.0 ? "noisy odometry" : "truth", worst, worst_tilt / kDeg);
    EXPECT_LT(worst, 0.02);
    EXPECT_NEAR(yaw_of(loop.quad.state().q_world_body), 0.3, 1e-3);
  }
}

TEST(ControllerHover, IntegratorAbsorbsAMassMismatch) {
  // GIVEN a body 10% heavier than the controller's model of it
  QuadrotorParams body;
  body.mass_kg *= 1.1;
  const Eigen::Vector3d hold(0.0, 0.0, 2.0);
  ClosedLoop loop(hovering_at(hold), ControllerParams{}, body, QuadrotorParams::iris());
  double sag = 0.0;
  // WHEN it hovers for 20 s
  loop.run(20.0, setpoint_at(hold), [&](double, const Quadrotor& quad, const PositionController&) {
    sag = std::max(sag, hold.z() - quad.state().p_world.z());
  });
  // THEN it first sags (PX4's slow vertical integrator) and then holds the point
  std::printf("[ measured ] 10%% mass mismatch: max sag %.3f m, error after 20 s %.2e m\n", sag,
              (loop.quad.state().p_world - hold).norm());
  EXPECT_GT(sag, 0.05);
  EXPECT_LT(sag, 0.3);
  EXPECT_LT((loop.quad.state().p_world - hold).norm(), 0.005);
}

TEST(ControllerStep, Horizontal3mSettlesWithinTheLimits) {
  // GIVEN the Iris hovering at 2 m and a 3 m horizontal step of its setpoint
  const ControllerParams params;
  ClosedLoop loop(hovering_at({0, 0, 2}), params);
  const planning::Setpoint target = setpoint_at({3.0, 0.0, 2.0});
  // WHEN it flies to it
  const StepResponse r = fly_step(loop, target, 15.0);
  const double t_bang = bang_bang_time(3.0, params.acc_hor_max_m_s2, params.xy_vel_max_m_s);
  std::printf(
      "[ measured ] 3 m horizontal step: settle %.2f s (5 cm, 0.1 m/s) vs bang-bang T %.2f s "
      "(%.2f T); peak speed %.2f m/s, body accel %.2f m/s^2 (thrust %.2f, setpoint %.2f), "
      "tilt %.1f deg, overshoot %.3f m, climb/sink %.3f/%.3f m/s\n",
      r.settle_s, t_bang, r.settle_s / t_bang, r.peak_speed_xy, r.peak_accel_xy,
      r.peak_thrust_accel_xy, r.peak_a_sp_xy, r.peak_tilt_rad / kDeg, r.peak_overshoot_m,
      r.peak_speed_up, r.peak_speed_down);
  // THEN it settles no faster than the limits allow and within 5 T: PX4's linear
  // cascade approaches exponentially (position P 0.95 1/s) and its velocity
  // integrator winds up in transit (about 10% overshoot), measured 4.2 T.
  EXPECT_GT(r.settle_s, t_bang);
  EXPECT_LT(r.settle_s, 5.0 * t_bang);
  // AND no limit is exceeded: the setpoint chain exactly, the real body within
  // a margin of 5% on acceleration for the attitude/motor transients (measured: none needed)
  EXPECT_LE(r.peak_v_sp_xy, params.xy_vel_max_m_s + 1e-9);
  EXPECT_LE(r.peak_a_sp_xy, params.acc_hor_max_m_s2 + 1e-9);
  EXPECT_LE(r.peak_speed_xy, params.xy_vel_max_m_s);
  EXPECT_LE(r.peak_accel_xy, 1.05 * params.acc_hor_max_m_s2);
  EXPECT_LE(r.peak_thrust_accel_xy, 1.05 * params.acc_hor_max_m_s2);
  EXPECT_LE(r.peak_tilt_rad, params.tilt_max_air_rad);
  EXPECT_GT(r.peak_a_sp_xy, 0.95 * params.acc_hor_max_m_s2);  // the limit was reached
  // AND the altitude barely moves
  EXPECT_LT(std::max(r.peak_speed_up, r.peak_speed_down), 0.3);
}

TEST(ControllerStep, LongHorizontalStepRespectsTheSpeedLimit) {
  // GIVEN a 60 m step: the speed limit binds (12 m/s is reached after 2.4 s at 5 m/s^2)
  const ControllerParams params;
  ClosedLoop loop(hovering_at({0, 0, 2}), params);
  const StepResponse r = fly_step(loop, setpoint_at({36.0, 48.0, 2.0}), 20.0);
  std::printf(
      "[ measured ] 60 m step: peak speed %.3f m/s, thrust accel %.2f m/s^2 (body, with "
      "drag: %.2f), tilt %.1f deg\n",
      r.peak_speed_xy, r.peak_thrust_accel_xy, r.peak_accel_xy, r.peak_tilt_rad / kDeg);
  // THEN the speed reaches the limit (less the drag the velocity loop leaves) and no more
  EXPECT_LE(r.peak_v_sp_xy, params.xy_vel_max_m_s + 1e-9);
  EXPECT_GT(r.peak_speed_xy, 0.95 * params.xy_vel_max_m_s);
  EXPECT_LE(r.peak_speed_xy, 1.02 * params.xy_vel_max_m_s);
  // AND the thrust's horizontal acceleration stays within MPC_ACC_HOR_MAX + 5%; the
  // body's own exceeds it when braking, by the drag (0.2 N s/m: 1.6 m/s^2 at 12 m/s),
  // which the controller does not model (nor does PX4)
  EXPECT_LE(r.peak_a_sp_xy, params.acc_hor_max_m_s2 + 1e-9);
  EXPECT_LE(r.peak_thrust_accel_xy, 1.05 * params.acc_hor_max_m_s2);
  EXPECT_LE(r.peak_accel_xy, params.acc_hor_max_m_s2 + 0.2 * 12.5 / 1.535);
  EXPECT_LE(r.peak_tilt_rad, params.tilt_max_air_rad);
}

TEST(ControllerStep, TiltLimitHoldsWhenTheAccelerationLimitIsLoose) {
  // GIVEN MPC_ACC_HOR_MAX raised to 20 m/s^2: the 45 deg tilt limit binds (g tan 45 = 9.8 m/s^2)
  ControllerParams params;
  params.acc_hor_max_m_s2 = 20.0;
  ClosedLoop loop(hovering_at({0, 0, 5}), params);
  const StepResponse r = fly_step(loop, setpoint_at({20.0, 0.0, 5.0}), 10.0);
  std::printf(
      "[ measured ] tilt-limited step: thrust tilt %.2f deg, body tilt %.2f deg, "
      "body accel %.2f m/s^2\n",
      r.peak_thrust_tilt_rad / kDeg, r.peak_tilt_rad / kDeg, r.peak_accel_xy);
  // THEN the thrust setpoint tilts to exactly 45 deg and the body overshoots it by < 2 deg
  EXPECT_NEAR(r.peak_thrust_tilt_rad, params.tilt_max_air_rad, 1e-9);
  EXPECT_LE(r.peak_tilt_rad, params.tilt_max_air_rad + 2.0 * kDeg);
  EXPECT_GT(r.peak_accel_xy, 8.0);  // far more than the default 5 m/s^2
}

TEST(ControllerStep, Vertical3mStepsObeyTheVerticalSpeedLimits) {
  const ControllerParams params;
  const double margin = 0.05;  // [m/s] motor-lag transient of the real body
  {
    // GIVEN hover at 2 m WHEN the setpoint steps up 3 m
    ClosedLoop loop(hovering_at({0, 0, 2}), params);
    const StepResponse r = fly_step(loop, setpoint_at({0.0, 0.0, 5.0}), 15.0);
    const double t_bang = bang_bang_time(3.0, params.acc_up_max_m_s2, params.z_vel_max_up_m_s);
    std::printf(
        "[ measured ] 3 m climb: settle %.2f s vs T %.2f s (%.2f T), peak climb %.3f m/s, "
        "peak sink %.3f m/s\n",
        r.settle_s, t_bang, r.settle_s / t_bang, r.peak_speed_up, r.peak_speed_down);
    EXPECT_LE(r.peak_v_sp_up, params.z_vel_max_up_m_s + 1e-9);
    EXPECT_LE(r.peak_speed_up, params.z_vel_max_up_m_s + margin);
    EXPECT_GT(r.settle_s, t_bang);
    EXPECT_LT(r.settle_s, 5.0 * t_bang);
    EXPECT_LT(r.peak_speed_down, 0.1);
  }
  {
    // GIVEN hover at 5 m WHEN the setpoint steps down 3 m (the 1.5 m/s sink limit binds)
    ClosedLoop loop(hovering_at({0, 0, 5}), params);
    const StepResponse r = fly_step(loop, setpoint_at({0.0, 0.0, 2.0}), 15.0);
    const double t_bang = bang_bang_time(3.0, params.acc_down_max_m_s2, params.z_vel_max_dn_m_s);
    std::printf(
        "[ measured ] 3 m descent: settle %.2f s vs T %.2f s (%.2f T), peak sink %.3f m/s\n",
        r.settle_s, t_bang, r.settle_s / t_bang, r.peak_speed_down);
    EXPECT_LE(r.peak_v_sp_down, params.z_vel_max_dn_m_s + 1e-9);
    EXPECT_LE(r.peak_speed_down, params.z_vel_max_dn_m_s + margin);
    EXPECT_GT(r.peak_speed_down, params.z_vel_max_dn_m_s - margin);
    EXPECT_GT(r.settle_s, t_bang);
    EXPECT_LT(r.settle_s, 5.0 * t_bang);
  }
  {
    // GIVEN hover at 2 m WHEN the setpoint steps up 10 m (the 3 m/s climb limit binds)
    ClosedLoop loop(hovering_at({0, 0, 2}), params);
    const StepResponse r = fly_step(loop, setpoint_at({0.0, 0.0, 12.0}), 15.0);
    std::printf("[ measured ] 10 m climb: peak climb %.3f m/s\n", r.peak_speed_up);
    EXPECT_LE(r.peak_speed_up, params.z_vel_max_up_m_s + margin);
    EXPECT_GT(r.peak_speed_up, params.z_vel_max_up_m_s - margin);
  }
}

TEST(ControllerYaw, Step90DegObeysTheYawRateLimit) {
  // GIVEN hover at 2 m facing east WHEN the yaw setpoint steps to 90 deg (north)
  const ControllerParams params;
  ClosedLoop loop(hovering_at({0, 0, 2}, 0.0), params);
  const planning::Setpoint target = setpoint_at({0, 0, 2}, 90.0 * kDeg);
  double peak_rate = 0.0, worst_position = 0.0, arrived_s = -1.0;
  loop.run(6.0, target, [&](double t, const Quadrotor& quad, const PositionController&) {
    const QuadrotorState& s = quad.state();
    const double yaw_rate = (s.q_world_body * s.w_body).z();
    peak_rate = std::max(peak_rate, std::abs(yaw_rate));
    worst_position = std::max(worst_position, (s.p_world - target.p_world).norm());
    if (std::abs(yaw_of(s.q_world_body) - target.yaw_rad) > 1.0 * kDeg)
      arrived_s = -1.0;
    else if (arrived_s < 0.0)
      arrived_s = t;
  });
  std::printf(
      "[ measured ] 90 deg yaw step: peak yaw rate %.2f deg/s (limit %.0f), within 1 deg "
      "from %.2f s (slew alone %.2f s), max position error %.3f m\n",
      peak_rate / kDeg, params.yaw_rate_auto_max_rad_s / kDeg, arrived_s,
      90.0 * kDeg / params.yaw_rate_auto_max_rad_s, worst_position);
  // THEN the yaw rate stays at the slew limit (+1 deg/s) and is used; the yaw arrives
  EXPECT_LE(peak_rate, params.yaw_rate_auto_max_rad_s + 1.0 * kDeg);
  EXPECT_GT(peak_rate, 0.9 * params.yaw_rate_auto_max_rad_s);
  EXPECT_GT(arrived_s, 90.0 * kDeg / params.yaw_rate_auto_max_rad_s);
  EXPECT_LT(arrived_s, 4.0);
  EXPECT_NEAR(yaw_of(loop.quad.state().q_world_body), target.yaw_rad, 0.2 * kDeg);
  EXPECT_LT(worst_position, 0.02);
}

TEST(ControllerYaw, YawTakesTheShortWayAcrossPi) {
  // GIVEN facing 170 deg WHEN told to face -170 deg THEN it turns +20 deg, not -340
  ClosedLoop loop(hovering_at({0, 0, 2}, 170.0 * kDeg));
  double min_yaw_abs = 1e9;
  loop.run(3.0, setpoint_at({0, 0, 2}, -170.0 * kDeg),
           [&](double, const Quadrotor& quad, const PositionController&) {
             min_yaw_abs = std::min(min_yaw_abs, std::abs(yaw_of(quad.state().q_world_body)));
           });
  EXPECT_GT(min_yaw_abs, 165.0 * kDeg);  // never swung through 0
  EXPECT_NEAR(yaw_of(loop.quad.state().q_world_body), -170.0 * kDeg, 0.5 * kDeg);
}

TEST(ControllerMixer, ThrustAndTiltComeBeforeYaw) {
  // GIVEN a yaw demand far beyond the rotors' yaw authority (no slew, fast yaw rates)
  ControllerParams params;
  params.yaw_rate_auto_max_rad_s = 2000.0 * kDeg;
  params.yaw_rate_max_rad_s = 400.0 * kDeg;
  params.yaw_p = 6.5;
  ClosedLoop loop(hovering_at({0, 0, 2}, 0.0), params);
  bool yaw_saturated = false, rp_saturated = false;
  double worst_z = 0.0, worst_tilt = 0.0;
  loop.run(4.0, setpoint_at({0, 0, 2}, 150.0 * kDeg),
           [&](double, const Quadrotor& quad, const PositionController& ctl) {
             yaw_saturated |= ctl.last().mixer_yaw_saturated;
             rp_saturated |= ctl.last().mixer_rp_saturated;
             worst_z = std::max(worst_z, std::abs(quad.state().p_world.z() - 2.0));
             worst_tilt = std::max(worst_tilt, tilt_of(quad.state().q_world_body));
           });
  std::printf("[ measured ] saturated yaw: max altitude error %.3f m, max tilt %.2f deg\n", worst_z,
              worst_tilt / kDeg);
  // THEN yaw is what gets cut: altitude and attitude hold while it turns
  EXPECT_TRUE(yaw_saturated);
  EXPECT_FALSE(rp_saturated);
  EXPECT_LT(worst_z, 0.05);
  EXPECT_LT(worst_tilt, 2.0 * kDeg);
  EXPECT_NEAR(yaw_of(loop.quad.state().q_world_body), 150.0 * kDeg, 1.0 * kDeg);
}

TEST(ControllerInput, NonFiniteSetpointIsIgnored) {
  // GIVEN hover at 2 m holding (0, 0, 2)
  ClosedLoop loop(hovering_at({0, 0, 2}));
  loop.run(0.5, setpoint_at({0, 0, 2}), nullptr);
  // WHEN setpoints with NaN/inf arrive for 2 s
  planning::Setpoint bad = setpoint_at({5, 0, 2});
  bad.v_world.y() = std::numeric_limits<double>::quiet_NaN();
  planning::Setpoint bad_yaw = setpoint_at({5, 0, 2}, std::numeric_limits<double>::infinity());
  bool all_ignored = true;
  loop.run(1.0, bad, [&](double, const Quadrotor&, const PositionController& ctl) {
    all_ignored &= ctl.last().setpoint_ignored;
  });
  loop.run(1.0, bad_yaw, [&](double, const Quadrotor&, const PositionController& ctl) {
    all_ignored &= ctl.last().setpoint_ignored;
  });
  // THEN each is flagged and the previous setpoint is kept
  EXPECT_TRUE(all_ignored);
  EXPECT_VEC_NEAR(loop.ctl.setpoint().p_world, Eigen::Vector3d(0, 0, 2), 0.0);
  EXPECT_VEC_NEAR(loop.quad.state().p_world, Eigen::Vector3d(0, 0, 2), 1e-3);
  // AND a finite one is taken again
  loop.run(0.01, setpoint_at({1, 0, 2}), nullptr);
  EXPECT_FALSE(loop.ctl.last().setpoint_ignored);
  EXPECT_VEC_NEAR(loop.ctl.setpoint().p_world, Eigen::Vector3d(1, 0, 2), 0.0);
}

TEST(ControllerInput, BadOdometryOrTimeStepRepeatsTheLastCommand) {
  ClosedLoop loop(hovering_at({0, 0, 2}));
  loop.run(0.2, setpoint_at({1, 0, 2}), nullptr);
  const Eigen::Vector4d last = loop.ctl.last().rotor_speed_command;
  QuadrotorState odometry = loop.quad.state();
  odometry.w_body.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_VEC_NEAR(loop.ctl.update(odometry, setpoint_at({1, 0, 2}), kDt), last, 0.0);
  EXPECT_TRUE(loop.ctl.last().odometry_ignored);
  EXPECT_VEC_NEAR(loop.ctl.update(loop.quad.state(), setpoint_at({1, 0, 2}), 0.0), last, 0.0);
  EXPECT_VEC_NEAR(loop.ctl.update(loop.quad.state(), setpoint_at({1, 0, 2}), -kDt), last, 0.0);
  const Eigen::Vector4d next = loop.ctl.update(loop.quad.state(), setpoint_at({1, 0, 2}), kDt);
  EXPECT_FALSE(loop.ctl.last().odometry_ignored);
  EXPECT_TRUE(next.allFinite());
  // reset() is configuration, not the per-frame path: it throws on a bad state
  EXPECT_THROW(loop.ctl.reset(odometry), Error);
}

TEST(ControllerInput, FeedForwardVelocityIsTracked) {
  // GIVEN a setpoint moving east at 2 m/s, with and without its velocity fed forward
  double lag[2] = {0.0, 0.0};
  double speed[2] = {0.0, 0.0};
  for (const int with_feed_forward : {0, 1}) {
    ClosedLoop loop(hovering_at({0, 0, 2}));
    planning::Setpoint moving = setpoint_at({0, 0, 2});
    if (with_feed_forward) moving.v_world = Eigen::Vector3d(2.0, 0.0, 0.0);
    for (int k = 1; k <= 8000; ++k) {
      moving.p_world.x() = 2.0 * k * kDt;
      loop.run(kDt, moving, nullptr);
    }
    lag[with_feed_forward] = moving.p_world.x() - loop.quad.state().p_world.x();
    speed[with_feed_forward] = loop.quad.state().v_world.x();
  }
  std::printf(
      "[ measured ] 2 m/s moving setpoint after 8 s: lag %.3f m with feed-forward, "
      "%.3f m without\n",
      lag[1], lag[0]);
  // THEN both fly at 2 m/s; without feed-forward the UAV trails by v / MPC_XY_P
  // (2.1 m), with it by a few cm (the drag, which the velocity integrator takes out slowly)
  EXPECT_NEAR(speed[0], 2.0, 0.05);
  EXPECT_NEAR(speed[1], 2.0, 0.05);
  EXPECT_NEAR(lag[0], 2.0 / 0.95, 0.15);
  EXPECT_LT(std::abs(lag[1]), 0.15);
}

ControllerParams with_divider(int divider) {
  ControllerParams params;
  params.outer_loop_divider = divider;
  return params;
}

TEST(ControllerRates, Divider1IsTheSingleRateCascadeUnchanged) {
  // GIVEN the whole cascade on every update (divider 1) and the 3 m step
  ClosedLoop loop(hovering_at({0, 0, 2}), with_divider(1));
  const planning::Setpoint target = setpoint_at({3.0, 0.0, 2.0});
  bool every_update = true;
  const ClosedLoop::Observer all_outer = [&](double, const Quadrotor&,
                                             const PositionController& ctl) {
    every_update &= ctl.last().outer_loop_ran;
  };
  // WHEN it flies 1, 2 and 4 s
  // THEN it matches the single-rate controller as it was before the divider
  // existed (values printed by it, %.17g), to rounding
  loop.run(1.0, target, all_outer);
  EXPECT_NEAR(loop.quad.state().p_world.x(), 1.2015414862664318, 1e-9);
  EXPECT_NEAR(loop.quad.state().p_world.z(), 2.0075819615356876, 1e-9);
  EXPECT_NEAR(loop.ctl.last().rotor_speed_command[0], 804.70698194949432, 1e-6);
  EXPECT_NEAR(loop.ctl.last().rotor_speed_command[1], 808.89101424121986, 1e-6);
  loop.run(1.0, target, all_outer);
  EXPECT_NEAR(loop.quad.state().p_world.x(), 2.8758295918761534, 1e-9);
  EXPECT_NEAR(loop.quad.state().p_world.z(), 1.9937391507480788, 1e-9);
  loop.run(2.0, target, all_outer);
  EXPECT_NEAR(loop.quad.state().p_world.x(), 3.1433635555575932, 1e-9);
  EXPECT_NEAR(loop.quad.state().p_world.z(), 1.9958748307422405, 1e-9);
  EXPECT_TRUE(every_update);
}

TEST(ControllerRates, OuterLoopsRunEveryNthUpdateOnTheirOwnTimeStep) {
  // GIVEN hover facing east with divider 4 WHEN the yaw setpoint steps to 90 deg
  const ControllerParams params = with_divider(4);
  ClosedLoop loop(hovering_at({0, 0, 2}), params);
  const planning::Setpoint target = setpoint_at({0, 0, 2}, 90.0 * kDeg);
  std::vector<bool> ran;
  std::vector<Eigen::Vector3d> w_sp, torque;
  std::vector<double> yaw_sp;
  loop.run(0.2, target, [&](double, const Quadrotor&, const PositionController& ctl) {
    ran.push_back(ctl.last().outer_loop_ran);
    w_sp.push_back(ctl.last().w_sp_body);
    torque.push_back(ctl.last().torque_sp_body);
    yaw_sp.push_back(ctl.last().yaw_sp_rad);
  });
  // THEN the outer loops run on the first update and every 4th after it; the rate
  // setpoint is held in between while the rate loop's torque moves on every update
  int torque_moved = 0;
  for (std::size_t k = 0; k < ran.size(); ++k) {
    EXPECT_EQ(ran[k], k % 4 == 0) << k;
    if (k % 4 != 0) {
      EXPECT_VEC_NEAR(w_sp[k], w_sp[k - 1], 0.0);
      EXPECT_EQ(yaw_sp[k], yaw_sp[k - 1]);
      torque_moved += torque[k] != torque[k - 1];
    }
  }
  EXPECT_EQ(torque_moved, 150);
  // AND the yaw slew uses the outer loop's time step (4 ms, the first 1 ms since
  // reset()): the slewed yaw is the slew rate times the time to the last outer run
  for (const std::size_t k : {std::size_t{0}, std::size_t{100}, std::size_t{102}}) {
    const double t_outer = kDt * static_cast<double>(k - k % 4 + 1);
    EXPECT_NEAR(yaw_sp[k], params.yaw_rate_auto_max_rad_s * t_outer, 1e-12) << k;
  }
  // AND an unusable odometry does not count towards the divider: after an outer
  // run, two good updates, a bad one, and the third good one are rate-loop only
  const planning::Setpoint hold = setpoint_at({0, 0, 2}, 90.0 * kDeg);
  QuadrotorState bad = loop.quad.state();
  bad.v_world.x() = std::numeric_limits<double>::quiet_NaN();
  ASSERT_EQ(ran.size() % 4, 0u);  // the next update is an outer run
  std::vector<bool> after;
  for (int k = 0; k < 6; ++k) {
    loop.ctl.update(k == 3 ? bad : loop.quad.state(), hold, kDt);
    after.push_back(loop.ctl.last().outer_loop_ran);
  }
  EXPECT_EQ(after, (std::vector<bool>{true, false, false, false, false, true}));
}

TEST(ControllerRates, Divider4FliesThe3mStepAsDivider1) {
  // GIVEN the 3 m horizontal step with the outer loops at 1 kHz and at 250 Hz
  const planning::Setpoint target = setpoint_at({3.0, 0.0, 2.0});
  std::vector<Eigen::Vector3d> path[2];
  StepResponse r[2];
  for (const int i : {0, 1}) {
    ClosedLoop loop(hovering_at({0, 0, 2}), with_divider(i == 0 ? 1 : 4));
    // WHEN each flies it for 10 s
    r[i] = fly_step(loop, target, 10.0, 0.05, 0.1,
                    [&](double, const Quadrotor& quad, const PositionController&) {
                      path[i].push_back(quad.state().p_world);
                    });
  }
  double worst = 0.0;
  for (std::size_t k = 0; k < path[0].size(); ++k) {
    worst = std::max(worst, (path[0][k] - path[1][k]).norm());
  }
  std::printf(
      "[ measured ] 3 m step, divider 4 vs 1: max position difference %.4f m; settle %.3f vs "
      "%.3f s, overshoot %.4f vs %.4f m, peak tilt %.2f vs %.2f deg\n",
      worst, r[1].settle_s, r[0].settle_s, r[1].peak_overshoot_m, r[0].peak_overshoot_m,
      r[1].peak_tilt_rad / kDeg, r[0].peak_tilt_rad / kDeg);
  // THEN the two paths stay within 2 cm of each other at every millisecond (the
  // outer loops' 4 ms hold is a ~2 ms delay against the 0.95 1/s position loop)
  EXPECT_LT(worst, 0.02);
  EXPECT_NEAR(r[1].settle_s, r[0].settle_s, 0.1);
  EXPECT_NEAR(r[1].peak_overshoot_m, r[0].peak_overshoot_m, 0.01);
  EXPECT_NEAR(r[1].peak_tilt_rad, r[0].peak_tilt_rad, 0.5 * kDeg);
}

}  // namespace
}  // namespace intercept::sim
