// The planner interface and registry, and the paper's planners: cat-mouse,
// cat-mouse-yaw (Method 1), shortest (Method 2) and fastest (Method 3).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <string>

#include "allocation_counter.hpp"
#include "intercept/planning/cat_mouse_planner.hpp"
#include "intercept/planning/hover_planner.hpp"
#include "intercept/planning/planner.hpp"
#include "intercept/planning/prediction_planner.hpp"
#include "intercept/planning/reachability.hpp"
#include "intercept/prediction/error.hpp"
#include "intercept/testing/matchers.hpp"

namespace intercept::planning {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
using Mode = PredictionPlanner::Mode;

// A path of exact samples every `step` seconds of p(t) = p0 + v t + a t^2 / 2 (t from t0):
// few, long steps, as the adaptive rk45 predictor gives (the planner must sample with at()).
prediction::PredictedPath make_path(const Eigen::Vector3d& p0, const Eigen::Vector3d& v, double t0,
                                    double t1, double step,
                                    const Eigen::Vector3d& a = Eigen::Vector3d::Zero()) {
  prediction::PredictedPath path;
  for (double t = t0;; t += step) {
    const double s = std::min(t, t1) - t0;
    path.points.push_back({t0 + s, p0 + v * s + 0.5 * a * s * s, v + a * s});
    if (t >= t1) break;
  }
  return path;
}

prediction::BallState ball_at(const prediction::PredictedPath& path) {
  prediction::BallState ball;
  ball.t_s = path.points.front().t_s;
  ball.p_world = path.points.front().p_world;
  ball.v_world = path.points.front().v_world;
  return ball;
}

Setpoint hold_at(const Eigen::Vector3d& p, double yaw = 0.0) {
  Setpoint hold;
  hold.p_world = p;
  hold.yaw_rad = yaw;
  return hold;
}

PlannerInput input_for(double now, const Eigen::Vector3d& uav_p, const prediction::BallState* ball,
                       const prediction::PredictedPath* path) {
  PlannerInput input;
  input.t_s = now;
  input.uav.p_world = uav_p;
  input.ball = ball;
  input.path = path;
  if (ball != nullptr) input.latest_detection_world = ball->p_world;
  return input;
}

// --- registry ---------------------------------------------------------------------------------

TEST(PlannerRegistry, BuildsEveryListedNameAndRejectsOthers) {
  for (const auto& name : planner_names()) {
    const auto planner = make_planner(name);
    ASSERT_NE(planner, nullptr);
    EXPECT_EQ(planner->name(), name);
  }
  try {
    make_planner("no-such-planner");
    FAIL() << "expected intercept::Error";
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("no-such-planner"), std::string::npos) << message;
    EXPECT_NE(message.find("hover"), std::string::npos) << "lists the known planners: " << message;
  }
}

TEST(PlannerRegistry, ListsThePapersPlannersAndValidatesTheConfig) {
  const auto names = planner_names();
  for (const char* expected : {"cat-mouse", "cat-mouse-yaw", "shortest", "fastest", "hover"}) {
    EXPECT_NE(std::find(names.begin(), names.end(), expected), names.end()) << expected;
  }
  PlannerConfig bad;
  bad.margin_s = -1.0;
  for (const auto& name : names) {
    try {
      make_planner(name, bad);
      FAIL() << name << ": expected intercept::Error";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("margin_s"), std::string::npos) << e.what();
    }
  }
  PlannerConfig bad_plane;
  bad_plane.plane = PlaneConstraint{Eigen::Vector3d::Zero(), 1.0};
  EXPECT_THROW(make_planner("fastest", bad_plane), Error);
  PlannerConfig bad_radius;
  bad_radius.catch_radius_m = 0.0;
  try {
    make_planner("fastest", bad_radius);
    FAIL() << "expected intercept::Error for catch_radius_m = 0";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("catch_radius_m"), std::string::npos) << e.what();
  }
  PlannerConfig bad_threshold;
  bad_threshold.yaw_image_threshold = 1.5;
  EXPECT_THROW(make_planner("cat-mouse-yaw", bad_threshold), Error);
  PlannerConfig bad_limits;
  bad_limits.reach.limits.max_speed_up_m_s = 0.0;
  EXPECT_THROW(make_planner("shortest", bad_limits), Error);
}

// --- hover ------------------------------------------------------------------------------------

