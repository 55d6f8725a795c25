// The catch-probability planner: its disc probability, its choice over the predicted tube,
// its hedge, its not-in-flight behaviour (cat-mouse-yaw) and its per-frame contract.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "allocation_counter.hpp"
#include "intercept/planning/cat_mouse_planner.hpp"
#include "intercept/planning/catch_probability_planner.hpp"
#include "intercept/planning/planner.hpp"
#include "intercept/planning/prediction_planner.hpp"
#include "intercept/prediction/error.hpp"
#include "intercept/prediction/predictor.hpp"

namespace intercept::planning {
namespace {

Setpoint hold_at(const Eigen::Vector3d& p) {
  Setpoint hold;
  hold.p_world = p;
  return hold;
}

// A throw like the sim's `throw` scenario: from 6 m ahead towards the UAV at (0, 0, 2).
prediction::BallState thrown_ball(double position_sigma_m, double velocity_sigma_m_s) {
  prediction::BallState ball;
  ball.t_s = 0.0;
  ball.p_world = Eigen::Vector3d(6.0, 0.3, 2.05);
  ball.v_world = Eigen::Vector3d(-11.0, -0.4, 4.5);  // passes x = 0 at 0.8 s, z = 2.0
  Eigen::VectorXd sigma(6);
  sigma << Eigen::Vector3d::Constant(position_sigma_m),
      Eigen::Vector3d::Constant(velocity_sigma_m_s);
  ball.covariance = sigma.array().square().matrix().asDiagonal();
  return ball;
}

prediction::PredictedPath predict(const prediction::BallState& ball) {
  prediction::PredictorOptions options;
  options.integrator = prediction::IntegratorKind::kRk45;
  options.stop = prediction::StopRule::ground(0.0);
  return prediction::Predictor(prediction::FlightModel(), options).predict(ball);
}

// A UAV at `uav_p`, the ball detected at its predicted position now and 0.033 s before.
struct Frame {
  PlannerInput input;
  explicit Frame(double now, const Eigen::Vector3d& uav_p, const prediction::BallState* ball,
                 const prediction::PredictedPath* path) {
    input.t_s = now;
    input.uav.p_world = uav_p;
    input.ball = ball;
    input.path = path;
    if (path != nullptr) {
      input.latest_detection_world = path->at(now).p_world;
      input.latest_detection_t_s = now;
    }
  }
};

// Feeds three frames 0.033 s apart so that the flight test (>= 3 detections) sees the ball move.
Setpoint plan_in_flight(CatchProbabilityPlanner& planner, double now, const Eigen::Vector3d& uav_p,
                        const prediction::BallState& ball, const prediction::PredictedPath& path) {
  planner.plan(Frame(now - 0.066, uav_p, &ball, &path).input);
  planner.plan(Frame(now - 0.033, uav_p, &ball, &path).input);
  return planner.plan(Frame(now, uav_p, &ball, &path).input);
}

TEST(DiscProbability, IsExactForAnIsotropicGaussian) {
  for (const double sigma : {0.01, 0.1, 0.5, 2.0}) {
    for (const double radius : {0.05, 0.2, 1.0}) {
      const double expected = 1.0 - std::exp(-radius * radius / (2.0 * sigma * sigma));
      EXPECT_NEAR(disc_probability(Eigen::Matrix2d::Identity() * sigma * sigma, radius), expected,
                  1e-12)
          << "sigma " << sigma << " radius " << radius;
    }
  }
}

TEST(DiscProbability, MatchesMonteCarloForAnisotropicCorrelatedGaussians) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal;
  for (const auto& [sx, sy, rho] :
       {std::tuple{0.3, 0.05, 0.0}, std::tuple{0.2, 0.1, 0.8}, std::tuple{1.0, 0.02, -0.5}}) {
    Eigen::Matrix2d S;
    S << sx * sx, rho * sx * sy, rho * sx * sy, sy * sy;
    const Eigen::Matrix2d L = S.llt().matrixL();
    const double radius = 0.2;
    constexpr int kSamples = 400000;
    int inside = 0;
    for (int k = 0; k < kSamples; ++k) {
      const Eigen::Vector2d d = L * Eigen::Vector2d(normal(rng), normal(rng));
      inside += d.norm() <= radius ? 1 : 0;
    }
    const double mc = static_cast<double>(inside) / kSamples;
    // 16 angles: spectrally accurate for these aspect ratios; the MC's own sd is <= 8e-4.
    EXPECT_NEAR(disc_probability(S, radius), mc, 4e-3) << sx << " " << sy << " " << rho;
  }
}

TEST(DiscProbability, DegenerateAndBadInputs) {
  EXPECT_NEAR(disc_probability(Eigen::Matrix2d::Zero(), 0.2), 1.0, 1e-12) << "an exact path";
  EXPECT_EQ(disc_probability(Eigen::Matrix2d::Identity(), 0.0), 0.0);
  EXPECT_EQ(disc_probability(Eigen::Matrix2d::Constant(std::nan("")), 0.2), 0.0);
  Eigen::Matrix2d thin = Eigen::Matrix2d::Zero();
  thin(0, 0) = 1.0;  // a line: finite, in [0, 1]
  const double p = disc_probability(thin, 0.2);
  EXPECT_GT(p, 0.0);
  EXPECT_LE(p, 1.0);
}

TEST(CatchProbabilityPlanner, IsRegisteredAndAsksForTheCovariance) {
  const auto planner = make_planner("catch-probability");
  EXPECT_EQ(planner->name(), "catch-probability");
  EXPECT_TRUE(planner->uses_covariance());
  EXPECT_FALSE(make_planner("fastest")->uses_covariance());
  PlannerConfig bad;
  bad.catch_hedge_probability = 1.5;
  EXPECT_THROW(make_planner("catch-probability", bad), Error);
  bad = PlannerConfig{};
  bad.catch_flight_speed_m_s = 0.0;
  EXPECT_THROW(make_planner("catch-probability", bad), Error);
  bad = PlannerConfig{};
  bad.catch_follow_step_m = -1.0;
  EXPECT_THROW(make_planner("catch-probability", bad), Error);
  bad = PlannerConfig{};
  bad.catch_commit_s = -0.1;
  EXPECT_THROW(make_planner("catch-probability", bad), Error);
}

TEST(CatchProbabilityPlanner, AHeldOrCarriedBallIsCatMouseYaw) {
  // The default follows at once; with catch_hold_confirm_s the UAV first stays that long.
  for (const double confirm_s : {PlannerConfig{}.catch_hold_confirm_s, 0.3}) {
    SCOPED_TRACE(confirm_s);
    PlannerConfig config;
    config.catch_hold_confirm_s = confirm_s;
    CatchProbabilityPlanner planner(config);
    CatMousePlanner cat_mouse_yaw(config, true);
    const Setpoint hold = hold_at(Eigen::Vector3d(0, 0, 2));
    planner.reset(hold);
    cat_mouse_yaw.reset(hold);
    // Carried across the view at 1.2 m/s (scenario B/C), with an (irrelevant) estimate.
    const prediction::BallState ball = thrown_ball(0.01, 0.1);
    const prediction::PredictedPath path = predict(ball);
    int followed = 0;
    for (int k = 0; k < 30; ++k) {
      const double now = 0.033 * k;
      PlannerInput input = Frame(now, Eigen::Vector3d(0, 0, 2), &ball, &path).input;
      input.latest_detection_world = Eigen::Vector3d(3.0, -1.5 + 1.2 * now, 1.5);
      input.latest_detection_t_s = now;
      ImageObservation image;
      image.offset_normalized = Eigen::Vector2d(k % 2 == 0 ? 0.8 : 0.1, 0.0);
      input.image = image;
      const Setpoint a = planner.plan(input);
      if (now < confirm_s) {
        // Not yet known to be held: the UAV stays (a throw's hand phase looks the same).
        EXPECT_EQ(planner.last_plan().status, CatchPlanDebug::Status::kConfirming) << k;
        EXPECT_EQ(a.p_world, hold.p_world) << k;
        continue;
      }
      const Setpoint b = cat_mouse_yaw.plan(input);
      EXPECT_EQ(planner.last_plan().status, CatchPlanDebug::Status::kNotInFlight) << k;
      // cat-mouse-yaw's setpoint (the ball, 3.4 m away), at most catch_follow_step_m from the UAV.
      const Eigen::Vector3d step = b.p_world - Eigen::Vector3d(0, 0, 2);
      const double limit = PlannerConfig{}.catch_follow_step_m;
      ASSERT_GT(step.norm(), limit);
      EXPECT_LT((a.p_world - (Eigen::Vector3d(0, 0, 2) + limit * step.normalized())).norm(), 1e-12)
          << k;
      EXPECT_EQ(a.yaw_rad, b.yaw_rad) << k;
      EXPECT_EQ(a.v_world, b.v_world) << k;
      ++followed;
    }
    EXPECT_GE(followed, 20);
    EXPECT_EQ(followed, confirm_s > 0.0 ? 20 : 30);
  }
}

TEST(CatchProbabilityPlanner, DepthNoiseOnAHeldBallStartsNoFlightAndAThrowStartsOneAtOnce) {
  // A ball held 6 m ahead, detected with 9 cm of depth noise per frame (the sim's real-world
  // stereo camera at 5.5-7.5 m): two-point differences read above catch_flight_speed_m_s.
  const prediction::BallState thrown = thrown_ball(0.01, 0.1);
  const prediction::PredictedPath path = predict(thrown);
  CatchProbabilityPlanner planner;
  planner.reset(hold_at(Eigen::Vector3d(0, 0, 2)));
  std::mt19937 rng(7);
  std::normal_distribution<double> depth(0.0, 0.09);
  double largest_two_point = 0.0;
  Eigen::Vector3d previous = Eigen::Vector3d::Constant(std::nan(""));
  for (int k = 0; k < 60; ++k) {
    const double now = -2.0 + 0.033 * k;
    PlannerInput input = Frame(now, Eigen::Vector3d(0, 0, 2), &thrown, &path).input;
    const Eigen::Vector3d seen = Eigen::Vector3d(6.0 + depth(rng), 0.3, 2.05);
    if (previous.allFinite())
      largest_two_point = std::max(largest_two_point, (seen - previous).norm() / 0.033);
    previous = seen;
    input.latest_detection_world = seen;
    input.latest_detection_t_s = now;
    planner.plan(input);
    ASSERT_EQ(planner.last_plan().status, CatchPlanDebug::Status::kNotInFlight)
        << k << ": speed " << planner.last_plan().detected_speed_m_s;
  }
  ASSERT_GT(largest_two_point, PlannerConfig{}.catch_flight_speed_m_s);
  // Released at t = 0 at 12 m/s: in flight by the third frame after the release.
  int frames_to_flight = -1;
  for (int k = 0; k < 6 && frames_to_flight < 0; ++k) {
    const double now = 0.033 * k;
    planner.plan(Frame(now, Eigen::Vector3d(0, 0, 2), &thrown, &path).input);
    if (planner.last_plan().status != CatchPlanDebug::Status::kNotInFlight) frames_to_flight = k;
  }
  EXPECT_GE(frames_to_flight, 0);
  EXPECT_LE(frames_to_flight, 2);
}

TEST(CatchProbabilityPlanner, NothingReachableFliesToTheLeastLatePointOnlyWithBestEffort) {
  // The UAV 6 m to the side of the throw: no candidate is reachable, none has a chance.
  const prediction::BallState ball = thrown_ball(0.01, 0.1);
  const prediction::PredictedPath path = predict(ball);
  const Eigen::Vector3d uav(0.0, 6.0, 2.0);
  PlannerConfig best_effort;
  best_effort.best_effort_when_unreachable = true;
  CatchProbabilityPlanner holding, trying(best_effort);
  PredictionPlanner fastest(PredictionPlanner::Mode::kFastest, best_effort);
  holding.reset(hold_at(uav));
  trying.reset(hold_at(uav));
  fastest.reset(hold_at(uav));
  const Setpoint held = plan_in_flight(holding, 0.2, uav, ball, path);
  const Setpoint tried = plan_in_flight(trying, 0.2, uav, ball, path);
  fastest.plan(Frame(0.2, uav, &ball, &path).input);
  ASSERT_EQ(holding.last_plan().reachable, 0);
  EXPECT_EQ(holding.last_plan().status, CatchPlanDebug::Status::kHold);
  // Holding keeps the last target: cat-mouse-yaw's of the frames before the flight began.
  EXPECT_GT((held.p_world - tried.p_world).norm(), 0.5);
  EXPECT_EQ(trying.last_plan().status, CatchPlanDebug::Status::kBestEffort);
  ASSERT_EQ(fastest.last_plan().status, PlanDebug::Status::kBestEffort);
  // The same least-late point as fastest's, up to the sampling (5 ms of the ball's path).
  EXPECT_NEAR(trying.last_plan().target_t_s, fastest.last_plan().target_t_s, 0.005 + 1e-9);
  EXPECT_LT((tried.p_world - path.at(trying.last_plan().target_t_s).p_world).norm(), 1e-9);
}

TEST(CatchProbabilityPlanner, WithAnExactPathItTakesTheEarliestReachablePointAsFastestDoes) {
  prediction::BallState ball = thrown_ball(0.0, 0.0);
  ball.covariance.setZero();
  const prediction::PredictedPath path = predict(ball);
  const Eigen::Vector3d uav(0.0, 0.0, 2.0);
  CatchProbabilityPlanner planner;
  PredictionPlanner fastest(PredictionPlanner::Mode::kFastest);
  planner.reset(hold_at(uav));
  fastest.reset(hold_at(uav));
  const double now = 0.2;
  const Setpoint a = plan_in_flight(planner, now, uav, ball, path);
  fastest.plan(Frame(now, uav, &ball, &path).input);
  ASSERT_EQ(planner.last_plan().status, CatchPlanDebug::Status::kTarget)
      << planner.last_plan().candidates << " candidates, " << planner.last_plan().reachable
      << " reachable, path of " << path.points.size() << " to " << path.final().t_s << " s";
  ASSERT_EQ(fastest.last_plan().status, PlanDebug::Status::kNewTarget);
  EXPECT_NEAR(planner.last_plan().best_probability, 1.0, 1e-9);
  // Samples every sample_dt_s (5 ms) against fastest's bisection: at most one sample later
  // (among equally probable points the earliest with a reachable mean wins).
  EXPECT_GE(planner.last_plan().target_t_s, fastest.last_plan().target_t_s - 1e-9);
  EXPECT_LE(planner.last_plan().target_t_s, fastest.last_plan().target_t_s + 0.005 + 1e-9);
  EXPECT_LT((a.p_world - path.at(planner.last_plan().target_t_s).p_world).norm(), 1e-9);
  EXPECT_GE(planner.last_plan().reachable, 1);
}

TEST(CatchProbabilityPlanner, AWiderTubeLowersTheBestCatchProbability) {
  const Eigen::Vector3d uav(0.0, 0.0, 2.0);
  double previous = 1.0 + 1e-12;
  for (const double scale : {0.0, 0.5, 1.0, 2.0, 4.0}) {
    const prediction::BallState ball = thrown_ball(0.01 * scale, 0.1 * scale);
    const prediction::PredictedPath path = predict(ball);
    CatchProbabilityPlanner planner;
    planner.reset(hold_at(uav));
    plan_in_flight(planner, 0.2, uav, ball, path);
    const double best = planner.last_plan().best_probability;
    EXPECT_LE(best, previous) << "scale " << scale;
    EXPECT_GT(best, 0.0) << "scale " << scale;
    previous = best;
  }
  EXPECT_LT(previous, 0.9) << "the widest tube leaves doubt";
}

TEST(CatchProbabilityPlanner, AWideEstimateHedgesBetweenItsCandidates) {
  const Eigen::Vector3d uav(0.0, 0.0, 2.0);
  const prediction::BallState ball = thrown_ball(0.2, 1.2);
  const prediction::PredictedPath path = predict(ball);
  ASSERT_EQ(path.covariance.size(), path.points.size());
  CatchProbabilityPlanner planner;
  planner.reset(hold_at(uav));
  const Setpoint s = plan_in_flight(planner, 0.1, uav, ball, path);
  EXPECT_EQ(planner.last_plan().status, CatchPlanDebug::Status::kHedge);
  EXPECT_GT(planner.last_plan().best_probability, 0.0);
  EXPECT_LT(planner.last_plan().best_probability, PlannerConfig{}.catch_hedge_probability);
  ASSERT_TRUE(s.finite());
  // The hedge lies among the candidates: within the span of the path near the UAV.
  double nearest = 1e9;
  for (const auto& point : path.points)
    nearest = std::min(nearest, (point.p_world - s.p_world).norm());
  EXPECT_LT(nearest, 1.0);
}

TEST(CatchProbabilityPlanner, YawsTowardsTheBallAndDropsTheFlightWhenTheBallIsLost) {
  const Eigen::Vector3d uav(0.0, 0.0, 2.0);
  const prediction::BallState ball = thrown_ball(0.005, 0.05);
  const prediction::PredictedPath path = predict(ball);
  CatchProbabilityPlanner planner;
  planner.reset(hold_at(uav));
  const Setpoint s = plan_in_flight(planner, 0.2, uav, ball, path);
  const Eigen::Vector3d ball_now = path.at(0.2).p_world;
  EXPECT_NEAR(s.yaw_rad, std::atan2(ball_now.y() - uav.y(), ball_now.x() - uav.x()), 1e-12);
  // Out of view for longer than catch_flight_lost_s while the path still runs: still in flight.
  const double lost = PlannerConfig{}.catch_flight_lost_s;
  PlannerInput input = Frame(0.2 + lost + 0.05, uav, &ball, &path).input;
  ASSERT_LT(0.2 + lost + 0.05, path.final().t_s);
  input.latest_detection_world = ball_now;
  input.latest_detection_t_s = 0.2;
  planner.plan(input);
  EXPECT_NE(planner.last_plan().status, CatchPlanDebug::Status::kNotInFlight);
  // ... and once the path is over too, the flight is.
  input = Frame(path.final().t_s + 0.05, uav, &ball, &path).input;
  input.latest_detection_world = ball_now;
  input.latest_detection_t_s = 0.2;
  planner.plan(input);
  EXPECT_EQ(planner.last_plan().status, CatchPlanDebug::Status::kNotInFlight);
}

TEST(CatchProbabilityPlanner, PlanDoesNotAllocateInFlight) {
  const Eigen::Vector3d uav(0.0, 0.0, 2.0);
  const prediction::BallState ball = thrown_ball(0.05, 0.5);
  const prediction::PredictedPath path = predict(ball);
  CatchProbabilityPlanner planner;
  planner.reset(hold_at(uav));
  plan_in_flight(planner, 0.05, uav, ball, path);  // warm-up
  const std::size_t before = intercept::testing::allocation_count();
  for (int i = 0; i < 20; ++i) {
    const Setpoint s = planner.plan(Frame(0.05 + 0.033 * i, uav, &ball, &path).input);
    ASSERT_TRUE(s.finite());
  }
  EXPECT_EQ(intercept::testing::allocation_count() - before, 0u);
  EXPECT_NE(planner.last_plan().status, CatchPlanDebug::Status::kNotInFlight);
}

}  // namespace
}  // namespace intercept::planning
