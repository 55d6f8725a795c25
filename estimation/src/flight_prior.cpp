#include "intercept/estimation/flight_prior.hpp"

#include <nlohmann/json.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>

#include <cmath>
#include <fstream>
#include <sstream>

#include "intercept/prediction/error.hpp"

namespace intercept::estimation {
namespace {

using Json = nlohmann::json;

constexpr double kKFloorSigma = 1e-3;    // [1/m]
constexpr double kSpinFloorSigma = 1.0;  // [rad/s]

Eigen::Vector4d to_parameters(const PriorSample& sample) {
  Eigen::Vector4d y;
  y[0] = sample.k;
  y.tail<3>() = velocity_frame(sample.v_world).transpose() * sample.spin_world;
  return y;
}

}  // namespace

double FlightPrior::k_sigma() const { return std::sqrt(covariance(0, 0)); }

void FlightPrior::validate() const {
  if (model != "drag" && model != "drag-magnus") {
    throw Error("prior: model must be \"drag\" or \"drag-magnus\", got \"" + model + "\"");
  }
  if (!mean.allFinite()) throw Error("prior: mean must be finite");
  if (!(mean[0] >= 0.0)) {
    std::ostringstream msg;
    msg << "prior: the mean of k must be >= 0 [1/m], got " << mean[0];
    throw Error(msg.str());
  }
  if (!covariance.allFinite() || !((covariance - covariance.transpose()).cwiseAbs().maxCoeff() <=
                                   1e-9 * covariance.cwiseAbs().maxCoeff())) {
    throw Error("prior: covariance must be finite and symmetric");
  }
  if (Eigen::LLT<Eigen::Matrix4d>(covariance).info() != Eigen::Success) {
    throw Error("prior: covariance must be positive definite");
  }
}

Eigen::Matrix3d velocity_frame(const Eigen::Vector3d& v_world) {
  const double speed = v_world.norm();
  if (!(speed > 0.0) || !std::isfinite(speed)) return Eigen::Matrix3d::Identity();
  const Eigen::Vector3d e_v = v_world / speed;
  Eigen::Vector3d side = Eigen::Vector3d::UnitZ().cross(e_v);
  const double side_norm = side.norm();
  side = side_norm < 1e-9 ? Eigen::Vector3d::UnitY().eval() : (side / side_norm).eval();
  // For a vertical v, e_side = y is perpendicular to e_v; e_up completes the frame.
  Eigen::Matrix3d V;
  V.col(0) = e_v;
  V.col(1) = side;
  V.col(2) = e_v.cross(side);
  return V;
}

WorldSpinPrior spin_prior_in_world(const FlightPrior& prior, const Eigen::Vector3d& v_world) {
  const Eigen::Matrix3d V = velocity_frame(v_world);
  WorldSpinPrior world;
  world.mean = V * prior.mean.tail<3>();
  world.covariance = V * prior.covariance.bottomRightCorner<3, 3>() * V.transpose();
  world.covariance = 0.5 * (world.covariance + world.covariance.transpose()).eval();
  world.k_cross = prior.covariance.block<1, 3>(0, 1) * V.transpose();
  return world;
}

FlightPrior fit_flight_prior(std::span<const PriorSample> samples, const std::string& model,
                             double spin_sigma_drag) {
  if (model != "drag" && model != "drag-magnus") {
    throw Error("prior: model must be \"drag\" or \"drag-magnus\", got \"" + model + "\"");
  }
  if (samples.size() < 2) {
    throw Error("prior: needs at least 2 fitted segments, got " + std::to_string(samples.size()));
  }
  if (!(std::isfinite(spin_sigma_drag) && spin_sigma_drag > 0.0)) {
    throw Error("prior: spin_sigma_drag must be finite and > 0");
  }
  Eigen::Vector4d mean = Eigen::Vector4d::Zero();
  for (const PriorSample& s : samples) mean += to_parameters(s);
  mean /= static_cast<double>(samples.size());
  Eigen::Matrix4d covariance = Eigen::Matrix4d::Zero();
  for (const PriorSample& s : samples) {
    const Eigen::Vector4d d = to_parameters(s) - mean;
    covariance += d * d.transpose();
  }
  covariance /= static_cast<double>(samples.size() - 1);
  FlightPrior prior;
  prior.model = model;
  if (model == "drag") {
    mean.tail<3>().setZero();
    covariance.bottomRows<3>().setZero();
    covariance.rightCols<3>().setZero();
    covariance.bottomRightCorner<3, 3>().diagonal().setConstant(spin_sigma_drag * spin_sigma_drag);
  }
  covariance(0, 0) = std::max(covariance(0, 0), kKFloorSigma * kKFloorSigma);
  for (int i = 1; i < 4; ++i) {
    covariance(i, i) = std::max(covariance(i, i), kSpinFloorSigma * kSpinFloorSigma);
  }
  prior.mean = mean;
  prior.mean[0] = std::max(prior.mean[0], 0.0);
  prior.covariance = 0.5 * (covariance + covariance.transpose());
  // Identical or collinear segments: lift the spectrum so the prior factors.
  for (int attempt = 0;
       attempt < 8 && Eigen::LLT<Eigen::Matrix4d>(prior.covariance).info() != Eigen::Success;
       ++attempt) {
    prior.covariance.diagonal() *= 1.0 + 1e-6 * std::pow(10.0, attempt);
  }
  prior.segments = samples.size();
  prior.validate();
  return prior;
}

std::string to_json(const FlightPrior& prior) {
  Json j;
  j["model"] = prior.model;
  j["frame"] = "velocity";
  j["parameters"] = {"k", "spin_v", "spin_side", "spin_up"};
  j["mean"] = {prior.mean[0], prior.mean[1], prior.mean[2], prior.mean[3]};
  Json rows = Json::array();
  for (int r = 0; r < 4; ++r) {
    rows.push_back({prior.covariance(r, 0), prior.covariance(r, 1), prior.covariance(r, 2),
                    prior.covariance(r, 3)});
  }
  j["covariance"] = rows;
  j["segments"] = prior.segments;
  j["files"] = prior.files;
  j["sources"] = prior.sources;
  return j.dump(2) + "\n";
}

FlightPrior flight_prior_from_json(const std::string& text, const std::string& source) {
  const Json j = Json::parse(text, nullptr, /*allow_exceptions=*/false);
  const std::string where = source + ": ";
  if (j.is_discarded() || !j.is_object()) throw Error(where + "not a JSON object");
  const auto field = [&](const char* key) -> const Json& {
    const auto it = j.find(key);
    if (it == j.end()) throw Error(where + "prior lacks \"" + key + "\"");
    return *it;
  };
  FlightPrior prior;
  const Json& model = field("model");
  if (!model.is_string()) throw Error(where + "\"model\" must be a string");
  prior.model = model.get<std::string>();
  const Json& frame = field("frame");
  if (frame != "velocity") throw Error(where + "\"frame\" must be \"velocity\"");
  const Json& parameters = field("parameters");
  if (parameters != Json({"k", "spin_v", "spin_side", "spin_up"})) {
    throw Error(where + "\"parameters\" must be [\"k\", \"spin_v\", \"spin_side\", \"spin_up\"]");
  }
  const auto number = [&](const Json& value, const std::string& what) {
    if (!value.is_number()) throw Error(where + what + " must be a number");
    return value.get<double>();
  };
  const Json& mean = field("mean");
  if (!mean.is_array() || mean.size() != 4) throw Error(where + "\"mean\" must hold 4 numbers");
  for (int i = 0; i < 4; ++i) prior.mean[i] = number(mean[i], "mean[" + std::to_string(i) + "]");
  const Json& covariance = field("covariance");
  if (!covariance.is_array() || covariance.size() != 4) {
    throw Error(where + "\"covariance\" must be 4 rows of 4 numbers");
  }
  for (int r = 0; r < 4; ++r) {
    if (!covariance[r].is_array() || covariance[r].size() != 4) {
      throw Error(where + "\"covariance\" must be 4 rows of 4 numbers");
    }
    for (int c = 0; c < 4; ++c) {
      prior.covariance(r, c) = number(
          covariance[r][c], "covariance[" + std::to_string(r) + "][" + std::to_string(c) + "]");
    }
  }
  const auto count = [&](const char* key) -> std::size_t {
    const auto it = j.find(key);
    if (it == j.end()) return 0;
    if (!it->is_number_unsigned()) throw Error(where + "\"" + key + "\" must be a count");
    return it->get<std::size_t>();
  };
  prior.segments = count("segments");
  prior.files = count("files");
  if (const auto it = j.find("sources"); it != j.end() && it->is_array()) {
    for (const Json& s : *it) {
      if (s.is_string()) prior.sources.push_back(s.get<std::string>());
    }
  }
  try {
    prior.validate();
  } catch (const Error& e) {
    throw Error(where + e.what());
  }
  return prior;
}

FlightPrior read_flight_prior(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open the prior file");
  std::ostringstream text;
  text << in.rdbuf();
  return flight_prior_from_json(text.str(), path);
}

void write_flight_prior(const std::string& path, const FlightPrior& prior) {
  prior.validate();
  std::ofstream out(path);
  if (!out) throw Error(path + ": cannot write the prior file");
  out << to_json(prior);
  if (!out) throw Error(path + ": writing the prior failed");
}

}  // namespace intercept::estimation
