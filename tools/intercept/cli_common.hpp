#pragma once
// Shared pieces of the `intercept` command-line tool: the command registry,
// strict parsing of vector flags, and JSON helpers.

#include <CLI/CLI.hpp>
#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <functional>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "intercept/estimation/evaluation.hpp"
#include "intercept/estimation/flight_prior.hpp"
#include "intercept/estimation/segmentation.hpp"
#include "intercept/prediction/predictor.hpp"

namespace intercept::detection {
struct Detection;
}  // namespace intercept::detection

namespace intercept::cli {

/// A subcommand: its CLI11 app (options bound) and what runs it. run(os) writes
/// the command's stream output (every --json document) to `os` and returns the
/// exit code; bad input is reported by throwing intercept::Error (exit 2).
/// Text tables printed with printf and the notes on stderr do not go to `os`.
struct Command {
  CLI::App* app = nullptr;
  std::function<int(std::ostream&)> run;
};

/// Parses argv (argv[0] is the program name) and runs the chosen command;
/// returns the exit code (0, 1 or 2, see cli_app.cpp). Never throws.
int run(int argc, const char* const* argv);
/// The same, the command's stream output (help, --json documents) to `out` and the
/// "error: ..." line of a failure to `err`. Reentrant: the Python package runs
/// commands from several threads at once through this overload.
int run(int argc, const char* const* argv, std::ostream& out, std::ostream& err);

// One function per command, each in its own cmd_*.cpp.
Command add_list_command(CLI::App& root);
Command add_predict_command(CLI::App& root);
Command add_fit_command(CLI::App& root);
Command add_evaluate_command(CLI::App& root);
Command add_detect_command(CLI::App& root);
Command add_scenario_command(CLI::App& root);
Command add_compare_command(CLI::App& root);
Command add_merge_command(CLI::App& root);
Command add_study_command(CLI::App& root);
Command add_bag_command(CLI::App& root);  ///< cmd_bag.cpp (needs the ROS module)

/// "X,Y,Z" with exactly `count` finite numbers; throws intercept::Error naming `flag`.
std::vector<double> parse_numbers(const std::string& text, std::size_t count,
                                  const std::string& flag);
Eigen::Vector3d parse_vector3(const std::string& text, const std::string& flag);
/// "all" -> `all`; else the comma-separated names (none empty; throws intercept::Error naming
/// `flag`).
std::vector<std::string> split_names(const std::string& text, const std::string& flag,
                                     const std::vector<std::string>& all);

/// Throws intercept::Error("<flag>: must be finite and > 0, got <value>") unless it is.
void require_positive(double value, const std::string& flag);

/// The options `fit` and `evaluate` share for reading and splitting track files.
struct TrackInputArgs {
  std::string up = "z";
  /// Per-axis position sigma [m] for files without sx,sy,sz.
  double sigma = estimation::EvaluationOptions{}.default_sigma_m;
  /// A longer time gap [s] ends a segment.
  double max_gap = estimation::SegmentationOptions{}.max_gap_s;
  bool skip_bad_rows = false;
  /// Multiplies the time column (estimation::ReadOptions::time_scale).
  double time_scale = 1.0;
};
/// Adds --up, --sigma, --max-gap, --skip-bad-rows and --time-scale bound to `args`.
void add_track_input_options(CLI::App* app, TrackInputArgs& args);
/// Throws intercept::Error naming --sigma, --max-gap or --time-scale unless they are finite and
/// > 0.
void validate_track_input(const TrackInputArgs& args);
/// The reader options of --up, --skip-bad-rows and --time-scale.
estimation::ReadOptions make_read_options(const TrackInputArgs& args);

/// A CLI11 check for options parsed into unsigned integers (--seed): CLI11 turns
/// "-1" into 2^64 - 1 silently; this refuses anything but decimal digits that
/// fit in 64 bits, so the error names the option (exit 2).
CLI::Validator unsigned_integer();

/// --prior PRIOR.json: nothing for an empty path; else the prior read and
/// validated (read_flight_prior: intercept::Error naming the file, exit 2), with
/// one note on stderr per chosen estimator of the registry that ignores it
/// (!uses_flight_prior; "oracle", not in the registry, gets none).
std::optional<estimation::FlightPrior> read_prior_option(const std::string& path,
                                                         const std::vector<std::string>& names);

/// The options of `predict` (defaults: the paper's ball and air, ARCHITECTURE.md).
struct PredictArgs {
  std::string position = "0,0,2";
  std::string velocity = "4,0,3";
  std::string spin = "0,0,0";
  std::string integrator = "rk4";
  double dt = 1e-3;
  std::string drag = "morrison";
  std::string until = "ground";
  double mass = prediction::BallParameters{}.mass_kg;
  double diameter = prediction::BallParameters{}.diameter_m;
  double air_density = prediction::AirParameters{}.density_kg_m3;
  double viscosity = prediction::AirParameters{}.kinematic_viscosity_m2_s;
  double gravity = prediction::AirParameters{}.gravity_m_s2;
  double magnus = 1.0;
  double tolerance = 1e-9;
  double max_horizon = 10.0;
  bool max_horizon_given = false;
  bool path = false;
  bool json = false;
};
/// The predictor `predict` runs for these options (position, velocity, spin, path
/// and json aside); throws intercept::Error naming the flag of a bad value.
prediction::Predictor make_predictor(const PredictArgs& args);

/// One entry of `detect --json`'s "detections" without its "file": found, status,
/// centroid, center (camera frame [m], null when not found), points, confidence.
nlohmann::json detection_to_json(const detection::Detection& detection);

nlohmann::json to_json(const Eigen::Vector3d& v);
nlohmann::json to_json(const Eigen::MatrixXd& m);  ///< row-major nested arrays

}  // namespace intercept::cli
