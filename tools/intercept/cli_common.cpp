#include "cli_common.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <iostream>
#include <sstream>

#include "intercept/estimation/estimator_registry.hpp"
#include "intercept/prediction/error.hpp"

namespace intercept::cli {

std::vector<double> parse_numbers(const std::string& text, std::size_t count,
                                  const std::string& flag) {
  std::vector<double> values;
  std::size_t start = 0;
  while (true) {
    const std::size_t end = text.find(',', start);
    const std::string item = text.substr(start, end == std::string::npos ? end : end - start);
    double value = 0.0;
    const auto result = std::from_chars(item.data(), item.data() + item.size(), value);
    if (item.empty() || result.ec != std::errc() || result.ptr != item.data() + item.size() ||
        !std::isfinite(value)) {
      std::ostringstream msg;
      msg << flag << ": expected " << count << " comma-separated finite numbers, got '" << text
          << "'";
      throw Error(msg.str());
    }
    values.push_back(value);
    if (end == std::string::npos) break;
    start = end + 1;
  }
  if (values.size() != count) {
    std::ostringstream msg;
    msg << flag << ": expected " << count << " comma-separated finite numbers, got "
        << values.size() << " in '" << text << "'";
    throw Error(msg.str());
  }
  return values;
}

Eigen::Vector3d parse_vector3(const std::string& text, const std::string& flag) {
  const std::vector<double> v = parse_numbers(text, 3, flag);
  return {v[0], v[1], v[2]};
}

void require_positive(double value, const std::string& flag) {
  if (!(std::isfinite(value) && value > 0.0)) {
    std::ostringstream msg;
    msg << flag << ": must be finite and > 0, got " << value;
    throw Error(msg.str());
  }
}

void add_track_input_options(CLI::App* app, TrackInputArgs& args) {
  app->add_option("--up", args.up, "Up axis of the files: z, or y (rotated: (x,y,z) -> (x,-z,y))")
      ->check(CLI::IsMember({"z", "y"}))
      ->capture_default_str();
  app->add_option("--sigma", args.sigma,
                  "Position sigma [m] per axis (measurement R) for files without sx,sy,sz")
      ->capture_default_str();
  app->add_option("--max-gap", args.max_gap, "A longer time gap [s] ends a segment")
      ->capture_default_str();
  app->add_flag("--skip-bad-rows", args.skip_bad_rows,
                "Skip malformed rows (reported on stderr) instead of failing");
  app->add_option("--time-scale", args.time_scale,
                  "Multiplies the time column (1e-3 for milliseconds, 1e-9 for nanoseconds); a "
                  "median sample period outside [0.1 ms, 1 s] or a 95th-percentile speed above "
                  "100 m/s is an error")
      ->capture_default_str();
}

void validate_track_input(const TrackInputArgs& args) {
  require_positive(args.sigma, "--sigma");
  require_positive(args.max_gap, "--max-gap");
  require_positive(args.time_scale, "--time-scale");
}

estimation::ReadOptions make_read_options(const TrackInputArgs& args) {
  estimation::ReadOptions options;
  options.up = estimation::parse_up_axis(args.up);
  options.skip_bad_rows = args.skip_bad_rows;
  options.time_scale = args.time_scale;
  return options;
}

std::optional<estimation::FlightPrior> read_prior_option(const std::string& path,
                                                         const std::vector<std::string>& names) {
  if (path.empty()) return std::nullopt;
  estimation::FlightPrior prior = estimation::read_flight_prior(path);
  const std::vector<std::string> registry = estimation::estimator_names();
  for (const std::string& name : names) {
    if (std::find(registry.begin(), registry.end(), name) == registry.end()) continue;
    if (!estimation::uses_flight_prior(name)) {
      std::cerr << "note: " << name << " ignores --prior (no k or spin in its model)\n";
    }
  }
  return prior;
}

CLI::Validator unsigned_integer() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        std::uint64_t value = 0;
        const auto result = std::from_chars(text.data(), text.data() + text.size(), value);
        if (text.empty() || text.find_first_not_of("0123456789") != std::string::npos ||
            result.ec != std::errc() || result.ptr != text.data() + text.size()) {
          return "must be an integer in [0, 2^64 - 1], got '" + text + "'";
        }
        return "";
      },
      "UINT64");
}

nlohmann::json to_json(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

nlohmann::json to_json(const Eigen::MatrixXd& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    nlohmann::json row = nlohmann::json::array();
    for (Eigen::Index c = 0; c < m.cols(); ++c) row.push_back(m(r, c));
    rows.push_back(row);
  }
  return rows;
}

std::vector<std::string> split_names(const std::string& text, const std::string& flag,
                                     const std::vector<std::string>& all) {
  if (text == "all") return all;
  std::vector<std::string> names;
  std::size_t start = 0;
  while (true) {
    const std::size_t end = text.find(',', start);
    const std::string name = text.substr(start, end == std::string::npos ? end : end - start);
    if (name.empty()) throw Error(flag + ": empty name in '" + text + "'");
    names.push_back(name);
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return names;
}

}  // namespace intercept::cli
