// smoother: a fixed-lag factor graph solved with Ceres.
//
// Variables: one state x_i = [p, v] (world frame) per accepted frame, at most
// window_states of them, and the drag parameter k shared by all. Factors
// (all whitened, so the cost is 1/2 sum |r|^2):
//   measurement  r = W_i (p_i - z_i),                      W_i = L_i^-1, R_i = L_i L_i^T
//   dynamics     r = L_Q^-1 (x_{i+1} - f(x_i, k, dt_i)),   f: RK4 of acceleration_with_k
//                Q = q [dt^3/3 I, dt^2/2 I; dt^2/2 I, dt I], the discrete white-acceleration
//                noise of PSD q = accel_noise_psd (Bar-Shalom, "continuous white noise
//                acceleration" model), L_Q its Cholesky factor
//   k prior      r = (k - k_prior_mean) / k_prior_sigma
//   marginal     r = J_m ([x_0, k] - [x_0, k]_lin) + e_m on the oldest state and k
// The first state has no prior of its own (flat): positions come from the
// measurements and velocities from the dynamics.
//
// When a state leaves the window it is marginalised, as in sliding-window VIO
// (e.g. VINS-Mono, OKVIS): the factors touching it are linearised at the
// current estimate, H = J^T J and g = J^T r over [x_0, x_1, k], x_0 is removed
// by the Schur complement H' = H_rr - H_rm H_mm^-1 H_mr, g' = g_r - H_rm H_mm^-1 g_m,
// and (H', g') becomes the prior factor on [x_1, k] with its linearisation point:
// H' = U S U^T, J_m = S^1/2 U^T, e_m = S^-1/2 U^T g'.
//
// The marginal covariance of the newest state and k comes from the same
// linearisation: eliminating the states oldest first (block-tridiagonal
// structure, O(window) small dense solves) leaves the information matrix of
// [x_newest, k], whose LDLT solve against the identity is the 7x7 covariance.
//
// Rejections (state untouched): non-finite t, p or R, or R not symmetric
// positive definite (kNotFinite); a time not after the newest state (kStale).
// Gate: the new position against the newest state propagated to its time,
// S = F_p P F_p^T + Q_pp + R, NIS solved by LDLT. After kMaxConsecutiveOutliers
// rejections in a row the next measurement is let through (no lock-out).
// A solve that does not converge within max_iterations (Ceres NO_CONVERGENCE:
// the fixed iteration budget is the real-time contract), fails (FAILURE), or
// gives a non-finite result, a singular information matrix or a covariance that
// fails the filters' definiteness guard (covariance_guard.hpp) is rolled back:
// kNumericalFailure, the measurement dropped, the estimate exactly the previous
// one (never the unconverged iterate). Converged means Ceres' CONVERGENCE or
// the QuadraticModelExact stop below (USER_SUCCESS).

#include <ceres/ceres.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <optional>
#include <vector>

#include "covariance_guard.hpp"
#include "estimator_factories.hpp"
#include "trajectory_fitter.hpp"

namespace intercept::estimation {
namespace {

using Vec6 = Eigen::Matrix<double, 6, 1>;
using Vec7 = Eigen::Matrix<double, 7, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Mat7 = Eigen::Matrix<double, 7, 7>;
using Mat13 = Eigen::Matrix<double, 13, 13>;
using Vec13 = Eigen::Matrix<double, 13, 1>;
using RowMat6 = Eigen::Matrix<double, 6, 6, Eigen::RowMajor>;

constexpr double kMaxSubstep = 0.005;  // RK4 sub-step of the dynamics factors [s]
constexpr int kMaxConsecutiveOutliers = 5;

// Stops Levenberg-Marquardt once a successful, essentially undamped step
// (mu = 1 / radius <= 1e-3 on the Jacobi-scaled system) decreased the cost by
// what the Gauss-Newton model predicted to within 1e-3 (gain ratio rho): the
// model is then exact over the step, the step reached its minimum, and a
// further linear solve would only confirm it. Ends with USER_SUCCESS.
class QuadraticModelExact final : public ceres::IterationCallback {
 public:
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    if (s.iteration >= 1 && s.step_is_successful && std::abs(1.0 - s.relative_decrease) < 1e-3 &&
        s.trust_region_radius >= 3e3) {
      return ceres::SOLVER_TERMINATE_SUCCESSFULLY;
    }
    return ceres::SOLVER_CONTINUE;
  }
};

class MeasurementFactor final : public ceres::SizedCostFunction<3, 6> {
 public:
  detail::WhitenedMeasurement m;

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const Eigen::Map<const Eigen::Vector3d> p(parameters[0]);
    const Eigen::Vector3d r = m.W * (p - m.p_world);
    Eigen::Map<Eigen::Vector3d>{residuals} = r;
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, 3, 6, Eigen::RowMajor>> J(jacobians[0]);
      J.leftCols<3>() = m.W;
      J.rightCols<3>().setZero();
    }
    return std::isfinite(r.squaredNorm());  // overflow is an evaluation failure
  }
};

