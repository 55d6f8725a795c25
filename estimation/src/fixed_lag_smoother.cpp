// smoother, smoother-magnus: a fixed-lag factor graph solved with Ceres.
//
// Variables: one state x_i = [p, v] (world frame) per accepted frame, at most
// window_states of them, and the shared parameters s, constant over the window:
//   smoother          s = k           (kShared = 1; the flight model without Magnus)
//   smoother-magnus   s = [k, w]      (kShared = 4; w the spin [rad/s], world frame)
// One implementation, templated on the width of s. Factors (all whitened, so
// the cost is 1/2 sum |r|^2):
//   measurement  r = W_i (p_i - z_i),                      W_i = L_i^-1, R_i = L_i L_i^T
//   dynamics     r = L_Q^-1 (x_{i+1} - f(x_i, s, dt_i)),   f: RK4 of acceleration_with_k(v, k, w)
//                (a = g - k |v| v + c_M w x v, c_M = FlightModel::magnus_coefficient(),
//                as ekf-drag-magnus and ceres-drag-magnus; w = 0 for smoother)
//                Q = q [dt^3/3 I, dt^2/2 I; dt^2/2 I, dt I], the discrete white-acceleration
//                noise of PSD q = accel_noise_psd (Bar-Shalom, "continuous white noise
//                acceleration" model), L_Q its Cholesky factor
//   s prior      r = A (s - s_prior),  A^T A the prior information of s:
//                smoother: A = 1 / k_prior_sigma, s_prior = k_prior_mean;
//                smoother-magnus: A = diag(1 / k_prior_sigma, 1 / spin_prior_sigma I3),
//                s_prior = [k_prior_mean, 0]
//   marginal     r = J_m ([x_0, s] - [x_0, s]_lin) + e_m on the oldest state and s
//                (7 wide for smoother, 10 for smoother-magnus)
// The first state has no prior of its own (flat): positions come from the
// measurements and velocities from the dynamics.
//
// Learned prior (EstimatorConfig::prior, flight_prior.hpp), conditioned on the
// two-point velocity v of the second state when it has a conditional part
// (condition_on_velocity, background: the k_prior_* and spin_prior_sigma
// above): smoother takes its k marginal N(mean_k, sigma_k^2) in place of
// k_prior_mean / k_prior_sigma.
// smoother-magnus takes the whole Gaussian over [k, spin in the velocity frame]
// (a "drag" prior: its k marginal only, the spin prior as without one): when
// the second state arrives, its two-point velocity v (the first velocity the
// smoother has) fixes the velocity frame, spin_prior_in_world(prior, v) gives
// the world-frame mean m_w and covariance C_w of [k, w] (k-spin cross-covariance
// included), and the s prior becomes r = L^-1 (s - m_w) with C_w = L L^T
// (Cholesky), kept for the rest of the track (w also starts at its mean).
//
// When a state leaves the window it is marginalised, as in sliding-window VIO
// (e.g. VINS-Mono, OKVIS): the factors touching it are linearised at the
// current estimate, H = J^T J and g = J^T r over [x_0, x_1, s], x_0 is removed
// by the Schur complement H' = H_rr - H_rm H_mm^-1 H_mr, g' = g_r - H_rm H_mm^-1 g_m,
// and (H', g') becomes the prior factor on [x_1, s] with its linearisation point:
// H' = U S U^T, J_m = S^1/2 U^T, e_m = S^-1/2 U^T g'.
//
// The marginal covariance of the newest state and s comes from the same
// linearisation: eliminating the states oldest first (block-tridiagonal
// structure, O(window) small dense solves) leaves the information matrix of
// [x_newest, s], whose LDLT solve against the identity is the covariance in the
// Estimate's layout: [p, v, k] (7x7), or [p, v, k, w] (10x10, spin_world set).
//
// Rejections (state untouched): non-finite t, p or R, or R not symmetric
// positive definite (kNotFinite); a time not after the newest state (kStale).
// Gate: the new position against the newest state propagated to its time,
// S = F_p P F_p^T + Q_pp + R, NIS solved by LDLT. A run of rejections that agree
// with each other restarts the flight from them (flight_recovery.hpp, the
// mechanism the registry wraps every estimator in).
// A solve that does not converge within max_iterations (Ceres NO_CONVERGENCE:
// the fixed iteration budget is the real-time contract), fails (FAILURE), or
// gives a non-finite result, a singular information matrix or a covariance that
// fails the filters' definiteness guard (covariance_guard.hpp) is rolled back:
// kNumericalFailure, the measurement dropped, the estimate exactly the previous
// one (never the unconverged iterate). Converged means Ceres' CONVERGENCE or
// the QuadraticModelExact stop below (USER_SUCCESS). A solve ending with k < 0
// is re-solved with k held at 0 (drag never pushes), w still free.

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
#include "gated_estimator.hpp"
#include "trajectory_fitter.hpp"

