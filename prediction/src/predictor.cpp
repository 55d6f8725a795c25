#include "intercept/prediction/predictor.hpp"

#include <unsupported/Eigen/AutoDiff>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>

#include "intercept/prediction/error.hpp"

namespace intercept::prediction {
namespace {

constexpr int kAugmentedDim = 10;  // p, v, k, w
using AugmentedJacobian = Eigen::Matrix<double, kAugmentedDim, kAugmentedDim>;
using Dual = Eigen::AutoDiffScalar<Eigen::Matrix<double, kAugmentedDim, 1>>;
using Dual3 = Eigen::Matrix<Dual, 3, 1>;
// At most 10x10 and never on the heap: propagation does not allocate per step.
using CovarianceMatrix =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kAugmentedDim, kAugmentedDim>;

bool finite(const Eigen::Vector3d& x) { return x.allFinite(); }

// n . p - d of the stop plane.
double plane_value(const StopRule& rule, const Eigen::Vector3d& p) {
  return rule.normal.dot(p) - rule.offset_m;
}

// Quintic Hermite interpolant of one step on s in [0, 1] (h = step length),
// matching p, v = dp/dt and a = d2p/dt2 at both ends.
struct StepInterpolant {
  Eigen::Vector3d p0, v0, a0, p1, v1, a1;
  double h = 0.0;