TEST(HoverPlanner, HoldsItsPointWhateverTheBallDoes) {
  // GIVEN a hover planner reset to a point 2 m up, facing north
  HoverPlanner planner;
  Setpoint hold;
  hold.p_world = Eigen::Vector3d(1.0, -2.0, 2.0);
  hold.yaw_rad = M_PI / 2;
  planner.reset(hold);
  // WHEN the ball is seen and predicted somewhere else
  prediction::BallState ball;
  ball.p_world = Eigen::Vector3d(5.0, 0.0, 1.0);
  PlannerInput input;
  input.ball = &ball;
  input.latest_detection_world = ball.p_world;
  const Setpoint setpoint = planner.plan(input);
  // THEN it keeps the hold point
  EXPECT_VEC_NEAR(setpoint.p_world, hold.p_world, 0.0);
  EXPECT_EQ(setpoint.yaw_rad, hold.yaw_rad);
  EXPECT_TRUE(setpoint.finite());
}

TEST(HoverPlanner, ANonFiniteHoldKeepsThePreviousOne) {
  HoverPlanner planner;
  Setpoint hold;
  hold.p_world = Eigen::Vector3d(0.0, 0.0, 2.0);
  planner.reset(hold);
  Setpoint bad = hold;
  bad.p_world.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(bad.finite());
  planner.reset(bad);
  const Setpoint setpoint = planner.plan(PlannerInput{});
  EXPECT_TRUE(setpoint.finite());
  EXPECT_VEC_NEAR(setpoint.p_world, hold.p_world, 0.0);
}

// --- cat-mouse --------------------------------------------------------------------------------

TEST(CatMouse, FollowsTheLatestDetectionAndKeepsItsYaw) {
  const auto planner = make_planner("cat-mouse");
  planner->reset(hold_at(Eigen::Vector3d(0, 0, 2), 0.3));
  PlannerInput input;
  input.uav.p_world = Eigen::Vector3d(0, 0, 2);
  input.latest_detection_world = Eigen::Vector3d(3.0, 1.0, 1.5);
  ImageObservation image;
  image.offset_normalized = Eigen::Vector2d(0.95, 0.0);  // at the edge: cat-mouse does not care
  input.image = image;
  Setpoint setpoint = planner->plan(input);
  EXPECT_VEC_NEAR(setpoint.p_world, Eigen::Vector3d(3.0, 1.0, 1.5), 0.0);
  EXPECT_EQ(setpoint.yaw_rad, 0.3);
  // The paper's plain position setpoint: no feed-forward by default.
  EXPECT_VEC_NEAR(setpoint.v_world, Eigen::Vector3d::Zero(), 0.0);
  EXPECT_VEC_NEAR(setpoint.a_world, Eigen::Vector3d::Zero(), 0.0);
  // A ball on the floor is followed at the minimum height, not into the ground.
  input.latest_detection_world = Eigen::Vector3d(2.0, -1.0, 0.02);
  setpoint = planner->plan(input);
  EXPECT_VEC_NEAR(setpoint.p_world, Eigen::Vector3d(2.0, -1.0, 0.5), 1e-12);
}

TEST(CatMouse, HoldsWithoutADetection) {
  const auto planner = make_planner("cat-mouse");
  const Eigen::Vector3d hold(1.0, 2.0, 2.0);
  planner->reset(hold_at(hold, -0.5));
  PlannerInput input;
  input.uav.p_world = hold;
  // Never seen: the hold point (not the origin).
  Setpoint setpoint = planner->plan(input);
  EXPECT_VEC_NEAR(setpoint.p_world, hold, 0.0);
  EXPECT_EQ(setpoint.yaw_rad, -0.5);
  // Seen once, then lost: the last position seen.
  input.latest_detection_world = Eigen::Vector3d(4.0, 0.0, 2.5);
  planner->plan(input);
  input.latest_detection_world.reset();
  setpoint = planner->plan(input);
  EXPECT_VEC_NEAR(setpoint.p_world, Eigen::Vector3d(4.0, 0.0, 2.5), 0.0);
  // A non-finite detection changes nothing.
  input.latest_detection_world = Eigen::Vector3d(kNan, 0.0, 2.0);
  setpoint = planner->plan(input);
  EXPECT_TRUE(setpoint.finite());
  EXPECT_VEC_NEAR(setpoint.p_world, Eigen::Vector3d(4.0, 0.0, 2.5), 0.0);
}

