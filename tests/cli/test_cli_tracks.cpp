// `intercept fit` and `intercept evaluate`: exit codes, error messages naming
// the file and line, and the JSON documents of ARCHITECTURE.md.

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "intercept/estimation/estimator_registry.hpp"
#include "intercept/estimation/track_io.hpp"
#include "intercept/testing/synthetic_track.hpp"

namespace {

namespace fs = std::filesystem;

struct CliRun {
  int exit_code = -1;
  std::string out;
  std::string err;
};

std::string slurp(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

class CliTracks : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("intercept_cli_tracks_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    // A clean synthetic 0.5 s flight at 200 Hz, 2 mm noise, k = 0.15.
    const intercept::testing::SyntheticTrack synthetic =
        intercept::testing::make_synthetic_track({});
    intercept::estimation::Track track;
    for (const auto& m : synthetic.measurements) track.samples.push_back({m.t_s, m.p_world, {}});
    intercept::estimation::write_track((dir_ / "flight.csv").string(), track);
    // The same flight in a y-up file: (x, y, z)_enu = (x, -z, y)_yup, so the file has (x, z, -y).
    std::ofstream yup(dir_ / "flight_yup.csv");
    yup.precision(17);
    yup << "time x y z\n";
    for (const auto& s : track.samples) {
      yup << s.t_s << " " << s.p_world.x() << " " << s.p_world.z() << " " << -s.p_world.y() << "\n";
    }
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }

  static fs::path write(const std::string& name, const std::string& text) {
    const fs::path path = dir_ / name;
    std::ofstream(path) << text;
    return path;
  }

  static CliRun run(const std::string& args) {
    const fs::path out = dir_ / "stdout.txt";
    const fs::path err = dir_ / "stderr.txt";
    const std::string command = std::string("\"") + INTERCEPT_CLI + "\" " + args + " >\"" +
                                out.string() + "\" 2>\"" + err.string() + "\"";
    const int status = std::system(command.c_str());
    CliRun r;
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = slurp(out);
    r.err = slurp(err);
    return r;
  }

  static fs::path flight() { return dir_ / "flight.csv"; }
  static fs::path flight_yup() { return dir_ / "flight_yup.csv"; }

  static fs::path dir_;
};

fs::path CliTracks::dir_;

struct BadFile {
  const char* name;
  const char* text;
  int line;
  const char* what;
};

TEST_F(CliTracks, MalformedTrackFilesExitTwoNamingTheFileAndLine) {
  const BadFile cases[] = {
      {"empty.csv", "", 1, "empty"},
      {"header_only.csv", "t,x,y,z\n", 1, "no data rows"},
      {"missing_column.csv", "t,x,y\n0,1,2\n0.1,1,2\n", 1, "missing column 'z'"},
      {"text_in_number.csv", "t,x,y,z\n0,1,2,3\n0.1,1,two,3\n", 3, "column 'y'"},
      {"non_increasing.csv", "t,x,y,z\n0,1,2,3\n0.2,1,2,3\n0.1,1,2,3\n", 4, "increasing"},
      {"duplicate_time.csv", "t,x,y,z\n0,1,2,3\n0,1,2,3\n", 3, "increasing"},
      {"nan.csv", "t,x,y,z\n0,1,2,3\n0.1,nan,2,3\n", 3, "finite"},
  };
  for (const BadFile& c : cases) {
    SCOPED_TRACE(c.name);
    const fs::path path = write(c.name, c.text);
    const std::string where = path.string() + ":" + std::to_string(c.line) + ":";
    for (const std::string& command :
         {"fit \"" + path.string() + "\"", "evaluate \"" + path.string() + "\" --estimator " +
                                               intercept::estimation::estimator_names().at(0) +
                                               " --observe 0.1 --horizon 0.15"}) {
      const CliRun r = run(command);
      EXPECT_EQ(r.exit_code, 2) << command;
      EXPECT_EQ(r.err.rfind("error:", 0), 0u) << r.err;
      EXPECT_NE(r.err.find(where), std::string::npos) << r.err;
      EXPECT_NE(r.err.find(c.what), std::string::npos) << r.err;
      EXPECT_TRUE(r.out.empty()) << r.out;
    }
  }
}

TEST_F(CliTracks, MissingFileAndBadFlagsExitTwo) {
  CliRun r = run("fit \"" + (dir_ / "nope.csv").string() + "\"");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("nope.csv"), std::string::npos) << r.err;
  r = run("fit \"" + flight().string() + "\" --model magic");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err.rfind("error:", 0), 0u) << r.err;
  r = run("evaluate \"" + flight().string() +
          "\" --estimator no-such --observe 0.1 --horizon 0.15");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("no-such"), std::string::npos) << r.err;
  r = run("evaluate \"" + flight().string() +
          "\" --estimator paper-queue --observe -1 --horizon 0.15");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--observe"), std::string::npos) << r.err;
}

