#pragma once
// "hover": holds the setpoint given to reset() whatever it is told. The
// baseline of the sim's episode runner and the planner of the hover tests.

#include "intercept/planning/planner.hpp"

namespace intercept::planning {

class HoverPlanner final : public Planner {
 public:
  Setpoint plan(const PlannerInput& input) override;
  void reset(const Setpoint& hold) override;
  std::string name() const override { return "hover"; }

 private:
  Setpoint hold_;
};

}  // namespace intercept::planning