namespace intercept::estimation {
namespace {

using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using RowMat6 = Eigen::Matrix<double, 6, 6, Eigen::RowMajor>;
// Row-major (Ceres' Jacobian layout), except for column vectors, which Eigen stores column-major.
template <int Rows, int Cols>
using CeresJacobian =
    Eigen::Matrix<double, Rows, Cols, Cols == 1 ? Eigen::ColMajor : Eigen::RowMajor>;

constexpr double kMaxSubstep = 0.005;  // RK4 sub-step of the dynamics factors [s]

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

// x_{i+1} - f(x_i, s, dt) whitened; s = k (kShared = 1) or [k, w] (kShared = 4).
template <int kShared>
class DynamicsFactor final : public ceres::SizedCostFunction<6, 6, 6, kShared> {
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
    if constexpr (kShared == 4) {
      from.spin_world = Eigen::Vector3d(parameters[2][1], parameters[2][2], parameters[2][3]);
    }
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
    // f(x, s) does not depend on p except through p_next = p + ..., so
    // df/dp = [I; 0] exactly and Jets are needed over [v, s] only (3 + kShared
    // dims; 7 padded to 8 for SIMD packets).
    constexpr int kSeeds = 3 + kShared;
    using Jet = ceres::Jet<double, kShared == 1 ? 4 : 8>;
    prediction::Vector3<Jet> p;
    prediction::Vector3<Jet> v;
    prediction::Vector3<Jet> spin = prediction::Vector3<Jet>::Zero();
    for (int i = 0; i < 3; ++i) {
      p[i] = Jet(from.p_world[i]);
      v[i] = Jet(from.v_world[i], i);
      if constexpr (kShared == 4) spin[i] = Jet(from.spin_world[i], 4 + i);
    }
    detail::propagate(*model_, p, v, Jet(from.k, 3), spin, dt_, kMaxSubstep);
    Eigen::Matrix<double, 6, kSeeds> F;  // d[p, v]_next / d[v, s]
    for (int i = 0; i < 3; ++i) {
      e[i] = x_next[i] - p[i].a;
      e[3 + i] = x_next[3 + i] - v[i].a;
      F.row(i) = p[i].v.template head<kSeeds>().transpose();
      F.row(3 + i) = v[i].v.template head<kSeeds>().transpose();
    }
    if (!e.allFinite() || !F.allFinite()) return false;
    whiten(e);
    Eigen::Map<Vec6>{residuals} = e;
    if (jacobians[0] != nullptr) {
      RowMat6 J;
      J.leftCols<3>().setZero();
      J.topLeftCorner<3, 3>() = -Eigen::Matrix3d::Identity();
      J.rightCols<3>() = -F.template leftCols<3>();
      whiten(J);
      Eigen::Map<RowMat6>{jacobians[0]} = J;
    }
    if (jacobians[1] != nullptr) {
      RowMat6 J = RowMat6::Identity();
      whiten(J);
      Eigen::Map<RowMat6>{jacobians[1]} = J;
    }
    if (jacobians[2] != nullptr) {
      CeresJacobian<6, kShared> J = -F.template rightCols<kShared>();
      whiten(J);
      Eigen::Map<CeresJacobian<6, kShared>>{jacobians[2]} = J;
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

// Gaussian on the shared parameters, whitened: r = A (s - mean), A^T A its information.
template <int kShared>
struct SharedGaussian {
  using Vec = Eigen::Matrix<double, kShared, 1>;
  using Mat = Eigen::Matrix<double, kShared, kShared>;
  Vec mean = Vec::Zero();
  Mat A = Mat::Identity();  // L^-1 for the covariance L L^T
  Mat information() const { return A.transpose() * A; }
};

// The prior factor of that Gaussian (its value may change between solves).
template <int kShared>
class SharedPrior final : public ceres::SizedCostFunction<kShared, kShared> {
 public:
  SharedGaussian<kShared> gaussian;

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const auto& A = gaussian.A;
    if constexpr (kShared == 1) {
      residuals[0] = (parameters[0][0] - gaussian.mean[0]) * A(0, 0);
      if (jacobians != nullptr && jacobians[0] != nullptr) jacobians[0][0] = A(0, 0);
    } else {
      const Eigen::Map<const typename SharedGaussian<kShared>::Vec> s(parameters[0]);
      Eigen::Map<typename SharedGaussian<kShared>::Vec>{residuals} = A * (s - gaussian.mean);
      if (jacobians != nullptr && jacobians[0] != nullptr) {
        Eigen::Map<CeresJacobian<kShared, kShared>>{jacobians[0]} = A;
      }
    }
    return true;
  }
};

// Marginalisation prior on [x (6), s (kShared)]: r = J (y - y_lin) + e.
template <int kShared>
class MarginalPrior final : public ceres::SizedCostFunction<6 + kShared, 6, kShared> {
 public:
  static constexpr int kN = 6 + kShared;
  using VecN = Eigen::Matrix<double, kN, 1>;
  using MatN = Eigen::Matrix<double, kN, kN>;
  MatN J = MatN::Zero();
  VecN e = VecN::Zero();
  VecN y_lin = VecN::Zero();

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    VecN dy;
    for (int i = 0; i < 6; ++i) dy[i] = parameters[0][i] - y_lin[i];
    for (int i = 0; i < kShared; ++i) dy[6 + i] = parameters[1][i] - y_lin[6 + i];
    Eigen::Map<VecN>{residuals} = J * dy + e;
    if (jacobians != nullptr) {
      if (jacobians[0] != nullptr) {
        Eigen::Map<Eigen::Matrix<double, kN, 6, Eigen::RowMajor>>{jacobians[0]} =
            J.template leftCols<6>();
      }
      if (jacobians[1] != nullptr) {
        Eigen::Map<CeresJacobian<kN, kShared>>{jacobians[1]} = J.template rightCols<kShared>();
      }
    }
    return true;
  }
};

template <int kShared>
struct Node {
  double t_s = 0.0;
  std::array<double, 6> x{};
  MeasurementFactor measurement;
  DynamicsFactor<kShared> incoming;  // from the previous state to this one
  ceres::ResidualBlockId measurement_id = nullptr;
  ceres::ResidualBlockId incoming_id = nullptr;
};

template <int kShared>
class FixedLagSmoother final : public detail::GatedEstimator {
  static_assert(kShared == 1 || kShared == 4, "shared parameters: k, or [k, w]");
  static constexpr bool kWithSpin = kShared == 4;
  static constexpr int kN = 6 + kShared;      // [x, s]
  static constexpr int kPair = 12 + kShared;  // [x_i, x_{i+1}, s]
  using VecN = Eigen::Matrix<double, kN, 1>;
  using MatN = Eigen::Matrix<double, kN, kN>;
  using VecPair = Eigen::Matrix<double, kPair, 1>;
  using MatPair = Eigen::Matrix<double, kPair, kPair>;
  using Shared = std::array<double, kShared>;

