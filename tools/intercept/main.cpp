// intercept: estimate, predict and intercept a thrown ball.
//
// Exit codes (ARCHITECTURE.md): 0 success, 2 bad usage or bad input (one line
// on stderr starting "error:"), 1 any other failure.

#include <exception>
#include <iostream>

#include "cli_common.hpp"
#include "intercept/prediction/error.hpp"

int main(int argc, char** argv) {
  CLI::App app{
      "intercept: estimate, predict and intercept a thrown ball seen by a UAV depth camera",
      "intercept"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "intercept 0.1.0");
  std::vector<intercept::cli::Command> commands = {
      intercept::cli::add_list_command(app),    intercept::cli::add_predict_command(app),
      intercept::cli::add_fit_command(app),     intercept::cli::add_evaluate_command(app),
      intercept::cli::add_detect_command(app),  intercept::cli::add_scenario_command(app),
      intercept::cli::add_compare_command(app), intercept::cli::add_merge_command(app),
  };
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::cout << app.help();
    return 0;
  } catch (const CLI::CallForAllHelp&) {
    std::cout << app.help("", CLI::AppFormatMode::All);
    return 0;
  } catch (const CLI::CallForVersion&) {
    std::cout << "intercept 0.1.0\n";
    return 0;
  } catch (const CLI::ParseError& e) {
    std::cerr << "error: " << e.what() << " (see intercept --help)\n";
    return 2;
  }
  try {
    for (const auto& command : commands) {
      if (command.app->parsed()) return command.run();
    }
  } catch (const intercept::Error& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  }
  return 1;
}
