// Predicts where a thrown ball lands through the installed intercept package,
// and builds an estimator by name.
#include <intercept/estimation/estimator_registry.hpp>
#include <intercept/planning/planner.hpp>
#include <intercept/prediction/predictor.hpp>
#include <intercept/sim/scenario.hpp>

#include <cmath>
#include <cstdio>

int main() {
  const intercept::prediction::Predictor predictor;  // paper's ball, Morrison drag, rk4
  intercept::prediction::BallState state;
  state.p_world = Eigen::Vector3d(0.0, 0.0, 2.0);
  state.v_world = Eigen::Vector3d(4.0, 0.0, 3.0);
  const intercept::prediction::PredictedPath path = predictor.predict(state);
  const auto& end = path.final();
  std::printf(
      "landing at t = %.4f s, p = (%.4f, %.4f, %.4f) m; %zu estimators, %zu planners, "
      "%zu scenarios available\n",
      end.t_s, end.p_world.x(), end.p_world.y(), end.p_world.z(),
      intercept::estimation::estimator_names().size(), intercept::planning::planner_names().size(),
      intercept::sim::scenario_names().size());
  // The exit code is the test: a landing between 1 and 5 m downrange, on the ground.
  return end.p_world.x() > 1.0 && end.p_world.x() < 5.0 && std::abs(end.p_world.z()) < 1e-9 ? 0 : 1;
}