TEST(CatMouseYaw, YawsWhenTheBallNearsTheEdgeAndNotBefore) {
  // GIVEN cat-mouse-yaw facing east (+x), the ball at a bearing of 45 degrees
  const auto planner = make_planner("cat-mouse-yaw");
  planner->reset(hold_at(Eigen::Vector3d(0, 0, 2), 0.0));
  PlannerInput input;
  input.uav.p_world = Eigen::Vector3d(0, 0, 2);
  input.latest_detection_world = Eigen::Vector3d(3.0, 3.0, 2.0);
  ImageObservation image;
  // WHEN the ball sits 0.4 of the half width off centre (threshold 0.5)
  image.offset_normalized = Eigen::Vector2d(-0.4, 0.3);
  input.image = image;
  // THEN the yaw is kept
  EXPECT_EQ(planner->plan(input).yaw_rad, 0.0);
  // WHEN it passes the threshold THEN the UAV turns to face it
  input.image->offset_normalized = Eigen::Vector2d(-0.6, 0.0);
  EXPECT_NEAR(planner->plan(input).yaw_rad, std::numbers::pi / 4, 1e-12);
  // WHEN it is back near the centre THEN that yaw is kept (even if the ball moves on)
  input.latest_detection_world = Eigen::Vector3d(3.0, -3.0, 2.0);
  input.image->offset_normalized = Eigen::Vector2d(0.1, 0.0);
  EXPECT_NEAR(planner->plan(input).yaw_rad, std::numbers::pi / 4, 1e-12);
  // WHEN the ball is not in this frame's image THEN no yaw either
  input.image.reset();
  EXPECT_NEAR(planner->plan(input).yaw_rad, std::numbers::pi / 4, 1e-12);
  // The threshold is configurable.
  PlannerConfig config;
  config.yaw_image_threshold = 0.3;
  const auto eager = make_planner("cat-mouse-yaw", config);
  eager->reset(hold_at(Eigen::Vector3d(0, 0, 2), 0.0));
  input.image = image;
  input.image->offset_normalized = Eigen::Vector2d(0.4, 0.0);
  EXPECT_NEAR(eager->plan(input).yaw_rad, -std::numbers::pi / 4, 1e-12);
}

TEST(CatMouse, FeedForwardIsAvailableOnRequest) {
  PlannerConfig config;
  config.feedforward = Feedforward::kTracking;
  const auto planner = make_planner("cat-mouse", config);
  planner->reset(hold_at(Eigen::Vector3d(0, 0, 2)));
  PlannerInput input;
  input.t_s = 1.0;
  input.uav.p_world = Eigen::Vector3d(0, 0, 2);
  input.latest_detection_world = Eigen::Vector3d(3.0, 0.0, 2.0);
  const Setpoint setpoint = planner->plan(input);
  // kTracking cancels the controller's position term: its velocity setpoint
  // K_p (p_sp - p) + v_ff is the reference's, still at rest during its start latency,
  // while the acceleration towards the ball is fed that far ahead.
  const double v_sp = config.controller_xy_p * 3.0 + setpoint.v_world.x();
  ASSERT_GT(config.feedforward_start_latency_s, config.feedforward_lookahead_s);
  EXPECT_NEAR(v_sp, 0.0, 1e-9);
  EXPECT_GT(setpoint.a_world.x(), 1.0);
  EXPECT_NEAR(setpoint.a_world.y(), 0.0, 1e-9);
}

// --- shortest and fastest ---------------------------------------------------------------------

// The earliest t on a fine grid with min_time(uav -> p(t)) <= t - now - margin.
double brute_force_earliest(const prediction::PredictedPath& path, const Eigen::Vector3d& uav,
                            double now, const PlannerConfig& config) {
  const ReachabilityModel model(config.reach);
  for (double t = now; t <= path.final().t_s; t += 1e-5) {
    const Eigen::Vector3d p = path.at(t).p_world;
    if (model.min_time(uav, Eigen::Vector3d::Zero(), p) <= t - now - config.margin_s) return t;
  }
  return kNan;
}

TEST(PredictionPlanners, ShortestAndFastestDifferOnABallPassingBy) {
  // GIVEN a ball flying along x at 2 m/s, 0.3 m beside the UAV at t = 2 s (rk45-like long steps)
  const auto path = make_path(Eigen::Vector3d(-4, 0.3, 2), Eigen::Vector3d(2, 0, 0), 0.0, 4.0, 0.5);
  const auto ball = ball_at(path);
  const Eigen::Vector3d uav(0, 0, 2);
  const PlannerConfig config;
  PredictionPlanner shortest(Mode::kShortest, config), fastest(Mode::kFastest, config);
  shortest.reset(hold_at(uav));
  fastest.reset(hold_at(uav));
  // WHEN both plan at t = 0
  const Setpoint s = shortest.plan(input_for(0.0, uav, &ball, &path));
  const Setpoint f = fastest.plan(input_for(0.0, uav, &ball, &path));
  // THEN shortest takes the point of closest approach, fastest the earliest reachable one
  ASSERT_EQ(shortest.last_plan().status, PlanDebug::Status::kNewTarget);
  ASSERT_EQ(fastest.last_plan().status, PlanDebug::Status::kNewTarget);
  EXPECT_VEC_NEAR(s.p_world, Eigen::Vector3d(0, 0.3, 2), 1e-6);
  EXPECT_NEAR(shortest.last_plan().target_t_s, 2.0, 1e-6);
  const double earliest = brute_force_earliest(path, uav, 0.0, config);
  ASSERT_TRUE(std::isfinite(earliest));
  EXPECT_NEAR(fastest.last_plan().target_t_s, earliest, 1e-4);
  EXPECT_LT(fastest.last_plan().target_t_s, 1.5);
  EXPECT_VEC_NEAR(f.p_world, path.at(fastest.last_plan().target_t_s).p_world, 1e-9);
  EXPECT_GT((s.p_world - f.p_world).norm(), 1.0);
  // The chosen point is reachable in time, by the planner's own model.
  const ReachabilityModel model(config.reach);
  EXPECT_LE(model.min_time(uav, Eigen::Vector3d::Zero(), f.p_world),
            fastest.last_plan().target_t_s - config.margin_s + 1e-6);
  // Both face the ball where it is now (west-north-west, at (-4, 0.3)).
  EXPECT_NEAR(s.yaw_rad, std::atan2(0.3, -4.0), 1e-9);
  EXPECT_NEAR(f.yaw_rad, std::atan2(0.3, -4.0), 1e-9);
}

