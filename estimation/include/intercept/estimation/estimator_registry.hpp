#pragma once
// Build any estimator by its name (the names scripts and notebooks rely on,
// ARCHITECTURE.md): paper-queue, ekf-ballistic, ekf-drag, ekf-drag-k,
// ukf-drag, ceres-drag, ceres-drag-magnus, smoother.

#include <memory>
#include <string>
#include <vector>

#include "intercept/estimation/estimator.hpp"
#include "intercept/estimation/estimator_config.hpp"

namespace intercept::estimation {

/// Throws intercept::Error for an unknown name (listing the known ones) or an invalid config.
std::unique_ptr<Estimator> make_estimator(const std::string& name,
                                          const EstimatorConfig& config = {});

/// The names make_estimator() accepts, in the order comparisons show them.
std::vector<std::string> estimator_names();

/// Estimator::uses_flight_prior() of the named estimator: false for paper-queue,
/// ekf-ballistic, ekf-drag and ukf-drag, which ignore the prior. Throws
/// intercept::Error for an unknown name.
bool uses_flight_prior(const std::string& name);

}  // namespace intercept::estimation