 public:
  explicit FixedLagSmoother(const EstimatorConfig& config)
      : common_(config.common),
        options_(config.smoother),
        accel_noise_psd_(kWithSpin ? config.smoother.spin_accel_noise_psd
                                   : config.smoother.accel_noise_psd),
        learned_prior_(config.prior),
        model_(model_options(config.common.model)),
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
      Node<kShared>& first = push_node(m);
      track_start_s_ = m.t_s;
      for (int i = 0; i < 3; ++i) {
        first.x[i] = m.p_world[i];
        first.x[3 + i] = 0.0;
      }
      first.measurement_id =
          problem_->AddResidualBlock(&first.measurement, nullptr, first.x.data());
      result.status = restarted ? UpdateStatus::kReset : UpdateStatus::kInitializing;
      return result;
    }

    const double dt = m.t_s - newest().t_s;
    detail::FlightState predicted;
    const bool have_prediction = predict_newest(m, measurement.R, predicted, result);
    if (has_estimate_ && have_prediction && !(result.innovation_nis <= common_.gate_chi2) &&
        !gate_open()) {
      result.status = UpdateStatus::kOutlier;
      return result;
    }

    // Snapshot for a rollback.
    const Shared shared_before = shared_;
    const SharedGaussian<kShared> shared_prior_before = shared_prior_.gaussian;
    for (int i = 0; i < count_; ++i) snapshot_[static_cast<std::size_t>(i)] = node(i).x;

