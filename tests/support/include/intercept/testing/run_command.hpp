#pragma once
// Runs a command-line program for CLI contract tests and captures its exit
// code, stdout and stderr (through temporary files; POSIX shell).

#include <string>
#include <vector>

namespace intercept::testing {

struct CommandResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};

/// Runs `program` with `args` (each single-quoted for the shell).
CommandResult run_command(const std::string& program, const std::vector<std::string>& args);

/// Expects `program args` to fail as bad usage: exit 2 and exactly one stderr
/// line, starting "error:" and containing `mentions` (GoogleTest expectations).
void expect_usage_error(const std::string& program, const std::vector<std::string>& args,
                        const std::string& mentions);

/// A fresh empty directory under the system temp dir, for test files.
std::string make_temp_dir(const std::string& prefix);

}  // namespace intercept::testing