TEST_F(CliTracks, SkipBadRowsReportsTheCount) {
  // GIVEN the synthetic flight with two bad rows inserted
  std::string text = slurp(flight());
  std::size_t pos = 0;
  for (int line = 0; line < 10; ++line) pos = text.find('\n', pos) + 1;
  text.insert(pos, "0.0451,oops,1,1\n");
  pos = text.find('\n', pos + 40) + 1;
  text.insert(pos, "0.0001,1,1,1\n");
  const fs::path path = write("two_bad_rows.csv", text);
  // THEN without the flag it fails naming line 11, with it it succeeds and reports 2
  CliRun r = run("fit \"" + path.string() + "\" --json");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(path.string() + ":11:"), std::string::npos) << r.err;
  r = run("fit \"" + path.string() + "\" --json --skip-bad-rows");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("skipped 2"), std::string::npos) << r.err;
  const nlohmann::json doc = nlohmann::json::parse(r.out);
  EXPECT_EQ(doc["segments"].size(), 1u);
}

void expect_segment_keys(const nlohmann::json& segment, bool spin, std::size_t params) {
  for (const char* key : {"t_start", "t_end", "samples", "p0", "v0", "k", "spin", "rms_m",
                          "max_residual_m", "reduced_chi2", "covariance", "ballistic"}) {
    EXPECT_TRUE(segment.contains(key)) << key;
  }
  // "reason" only when not ballistic
  EXPECT_EQ(segment.size(), segment["ballistic"].get<bool>() ? 12u : 13u) << segment.dump();
  EXPECT_GT(segment["reduced_chi2"].get<double>(), 0.0);
  EXPECT_EQ(segment["p0"].size(), 3u);
  EXPECT_EQ(segment["v0"].size(), 3u);
  EXPECT_EQ(segment["spin"].is_array(), spin);
  if (spin) {
    EXPECT_EQ(segment["spin"].size(), 3u);
  }
  const nlohmann::json& covariance = segment["covariance"];
  ASSERT_TRUE(covariance.is_array());
  if (!covariance.empty()) {
    EXPECT_EQ(covariance.size(), params);
    EXPECT_EQ(covariance[0].size(), params);
  }
}

