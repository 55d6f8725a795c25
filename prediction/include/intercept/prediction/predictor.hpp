#pragma once
// Predictor: integrates a ball state forward until a stop rule and returns
// the predicted path, optionally with its propagated covariance.
//
// State and covariance layout (world frame ENU, SI units):
//   x = [p (3), v (3), k (1, only if BallState::drag_k is set), w (3, only if
//        the covariance is 9 or 10 wide)]
// so a covariance is 6x6 (p, v), 7x7 (p, v, k), 9x9 (p, v, w) or 10x10.
// Covariance propagation is the linearised (EKF-style) one: per integration
// step P <- F P F^T with F = d x_next / d x of that very step (automatic
// differentiation of the integrator), no process noise.
//
// At a crossing (StopReason::kCrossing) the covariance is that of the crossing state, not of the
// state at the nominal crossing time: the crossing time t* is itself a function of the state
// (n . p(t*) = d), so to first order
//   delta t* = -n . delta p / (n . v),   delta x(t*) = Phi delta x,
//   Phi = I - f(x) n_x^T / (n . v),  f = dx/dt = [v; a; 0 (k, w)],  n_x = [n; 0],
// and P <- Phi P Phi^T (project_covariance_onto_plane below). The projected covariance has
// n^T P_pp n = 0: the position spread lies in the plane, the along-path spread moves into the
// velocity block and the crossing time (crossing_time_variance).
//
// Stop rules: a horizon (t_end = t0 + horizon), the ground (z = h, crossed
// downwards; a ball starting on or below it and not rising has landed at t0)
// or an arbitrary plane n . p = d (crossed from the side the ball starts on;
// a ball starting on the plane must leave it first). A path that dips through
// the plane and back within one step (long rk45 steps) is caught by testing
// the extremum of the step's interpolant. A crossing is located exactly: the root of the quintic
// Hermite interpolant of the step (positions, velocities and accelerations at both ends), not the
// end of the last step. A prediction that does not reach its plane stops at max_horizon_s with
// StopReason::kMaxHorizon.

#include <Eigen/Core>

#include <optional>
#include <vector>

#include "intercept/prediction/flight_model.hpp"
#include "intercept/prediction/integrator.hpp"

namespace intercept::prediction {

struct StopRule {
  enum class Kind { kHorizon, kGround, kPlane };
  Kind kind = Kind::kGround;
  double horizon_s = 0.0;                             ///< kHorizon
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< kGround, kPlane (unit after validate)
  double offset_m = 0.0;                              ///< n . p = offset_m

  static StopRule horizon(double seconds);
  static StopRule ground(double height_m = 0.0);
  static StopRule plane(const Eigen::Vector3d& normal, double offset_m);
  /// Throws intercept::Error for a non-positive horizon or a zero/non-finite normal.
  void validate() const;
};

struct PredictorOptions {
  IntegratorKind integrator = IntegratorKind::kRk4;
  /// Fixed step for paper-euler and rk4; first trial step for rk45 [s].
  double dt_s = 1e-3;
  /// rk45: mixed per-step error tolerance, |err_i| <= tol (1 + |x_i|) for p [m] and v [m/s].
  double rk45_tolerance = 1e-9;
  /// rk45: largest step [s].
  double rk45_max_dt_s = 0.05;
  /// A prediction never runs longer than this [s] (a longer horizon is cut, kMaxHorizon).
  double max_horizon_s = 10.0;
  /// Most fixed steps one prediction may take (every step is stored in the path).
  static constexpr double kMaxSteps = 2e6;
  StopRule stop = StopRule::ground(0.0);
  /// Throws intercept::Error naming the first invalid field.
  void validate() const;
};

/// A ball state to predict from.
struct BallState {
  double t_s = 0.0;
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d spin_world = Eigen::Vector3d::Zero();  ///< [rad/s]
  /// Estimated drag parameter [1/m]; when set it replaces the model's drag.
  std::optional<double> drag_k;
  /// Empty, or 6/7/9/10 square per the layout above.
  Eigen::MatrixXd covariance;
};

struct PathPoint {
  double t_s = 0.0;
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_world = Eigen::Vector3d::Zero();
};

enum class StopReason { kHorizon, kCrossing, kMaxHorizon };
/// kDiverged: the integration left the finite range (absurd speeds for the step).
enum class PredictStatus { kOk, kNotFinite, kBadCovariance, kDiverged };

const char* to_string(StopReason reason);
const char* to_string(PredictStatus status);

struct PredictedPath {
  /// points.front() is the initial state; points.back() the final one (the
  /// exact crossing for a plane or ground rule).
  std::vector<PathPoint> points;
  /// Empty without an input covariance; else the 6x6 (p, v) block per point. At a crossing the
  /// last one is projected onto the stop plane (see the header's comment).
  std::vector<Eigen::Matrix<double, 6, 6>> covariance;
  /// Full propagated covariance (input layout) at the final point; projected onto the stop plane
  /// at a crossing, as covariance.back().
  Eigen::MatrixXd final_covariance;
  StopReason stop_reason = StopReason::kHorizon;
  /// Number of integration steps taken (accepted steps for rk45).
  int steps = 0;
  /// rk45: steps rejected by the error control and retried smaller.
  int rejected_steps = 0;

  const PathPoint& final() const { return points.back(); }
  /// Position and velocity at time t [s], interpolated (cubic Hermite) between
  /// path points; clamped to the path's time span (NaN gives the first point).
  /// Its error grows with the step: ~1e-11 m at 1 ms, ~3e-7 m on 50 ms rk45 steps.
  PathPoint at(double t_s) const;
  void clear();
};

/// The covariance P of a (p, v) state at a path point, projected onto the plane through that
/// point with normal `normal` (any length): Phi P Phi^T with Phi = I - f n_x^T / (n . v),
/// f = [v; a], n_x = [n; 0] (the header's comment). For a planner: the spread of where and with
/// what velocity the ball crosses a plane (a catch plane, the ground). v_world [m/s], a_world
/// [m/s^2] the path's velocity and acceleration there. Returns P unchanged when n . v = 0 (the
/// path grazes the plane: the crossing time is not differentiable) or anything is not finite.
Eigen::Matrix<double, 6, 6> project_covariance_onto_plane(const Eigen::Matrix<double, 6, 6>& P,
                                                          const Eigen::Vector3d& v_world,
                                                          const Eigen::Vector3d& a_world,
                                                          const Eigen::Vector3d& normal);
/// Variance [s^2] of the time at which the state with (p, v) covariance P (taken at the path
/// point, before projection) crosses the plane through it: n^T P_pp n / (n . v)^2. NaN when
/// n . v = 0.
double crossing_time_variance(const Eigen::Matrix<double, 6, 6>& P, const Eigen::Vector3d& v_world,
                              const Eigen::Vector3d& normal);

class Predictor {
 public:
  Predictor();
  /// Throws intercept::Error if the options are invalid.
  Predictor(const FlightModel& model, const PredictorOptions& options);

  const FlightModel& model() const { return model_; }
  const PredictorOptions& options() const { return options_; }

  /// Predicts from `state` into `path` (cleared first; its capacity is reused).
  /// Never throws: a non-finite state or a covariance of the wrong size or
  /// with non-finite entries is refused with a status and an empty path.
  PredictStatus predict(const BallState& state, PredictedPath& path) const;
  /// Convenience overload; throws intercept::Error if the state is refused.
  PredictedPath predict(const BallState& state) const;

 private:
  FlightModel model_;
  PredictorOptions options_;
};

}  // namespace intercept::prediction