  Eigen::Vector3d position(double s) const {
    const double s2 = s * s, s3 = s2 * s, s4 = s3 * s, s5 = s4 * s;
    const double h0 = 1.0 - 10.0 * s3 + 15.0 * s4 - 6.0 * s5;
    const double h1 = s - 6.0 * s3 + 8.0 * s4 - 3.0 * s5;
    const double h2 = 0.5 * s2 - 1.5 * s3 + 1.5 * s4 - 0.5 * s5;
    const double h3 = 0.5 * s3 - s4 + 0.5 * s5;
    const double h4 = -4.0 * s3 + 7.0 * s4 - 3.0 * s5;
    const double h5 = 10.0 * s3 - 15.0 * s4 + 6.0 * s5;
    return h0 * p0 + h1 * h * v0 + h2 * h * h * a0 + h3 * h * h * a1 + h4 * h * v1 + h5 * p1;
  }
  // dp/dt (not dp/ds).
  Eigen::Vector3d velocity(double s) const {
    const double s2 = s * s, s3 = s2 * s, s4 = s3 * s;
    const double d0 = -30.0 * s2 + 60.0 * s3 - 30.0 * s4;
    const double d1 = 1.0 - 18.0 * s2 + 32.0 * s3 - 15.0 * s4;
    const double d2 = s - 4.5 * s2 + 6.0 * s3 - 2.5 * s4;
    const double d3 = 1.5 * s2 - 4.0 * s3 + 2.5 * s4;
    const double d4 = -12.0 * s2 + 28.0 * s3 - 15.0 * s4;
    const double d5 = 30.0 * s2 - 60.0 * s3 + 30.0 * s4;
    return (d0 * p0 + d1 * h * v0 + d2 * h * h * a0 + d3 * h * h * a1 + d4 * h * v1 + d5 * p1) / h;
  }
};

// P <- Phi P Phi^T with Phi = I - f n_x^T / r, f = [v; a; 0], n_x = [n; 0], r = n . v: with
// u = P n_x and sigma = n_x^T P n_x, P - (f u^T + u f^T) / r + f f^T sigma / r^2 (symmetric).
template <typename Matrix>
void project_onto_plane(Matrix& P, const Eigen::Vector3d& v, const Eigen::Vector3d& a,
                        const Eigen::Vector3d& normal) {
  const double r = normal.dot(v);
  if (!(std::abs(r) > 0.0) || !std::isfinite(r) || !a.allFinite()) return;
  const auto n = P.rows();
  CovarianceMatrix f = CovarianceMatrix::Zero(n, 1);
  f.col(0).template head<3>() = v;
  f.col(0).template segment<3>(3) = a;
  const CovarianceMatrix u = P.leftCols(3) * normal;
  const double sigma = normal.dot(u.col(0).template head<3>());
  const CovarianceMatrix fu = f * u.transpose();
  P = P - (fu + fu.transpose()) / r + (f * f.transpose()) * (sigma / (r * r));
}

// Root in s of n . p(s) - d on [s0, s1], given opposite signs (or a zero) at the
// ends: Newton steps kept inside a shrinking bracket, bisection as fallback.
double crossing_fraction(const StepInterpolant& step, const StopRule& rule, double s0, double g0,
                         double s1, double g1) {
  if (g1 == 0.0) return s1;
  double lo = s0, hi = s1, g_lo = g0;
  double s = s0 + (s1 - s0) * g0 / (g0 - g1);  // secant start
  for (int iteration = 0; iteration < 100; ++iteration) {
    const double g = plane_value(rule, step.position(s));
    if (g == 0.0) return s;
    if ((g < 0.0) == (g_lo < 0.0)) {
      lo = s;
      g_lo = g;
    } else {
      hi = s;
    }
    if (hi - lo < 1e-15) break;
    const double slope = rule.normal.dot(step.velocity(s)) * step.h;
    double next = slope != 0.0 ? s - g / slope : 0.5 * (lo + hi);
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    if (std::abs(next - s) < 1e-16) return next;
    s = next;
  }
  return 0.5 * (lo + hi);
}

// One fixed step of the chosen integrator (rk45 uses dopri5 with the given h).
template <typename T, typename Accel>
void integrate_step(IntegratorKind kind, Eigen::Matrix<T, 3, 1>& p, Eigen::Matrix<T, 3, 1>& v,
                    double h, const Accel& accel) {
  switch (kind) {
    case IntegratorKind::kPaperEuler:
      paper_euler_step(p, v, h, accel);
      return;
    case IntegratorKind::kRk4:
      rk4_step(p, v, h, accel);
      return;
    case IntegratorKind::kRk45: {
      Eigen::Matrix<T, 3, 1> p_out, v_out, a_out, e_p, e_v;
      dopri5_step(p, v, accel(v), h, accel, p_out, v_out, a_out, e_p, e_v);
      p = p_out;
      v = v_out;
      return;
    }
  }
}

// Jacobian of one step with respect to the augmented state [p, v, k, w].
AugmentedJacobian step_jacobian(const FlightModel& model, IntegratorKind kind,
                                const Eigen::Vector3d& p, const Eigen::Vector3d& v,
                                const Eigen::Vector3d& spin, const std::optional<double>& k,
                                double h) {
  Dual3 pd, vd, wd;
  for (int i = 0; i < 3; ++i) {
    pd[i] = Dual(p[i], kAugmentedDim, i);
    vd[i] = Dual(v[i], kAugmentedDim, 3 + i);
    wd[i] = Dual(spin[i], kAugmentedDim, 7 + i);
  }
  const Dual kd(k.value_or(0.0), kAugmentedDim, 6);
  if (k) {
    integrate_step(kind, pd, vd, h,
                   [&](const Dual3& vel) { return model.acceleration_with_k(vel, kd, wd); });
  } else {
    integrate_step(kind, pd, vd, h, [&](const Dual3& vel) { return model.acceleration(vel, wd); });
  }
  AugmentedJacobian jacobian = AugmentedJacobian::Identity();
  for (int i = 0; i < 3; ++i) {
    jacobian.row(i) = pd[i].derivatives().transpose();
    jacobian.row(3 + i) = vd[i].derivatives().transpose();
  }
  return jacobian;
}

// The indices of the input covariance's layout inside [p, v, k, w].
struct CovarianceLayout {
  std::array<int, kAugmentedDim> index{};
  int size = 0;
};

std::optional<CovarianceLayout> covariance_layout(const BallState& state) {
  const auto n = state.covariance.rows();
  if (n == 0 && state.covariance.cols() == 0) return CovarianceLayout{};
  if (state.covariance.cols() != n) return std::nullopt;
  // By size: 6 = p, v; 7 = p, v, k; 9 = p, v, w; 10 = p, v, k, w. A k without a
  // covariance entry (6 or 9) is taken as exactly known.
  if (n != 6 && n != 7 && n != 9 && n != 10) return std::nullopt;
  const bool has_k = n == 7 || n == 10;
  const bool has_spin = n >= 9;
  if (has_k && !state.drag_k) return std::nullopt;
  CovarianceLayout layout;
  for (int i = 0; i < 6; ++i) layout.index[layout.size++] = i;
  if (has_k) layout.index[layout.size++] = 6;
  if (has_spin) {
    for (int i = 7; i < 10; ++i) layout.index[layout.size++] = i;
  }
  return layout;
}

struct IntegrationContext {
  const FlightModel& model;
  const PredictorOptions& options;
  const BallState& state;
  const CovarianceLayout& layout;
  PredictedPath& path;
};

// Span of the prediction [s]: the horizon (capped by max_horizon_s) or max_horizon_s.
double prediction_span(const PredictorOptions& options) {
  return options.stop.kind == StopRule::Kind::kHorizon
             ? std::min(options.stop.horizon_s, options.max_horizon_s)
             : options.max_horizon_s;
}

// Root in s of n . v(s) (the extremum of the plane distance) in [0, 1], given
// opposite signs at the ends; bisection is enough (called only on touches).
double extremum_fraction(const StepInterpolant& step, const Eigen::Vector3d& normal, double rate0) {
  double lo = 0.0, hi = 1.0;
  for (int iteration = 0; iteration < 60; ++iteration) {
    const double mid = 0.5 * (lo + hi);
    const double rate = normal.dot(step.velocity(mid));
    if ((rate < 0.0) == (rate0 < 0.0)) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  return 0.5 * (lo + hi);
}

template <typename Accel>
// flatten: inline the acceleration (and the dual-number Jacobian) into the stepping loop:
// paper_euler_1s 3.4 -> 2.8 us, rk4_1s 114 -> 92 us, with covariance 2.2 -> 0.9 ms.
[[gnu::flatten]] PredictStatus integrate(const IntegrationContext& context, const Accel& accel) {
  const FlightModel& model = context.model;
  const PredictorOptions& options = context.options;
  const BallState& state = context.state;
  const CovarianceLayout& layout = context.layout;
  PredictedPath& path = context.path;
  const bool with_covariance = layout.size > 0;
  const Eigen::Vector3d& spin = state.spin_world;
  const std::optional<double>& drag_k = state.drag_k;

  const StopRule& stop = options.stop;
  const bool horizon_rule = stop.kind == StopRule::Kind::kHorizon;
  const bool ground_rule = stop.kind == StopRule::Kind::kGround;
  // Time is integrated as elapsed time from t0, so that epoch-sized t0 keep full step precision.
  const double span = prediction_span(options);
  const double min_step = 1e-12 * std::max(1.0, span);

  CovarianceMatrix covariance;
  const auto record_covariance = [&]() {
    path.covariance.push_back(covariance.topLeftCorner<6, 6>());
  };
  const auto finish = [&](StopReason reason) {
    path.stop_reason = reason;
    if (with_covariance) path.final_covariance = covariance;
    return PredictStatus::kOk;
  };
  if (with_covariance) {
    covariance = 0.5 * (state.covariance + state.covariance.transpose());
    record_covariance();
  }
  const auto propagate = [&](const Eigen::Vector3d& p, const Eigen::Vector3d& v, double h) {
    const AugmentedJacobian full = step_jacobian(model, options.integrator, p, v, spin, drag_k, h);
    CovarianceMatrix jacobian(layout.size, layout.size);
    for (int r = 0; r < layout.size; ++r) {
      for (int c = 0; c < layout.size; ++c) {
        jacobian(r, c) = full(layout.index[r], layout.index[c]);
      }
    }
    const CovarianceMatrix propagated = jacobian * covariance * jacobian.transpose();
    covariance = 0.5 * (propagated + propagated.transpose());
  };

  Eigen::Vector3d p = state.p_world;
  Eigen::Vector3d v = state.v_world;
  Eigen::Vector3d a = accel(v);
  path.points.push_back({state.t_s, p, v});

  // Side of the plane the ball must leave: +1, -1, or 0 (on it: taken from the first
  // step that leaves it). The ground is crossed downwards only: a ball on or below it
  // and not rising has landed at t0; one rising from below is armed once above.
  double side = 0.0;
  if (!horizon_rule) {
    const double g0 = plane_value(stop, p);
    if (ground_rule) {
      if (g0 <= 0.0 && stop.normal.dot(v) <= 0.0) {
        if (with_covariance) {  // landed at t0: the crossing state is the initial one
          project_onto_plane(covariance, v, a, stop.normal);
          path.covariance.back() = covariance.topLeftCorner<6, 6>();
        }
        return finish(StopReason::kCrossing);
      }
      side = g0 > 0.0 ? 1.0 : 0.0;
    } else {
      side = g0 > 0.0 ? 1.0 : (g0 < 0.0 ? -1.0 : 0.0);
    }
  }

  double h = options.dt_s;
  const bool adaptive = options.integrator == IntegratorKind::kRk45;
  if (adaptive) {
    h = std::min(h, options.rk45_max_dt_s);
  } else {
    path.points.reserve(static_cast<std::size_t>(std::min(std::ceil(span / h) + 2.0, 1e5)));
  }

  double elapsed = 0.0;
  while (elapsed < span) {
    const bool last = elapsed + h >= span - min_step;
    // Fixed steps land on the grid n h exactly (no accumulated rounding).
    const double next_elapsed =
        last ? span : (adaptive ? elapsed + h : static_cast<double>(path.steps + 1) * h);
    const double step = next_elapsed - elapsed;
    Eigen::Vector3d p_next = p, v_next = v, a_next;
    if (adaptive) {
      Eigen::Vector3d e_p, e_v;
      dopri5_step(p, v, a, step, accel, p_next, v_next, a_next, e_p, e_v);
      double err = 0.0;
      for (int i = 0; i < 3; ++i) {
        err = std::max(err,
                       std::abs(e_p[i]) / (options.rk45_tolerance *
                                           (1.0 + std::max(std::abs(p[i]), std::abs(p_next[i])))));
        err = std::max(err,
                       std::abs(e_v[i]) / (options.rk45_tolerance *
                                           (1.0 + std::max(std::abs(v[i]), std::abs(v_next[i])))));
      }
      if (!std::isfinite(err)) return path.clear(), PredictStatus::kDiverged;
      if (err > 1.0) {
        h = step * std::max(0.2, 0.9 * std::pow(err, -0.25));
        path.rejected_steps += 1;
        if (h < min_step) return path.clear(), PredictStatus::kDiverged;
        continue;
      }
      const double grow =
          err == 0.0 ? 5.0 : std::min(5.0, std::max(0.2, 0.9 * std::pow(err, -0.2)));
      h = std::min(options.rk45_max_dt_s, step * grow);
    } else {
      if (options.integrator == IntegratorKind::kRk4) {
        rk4_step_from(p_next, v_next, a, step, accel);
      } else {
        paper_euler_step_from(p_next, v_next, a, step);
      }
      a_next = accel(v_next);
    }
    // One test for all nine: a NaN or inf anywhere makes the sum non-finite.
    if (!std::isfinite(p_next.sum() + v_next.sum() + a_next.sum())) {
      path.clear();
      return PredictStatus::kDiverged;
    }
    // Drag only slows the ball and the Magnus force only turns it, so over a
    // step the speed grows by at most |g| h (plus rounding, and 1% for the explicit
    // Euler step's growth on a rotation). A step that gains more is the
    // integrator's instability (k |v| h >> 1, e.g. 1e9 m/s under drag), whose
    // finite result is garbage: diverged.
    if (v_next.norm() > 1.01 * v.norm() + 2.0 * std::abs(model.gravity()) * step + 1e-9) {
      path.clear();
      return PredictStatus::kDiverged;
    }

    if (!horizon_rule) {
      const double g_prev = plane_value(stop, p);
      const double g_next = plane_value(stop, p_next);
      const StepInterpolant interpolant{p, v, a, p_next, v_next, a_next, step};
      // The crossing bracket [s_lo, s_hi] of this step, if the plane is crossed in it.
      // Both ends may lie on one side while the path dips through the plane and back
      // within the step (long rk45 steps near an apex): then the extremum of n . p
      // (where n . v = 0) splits the step.
      double s_lo = 0.0, g_lo = g_prev, s_hi = -1.0, g_hi = 0.0;
      const double rate0 = stop.normal.dot(v), rate1 = stop.normal.dot(v_next);
      if (side != 0.0 && g_prev * side > 0.0) {
        if (g_next * side <= 0.0) {
          s_hi = 1.0;
          g_hi = g_next;
        } else if (rate0 * side < 0.0 && rate1 * side > 0.0) {
          const double s_ext = extremum_fraction(interpolant, stop.normal, rate0);
          const double g_ext = plane_value(stop, interpolant.position(s_ext));
          if (g_ext * side <= 0.0) {
            s_hi = s_ext;
            g_hi = g_ext;
          }
        }
      } else if (side == 0.0 && ground_rule && g_next <= 0.0 && rate0 > 0.0 && rate1 < 0.0) {
        // Rising from below the ground, over it and back down within one step.
        const double s_ext = extremum_fraction(interpolant, stop.normal, rate0);
        const double g_ext = plane_value(stop, interpolant.position(s_ext));
        if (g_ext > 0.0) {
          s_lo = s_ext;
          g_lo = g_ext;
          s_hi = 1.0;
          g_hi = g_next;
        }
      }
      if (s_hi > 0.0) {
        const double s = crossing_fraction(interpolant, stop, s_lo, g_lo, s_hi, g_hi);
        const PathPoint crossing{state.t_s + elapsed + s * step, interpolant.position(s),
                                 interpolant.velocity(s)};
        path.points.push_back(crossing);
        if (with_covariance) {
          // At the nominal crossing time, then onto the plane (the crossing time's spread).
          propagate(p, v, s * step);
          project_onto_plane(covariance, crossing.v_world, accel(crossing.v_world), stop.normal);
          record_covariance();
        }
        path.steps += 1;
        return finish(StopReason::kCrossing);
      }
      if (side == 0.0 && g_next > 0.0) side = 1.0;  // left the plane (or rose above the ground)
      if (side == 0.0 && g_next < 0.0 && !ground_rule) side = -1.0;
    }

    if (with_covariance) propagate(p, v, step);
    elapsed = next_elapsed;
    p = p_next;
    v = v_next;
    a = a_next;
    path.points.push_back({state.t_s + elapsed, p, v});
    if (with_covariance) record_covariance();
    path.steps += 1;
  }
  return finish(horizon_rule && stop.horizon_s <= options.max_horizon_s ? StopReason::kHorizon
                                                                        : StopReason::kMaxHorizon);
}

}  // namespace

// --- Plane projection ---------------------------------------------------------------------
Eigen::Matrix<double, 6, 6> project_covariance_onto_plane(const Eigen::Matrix<double, 6, 6>& P,
                                                          const Eigen::Vector3d& v_world,
                                                          const Eigen::Vector3d& a_world,
                                                          const Eigen::Vector3d& normal) {
  if (!P.allFinite() || !v_world.allFinite() || !normal.allFinite()) return P;
  CovarianceMatrix projected = P;
  project_onto_plane(projected, v_world, a_world, normal);
  return projected;
}

double crossing_time_variance(const Eigen::Matrix<double, 6, 6>& P, const Eigen::Vector3d& v_world,
                              const Eigen::Vector3d& normal) {
  const double r = normal.dot(v_world);
  if (!(std::abs(r) > 0.0)) return std::numeric_limits<double>::quiet_NaN();
  return normal.dot(P.topLeftCorner<3, 3>() * normal) / (r * r);
}

// --- StopRule, options, names ------------------------------------------------
StopRule StopRule::horizon(double seconds) {
  StopRule rule;
  rule.kind = Kind::kHorizon;
  rule.horizon_s = seconds;
  return rule;
}

StopRule StopRule::ground(double height_m) {
  StopRule rule;
  rule.kind = Kind::kGround;
  rule.normal = Eigen::Vector3d::UnitZ();
  rule.offset_m = height_m;
  return rule;
}

StopRule StopRule::plane(const Eigen::Vector3d& normal, double offset_m) {
  StopRule rule;
  rule.kind = Kind::kPlane;
  rule.normal = normal;
  rule.offset_m = offset_m;
  return rule;
}

void StopRule::validate() const {
  std::ostringstream msg;
  if (kind == Kind::kHorizon && !(std::isfinite(horizon_s) && horizon_s > 0.0)) {
    msg << "stop horizon must be finite and > 0 s, got " << horizon_s;
    throw Error(msg.str());
  }
  if (kind != Kind::kHorizon) {
    if (!normal.allFinite() || normal.norm() < 1e-12 || !std::isfinite(offset_m)) {
      msg << "stop plane needs a finite non-zero normal and a finite offset, got n = ("
          << normal.transpose() << "), d = " << offset_m;
      throw Error(msg.str());
    }
  }
}

void PredictorOptions::validate() const {
  std::ostringstream msg;
  if (!(std::isfinite(dt_s) && dt_s > 0.0)) {
    msg << "dt must be finite and > 0 s, got " << dt_s;
    throw Error(msg.str());
  }
  if (!(std::isfinite(rk45_tolerance) && rk45_tolerance > 0.0)) {
    msg << "rk45 tolerance must be finite and > 0, got " << rk45_tolerance;
    throw Error(msg.str());
  }
  if (!(std::isfinite(rk45_max_dt_s) && rk45_max_dt_s > 0.0)) {
    msg << "rk45 max dt must be finite and > 0 s, got " << rk45_max_dt_s;
    throw Error(msg.str());
  }
  if (!(std::isfinite(max_horizon_s) && max_horizon_s > 0.0)) {
    msg << "max horizon must be finite and > 0 s, got " << max_horizon_s;
    throw Error(msg.str());
  }
  stop.validate();
  const double span = prediction_span(*this);
  if (integrator != IntegratorKind::kRk45 && span / dt_s > kMaxSteps) {
    msg << "dt " << dt_s << " s over " << span << " s is " << span / dt_s << " steps, more than "
        << kMaxSteps << " (raise dt or lower the horizon)";
    throw Error(msg.str());
  }
}

IntegratorKind parse_integrator(const std::string& name) {
  if (name == "paper-euler") return IntegratorKind::kPaperEuler;
  if (name == "rk4") return IntegratorKind::kRk4;
  if (name == "rk45") return IntegratorKind::kRk45;
  throw Error("unknown integrator '" + name + "' (expected paper-euler, rk4 or rk45)");
}

std::string to_string(IntegratorKind kind) {
  switch (kind) {
    case IntegratorKind::kPaperEuler:
      return "paper-euler";
    case IntegratorKind::kRk4:
      return "rk4";
    case IntegratorKind::kRk45:
      return "rk45";
  }
  return "?";
}

const char* to_string(StopReason reason) {
  switch (reason) {
    case StopReason::kHorizon:
      return "horizon";
    case StopReason::kCrossing:
      return "crossing";
    case StopReason::kMaxHorizon:
      return "max-horizon";
  }
  return "?";
}

const char* to_string(PredictStatus status) {
  switch (status) {
    case PredictStatus::kOk:
      return "ok";
    case PredictStatus::kNotFinite:
      return "not-finite";
    case PredictStatus::kBadCovariance:
      return "bad-covariance";
    case PredictStatus::kDiverged:
      return "diverged";
  }
  return "?";
}

// --- PredictedPath -------------------------------------------------------------
PathPoint PredictedPath::at(double t_s) const {
  if (points.empty()) return {};
  if (!(t_s > points.front().t_s)) return points.front();  // also NaN
  if (t_s >= points.back().t_s) return points.back();
  const auto upper = std::upper_bound(points.begin(), points.end(), t_s,
                                      [](double t, const PathPoint& q) { return t < q.t_s; });
  const PathPoint& b = *upper;
  const PathPoint& a = *(upper - 1);
  const double h = b.t_s - a.t_s;
  const double s = (t_s - a.t_s) / h;
  // Cubic Hermite on positions and velocities.
  const double s2 = s * s, s3 = s2 * s;
  PathPoint out;
  out.t_s = t_s;
  out.p_world = (2 * s3 - 3 * s2 + 1) * a.p_world + (s3 - 2 * s2 + s) * h * a.v_world +
                (-2 * s3 + 3 * s2) * b.p_world + (s3 - s2) * h * b.v_world;
  out.v_world = ((6 * s2 - 6 * s) * a.p_world + (3 * s2 - 4 * s + 1) * h * a.v_world +
                 (-6 * s2 + 6 * s) * b.p_world + (3 * s2 - 2 * s) * h * b.v_world) /
                h;
  return out;
}

void PredictedPath::clear() {
  points.clear();
  covariance.clear();
  final_covariance.resize(0, 0);
  stop_reason = StopReason::kHorizon;
  steps = 0;
  rejected_steps = 0;
}

// --- Predictor ---------------------------------------------------------------
Predictor::Predictor() : Predictor(FlightModel(), PredictorOptions{}) {}

Predictor::Predictor(const FlightModel& model, const PredictorOptions& options)
    : model_(model), options_(options) {
  options_.validate();
  if (options_.stop.kind != StopRule::Kind::kHorizon) {
    options_.stop.offset_m /= options_.stop.normal.norm();
    options_.stop.normal.normalize();
  }
}

PredictedPath Predictor::predict(const BallState& state) const {
  PredictedPath path;
  const PredictStatus status = predict(state, path);
  if (status != PredictStatus::kOk) {
    throw Error(std::string("predict: state refused (") + to_string(status) + ")");
  }
  return path;
}

PredictStatus Predictor::predict(const BallState& state, PredictedPath& path) const {
  path.clear();
  if (!std::isfinite(state.t_s) || !finite(state.p_world) || !finite(state.v_world) ||
      !finite(state.spin_world) ||
      (state.drag_k && !(std::isfinite(*state.drag_k) && *state.drag_k >= 0.0))) {
    return PredictStatus::kNotFinite;
  }
  const auto layout = covariance_layout(state);
  if (!layout || !state.covariance.allFinite()) return PredictStatus::kBadCovariance;

  // The acceleration is chosen once per prediction, not per evaluation.
  const Eigen::Vector3d spin = state.spin_world;
  const bool spinning = !spin.isZero(0.0) && model_.magnus_coefficient() != 0.0;
  const IntegrationContext context{model_, options_, state, *layout, path};
  if (state.drag_k) {
    const double k = *state.drag_k;
    return integrate(context, [&](const Eigen::Vector3d& vel) -> Eigen::Vector3d {
      return model_.acceleration_with_k(vel, k, spin);
    });
  }
  if (spinning) {
    return integrate(context, [&](const Eigen::Vector3d& vel) -> Eigen::Vector3d {
      return model_.acceleration(vel, spin);
    });
  }
  return integrate(context, [&](const Eigen::Vector3d& vel) -> Eigen::Vector3d {
    return model_.acceleration(vel);
  });
}

}  // namespace intercept::prediction
