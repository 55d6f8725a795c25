// Issue 16 on `intercept fit` and `evaluate`: several files, the plausibility
// flag ("ballistic") on every segment, --prior-out, and evaluate leaving
// non-ballistic segments out.

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "intercept/estimation/flight_prior.hpp"
#include "intercept/testing/run_command.hpp"
#include "intercept/testing/synthetic_track.hpp"

namespace intercept {
namespace {

namespace fs = std::filesystem;
using testing::CommandResult;

CommandResult intercept_cli(const std::vector<std::string>& args) {
  return testing::run_command(INTERCEPT_CLI, args);
}

class CliFit : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing::make_temp_dir("intercept-cli-fit"); }
  void TearDown() override { fs::remove_all(dir_); }

  std::string write_measurements(const std::string& name,
                                 const std::vector<estimation::Measurement>& ms) const {
    const std::string file = (fs::path(dir_) / name).string();
    testing::write_measurements(file, ms);
    return file;
  }
  // A synthetic flight (2 mm noise, 200 Hz, 0.6 s) with drag k and spin.
  std::string flight(const std::string& name, double k, const Eigen::Vector3d& spin,
                     const Eigen::Vector3d& v0, std::uint32_t seed) const {
    testing::SyntheticTrackOptions options;
    options.truth.drag = prediction::DragModel::direct_k(k);
    options.spin_world = spin;
    options.v0_world = v0;
    options.duration_s = 0.6;
    options.seed = seed;
    return write_measurements(name, testing::make_synthetic_track(options).measurements);
  }
  // A ball rolling at 1 m/s, z constant, 2 mm noise, 180 Hz, 1 s.
  std::string rolling_ball() const {
    std::mt19937 rng(11);
    std::normal_distribution<double> noise(0.0, 0.002);
    std::vector<estimation::Measurement> ms;
    for (int i = 0; i <= 180; ++i) {
      estimation::Measurement m;
      m.t_s = i / 180.0;
      m.p_world =
          Eigen::Vector3d(m.t_s, 0.3, 0.76) + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
      ms.push_back(m);
    }
    return write_measurements("rolling.csv", ms);
  }

  std::string dir_;
};

TEST_F(CliFit, OneFilePrintsOneObjectSeveralPrintFiles) {
  const std::string a = flight("a.csv", 0.15, Eigen::Vector3d::Zero(), {4.0, 1.0, 3.0}, 1);
  const std::string b = flight("b.csv", 0.15, Eigen::Vector3d::Zero(), {3.0, -1.0, 3.5}, 2);
  const CommandResult one = intercept_cli({"fit", a, "--json"});
  ASSERT_EQ(one.exit_code, 0) << one.err;
  const nlohmann::json single = nlohmann::json::parse(one.out);
  EXPECT_EQ(single["track"], a);
  ASSERT_EQ(single["segments"].size(), 1u);
  EXPECT_TRUE(single["segments"][0]["ballistic"].get<bool>());
  EXPECT_FALSE(single["segments"][0].contains("reason"));
  EXPECT_FALSE(single.contains("files"));

  const CommandResult two = intercept_cli({"fit", a, b, "--json"});
  ASSERT_EQ(two.exit_code, 0) << two.err;
  const nlohmann::json doc = nlohmann::json::parse(two.out);
  ASSERT_EQ(doc.size(), 1u);
  ASSERT_EQ(doc["files"].size(), 2u);
  EXPECT_EQ(doc["files"][0], single);  // the same object, per file
  EXPECT_EQ(doc["files"][1]["track"], b);
  EXPECT_EQ(doc["files"][1]["segments"].size(), 1u);

  // Text mode: one table per file.
  const CommandResult text = intercept_cli({"fit", a, b});
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_NE(text.out.find("track " + a), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("track " + b), std::string::npos) << text.out;
}

TEST_F(CliFit, ARollingBallIsNotBallisticWithEitherModel) {
  const std::string file = rolling_ball();
  for (const char* model : {"drag", "drag-magnus"}) {
    SCOPED_TRACE(model);
    const CommandResult r = intercept_cli({"fit", file, "--model", model, "--json"});
    ASSERT_EQ(r.exit_code, 0) << r.err;  // documented: flagged, not an error
    const nlohmann::json doc = nlohmann::json::parse(r.out);
    ASSERT_FALSE(doc["segments"].empty()) << r.out;
    for (const nlohmann::json& s : doc["segments"]) {
      EXPECT_FALSE(s["ballistic"].get<bool>()) << s.dump();
      EXPECT_FALSE(s["reason"].get<std::string>().empty());
    }
    EXPECT_NE(r.err.find("not a free flight"), std::string::npos) << r.err;
  }
  // evaluate leaves it out and says so
  const CommandResult e = intercept_cli({"evaluate", file, "--estimator", "ekf-drag", "--observe",
                                         "0.1", "--horizon", "0.15", "--json"});
  ASSERT_EQ(e.exit_code, 0) << e.err;
  const nlohmann::json doc = nlohmann::json::parse(e.out);
  EXPECT_GE(doc["non_ballistic_segments"].get<int>(), 1) << e.out;
  EXPECT_EQ(doc["results"][0]["segments"].get<int>(), 0) << e.out;
}

