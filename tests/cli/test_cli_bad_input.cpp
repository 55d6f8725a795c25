// Issue 8, bad input at the command line (the README's bad-input table): what
// `fit`, `evaluate`, `detect`, `predict` and the campaign commands give for
// wrong delimiters, infinities, a 10 m jump, a 5 s gap, a 10-million-row
// track (streamed: peak memory measured with wait4's ru_maxrss), an all-NaN
// cloud, unknown estimator names and absurd parameters.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>

#include <nlohmann/json.hpp>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "intercept/detection/pcd_io.hpp"
#include "intercept/estimation/track_io.hpp"
#include "intercept/testing/run_command.hpp"
#include "intercept/testing/synthetic_track.hpp"

extern char** environ;

#if defined(__SANITIZE_ADDRESS__)
#define INTERCEPT_TEST_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define INTERCEPT_TEST_SANITIZED 1
#endif
#endif

namespace intercept {
namespace {

namespace fs = std::filesystem;
using testing::CommandResult;

CommandResult intercept_cli(const std::vector<std::string>& args) {
  return testing::run_command(INTERCEPT_CLI, args);
}

class CliBadInput : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::make_temp_dir("intercept-cli-bad-input");
    // A clean synthetic 0.5 s flight at 200 Hz (101 samples), 2 mm noise, k = 0.15.
    flight_ = testing::make_synthetic_track({}).measurements;
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string path(const std::string& name) const { return (fs::path(dir_) / name).string(); }
  std::string write_text(const std::string& name, const std::string& text) const {
    std::ofstream(path(name)) << text;
    return path(name);
  }
  // The flight's samples from `t0` on, optionally one of them moved by `jump`.
  void append_flight(std::ostream& out, double t0, int jump_index = -1,
                     const Eigen::Vector3d& jump = Eigen::Vector3d::Zero()) const {
    out.precision(17);
    for (std::size_t i = 0; i < flight_.size(); ++i) {
      Eigen::Vector3d p = flight_[i].p_world;
      if (static_cast<int>(i) == jump_index) p += jump;
      out << t0 + flight_[i].t_s << "," << p.x() << "," << p.y() << "," << p.z() << "\n";
    }
  }

  static void expect_error_line(const CommandResult& r, const std::string& needle) {
    EXPECT_EQ(r.exit_code, 2) << r.out << r.err;
    EXPECT_EQ(r.err.rfind("error:", 0), 0u) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_NE(r.err.find(needle), std::string::npos) << "'" << needle << "' not in " << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
  }