TEST(PredictionPlanners, ShortestAndFastestAgreeWhenTheEarliestPointIsAlsoTheNearest) {
  // GIVEN a ball flying away from the UAV: every later point is farther
  const auto path =
      make_path(Eigen::Vector3d(0.5, 0.2, 2.2), Eigen::Vector3d(1, 0, 0), 0.0, 4.0, 0.25);
  const auto ball = ball_at(path);
  const Eigen::Vector3d uav(0, 0, 2);
  PredictionPlanner shortest(Mode::kShortest), fastest(Mode::kFastest);
  shortest.reset(hold_at(uav));
  fastest.reset(hold_at(uav));
  const Setpoint s = shortest.plan(input_for(0.0, uav, &ball, &path));
  const Setpoint f = fastest.plan(input_for(0.0, uav, &ball, &path));
  ASSERT_EQ(shortest.last_plan().status, PlanDebug::Status::kNewTarget);
  ASSERT_EQ(fastest.last_plan().status, PlanDebug::Status::kNewTarget);
  // THEN they pick the same point (up to one 5 ms sample at 1 m/s)
  EXPECT_VEC_NEAR(s.p_world, f.p_world, 0.0051);
  EXPECT_NEAR(shortest.last_plan().target_t_s, fastest.last_plan().target_t_s, 0.0051);
}

TEST(PredictionPlanners, ThePapersReachModelIsAnOption) {
  // The same passing ball: at a constant 5 m/s with no latency, fastest commits earlier.
  const auto path = make_path(Eigen::Vector3d(-4, 0.3, 2), Eigen::Vector3d(2, 0, 0), 0.0, 4.0, 0.5);
  const auto ball = ball_at(path);
  const Eigen::Vector3d uav(0, 0, 2);
  PlannerConfig paper;
  paper.reach.kind = ReachModelKind::kPaperConstantSpeed;
  PredictionPlanner fastest_paper(Mode::kFastest, paper), fastest(Mode::kFastest);
  fastest_paper.reset(hold_at(uav));
  fastest.reset(hold_at(uav));
  fastest_paper.plan(input_for(0.0, uav, &ball, &path));
  fastest.plan(input_for(0.0, uav, &ball, &path));
  const double t = fastest_paper.last_plan().target_t_s;
  // |p(t)| / 5 = t - margin: (4 - 2t)^2 + 0.09 = 25 (t - 0.1)^2.
  EXPECT_NEAR(std::hypot(-4 + 2 * t, 0.3) / 5.0, t - paper.margin_s, 1e-6);
  EXPECT_LT(t, fastest.last_plan().target_t_s - 0.1);
}

