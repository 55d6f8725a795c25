// intercept list [KIND] [--json]: the names the other commands accept.

#include <iostream>

#include "cli_common.hpp"
#include "intercept/planning/planner.hpp"
#include "intercept/prediction/error.hpp"
#include "intercept/sim/oracle_estimator.hpp"
#include "intercept/sim/scenario.hpp"

namespace intercept::cli {
namespace {

struct ListArgs {
  std::string kind;
  bool json = false;
};

std::vector<std::pair<std::string, std::vector<std::string>>> catalogue() {
  return {
      {"estimators", sim::episode_estimator_names()},
      {"planners", planning::planner_names()},
      {"scenarios", sim::scenario_names()},
      {"integrators", {"paper-euler", "rk4", "rk45"}},
      {"drag-models", {"morrison", "cd=V", "k=V"}},
  };
}

}  // namespace

Command add_list_command(CLI::App& root) {
  auto args = std::make_shared<ListArgs>();
  CLI::App* app = root.add_subcommand(
      "list",
      "List the names other commands accept, one per line: without KIND the estimators, "
      "planners and scenarios; KIND = estimators, planners, scenarios, integrators or "
      "drag-models (oracle is an estimator of simulated episodes only)");
  app->add_option("kind", args->kind, "Only this kind, one name per line");
  app->add_flag("--json", args->json, "One JSON document on stdout");
  return {
      app, [args](std::ostream& os) {
        const auto entries = catalogue();
        if (args->json) {
          nlohmann::json out;
          for (const auto& [kind, names] : entries) {
            if (args->kind.empty() || args->kind == kind) out[kind] = names;
          }
          if (out.is_null()) throw Error("list: unknown kind '" + args->kind + "'");
          os << out.dump(2) << "\n";
          return 0;
        }
        // Without a kind: the estimators, planners and scenarios (ARCHITECTURE.md),
        // one name per line; other kinds only when asked for by name.
        bool found = false;
        for (const auto& [kind, names] : entries) {
          const bool listed =
              args->kind.empty() ? kind == "estimators" || kind == "planners" || kind == "scenarios"
                                 : args->kind == kind;
          if (!listed) continue;
          found = true;
          for (const auto& name : names) os << name << "\n";
        }
        if (!found && !args->kind.empty()) {
          throw Error("list: unknown kind '" + args->kind +
                      "' (expected estimators, planners, scenarios, integrators or drag-models)");
        }
        return 0;
      }};
}

}  // namespace intercept::cli
