// ukf-drag: square-root unscented Kalman filter of x = [p (3), v (3)], world
// frame ENU, SI units, with the model's drag (Morrison Cd by default).
//
// Van der Merwe & Wan, "The square-root unscented Kalman filter for state and
// parameter estimation" (ICASSP 2001). The covariance is carried only as its
// lower Cholesky factor S (P = S S^T), so it cannot lose positive-definiteness;
// no inverse is ever formed (triangular solves only).
//
// Scaled sigma points (KalmanOptions::ukf_alpha, ukf_beta, ukf_kappa), n = 6:
//   lambda = alpha^2 (n + kappa) - n,  gamma = sqrt(n + lambda)
//   X_0 = x,  X_i = x + gamma S_i,  X_{i+n} = x - gamma S_i
//   Wm_0 = lambda / (n + lambda),  Wc_0 = Wm_0 + 1 - alpha^2 + beta,
//   Wm_i = Wc_i = 1 / (2 (n + lambda))
// Predict: every sigma point through the FlightModel (rk4 sub-steps no longer
// than max_substep_s); mean x- = X_0 + W_i sum_i (X_i - X_0) (the same as
// sum Wm_i X_i, without the cancellation of the large negative Wm_0);
//   S- = qr([sqrt(W_i) (X_{1..2n} - x-), sqrt(Q)])  then a Cholesky rank-1
//   update (Wc_0 >= 0) or downdate (Wc_0 < 0) with sqrt(|Wc_0|) (X_0 - x-),
// Q the exact discrete white-acceleration covariance (accel_noise_psd).
// Update: sigma points recomputed from (x-, S-); Y_i = H X_i (positions);
//   S_y = qr([sqrt(W_i) (Y_{1..2n} - y-), sqrt(R)]) with the same rank-1 step,
//   P_xy = sum Wc_i (X_i - x-)(Y_i - y-)^T,  K = P_xy S_y^-T S_y^-1 (two
//   triangular solves), NIS = |S_y^-1 nu|^2 gated against gate_chi2.
//   Posterior factor: the square-root Joseph form
//     S+ = qr([(I - K H) S-, K sqrt(R)])
//   which equals the classic downdate of S- by the columns of K S_y for this
//   linear measurement (H = [I 0]) but cannot fail by cancellation.
// Two-point initialisation, statuses and gating as the EKFs (kalman_filters.cpp).

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/QR>

#include <cmath>
#include <memory>

#include "estimator_factories.hpp"
#include "gated_estimator.hpp"
#include "recursive_estimator_support.hpp"

namespace intercept::estimation {
namespace {

constexpr int kDim = 6;
constexpr int kSigmaPoints = 2 * kDim + 1;
using State = Eigen::Matrix<double, kDim, 1>;
using Factor = Eigen::Matrix<double, kDim, kDim>;  // lower triangular
using SigmaPoints = Eigen::Matrix<double, kDim, kSigmaPoints>;

// Lower-triangular L <- chol(L L^T + sign x x^T), sign = +1 or -1, in place
// (the classic rank-1 update/downdate). Needs a positive diagonal; returns
// false (L then undefined) when a downdate would lose positive-definiteness.
template <int N>
bool cholesky_rank_one(Eigen::Matrix<double, N, N>& L, Eigen::Matrix<double, N, 1> x, double sign) {
  for (int k = 0; k < N; ++k) {
    const double r_squared = L(k, k) * L(k, k) + sign * x(k) * x(k);
    if (!(r_squared > 0.0) || !(L(k, k) > 0.0)) return false;
    const double r = std::sqrt(r_squared);
    const double c = r / L(k, k);
    const double s = x(k) / L(k, k);
    L(k, k) = r;
    for (int i = k + 1; i < N; ++i) {
      L(i, k) = (L(i, k) + sign * s * x(i)) / c;
      x(i) = c * x(i) - s * L(i, k);
    }
  }
  return true;
}

// Lower-triangular L with L L^T = A A^T, from the QR of A^T (rows x N),
// diagonal made positive. Returns false for a rank-deficient A.
template <int N, int Columns>
bool lower_factor_of(const Eigen::Matrix<double, N, Columns>& A, Eigen::Matrix<double, N, N>& L) {
  const Eigen::HouseholderQR<Eigen::Matrix<double, Columns, N>> qr(A.transpose());
  const Eigen::Matrix<double, N, N> R =
      qr.matrixQR().template topRows<N>().template triangularView<Eigen::Upper>();
  L = R.transpose();
  for (int j = 0; j < N; ++j) {
    if (L(j, j) < 0.0) L.col(j) = -L.col(j);
    if (!(L(j, j) > 0.0)) return false;
  }
  return true;
}

class UkfDragEstimator final : public detail::GatedEstimator {
 public:
  explicit UkfDragEstimator(const EstimatorConfig& config)
      : model_(config.common.model),
        gap_reset_s_(config.common.gap_reset_s),
        gate_chi2_(config.common.gate_chi2),
        accel_noise_psd_(config.kalman.accel_noise_psd),
        initial_velocity_sigma_(config.kalman.initial_velocity_sigma),
        max_substep_s_(config.kalman.max_substep_s) {
    const double alpha = config.kalman.ukf_alpha;
    const double lambda = alpha * alpha * (kDim + config.kalman.ukf_kappa) - kDim;
    const double spread = kDim + lambda;
    gamma_ = std::sqrt(spread);
    const double w_mean0 = lambda / spread;  // enters only through sigma_mean's form
    w_cov0_ = w_mean0 + 1.0 - alpha * alpha + config.kalman.ukf_beta;
    w_i_ = 1.0 / (2.0 * spread);
  }