    Node<kShared>& previous = newest();
    Node<kShared>& added = push_node(m);
    if (count_ == 2) {
      const Eigen::Vector3d v = (m.p_world - previous.measurement.m.p_world) / dt;
      for (int i = 0; i < 3; ++i) {
        previous.x[3 + i] = v[i];
        added.x[i] = m.p_world[i];
        added.x[3 + i] = v[i];
      }
      use_learned_prior(v);
    } else {
      for (int i = 0; i < 3; ++i) {
        added.x[i] = have_prediction ? predicted.p_world[i] : m.p_world[i];
        added.x[3 + i] = have_prediction ? predicted.v_world[i] : previous.x[3 + i];
      }
    }
    added.incoming.set(&model_, dt, accel_noise_psd_);
    added.measurement_id = problem_->AddResidualBlock(&added.measurement, nullptr, added.x.data());
    added.incoming_id = problem_->AddResidualBlock(&added.incoming, nullptr, previous.x.data(),
                                                   added.x.data(), shared_.data());

    ceres::Solver::Summary summary;
    ceres::Solve(solver_options_, problem_.get(), &summary);
    if (summary.termination_type != ceres::FAILURE && shared_[0] < 0.0) {
      // Drag never pushes (and the predictor refuses k < 0): re-solve on the bound.
      shared_[0] = 0.0;
      if constexpr (kWithSpin) {
        problem_->SetManifold(shared_.data(), &k_fixed_);  // w stays free
      } else {
        problem_->SetParameterBlockConstant(shared_.data());
      }
      ceres::Solve(solver_options_, problem_.get(), &summary);
      if constexpr (kWithSpin) {
        problem_->SetManifold(shared_.data(), nullptr);
      } else {
        problem_->SetParameterBlockVariable(shared_.data());
      }
    }
    bool ok = (summary.termination_type == ceres::CONVERGENCE ||
               summary.termination_type == ceres::USER_SUCCESS) &&
              std::isfinite(summary.final_cost) &&
              Eigen::Map<const Eigen::Matrix<double, kShared, 1>>(shared_.data()).allFinite();
    for (int i = 0; ok && i < count_; ++i) {
      ok = Eigen::Map<const Vec6>(node(i).x.data()).allFinite();
    }
    const bool marginalise = count_ > options_.window_states;
    MatN prior_H;
    VecN prior_g;
    MatN covariance;
    ok = ok && eliminate(marginalise ? &prior_H : nullptr, &prior_g, covariance);
    if (!ok) {
      remove_newest_blocks();
      --count_;
      shared_ = shared_before;
      shared_prior_.gaussian = shared_prior_before;
      for (int i = 0; i < count_; ++i) node(i).x = snapshot_[static_cast<std::size_t>(i)];
      result.status = UpdateStatus::kNumericalFailure;
      return result;
    }
    if (marginalise) marginalise_oldest(prior_H, prior_g);
    covariance_ = covariance;
    has_estimate_ = true;
    result.status = restarted ? UpdateStatus::kReset : UpdateStatus::kAccepted;
    return result;
  }

  std::optional<Estimate> estimate() const override {
    if (!has_estimate_) return std::nullopt;
    const Node<kShared>& n = newest();
    Estimate estimate;
    estimate.t_s = n.t_s;
    estimate.p_world = Eigen::Vector3d(n.x[0], n.x[1], n.x[2]);
    estimate.v_world = Eigen::Vector3d(n.x[3], n.x[4], n.x[5]);
    estimate.covariance = covariance_;
    estimate.drag_k = shared_[0];
    if constexpr (kWithSpin) estimate.spin_world = spin();
    estimate.track_start_s = track_start_s_;
    return estimate;
  }

  void reset() override {
    ceres::Problem::Options problem_options;
    problem_options.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    problem_options.enable_fast_removal = true;
    problem_options.context = context_.get();  // one thread pool for every reset
    problem_ = std::make_unique<ceres::Problem>(problem_options);
    shared_prior_.gaussian = default_shared_prior();
    for (int i = 0; i < kShared; ++i) {
      shared_[static_cast<std::size_t>(i)] = shared_prior_.gaussian.mean[i];
    }
    problem_->AddParameterBlock(shared_.data(), kShared);
    problem_->AddResidualBlock(&shared_prior_, nullptr, shared_.data());
    head_ = 0;
    count_ = 0;
    has_prior_ = false;
    has_estimate_ = false;
  }