class DynamicsFactor final : public ceres::SizedCostFunction<6, 6, 6, 1> {
 public:
  void set(const prediction::FlightModel* model, double dt, double q) {
    model_ = model;
    dt_ = dt;
    const double l11 = std::sqrt(q * dt * dt * dt / 3.0);
    const double l21 = q * dt * dt / 2.0 / l11;
    const double l22 = std::sqrt(q * dt) / 2.0;
    a_ = 1.0 / l11;
    c_ = -l21 / (l11 * l22);
    d_ = 1.0 / l22;
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    detail::FlightState from;
    from.p_world = Eigen::Vector3d(parameters[0][0], parameters[0][1], parameters[0][2]);
    from.v_world = Eigen::Vector3d(parameters[0][3], parameters[0][4], parameters[0][5]);
    from.k = parameters[2][0];
    detail::FlightState to;
    Vec6 e;
    const Eigen::Map<const Vec6> x_next(parameters[1]);
    if (jacobians == nullptr) {
      to = from;
      detail::propagate(*model_, to.p_world, to.v_world, to.k, to.spin_world, dt_, kMaxSubstep);
      e << x_next.head<3>() - to.p_world, x_next.tail<3>() - to.v_world;
      whiten(e);
      Eigen::Map<Vec6>{residuals} = e;
      return e.allFinite();
    }
    // f(x, k) does not depend on p except through p_next = p + ..., so
    // df/dp = [I; 0] exactly and Jets are needed over [v, k] only (4 dims).
    using Jet = ceres::Jet<double, 4>;
    prediction::Vector3<Jet> p;
    prediction::Vector3<Jet> v;
    const prediction::Vector3<Jet> spin = prediction::Vector3<Jet>::Zero();
    for (int i = 0; i < 3; ++i) {
      p[i] = Jet(from.p_world[i]);
      v[i] = Jet(from.v_world[i], i);
    }
    detail::propagate(*model_, p, v, Jet(from.k, 3), spin, dt_, kMaxSubstep);
    Eigen::Matrix<double, 6, 4> F;  // d[p, v]_next / d[v, k]
    for (int i = 0; i < 3; ++i) {
      e[i] = x_next[i] - p[i].a;
      e[3 + i] = x_next[3 + i] - v[i].a;
      F.row(i) = p[i].v.transpose();
      F.row(3 + i) = v[i].v.transpose();
    }
    if (!e.allFinite() || !F.allFinite()) return false;
    whiten(e);
    Eigen::Map<Vec6>{residuals} = e;
    if (jacobians[0] != nullptr) {
      RowMat6 J;
      J.leftCols<3>().setZero();
      J.topLeftCorner<3, 3>() = -Eigen::Matrix3d::Identity();
      J.rightCols<3>() = -F.leftCols<3>();
      whiten(J);
      Eigen::Map<RowMat6>{jacobians[0]} = J;
    }
    if (jacobians[1] != nullptr) {
      RowMat6 J = RowMat6::Identity();
      whiten(J);
      Eigen::Map<RowMat6>{jacobians[1]} = J;
    }
    if (jacobians[2] != nullptr) {
      Vec6 J = -F.col(3);
      whiten(J);
      Eigen::Map<Vec6>{jacobians[2]} = J;
    }
    return true;
  }

 private:
  // Applies L_Q^-1 (per axis [a 0; c d] on the (p_j, v_j) pair) to the rows of M.
  template <typename M>
  void whiten(M& rows) const {
    for (int j = 0; j < 3; ++j) {
      const auto p_row = rows.row(j).eval();
      rows.row(3 + j) = c_ * p_row + d_ * rows.row(3 + j);
      rows.row(j) = a_ * p_row;
    }
  }

