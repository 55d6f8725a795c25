#pragma once
// Private: one factory per estimator, used by the registry. Each takes a
// validated EstimatorConfig.

#include <memory>

#include "intercept/estimation/estimator.hpp"
#include "intercept/estimation/estimator_config.hpp"

namespace intercept::estimation::detail {

std::unique_ptr<Estimator> make_paper_queue(const EstimatorConfig& config);
std::unique_ptr<Estimator> make_ekf_ballistic(const EstimatorConfig& config);
std::unique_ptr<Estimator> make_ekf_drag(const EstimatorConfig& config);
std::unique_ptr<Estimator> make_ekf_drag_k(const EstimatorConfig& config);
std::unique_ptr<Estimator> make_ekf_drag_magnus(const EstimatorConfig& config);
std::unique_ptr<Estimator> make_ukf_drag(const EstimatorConfig& config);
std::unique_ptr<Estimator> make_ceres_drag(const EstimatorConfig& config);
std::unique_ptr<Estimator> make_ceres_drag_magnus(const EstimatorConfig& config);
std::unique_ptr<Estimator> make_smoother(const EstimatorConfig& config);
std::unique_ptr<Estimator> make_smoother_magnus(const EstimatorConfig& config);

}  // namespace intercept::estimation::detail
