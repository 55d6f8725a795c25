// The `intercept` command line as a library call, so that the executable, the
// fuzz targets and the tests run the very same parser and commands.
//
// Exit codes (ARCHITECTURE.md): 0 success, 2 bad usage or bad input (one line
// on stderr starting "error:"), 1 any other failure.

#include <exception>
#include <iostream>

#include "cli_common.hpp"
#include "intercept/prediction/error.hpp"

namespace intercept::cli {

int run(int argc, const char* const* argv) { return run(argc, argv, std::cout, std::cerr); }

int run(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  CLI::App app{
      "intercept: estimate, predict and intercept a thrown ball seen by a UAV depth camera",
      "intercept"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "intercept 0.1.0");
  std::vector<Command> commands = {
      add_list_command(app),     add_predict_command(app), add_fit_command(app),
      add_evaluate_command(app), add_detect_command(app),  add_scenario_command(app),
      add_compare_command(app),  add_merge_command(app),   add_study_command(app),
      add_bag_command(app),
  };
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    out << app.help();
    return 0;
  } catch (const CLI::CallForAllHelp&) {
    out << app.help("", CLI::AppFormatMode::All);
    return 0;
  } catch (const CLI::CallForVersion&) {
    out << "intercept 0.1.0\n";
    return 0;
  } catch (const CLI::ParseError& e) {
    err << "error: " << e.what() << " (see intercept --help)\n";
    return 2;
  }
  try {
    for (const auto& command : commands) {
      if (command.app->parsed()) return command.run(out);
    }
  } catch (const Error& e) {
    err << "error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    err << "error: " << e.what() << "\n";
    return 1;
  }
  return 1;
}

}  // namespace intercept::cli