  const prediction::FlightModel* model_ = nullptr;
  double dt_ = 0.0;
  double a_ = 0.0;
  double c_ = 0.0;
  double d_ = 0.0;
};

class KPrior final : public ceres::SizedCostFunction<1, 1> {
 public:
  KPrior(double mean, double sigma) : mean_(mean), inverse_sigma_(1.0 / sigma) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    residuals[0] = (parameters[0][0] - mean_) * inverse_sigma_;
    if (jacobians != nullptr && jacobians[0] != nullptr) jacobians[0][0] = inverse_sigma_;
    return true;
  }
  double inverse_sigma() const { return inverse_sigma_; }

 private:
  double mean_;
  double inverse_sigma_;
};

// Marginalisation prior on [x (6), k (1)]: r = J (y - y_lin) + e.
class MarginalPrior final : public ceres::SizedCostFunction<7, 6, 1> {
 public:
  Mat7 J = Mat7::Zero();
  Vec7 e = Vec7::Zero();
  Vec7 y_lin = Vec7::Zero();

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    Vec7 dy;
    for (int i = 0; i < 6; ++i) dy[i] = parameters[0][i] - y_lin[i];
    dy[6] = parameters[1][0] - y_lin[6];
    Eigen::Map<Vec7>{residuals} = J * dy + e;
    if (jacobians != nullptr) {
      if (jacobians[0] != nullptr) {
        Eigen::Map<Eigen::Matrix<double, 7, 6, Eigen::RowMajor>>{jacobians[0]} = J.leftCols<6>();
      }
      if (jacobians[1] != nullptr) Eigen::Map<Vec7>{jacobians[1]} = J.col(6);
    }
    return true;
  }
};

struct Node {
  double t_s = 0.0;
  std::array<double, 6> x{};
  MeasurementFactor measurement;
  DynamicsFactor incoming;  // from the previous state to this one
  ceres::ResidualBlockId measurement_id = nullptr;
  ceres::ResidualBlockId incoming_id = nullptr;
};

class FixedLagSmoother final : public Estimator {
 public:
  explicit FixedLagSmoother(const EstimatorConfig& config)
      : common_(config.common),
        options_(config.smoother),
        model_(model_options(config.common.model)),
        k_prior_(config.smoother.k_prior_mean, config.smoother.k_prior_sigma),
        nodes_(static_cast<std::size_t>(config.smoother.window_states) + 1),
        snapshot_(nodes_.size()) {
    solver_options_.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
    solver_options_.sparse_linear_algebra_library_type = ceres::EIGEN_SPARSE;
    solver_options_.max_num_iterations = options_.max_iterations;
    solver_options_.num_threads = 1;
    solver_options_.logging_type = ceres::SILENT;
    solver_options_.minimizer_progress_to_stdout = false;
    solver_options_.callbacks.push_back(&stop_when_exact_);
    reset();
  }