TEST(PredictionPlanners, HoldWhenNothingIsReachable) {
  const Eigen::Vector3d uav(1, -1, 2);
  for (const Mode mode : {Mode::kShortest, Mode::kFastest}) {
    PredictionPlanner planner(mode);
    planner.reset(hold_at(uav, 0.7));
    // GIVEN no estimate at all THEN the hold point
    Setpoint setpoint = planner.plan(input_for(0.0, uav, nullptr, nullptr));
    EXPECT_EQ(planner.last_plan().status, PlanDebug::Status::kHoldPoint);
    EXPECT_VEC_NEAR(setpoint.p_world, uav, 0.0);
    EXPECT_EQ(setpoint.yaw_rad, 0.7);
    // GIVEN a ball 100 m away THEN still the hold point (finite, not the origin)
    const auto far =
        make_path(Eigen::Vector3d(100, 0, 3), Eigen::Vector3d(-3, 0, 0), 0.0, 1.5, 0.1);
    const auto far_ball = ball_at(far);
    setpoint = planner.plan(input_for(0.0, uav, &far_ball, &far));
    EXPECT_EQ(planner.last_plan().status, PlanDebug::Status::kHoldPoint);
    EXPECT_GT(planner.last_plan().samples, 100);
    EXPECT_EQ(planner.last_plan().reachable, 0);
    EXPECT_TRUE(setpoint.finite());
    EXPECT_VEC_NEAR(setpoint.p_world, uav, 0.0);
    // GIVEN a reachable ball, then one that is not THEN the last target is kept
    const auto near =
        make_path(Eigen::Vector3d(-3, 0, 2), Eigen::Vector3d(3, -1, 0), 0.0, 2.0, 0.2);
    const auto near_ball = ball_at(near);
    const Setpoint chosen = planner.plan(input_for(0.0, uav, &near_ball, &near));
    ASSERT_EQ(planner.last_plan().status, PlanDebug::Status::kNewTarget);
    setpoint = planner.plan(input_for(0.1, uav, &far_ball, &far));
    EXPECT_EQ(planner.last_plan().status, PlanDebug::Status::kHoldLastTarget);
    EXPECT_VEC_NEAR(setpoint.p_world, chosen.p_world, 0.0);
    // reset() forgets it.
    planner.reset(hold_at(uav, 0.7));
    setpoint = planner.plan(input_for(0.2, uav, nullptr, nullptr));
    EXPECT_VEC_NEAR(setpoint.p_world, uav, 0.0);
  }
}

TEST(PredictionPlanners, NotFiniteInputGivesAFiniteHold) {
  const Eigen::Vector3d uav(0, 0, 2);
  auto path = make_path(Eigen::Vector3d(-3, 0.2, 2), Eigen::Vector3d(2, 0, 0), 0.0, 3.0, 0.25);
  for (const Mode mode : {Mode::kShortest, Mode::kFastest}) {
    PredictionPlanner planner(mode);
    planner.reset(hold_at(uav));
    // NaN in the whole path and in the estimate: the hold point.
    prediction::PredictedPath all_nan = path;
    for (auto& point : all_nan.points) point.p_world.setConstant(kNan);
    prediction::BallState nan_ball;
    nan_ball.p_world.setConstant(kNan);
    nan_ball.v_world.setConstant(kNan);
    Setpoint setpoint = planner.plan(input_for(0.0, uav, &nan_ball, &all_nan));
    EXPECT_TRUE(setpoint.finite());
    EXPECT_VEC_NEAR(setpoint.p_world, uav, 0.0);
    // NaN times.
    prediction::PredictedPath nan_times = path;
    nan_times.points.back().t_s = kNan;
    setpoint = planner.plan(input_for(0.0, uav, &nan_ball, &nan_times));
    EXPECT_TRUE(setpoint.finite());
    EXPECT_VEC_NEAR(setpoint.p_world, uav, 0.0);
    // One NaN point in the middle: the rest of the path is still used, the target is finite.
    prediction::PredictedPath one_nan = path;
    one_nan.points[5].p_world.x() = kNan;
    const auto ball = ball_at(path);
    setpoint = planner.plan(input_for(0.0, uav, &ball, &one_nan));
    EXPECT_TRUE(setpoint.finite());
    EXPECT_EQ(planner.last_plan().status, PlanDebug::Status::kNewTarget);
    // A NaN UAV state: the last setpoint again.
    PlannerInput bad = input_for(0.1, uav, &ball, &path);
    bad.uav.v_world.y() = kNan;
    const Setpoint again = planner.plan(bad);
    EXPECT_EQ(planner.last_plan().status, PlanDebug::Status::kBadUavState);
    EXPECT_VEC_NEAR(again.p_world, setpoint.p_world, 0.0);
    EXPECT_TRUE(again.finite());
    // An empty path with an estimate: hold the last target.
    prediction::PredictedPath empty;
    setpoint = planner.plan(input_for(0.2, uav, &ball, &empty));
    EXPECT_TRUE(setpoint.finite());
    EXPECT_EQ(planner.last_plan().status, PlanDebug::Status::kHoldLastTarget);
  }
}

TEST(PredictionPlanners, CandidatesStayAboveTheMinimumHeight) {
  // A ball rolling past at 0.3 m height: nothing to intercept above 0.5 m.
  const Eigen::Vector3d uav(0, 0, 2);
  const auto low =
      make_path(Eigen::Vector3d(-2, 0.1, 0.3), Eigen::Vector3d(1, 0, 0), 0.0, 4.0, 0.5);
  const auto ball = ball_at(low);
  PredictionPlanner planner(Mode::kShortest);
  planner.reset(hold_at(uav));
  Setpoint setpoint = planner.plan(input_for(0.0, uav, &ball, &low));
  EXPECT_EQ(planner.last_plan().samples, 0);
  EXPECT_VEC_NEAR(setpoint.p_world, uav, 0.0);
  // With the band lowered to 0.2 m it is a target.
  PlannerConfig config;
  config.min_height_m = 0.2;
  PredictionPlanner low_planner(Mode::kShortest, config);
  low_planner.reset(hold_at(uav));
  setpoint = low_planner.plan(input_for(0.0, uav, &ball, &low));
  EXPECT_EQ(low_planner.last_plan().status, PlanDebug::Status::kNewTarget);
  EXPECT_NEAR(setpoint.p_world.z(), 0.3, 1e-9);
}

