#pragma once
// BatchPredictor: many ball states (particles, sigma points, a planner's candidates) predicted at
// once over a horizon, the stepping vectorised across states.
//
// Same equations, integrators and time grid as Predictor (flight_model.hpp, integrator.hpp):
//   dp_world/dt = v_world,  dv_world/dt = g - k |v| v + c_M (w x v)
// per state with its own k [1/m] (BallState::drag_k: FlightModel::acceleration_with_k) or, for a
// state without one (drag_k NaN here), the model's own drag (FlightModel::acceleration: Morrison's
// table evaluated per state by the same scalar code, the slow path; a constant-Cd or direct-k
// model is the fast constant-k path). Fixed steps t_n = n dt (the last one shortened to end on
// the horizon), paper-euler or rk4, exactly as Predictor with a horizon stop rule: the results
// equal Predictor's to rounding (~1e-13 m after 1 s; tested to 1e-12 m, FMA clones included).
//
// Layout: structure of arrays (px[], py[], ... one Eigen::ArrayXd per component, world frame
// ENU, SI units). States are stepped in blocks of kBlockLanes lanes held on the stack; the hot
// loop is plain loops over contiguous doubles that the compiler vectorises. The kernel is built
// three times (x86-64: baseline SSE2; AVX2+FMA; AVX-512 F/DQ/VL/BW/CD) and the widest one the CPU
// supports is chosen at run time (__builtin_cpu_supports), so the default build runs on any
// x86-64. Eigen's own packet math is fixed at compile time and is not used in the kernel.
//
// Stop rule: the horizon only (Predictor's max_horizon_s caps it the same way). Outputs: the
// states at caller-given elapsed times (snapshots, interpolated between steps by the same cubic
// Hermite as PredictedPath::at) and at the end. predict() never throws and, once the output is
// sized for the batch, never allocates.

#include <Eigen/Core>

#include <vector>

#include "intercept/prediction/flight_model.hpp"
#include "intercept/prediction/predictor.hpp"

namespace intercept::prediction {

/// N ball states sharing one start time, structure of arrays (world frame ENU, SI units).
struct BallStateBatch {
  Eigen::ArrayXd px, py, pz;  ///< p_world [m]
  Eigen::ArrayXd vx, vy, vz;  ///< v_world [m/s]
  Eigen::ArrayXd wx, wy, wz;  ///< spin_world [rad/s]
  /// Drag parameter k [1/m] as BallState::drag_k; NaN: none (the model's own drag).
  Eigen::ArrayXd drag_k;

  Eigen::Index size() const { return px.size(); }
  /// Sizes every array to n (no allocation when already n); new entries are zero, k NaN.
  void resize(Eigen::Index n);
  /// Lane i from a BallState (its t_s and covariance are not used).
  void set(Eigen::Index i, const BallState& state);
};

/// Positions and velocities of N states at one time (world frame ENU, SI units).
struct KinematicsBatch {
  Eigen::ArrayXd px, py, pz, vx, vy, vz;

  Eigen::Index size() const { return px.size(); }
  void resize(Eigen::Index n);
  Eigen::Vector3d p_world(Eigen::Index i) const { return {px[i], py[i], pz[i]}; }
  Eigen::Vector3d v_world(Eigen::Index i) const { return {vx[i], vy[i], vz[i]}; }
};

/// The result of BatchPredictor::predict. Lanes whose status is not kOk hold NaN.
struct BatchPath {
  /// Absolute time of snapshot j [s] (t0 + the j-th requested elapsed time).
  std::vector<double> snapshot_t_s;
  /// snapshots[j]: every state at snapshot_t_s[j].
  std::vector<KinematicsBatch> snapshots;
  double final_t_s = 0.0;
  KinematicsBatch final_state;
  /// Per state: kOk, kNotFinite (refused input) or kDiverged (as Predictor would say).
  std::vector<PredictStatus> status;
  /// Integration steps taken (the same for every state).
  int steps = 0;
};

class BatchPredictor {
 public:
  /// The kernel's instruction set, chosen at run time.
  enum class Simd { kBaseline, kAvx2Fma, kAvx512 };
  /// States per stack-held block of the kernel.
  static constexpr int kBlockLanes = 64;

  /// `options` as for Predictor; the integrator must be paper-euler or rk4 and the stop rule a
  /// horizon. `snapshot_times_s`: elapsed times since the start [s], ascending, each in
  /// [0, span] with span = min(horizon, max_horizon_s). Throws intercept::Error otherwise.
  BatchPredictor(const FlightModel& model, const PredictorOptions& options,
                 std::vector<double> snapshot_times_s = {});

  const FlightModel& model() const { return model_; }
  const PredictorOptions& options() const { return options_; }
  const std::vector<double>& snapshot_times_s() const { return snapshot_times_s_; }
  /// Prediction span [s] (the horizon capped by max_horizon_s).
  double span_s() const { return span_; }

  /// Predicts every state of `states` from t0_s into `path` (resized to the batch; no allocation
  /// when already of that size). Never throws. Returns the number of states with status kOk.
  int predict(double t0_s, const BallStateBatch& states, BatchPath& path) const;

  /// The kernel in use and the widest one this CPU supports.
  Simd simd() const { return simd_; }
  static Simd best_supported_simd();
  /// Selects a kernel (tests compare them); throws intercept::Error if the CPU lacks it.
  void set_simd(Simd simd);

 private:
  FlightModel model_;
  PredictorOptions options_;
  std::vector<double> snapshot_times_s_;
  // The fixed steps [s], as Predictor takes them: (n + 1) dt - n dt, the last one to the span.
  std::vector<double> step_s_;
  // Snapshot j lies in step snapshot_step_[j] (from t_n to t_n+1) at fraction
  // snapshot_fraction_[j].
  std::vector<int> snapshot_step_;
  std::vector<double> snapshot_fraction_;
  double span_ = 0.0;
  Simd simd_ = Simd::kBaseline;
};

const char* to_string(BatchPredictor::Simd simd);

}  // namespace intercept::prediction