  UpdateResult update(const Measurement& measurement) override {
    UpdateResult result;
    result.gate = common_.gate_chi2;
    detail::WhitenedMeasurement m;
    if (!detail::whiten(measurement, m)) {
      result.status = UpdateStatus::kNotFinite;
      return result;
    }
    if (count_ > 0 && !(m.t_s > newest().t_s)) {
      result.status = UpdateStatus::kStale;
      return result;
    }
    bool restarted = false;
    if (count_ > 0 && m.t_s - newest().t_s > common_.gap_reset_s) {
      reset();
      restarted = true;
    }
    if (count_ == 0) {
      Node& first = push_node(m);
      track_start_s_ = m.t_s;
      for (int i = 0; i < 3; ++i) {
        first.x[i] = m.p_world[i];
        first.x[3 + i] = 0.0;
      }
      first.measurement_id =
          problem_->AddResidualBlock(&first.measurement, nullptr, first.x.data());
      consecutive_outliers_ = 0;
      result.status = restarted ? UpdateStatus::kReset : UpdateStatus::kInitializing;
      return result;
    }

    const double dt = m.t_s - newest().t_s;
    detail::FlightState predicted;
    const bool have_prediction = predict_newest(m, measurement.R, predicted, result);
    if (has_estimate_ && have_prediction && !(result.innovation_nis <= common_.gate_chi2) &&
        consecutive_outliers_ < kMaxConsecutiveOutliers) {
      ++consecutive_outliers_;
      result.status = UpdateStatus::kOutlier;
      return result;
    }

    // Snapshot for a rollback.
    const double k_before = k_;
    for (int i = 0; i < count_; ++i) snapshot_[static_cast<std::size_t>(i)] = node(i).x;

    Node& previous = newest();
    Node& added = push_node(m);
    if (count_ == 2) {
      const Eigen::Vector3d v = (m.p_world - previous.measurement.m.p_world) / dt;
      for (int i = 0; i < 3; ++i) {
        previous.x[3 + i] = v[i];
        added.x[i] = m.p_world[i];
        added.x[3 + i] = v[i];
      }
    } else {
      for (int i = 0; i < 3; ++i) {
        added.x[i] = have_prediction ? predicted.p_world[i] : m.p_world[i];
        added.x[3 + i] = have_prediction ? predicted.v_world[i] : previous.x[3 + i];
      }
    }
    added.incoming.set(&model_, dt, options_.accel_noise_psd);
    added.measurement_id = problem_->AddResidualBlock(&added.measurement, nullptr, added.x.data());
    added.incoming_id = problem_->AddResidualBlock(&added.incoming, nullptr, previous.x.data(),
                                                   added.x.data(), &k_);

    ceres::Solver::Summary summary;
    ceres::Solve(solver_options_, problem_.get(), &summary);
    if (summary.termination_type != ceres::FAILURE && k_ < 0.0) {
      // Drag never pushes (and the predictor refuses k < 0): re-solve on the bound.
      k_ = 0.0;
      problem_->SetParameterBlockConstant(&k_);
      ceres::Solve(solver_options_, problem_.get(), &summary);
      problem_->SetParameterBlockVariable(&k_);
    }
    bool ok = (summary.termination_type == ceres::CONVERGENCE ||
               summary.termination_type == ceres::USER_SUCCESS) &&
              std::isfinite(summary.final_cost) && std::isfinite(k_);
    for (int i = 0; ok && i < count_; ++i) {
      ok = Eigen::Map<const Vec6>(node(i).x.data()).allFinite();
    }
    const bool marginalise = count_ > options_.window_states;
    Mat7 prior_H;
    Vec7 prior_g;
    Mat7 covariance;
    ok = ok && eliminate(marginalise ? &prior_H : nullptr, &prior_g, covariance);
    if (!ok) {
      remove_newest_blocks();
      --count_;
      k_ = k_before;
      for (int i = 0; i < count_; ++i) node(i).x = snapshot_[static_cast<std::size_t>(i)];
      result.status = UpdateStatus::kNumericalFailure;
      return result;
    }
    if (marginalise) marginalise_oldest(prior_H, prior_g);
    covariance_ = covariance;
    has_estimate_ = true;
    consecutive_outliers_ = 0;
    result.status = restarted ? UpdateStatus::kReset : UpdateStatus::kAccepted;
    return result;
  }

  std::optional<Estimate> estimate() const override {
    if (!has_estimate_) return std::nullopt;
    const Node& n = newest();
    Estimate estimate;
    estimate.t_s = n.t_s;
    estimate.p_world = Eigen::Vector3d(n.x[0], n.x[1], n.x[2]);
    estimate.v_world = Eigen::Vector3d(n.x[3], n.x[4], n.x[5]);
    estimate.covariance = covariance_;
    estimate.drag_k = k_;
    estimate.track_start_s = track_start_s_;
    return estimate;
  }

  void reset() override {
    ceres::Problem::Options problem_options;
    problem_options.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    problem_options.enable_fast_removal = true;
    problem_options.context = context_.get();  // one thread pool for every reset
    problem_ = std::make_unique<ceres::Problem>(problem_options);
    k_ = options_.k_prior_mean;
    problem_->AddParameterBlock(&k_, 1);
    problem_->AddResidualBlock(&k_prior_, nullptr, &k_);
    head_ = 0;
    count_ = 0;
    has_prior_ = false;
    has_estimate_ = false;
    consecutive_outliers_ = 0;
  }

  std::string name() const override { return "smoother"; }

 private:
  static prediction::FlightModel::Options model_options(prediction::FlightModel::Options o) {
    o.magnus_lift_coefficient = 0.0;  // no spin in this model
    return o;
  }

  Node& node(int i) { return nodes_[(head_ + static_cast<std::size_t>(i)) % nodes_.size()]; }
  const Node& node(int i) const {
    return nodes_[(head_ + static_cast<std::size_t>(i)) % nodes_.size()];
  }
  Node& newest() { return node(count_ - 1); }
  const Node& newest() const { return node(count_ - 1); }

