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

/// make_temp_dir, removed with everything in it when the object goes (also
/// when an assertion returns early).
class ScopedTempDir {
 public:
  explicit ScopedTempDir(const std::string& prefix) : path_(make_temp_dir(prefix)) {}
  ~ScopedTempDir();
  ScopedTempDir(const ScopedTempDir&) = delete;
  ScopedTempDir& operator=(const ScopedTempDir&) = delete;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

}  // namespace intercept::testing
