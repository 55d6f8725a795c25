// Batch trajectory fit (trajectory_fit.hpp) and the shared fitter machinery
// (trajectory_fitter.hpp) used by the ceres-drag estimators.

#include "intercept/estimation/trajectory_fit.hpp"

#include <ceres/ceres.h>

#include <Eigen/Cholesky>
#include <Eigen/QR>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>
#include <utility>
#include <vector>

#include "covariance_guard.hpp"
#include "intercept/prediction/error.hpp"
#include "trajectory_fitter.hpp"

namespace intercept::estimation {
namespace detail {
namespace {

using prediction::Vector3;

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

// ---------------------------------------------------------------------------
// The measurement residual block: all measurements, one shared integration.
class TrajectoryCost final : public ceres::CostFunction {
 public:
  TrajectoryCost(const prediction::FlightModel* model, bool fit_spin)
      : model_(model), fit_spin_(fit_spin) {
    mutable_parameter_block_sizes()->push_back(6);
    mutable_parameter_block_sizes()->push_back(1);
    if (fit_spin_) mutable_parameter_block_sizes()->push_back(3);
  }

  void set(std::span<const WhitenedMeasurement> measurements, double t_ref, double max_step,
           double huber_scale, double spin_scale) {
    measurements_ = measurements;
    set_num_residuals(3 * static_cast<int>(measurements.size()));
    huber_ = huber_scale;
    spin_scale_ = spin_scale;
    forward_.clear();
    backward_.clear();
    double t = t_ref;
    for (std::size_t i = 0; i < measurements.size(); ++i) {
      if (measurements[i].t_s < t_ref) continue;
      forward_.push_back(leg(static_cast<int>(i), measurements[i].t_s - t, max_step));
      t = measurements[i].t_s;
    }
    t = t_ref;
    for (std::size_t j = measurements.size(); j-- > 0;) {
      if (measurements[j].t_s >= t_ref) continue;
      backward_.push_back(leg(static_cast<int>(j), measurements[j].t_s - t, max_step));
      t = measurements[j].t_s;
    }
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    if (jacobians == nullptr) return evaluate_values(parameters, residuals);
    return fit_spin_ ? evaluate_jets<10>(parameters, residuals, jacobians)
                     : evaluate_jets<7>(parameters, residuals, jacobians);
  }

 private:
  struct Leg {
    int index = 0;
    int steps = 0;
    double h = 0.0;
  };

  static Leg leg(int index, double dt, double max_step) {
    if (dt == 0.0) return {index, 0, 0.0};
    const int steps = substeps(dt, max_step);
    return {index, steps, dt / steps};
  }

  // Runs the integration forwards and backwards from t_ref, calling
  // sink(measurement index, model position) at each measurement time.
  template <typename T, typename Sink>
  void integrate(const Vector3<T>& p0, const Vector3<T>& v0, const T& k, const Vector3<T>& spin,
                 Sink&& sink) const {
    const auto accel = [&](const Vector3<T>& v) { return model_->acceleration_with_k(v, k, spin); };
    for (const std::vector<Leg>* legs : {&forward_, &backward_}) {
      Vector3<T> p = p0;
      Vector3<T> v = v0;
      for (const Leg& l : *legs) {
        for (int s = 0; s < l.steps; ++s) prediction::rk4_step(p, v, l.h, accel);
        sink(l.index, p);
      }
    }
  }

  // Whitened residual e = W (p_model - z) and the Huber factor f with
  // r' = f e, |r'|^2 = rho(|e|^2):  f = sqrt(2b/|e| - b^2/|e|^2) beyond b, else 1.
  // False if |e|^2 overflows (an evaluation failure, not a zero-weight residual).
  bool whitened(int index, const Eigen::Vector3d& p, Eigen::Vector3d& e, double& s) const {
    const WhitenedMeasurement& m = measurements_[index];
    e = m.W * (p - m.p_world);
    s = e.squaredNorm();
    return std::isfinite(s);
  }
  double huber_factor(double s) const {
    if (huber_ <= 0.0 || s <= huber_ * huber_) return 1.0;
    return std::sqrt(2.0 * huber_ / std::sqrt(s) - huber_ * huber_ / s);
  }