  Node& push_node(const detail::WhitenedMeasurement& m) {
    ++count_;
    Node& n = newest();
    n.t_s = m.t_s;
    n.measurement.m = m;
    problem_->AddParameterBlock(n.x.data(), 6);
    return n;
  }

  // The newest state (with k) propagated to the measurement's time; with an
  // estimate, also the NIS of the measurement against it (into result).
  bool predict_newest(const detail::WhitenedMeasurement& m, const Eigen::Matrix3d& R,
                      detail::FlightState& predicted, UpdateResult& result) const {
    const Node& n = newest();
    detail::FlightState from;
    from.t_s = n.t_s;
    from.p_world = Eigen::Vector3d(n.x[0], n.x[1], n.x[2]);
    from.v_world = Eigen::Vector3d(n.x[3], n.x[4], n.x[5]);
    from.k = k_;
    detail::PropagationJacobian F;
    if (!detail::propagate_with_jacobian(model_, from, m.t_s, kMaxSubstep, false, predicted, &F)) {
      return false;
    }
    if (!has_estimate_) return true;
    const double dt = m.t_s - n.t_s;
    const Eigen::Matrix<double, 3, 7> F_p = F.topRows<3>();
    const Eigen::Matrix3d Q_pp =
        Eigen::Matrix3d::Identity() * (options_.accel_noise_psd * dt * dt * dt / 3.0);
    const Eigen::Matrix3d S = F_p * covariance_ * F_p.transpose() + Q_pp + R;
    const Eigen::Vector3d innovation = m.p_world - predicted.p_world;
    const Eigen::LDLT<Eigen::Matrix3d> ldlt(0.5 * (S + S.transpose()));
    if (ldlt.info() == Eigen::Success && ldlt.isPositive()) {
      result.innovation_nis = innovation.dot(ldlt.solve(innovation));
    }
    return true;
  }

  void add_measurement(const Node& n, Mat7& M, Vec7& g) const {
    const Eigen::Vector3d p(n.x[0], n.x[1], n.x[2]);
    const Eigen::Matrix3d& W = n.measurement.m.W;
    const Eigen::Vector3d r = W * (p - n.measurement.m.p_world);
    M.topLeftCorner<3, 3>() += W.transpose() * W;
    g.head<3>() += W.transpose() * r;
  }

  // Linearises all factors at the current estimate and eliminates the states
  // oldest first. prior_H / prior_g (optional): the Schur complement of the
  // factors touching the oldest state (its marginalisation prior on [x_1, k]).
  bool eliminate(Mat7* prior_H, Vec7* prior_g, Mat7& covariance) const {
    Mat7 M = Mat7::Zero();
    Vec7 g = Vec7::Zero();
    if (has_prior_) {
      const Node& first = node(0);
      const double* parameters[2] = {first.x.data(), &k_};
      Vec7 r;
      Eigen::Matrix<double, 7, 6, Eigen::RowMajor> Jx;
      Vec7 Jk;
      double* jacobians[2] = {Jx.data(), Jk.data()};
      prior_.Evaluate(parameters, r.data(), jacobians);
      Eigen::Matrix<double, 7, 7> J;
      J << Jx, Jk;
      M += J.transpose() * J;
      g += J.transpose() * r;
    }
    add_measurement(node(0), M, g);
    for (int i = 0; i + 1 < count_; ++i) {
      const Node& a = node(i);
      const Node& b = node(i + 1);
      const double* parameters[3] = {a.x.data(), b.x.data(), &k_};
      Vec6 r;
      RowMat6 Ja;
      RowMat6 Jb;
      Vec6 Jk;
      double* jacobians[3] = {Ja.data(), Jb.data(), Jk.data()};
      if (!b.incoming.Evaluate(parameters, r.data(), jacobians)) return false;
      Eigen::Matrix<double, 6, 13> J;
      J << Ja, Jb, Jk;
      Mat13 H = J.transpose() * J;
      Vec13 h = J.transpose() * r;
      H.topLeftCorner<6, 6>() += M.topLeftCorner<6, 6>();
      H.block<6, 1>(0, 12) += M.block<6, 1>(0, 6);
      H.block<1, 6>(12, 0) += M.block<1, 6>(6, 0);
      H(12, 12) += M(6, 6);
      h.head<6>() += g.head<6>();
      h[12] += g[6];
      const Eigen::LDLT<Mat6> A(H.topLeftCorner<6, 6>());
      if (A.info() != Eigen::Success || !A.isPositive()) return false;
      const Eigen::Matrix<double, 6, 7> B = H.topRightCorner<6, 7>();
      M = H.bottomRightCorner<7, 7>() - B.transpose() * A.solve(B);
      g = h.tail<7>() - B.transpose() * A.solve(h.head<6>());
      M = 0.5 * (M + M.transpose()).eval();
      if (i == 0 && prior_H != nullptr) {
        *prior_H = M;
        *prior_g = g;
      }
      add_measurement(b, M, g);
    }
    M(6, 6) += k_prior_.inverse_sigma() * k_prior_.inverse_sigma();
    const Eigen::LDLT<Mat7> information(M);
    if (information.info() != Eigen::Success || !information.isPositive()) return false;
    covariance = detail::symmetrised<Mat7>(information.solve(Mat7::Identity()));
    return detail::is_positive_definite(covariance);
  }