  UpdateResult update(const Measurement& measurement) override {
    UpdateResult result;
    if (const auto settled =
            detail::settle_admission(clock_.admit(measurement, gap_reset_s_), measurement,
                                     [this](const Measurement& first) { start_track(first); })) {
      result.status = *settled;
      return result;
    }
    if (!initialised_) {
      result.status =
          initialise(measurement) ? UpdateStatus::kAccepted : UpdateStatus::kNumericalFailure;
      return result;
    }
    correct(measurement, result);
    return result;
  }

  std::optional<Estimate> estimate() const override {
    if (!initialised_) return std::nullopt;
    Estimate estimate;
    estimate.t_s = t_s_;
    estimate.p_world = x_.head<3>();
    estimate.v_world = x_.tail<3>();
    const Factor P = S_ * S_.transpose();
    estimate.covariance = detail::symmetrised(P);
    estimate.track_start_s = first_.t_s;
    return estimate;
  }

  void reset() override {
    clock_.clear();
    initialised_ = false;
  }

  std::string name() const override { return "ukf-drag"; }
  bool is_filter() const override { return true; }

 private:
  void start_track(const Measurement& measurement) {
    first_ = measurement;
    initialised_ = false;
    clock_.accept(measurement.t_s);
  }

  bool initialise(const Measurement& second) {
    const Eigen::Vector3d v_guess = detail::difference_velocity(first_, second);
    const detail::TwoPointStart start = detail::two_point_start(
        first_, second, model_.acceleration(v_guess), accel_noise_psd_, initial_velocity_sigma_);
    if (!start.v_world.allFinite() || !detail::is_positive_definite(start.covariance)) {
      return false;
    }
    const Eigen::LLT<Factor> llt(start.covariance);
    if (llt.info() != Eigen::Success) return false;
    x_.head<3>() = start.p_world;
    x_.tail<3>() = start.v_world;
    S_ = llt.matrixL();
    t_s_ = second.t_s;
    initialised_ = true;
    clock_.accept(second.t_s);
    return true;
  }

  void sigma_points(const State& x, const Factor& S, SigmaPoints& X) const {
    X.col(0) = x;
    for (int i = 0; i < kDim; ++i) {
      X.col(1 + i) = x + gamma_ * S.col(i);
      X.col(1 + kDim + i) = x - gamma_ * S.col(i);
    }
  }

  // Weighted mean of sigma points, X_0 + W_i sum (X_i - X_0).
  template <int Rows>
  Eigen::Matrix<double, Rows, 1> sigma_mean(
      const Eigen::Matrix<double, Rows, kSigmaPoints>& X) const {
    Eigen::Matrix<double, Rows, 1> sum = Eigen::Matrix<double, Rows, 1>::Zero();
    for (int i = 1; i < kSigmaPoints; ++i) sum += X.col(i) - X.col(0);
    return X.col(0) + w_i_ * sum;
  }

  // S with S S^T = sum_i W_i d_i d_i^T + N N^T + Wc_0 d_0 d_0^T, d_i = X_i - mean.
  template <int Rows>
  bool sigma_factor(const Eigen::Matrix<double, Rows, kSigmaPoints>& X,
                    const Eigen::Matrix<double, Rows, 1>& mean,
                    const Eigen::Matrix<double, Rows, Rows>& noise_sqrt,
                    Eigen::Matrix<double, Rows, Rows>& S) const {
    Eigen::Matrix<double, Rows, kSigmaPoints - 1 + Rows> compound;
    const double root_w = std::sqrt(w_i_);
    for (int i = 1; i < kSigmaPoints; ++i) compound.col(i - 1) = root_w * (X.col(i) - mean);
    compound.template rightCols<Rows>() = noise_sqrt;
    if (!lower_factor_of(compound, S)) return false;
    if (w_cov0_ == 0.0) return true;
    const Eigen::Matrix<double, Rows, 1> d0 = std::sqrt(std::abs(w_cov0_)) * (X.col(0) - mean);
    return cholesky_rank_one<Rows>(S, d0, w_cov0_ > 0.0 ? 1.0 : -1.0);
  }

