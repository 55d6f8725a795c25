// The quadrotor rigid body: parameters, rotor wrench, free fall, motor lag,
// Euler's equations (angular momentum and energy conserved in free rotation,
// the analytic precession of an axisymmetric body), drag, ground contact and
// the sub-stepping.

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "intercept/prediction/error.hpp"
#include "intercept/sim/quadrotor.hpp"
#include "intercept/sim/random.hpp"
#include "intercept/testing/matchers.hpp"

namespace intercept::sim {
namespace {

constexpr double kG = 9.81;

QuadrotorParams no_drag() {
  QuadrotorParams params;
  params.linear_drag_n_s_m.setZero();
  return params;
}

QuadrotorState at(const Eigen::Vector3d& p_world, double rotor_speed = 0.0) {
  QuadrotorState state;
  state.p_world = p_world;
  state.rotor_speed.setConstant(rotor_speed);
  return state;
}

// Angular momentum in the world frame, R J w.
Eigen::Vector3d momentum_world(const Quadrotor& quad) {
  const QuadrotorState& s = quad.state();
  return s.q_world_body * quad.params().inertia_kg_m2.cwiseProduct(s.w_body);
}

double rotational_energy(const Quadrotor& quad) {
  const QuadrotorState& s = quad.state();
  return 0.5 * s.w_body.dot(quad.params().inertia_kg_m2.cwiseProduct(s.w_body));
}

TEST(QuadrotorParams, IrisDefaults) {
  const QuadrotorParams iris = QuadrotorParams::iris();
  EXPECT_DOUBLE_EQ(iris.mass_kg, 1.535);
  EXPECT_VEC_NEAR(iris.inertia_kg_m2, Eigen::Vector3d(0.029125, 0.029125, 0.055225), 0.0);
  // NOTES.md: max thrust about 28 N, thrust/weight about 1.9.
  const double max_thrust = 4.0 * iris.max_rotor_thrust_n();
  EXPECT_NEAR(max_thrust, 28.26, 0.01);
  EXPECT_NEAR(max_thrust / (iris.mass_kg * kG), 1.88, 0.01);
  EXPECT_NEAR(iris.hover_rotor_speed(), std::sqrt(1.535 * kG / (4.0 * 5.84e-6)), 1e-9);
  EXPECT_NO_THROW(iris.validate());
}

TEST(QuadrotorParams, ValidateNamesTheBadField) {
  struct Case {
    std::string field;
    std::function<void(QuadrotorParams&)> spoil;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<Case> cases = {
      {"mass_kg", [](QuadrotorParams& p) { p.mass_kg = 0.0; }},
      {"mass_kg", [nan](QuadrotorParams& p) { p.mass_kg = nan; }},
      {"inertia_kg_m2", [](QuadrotorParams& p) { p.inertia_kg_m2.y() = -1.0; }},
      {"inertia_kg_m2", [](QuadrotorParams& p) { p.inertia_kg_m2.z() = 1.0; }},  // unphysical
      {"arm_length_m", [](QuadrotorParams& p) { p.arm_length_m = -0.25; }},
      {"motor_constant", [](QuadrotorParams& p) { p.motor_constant = 0.0; }},
      {"moment_constant_m", [](QuadrotorParams& p) { p.moment_constant_m = -0.06; }},
      {"motor_time_constant_up_s", [](QuadrotorParams& p) { p.motor_time_constant_up_s = 0.0; }},
      {"motor_time_constant_down_s",
       [nan](QuadrotorParams& p) { p.motor_time_constant_down_s = nan; }},
      {"max_rotor_speed_rad_s", [](QuadrotorParams& p) { p.max_rotor_speed_rad_s = -1.0; }},
      {"linear_drag_n_s_m", [](QuadrotorParams& p) { p.linear_drag_n_s_m.x() = -0.1; }},
      {"gravity_m_s2", [](QuadrotorParams& p) { p.gravity_m_s2 = -9.81; }},
      {"max_substep_s", [](QuadrotorParams& p) { p.max_substep_s = 0.0; }},
  };
  for (const Case& c : cases) {
    QuadrotorParams params;
    c.spoil(params);
    try {
      params.validate();
      ADD_FAILURE() << c.field << ": no throw";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(c.field), std::string::npos) << e.what();
    }
    EXPECT_THROW(Quadrotor{params}, Error) << c.field;
  }
}

TEST(QuadrotorPhysics, SetStateRejectsNonFiniteAndNormalises) {
  Quadrotor quad;
  QuadrotorState bad = at({0, 0, 1});
  bad.v_world.x() = std::numeric_limits<double>::infinity();
  EXPECT_THROW(quad.set_state(bad), Error);
  QuadrotorState zero_q = at({0, 0, 1});
  zero_q.q_world_body.coeffs().setZero();
  EXPECT_THROW(quad.set_state(zero_q), Error);

  QuadrotorState scaled = at({0, 0, 1}, 5000.0);
  scaled.q_world_body.coeffs() << 0.0, 0.0, 2.0, 2.0;
  quad.set_state(scaled);
  EXPECT_NEAR(quad.state().q_world_body.norm(), 1.0, 1e-15);
  EXPECT_VEC_NEAR(quad.state().rotor_speed, Eigen::Vector4d::Constant(1100.0), 0.0);
}

TEST(QuadrotorPhysics, HoverRotorSpeedGivesZeroAcceleration) {
  // GIVEN the Iris at 2 m with every rotor at the hover speed
  Quadrotor quad(QuadrotorParams::iris(), at({1, -2, 2}));
  const Eigen::Vector4d hover = Eigen::Vector4d::Constant(quad.hover_rotor_speed());
  QuadrotorState state = quad.state();
  state.rotor_speed = hover;
  quad.set_state(state);
  // THEN the collective thrust carries the weight and nothing accelerates
  EXPECT_NEAR(quad.wrench(hover)[0], 1.535 * kG, 1e-12);
  EXPECT_VEC_NEAR(quad.acceleration_world(), Eigen::Vector3d::Zero(), 1e-12);
  EXPECT_VEC_NEAR(quad.angular_acceleration_body(), Eigen::Vector3d::Zero(), 1e-12);
  EXPECT_VEC_NEAR(quad.specific_force_body(), Eigen::Vector3d(0, 0, kG), 1e-12);
  // WHEN it is held there for 5 s THEN it stays put
  for (int k = 0; k < 5000; ++k) quad.step(hover, 1e-3);
  EXPECT_VEC_NEAR(quad.state().p_world, Eigen::Vector3d(1, -2, 2), 1e-9);
  EXPECT_VEC_NEAR(quad.state().v_world, Eigen::Vector3d::Zero(), 1e-9);
  EXPECT_VEC_NEAR(quad.state().w_body, Eigen::Vector3d::Zero(), 1e-12);
}

TEST(QuadrotorPhysics, ZeroThrustIsFreeFallAtG) {
  // GIVEN a drag-free body at 100 m with its rotors stopped
  Quadrotor quad(no_drag(), at({0, 0, 100}));
  EXPECT_VEC_NEAR(quad.acceleration_world(), Eigen::Vector3d(0, 0, -kG), 1e-12);
  EXPECT_VEC_NEAR(quad.specific_force_body(), Eigen::Vector3d::Zero(), 1e-12);
  // WHEN it falls for 2 s THEN z = z0 - g t^2 / 2 and v = -g t (RK4 is exact here)
  const double e0 = 0.5 * 1.535 * quad.state().v_world.squaredNorm() + 1.535 * kG * 100.0;
  for (int k = 0; k < 2000; ++k) quad.step(Eigen::Vector4d::Zero(), 1e-3);
  EXPECT_NEAR(quad.state().p_world.z(), 100.0 - 0.5 * kG * 4.0, 1e-9);
  EXPECT_NEAR(quad.state().v_world.z(), -kG * 2.0, 1e-9);
  const QuadrotorState& s = quad.state();
  const double e1 = 0.5 * 1.535 * s.v_world.squaredNorm() + 1.535 * kG * s.p_world.z();
  EXPECT_NEAR(e1, e0, 1e-9 * e0);  // mechanical energy conserved without drag

  // AND with the default drag the same fall is slower, approaching v = -m g / d
  Quadrotor draggy(QuadrotorParams::iris(), at({0, 0, 100}));
  for (int k = 0; k < 2000; ++k) draggy.step(Eigen::Vector4d::Zero(), 1e-3);
  const double k_over_m = 0.2 / 1.535;
  const double v_expected = -kG / k_over_m * (1.0 - std::exp(-k_over_m * 2.0));
  EXPECT_NEAR(draggy.state().v_world.z(), v_expected, 1e-9);
}

TEST(QuadrotorPhysics, PureRollPitchAndYawTorques) {
  // Rotor order: 0 front-right, 1 rear-left, 2 front-left, 3 rear-right (PX4 quad-X).
  const QuadrotorParams params = no_drag();
  const double a = params.arm_length_m / std::sqrt(2.0);
  const double kf = params.motor_constant;
  const double base = 700.0;
  const double thrust_base = kf * base * base;
  const auto speeds = [&](double t0, double t1, double t2, double t3) {
    return Eigen::Vector4d(std::sqrt(t0 / kf), std::sqrt(t1 / kf), std::sqrt(t2 / kf),
                           std::sqrt(t3 / kf));
  };
  const double delta = 0.5;  // [N]
  struct Case {
    const char* name;
    Eigen::Vector4d rotor_speed;
    Eigen::Vector3d torque;
  };
  const std::vector<Case> cases = {
      // Left rotors (1, 2) harder: positive roll torque 4 a delta (right side down... y up-left).
      {"roll",
       speeds(thrust_base - delta, thrust_base + delta, thrust_base + delta, thrust_base - delta),
       Eigen::Vector3d(4.0 * a * delta, 0.0, 0.0)},
      // Front rotors (0, 2) harder: nose up, negative pitch torque about +y (left).
      {"pitch",
       speeds(thrust_base + delta, thrust_base - delta, thrust_base + delta, thrust_base - delta),
       Eigen::Vector3d(0.0, -4.0 * a * delta, 0.0)},
      // CW rotors (2, 3) harder: their reaction turns the body CCW, positive yaw.
      {"yaw",
       speeds(thrust_base - delta, thrust_base - delta, thrust_base + delta, thrust_base + delta),
       Eigen::Vector3d(0.0, 0.0, 4.0 * params.moment_constant_m * delta)},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    // GIVEN the body at rest with its rotors already at the differential speeds
    QuadrotorState state = at({0, 0, 10});
    state.rotor_speed = c.rotor_speed;
    Quadrotor quad(params, state);
    const Eigen::Vector4d wrench = quad.wrench(c.rotor_speed);
    EXPECT_NEAR(wrench[0], 4.0 * thrust_base, 1e-9);
    EXPECT_VEC_NEAR(wrench.tail<3>(), c.torque, 1e-12);
    // THEN the angular acceleration is tau / J on that axis only
    const Eigen::Vector3d expected = c.torque.cwiseQuotient(params.inertia_kg_m2);
    EXPECT_VEC_NEAR(quad.angular_acceleration_body(), expected, 1e-12);
    // AND one 1 ms step spins it up by tau / J dt
    quad.step(c.rotor_speed, 1e-3);
    EXPECT_VEC_NEAR(quad.state().w_body, expected * 1e-3, 1e-9 * expected.norm());
  }
}

TEST(QuadrotorPhysics, MotorLagReaches63PercentAtTheTimeConstants) {
  const QuadrotorParams params;
  const double one_minus_e = 1.0 - std::exp(-1.0);  // 0.632
  // GIVEN stopped rotors WHEN commanded to 1000 rad/s for tau_up (one call, five sub-steps)
  Quadrotor quad(params, at({0, 0, 10}));
  quad.step(Eigen::Vector4d::Constant(1000.0), params.motor_time_constant_up_s);
  EXPECT_VEC_NEAR(quad.state().rotor_speed, Eigen::Vector4d::Constant(1000.0 * one_minus_e), 1e-9);
  // AND the same in 25 steps of 0.5 ms (exact discretisation: no dependence on the step)
  Quadrotor stepped(params, at({0, 0, 10}));
  for (int k = 0; k < 25; ++k) stepped.step(Eigen::Vector4d::Constant(1000.0), 0.5e-3);
  EXPECT_VEC_NEAR(stepped.state().rotor_speed, quad.state().rotor_speed, 1e-9);
  // GIVEN 1000 rad/s WHEN commanded to 0 for tau_down THEN 36.8% remains
  Quadrotor spinning(params, at({0, 0, 10}, 1000.0));
  spinning.step(Eigen::Vector4d::Zero(), params.motor_time_constant_down_s);
  EXPECT_VEC_NEAR(spinning.state().rotor_speed,
                  Eigen::Vector4d::Constant(1000.0 - 1000.0 * one_minus_e), 1e-9);
}

TEST(QuadrotorPhysics, CommandsAreClampedToTheRotorRange) {
  Quadrotor quad(QuadrotorParams::iris(), at({0, 0, 1000}, 500.0));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int k = 0; k < 2000; ++k) quad.step(Eigen::Vector4d(5000.0, -300.0, nan, 600.0), 1e-3);
  EXPECT_VEC_NEAR(quad.state().rotor_speed, Eigen::Vector4d(1100.0, 0.0, 0.0, 600.0), 1e-9);
  EXPECT_TRUE(quad.state().p_world.allFinite());
}

TEST(QuadrotorPhysics, BadTimeStepsDoNothing) {
  Quadrotor quad(QuadrotorParams::iris(), at({0, 0, 5}, 300.0));
  const QuadrotorState before = quad.state();
  for (const double dt : {0.0, -1e-3, std::numeric_limits<double>::quiet_NaN(),
                          std::numeric_limits<double>::infinity()}) {
    quad.step(Eigen::Vector4d::Constant(900.0), dt);
  }
  EXPECT_VEC_NEAR(quad.state().p_world, before.p_world, 0.0);
  EXPECT_VEC_NEAR(quad.state().v_world, before.v_world, 0.0);
  EXPECT_VEC_NEAR(quad.state().rotor_speed, before.rotor_speed, 0.0);
}

TEST(QuadrotorPhysics, QuaternionStaysUnitOver1e5TumblingSteps) {
  // GIVEN an asymmetric body tumbling fast under random rotor commands
  QuadrotorParams params = no_drag();
  params.inertia_kg_m2 = Eigen::Vector3d(0.02, 0.03, 0.045);
  QuadrotorState state = at({0, 0, 1e6});
  state.w_body = Eigen::Vector3d(3.0, -2.0, 5.0);
  Quadrotor quad(params, state);
  Rng rng(4);
  Eigen::Vector4d command = Eigen::Vector4d::Zero();
  double worst = 0.0;
  for (int k = 0; k < 100000; ++k) {
    if (k % 50 == 0) {
      for (int i = 0; i < 4; ++i) command[i] = rng.uniform(0.0, 1100.0);
    }
    quad.step(command, 1e-3);
    worst = std::max(worst, std::abs(quad.state().q_world_body.norm() - 1.0));
  }
  // THEN |q| = 1 to rounding after every step
  EXPECT_LT(worst, 1e-14);
  EXPECT_GT(quad.state().w_body.norm(), 1.0);  // it really tumbled
}

TEST(QuadrotorPhysics, FreeRotationConservesAngularMomentumAndEnergy) {
  // GIVEN an asymmetric body spinning near its unstable intermediate axis,
  // no thrust, no drag (the gyroscopic term w x J w does all the work)
  QuadrotorParams params = no_drag();
  params.inertia_kg_m2 = Eigen::Vector3d(0.02, 0.03, 0.045);
  QuadrotorState state = at({0, 0, 1e6});
  state.w_body = Eigen::Vector3d(0.05, 4.0, 0.05);
  Quadrotor quad(params, state);
  const Eigen::Vector3d l0 = momentum_world(quad);
  const double e0 = rotational_energy(quad);
  double worst_l = 0.0, worst_e = 0.0;
  for (int k = 0; k < 10000; ++k) {
    quad.step(Eigen::Vector4d::Zero(), 1e-3);
    worst_l = std::max(worst_l, (momentum_world(quad) - l0).norm() / l0.norm());
    worst_e = std::max(worst_e, std::abs(rotational_energy(quad) - e0) / e0);
  }
  // THEN |L_world| and the energy stay put while w_body flips (Dzhanibekov effect)
  EXPECT_LT(worst_l, 1e-8);
  EXPECT_LT(worst_e, 1e-8);
  EXPECT_GT((quad.state().w_body - state.w_body).norm(), 1.0);
}

TEST(QuadrotorPhysics, AxisymmetricBodyPrecessesAsEulerSays) {
  // The Iris is axisymmetric (Ixx = Iyy): w_z stays, w_xy turns at
  // Omega = (Izz - Ixx) / Ixx * w_z.
  const QuadrotorParams params = no_drag();
  QuadrotorState state = at({0, 0, 1e6});
  const double w0 = 1.5, wz = 6.0;
  state.w_body = Eigen::Vector3d(w0, 0.0, wz);
  Quadrotor quad(params, state);
  const double t = 2.0;
  for (int k = 0; k < 2000; ++k) quad.step(Eigen::Vector4d::Zero(), 1e-3);
  const double omega =
      (params.inertia_kg_m2.z() - params.inertia_kg_m2.x()) / params.inertia_kg_m2.x() * wz;
  const Eigen::Vector3d expected(w0 * std::cos(omega * t), w0 * std::sin(omega * t), wz);
  EXPECT_VEC_NEAR(quad.state().w_body, expected, 1e-9);
}

TEST(QuadrotorPhysics, LinearDragActsInTheBodyFrame) {
  // Both forms of the drag (x = y drag and the general one) against R D R^T v.
  for (const Eigen::Vector3d& drag :
       {Eigen::Vector3d(0.2, 0.2, 0.5), Eigen::Vector3d(0.1, 0.3, 0.5)}) {
    SCOPED_TRACE(drag.transpose());
    QuadrotorParams params;
    params.linear_drag_n_s_m = drag;
    QuadrotorState state = at({0, 0, 10}, 800.0);
    state.q_world_body = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized());
    state.v_world = Eigen::Vector3d(3.0, -1.0, 2.0);
    const Quadrotor quad(params, state);
    const Eigen::Matrix3d r = state.q_world_body.toRotationMatrix();
    const double thrust = 4.0 * params.motor_constant * 800.0 * 800.0;
    const Eigen::Vector3d force =
        r * (Eigen::Vector3d(0, 0, thrust) - drag.cwiseProduct(r.transpose() * state.v_world));
    const Eigen::Vector3d expected = force / params.mass_kg + Eigen::Vector3d(0, 0, -kG);
    EXPECT_VEC_NEAR(quad.acceleration_world(), expected, 1e-12);
  }
}