  std::string dir_;
  std::vector<estimation::Measurement> flight_;
};

CommandResult run_track_command(const std::string& command, const std::string& file) {
  if (command == "fit") return intercept_cli({"fit", file, "--json"});
  return intercept_cli({"evaluate", file, "--estimator", "ekf-drag-k", "--observe", "0.1",
                        "--horizon", "0.15", "--json"});
}

TEST_F(CliBadInput, WrongOrMixedDelimitersExitTwoNamingTheLineAndTheDelimiter) {
  struct Case {
    const char* name;
    const char* text;
    int line;
    const char* what;
  };
  const Case cases[] = {
      {"semicolon_header_comma_rows.csv", "t;x;y;z\n0,1,2,3\n", 2, "delimiter is ';'"},
      {"comma_header_semicolon_row.csv", "t,x,y,z\n0,1,2,3\n0.1;1;2;3\n", 3, "holds ';'"},
      {"mixed_header.csv", "t,x;y,z\n0,1,2,3\n", 1, "holds ';'"},
      {"pipe.csv", "t|x|y|z\n0|1|2|3\n", 1, "delimiter is not one of"},
      {"colon.csv", "t:x:y:z\n0:1:2:3\n", 1, "delimiter is not one of"},
      {"decimal_comma.csv", "t;x;y;z\n0;1,5;2;3\n", 2, "decimal point"},
      {"spaces_then_commas.csv", "t x y z\n0 1 2 3\n0.1,1,2,3\n", 3, "holds ','"},
      {"tab_then_semicolon.csv", "t\tx\ty\tz\n0\t1\t2\t3\n0.1;1;2;3\n", 3, "holds ';'"},
      {"inf.csv", "t,x,y,z\n0,1,2,3\n0.1,1,inf,3\n", 3, "finite"},
      {"minus_inf_time.csv", "t,x,y,z\n0,1,2,3\n-inf,1,2,3\n", 3, "column 't'"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const std::string file = write_text(c.name, c.text);
    for (const char* command : {"fit", "evaluate"}) {
      SCOPED_TRACE(command);
      const CommandResult r = run_track_command(command, file);
      expect_error_line(r, file + ":" + std::to_string(c.line) + ":");
      EXPECT_NE(r.err.find(c.what), std::string::npos) << r.err;
    }
  }
}

TEST_F(CliBadInput, ATenMetreJumpIsLeftOutOfTheFlightNotFitted) {
  // GIVEN the flight with sample 70 moved 10 m sideways (after evaluate's target, t = 0.25 s)
  std::ofstream out(path("jump.csv"));
  out << "t,x,y,z\n";
  append_flight(out, 0.0, 70, Eigen::Vector3d(6.0, -8.0, 0.0));
  out.close();
  // WHEN fitted
  const CommandResult r = run_track_command("fit", path("jump.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json doc = nlohmann::json::parse(r.out);
  // THEN it is one free flight without the jumped sample, fitted to the noise
  ASSERT_EQ(doc["segments"].size(), 1u) << r.out;
  const nlohmann::json& s = doc["segments"][0];
  EXPECT_EQ(s["samples"].get<int>(), 100);
  EXPECT_LT(s["max_residual_m"].get<double>(), 0.02);
  EXPECT_NEAR(s["k"].get<double>(), 0.15, 0.03);
  // AND evaluate uses that segment
  const CommandResult e = run_track_command("evaluate", path("jump.csv"));
  ASSERT_EQ(e.exit_code, 0) << e.err;
  const nlohmann::json result = nlohmann::json::parse(e.out)["results"][0];
  EXPECT_EQ(result["segments"].get<int>(), 1);
  EXPECT_LT(result["median_error_m"].get<double>(), 0.02);
}

TEST_F(CliBadInput, AFiveSecondGapSplitsTheTrackIntoTwoFlights) {
  // GIVEN the flight, then 5 s later the same flight again
  std::ofstream out(path("gap.csv"));
  out << "t,x,y,z\n";
  append_flight(out, 0.0);
  append_flight(out, flight_.back().t_s + 5.0);
  out.close();
  const CommandResult r = run_track_command("fit", path("gap.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json doc = nlohmann::json::parse(r.out);
  // THEN fit gives two segments of 101 samples, the second starting 5 s after the first ends
  ASSERT_EQ(doc["segments"].size(), 2u) << r.out;
  for (const nlohmann::json& s : doc["segments"]) {
    EXPECT_EQ(s["samples"].get<int>(), 101);
    EXPECT_NEAR(s["k"].get<double>(), 0.15, 0.03);
  }
  EXPECT_NEAR(
      doc["segments"][1]["t_start"].get<double>() - doc["segments"][0]["t_end"].get<double>(), 5.0,
      1e-9);
  const CommandResult e = run_track_command("evaluate", path("gap.csv"));
  ASSERT_EQ(e.exit_code, 0) << e.err;
  EXPECT_EQ(nlohmann::json::parse(e.out)["results"][0]["segments"].get<int>(), 2);
}

TEST_F(CliBadInput, AbsurdTrackFlagsExitTwoNamingTheFlag) {
  const std::string file = path("flight.csv");
  {
    std::ofstream out(file);
    out << "t,x,y,z\n";
    append_flight(out, 0.0);
  }
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"fit", file, "--sigma", "-0.002"}, "--sigma"},
      {{"fit", file, "--sigma", "0"}, "--sigma"},
      {{"fit", file, "--sigma", "nan"}, "--sigma"},
      {{"fit", file, "--max-gap", "0"}, "--max-gap"},
      {{"fit", file, "--up", "x"}, "--up"},
      {{"evaluate", file, "--estimator", "ekf-drag", "--observe", "0", "--horizon", "0.1"},
       "--observe"},
      {{"evaluate", file, "--estimator", "ekf-drag", "--observe", "0.1", "--horizon", "inf"},
       "--horizon"},
      {{"evaluate", file, "--estimator", "ekf-drag", "--observe", "0.1", "--horizon", "0.1",
        "--sigma", "-1"},
       "--sigma"},
  };
  for (const auto& [args, flag] : cases) {
    SCOPED_TRACE(args[0] + " " + flag);
    const CommandResult r = intercept_cli(args);
    EXPECT_EQ(r.exit_code, 2) << r.out;
    EXPECT_EQ(r.err.rfind("error:", 0), 0u) << r.err;
    EXPECT_NE(r.err.find(flag), std::string::npos) << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
  }
}

TEST_F(CliBadInput, UnknownEstimatorNamesExitTwoListingTheKnownOnes) {
  const std::string file = path("flight.csv");
  {
    std::ofstream out(file);
    out << "t,x,y,z\n";
    append_flight(out, 0.0);
  }
  for (const std::vector<std::string>& args : std::vector<std::vector<std::string>>{
           {"evaluate", file, "--estimator", "kalman-magic", "--observe", "0.1", "--horizon",
            "0.1"},
           {"evaluate", file, "--estimator", "ekf-drag,kalman-magic", "--observe", "0.1",
            "--horizon", "0.1"},
           {"scenario", "D", "--estimator", "kalman-magic"},
           {"compare", "--scenarios", "D", "--estimators", "kalman-magic", "--trials", "1"}}) {
    SCOPED_TRACE(args[0]);
    const CommandResult r = intercept_cli(args);
    EXPECT_EQ(r.exit_code, 2) << r.out;
    EXPECT_EQ(r.err.rfind("error:", 0), 0u) << r.err;
    EXPECT_NE(r.err.find("kalman-magic"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("ekf-drag-k"), std::string::npos) << "no list of names: " << r.err;
  }
}

TEST_F(CliBadInput, AnAllNaNCloudIsNotFoundWithoutNaNInTheOutput) {
  detection::ColoredCloud cloud;
  cloud.resize(64, 48);  // every point NaN (the ColoredPoint default)
  detection::write_pcd(path("nan.pcd"), cloud);
  const CommandResult r = intercept_cli({"detect", path("nan.pcd"), "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json d = nlohmann::json::parse(r.out)["detections"][0];
  EXPECT_FALSE(d["found"].get<bool>());
  EXPECT_TRUE(d["centroid"].is_null());
  EXPECT_TRUE(d["center"].is_null());
  EXPECT_EQ(d["points"].get<int>(), 0);
  EXPECT_EQ(r.out.find("NaN"), std::string::npos) << r.out;
  const CommandResult text = intercept_cli({"detect", path("nan.pcd")});
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_NE(text.out.find("not found"), std::string::npos) << text.out;
}

TEST_F(CliBadInput, PredictAtAbsurdSpeedsDivergesWithAnErrorNotGarbage) {
  // 1e9 m/s under drag: k |v|^2 ~ 1e17 m/s^2, the integration leaves the finite
  // range within a step: exit 2 naming the status, nothing on stdout.
  expect_error_line(intercept_cli({"predict", "--velocity", "1e9,0,0", "--json"}), "diverged");
  // Without air the same speed is plain ballistics: a finite landing point.
  const CommandResult vacuum =
      intercept_cli({"predict", "--velocity", "1e9,0,0", "--air-density", "0", "--json"});
  ASSERT_EQ(vacuum.exit_code, 0) << vacuum.err;
  const nlohmann::json doc = nlohmann::json::parse(vacuum.out);
  EXPECT_NEAR(doc["final"]["t"].get<double>(), std::sqrt(2 * 2.0 / 9.81), 1e-6);
  EXPECT_NEAR(doc["final"]["p"][0].get<double>(), 1e9 * std::sqrt(2 * 2.0 / 9.81), 1e3);
}

// ---------------------------------------------------------------------------
// A 10-million-row track: `fit` and `evaluate` stream it (segmentation.hpp,
// "Streaming"), so the peak memory stays far below the file's samples held
// whole (10^7 x 64 bytes = 640 MB for TrackSample alone).

/// Runs the CLI with `args` (stdout, stderr to files) and returns its exit
/// code and peak resident set [KiB] from wait4.
struct SpawnResult {
  int exit_code = -1;
  long max_rss_kib = 0;
  std::string out;
  std::string err;
};

SpawnResult spawn_cli(const std::vector<std::string>& args, const std::string& dir) {
  std::vector<std::string> argv_strings = {INTERCEPT_CLI};
  argv_strings.insert(argv_strings.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : argv_strings) argv.push_back(a.data());
  argv.push_back(nullptr);
  const std::string out_path = dir + "/spawn_out.txt";
  const std::string err_path = dir + "/spawn_err.txt";
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                   0644);
  posix_spawn_file_actions_addopen(&actions, 2, err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                   0644);
  pid_t pid = 0;
  SpawnResult result;
  const int spawned = posix_spawn(&pid, INTERCEPT_CLI, &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (spawned != 0) return result;
  int status = 0;
  rusage usage{};
  if (wait4(pid, &status, 0, &usage) != pid) return result;
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  result.max_rss_kib = usage.ru_maxrss;  // KiB on Linux
  std::ifstream out(out_path);
  std::ifstream err(err_path);
  std::stringstream o;
  std::stringstream e;
  o << out.rdbuf();
  e << err.rdbuf();
  result.out = o.str();
  result.err = e.str();
  return result;
}

#if defined(INTERCEPT_TEST_SANITIZED)
constexpr long kLongRows = 2'000'000;  // the sanitizers' shadow memory makes RSS meaningless
#else
constexpr long kLongRows = 10'000'000;
#endif
constexpr int kLongFlights = 10;
/// Peak resident set allowed for fit and evaluate on the long file [MiB]: the
/// streaming bound (a 2^17-sample block, ~16 MB, plus the program) with room;
/// holding the file's samples would take more than 640 MB.
constexpr long kMaxRssMib = 200;

TEST_F(CliBadInput, TenMillionRowsAreStreamedInBoundedMemory) {
  // GIVEN a long recording: lone samples 0.2 s apart (an idle tracker; each gap
  // ends any segment) with a 0.5 s flight of 101 samples every ~1e6 rows. Written
  // into the build tree, not /tmp (~180 MB), and removed at the end.
  const fs::path file = fs::path(INTERCEPT_CLI_SCRATCH_DIR) / "bad_input_long_track.csv";
  {
    std::FILE* out = std::fopen(file.c_str(), "w");
    ASSERT_NE(out, nullptr) << file;
    std::vector<char> buffer(1 << 20);
    std::setvbuf(out, buffer.data(), _IOFBF, buffer.size());
    std::fputs("t,x,y,z\n", out);
    long long t_ms = 0;
    long rows = 0;
    int flights = 0;
    const long spacing = kLongRows / kLongFlights;
    char line[128];
    while (rows < kLongRows) {
      if (flights < kLongFlights && rows == spacing / 2 + flights * spacing) {
        for (const estimation::Measurement& m : flight_) {
          const int n =
              std::snprintf(line, sizeof line, "%lld.%03lld,%.17g,%.17g,%.17g\n", t_ms / 1000,
                            t_ms % 1000, m.p_world.x(), m.p_world.y(), m.p_world.z());
          std::fwrite(line, 1, static_cast<std::size_t>(n), out);
          t_ms += 5;
          ++rows;
        }
        ++flights;
        t_ms += 195;
        continue;
      }
      // "S.mmm,1,0,0.02": t in integer milliseconds, printed exactly.
      char* p = line;
      p = std::to_chars(p, line + 64, t_ms / 1000).ptr;
      *p++ = '.';
      const long long ms = t_ms % 1000;
      *p++ = static_cast<char>('0' + ms / 100);
      *p++ = static_cast<char>('0' + ms / 10 % 10);
      *p++ = static_cast<char>('0' + ms % 10);
      for (const char c : std::string_view(",1,0,0.02\n")) *p++ = c;
      std::fwrite(line, 1, static_cast<std::size_t>(p - line), out);
      t_ms += 200;
      ++rows;
    }
    ASSERT_EQ(std::fclose(out), 0);
    ASSERT_EQ(flights, kLongFlights);
  }
  std::cout << "[ measured ] long track: " << kLongRows << " rows, "
            << fs::file_size(file) / (1 << 20) << " MiB\n";

  // WHEN fit and evaluate run on it
  const SpawnResult fit = spawn_cli({"fit", file.string(), "--json"}, dir_);
  const SpawnResult evaluate = spawn_cli({"evaluate", file.string(), "--estimator", "ekf-drag-k",
                                          "--observe", "0.1", "--horizon", "0.15", "--json"},
                                         dir_);
  fs::remove(file);

  // THEN both succeed and find exactly the ten flights, well fitted
  ASSERT_EQ(fit.exit_code, 0) << fit.err;
  const nlohmann::json doc = nlohmann::json::parse(fit.out);
  ASSERT_EQ(doc["segments"].size(), static_cast<std::size_t>(kLongFlights));
  for (const nlohmann::json& s : doc["segments"]) {
    EXPECT_EQ(s["samples"].get<int>(), 101);
    EXPECT_NEAR(s["k"].get<double>(), 0.15, 0.03);
    EXPECT_NEAR(s["v0"][0].get<double>(), 4.0, 0.05);
  }
  ASSERT_EQ(evaluate.exit_code, 0) << evaluate.err;
  const nlohmann::json result = nlohmann::json::parse(evaluate.out)["results"][0];
  EXPECT_EQ(result["segments"].get<int>(), kLongFlights);
  EXPECT_LT(result["median_error_m"].get<double>(), 0.02);
  // AND their peak memory stays within the streaming bound
  std::cout << "[ measured ] peak RSS: fit " << fit.max_rss_kib / 1024 << " MiB, evaluate "
            << evaluate.max_rss_kib / 1024 << " MiB (limit " << kMaxRssMib << " MiB)\n";
#if !defined(INTERCEPT_TEST_SANITIZED)
  EXPECT_LT(fit.max_rss_kib, kMaxRssMib * 1024);
  EXPECT_LT(evaluate.max_rss_kib, kMaxRssMib * 1024);
#endif
}

// Issue 16: a time column off by 1e9 either way exits 2 naming --time-scale
// (and the factor). The check runs on the samples before any segmenting (the
// first pass of fit, the first block of every streamed read), so its cost is
// that of reading the file: the 1-second bound holds by construction, even
// with --max-gap 1e12 (no timer here).
TEST_F(CliBadInput, ATimeColumnOffByABillionEitherWayExitsTwoNamingTimeScale) {
  for (const auto& [name, factor, suggestion] :
       {std::tuple{"nanoseconds.csv", 1e9, "--time-scale 1e-09"},
        std::tuple{"tiny_times.csv", 1e-9, "--time-scale 1e+09"}}) {
    SCOPED_TRACE(name);
    std::ostringstream text;
    text.precision(17);
    text << "t,x,y,z\n";
    for (const estimation::Measurement& m : flight_) {
      text << m.t_s * factor << "," << m.p_world.x() << "," << m.p_world.y() << "," << m.p_world.z()
           << "\n";
    }
    const std::string file = write_text(name, text.str());
    for (const char* command : {"fit", "evaluate"}) {
      SCOPED_TRACE(command);
      expect_error_line(run_track_command(command, file), suggestion);
    }
    expect_error_line(intercept_cli({"fit", file, "--max-gap", "1e12"}), suggestion);
    expect_error_line(intercept_cli({"scenario", "replay", "--flights", file}), "--time-scale");
    // The suggested scale reads the file as the flight it is.
    const std::string scale = factor > 1.0 ? "1e-9" : "1e9";
    const CommandResult fixed = intercept_cli({"fit", file, "--time-scale", scale, "--json"});
    ASSERT_EQ(fixed.exit_code, 0) << fixed.err;
    const nlohmann::json doc = nlohmann::json::parse(fixed.out);
    ASSERT_EQ(doc["segments"].size(), 1u) << fixed.out;
    EXPECT_NEAR(doc["segments"][0]["v0"][0].get<double>(),
                testing::SyntheticTrackOptions{}.v0_world.x(), 0.2);
    EXPECT_TRUE(doc["segments"][0]["ballistic"].get<bool>());
  }
  expect_error_line(intercept_cli({"fit", path("any.csv"), "--time-scale", "0"}), "--time-scale");
  expect_error_line(intercept_cli({"fit", path("any.csv"), "--time-scale", "-1"}), "--time-scale");
}

// Issue 16: every integer option out of range exits 2 with an error line naming it
// (CLI11 would turn --seed -1 into 2^64 - 1).
TEST_F(CliBadInput, IntegerOptionsOutOfRangeExitTwoNamingTheOption) {
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"scenario", "A", "--seed", "-1"}, "--seed"},
      {{"scenario", "A", "--seed", "1.5"}, "--seed"},
      {{"compare", "--seed", "-1"}, "--seed"},
      {{"compare", "--seed", "18446744073709551616"}, "--seed"},
      {{"study", "--seed", "-1"}, "--seed"},
      {{"compare", "--trials", "0"}, "--trials"},
      {{"compare", "--trials", "-3"}, "--trials"},
      {{"compare", "--trials", "2000000000"}, "--trials"},
      {{"compare", "--trials", "99999999999"}, "--trials"},
      {{"compare", "--jobs", "-1"}, "--jobs"},
      {{"compare", "--jobs", "100000"}, "--jobs"},
      {{"compare", "--shard", "-1/2"}, "--shard"},
      {{"compare", "--shard", "2/2"}, "--shard"},
      {{"compare", "--shard", "0/0"}, "--shard"},
      {{"study", "--trials", "0"}, "--trials"},
      {{"study", "--trials", "-3"}, "--trials"},
  };
  for (const auto& [args, flag] : cases) {
    SCOPED_TRACE(args[0] + " " + args[args.size() - 2] + " " + args.back());
    const CommandResult r = intercept_cli(args);
    EXPECT_EQ(r.exit_code, 2) << r.out << r.err;
    EXPECT_EQ(r.err.rfind("error:", 0), 0u) << r.err;
    EXPECT_NE(r.err.find(flag), std::string::npos) << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
  }
}

}  // namespace
}  // namespace intercept
