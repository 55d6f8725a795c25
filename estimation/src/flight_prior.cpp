#include "intercept/estimation/flight_prior.hpp"

#include <nlohmann/json.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>

#include <algorithm>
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

// The diagonal floors of fit_flight_prior and of the header's mixture.
void add_floors(Eigen::Matrix4d& covariance) {
  covariance(0, 0) = std::max(covariance(0, 0), kKFloorSigma * kKFloorSigma);
  for (int i = 1; i < 4; ++i) {
    covariance(i, i) = std::max(covariance(i, i), kSpinFloorSigma * kSpinFloorSigma);
  }
}

bool positive_finite(double x) { return std::isfinite(x) && x > 0.0; }

// The kernel settings of the header's mixture; `where` prefixes the messages.
void validate_kernel(const Eigen::Vector2d& bandwidth, double background_weight,
                     const std::string& where) {
  if (!positive_finite(bandwidth[0]) || !positive_finite(bandwidth[1])) {
    throw Error(where + "bandwidth must be finite and > 0 [m/s]");
  }
  if (!positive_finite(background_weight)) {
    throw Error(where + "background_weight must be finite and > 0");
  }
}

}  // namespace

double FlightPrior::k_sigma() const { return std::sqrt(covariance(0, 0)); }

Eigen::Vector2d prior_features(const Eigen::Vector3d& v_world) {
  return {v_world.head<2>().norm(), v_world.z()};
}

FlightPrior condition_on_velocity(const FlightPrior& prior, const Eigen::Vector3d& v_world,
                                  const Eigen::Vector4d& background_mean,
                                  const Eigen::Matrix4d& background_covariance) {
  // The Gaussian part only: no sources, no components to copy (this runs at
  // every flight start, and at every solve of a window fit).
  FlightPrior out;
  out.model = prior.model;
  out.mean = prior.mean;
  out.covariance = prior.covariance;
  out.segments = prior.segments;
  out.files = prior.files;
  if (!prior.conditional || !v_world.allFinite()) return out;
  const ConditionalPrior& c = *prior.conditional;
  const Eigen::Vector2d x = prior_features(v_world);
  // Weighted first and second moments about the background mean (stable sums).
  double total = c.background_weight;
  Eigen::Vector4d first = Eigen::Vector4d::Zero();
  Eigen::Matrix4d second = c.background_weight * background_covariance;
  for (const PriorComponent& component : c.components) {
    const Eigen::Vector2d z = (component.features - x).cwiseQuotient(c.bandwidth);
    const double w = std::exp(-0.5 * z.squaredNorm());
    if (!(w > 0.0)) continue;
    const Eigen::Vector4d d = component.parameters - background_mean;
    total += w;
    first += w * d;
    second += w * d * d.transpose();
  }
  const Eigen::Vector4d offset = first / total;
  Eigen::Matrix4d covariance = second / total - offset * offset.transpose();
  covariance = 0.5 * (covariance + covariance.transpose()).eval();
  add_floors(covariance);
  // With a background of weight > 0 the mixture's covariance is positive
  // definite; rounding (a background weight that is tiny against the
  // components') must not make it otherwise.
  if (!offset.allFinite() || !covariance.allFinite() ||
      Eigen::LLT<Eigen::Matrix4d>(covariance).info() != Eigen::Success) {
    return out;
  }
  out.mean = background_mean + offset;
  out.mean[0] = std::max(out.mean[0], 0.0);
  out.covariance = covariance;
  return out;
}

FlightPrior condition_on_velocity(const FlightPrior& prior, const Eigen::Vector3d& v_world,
                                  double k_mean, double k_sigma, double spin_sigma) {
  const Eigen::Vector4d mean(k_mean, 0.0, 0.0, 0.0);
  const Eigen::Vector4d variances(k_sigma * k_sigma, spin_sigma * spin_sigma,
                                  spin_sigma * spin_sigma, spin_sigma * spin_sigma);
  return condition_on_velocity(prior, v_world, mean, variances.asDiagonal().toDenseMatrix());
}

