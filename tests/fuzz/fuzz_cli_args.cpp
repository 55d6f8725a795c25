// libFuzzer target: the command line (intercept::cli::run) on arbitrary
// argument vectors, in process.
//
// Input: the arguments, one per line (at most 24, each at most 200 bytes).
// Placeholders name small files written once at start-up: @track (z-up track
// with sigmas), @ytrack (y-up, semicolons), @badtrack (a bad row), @pcd (a
// ball cloud), @config (a detector config), @dir (an empty directory).
//
// Work is kept bounded (the target checks parsing and the cheap commands, not
// campaigns): inputs are refused (return -1, not kept in the corpus) when
//   - an argument other than a placeholder contains '/' or names an existing
//     file or directory (no reading of arbitrary files, no stdin);
//   - an argument names a command other than list, predict, fit, evaluate,
//     detect and merge (scenario, compare, study, ... run simulations) and no
//     help flag comes before any "--";
//   - --dt is below 1 ms or --tolerance below 1e-10 (positive), or
//     --max-horizon, --observe, --horizon or --until horizon:S exceed 30 s, or
//     such a value has digits strtod does not read in full.
// Invariants (ARCHITECTURE.md, the command-line contract):
//   - run() never throws or crashes; the exit code is 0, 1 or 2;
//   - on 1 and 2 stderr holds exactly one line starting "error:", the last
//     (earlier lines may only be "note:" lines); on 0 no "error:" line;
//   - exit 0 with --json (and no help or version flag) prints one valid JSON document.
//     A help or version flag counts after "--" too: CLI11 2.1 hands a subcommand
//     without positionals what follows "--", and the parent's -h, --help and
//     --version act on it (`intercept predict --json -- -h` prints help).

#include <sys/stat.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "cli_common.hpp"
#include "fuzz_detection_support.hpp"
#include "intercept/detection/detection_config.hpp"
#include "intercept/detection/pcd_io.hpp"

namespace {

using intercept::fuzz::check;
namespace fs = std::filesystem;

constexpr std::size_t kMaxArgs = 24;
constexpr std::size_t kMaxArgLength = 200;

const std::set<std::string> kCheapCommands = {"list",     "predict", "fit",
                                              "evaluate", "detect",  "merge"};

struct Fixture {
  fs::path dir;
  std::map<std::string, std::string> placeholders;
  std::set<std::string> expensive_commands;  // every other subcommand of `intercept --help`

