#include <sstream>

#include "intercept/planning/cat_mouse_planner.hpp"
#include "intercept/planning/catch_probability_planner.hpp"
#include "intercept/planning/hover_planner.hpp"
#include "intercept/planning/planner.hpp"
#include "intercept/planning/prediction_planner.hpp"
#include "intercept/prediction/error.hpp"

namespace intercept::planning {

std::vector<std::string> planner_names() {
  return {"cat-mouse", "cat-mouse-yaw", "shortest", "fastest", "catch-probability", "hover"};
}

std::unique_ptr<Planner> make_planner(const std::string& name) {
  return make_planner(name, PlannerConfig{});
}

std::unique_ptr<Planner> make_planner(const std::string& name, const PlannerConfig& config) {
  if (name == "cat-mouse") return std::make_unique<CatMousePlanner>(config, false);
  if (name == "cat-mouse-yaw") return std::make_unique<CatMousePlanner>(config, true);
  if (name == "shortest") {
    return std::make_unique<PredictionPlanner>(PredictionPlanner::Mode::kShortest, config);
  }
  if (name == "fastest") {
    return std::make_unique<PredictionPlanner>(PredictionPlanner::Mode::kFastest, config);
  }
  if (name == "catch-probability") return std::make_unique<CatchProbabilityPlanner>(config);
  if (name == "hover") {
    config.validate();
    return std::make_unique<HoverPlanner>();
  }
  std::ostringstream message;
  message << "unknown planner '" << name << "'; known planners:";
  for (const auto& known : planner_names()) message << ' ' << known;
  throw Error(message.str());
}

}  // namespace intercept::planning
