#include "intercept/prediction/unscented_tube.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>

#include "intercept/prediction/error.hpp"

namespace intercept::prediction {
namespace {

bool state_finite(const BallState& s) {
  return std::isfinite(s.t_s) && s.p_world.allFinite() && s.v_world.allFinite() &&
         s.spin_world.allFinite() && (!s.drag_k || (std::isfinite(*s.drag_k) && *s.drag_k >= 0.0));
}

// The covariance's layout (Predictor's): size 6/7/9/10; whether it carries k and spin.
bool covariance_layout(const BallState& s, bool& has_k, bool& has_spin) {
  const auto n = s.covariance.rows();
  if (s.covariance.cols() != n || (n != 6 && n != 7 && n != 9 && n != 10)) return false;
  has_k = n == 7 || n == 10;
  has_spin = n >= 9;
  if (has_k && !s.drag_k) return false;
  return s.covariance.allFinite();
}

// A square root S (S S^T = P): the Cholesky factor, or for a semi-definite P the symmetric one
// with negative eigenvalues (rounding) clamped to 0. False when P is clearly indefinite.
bool matrix_square_root(const Eigen::MatrixXd& P, Eigen::MatrixXd& S) {
  const Eigen::LLT<Eigen::MatrixXd> llt(P);
  if (llt.info() == Eigen::Success) {
    S = llt.matrixL();
    return true;
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(P);
  if (eigen.info() != Eigen::Success) return false;
  const Eigen::VectorXd values = eigen.eigenvalues();
  const double scale = std::max(values.cwiseAbs().maxCoeff(), 1e-300);
  if (values.minCoeff() < -1e-9 * scale) return false;
  S = eigen.eigenvectors() * values.cwiseMax(0.0).cwiseSqrt().asDiagonal() *
      eigen.eigenvectors().transpose();
  return true;
}

// Lane i of the batch from the mean state plus the deviation dx (the covariance's layout).
void set_lane(BallStateBatch& batch, Eigen::Index i, const BallState& mean,
              const Eigen::VectorXd& dx, bool has_k, bool has_spin) {
  batch.px[i] = mean.p_world.x() + dx[0];
  batch.py[i] = mean.p_world.y() + dx[1];
  batch.pz[i] = mean.p_world.z() + dx[2];
  batch.vx[i] = mean.v_world.x() + dx[3];
  batch.vy[i] = mean.v_world.y() + dx[4];
  batch.vz[i] = mean.v_world.z() + dx[5];
  const Eigen::Index spin0 = has_k ? 7 : 6;
  batch.wx[i] = mean.spin_world.x() + (has_spin ? dx[spin0] : 0.0);
  batch.wy[i] = mean.spin_world.y() + (has_spin ? dx[spin0 + 1] : 0.0);
  batch.wz[i] = mean.spin_world.z() + (has_spin ? dx[spin0 + 2] : 0.0);
  if (mean.drag_k) {
    batch.drag_k[i] = std::max(0.0, *mean.drag_k + (has_k ? dx[6] : 0.0));
  } else {
    batch.drag_k[i] = std::numeric_limits<double>::quiet_NaN();
  }
}

Eigen::Matrix<double, 6, 1> lane_state(const KinematicsBatch& k, Eigen::Index i) {
  Eigen::Matrix<double, 6, 1> x;
  x << k.px[i], k.py[i], k.pz[i], k.vx[i], k.vy[i], k.vz[i];
  return x;
}

void size_tube(Tube& tube, const BatchPath& path) {
  tube.t_s = path.snapshot_t_s;
  tube.mean.resize(path.snapshots.size());
  tube.covariance.resize(path.snapshots.size());
}

bool all_ok(const BatchPath& path) {
  return std::all_of(path.status.begin(), path.status.end(),
                     [](PredictStatus s) { return s == PredictStatus::kOk; });
}

}  // namespace

void SigmaPointParameters::validate(int n) const {
  std::ostringstream msg;
  if (!(std::isfinite(alpha) && alpha > 0.0)) {
    msg << "sigma points: alpha must be finite and > 0, got " << alpha;
    throw Error(msg.str());
  }
  if (!std::isfinite(beta)) {
    msg << "sigma points: beta must be finite, got " << beta;
    throw Error(msg.str());
  }
  const double k = std::isnan(kappa) ? 3.0 - n : kappa;
  if (!std::isfinite(k) || !(alpha * alpha * (n + k) > 0.0)) {
    msg << "sigma points: n + lambda = alpha^2 (n + kappa) must be > 0, got kappa = " << k
        << " for n = " << n;
    throw Error(msg.str());
  }
}

// --- UnscentedTube -------------------------------------------------------------------------
UnscentedTube::UnscentedTube(const FlightModel& model, const PredictorOptions& options,
                             std::vector<double> times_s, SigmaPointParameters parameters)
    : predictor_(model, options, std::move(times_s)), parameters_(parameters) {
  for (const int n : {6, 7, 9, 10}) parameters_.validate(n);
}

PredictStatus UnscentedTube::propagate(const BallState& state, Tube& tube) {
  if (!state_finite(state)) return PredictStatus::kNotFinite;
  bool has_k = false, has_spin = false;
  if (!covariance_layout(state, has_k, has_spin)) return PredictStatus::kBadCovariance;
  const auto n = static_cast<int>(state.covariance.rows());
  const double kappa = std::isnan(parameters_.kappa) ? 3.0 - n : parameters_.kappa;
  const double alpha2 = parameters_.alpha * parameters_.alpha;
  const double lambda = alpha2 * (n + kappa) - n;
  const double wm0 = lambda / (n + lambda);
  const double wc0 = wm0 + 1.0 - alpha2 + parameters_.beta;
  const double wi = 1.0 / (2.0 * (n + lambda));
  Eigen::MatrixXd S;
  if (!matrix_square_root(0.5 * (state.covariance + state.covariance.transpose()), S)) {
    return PredictStatus::kBadCovariance;
  }
  S *= std::sqrt(n + lambda);
  points_.resize(2 * n + 1);
  set_lane(points_, 0, state, Eigen::VectorXd::Zero(n), has_k, has_spin);
  for (int i = 0; i < n; ++i) {
    set_lane(points_, 1 + i, state, S.col(i), has_k, has_spin);
    set_lane(points_, 1 + n + i, state, -S.col(i), has_k, has_spin);
  }
  predictor_.predict(state.t_s, points_, path_);
  if (!all_ok(path_)) return PredictStatus::kDiverged;
  size_tube(tube, path_);
  for (std::size_t j = 0; j < path_.snapshots.size(); ++j) {
    const KinematicsBatch& snapshot = path_.snapshots[j];
    Eigen::Matrix<double, 6, 1> mean = wm0 * lane_state(snapshot, 0);
    for (int i = 1; i <= 2 * n; ++i) mean += wi * lane_state(snapshot, i);
    Eigen::Matrix<double, 6, 1> d = lane_state(snapshot, 0) - mean;
    Eigen::Matrix<double, 6, 6> covariance = wc0 * d * d.transpose();
    for (int i = 1; i <= 2 * n; ++i) {
      d = lane_state(snapshot, i) - mean;
      covariance += wi * d * d.transpose();
    }
    tube.mean[j] = mean;
    tube.covariance[j] = 0.5 * (covariance + covariance.transpose());
  }
  return PredictStatus::kOk;
}

// --- MonteCarloTube ------------------------------------------------------------------------
MonteCarloTube::MonteCarloTube(const FlightModel& model, const PredictorOptions& options,
                               std::vector<double> times_s, int samples, std::uint64_t seed)
    : predictor_(model, options, std::move(times_s)), samples_(samples), seed_(seed) {
  if (samples_ < 2) {
    std::ostringstream msg;
    msg << "monte carlo tube: samples must be >= 2, got " << samples;
    throw Error(msg.str());
  }
}

PredictStatus MonteCarloTube::propagate(const BallState& state, Tube& tube) {
  if (!state_finite(state)) return PredictStatus::kNotFinite;
  bool has_k = false, has_spin = false;
  if (!covariance_layout(state, has_k, has_spin)) return PredictStatus::kBadCovariance;
  const auto n = state.covariance.rows();
  Eigen::MatrixXd S;
  if (!matrix_square_root(0.5 * (state.covariance + state.covariance.transpose()), S)) {
    return PredictStatus::kBadCovariance;
  }
  std::mt19937_64 rng(seed_);
  std::normal_distribution<double> normal;
  points_.resize(samples_);
  Eigen::VectorXd z(n);
  for (int s = 0; s < samples_; ++s) {
    for (Eigen::Index i = 0; i < n; ++i) z[i] = normal(rng);
    set_lane(points_, s, state, S * z, has_k, has_spin);
  }
  predictor_.predict(state.t_s, points_, path_);
  if (!all_ok(path_)) return PredictStatus::kDiverged;
  size_tube(tube, path_);
  for (std::size_t j = 0; j < path_.snapshots.size(); ++j) {
    const KinematicsBatch& snapshot = path_.snapshots[j];
    Eigen::Matrix<double, 6, 1> mean = Eigen::Matrix<double, 6, 1>::Zero();
    for (int s = 0; s < samples_; ++s) mean += lane_state(snapshot, s);
    mean /= samples_;
    Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
    for (int s = 0; s < samples_; ++s) {
      const Eigen::Matrix<double, 6, 1> d = lane_state(snapshot, s) - mean;
      covariance.noalias() += d * d.transpose();
    }
    tube.mean[j] = mean;
    tube.covariance[j] = covariance / (samples_ - 1);
  }
  return PredictStatus::kOk;
}

}  // namespace intercept::prediction
