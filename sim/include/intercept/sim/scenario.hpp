#pragma once
// The seed paper's scenarios, plus `plane` and `throw`, as episode configurations.
//
//   A      ball held still 3 m ahead, centred in the view; cat-mouse. The UAV's
//          horizontal acceleration is lowered to 2 m/s^2, the paper's own remedy
//          for losing the ball by tilting.
//   B      ball carried across the view (2.5 s at ~1.2 m/s, then put down); cat-mouse (no yaw):
//          the ball leaves the view as the UAV closes in (the paper's failure).
//   C      the same ball; cat-mouse-yaw: the UAV yaws to keep it in view.
//   D      a ball thrown towards the UAV's side; shortest (nearest reachable point).
//   E      a ball thrown across in front of the UAV, so that the earliest
//          reachable point is not the nearest one; fastest.
//   plane  the paper's 2-D test: the UAV is restricted to its own plane x = 0
//          (facing +x), the ball is thrown through it; the predictor stops at
//          that plane, the planner goes to the predicted crossing. fastest.
//   throw  a random interceptable throw per seed (distribution in scenario.cpp's
//          header comment and README); fastest.
// Each seed jitters the scenario's geometry (a few cm to dm) and seeds the
// sensor noise, so 20 seeds are 20 different runs of the same scenario.
// World frame ENU; the UAV starts hovering at (0, 0, 2) facing +x (yaw 0).

#include <cstdint>
#include <string>
#include <vector>

#include "intercept/planning/planner_config.hpp"
#include "intercept/sim/episode.hpp"

namespace intercept::sim {

struct Scenario {
  std::string name;
  std::string description;
  /// What the seed paper reports for it.
  std::string paper_claim;
  EpisodeConfig episode;
  /// The paper's planner for this scenario.
  std::string default_planner;
  planning::PlannerConfig planner;
};

/// A, B, C, D, E, plane, throw.
std::vector<std::string> scenario_names();
/// The project's best estimator in the throw campaign and on the recorded tracks: ekf-drag-magnus.
std::string default_estimator();
/// Throws intercept::Error for an unknown name, listing the known ones.
Scenario make_scenario(const std::string& name, std::uint64_t seed);

}  // namespace intercept::sim
