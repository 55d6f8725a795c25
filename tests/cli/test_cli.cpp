// The command-line contract (ARCHITECTURE.md) of `intercept`, `list` and
// `predict`: outputs, exit codes, and one-line `error:` messages naming the flag.

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>

#include "intercept/prediction/predictor.hpp"
#include "intercept/testing/run_command.hpp"

namespace intercept {
namespace {

using testing::CommandResult;
using testing::run_command;

CommandResult intercept_cli(const std::vector<std::string>& args) {
  return run_command(INTERCEPT_CLI, args);
}

int count_lines(const std::string& text) {
  return static_cast<int>(std::count(text.begin(), text.end(), '\n'));
}

TEST(Cli, HelpOnEveryCommandExitsZero) {
  for (const std::vector<std::string>& args : std::vector<std::vector<std::string>>{
           {"--help"}, {"predict", "--help"}, {"list", "--help"}}) {
    const CommandResult result = intercept_cli(args);
    EXPECT_EQ(result.exit_code, 0) << args[0];
    EXPECT_NE(result.out.find("Usage"), std::string::npos) << result.out;
  }
  EXPECT_NE(intercept_cli({"predict", "--help"}).out.find("--velocity"), std::string::npos);
}

TEST(Cli, NoOrUnknownCommandIsBadUsage) {
  const CommandResult none = intercept_cli({});
  EXPECT_EQ(none.exit_code, 2);
  EXPECT_EQ(none.err.rfind("error:", 0), 0u) << none.err;
  const CommandResult unknown = intercept_cli({"fly"});
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_EQ(unknown.err.rfind("error:", 0), 0u) << unknown.err;
}

TEST(Cli, ListNamesIntegratorsOnePerLine) {
  const CommandResult result = intercept_cli({"list", "integrators"});
  ASSERT_EQ(result.exit_code, 0) << result.err;
  EXPECT_EQ(result.out, "paper-euler\nrk4\nrk45\n");
  const CommandResult json = intercept_cli({"list", "--json"});
  ASSERT_EQ(json.exit_code, 0);
  const auto doc = nlohmann::json::parse(json.out);
  EXPECT_TRUE(doc.contains("estimators"));
  EXPECT_EQ(doc["integrators"].size(), 3u);
}

TEST(Cli, ListWithoutKindPrintsOnlyNames) {
  const CommandResult result = intercept_cli({"list"});
  ASSERT_EQ(result.exit_code, 0) << result.err;
  EXPECT_EQ(result.out.find('#'), std::string::npos) << result.out;
  EXPECT_EQ(result.out.find(' '), std::string::npos) << result.out;
  EXPECT_EQ(intercept_cli({"list", "planets"}).exit_code, 2);
}

TEST(Cli, AnExplicitHorizonBeyondTheDefaultLimitIsHonoured) {
  const CommandResult result = intercept_cli(
      {"predict", "--position", "0,0,500", "--until", "horizon:12", "--dt", "0.01", "--json"});
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const auto doc = nlohmann::json::parse(result.out);
  EXPECT_NEAR(doc["final"]["t"].get<double>(), 12.0, 1e-9);
  EXPECT_EQ(doc["stop"].get<std::string>(), "horizon");
}

TEST(Cli, PredictJsonMatchesTheLibrary) {
  const CommandResult result =
      intercept_cli({"predict", "--position", "0,0,2", "--velocity", "4,0,3", "--json"});
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const auto doc = nlohmann::json::parse(result.out);
  ASSERT_TRUE(doc.contains("final"));
  ASSERT_TRUE(doc.contains("steps"));
  EXPECT_FALSE(doc.contains("path"));
  prediction::BallState state;
  state.p_world = Eigen::Vector3d(0, 0, 2);
  state.v_world = Eigen::Vector3d(4, 0, 3);
  const prediction::PathPoint end = prediction::Predictor().predict(state).final();
  EXPECT_NEAR(doc["final"]["t"].get<double>(), end.t_s, 1e-12);
  EXPECT_NEAR(doc["final"]["p"][0].get<double>(), end.p_world.x(), 1e-12);
  EXPECT_NEAR(doc["final"]["p"][2].get<double>(), 0.0, 1e-9);  // landed on z = 0
  EXPECT_NEAR(doc["final"]["v"][2].get<double>(), end.v_world.z(), 1e-12);
}

TEST(Cli, PredictPathAndStopRules) {
  const CommandResult path = intercept_cli({"predict", "--velocity", "3,1,2", "--until",
                                            "horizon:0.2", "--dt", "0.01", "--path", "--json"});
  ASSERT_EQ(path.exit_code, 0) << path.err;
  const auto doc = nlohmann::json::parse(path.out);
  ASSERT_EQ(doc["path"].size(), 21u);  // t = 0, 0.01, ..., 0.2
  EXPECT_NEAR(doc["path"].back()[0].get<double>(), 0.2, 1e-12);
  EXPECT_EQ(doc["steps"].get<int>(), 20);

  const CommandResult plane =
      intercept_cli({"predict", "--velocity", "5,0,3", "--until", "plane:1,0,0,2", "--json"});
  ASSERT_EQ(plane.exit_code, 0) << plane.err;
  EXPECT_NEAR(nlohmann::json::parse(plane.out)["final"]["p"][0].get<double>(), 2.0, 1e-9);

  const CommandResult text = intercept_cli({"predict", "--path", "--until", "horizon:0.01"});
  ASSERT_EQ(text.exit_code, 0);
  EXPECT_EQ(text.out.rfind("t,x,y,z\n", 0), 0u);
  EXPECT_EQ(count_lines(text.out), 1 + 11 + 1);  // header, 11 points, summary
}

TEST(Cli, PredictIntegratorsAndDragModelsChangeTheAnswer) {
  const auto landing_x = [](const std::vector<std::string>& extra) {
    std::vector<std::string> args = {"predict", "--velocity", "8,0,6", "--json"};
    args.insert(args.end(), extra.begin(), extra.end());
    const CommandResult result = intercept_cli(args);
    EXPECT_EQ(result.exit_code, 0) << result.err;
    return nlohmann::json::parse(result.out)["final"]["p"][0].get<double>();
  };
  const double morrison = landing_x({});
  const double vacuum = landing_x({"--air-density", "0"});
  const double real_ball = landing_x({"--drag", "cd=0.5"});
  const double k = landing_x({"--drag", "k=0.15"});
  EXPECT_LT(morrison, vacuum);
  EXPECT_LT(real_ball, morrison);  // Cd 0.5 > Morrison's ~0.42
  EXPECT_NEAR(landing_x({"--integrator", "rk45"}), morrison, 1e-6);
  EXPECT_NEAR(landing_x({"--integrator", "paper-euler", "--dt", "0.01"}), morrison, 0.05);
  EXPECT_GT(std::abs(k - morrison), 1e-3);
  // Magnus: backspin about -y for a ball flying along +x lifts it: it lands farther.
  EXPECT_GT(landing_x({"--spin", "0,-150,0"}), morrison + 0.05);
}

struct BadFlag {
  std::vector<std::string> args;
  std::string flag;
};

void PrintTo(const BadFlag& bad, std::ostream* out) {
  for (const auto& arg : bad.args) *out << arg << " ";
}

class PredictBadInput : public ::testing::TestWithParam<BadFlag> {};

TEST_P(PredictBadInput, ExitsTwoWithOneErrorLineNamingTheFlag) {
  std::vector<std::string> args = {"predict"};
  args.insert(args.end(), GetParam().args.begin(), GetParam().args.end());
  const CommandResult result = intercept_cli(args);
  EXPECT_EQ(result.exit_code, 2) << result.out;
  EXPECT_EQ(result.err.rfind("error:", 0), 0u) << result.err;
  EXPECT_EQ(count_lines(result.err), 1) << result.err;
  EXPECT_NE(result.err.find(GetParam().flag), std::string::npos) << result.err;
  EXPECT_TRUE(result.out.empty()) << result.out;
}

INSTANTIATE_TEST_SUITE_P(
    Flags, PredictBadInput,
    ::testing::Values(
        BadFlag{{"--position", "1,2"}, "--position"},
        BadFlag{{"--position", "1,2,3,4"}, "--position"},
        BadFlag{{"--position", "a,b,c"}, "--position"},
        BadFlag{{"--velocity", "nan,0,0"}, "--velocity"},
        BadFlag{{"--velocity", "inf,0,0"}, "--velocity"},
        BadFlag{{"--velocity", "1,,2"}, "--velocity"}, BadFlag{{"--spin", "1;2;3"}, "--spin"},
        BadFlag{{"--dt", "-0.001"}, "--dt"}, BadFlag{{"--dt", "0"}, "--dt"},
        BadFlag{{"--mass", "0"}, "--mass"}, BadFlag{{"--mass", "-1"}, "--mass"},
        BadFlag{{"--diameter", "0"}, "--diameter"},
        BadFlag{{"--integrator", "verlet"}, "--integrator"},
        BadFlag{{"--drag", "stokes"}, "--drag"}, BadFlag{{"--drag", "cd=x"}, "--drag"},
        BadFlag{{"--until", "wall"}, "--until"}, BadFlag{{"--until", "plane:0,0,0,1"}, "--until"},
        BadFlag{{"--dt", "1e-9"}, "--dt"}, BadFlag{{"--diameter", "1e200"}, "--diameter"},
        BadFlag{{"--until", "horizon:-1"}, "--until horizon"}, BadFlag{{"--dt", "abc"}, "--dt"}),
    [](const auto& test_info) { return "case" + std::to_string(test_info.index); });

TEST(Cli, AbsurdSpeedIsReportedNotPrintedAsGarbage) {
  const CommandResult result = intercept_cli({"predict", "--velocity", "1e9,0,0", "--json"});
  if (result.exit_code == 0) {
    const auto doc = nlohmann::json::parse(result.out);
    EXPECT_TRUE(std::isfinite(doc["final"]["p"][0].get<double>()));
  } else {
    EXPECT_EQ(result.exit_code, 2);
    EXPECT_EQ(result.err.rfind("error:", 0), 0u) << result.err;
  }
}

}  // namespace
}  // namespace intercept