  ~Fixture() {
    std::error_code ignored;
    fs::remove_all(dir, ignored);
  }
};

void write_text(const fs::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  check(static_cast<bool>(out), "cannot write a fixture file", path.string());
}

// 40 samples at 100 Hz of a throw, with a bend so fit and evaluate find a segment.
std::string track_text(char delimiter, bool y_up, bool bad_row) {
  std::ostringstream out;
  out.precision(9);
  const char d = delimiter;
  out << "t" << d << "x" << d << "y" << d << "z" << (y_up ? "" : ",sx,sy,sz") << "\n";
  for (int i = 0; i < 40; ++i) {
    const double t = 0.01 * i;
    const double x = 4.0 * t;
    const double y = 0.5 * t;
    const double z = 1.0 + 3.0 * t - 0.5 * 9.81 * t * t + 1e-4 * ((i * 7) % 5 - 2);
    if (y_up) {
      out << t << d << x << d << z << d << -y << "\n";  // (x, y, z)_yup = (x, z, -y)_enu
    } else {
      out << t << d << x << d << y << d << z << ",0.002,0.002,0.002\n";
    }
    if (bad_row && i == 20)
      out << "0.2" << d << "nan" << d << "x"
          << "\n";
  }
  return out.str();
}

// `intercept --help` lists the subcommands; every one not in kCheapCommands is expensive.
std::set<std::string> subcommands_from_help() {
  std::ostringstream help;
  std::streambuf* old = std::cout.rdbuf(help.rdbuf());
  const char* argv[] = {"intercept", "--help"};
  intercept::cli::run(2, argv);
  std::cout.rdbuf(old);
  std::set<std::string> names;
  std::istringstream lines(help.str());
  std::string line;
  bool in_list = false;
  while (std::getline(lines, line)) {
    if (line.rfind("Subcommands:", 0) == 0 || line.rfind("SUBCOMMANDS:", 0) == 0) {
      in_list = true;
      continue;
    }
    if (!in_list) continue;
    std::istringstream words(line);
    std::string name;
    if (line.empty() || line[0] != ' ' || !(words >> name)) {
      if (!line.empty() && line[0] != ' ') in_list = false;
      continue;
    }
    names.insert(name);
  }
  check(names.count("predict") == 1 && names.count("compare") == 1,
        "could not read the subcommands from intercept --help", help.str());
  std::set<std::string> expensive;
  for (const auto& name : names) {
    if (kCheapCommands.count(name) == 0) expensive.insert(name);
  }
  return expensive;
}

Fixture& fixture() {
  static Fixture f = [] {
    Fixture out;
    const char* tmp = std::getenv("TMPDIR");
    std::string templ = std::string(tmp && *tmp ? tmp : "/tmp") + "/intercept_fuzz_cli_XXXXXX";
    check(::mkdtemp(templ.data()) != nullptr, "mkdtemp failed", templ);
    out.dir = templ;
    write_text(out.dir / "track.csv", track_text(',', false, false));
    write_text(out.dir / "ytrack.csv", track_text(';', true, false));
    write_text(out.dir / "badtrack.csv", track_text(',', false, true));
    intercept::detection::write_pcd((out.dir / "ball.pcd").string(),
                                    intercept::fuzz::small_ball_cloud(),
                                    intercept::detection::PcdFormat::kAscii);
    write_text(out.dir / "config.json",
               intercept::detection::detector_config_json(intercept::detection::DetectorOptions{}));
    fs::create_directory(out.dir / "empty");
    out.placeholders = {{"@track", (out.dir / "track.csv").string()},
                        {"@ytrack", (out.dir / "ytrack.csv").string()},
                        {"@badtrack", (out.dir / "badtrack.csv").string()},
                        {"@pcd", (out.dir / "ball.pcd").string()},
                        {"@config", (out.dir / "config.json").string()},
                        {"@dir", (out.dir / "empty").string()}};
    out.expensive_commands = subcommands_from_help();
    return out;
  }();
  return f;
}

bool has_digit(const std::string& s) {
  for (char c : s) {
    if (c >= '0' && c <= '9') return true;
  }
  return false;
}

// False when `value` (of a bounded flag) could make the command run long.
bool bounded_value(const std::string& value, double min_positive, double max_value) {
  const char* begin = value.c_str();
  char* end = nullptr;
  const double v = std::strtod(begin, &end);
  if (end == begin || *end != '\0') return !has_digit(value);  // CLI11 rejects it too
  if (v > 0.0 && v < min_positive) return false;
  return !(v > max_value);
}

bool acceptable(const std::vector<std::string>& args) {
  const Fixture& f = fixture();
  bool help_before_separator = false;
  bool expensive = false;
  bool separator = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (f.placeholders.count(a) == 0) {
      if (a.find('/') != std::string::npos) return false;
      struct stat st;
      if (!a.empty() && ::stat(a.c_str(), &st) == 0) return false;
    }
    if (a == "--") separator = true;
    if (!separator && (a.rfind("-h", 0) == 0 || a.rfind("--help", 0) == 0)) {
      help_before_separator = true;
    }
    if (f.expensive_commands.count(a) != 0) expensive = true;

    // Bounded numeric flags, as "--flag VALUE" or "--flag=VALUE".
    const auto flag_value = [&](const std::string& flag, std::string& value) {
      if (a == flag) {
        value = i + 1 < args.size() ? args[i + 1] : "";
        return true;
      }
      if (a.rfind(flag + "=", 0) == 0) {
        value = a.substr(flag.size() + 1);
        return true;
      }
      return false;
    };
    std::string value;
    if (flag_value("--dt", value) && !bounded_value(value, 1e-3, 1e300)) return false;
    if (flag_value("--tolerance", value) && !bounded_value(value, 1e-10, 1e300)) return false;
    for (const char* flag : {"--max-horizon", "--observe", "--horizon"}) {
      if (flag_value(flag, value) && !bounded_value(value, 0.0, 30.0)) return false;
    }
    if (flag_value("--until", value) && value.rfind("horizon:", 0) == 0 &&
        !bounded_value(value.substr(8), 0.0, 30.0)) {
      return false;
    }
  }
  return !expensive || help_before_separator;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  intercept::fuzz::silence_stdout();
  fixture();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<std::string> args;
  {
    const std::string text(reinterpret_cast<const char*>(data), size);
    std::size_t start = 0;
    while (start <= text.size() && args.size() < kMaxArgs + 1) {
      const std::size_t end = text.find('\n', start);
      args.push_back(
          text.substr(start, end == std::string::npos ? std::string::npos : end - start));
      if (end == std::string::npos) break;
      start = end + 1;
    }
  }
  if (args.size() > kMaxArgs) return -1;
  for (const auto& a : args) {
    if (a.size() > kMaxArgLength || a.find('\0') != std::string::npos) return -1;
  }
  if (!acceptable(args)) return -1;

  const Fixture& f = fixture();
  std::vector<std::string> storage = {"intercept"};
  bool json = false;
  bool help = false;
  bool separator = false;
  for (const auto& a : args) {
    const auto it = f.placeholders.find(a);
    storage.push_back(it == f.placeholders.end() ? a : it->second);
    // CLI11 also takes "-hX..." (a cluster of short flags) as help, even after "--".
    help = help || (a.rfind("-h", 0) == 0) || a.rfind("--help", 0) == 0 || a == "--version";
    separator = separator || a == "--";
    json = json || (!separator && a == "--json");
  }
  std::vector<const char*> argv;
  for (const auto& s : storage) argv.push_back(s.c_str());
  std::string argv_text;
  for (const auto& a : args) argv_text += "[" + a + "]";

  std::ostringstream out;
  std::streambuf* old_out = std::cout.rdbuf(out.rdbuf());
  int code = 0;
  std::string err;
  {
    intercept::fuzz::CerrCapture capture;
    code = intercept::cli::run(static_cast<int>(argv.size()), argv.data());
    err = capture.text();
  }
  std::cout.rdbuf(old_out);

  intercept::fuzz::check_cli_contract(code, err, argv_text);
  if (code == 0 && json && !help) {
    const bool valid = nlohmann::json::accept(out.str());
    check(valid, "exit 0 with --json but stdout is not one JSON document",
          argv_text + ": '" + out.str().substr(0, 400) + "'");
  }
  return 0;
}