void PriorOptions::validate() const {
  if (!positive_finite(spin_sigma_drag)) {
    throw Error("prior: spin_sigma_drag must be finite and > 0");
  }
  if (!positive_finite(component_max_spin_sigma)) {
    throw Error("prior: component_max_spin_sigma must be finite and > 0");
  }
  validate_kernel(bandwidth, background_weight, "prior: ");
}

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
  if (!conditional) return;
  if (!has_spin()) throw Error("prior: a \"drag\" prior has no conditional part");
  const ConditionalPrior& c = *conditional;
  if (c.components.empty()) throw Error("prior: conditional: no components");
  validate_kernel(c.bandwidth, c.background_weight, "prior: conditional: ");
  for (std::size_t i = 0; i < c.components.size(); ++i) {
    const PriorComponent& component = c.components[i];
    if (!component.features.allFinite() || !component.parameters.allFinite() ||
        !(component.parameters[0] >= 0.0)) {
      throw Error("prior: conditional: component " + std::to_string(i) +
                  " must be finite with k >= 0");
    }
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
                             const PriorOptions& options) {
  if (model != "drag" && model != "drag-magnus") {
    throw Error("prior: model must be \"drag\" or \"drag-magnus\", got \"" + model + "\"");
  }
  if (samples.size() < 2) {
    throw Error("prior: needs at least 2 fitted segments, got " + std::to_string(samples.size()));
  }
  options.validate();
  const double spin_sigma_drag = options.spin_sigma_drag;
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
  add_floors(covariance);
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
  if (model == "drag-magnus" && options.conditional) {
    ConditionalPrior conditional;
    conditional.bandwidth = options.bandwidth;
    conditional.background_weight = options.background_weight;
    for (const PriorSample& s : samples) {
      if (!(s.spin_side_sigma <= options.component_max_spin_sigma &&
            s.spin_up_sigma <= options.component_max_spin_sigma)) {
        continue;
      }
      PriorComponent component;
      component.features = prior_features(s.v_world);
      component.parameters = to_parameters(s);
      component.parameters[0] = std::max(component.parameters[0], 0.0);
      if (component.features.allFinite() && component.parameters.allFinite()) {
        conditional.components.push_back(component);
      }
    }
    if (!conditional.components.empty()) prior.conditional = std::move(conditional);
  }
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
  if (prior.conditional) {
    const ConditionalPrior& c = *prior.conditional;
    Json conditional;
    conditional["features"] = {"speed_horizontal", "velocity_up"};
    conditional["bandwidth"] = {c.bandwidth[0], c.bandwidth[1]};
    conditional["background_weight"] = c.background_weight;
    Json components = Json::array();
    for (const PriorComponent& component : c.components) {
      components.push_back({component.features[0], component.features[1], component.parameters[0],
                            component.parameters[1], component.parameters[2],
                            component.parameters[3]});
    }
    conditional["components"] = components;
    j["conditional"] = conditional;
  }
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
  if (const auto it = j.find("conditional"); it != j.end()) {
    const Json& c = *it;
    if (!c.is_object()) throw Error(where + "\"conditional\" must be an object");
    const auto c_field = [&](const char* key) -> const Json& {
      const auto f = c.find(key);
      if (f == c.end()) throw Error(where + "\"conditional\" lacks \"" + key + "\"");
      return *f;
    };
    if (c_field("features") != Json({"speed_horizontal", "velocity_up"})) {
      throw Error(where +
                  "\"conditional\".\"features\" must be [\"speed_horizontal\", \"velocity_up\"]");
    }
    ConditionalPrior conditional;
    const Json& bandwidth = c_field("bandwidth");
    if (!bandwidth.is_array() || bandwidth.size() != 2) {
      throw Error(where + "\"conditional\".\"bandwidth\" must hold 2 numbers");
    }
    for (int i = 0; i < 2; ++i) conditional.bandwidth[i] = number(bandwidth[i], "bandwidth");
    conditional.background_weight = number(c_field("background_weight"), "background_weight");
    const Json& components = c_field("components");
    if (!components.is_array()) {
      throw Error(where + "\"conditional\".\"components\" must be an array");
    }
    for (const Json& row : components) {
      if (!row.is_array() || row.size() != 6) {
        throw Error(where + "\"conditional\".\"components\" must be rows of 6 numbers");
      }
      PriorComponent component;
      for (int i = 0; i < 2; ++i) component.features[i] = number(row[i], "a component");
      for (int i = 0; i < 4; ++i) component.parameters[i] = number(row[2 + i], "a component");
      conditional.components.push_back(component);
    }
    prior.conditional = std::move(conditional);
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