TEST(QuadrotorPhysics, GroundContactStopsTheFall) {
  // GIVEN the body 0.5 m up with its rotors stopped
  Quadrotor quad(QuadrotorParams::iris(), at({2, 3, 0.5}));
  // WHEN it falls for 1 s (it lands after ~0.32 s)
  for (int k = 0; k < 1000; ++k) quad.step(Eigen::Vector4d::Zero(), 1e-3);
  // THEN it rests on z = 0 without bouncing, the accelerometer reads +g
  EXPECT_EQ(quad.state().p_world.z(), 0.0);
  EXPECT_EQ(quad.state().v_world.z(), 0.0);
  EXPECT_VEC_NEAR(quad.acceleration_world(), Eigen::Vector3d::Zero(), 1e-12);
  EXPECT_VEC_NEAR(quad.specific_force_body(), Eigen::Vector3d(0, 0, kG), 1e-12);
  // AND full throttle lifts it off again
  for (int k = 0; k < 500; ++k) quad.step(Eigen::Vector4d::Constant(1100.0), 1e-3);
  EXPECT_GT(quad.state().p_world.z(), 0.5);
}

TEST(QuadrotorPhysics, LongStepsAreSubSteppedAccurately) {
  // GIVEN the same tumbling, thrusting body twice
  QuadrotorState state = at({0, 0, 100}, 600.0);
  state.w_body = Eigen::Vector3d(4.0, -3.0, 2.0);
  state.v_world = Eigen::Vector3d(1.0, 2.0, 0.0);
  Quadrotor one(QuadrotorParams::iris(), state);
  Quadrotor many(QuadrotorParams::iris(), state);
  const Eigen::Vector4d command(900.0, 300.0, 1000.0, 500.0);
  // WHEN one advances 100 ms in one call (40 sub-steps of 2.5 ms) and the other in 1 ms steps
  one.step(command, 0.1);
  for (int k = 0; k < 100; ++k) many.step(command, 1e-3);
  // THEN they agree to the RK4 error of 2.5 ms sub-steps (a single 100 ms RK4
  // step would be off by centimetres and radians)
  EXPECT_VEC_NEAR(one.state().p_world, many.state().p_world, 1e-6);
  EXPECT_VEC_NEAR(one.state().w_body, many.state().w_body, 1e-5);
  EXPECT_VEC_NEAR(one.state().rotor_speed, many.state().rotor_speed, 1e-9);
  EXPECT_GT((one.state().w_body - state.w_body).norm(), 1.0);
  // AND the same 100 ms as a single RK4 step is visibly worse
  QuadrotorParams coarse_params;
  coarse_params.max_substep_s = 0.1;
  Quadrotor coarse(coarse_params, state);
  coarse.step(command, 0.1);
  EXPECT_GT((coarse.state().w_body - many.state().w_body).norm(), 1e-3);
}

}  // namespace
}  // namespace intercept::sim