TEST_F(CliFit, EvaluateKeepsBallisticSegments) {
  const std::string a = flight("a.csv", 0.15, Eigen::Vector3d::Zero(), {4.0, 1.0, 3.0}, 1);
  const CommandResult e = intercept_cli({"evaluate", a, "--estimator", "ekf-drag", "--observe",
                                         "0.1", "--horizon", "0.15", "--json"});
  ASSERT_EQ(e.exit_code, 0) << e.err;
  const nlohmann::json doc = nlohmann::json::parse(e.out);
  EXPECT_EQ(doc["non_ballistic_segments"].get<int>(), 0);
  EXPECT_EQ(doc["results"][0]["segments"].get<int>(), 1);
}

TEST_F(CliFit, PriorOutPoolsTheFilesAndRoundTrips) {
  // GIVEN two synthetic tracks with k = 0.15 1/m and 60 rad/s of side spin (about z)
  // and of topspin, different directions of flight
  const Eigen::Vector3d spin_a(0.0, 0.0, 60.0), spin_b(-15.0, 60.0, 0.0);
  const std::string a = flight("a.csv", 0.15, spin_a, {4.0, 1.0, 3.0}, 3);
  const std::string b = flight("b.csv", 0.15, spin_b, {4.0, 1.0, 3.0}, 4);
  const std::string prior_path = (fs::path(dir_) / "prior.json").string();
  // WHEN fitted with drag-magnus into a prior
  const CommandResult r =
      intercept_cli({"fit", a, b, "--model", "drag-magnus", "--prior-out", prior_path, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json doc = nlohmann::json::parse(r.out);
  // THEN the prior holds both segments, k near 0.15, and each segment's spin
  // (perpendicular to v, the observable part) near its truth
  const estimation::FlightPrior prior = estimation::read_flight_prior(prior_path);
  EXPECT_EQ(prior.model, "drag-magnus");
  EXPECT_EQ(prior.segments, 2u);
  EXPECT_EQ(prior.files, 2u);
  EXPECT_EQ(prior.sources, (std::vector<std::string>{a, b}));
  EXPECT_NEAR(prior.k_mean(), 0.15, 0.03);
  // The mean spin in the velocity frame is the mean of the two fits' spins in their frames.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int f = 0; f < 2; ++f) {
    const nlohmann::json& s = doc["files"][f]["segments"][0];
    const Eigen::Vector3d v(s["v0"][0], s["v0"][1], s["v0"][2]);
    const Eigen::Vector3d w(s["spin"][0], s["spin"][1], s["spin"][2]);
    const Eigen::Vector3d truth = f == 0 ? spin_a : spin_b;
    const Eigen::Vector3d u = v.normalized();
    EXPECT_LT(((w - w.dot(u) * u) - (truth - truth.dot(u) * u)).norm(), 15.0) << w.transpose();
    mean += estimation::velocity_frame(v).transpose() * w / 2.0;
  }
  EXPECT_LT((prior.mean.tail<3>() - mean).norm(), 1e-6);
  // AND its conditional part keeps both (well-determined) segments as components,
  // at the features of their fitted start velocities
  ASSERT_TRUE(prior.conditional.has_value());
  ASSERT_EQ(prior.conditional->components.size(), 2u);
  for (int f = 0; f < 2; ++f) {
    const nlohmann::json& s = doc["files"][f]["segments"][0];
    const Eigen::Vector3d v(s["v0"][0], s["v0"][1], s["v0"][2]);
    EXPECT_LT((prior.conditional->components[f].features - estimation::prior_features(v)).norm(),
              1e-9);
  }
  // AND it round-trips through read_flight_prior's JSON
  const estimation::FlightPrior again =
      estimation::flight_prior_from_json(estimation::to_json(prior), "again");
  EXPECT_LT((again.mean - prior.mean).norm(), 1e-12);
  EXPECT_LT((again.covariance - prior.covariance).norm(), 1e-12);
  EXPECT_EQ(again.segments, prior.segments);
  ASSERT_TRUE(again.conditional.has_value());
  EXPECT_EQ(again.conditional->components.size(), 2u);

  // With --model drag (on spinless flights: the drag model does not explain 60 rad/s at
  // the noise level, so those are not ballistic under it) the spin part is the default
  // spin sigma (flight_prior.hpp).
  const std::string c = flight("c.csv", 0.15, Eigen::Vector3d::Zero(), {4.0, 1.0, 3.0}, 5);
  const std::string e = flight("e.csv", 0.15, Eigen::Vector3d::Zero(), {3.0, -1.0, 3.5}, 6);
  const CommandResult d = intercept_cli({"fit", c, e, "--prior-out", prior_path});
  ASSERT_EQ(d.exit_code, 0) << d.err;
  const estimation::FlightPrior drag = estimation::read_flight_prior(prior_path);
  EXPECT_EQ(drag.model, "drag");
  EXPECT_EQ(drag.segments, 2u);
  EXPECT_NEAR(drag.k_mean(), 0.15, 0.03);
  EXPECT_NEAR(std::sqrt(drag.covariance(1, 1)), 300.0, 1e-9);
  EXPECT_EQ(drag.mean.tail<3>().norm(), 0.0);
  EXPECT_FALSE(drag.conditional.has_value());
}

TEST_F(CliFit, PriorOutNeedsTwoBallisticSegments) {
  const std::string file = rolling_ball();
  const CommandResult r = intercept_cli(
      {"fit", file, "--prior-out", (fs::path(dir_) / "prior.json").string(), "--json"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("error: --prior-out"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace intercept