  bool evaluate_values(double const* const* parameters, double* residuals) const {
    const Vector3<double> p0(parameters[0][0], parameters[0][1], parameters[0][2]);
    const Vector3<double> v0(parameters[0][3], parameters[0][4], parameters[0][5]);
    const double k = parameters[1][0];
    Vector3<double> spin = Vector3<double>::Zero();
    if (fit_spin_) {
      spin = spin_scale_ * Vector3<double>(parameters[2][0], parameters[2][1], parameters[2][2]);
    }
    bool finite = true;
    integrate(p0, v0, k, spin, [&](int index, const Vector3<double>& p) {
      Eigen::Vector3d e;
      double s = 0.0;
      finite = whitened(index, p, e, s) && finite;
      e *= huber_factor(s);
      for (int r = 0; r < 3; ++r) residuals[3 * index + r] = e[r];
    });
    return finite;
  }

  // Jacobians. The dynamics do not depend on position, so dp/dp0 = I and
  // dv/dp0 = 0 exactly: the integration carries Jets over [v0, k, u?] only
  // (4 or 7 dimensions, not 7 or 10) and the p0 columns are added at the end.
  template <int D>
  bool evaluate_jets(double const* const* parameters, double* residuals, double** jacobians) const {
    constexpr int kFree = D - 3;  // v0, k, u?
    using Jet = ceres::Jet<double, kFree>;
    Vector3<Jet> p0;
    Vector3<Jet> v0;
    Vector3<Jet> spin;
    for (int i = 0; i < 3; ++i) {
      p0[i] = Jet(parameters[0][i]);
      v0[i] = Jet(parameters[0][3 + i], i);
      spin[i] = Jet(0.0);
    }
    const Jet k(parameters[1][0], 3);
    if constexpr (D == 10) {
      for (int i = 0; i < 3; ++i) spin[i] = Jet(parameters[2][i], 4 + i) * spin_scale_;
    }
    bool finite = true;
    integrate(p0, v0, k, spin, [&](int index, const Vector3<Jet>& p) {
      const WhitenedMeasurement& m = measurements_[index];
      Eigen::Matrix<double, 3, kFree> dp;
      Eigen::Vector3d p_value;
      for (int r = 0; r < 3; ++r) {
        p_value[r] = p[r].a;
        dp.row(r) = p[r].v.transpose();
      }
      Eigen::Vector3d e;
      double s = 0.0;
      if (!whitened(index, p_value, e, s)) {
        finite = false;
        return;
      }
      Eigen::Matrix<double, 3, D> J;
      J.template leftCols<3>() = m.W;
      J.template rightCols<kFree>() = m.W * dp;
      const double f = huber_factor(s);
      if (f != 1.0) {
        // d(f e) = f de + e f'(s) ds,  ds = 2 e^T de.
        const double b = huber_;
        const double df_ds = (-b / (s * std::sqrt(s)) + b * b / (s * s)) / (2.0 * f);
        const Eigen::Matrix<double, 1, D> ds = 2.0 * e.transpose() * J;
        J = (f * J + (df_ds * e) * ds).eval();
        e *= f;
      }
      for (int r = 0; r < 3; ++r) {
        const int row = 3 * index + r;
        residuals[row] = e[r];
        if (jacobians[0] != nullptr) {
          for (int c = 0; c < 6; ++c) jacobians[0][6 * row + c] = J(r, c);
        }
        if (jacobians[1] != nullptr) jacobians[1][row] = J(r, 6);
        if constexpr (D == 10) {
          if (jacobians[2] != nullptr) {
            for (int c = 0; c < 3; ++c) jacobians[2][3 * row + c] = J(r, 7 + c);
          }
        }
      }
      finite = finite && e.allFinite() && J.allFinite();
    });
    return finite;
  }

  const prediction::FlightModel* model_;
  bool fit_spin_;
  std::span<const WhitenedMeasurement> measurements_;
  double huber_ = 0.0;
  double spin_scale_ = 1.0;
  std::vector<Leg> forward_;
  std::vector<Leg> backward_;
};

// (k - mean) / sigma.
class KPrior final : public ceres::SizedCostFunction<1, 1> {
 public:
  void set(double mean, double sigma) {
    mean_ = mean;
    inverse_sigma_ = 1.0 / sigma;
  }
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    residuals[0] = (parameters[0][0] - mean_) * inverse_sigma_;
    if (jacobians != nullptr && jacobians[0] != nullptr) jacobians[0][0] = inverse_sigma_;
    return true;
  }