TEST_F(CliTracks, FitJsonHasTheArchitectureKeysAndFitsTheFlight) {
  for (const bool magnus : {false, true}) {
    SCOPED_TRACE(magnus);
    // GIVEN a clean 0.5 s synthetic flight (k = 0.15, 2 mm noise)
    const CliRun r = run("fit \"" + flight().string() + "\" --json --model " +
                         (magnus ? "drag-magnus" : "drag"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const nlohmann::json doc = nlohmann::json::parse(r.out);
    EXPECT_EQ(doc.size(), 2u);
    EXPECT_EQ(doc["track"], flight().string());
    // THEN it is one segment holding every sample, fitted to the noise level
    ASSERT_EQ(doc["segments"].size(), 1u);
    const nlohmann::json& segment = doc["segments"][0];
    expect_segment_keys(segment, magnus, magnus ? 10 : 7);
    EXPECT_EQ(segment["samples"].get<int>(), 101);
    EXPECT_NEAR(segment["t_start"].get<double>(), 0.0, 1e-12);
    EXPECT_NEAR(segment["t_end"].get<double>(), 0.5, 1e-9);
    EXPECT_NEAR(segment["p0"][2].get<double>(), 1.5, 0.005);
    EXPECT_NEAR(segment["v0"][0].get<double>(), 4.0, 0.05);
    EXPECT_NEAR(segment["k"].get<double>(), 0.15, 0.03);
    EXPECT_NEAR(segment["rms_m"].get<double>(), 0.002 * std::sqrt(3.0), 0.001);
  }
}

TEST_F(CliTracks, UpYRotatesIntoEnu) {
  const CliRun z = run("fit \"" + flight().string() + "\" --json");
  const CliRun y = run("fit \"" + flight_yup().string() + "\" --json --up y");
  ASSERT_EQ(z.exit_code, 0) << z.err;
  ASSERT_EQ(y.exit_code, 0) << y.err;
  const nlohmann::json a = nlohmann::json::parse(z.out)["segments"][0];
  const nlohmann::json b = nlohmann::json::parse(y.out)["segments"][0];
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(a["p0"][i].get<double>(), b["p0"][i].get<double>(), 1e-6);
    EXPECT_NEAR(a["v0"][i].get<double>(), b["v0"][i].get<double>(), 1e-5);
  }
}

TEST_F(CliTracks, FitTextOutputIsATable) {
  const CliRun r = run("fit \"" + flight().string() + "\"");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("1 free-flight segments"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("rms_mm"), std::string::npos) << r.out;
}

TEST_F(CliTracks, EvaluateJsonHasTheArchitectureKeys) {
  const std::vector<std::string> names = intercept::estimation::estimator_names();
  ASSERT_FALSE(names.empty());
  std::string list = names.front();
  if (names.size() > 1) list += "," + names.back();
  // GIVEN the synthetic flight twice (two tracks)
  const CliRun r = run("evaluate \"" + flight().string() + "\" \"" + flight().string() +
                       "\" --estimator " + list + " --observe 0.1 --horizon 0.15 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json doc = nlohmann::json::parse(r.out);
  EXPECT_EQ(doc.size(), 4u);
  EXPECT_EQ(doc["non_ballistic_segments"].get<int>(), 0);
  EXPECT_DOUBLE_EQ(doc["observe_s"].get<double>(), 0.1);
  EXPECT_DOUBLE_EQ(doc["horizon_s"].get<double>(), 0.15);
  ASSERT_EQ(doc["results"].size(), names.size() > 1 ? 2u : 1u);
  for (const nlohmann::json& result : doc["results"]) {
    EXPECT_EQ(result.size(), 6u) << result.dump();
    for (const char* key : {"estimator", "segments", "median_error_m", "p90_error_m", "median_nees",
                            "mean_update_us"}) {
      EXPECT_TRUE(result.contains(key)) << key;
    }
    // THEN both segments are used and the errors are finite and small
    EXPECT_EQ(result["segments"].get<int>(), 2);
    EXPECT_LT(result["median_error_m"].get<double>(), 0.1);
    EXPECT_GE(result["p90_error_m"].get<double>(), result["median_error_m"].get<double>());
    EXPECT_GT(result["mean_update_us"].get<double>(), 0.0);
  }
  EXPECT_EQ(doc["results"][0]["estimator"], names.front());
  // AND the text form is a table with one row per estimator
  const CliRun text = run("evaluate \"" + flight().string() + "\" --estimator " + list +
                          " --observe 0.1 --horizon 0.15");
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_NE(text.out.find("median_error_m"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find(names.front()), std::string::npos) << text.out;
}

TEST_F(CliTracks, EvaluateOnlineStreamsWholeTracksAndReportsCoverage) {
  const std::vector<std::string> names = intercept::estimation::estimator_names();
  ASSERT_FALSE(names.empty());
  std::string list = names.front();
  if (names.size() > 1) list += "," + names.back();
  // GIVEN the synthetic flight twice, evaluated online without --observe
  const CliRun r = run("evaluate \"" + flight().string() + "\" \"" + flight().string() +
                       "\" --online --estimator " + list + " --horizon 0.15 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json doc = nlohmann::json::parse(r.out);
  // THEN the document says online and the observe time used (the default 0.05 s)
  EXPECT_EQ(doc["online"], true);
  EXPECT_DOUBLE_EQ(doc["observe_s"].get<double>(), 0.05);
  EXPECT_DOUBLE_EQ(doc["horizon_s"].get<double>(), 0.15);
  EXPECT_TRUE(doc.contains("common_updates"));
  ASSERT_EQ(doc["results"].size(), names.size() > 1 ? 2u : 1u);
  for (const nlohmann::json& result : doc["results"]) {
    for (const char* key : {"estimator", "scorable", "coverage", "median_error_m", "p90_error_m",
                            "median_nees", "reacquire_s", "numerical_failures", "resets",
                            "mean_update_us", "median_error_common_m"}) {
      EXPECT_TRUE(result.contains(key)) << key << " in " << result.dump();
    }
    // AND updates were scored in both copies, with coverage a fraction
    EXPECT_GT(result["scorable"].get<int>(), 0);
    EXPECT_GE(result["coverage"].get<double>(), 0.0);
    EXPECT_LE(result["coverage"].get<double>(), 1.0);
  }
  // AND --observe 0.1 scores 10 fewer updates per segment (0.05 s more at 200 Hz; the
  // document above holds two copies of the flight)
  const CliRun later = run("evaluate \"" + flight().string() + "\" --online --estimator " +
                           names.front() + " --horizon 0.15 --observe 0.1 --json");
  ASSERT_EQ(later.exit_code, 0) << later.err;
  const nlohmann::json later_doc = nlohmann::json::parse(later.out);
  EXPECT_DOUBLE_EQ(later_doc["observe_s"].get<double>(), 0.1);
  EXPECT_EQ(
      doc["results"][0]["scorable"].get<int>() / 2 - later_doc["results"][0]["scorable"].get<int>(),
      10);
  // AND the text form is a table with the online columns
  const CliRun text = run("evaluate \"" + flight().string() + "\" --online --estimator " + list +
                          " --horizon 0.15");
  ASSERT_EQ(text.exit_code, 0) << text.err;
  for (const char* column : {"coverage", "reacquire_s", "median_nees", "resets"}) {
    EXPECT_NE(text.out.find(column), std::string::npos) << text.out;
  }
}

TEST_F(CliTracks, EvaluateNeedsObserveWithoutOnline) {
  const std::string list = intercept::estimation::estimator_names().front();
  const CliRun r =
      run("evaluate \"" + flight().string() + "\" --estimator " + list + " --horizon 0.15");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err.rfind("error:", 0), 0u) << r.err;
  EXPECT_NE(r.err.find("--observe"), std::string::npos) << r.err;
  const CliRun negative = run("evaluate \"" + flight().string() + "\" --online --estimator " +
                              list + " --horizon 0.15 --observe -0.1");
  EXPECT_EQ(negative.exit_code, 2);
  EXPECT_NE(negative.err.find("--observe"), std::string::npos) << negative.err;
}

}  // namespace
