#include "cli_common.hpp"
#include "intercept/prediction/error.hpp"
namespace intercept::cli {
Command add_evaluate_command(CLI::App& root) {
  CLI::App* app = root.add_subcommand("evaluate", "placeholder");
  return {app, []() -> int { throw Error("evaluate: not available"); }};
}
}  // namespace intercept::cli