 private:
  double mean_ = 0.0;
  double inverse_sigma_ = 1.0;
};

// The spin in prior-sigma units: r = u.
class UnitPrior3 final : public ceres::SizedCostFunction<3, 3> {
 public:
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    for (int i = 0; i < 3; ++i) residuals[i] = parameters[0][i];
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      for (int i = 0; i < 9; ++i) jacobians[0][i] = (i % 4 == 0) ? 1.0 : 0.0;
    }
    return true;
  }
};

// The learned prior (flight_prior.hpp) on [k, u], u = w / spin_scale:
//   r = L^-1 ([k, V^T spin_scale u] - mean),  L L^T = covariance,
// V the velocity frame fixed for the solve (a linear residual, constant Jacobian).
// Without spin (or a prior without spin) only the k marginal: r = (k - mean[0]) / sigma_k.
class LearnedPrior final : public ceres::CostFunction {
 public:
  explicit LearnedPrior(bool with_spin) : with_spin_(with_spin) {
    mutable_parameter_block_sizes()->push_back(1);
    if (with_spin_) mutable_parameter_block_sizes()->push_back(3);
    set_num_residuals(with_spin_ ? 4 : 1);
  }
  bool with_spin() const { return with_spin_; }

  // Precondition: prior validated (covariance SPD); V a rotation.
  void set(const FlightPrior& prior, const Eigen::Matrix3d& V, double spin_scale) {
    mean_ = prior.mean;
    if (!with_spin_) {
      L_inverse_.setZero();
      L_inverse_(0, 0) = 1.0 / std::sqrt(prior.covariance(0, 0));
      return;
    }
    const Eigen::LLT<Eigen::Matrix4d> llt(prior.covariance);
    L_inverse_ = llt.matrixL().solve(Eigen::Matrix4d::Identity());
    // d[k, V^T s u] / d[k, u] = blockdiag(1, s V^T).
    Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
    A(0, 0) = 1.0;
    A.bottomRightCorner<3, 3>() = spin_scale * V.transpose();
    J_ = L_inverse_ * A;
    V_scaled_t_ = spin_scale * V.transpose();
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const double k = parameters[0][0];
    if (!with_spin_) {
      residuals[0] = (k - mean_[0]) * L_inverse_(0, 0);
      if (jacobians != nullptr && jacobians[0] != nullptr) jacobians[0][0] = L_inverse_(0, 0);
      return true;
    }
    Eigen::Vector4d y;
    y[0] = k;
    y.tail<3>() =
        V_scaled_t_ * Eigen::Vector3d(parameters[1][0], parameters[1][1], parameters[1][2]);
    const Eigen::Vector4d r = L_inverse_ * (y - mean_);
    for (int i = 0; i < 4; ++i) residuals[i] = r[i];
    if (jacobians != nullptr) {
      for (int i = 0; i < 4; ++i) {
        if (jacobians[0] != nullptr) jacobians[0][i] = J_(i, 0);
        if (jacobians[1] != nullptr) {
          for (int c = 0; c < 3; ++c) jacobians[1][3 * i + c] = J_(i, 1 + c);
        }
      }
    }
    return true;
  }

 private:
  bool with_spin_;
  Eigen::Vector4d mean_ = Eigen::Vector4d::Zero();
  Eigen::Matrix4d L_inverse_ = Eigen::Matrix4d::Identity();
  Eigen::Matrix4d J_ = Eigen::Matrix4d::Identity();
  Eigen::Matrix3d V_scaled_t_ = Eigen::Matrix3d::Identity();
};

template <int D>
bool propagate_jets(const prediction::FlightModel& model, const FlightState& from, double t_to,
                    double max_step, FlightState& to, PropagationJacobian* J) {
  using Jet = ceres::Jet<double, D>;
  Vector3<Jet> p;
  Vector3<Jet> v;
  Vector3<Jet> spin;
  for (int i = 0; i < 3; ++i) {
    p[i] = Jet(from.p_world[i], i);
    v[i] = Jet(from.v_world[i], 3 + i);
    spin[i] = D == 10 ? Jet(from.spin_world[i], 7 + i) : Jet(from.spin_world[i]);
  }
  const Jet k(from.k, 6);
  propagate(model, p, v, k, spin, t_to - from.t_s, max_step);
  to = from;
  to.t_s = t_to;
  for (int i = 0; i < 3; ++i) {
    to.p_world[i] = p[i].a;
    to.v_world[i] = v[i].a;
  }
  if (J != nullptr) {
    J->resize(6, D);
    for (int i = 0; i < 3; ++i) {
      J->row(i) = p[i].v.transpose();
      J->row(3 + i) = v[i].v.transpose();
    }
    if (!J->allFinite()) return false;
  }
  return to.all_finite();
}

