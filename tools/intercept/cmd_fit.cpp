#include "cli_common.hpp"
#include "intercept/prediction/error.hpp"
namespace intercept::cli {
Command add_fit_command(CLI::App& root) {
  CLI::App* app = root.add_subcommand("fit", "placeholder");
  return {app, []() -> int { throw Error("fit: not available"); }};
}
}  // namespace intercept::cli
