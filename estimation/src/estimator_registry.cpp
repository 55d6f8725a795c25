#include "intercept/estimation/estimator_registry.hpp"

#include <algorithm>
#include <utility>

#include "estimator_factories.hpp"
#include "flight_recovery.hpp"
#include "intercept/prediction/error.hpp"

namespace intercept::estimation {
namespace {

using Factory = std::unique_ptr<Estimator> (*)(const EstimatorConfig&);

// Name -> factory, in the order comparisons show them. Add new estimators here.
const std::vector<std::pair<std::string, Factory>>& registry() {
  static const std::vector<std::pair<std::string, Factory>> entries = {
      {"paper-queue", &detail::make_paper_queue},
      {"ekf-ballistic", &detail::make_ekf_ballistic},
      {"ekf-drag", &detail::make_ekf_drag},
      {"ekf-drag-k", &detail::make_ekf_drag_k},
      {"ekf-drag-magnus", &detail::make_ekf_drag_magnus},
      {"ukf-drag", &detail::make_ukf_drag},
      {"ceres-drag", &detail::make_ceres_drag},
      {"ceres-drag-magnus", &detail::make_ceres_drag_magnus},
      {"smoother", &detail::make_smoother},
      {"smoother-magnus", &detail::make_smoother_magnus},
  };
  return entries;
}

}  // namespace

std::unique_ptr<Estimator> make_estimator(const std::string& name, const EstimatorConfig& config) {
  for (const auto& [entry_name, factory] : registry()) {
    if (entry_name == name) {
      config.validate();
      return std::make_unique<detail::RecoveringEstimator>(factory(config), config);
    }
  }
  std::string known;
  for (const auto& entry : registry()) known += (known.empty() ? "" : ", ") + entry.first;
  throw Error("unknown estimator '" + name + "' (known: " + known + ")");
}

std::vector<std::string> estimator_names() {
  std::vector<std::string> names;
  for (const auto& entry : registry()) names.push_back(entry.first);
  return names;
}

bool uses_flight_prior(const std::string& name) {
  return make_estimator(name, EstimatorConfig{})->uses_flight_prior();
}

}  // namespace intercept::estimation