// Model positions at every measurement time from `state` (at its t_s).
void predict_positions(const prediction::FlightModel& model, const FlightState& state,
                       std::span<const WhitenedMeasurement> measurements, double max_step,
                       std::vector<Eigen::Vector3d>& positions) {
  positions.assign(measurements.size(), Eigen::Vector3d::Zero());
  Eigen::Vector3d p = state.p_world;
  Eigen::Vector3d v = state.v_world;
  double t = state.t_s;
  for (std::size_t i = 0; i < measurements.size(); ++i) {
    if (measurements[i].t_s < state.t_s) continue;
    propagate(model, p, v, state.k, state.spin_world, measurements[i].t_s - t, max_step);
    t = measurements[i].t_s;
    positions[i] = p;
  }
  p = state.p_world;
  v = state.v_world;
  t = state.t_s;
  for (std::size_t j = measurements.size(); j-- > 0;) {
    if (measurements[j].t_s >= state.t_s) continue;
    propagate(model, p, v, state.k, state.spin_world, measurements[j].t_s - t, max_step);
    t = measurements[j].t_s;
    positions[j] = p;
  }
}

// Index range [lo, hi] of the contiguous measurements nearest t_ref spanning
// at least `span_s` (and at least `min_count` of them, when there are so many).
std::pair<std::size_t, std::size_t> nearest_range(std::span<const WhitenedMeasurement> ms,
                                                  double t_ref, double span_s,
                                                  std::size_t min_count) {
  const auto it =
      std::lower_bound(ms.begin(), ms.end(), t_ref,
                       [](const WhitenedMeasurement& m, double t) { return m.t_s < t; });
  std::size_t centre = static_cast<std::size_t>(it - ms.begin());
  if (centre == ms.size()) centre = ms.size() - 1;
  if (centre > 0 && std::abs(ms[centre - 1].t_s - t_ref) < std::abs(ms[centre].t_s - t_ref)) {
    --centre;
  }
  std::size_t lo = centre;
  std::size_t hi = centre;
  while (hi - lo + 1 < ms.size() && (ms[hi].t_s - ms[lo].t_s < span_s || hi - lo + 1 < min_count)) {
    const bool can_lo = lo > 0;
    const bool can_hi = hi + 1 < ms.size();
    if (can_lo && (!can_hi || t_ref - ms[lo - 1].t_s <= ms[hi + 1].t_s - t_ref)) {
      --lo;
    } else {
      ++hi;
    }
  }
  return {lo, hi};
}

}  // namespace

bool is_finite(const Measurement& measurement) {
  return std::isfinite(measurement.t_s) && measurement.p_world.allFinite() &&
         measurement.R.allFinite();
}

bool whiten(const Measurement& measurement, WhitenedMeasurement& out) {
  if (!is_admissible(measurement)) return false;
  const Eigen::LLT<Eigen::Matrix3d> llt(measurement.R);
  const Eigen::Matrix3d W = llt.matrixL().solve(Eigen::Matrix3d::Identity());
  if (!W.allFinite()) return false;
  out.t_s = measurement.t_s;
  out.p_world = measurement.p_world;
  out.W = W;
  return true;
}

bool propagate_with_jacobian(const prediction::FlightModel& model, const FlightState& from,
                             double t_to, double max_step, bool with_spin, FlightState& to,
                             PropagationJacobian* J_to_from) {
  return with_spin ? propagate_jets<10>(model, from, t_to, max_step, to, J_to_from)
                   : propagate_jets<7>(model, from, t_to, max_step, to, J_to_from);
}

