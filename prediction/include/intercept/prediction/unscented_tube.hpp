#pragma once
// Uncertainty tubes: the mean and the 6x6 (p, v) covariance of a predicted ball state at chosen
// times, by sigma points (UnscentedTube) or by samples (MonteCarloTube), both flown through
// BatchPredictor (fixed-step paper-euler or rk4, horizon stop, world frame ENU, SI units).
//
// Why: Predictor's linearised covariance (P <- F P F^T per step) assumes the flight is linear
// over the spread. With the spin uncertainty an early estimate has (sigma_w ~ 150 rad/s) the
// Magnus term c_M w x v is far from linear over it and the linearised tube is off by tens of
// percent per axis at 1 s, its mean (the nominal path) by decimetres (tests/prediction/
// test_tubes.cpp prints the numbers against a 20,000-sample Monte Carlo).
//
// State x and covariance layout as Predictor's (predictor.hpp): [p, v], [p, v, k], [p, v, w] or
// [p, v, k, w] (6/7/9/10). Entries absent from the covariance are taken as exact (the
// BallState's k and spin). A k drawn below 0 is clamped to 0 (no negative drag).
//
// Sigma points: the scaled unscented transform (Julier & Uhlmann 2004, "Unscented filtering and
// nonlinear estimation", Proc. IEEE 92(3); Wan & van der Merwe 2000, "The unscented Kalman filter
// for nonlinear estimation"), 2n + 1 points
//   X_0 = x,  X_i = x + (sqrt((n + lambda) P))_i,  X_{n+i} = x - (sqrt((n + lambda) P))_i
//   lambda = alpha^2 (n + kappa) - n
//   Wm_0 = lambda / (n + lambda),  Wc_0 = Wm_0 + 1 - alpha^2 + beta,  W_i = 1 / (2 (n + lambda))
// with sqrt the lower Cholesky factor (a symmetric eigen-square-root when P is only
// semi-definite). Defaults alpha = 1, beta = 0, kappa = 3 - n, i.e. n + lambda = 3: Julier's
// choice that matches the Gaussian's fourth moment along every axis (points at +-sqrt(3) sigma).
// Measured against the 20,000-sample Monte Carlo over test_tubes.cpp's grid (1 s, rk4): this
// default stays within 7.5% (position trace) for spin sigmas up to 150 rad/s; alpha = 1e-3,
// beta = 2, kappa = 0 (the common UKF setting) collapses the points onto the linearisation and
// is off by up to 86%; alpha = 1, beta = 2, kappa = 0 (points at +-sqrt(n) sigma, +-3.2 sigma
// for n = 10) by up to 11%. W_0 is negative for n > 3; the covariance stayed positive
// semi-definite on the whole grid (the tests check it), which is not guaranteed in general.

#include <Eigen/Core>

#include <cstdint>
#include <limits>
#include <vector>

#include "intercept/prediction/batch_predictor.hpp"
#include "intercept/prediction/predictor.hpp"

namespace intercept::prediction {

struct SigmaPointParameters {
  double alpha = 1.0;
  double beta = 0.0;
  /// kappa = 3 - n when unset (NaN).
  double kappa = std::numeric_limits<double>::quiet_NaN();
  /// Throws intercept::Error naming the field (alpha must be > 0; n + lambda must be > 0).
  void validate(int n) const;
};

/// Mean and (p, v) covariance at each requested time.
struct Tube {
  std::vector<double> t_s;                              ///< absolute times [s]
  std::vector<Eigen::Matrix<double, 6, 1>> mean;        ///< [p; v] mean
  std::vector<Eigen::Matrix<double, 6, 6>> covariance;  ///< about that mean
};

class UnscentedTube {
 public:
  /// `options`: paper-euler or rk4, horizon stop (as BatchPredictor); `times_s` elapsed times
  /// since the state's t_s, ascending, in [0, span]. Throws intercept::Error otherwise.
  UnscentedTube(const FlightModel& model, const PredictorOptions& options,
                std::vector<double> times_s, SigmaPointParameters parameters = {});

  /// Propagates the state's covariance into `tube` (buffers reused: no allocation once sized for
  /// a covariance size). Never throws: kNotFinite / kBadCovariance as Predictor, kDiverged when
  /// a sigma point diverges.
  PredictStatus propagate(const BallState& state, Tube& tube);

  const BatchPredictor& batch_predictor() const { return predictor_; }

 private:
  BatchPredictor predictor_;
  SigmaPointParameters parameters_;
  BallStateBatch points_;
  BatchPath path_;
};

class MonteCarloTube {
 public:
  /// As UnscentedTube; `samples` Gaussian draws of the initial state (std::mt19937_64 seeded
  /// with `seed`, Box-Muller free: std::normal_distribution), sample mean and covariance (N - 1).
  MonteCarloTube(const FlightModel& model, const PredictorOptions& options,
                 std::vector<double> times_s, int samples, std::uint64_t seed);

  /// Same seed, same draws on every call. kDiverged when any sample diverged.
  PredictStatus propagate(const BallState& state, Tube& tube);

 private:
  BatchPredictor predictor_;
  int samples_ = 0;
  std::uint64_t seed_ = 0;
  BallStateBatch points_;
  BatchPath path_;
};

}  // namespace intercept::prediction