TEST(PredictionPlanners, PlaneRestrictionKeepsTheUavInThePlane) {
  // GIVEN the plane x = 1 (n = (2, 0, 0), d = 2, normalised by the planner) and a ball
  // crossing it at t = 1.5 s at (1, 0.5, 2.3)
  PlannerConfig config;
  config.plane = PlaneConstraint{Eigen::Vector3d(2, 0, 0), 2.0};
  const auto path =
      make_path(Eigen::Vector3d(4, 0.5, 2.0), Eigen::Vector3d(-2, 0, 0.2), 0.0, 3.0, 0.4);
  const auto ball = ball_at(path);
  const Eigen::Vector3d uav(1, 0, 2);
  for (const Mode mode : {Mode::kShortest, Mode::kFastest}) {
    PredictionPlanner planner(mode, config);
    // A hold point off the plane is projected onto it.
    planner.reset(hold_at(Eigen::Vector3d(3, 0, 2)));
    Setpoint setpoint = planner.plan(input_for(0.0, uav, nullptr, nullptr));
    EXPECT_VEC_NEAR(setpoint.p_world, Eigen::Vector3d(1, 0, 2), 1e-12);
    // WHEN it plans THEN the only candidate is the crossing
    setpoint = planner.plan(input_for(0.0, uav, &ball, &path));
    ASSERT_EQ(planner.last_plan().status, PlanDebug::Status::kNewTarget);
    EXPECT_EQ(planner.last_plan().samples, 1);
    EXPECT_VEC_NEAR(setpoint.p_world, Eigen::Vector3d(1, 0.5, 2.3), 1e-7);
    EXPECT_NEAR(planner.last_plan().target_t_s, 1.5, 1e-7);
    // AND the feed-forward has no component out of the plane
    EXPECT_NEAR(setpoint.v_world.x(), 0.0, 1e-12);
    EXPECT_NEAR(setpoint.a_world.x(), 0.0, 1e-12);
    EXPECT_GT(setpoint.v_world.norm() + setpoint.a_world.norm(), 0.1);
  }
}

TEST(PredictionPlanners, APathThatStopsAtThePlaneEndsOnACandidate) {
  // The episode's predictor stops at the plane: the last point is the crossing,
  // up to rounding on either side.
  PlannerConfig config;
  config.plane = PlaneConstraint{Eigen::Vector3d::UnitX(), 0.0};
  const Eigen::Vector3d uav(0, 0, 2);
  for (const double rounding : {1e-12, 0.0, -1e-12}) {
    auto path = make_path(Eigen::Vector3d(3, 0.4, 2.2), Eigen::Vector3d(-3, 0, 0), 0.0, 1.0, 0.3);
    path.points.back().p_world.x() = rounding;
    const auto ball = ball_at(path);
    PredictionPlanner planner(Mode::kFastest, config);
    planner.reset(hold_at(uav));
    const Setpoint setpoint = planner.plan(input_for(0.0, uav, &ball, &path));
    ASSERT_EQ(planner.last_plan().status, PlanDebug::Status::kNewTarget) << rounding;
    EXPECT_EQ(planner.last_plan().samples, 1) << rounding;
    EXPECT_VEC_NEAR(setpoint.p_world, Eigen::Vector3d(0, 0.4, 2.2), 1e-9);
  }
}

TEST(PredictionPlanners, FeedForwardAcceleratesTowardsTheTarget) {
  const auto path = make_path(Eigen::Vector3d(-4, 0.3, 2), Eigen::Vector3d(2, 0, 0), 0.0, 4.0, 0.5);
  const auto ball = ball_at(path);
  const Eigen::Vector3d uav(0, 0, 2);
  PredictionPlanner planner(Mode::kFastest);
  planner.reset(hold_at(uav));
  const Setpoint setpoint = planner.plan(input_for(0.0, uav, &ball, &path));
  const Eigen::Vector3d towards = (setpoint.p_world - uav).normalized();
  EXPECT_GT(setpoint.a_world.dot(towards), 2.0);
  EXPECT_LE(setpoint.a_world.head<2>().norm(), 5.0 + 1e-9);
  // And none when asked for none.
  PlannerConfig plain;
  plain.feedforward = Feedforward::kNone;
  PredictionPlanner none(Mode::kFastest, plain);
  none.reset(hold_at(uav));
  const Setpoint bare = none.plan(input_for(0.0, uav, &ball, &path));
  EXPECT_VEC_NEAR(bare.p_world, setpoint.p_world, 1e-12);
  EXPECT_VEC_NEAR(bare.v_world, Eigen::Vector3d::Zero(), 0.0);
  EXPECT_VEC_NEAR(bare.a_world, Eigen::Vector3d::Zero(), 0.0);
}