FlightState polynomial_guess(std::span<const WhitenedMeasurement> measurements, double t_ref,
                             double k_initial) {
  FlightState state;
  state.t_s = t_ref;
  state.k = k_initial;
  if (measurements.empty()) return state;
  const auto [lo, hi] = nearest_range(measurements, t_ref, 0.1, 3);
  const auto count = static_cast<Eigen::Index>(hi - lo + 1);
  if (count < 3) {
    state.p_world = measurements[lo].p_world;
    if (count == 2) {
      state.v_world = (measurements[hi].p_world - measurements[lo].p_world) /
                      (measurements[hi].t_s - measurements[lo].t_s);
    }
    return state;
  }
  Eigen::MatrixXd A(count, 3);
  Eigen::MatrixXd b(count, 3);
  for (Eigen::Index r = 0; r < count; ++r) {
    const WhitenedMeasurement& m = measurements[lo + static_cast<std::size_t>(r)];
    const double tau = m.t_s - t_ref;
    A.row(r) << 1.0, tau, tau * tau;
    b.row(r) = m.p_world.transpose();
  }
  const Eigen::MatrixXd coefficients = A.colPivHouseholderQr().solve(b);
  state.p_world = coefficients.row(0).transpose();
  state.v_world = coefficients.row(1).transpose();
  return state;
}

// ---------------------------------------------------------------------------
struct TrajectoryFitter::Impl {
  Impl(const prediction::FlightModel::Options& options, bool spin)
      : model(options), fit_spin(spin), cost(&model, spin), context(ceres::Context::Create()) {}

  prediction::FlightModel model;
  bool fit_spin;
  TrajectoryCost cost;
  KPrior k_prior;
  UnitPrior3 spin_prior;
  LearnedPrior learned_k{false};
  LearnedPrior learned_k_spin{true};
  std::array<double, 6> x{};
  double k = 0.0;
  std::array<double, 3> u{};
  std::vector<std::pair<const double*, const double*>> covariance_blocks;
  QuadraticModelExact stop_when_exact;
  // Shared by every Problem, so Ceres' thread pool is built once, not per solve.
  std::unique_ptr<ceres::Context> context;
};

namespace {
prediction::FlightModel::Options fitter_model(prediction::FlightModel::Options options,
                                              bool fit_spin) {
  if (!fit_spin) options.magnus_lift_coefficient = 0.0;  // no spin: skip the Magnus term
  return options;
}
}  // namespace

TrajectoryFitter::TrajectoryFitter(const prediction::FlightModel::Options& model, bool fit_spin)
    : impl_(std::make_unique<Impl>(fitter_model(model, fit_spin), fit_spin)) {}

TrajectoryFitter::~TrajectoryFitter() = default;

const prediction::FlightModel& TrajectoryFitter::model() const { return impl_->model; }
bool TrajectoryFitter::fit_spin() const { return impl_->fit_spin; }