  std::string name() const override { return kWithSpin ? "smoother-magnus" : "smoother"; }
  bool uses_flight_prior() const override { return true; }

 private:
  static prediction::FlightModel::Options model_options(prediction::FlightModel::Options o) {
    if constexpr (!kWithSpin) o.magnus_lift_coefficient = 0.0;  // no spin in this model
    return o;
  }

  Eigen::Vector3d spin() const {
    if constexpr (kWithSpin) {
      return Eigen::Vector3d(shared_[1], shared_[2], shared_[3]);
    } else {
      return Eigen::Vector3d::Zero();
    }
  }

  // The prior on s at the start of a track: the options' (k_prior_*,
  // spin_prior_sigma), with the learned prior's k marginal when one is set.
  SharedGaussian<kShared> default_shared_prior() const {
    SharedGaussian<kShared> prior;
    double k_mean = options_.k_prior_mean;
    double k_sigma = options_.k_prior_sigma;
    if (learned_prior_) {
      k_mean = learned_prior_->k_mean();
      k_sigma = learned_prior_->k_sigma();
    }
    prior.mean.setZero();
    prior.mean[0] = k_mean;
    prior.A.setZero();
    prior.A(0, 0) = 1.0 / k_sigma;
    for (int i = 1; i < kShared; ++i) prior.A(i, i) = 1.0 / options_.spin_prior_sigma;
    return prior;
  }

  // The learned prior at the first velocity v (see the header), conditioned on
  // v when it has a conditional part: smoother and a "drag" prior, its k
  // marginal; smoother-magnus, the whole Gaussian over [k, w] in the world
  // frame of v, w starting at its mean.
  void use_learned_prior(const Eigen::Vector3d& v_world) {
    if (!learned_prior_ || !v_world.allFinite()) return;
    const FlightPrior learned =
        condition_on_velocity(*learned_prior_, v_world, options_.k_prior_mean,
                              options_.k_prior_sigma, options_.spin_prior_sigma);
    SharedGaussian<kShared>& gaussian = shared_prior_.gaussian;
    if constexpr (kWithSpin) {
      if (learned.has_spin()) {
        const WorldSpinPrior world = spin_prior_in_world(learned, v_world);
        typename SharedGaussian<kShared>::Mat C;
        C(0, 0) = learned.covariance(0, 0);
        C.template block<1, 3>(0, 1) = world.k_cross;
        C.template block<3, 1>(1, 0) = world.k_cross.transpose();
        C.template bottomRightCorner<3, 3>() = world.covariance;
        const Eigen::LLT<typename SharedGaussian<kShared>::Mat> llt(C);
        if (llt.info() != Eigen::Success) return;  // keep the default
        gaussian.A = llt.matrixL().solve(SharedGaussian<kShared>::Mat::Identity());
        gaussian.mean[0] = learned.k_mean();
        gaussian.mean.template tail<3>() = world.mean;
        for (int i = 0; i < kShared; ++i) shared_[static_cast<std::size_t>(i)] = gaussian.mean[i];
        return;
      }
    }
    gaussian.mean[0] = learned.k_mean();
    gaussian.A(0, 0) = 1.0 / learned.k_sigma();
    shared_[0] = gaussian.mean[0];
  }

  Node<kShared>& node(int i) {
    return nodes_[(head_ + static_cast<std::size_t>(i)) % nodes_.size()];
  }
  const Node<kShared>& node(int i) const {
    return nodes_[(head_ + static_cast<std::size_t>(i)) % nodes_.size()];
  }
  Node<kShared>& newest() { return node(count_ - 1); }
  const Node<kShared>& newest() const { return node(count_ - 1); }

  Node<kShared>& push_node(const detail::WhitenedMeasurement& m) {
    ++count_;
    Node<kShared>& n = newest();
    n.t_s = m.t_s;
    n.measurement.m = m;
    problem_->AddParameterBlock(n.x.data(), 6);
    return n;
  }