  bool predict(double dt, State& x_pred, Factor& S_pred) const {
    SigmaPoints X;
    sigma_points(x_, S_, X);
    const int substeps = detail::substep_count(dt, max_substep_s_);
    const auto accel = [this](const Eigen::Vector3d& v) { return model_.acceleration(v); };
    for (int i = 0; i < kSigmaPoints; ++i) {
      Eigen::Vector3d p = X.col(i).head<3>();
      Eigen::Vector3d v = X.col(i).tail<3>();
      detail::integrate_flight(p, v, dt, substeps, accel);
      X.col(i).head<3>() = p;
      X.col(i).tail<3>() = v;
    }
    if (!X.allFinite()) return false;
    x_pred = sigma_mean<kDim>(X);
    return sigma_factor<kDim>(X, x_pred,
                              detail::white_acceleration_noise_sqrt(accel_noise_psd_, dt), S_pred);
  }

  void correct(const Measurement& measurement, UpdateResult& result) {
    result.gate = gate_chi2_;
    const double dt = measurement.t_s - t_s_;
    State x_pred;
    Factor S_pred;
    if (!predict(dt, x_pred, S_pred)) {
      result.status = UpdateStatus::kNumericalFailure;
      return;
    }
    // Sigma points recomputed from the predicted mean and factor (they now carry Q).
    SigmaPoints X;
    sigma_points(x_pred, S_pred, X);
    const Eigen::Matrix<double, 3, kSigmaPoints> Y = X.topRows<3>();
    const Eigen::Vector3d y_pred = sigma_mean<3>(Y);

    const Eigen::Matrix3d R = 0.5 * (measurement.R + measurement.R.transpose());
    const Eigen::LLT<Eigen::Matrix3d> r_llt(R);
    if (r_llt.info() != Eigen::Success) {
      result.status = UpdateStatus::kNumericalFailure;  // R must be positive definite here
      return;
    }
    const Eigen::Matrix3d R_sqrt = r_llt.matrixL();
    Eigen::Matrix3d S_y;
    if (!sigma_factor<3>(Y, y_pred, R_sqrt, S_y)) {
      result.status = UpdateStatus::kNumericalFailure;
      return;
    }
    const auto S_y_lower = S_y.triangularView<Eigen::Lower>();
    const Eigen::Vector3d innovation = measurement.p_world - y_pred;
    result.innovation_nis = S_y_lower.solve(innovation).squaredNorm();
    if (!std::isfinite(result.innovation_nis)) {
      result.status = UpdateStatus::kNumericalFailure;
      return;
    }
    if (result.innovation_nis > gate_chi2_ && !gate_open()) {
      result.status = UpdateStatus::kOutlier;
      return;
    }

    Eigen::Matrix<double, kDim, 3> P_xy =
        w_cov0_ * (X.col(0) - x_pred) * (Y.col(0) - y_pred).transpose();
    for (int i = 1; i < kSigmaPoints; ++i) {
      P_xy += w_i_ * (X.col(i) - x_pred) * (Y.col(i) - y_pred).transpose();
    }
    // K^T = S_y^-T (S_y^-1 P_xy^T).
    Eigen::Matrix<double, 3, kDim> K_transpose = S_y_lower.solve(P_xy.transpose());
    S_y.transpose().triangularView<Eigen::Upper>().solveInPlace(K_transpose);
    const Eigen::Matrix<double, kDim, 3> K = K_transpose.transpose();
    const State x_new = x_pred + K * innovation;

    Factor A = Factor::Identity();
    A.leftCols<3>() -= K;
    Eigen::Matrix<double, kDim, kDim + 3> joseph;
    joseph.leftCols<kDim>() = A * S_pred;
    joseph.rightCols<3>() = K * R_sqrt;
    Factor S_new;
    // The factor keeps S S^T positive semi-definite; refuse one whose product
    // rounding leaves singular (absurd streams), as the EKFs do.
    if (!lower_factor_of(joseph, S_new) || !x_new.allFinite() || !S_new.allFinite() ||
        !detail::is_positive_definite(Factor(S_new * S_new.transpose()))) {
      result.status = UpdateStatus::kNumericalFailure;
      return;
    }
    x_ = x_new;
    S_ = S_new;
    t_s_ = measurement.t_s;
    clock_.accept(measurement.t_s);
    result.status = UpdateStatus::kAccepted;
  }

  prediction::FlightModel model_;
  double gap_reset_s_;
  double gate_chi2_;
  double accel_noise_psd_;
  double initial_velocity_sigma_;
  double max_substep_s_;
  double gamma_ = 0.0;
  double w_cov0_ = 0.0;
  double w_i_ = 0.0;

  detail::MeasurementClock clock_;
  bool initialised_ = false;
  Measurement first_;
  State x_ = State::Zero();
  Factor S_ = Factor::Zero();
  double t_s_ = 0.0;
};

}  // namespace

namespace detail {
std::unique_ptr<Estimator> make_ukf_drag(const EstimatorConfig& config) {
  return std::make_unique<UkfDragEstimator>(config);
}
}  // namespace detail

}  // namespace intercept::estimation