void TrajectoryFitter::solve(std::span<const WhitenedMeasurement> measurements,
                             const FlightState& initial, const FitSettings& settings,
                             FitSolution& solution, std::string* message) {
  Impl& m = *impl_;
  solution.state = initial;
  solution.covariance.resize(0, 0);
  solution.converged = false;
  solution.usable = false;
  solution.iterations = 0;
  solution.final_cost = 0.0;
  if (measurements.size() < 3 || !initial.all_finite()) {
    if (message != nullptr) *message = "too few measurements or a non-finite initial state";
    return;
  }
  const double spin_scale = settings.spin_prior_sigma;
  m.cost.set(measurements, initial.t_s, settings.integration_dt_s, settings.huber_scale_sigma,
             spin_scale);
  m.k_prior.set(settings.k_prior_mean, settings.k_prior_sigma);
  for (int i = 0; i < 3; ++i) {
    m.x[i] = initial.p_world[i];
    m.x[3 + i] = initial.v_world[i];
    m.u[i] = m.fit_spin ? initial.spin_world[i] / spin_scale : 0.0;
  }
  m.k = initial.k;

  ceres::Problem::Options problem_options;
  problem_options.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.context = m.context.get();
  ceres::Problem problem(problem_options);
  const FlightPrior* prior = settings.prior;
  const bool prior_spin = prior != nullptr && m.fit_spin && prior->has_spin();
  if (prior != nullptr) {
    // V and the conditional part's features from the flight's first velocity
    // (FitSettings::prior_velocity_t_s), fixed for this solve (the residual
    // stays linear).
    Eigen::Vector3d v_prior = initial.v_world;
    if (std::isfinite(settings.prior_velocity_t_s)) {
      // RK4 back to the first sample; 20 ms steps are ample for a velocity
      // that only selects kernel weights and a frame.
      constexpr double kBackStepS = 0.02;
      Eigen::Vector3d p = initial.p_world;
      Eigen::Vector3d v = initial.v_world;
      const Eigen::Vector3d spin = m.fit_spin ? initial.spin_world : Eigen::Vector3d::Zero();
      propagate(m.model, p, v, initial.k, spin, settings.prior_velocity_t_s - initial.t_s,
                kBackStepS);
      if (v.allFinite()) v_prior = v;
    }
    LearnedPrior& learned = prior_spin ? m.learned_k_spin : m.learned_k;
    learned.set(condition_on_velocity(*prior, v_prior, settings.k_prior_mean,
                                      settings.k_prior_sigma, settings.spin_prior_sigma),
                velocity_frame(v_prior), spin_scale);
  }
  ceres::ResidualBlockId measurement_block = nullptr;
  if (m.fit_spin) {
    measurement_block = problem.AddResidualBlock(&m.cost, nullptr, m.x.data(), &m.k, m.u.data());
    if (prior_spin) {
      problem.AddResidualBlock(&m.learned_k_spin, nullptr, &m.k, m.u.data());
    } else {
      problem.AddResidualBlock(&m.spin_prior, nullptr, m.u.data());
    }
  } else {
    measurement_block = problem.AddResidualBlock(&m.cost, nullptr, m.x.data(), &m.k);
  }
  if (prior == nullptr) {
    problem.AddResidualBlock(&m.k_prior, nullptr, &m.k);
  } else if (!prior_spin) {
    problem.AddResidualBlock(&m.learned_k, nullptr, &m.k);
  }
  m.k = std::max(m.k, 0.0);

  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = settings.max_iterations;
  options.function_tolerance = settings.function_tolerance;
  options.num_threads = 1;
  options.logging_type = ceres::SILENT;
  options.minimizer_progress_to_stdout = false;
  options.callbacks.push_back(&m.stop_when_exact);
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  int iterations = summary.num_successful_steps + summary.num_unsuccessful_steps;
  int jacobian_evaluations = summary.num_jacobian_evaluations;
  int residual_evaluations = summary.num_residual_evaluations;
  if (summary.termination_type != ceres::FAILURE && m.k < 0.0) {
    // Drag never pushes (and the predictor refuses k < 0): the optimum on the
    // bound, with k held at 0. (Ceres' own bounds make LM crawl along them.)
    m.k = 0.0;
    problem.SetParameterBlockConstant(&m.k);
    ceres::Solve(options, &problem, &summary);
    problem.SetParameterBlockVariable(&m.k);  // the covariance keeps k's uncertainty
    iterations += summary.num_successful_steps + summary.num_unsuccessful_steps;
    jacobian_evaluations += summary.num_jacobian_evaluations;
    residual_evaluations += summary.num_residual_evaluations;
  }
  if (message != nullptr) *message = summary.message;

  FlightState& s = solution.state;
  s.t_s = initial.t_s;
  s.p_world = Eigen::Vector3d(m.x[0], m.x[1], m.x[2]);
  s.v_world = Eigen::Vector3d(m.x[3], m.x[4], m.x[5]);
  s.k = m.k;
  s.spin_world = Eigen::Vector3d::Zero();
  if (m.fit_spin) s.spin_world = Eigen::Vector3d(m.u[0], m.u[1], m.u[2]) * spin_scale;
  solution.iterations = iterations;
  solution.final_cost = summary.final_cost;
  solution.jacobian_evaluations = jacobian_evaluations;
  solution.residual_evaluations = residual_evaluations;
  solution.usable = summary.termination_type != ceres::FAILURE && s.all_finite() &&
                    std::isfinite(summary.final_cost);
  solution.converged = solution.usable && (summary.termination_type == ceres::CONVERGENCE ||
                                           summary.termination_type == ceres::USER_SUCCESS);
  // chi2_red of the measurements alone (Huber-robustified inside the block, no priors).
  const int dim = m.fit_spin ? 10 : 7;
  const int dof = 3 * static_cast<int>(measurements.size()) - dim;
  solution.reduced_chi2 = std::numeric_limits<double>::quiet_NaN();
  double measurement_cost = 0.0;  // Ceres' cost: half the sum of squares
  if (solution.usable && dof > 0 &&
      problem.EvaluateResidualBlock(measurement_block, false, &measurement_cost, nullptr,
                                    nullptr)) {
    solution.reduced_chi2 = 2.0 * measurement_cost / dof;
  }
  if (!solution.usable || !settings.compute_covariance) return;

  ceres::Covariance::Options covariance_options;
  covariance_options.algorithm_type = ceres::DENSE_SVD;
  covariance_options.num_threads = 1;
  ceres::Covariance covariance(covariance_options);
  std::vector<const double*> blocks = {m.x.data(), &m.k};
  if (m.fit_spin) blocks.push_back(m.u.data());
  m.covariance_blocks.clear();
  for (std::size_t i = 0; i < blocks.size(); ++i) {
    for (std::size_t j = i; j < blocks.size(); ++j) {
      m.covariance_blocks.emplace_back(blocks[i], blocks[j]);
    }
  }
  if (!covariance.Compute(m.covariance_blocks, &problem)) return;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor, 10, 10> C(dim, dim);
  if (!covariance.GetCovarianceMatrix(blocks, C.data())) return;
  StateCovariance P = C;
  if (m.fit_spin) {
    P.middleRows(7, 3) *= spin_scale;
    P.middleCols(7, 3) *= spin_scale;
  }
  P = symmetrised(P);
  if (!is_positive_definite(P)) return;
  if (settings.scale_covariance_by_residual && solution.reduced_chi2 > 1.0) {
    P *= solution.reduced_chi2;  // the Birge ratio (trajectory_fitter.hpp)
  }
  solution.covariance = P;
}

}  // namespace detail