  // The newest state (with s) propagated to the measurement's time; with an
  // estimate, also the NIS of the measurement against it (into result).
  bool predict_newest(const detail::WhitenedMeasurement& m, const Eigen::Matrix3d& R,
                      detail::FlightState& predicted, UpdateResult& result) const {
    const Node<kShared>& n = newest();
    detail::FlightState from;
    from.t_s = n.t_s;
    from.p_world = Eigen::Vector3d(n.x[0], n.x[1], n.x[2]);
    from.v_world = Eigen::Vector3d(n.x[3], n.x[4], n.x[5]);
    from.k = shared_[0];
    from.spin_world = spin();
    detail::PropagationJacobian F;
    if (!detail::propagate_with_jacobian(model_, from, m.t_s, kMaxSubstep, kWithSpin, predicted,
                                         &F)) {
      return false;
    }
    if (!has_estimate_) return true;
    const double dt = m.t_s - n.t_s;
    const Eigen::Matrix<double, 3, kN> F_p = F.topRows<3>();
    const Eigen::Matrix3d Q_pp =
        Eigen::Matrix3d::Identity() * (accel_noise_psd_ * dt * dt * dt / 3.0);
    const Eigen::Matrix3d S = F_p * covariance_ * F_p.transpose() + Q_pp + R;
    const Eigen::Vector3d innovation = m.p_world - predicted.p_world;
    const Eigen::LDLT<Eigen::Matrix3d> ldlt(0.5 * (S + S.transpose()));
    if (ldlt.info() == Eigen::Success && ldlt.isPositive()) {
      result.innovation_nis = innovation.dot(ldlt.solve(innovation));
    }
    return true;
  }

  void add_measurement(const Node<kShared>& n, MatN& M, VecN& g) const {
    const Eigen::Vector3d p(n.x[0], n.x[1], n.x[2]);
    const Eigen::Matrix3d& W = n.measurement.m.W;
    const Eigen::Vector3d r = W * (p - n.measurement.m.p_world);
    M.template topLeftCorner<3, 3>() += W.transpose() * W;
    g.template head<3>() += W.transpose() * r;
  }

  // Linearises all factors at the current estimate and eliminates the states
  // oldest first. prior_H / prior_g (optional): the Schur complement of the
  // factors touching the oldest state (its marginalisation prior on [x_1, s]).
  bool eliminate(MatN* prior_H, VecN* prior_g, MatN& covariance) const {
    MatN M = MatN::Zero();
    VecN g = VecN::Zero();
    if (has_prior_) {
      const Node<kShared>& first = node(0);
      const double* parameters[2] = {first.x.data(), shared_.data()};
      VecN r;
      Eigen::Matrix<double, kN, 6, Eigen::RowMajor> Jx;
      CeresJacobian<kN, kShared> Js;
      double* jacobians[2] = {Jx.data(), Js.data()};
      prior_.Evaluate(parameters, r.data(), jacobians);
      MatN J;
      J << Jx, Js;
      M += J.transpose() * J;
      g += J.transpose() * r;
    }
    add_measurement(node(0), M, g);
    for (int i = 0; i + 1 < count_; ++i) {
      const Node<kShared>& a = node(i);
      const Node<kShared>& b = node(i + 1);
      const double* parameters[3] = {a.x.data(), b.x.data(), shared_.data()};
      Vec6 r;
      RowMat6 Ja;
      RowMat6 Jb;
      CeresJacobian<6, kShared> Js;
      double* jacobians[3] = {Ja.data(), Jb.data(), Js.data()};
      if (!b.incoming.Evaluate(parameters, r.data(), jacobians)) return false;
      Eigen::Matrix<double, 6, kPair> J;
      J << Ja, Jb, Js;
      MatPair H = J.transpose() * J;
      VecPair h = J.transpose() * r;
      H.template topLeftCorner<6, 6>() += M.template topLeftCorner<6, 6>();
      H.template block<6, kShared>(0, 12) += M.template block<6, kShared>(0, 6);
      H.template block<kShared, 6>(12, 0) += M.template block<kShared, 6>(6, 0);
      H.template bottomRightCorner<kShared, kShared>() +=
          M.template bottomRightCorner<kShared, kShared>();
      h.template head<6>() += g.template head<6>();
      h.template tail<kShared>() += g.template tail<kShared>();
      const Eigen::LDLT<Mat6> A(H.template topLeftCorner<6, 6>());
      if (A.info() != Eigen::Success || !A.isPositive()) return false;
      const Eigen::Matrix<double, 6, kN> B = H.template topRightCorner<6, kN>();
      M = H.template bottomRightCorner<kN, kN>() - B.transpose() * A.solve(B);
      g = h.template tail<kN>() - B.transpose() * A.solve(h.template head<6>());
      M = 0.5 * (M + M.transpose()).eval();
      if (i == 0 && prior_H != nullptr) {
        *prior_H = M;
        *prior_g = g;
      }
      add_measurement(b, M, g);
    }
    M.template bottomRightCorner<kShared, kShared>() += shared_prior_.gaussian.information();
    const Eigen::LDLT<MatN> information(M);
    if (information.info() != Eigen::Success || !information.isPositive()) return false;
    covariance = detail::symmetrised<MatN>(information.solve(MatN::Identity()));
    return detail::is_positive_definite(covariance);
  }

