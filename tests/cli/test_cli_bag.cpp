// `intercept bag` and `scenario --bag` in both builds: with the ROS module a missing bag exits 2
// naming the file; without it (INTERCEPT_WITH_ROS=OFF, the sanitizer tree) both exit 2 with
// "built without ROS (INTERCEPT_WITH_ROS=OFF)". The reader itself: tests/ros.

#include <gtest/gtest.h>

#include <string>

#include "intercept/testing/run_command.hpp"

namespace intercept {
namespace {

TEST(CliBag, ExitsTwoWithAClearMessageWithOrWithoutTheRosModule) {
  const std::string dir = testing::make_temp_dir("intercept_cli_bag");
  const auto bag = testing::run_command(INTERCEPT_CLI,
                                        {"bag", dir + "/missing.bag", "--out", dir + "/track.csv"});
  EXPECT_EQ(bag.exit_code, 2);
  EXPECT_EQ(bag.err.rfind("error:", 0), 0u) << bag.err;
  const auto scenario = testing::run_command(
      INTERCEPT_CLI, {"scenario", "A", "--bag", dir + "/a.bag", "--mode", "measurement"});
  EXPECT_EQ(scenario.exit_code, 2);
#ifdef INTERCEPT_HAS_ROS
  EXPECT_NE(bag.err.find("missing.bag: cannot read the bag"), std::string::npos) << bag.err;
  EXPECT_NE(scenario.err.find("--bag: needs the rendered camera"), std::string::npos)
      << scenario.err;
#else
  EXPECT_NE(bag.err.find("built without ROS (INTERCEPT_WITH_ROS=OFF)"), std::string::npos)
      << bag.err;
  EXPECT_NE(scenario.err.find("built without ROS (INTERCEPT_WITH_ROS=OFF)"), std::string::npos)
      << scenario.err;
#endif
}

}  // namespace
}  // namespace intercept