// ---------------------------------------------------------------------------
namespace {

template <typename V>
void require(bool ok, const char* field, const char* rule, V value) {
  if (!ok) {
    std::ostringstream msg;
    msg << "trajectory fit: " << field << " must be " << rule << ", got " << value;
    throw Error(msg.str());
  }
}

bool positive(double x) { return std::isfinite(x) && x > 0.0; }

detail::FitSettings settings_from(const TrajectoryFitOptions& options) {
  detail::FitSettings settings;
  settings.k_prior_mean = options.k_prior_mean;
  settings.k_prior_sigma = options.k_prior_sigma;
  settings.spin_prior_sigma = options.spin_prior_sigma;
  settings.huber_scale_sigma = options.huber_scale_sigma;
  settings.max_iterations = options.max_iterations;
  settings.integration_dt_s = options.integration_dt_s;
  settings.compute_covariance = options.compute_covariance;
  settings.scale_covariance_by_residual = options.scale_covariance_by_residual;
  settings.prior = options.prior ? &*options.prior : nullptr;
  return settings;
}

}  // namespace

void TrajectoryFitOptions::validate() const {
  model.validate();
  require(std::isfinite(k_initial) && k_initial >= 0.0, "k_initial", ">= 0", k_initial);
  require(std::isfinite(k_prior_mean), "k_prior_mean", "finite", k_prior_mean);
  require(positive(k_prior_sigma), "k_prior_sigma", "> 0", k_prior_sigma);
  require(positive(spin_prior_sigma), "spin_prior_sigma", "> 0", spin_prior_sigma);
  require(std::isfinite(huber_scale_sigma), "huber_scale_sigma", "finite", huber_scale_sigma);
  require(max_iterations >= 1, "max_iterations", ">= 1", max_iterations);
  require(positive(integration_dt_s), "integration_dt_s", "> 0", integration_dt_s);
  if (prior) prior->validate();
}

Estimate TrajectoryFitResult::to_estimate() const {
  Estimate estimate;
  estimate.t_s = t_ref_s;
  estimate.p_world = p_world;
  estimate.v_world = v_world;
  estimate.covariance = covariance;
  estimate.drag_k = drag_k;
  if (spin_fitted) estimate.spin_world = spin_world;
  return estimate;
}

PriorSample TrajectoryFitResult::to_prior_sample() const {
  PriorSample sample;
  sample.k = drag_k;
  sample.spin_world = spin_fitted ? spin_world : Eigen::Vector3d::Zero();
  sample.v_world = v_world;
  if (spin_fitted && covariance.rows() == 10) {
    const Eigen::Matrix3d V = velocity_frame(v_world);
    const Eigen::Matrix3d spin_covariance =
        V.transpose() * covariance.bottomRightCorner<3, 3>() * V;
    sample.spin_side_sigma = std::sqrt(std::max(spin_covariance(1, 1), 0.0));
    sample.spin_up_sigma = std::sqrt(std::max(spin_covariance(2, 2), 0.0));
  }
  return sample;
}

