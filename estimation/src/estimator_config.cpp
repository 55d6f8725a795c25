#include "intercept/estimation/estimator_config.hpp"

#include <cmath>
#include <sstream>
#include <string>

#include "flight_recovery.hpp"
#include "intercept/prediction/error.hpp"

namespace intercept::estimation {
namespace {

// Throws "<section>: <field> must be <rule>, got <value>" unless ok.
template <typename V>
void require(bool ok, const char* section, const char* field, const char* rule, V value) {
  if (!ok) {
    std::ostringstream msg;
    msg << section << ": " << field << " must be " << rule << ", got " << value;
    throw Error(msg.str());
  }
}

bool positive(double x) { return std::isfinite(x) && x > 0.0; }
bool non_negative(double x) { return std::isfinite(x) && x >= 0.0; }

}  // namespace

void RecoveryOptions::validate() const {
  require(confirm_samples >= 3 && confirm_samples <= 16, "recovery", "confirm_samples",
          "in [3, 16]", confirm_samples);
  static_assert(detail::kRecoveryCapacity == 32, "the message below names the bound");
  require(young_samples >= 4 && young_samples <= 32, "recovery", "young_samples", "in [4, 32]",
          young_samples);
  require(start_window >= 3 && start_window <= 16, "recovery", "start_window", "in [3, 16]",
          start_window);
  require(max_shed_samples >= 0 && max_shed_samples <= 8, "recovery", "max_shed_samples",
          "in [0, 8]", max_shed_samples);
  require(monitor_samples >= 3 && monitor_samples <= 16, "recovery", "monitor_samples",
          "in [3, 16]", monitor_samples);
  require(non_negative(young_span_s), "recovery", "young_span_s", ">= 0", young_span_s);
  require(positive(accel_bias_sigma), "recovery", "accel_bias_sigma", "> 0", accel_bias_sigma);
  require(non_negative(model_sigma_m), "recovery", "model_sigma_m", ">= 0", model_sigma_m);
  require(non_negative(guard_accel), "recovery", "guard_accel", ">= 0", guard_accel);
  require(guard_after_samples >= 4 && guard_after_samples <= young_samples, "recovery",
          "guard_after_samples", "in [4, young_samples]", guard_after_samples);
}

void CommonOptions::validate() const {
  model.validate();
  recovery.validate();
  require(positive(gap_reset_s), "estimator", "gap_reset_s", "> 0", gap_reset_s);
  require(positive(gate_chi2), "estimator", "gate_chi2", "> 0", gate_chi2);
}

void PaperQueueOptions::validate() const {
  require(queue_size >= 2, "paper-queue", "queue_size", ">= 2", queue_size);
}

void KalmanOptions::validate() const {
  require(non_negative(accel_noise_psd), "kalman", "accel_noise_psd", ">= 0", accel_noise_psd);
  require(non_negative(spin_accel_noise_psd), "kalman", "spin_accel_noise_psd", ">= 0",
          spin_accel_noise_psd);
  require(positive(initial_velocity_sigma), "kalman", "initial_velocity_sigma", "> 0",
          initial_velocity_sigma);
  require(non_negative(k_initial), "kalman", "k_initial", ">= 0", k_initial);
  require(positive(k_sigma), "kalman", "k_sigma", "> 0", k_sigma);
  require(non_negative(k_noise_psd), "kalman", "k_noise_psd", ">= 0", k_noise_psd);
  require(positive(spin_sigma), "kalman", "spin_sigma", "> 0", spin_sigma);
  require(non_negative(spin_noise_psd), "kalman", "spin_noise_psd", ">= 0", spin_noise_psd);
  require(positive(max_substep_s), "kalman", "max_substep_s", "> 0", max_substep_s);
  require(positive(ukf_alpha) && ukf_alpha <= 1.0, "ukf-drag", "ukf_alpha", "in (0, 1]", ukf_alpha);
  require(non_negative(ukf_beta), "ukf-drag", "ukf_beta", ">= 0", ukf_beta);
  require(std::isfinite(ukf_kappa), "ukf-drag", "ukf_kappa", "finite", ukf_kappa);
}

void WindowFitOptions::validate() const {
  require(non_negative(window_s), "window fit", "window_s", ">= 0", window_s);
  require(non_negative(drag_window_s), "window fit", "drag_window_s", ">= 0", drag_window_s);
  require(drag_window_min_samples >= 3, "window fit", "drag_window_min_samples", ">= 3",
          drag_window_min_samples);
  require(max_frames >= 0, "window fit", "max_frames", ">= 0", max_frames);
  require(min_measurements >= 3, "window fit", "min_measurements", ">= 3", min_measurements);
  require(std::isfinite(huber_scale_sigma), "window fit", "huber_scale_sigma", "finite",
          huber_scale_sigma);
  require(non_negative(k_prior_mean), "window fit", "k_prior_mean", ">= 0", k_prior_mean);
  require(positive(k_prior_sigma), "window fit", "k_prior_sigma", "> 0", k_prior_sigma);
  require(positive(spin_prior_sigma), "window fit", "spin_prior_sigma", "> 0", spin_prior_sigma);
  require(max_iterations >= 1, "window fit", "max_iterations", ">= 1", max_iterations);
  require(positive(integration_dt_s), "window fit", "integration_dt_s", "> 0", integration_dt_s);
  require(non_negative(unmodelled_accel_sigma), "window fit", "unmodelled_accel_sigma", ">= 0",
          unmodelled_accel_sigma);
}

void SmootherOptions::validate() const {
  require(window_states >= 2, "smoother", "window_states", ">= 2", window_states);
  require(positive(accel_noise_psd), "smoother", "accel_noise_psd", "> 0", accel_noise_psd);
  require(positive(spin_accel_noise_psd), "smoother", "spin_accel_noise_psd", "> 0",
          spin_accel_noise_psd);
  require(non_negative(k_prior_mean), "smoother", "k_prior_mean", ">= 0", k_prior_mean);
  require(positive(k_prior_sigma), "smoother", "k_prior_sigma", "> 0", k_prior_sigma);
  require(positive(spin_prior_sigma), "smoother", "spin_prior_sigma", "> 0", spin_prior_sigma);
  require(max_iterations >= 1, "smoother", "max_iterations", ">= 1", max_iterations);
}

void EstimatorConfig::validate() const {
  common.validate();
  paper_queue.validate();
  kalman.validate();
  window_fit.validate();
  smoother.validate();
  if (prior) prior->validate();
}

}  // namespace intercept::estimation