  // Residual blocks are removed one by one in a fixed order before their
  // parameter block: RemoveParameterBlock would drop them in the order of a
  // pointer-keyed hash set, making the residual order (and the last bits of
  // every sum) depend on addresses. This way two smoothers fed the same data agree
  // exactly.
  void remove_newest_blocks() {
    Node& n = newest();
    problem_->RemoveResidualBlock(n.incoming_id);
    problem_->RemoveResidualBlock(n.measurement_id);
    problem_->RemoveParameterBlock(n.x.data());
    n.incoming_id = nullptr;
    n.measurement_id = nullptr;
  }
  void remove_oldest_blocks() {
    Node& oldest = node(0);
    Node& second = node(1);
    if (has_prior_) problem_->RemoveResidualBlock(prior_id_);
    problem_->RemoveResidualBlock(second.incoming_id);
    problem_->RemoveResidualBlock(oldest.measurement_id);
    problem_->RemoveParameterBlock(oldest.x.data());
    prior_id_ = nullptr;
    second.incoming_id = nullptr;
    oldest.measurement_id = nullptr;
  }

  // Replaces the oldest state by the prior (H, g) on [x_1, k] linearised here.
  void marginalise_oldest(const Mat7& H, const Vec7& g) {
    remove_oldest_blocks();
    head_ = (head_ + 1) % nodes_.size();
    --count_;
    const Eigen::SelfAdjointEigenSolver<Mat7> eigen(H);
    const Vec7 lambda = eigen.eigenvalues();
    const double threshold = 1e-12 * std::max(lambda.maxCoeff(), 1e-300);
    Node& first = node(0);
    for (int j = 0; j < 7; ++j) {
      if (lambda[j] > threshold) {
        const double s = std::sqrt(lambda[j]);
        prior_.J.row(j) = s * eigen.eigenvectors().col(j).transpose();
        prior_.e[j] = eigen.eigenvectors().col(j).dot(g) / s;
      } else {
        prior_.J.row(j).setZero();
        prior_.e[j] = 0.0;
      }
    }
    for (int i = 0; i < 6; ++i) prior_.y_lin[i] = first.x[i];
    prior_.y_lin[6] = k_;
    prior_id_ = problem_->AddResidualBlock(&prior_, nullptr, first.x.data(), &k_);
    has_prior_ = true;
  }

  CommonOptions common_;
  SmootherOptions options_;
  prediction::FlightModel model_;
  KPrior k_prior_;
  MarginalPrior prior_;
  ceres::ResidualBlockId prior_id_ = nullptr;
  std::vector<Node> nodes_;
  std::vector<std::array<double, 6>> snapshot_;
  std::unique_ptr<ceres::Context> context_{ceres::Context::Create()};
  std::unique_ptr<ceres::Problem> problem_;
  QuadraticModelExact stop_when_exact_;
  ceres::Solver::Options solver_options_;
  double k_ = 0.0;
  std::size_t head_ = 0;
  int count_ = 0;
  bool has_prior_ = false;
  bool has_estimate_ = false;
  Mat7 covariance_ = Mat7::Zero();
  double track_start_s_ = 0.0;  // the first measurement since the last reset
  int consecutive_outliers_ = 0;
};

}  // namespace

namespace detail {

std::unique_ptr<Estimator> make_smoother(const EstimatorConfig& config) {
  return std::make_unique<FixedLagSmoother>(config);
}

}  // namespace detail
}  // namespace intercept::estimation