TrajectoryFitResult fit_trajectory(std::span<const Measurement> measurements, double t_ref_s,
                                   const TrajectoryFitOptions& options,
                                   const TrajectoryFitResult* warm_start) {
  options.validate();
  if (measurements.size() < 3) {
    throw Error("trajectory fit: needs at least 3 measurements, got " +
                std::to_string(measurements.size()));
  }
  require(std::isfinite(t_ref_s), "t_ref_s", "finite", t_ref_s);
  std::vector<detail::WhitenedMeasurement> whitened(measurements.size());
  for (std::size_t i = 0; i < measurements.size(); ++i) {
    if (!detail::whiten(measurements[i], whitened[i])) {
      std::ostringstream msg;
      msg << "trajectory fit: measurement " << i << " (t = " << measurements[i].t_s
          << ") is not finite or its R is not symmetric positive definite";
      throw Error(msg.str());
    }
    if (i > 0 && !(whitened[i].t_s > whitened[i - 1].t_s)) {
      std::ostringstream msg;
      msg << "trajectory fit: measurement " << i << " (t = " << measurements[i].t_s
          << ") is not after the previous one (t = " << measurements[i - 1].t_s << ")";
      throw Error(msg.str());
    }
  }

  detail::TrajectoryFitter fitter(options.model, options.fit_spin);
  const detail::FitSettings settings = settings_from(options);
  const double max_step = options.integration_dt_s;

  detail::FlightState initial;
  bool have_initial = false;
  if (warm_start != nullptr) {
    detail::FlightState seed;
    seed.t_s = warm_start->t_ref_s;
    seed.p_world = warm_start->p_world;
    seed.v_world = warm_start->v_world;
    seed.k = warm_start->drag_k;
    seed.spin_world = options.fit_spin ? warm_start->spin_world : Eigen::Vector3d::Zero();
    have_initial = seed.all_finite() &&
                   detail::propagate_with_jacobian(fitter.model(), seed, t_ref_s, max_step,
                                                   options.fit_spin, initial, nullptr);
  }
  if (!have_initial) {
    initial = detail::polynomial_guess(whitened, t_ref_s, options.k_initial);
    // Long segments: fit the 0.2 s nearest t_ref first, then everything.
    const double span = whitened.back().t_s - whitened.front().t_s;
    if (span > 0.3) {
      const auto [lo, hi] = detail::nearest_range(whitened, t_ref_s, 0.2, 6);
      detail::FitSettings first = settings;
      first.compute_covariance = false;
      detail::FitSolution partial;
      fitter.solve(std::span(whitened).subspan(lo, hi - lo + 1), initial, first, partial);
      if (partial.usable) initial = partial.state;
    }
  }

  detail::FitSolution solution;
  TrajectoryFitResult result;
  fitter.solve(whitened, initial, settings, solution, &result.message);
  const detail::FlightState& s = solution.state;
  result.converged = solution.converged;
  result.iterations = solution.iterations;
  result.t_ref_s = t_ref_s;
  result.p_world = s.p_world;
  result.v_world = s.v_world;
  result.drag_k = s.k;
  result.spin_world = s.spin_world;
  result.spin_fitted = options.fit_spin;
  result.reduced_chi2 = solution.reduced_chi2;
  if (solution.covariance.size() > 0) result.covariance = solution.covariance;

  std::vector<Eigen::Vector3d> model_positions;
  detail::predict_positions(fitter.model(), s, whitened, max_step, model_positions);
  result.residuals_m.resize(measurements.size());
  double sum_squared = 0.0;
  for (std::size_t i = 0; i < measurements.size(); ++i) {
    result.residuals_m[i] = measurements[i].p_world - model_positions[i];
    const double norm = result.residuals_m[i].norm();
    sum_squared += norm * norm;
    result.max_residual_m = std::max(result.max_residual_m, norm);
  }
  result.rms_m = std::sqrt(sum_squared / static_cast<double>(measurements.size()));
  return result;
}

}  // namespace intercept::estimation
