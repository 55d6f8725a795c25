#include "intercept/testing/run_command.hpp"

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>

namespace intercept::testing {
namespace {

std::string quote(const std::string& text) {
  std::string quoted = "'";
  for (char c : text) {
    if (c == '\'') {
      quoted += "'\\''";
    } else {
      quoted += c;
    }
  }
  return quoted + "'";
}

std::string slurp(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

}  // namespace

ScopedTempDir::~ScopedTempDir() {
  std::error_code ignored;
  std::filesystem::remove_all(path_, ignored);
}

std::string make_temp_dir(const std::string& prefix) {
  std::random_device device;
  for (int attempt = 0; attempt < 100; ++attempt) {
    const auto path = std::filesystem::temp_directory_path() /
                      (prefix + "-" + std::to_string(device()) + std::to_string(attempt));
    if (std::filesystem::create_directory(path)) return path.string();
  }
  // Never fall back to the temp dir itself: callers remove what they get.
  throw std::runtime_error("make_temp_dir: could not create a directory for " + prefix);
}

CommandResult run_command(const std::string& program, const std::vector<std::string>& args) {
  const std::filesystem::path dir = make_temp_dir("intercept-run");
  std::string command = quote(program);
  for (const auto& arg : args) command.append(" ").append(quote(arg));
  // (append, not operator+: GCC 12 warns falsely on `" >" + std::string`, -Wrestrict)
  command.append(" >").append(quote((dir / "out").string()));
  command.append(" 2>").append(quote((dir / "err").string()));
  const int status = std::system(command.c_str());
  CommandResult result;
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  result.out = slurp(dir / "out");
  result.err = slurp(dir / "err");
  std::filesystem::remove_all(dir);
  return result;
}

void expect_usage_error(const std::string& program, const std::vector<std::string>& args,
                        const std::string& mentions) {
  const CommandResult result = run_command(program, args);
  EXPECT_EQ(result.exit_code, 2) << result.out << result.err;
  EXPECT_EQ(result.err.rfind("error:", 0), 0u) << result.err;
  EXPECT_NE(result.err.find(mentions), std::string::npos) << result.err;
  EXPECT_EQ(std::count(result.err.begin(), result.err.end(), '\n'), 1) << result.err;
}

}  // namespace intercept::testing