TEST(PredictionPlanners, BestEffortFliesToTheLeastLatePoint) {
  // A ball 3 m to the side for 1 s: out of reach, but best effort tries.
  const auto path = make_path(Eigen::Vector3d(-2, 3, 2), Eigen::Vector3d(4, 0, 0), 0.0, 1.0, 0.25);
  const auto ball = ball_at(path);
  const Eigen::Vector3d uav(0, 0, 2);
  PlannerConfig config;
  config.best_effort_when_unreachable = true;
  PredictionPlanner hold(Mode::kShortest), best(Mode::kShortest, config);
  hold.reset(hold_at(uav));
  best.reset(hold_at(uav));
  hold.plan(input_for(0.0, uav, &ball, &path));
  EXPECT_EQ(hold.last_plan().status, PlanDebug::Status::kHoldPoint);
  const Setpoint setpoint = best.plan(input_for(0.0, uav, &ball, &path));
  ASSERT_EQ(best.last_plan().status, PlanDebug::Status::kBestEffort);
  EXPECT_NEAR(setpoint.p_world.y(), 3.0, 1e-9);
  // The least late point: no other sample is less late.
  const ReachabilityModel model;
  const double t_best = best.last_plan().target_t_s;
  const double late_best =
      model.min_time(uav, Eigen::Vector3d::Zero(), setpoint.p_world) - (t_best - 0.1);
  for (double t = 0.0; t <= 1.0; t += 0.01) {
    const double late =
        model.min_time(uav, Eigen::Vector3d::Zero(), path.at(t).p_world) - (t - 0.1);
    EXPECT_GE(late, late_best - 1e-9) << t;
  }
}

TEST(PredictionPlanners, ACommittedTargetOnlyFollowsThePath) {
  // GIVEN shortest chose the closest approach (0, 0.3, 2) at t = 2 s
  const auto first =
      make_path(Eigen::Vector3d(-4, 0.3, 2), Eigen::Vector3d(2, 0, 0), 0.0, 4.0, 0.5);
  const auto ball1 = ball_at(first);
  PredictionPlanner committed(Mode::kShortest), free_planner(Mode::kShortest, [] {
    PlannerConfig config;
    config.commit_s = 0.0;
    return config;
  }());
  for (PredictionPlanner* planner : {&committed, &free_planner}) {
    planner->reset(hold_at(Eigen::Vector3d(0, 0, 2)));
    planner->plan(input_for(0.0, Eigen::Vector3d(0, 0, 2), &ball1, &first));
    ASSERT_NEAR(planner->last_plan().target_t_s, 2.0, 1e-9);
  }
  // WHEN 0.4 s before the ball gets there the path moves 0.1 m and the UAV sits at
  // (0.2, 0.38), 0.02 m from the new path (reachable in 0.28 s: 0.12 s latency, 3.25 m/s^2)
  const auto second =
      make_path(Eigen::Vector3d(-4, 0.4, 2), Eigen::Vector3d(2, 0, 0), 0.0, 4.0, 0.5);
  const auto ball2 = ball_at(second);
  const Eigen::Vector3d uav(0.2, 0.38, 2);
  const Setpoint kept = committed.plan(input_for(1.6, uav, &ball2, &second));
  const Setpoint moved = free_planner.plan(input_for(1.6, uav, &ball2, &second));
  // THEN the committed planner takes the new path's point nearest its target
  EXPECT_EQ(committed.last_plan().status, PlanDebug::Status::kCommitted);
  EXPECT_VEC_NEAR(kept.p_world, Eigen::Vector3d(0, 0.4, 2), 1e-6);
  // AND without commitment shortest re-chooses the point nearest the UAV
  EXPECT_EQ(free_planner.last_plan().status, PlanDebug::Status::kNewTarget);
  EXPECT_VEC_NEAR(moved.p_world, Eigen::Vector3d(0.2, 0.4, 2), 1e-6);
}

// --- every planner ----------------------------------------------------------------------------