  // Residual blocks are removed one by one in a fixed order before their
  // parameter block: RemoveParameterBlock would drop them in the order of a
  // pointer-keyed hash set, making the residual order (and the last bits of
  // every sum) depend on addresses. This way two smoothers fed the same data agree
  // exactly.
  void remove_newest_blocks() {
    Node<kShared>& n = newest();
    problem_->RemoveResidualBlock(n.incoming_id);
    problem_->RemoveResidualBlock(n.measurement_id);
    problem_->RemoveParameterBlock(n.x.data());
    n.incoming_id = nullptr;
    n.measurement_id = nullptr;
  }
  void remove_oldest_blocks() {
    Node<kShared>& oldest = node(0);
    Node<kShared>& second = node(1);
    if (has_prior_) problem_->RemoveResidualBlock(prior_id_);
    problem_->RemoveResidualBlock(second.incoming_id);
    problem_->RemoveResidualBlock(oldest.measurement_id);
    problem_->RemoveParameterBlock(oldest.x.data());
    prior_id_ = nullptr;
    second.incoming_id = nullptr;
    oldest.measurement_id = nullptr;
  }

  // Replaces the oldest state by the prior (H, g) on [x_1, s] linearised here.
  void marginalise_oldest(const MatN& H, const VecN& g) {
    remove_oldest_blocks();
    head_ = (head_ + 1) % nodes_.size();
    --count_;
    const Eigen::SelfAdjointEigenSolver<MatN> eigen(H);
    const VecN lambda = eigen.eigenvalues();
    const double threshold = 1e-12 * std::max(lambda.maxCoeff(), 1e-300);
    Node<kShared>& first = node(0);
    for (int j = 0; j < kN; ++j) {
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
    for (int i = 0; i < kShared; ++i) prior_.y_lin[6 + i] = shared_[static_cast<std::size_t>(i)];
    prior_id_ = problem_->AddResidualBlock(&prior_, nullptr, first.x.data(), shared_.data());
    has_prior_ = true;
  }

  CommonOptions common_;
  SmootherOptions options_;
  double accel_noise_psd_;  // accel_noise_psd, or spin_accel_noise_psd for smoother-magnus
  std::optional<FlightPrior> learned_prior_;
  prediction::FlightModel model_;
  SharedPrior<kShared> shared_prior_;
  MarginalPrior<kShared> prior_;
  ceres::SubsetManifold k_fixed_{kShared, {0}};  // smoother-magnus on the k >= 0 bound
  ceres::ResidualBlockId prior_id_ = nullptr;
  std::vector<Node<kShared>> nodes_;
  std::vector<std::array<double, 6>> snapshot_;
  std::unique_ptr<ceres::Context> context_{ceres::Context::Create()};
  std::unique_ptr<ceres::Problem> problem_;
  QuadraticModelExact stop_when_exact_;
  ceres::Solver::Options solver_options_;
  Shared shared_{};  // k, or [k, w]
  std::size_t head_ = 0;
  int count_ = 0;
  bool has_prior_ = false;
  bool has_estimate_ = false;
  MatN covariance_ = MatN::Zero();
  double track_start_s_ = 0.0;  // the first measurement since the last reset
};

}  // namespace

namespace detail {

std::unique_ptr<Estimator> make_smoother(const EstimatorConfig& config) {
  return std::make_unique<FixedLagSmoother<1>>(config);
}

std::unique_ptr<Estimator> make_smoother_magnus(const EstimatorConfig& config) {
  return std::make_unique<FixedLagSmoother<4>>(config);
}

}  // namespace detail
}  // namespace intercept::estimation
