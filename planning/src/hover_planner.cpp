#include "intercept/planning/hover_planner.hpp"

namespace intercept::planning {

Setpoint HoverPlanner::plan(const PlannerInput& /*input*/) { return hold_; }

void HoverPlanner::reset(const Setpoint& hold) {
  if (hold.finite()) hold_ = hold;  // a non-finite hold keeps the previous one
}

}  // namespace intercept::planning