TEST(AllPlanners, SetpointsAreFiniteOverRandomStates) {
  std::mt19937 rng(424242);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> kind(0, 9);
  const auto random_vector = [&](double scale) {
    return Eigen::Vector3d(scale * u(rng), scale * u(rng), scale * u(rng));
  };
  PlannerConfig plane_config;
  plane_config.plane = PlaneConstraint{Eigen::Vector3d(1, 1, 0), 0.5};
  PlannerConfig best_config;
  best_config.best_effort_when_unreachable = true;
  best_config.feedforward = Feedforward::kProfile;
  std::vector<std::unique_ptr<Planner>> planners;
  for (const auto& name : planner_names()) planners.push_back(make_planner(name));
  planners.push_back(make_planner("fastest", plane_config));
  planners.push_back(make_planner("shortest", plane_config));
  planners.push_back(make_planner("shortest", best_config));
  planners.push_back(make_planner("cat-mouse-yaw", best_config));
  const Eigen::Vector3d hold(0.5, -0.5, 2.0);
  for (auto& planner : planners) planner->reset(hold_at(hold));
  int finite = 0, total = 0;
  for (int i = 0; i < 400; ++i) {
    const double now = 0.05 * i;
    PlannerInput input;
    input.t_s = now;
    input.uav.p_world = hold + random_vector(5.0);
    input.uav.v_world = random_vector(8.0);
    input.uav.yaw_rad = 3.0 * u(rng);
    prediction::BallState ball;
    ball.t_s = now - 0.03;
    ball.p_world = Eigen::Vector3d(4.0, 0.0, 2.0) + random_vector(4.0);
    ball.v_world = random_vector(10.0);
    prediction::PredictedPath path =
        make_path(ball.p_world, ball.v_world, ball.t_s, ball.t_s + 0.5 + 2.0 * (1.0 + u(rng)), 0.05,
                  Eigen::Vector3d(0, 0, -9.81));
    const int k = kind(rng);
    if (k == 0) path.points[path.points.size() / 2].p_world.z() = kNan;
    if (k == 1) path.points.back().v_world.x() = std::numeric_limits<double>::infinity();
    if (k == 2) ball.p_world.x() = kNan;
    if (k == 3) input.uav.v_world.z() = kNan;
    if (k == 4) path.points.clear();
    input.ball = k == 5 ? nullptr : &ball;
    input.path = k == 6 ? nullptr : &path;
    input.latest_detection_world = ball.p_world;
    if (k == 7) input.latest_detection_world = Eigen::Vector3d(kNan, kNan, kNan);
    ImageObservation image;
    image.offset_normalized = Eigen::Vector2d(u(rng), u(rng));
    if (k == 8) image.offset_normalized.x() = kNan;
    input.image = image;
    for (auto& planner : planners) {
      const Setpoint setpoint = planner->plan(input);
      ++total;
      finite += setpoint.finite() ? 1 : 0;
      EXPECT_TRUE(setpoint.finite()) << planner->name() << " at i = " << i << " kind " << k;
      EXPECT_GT(setpoint.p_world.norm(), 0.1) << planner->name() << ": never the origin";
    }
  }
  EXPECT_EQ(finite, total);
}

TEST(AllPlanners, PlanDoesNotAllocateInSteadyState) {
  const auto path =
      make_path(Eigen::Vector3d(-4, 0.3, 2), Eigen::Vector3d(2, 0, 0), 0.0, 4.0, 0.004);
  ASSERT_GT(path.points.size(), 999u);
  const auto ball = ball_at(path);
  // The counter does count (a growing static vector must allocate).
  static std::vector<int> sink;
  const std::size_t probe = intercept::testing::allocation_count();
  sink.resize(sink.size() + 1000);
  ASSERT_GT(intercept::testing::allocation_count(), probe);
  PlannerConfig plane_config;
  plane_config.plane = PlaneConstraint{Eigen::Vector3d::UnitX(), -1.0};
  std::vector<std::unique_ptr<Planner>> planners;
  for (const auto& name : planner_names()) planners.push_back(make_planner(name));
  planners.push_back(make_planner("fastest", plane_config));
  for (auto& planner : planners) {
    planner->reset(hold_at(Eigen::Vector3d(0, 0, 2)));
    PlannerInput input = input_for(0.0, Eigen::Vector3d(0, 0, 2), &ball, &path);
    ImageObservation image;
    image.offset_normalized = Eigen::Vector2d(0.8, 0.0);
    input.image = image;
    planner->plan(input);  // warm-up
    const std::size_t before = intercept::testing::allocation_count();
    for (int i = 0; i < 50; ++i) {
      input.t_s = 0.033 * i;
      input.uav.p_world.x() = 0.01 * i;
      const Setpoint setpoint = planner->plan(input);
      ASSERT_TRUE(setpoint.finite());
    }
    EXPECT_EQ(intercept::testing::allocation_count() - before, 0u) << planner->name();
  }
}

}  // namespace
}  // namespace intercept::planning
