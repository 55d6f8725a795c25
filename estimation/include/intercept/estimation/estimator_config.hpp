#pragma once
// Typed configuration of every estimator, by family. One EstimatorConfig is
// handed to make_estimator(); each estimator reads the common part and its
// own family's part. validate() throws intercept::Error naming the field.
//
// Units: SI. Noise densities are continuous-time power spectral densities.

#include <optional>

#include "intercept/estimation/flight_prior.hpp"
#include "intercept/prediction/flight_model.hpp"

namespace intercept::estimation {

/// The recovery from impacts and releases every estimator shares (the
/// registry wraps each estimator in it): a run of rejected samples that agree
/// with each other as one free flight restarts the estimator from them, and a
/// young flight sheds first samples that do not belong to it, and a flight
/// the recovery started drops its first samples within the start guard. The
/// arc test and the three rules are stated in estimation/src/flight_recovery.hpp.
struct RecoveryOptions {
  bool enabled = true;
  /// Consecutive rejected samples that, passing the arc test together, restart the flight.
  int confirm_samples = 3;
  /// A flight is young (its start re-tested every sample) while it holds at most
  /// this many samples within young_span_s of its first.
  int young_samples = 32;
  double young_span_s = 0.15;
  /// Most of a young flight's oldest samples the deletion test may shed at once.
  int max_shed_samples = 8;
  /// A young flight's first start_window samples must pass the arc test by themselves.
  int start_window = 6;
  /// Estimators without a gate (paper-queue): samples of the arc test that plays the gate.
  int monitor_samples = 6;
  /// Prior sigma of the unmodelled acceleration (Magnus, drag error) in the arc test [m/s^2].
  double accel_bias_sigma = 3.0;
  /// Model-error allowance added in quadrature to the measurement noise [m].
  double model_sigma_m = 1e-3;
  /// Start guard of a flight the recovery started (rule 3 of flight_recovery.hpp):
  /// once it holds guard_after_samples samples (while young, so it acts only
  /// when they fit in young_span_s: above 73 Hz with the defaults), it drops
  /// those within tau = sqrt(4 sigma / guard_accel) of its first (at least
  /// that one), sigma the RMS over the axes of its first sample's noise with
  /// model_sigma_m. A change of acceleration of guard_accel
  /// [m/s^2] (a throwing hand) moves the samples within tau before it by less
  /// than 2 sigma, so none of them can be told from the flight. 0 disables.
  double guard_accel = 50.0;
  int guard_after_samples = 12;  ///< in [4, young_samples]
  void validate() const;
};

/// Shared by all estimators.
struct CommonOptions {
  /// The flight model the estimators assume (Morrison drag by default; the
  /// sim's truth uses a real ball's Cd, so there is always model mismatch).
  prediction::FlightModel::Options model;
  /// A gap between accepted measurements longer than this restarts the track [s].
  double gap_reset_s = 0.25;
  /// Chi-square gate on the normalised innovation squared (3 dof); 16.27 is the
  /// 99.9% quantile. Filters and the smoother reject measurements above it.
  double gate_chi2 = 16.27;
  RecoveryOptions recovery;
  void validate() const;
};

/// paper-queue: the seed paper's Step 1 (Eq. 1).
struct PaperQueueOptions {
  int queue_size = 5;  ///< the paper's tuned value
  void validate() const;
};

/// ekf-ballistic, ekf-drag, ekf-drag-k, ekf-drag-magnus, ukf-drag.
struct KalmanOptions {
  /// White-acceleration process noise PSD per axis [m^2/s^3] (ekf-drag-magnus:
  /// spin_accel_noise_psd). Chosen by 2-fold cross-validation over the pam-o80
  /// tracks (odd against even files, online protocol, horizon 0.15 s): with
  /// 0.02-0.5 the median errors differ by < 1.5 mm, and 0.1 is where the
  /// median normalised error lies in [0.3, 3] on both halves for every filter
  /// (0.47-0.96; 0.5, the earlier default, gave 0.12-0.22: too wide).
  double accel_noise_psd = 0.1;
  /// ekf-drag-magnus's white-acceleration PSD: its spin state carries the
  /// Magnus part of the model error, and its spin prior widens its predictions;
  /// 0.02 by the same cross-validation (normalised error 0.35 / 0.37, median
  /// error 9.3 / 9.3 mm on the two halves; 0.1 gave 0.22 / 0.19).
  double spin_accel_noise_psd = 0.02;
  /// Initial velocity standard deviation after two-point initialisation [m/s].
  double initial_velocity_sigma = 3.0;
  /// ekf-drag-k: prior mean and standard deviation of k [1/m], and its random-walk PSD [1/(m^2 s)].
  double k_initial = 0.12;
  double k_sigma = 0.05;
  double k_noise_psd = 1e-5;
  /// ekf-drag-magnus: prior standard deviation of each spin component (mean 0) [rad/s]
  /// and its random-walk PSD [rad^2/s^3].
  double spin_sigma = 50.0;
  double spin_noise_psd = 1.0;
  /// Largest integration sub-step inside a prediction step [s].
  double max_substep_s = 0.005;
  /// ukf-drag: sigma-point spread (Van der Merwe's scaled unscented transform).
  double ukf_alpha = 1e-1;
  double ukf_beta = 2.0;
  double ukf_kappa = 0.0;
  void validate() const;
};

/// ceres-drag, ceres-drag-magnus: sliding-window nonlinear least squares.
struct WindowFitOptions {
  /// ceres-drag-magnus: window length [s]; 0 = the whole free flight so far.
  /// (2-fold cross-validation over pam-o80 tracks, odd / even files, observe
  /// 0.1 / 0.2 / 0.3 s: 0.15 s and 0.25 s each won one fold, both by less than
  /// 1 mm over the whole flight, so the whole flight stays.)
  double window_s = 0.0;
  /// ceres-drag: window length [s]; 0 = the whole free flight so far. Its model
  /// leaves the Magnus force out, so an old sample pulls the fit off the curved
  /// path. 0.065 s by 2-fold cross-validation over pam-o80 tracks (odd / even
  /// files; mean of the median errors at observe 0.1 / 0.2 / 0.3 s, horizon
  /// 0.15 s, over 0.03 ... 0.25 s and the whole flight): both folds chose it,
  /// 12.3 / 11.3 mm against 16.9 / 17.6 mm for the whole flight.
  double drag_window_s = 0.065;
  /// ceres-drag: the window holds at least this many samples, however short
  /// drag_window_s (at 180 Hz, 0.065 s holds 12, so this does not bind there; at
  /// a 30 Hz camera the window spans 0.3 s instead of 2 samples). Not validated
  /// on recorded data at low rates (there is none in the project).
  int drag_window_min_samples = 10;
  /// Hard cap on the frames in the window (oldest dropped first); 0 = no cap.
  int max_frames = 0;
  /// Fewest measurements before the first fit.
  int min_measurements = 3;
  /// Huber loss scale in units of the measurement standard deviation.
  double huber_scale_sigma = 3.0;
  /// Gaussian priors on k [1/m] and on each spin component [rad/s].
  double k_prior_mean = 0.12;
  double k_prior_sigma = 0.08;
  double spin_prior_sigma = 300.0;
  int max_iterations = 25;
  /// Integration step of the residual model [s].
  double integration_dt_s = 0.002;
  /// ceres-drag only: standard deviation per axis of the acceleration its model
  /// leaves out (the Magnus force of a spinning ball) [m/s^2]; 0 = none. A constant
  /// unmodelled acceleration b biases a fit over a window of span T at its newest
  /// time by [dp, dv] = b [T^2/12, T/2] (a line fitted to b tau^2/2 on [-T, 0]), so
  /// the [p, v] covariance gains sigma^2 [T^4/144, T^3/24; T^3/24, T^2/4] per axis.
  /// Default from physics, not fitted to data: the Magnus acceleration
  /// c_M |w| |v| of the default ball (c_M = 5.7e-3) at 30 rad/s and 5 m/s is
  /// 0.86 m/s^2, about 0.5 m/s^2 per axis.
  double unmodelled_accel_sigma = 0.5;
  void validate() const;
};

/// smoother, smoother-magnus: fixed-lag factor graph.
struct SmootherOptions {
  /// States (one per frame) kept in the window.
  int window_states = 20;
  /// White-acceleration PSD of the dynamics factors [m^2/s^3], smoother; chosen
  /// as KalmanOptions::accel_noise_psd (2-fold cross-validation over pam-o80:
  /// normalised error 0.47 / 0.50, median error 11.5 / 11.9 mm at 0.1).
  double accel_noise_psd = 0.1;
  /// The same for smoother-magnus (0.02: normalised error 0.41 / 0.40, median
  /// error 10.3 / 10.3 mm; 0.05 gave 0.28 / 0.27).
  double spin_accel_noise_psd = 0.02;
  /// Prior on the shared drag parameter k [1/m].
  double k_prior_mean = 0.12;
  double k_prior_sigma = 0.08;
  /// smoother-magnus: prior standard deviation of each spin component (mean 0)
  /// [rad/s], as ekf-drag-magnus's spin_sigma. Two-fold cross-validation over
  /// the pam-o80 tracks (odd / even files, horizon 0.15 s) of 25, 50, 100 and
  /// 200 rad/s found no value that beats 50 on both halves at every observe
  /// time (0.1, 0.2, 0.3 s): the medians differ by about 1 mm either way.
  double spin_prior_sigma = 50.0;
  int max_iterations = 10;
  void validate() const;
};

struct EstimatorConfig {
  CommonOptions common;
  PaperQueueOptions paper_queue;
  KalmanOptions kalman;
  WindowFitOptions window_fit;
  SmootherOptions smoother;
  /// A prior over k and spin learned from recorded tracks (flight_prior.hpp).
  /// When set it replaces the k and spin priors of the estimators that estimate
  /// them (ekf-drag-k, ekf-drag-magnus, ceres-*, smoother, smoother-magnus);
  /// the others ignore it (uses_flight_prior() says which).
  std::optional<FlightPrior> prior;
  /// Validates every part.
  void validate() const;
};

}  // namespace intercept::estimation
