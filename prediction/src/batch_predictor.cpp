// BatchPredictor: the kernel and its run-time dispatch. This file is compiled with
// -fno-math-errno (prediction/CMakeLists.txt) so that std::sqrt vectorises (no errno store).
// Check the vectorisation with -fopt-info-vec: every lane loop of run_block is vectorised in
// the AVX2 and AVX-512 builds of the kernel.

#include "intercept/prediction/batch_predictor.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "intercept/prediction/error.hpp"

namespace intercept::prediction {
namespace {

constexpr int kLanes = BatchPredictor::kBlockLanes;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// One block of states on the stack: state, the acceleration at it (the next step's a1), its
// speed (for the divergence test), parameters, and a copy of p, v before the step (snapshots).
struct alignas(64) Block {
  double px[kLanes], py[kLanes], pz[kLanes], vx[kLanes], vy[kLanes], vz[kLanes];
  double ax[kLanes], ay[kLanes], az[kLanes], speed[kLanes];
  double k[kLanes], wx[kLanes], wy[kLanes], wz[kLanes];
  double bad[kLanes];  // 1 once the lane diverged
  double qx[kLanes], qy[kLanes], qz[kLanes], ux[kLanes], uy[kLanes], uz[kLanes];
  bool model_drag[kLanes];  // the model's Morrison drag (scalar table), not k
};

struct KernelArgs {
  Block* block = nullptr;
  const FlightModel* model = nullptr;
  const double* step_s = nullptr;
  int step_count = 0;
  bool rk4 = true;
  bool all_constant_k = true;
  const int* snapshot_step = nullptr;
  const double* snapshot_fraction = nullptr;
  int snapshot_count = 0;
  KinematicsBatch* snapshots = nullptr;
  Eigen::Index lane0 = 0;  // the block's first lane in the batch
  int lanes = 0;           // valid lanes of the block
};

// a(v) of lane i, as FlightModel::acceleration_with_k (or acceleration for Morrison lanes):
//   a = -(k |v|) v - g e_z + c_M (w x v), in the same operation order.
template <bool kConstantK>
[[gnu::always_inline]] inline void accel(const Block& b, const FlightModel& model, int i, double g,
                                         double cm, double vx, double vy, double vz, double& ax,
                                         double& ay, double& az, double& speed) {
  const double s2 = vx * vx + vy * vy + vz * vz;
  speed = std::sqrt(s2);
  double c;
  if constexpr (kConstantK) {
    c = b.k[i] * speed;
  } else {
    c = b.model_drag[i] ? model.drag_times_speed(s2) : b.k[i] * speed;
  }
  ax = -c * vx + cm * (b.wy[i] * vz - b.wz[i] * vy);
  ay = -c * vy + cm * (b.wz[i] * vx - b.wx[i] * vz);
  az = (-c * vz - g) + cm * (b.wx[i] * vy - b.wy[i] * vx);
}

// Every step of one block, then the snapshots inside each step (cubic Hermite, PredictedPath::at).
template <bool kConstantK, bool kRk4>
[[gnu::always_inline]] inline void run_block_steps(const KernelArgs& args) {
  Block& b = *args.block;
  const FlightModel& model = *args.model;
  const double g = model.gravity();
  const double cm = model.magnus_coefficient();
  const double two_g = 2.0 * std::abs(g);
  int next_snapshot = 0;
  for (int n = 0; n < args.step_count; ++n) {
    const double h = args.step_s[n];
    const bool snapshot_here =
        next_snapshot < args.snapshot_count && args.snapshot_step[next_snapshot] == n;
    if (snapshot_here) {
      std::copy_n(b.px, kLanes, b.qx);
      std::copy_n(b.py, kLanes, b.qy);
      std::copy_n(b.pz, kLanes, b.qz);
      std::copy_n(b.vx, kLanes, b.ux);
      std::copy_n(b.vy, kLanes, b.uy);
      std::copy_n(b.vz, kLanes, b.uz);
    }
    const double half = 0.5 * h, sixth = h / 6.0, euler_p = 0.5 * h * h;
    const double growth = two_g * h;
    for (int i = 0; i < kLanes; ++i) {
      const double vx = b.vx[i], vy = b.vy[i], vz = b.vz[i];
      const double a1x = b.ax[i], a1y = b.ay[i], a1z = b.az[i];
      double pnx, pny, pnz, vnx, vny, vnz;
      if constexpr (kRk4) {
        double s;
        const double v2x = vx + a1x * half, v2y = vy + a1y * half, v2z = vz + a1z * half;
        double a2x, a2y, a2z;
        accel<kConstantK>(b, model, i, g, cm, v2x, v2y, v2z, a2x, a2y, a2z, s);
        const double v3x = vx + a2x * half, v3y = vy + a2y * half, v3z = vz + a2z * half;
        double a3x, a3y, a3z;
        accel<kConstantK>(b, model, i, g, cm, v3x, v3y, v3z, a3x, a3y, a3z, s);
        const double v4x = vx + a3x * h, v4y = vy + a3y * h, v4z = vz + a3z * h;
        double a4x, a4y, a4z;
        accel<kConstantK>(b, model, i, g, cm, v4x, v4y, v4z, a4x, a4y, a4z, s);
        pnx = b.px[i] + (vx + 2.0 * (v2x + v3x) + v4x) * sixth;
        pny = b.py[i] + (vy + 2.0 * (v2y + v3y) + v4y) * sixth;
        pnz = b.pz[i] + (vz + 2.0 * (v2z + v3z) + v4z) * sixth;
        vnx = vx + (a1x + 2.0 * (a2x + a3x) + a4x) * sixth;
        vny = vy + (a1y + 2.0 * (a2y + a3y) + a4y) * sixth;
        vnz = vz + (a1z + 2.0 * (a2z + a3z) + a4z) * sixth;
      } else {  // the paper's Eq. 6
        pnx = b.px[i] + (vx * h + a1x * euler_p);
        pny = b.py[i] + (vy * h + a1y * euler_p);
        pnz = b.pz[i] + (vz * h + a1z * euler_p);
        vnx = vx + a1x * h;
        vny = vy + a1y * h;
        vnz = vz + a1z * h;
      }
      double anx, any, anz, speed;
      accel<kConstantK>(b, model, i, g, cm, vnx, vny, vnz, anx, any, anz, speed);
      // Predictor's divergence tests: a non-finite value, or a speed gain beyond gravity's.
      const double sum = pnx + pny + pnz + vnx + vny + vnz + anx + any + anz;
      const bool diverged = !(std::abs(sum) <= std::numeric_limits<double>::max()) |
                            (speed > 1.01 * b.speed[i] + growth + 1e-9);
      b.bad[i] = diverged ? 1.0 : b.bad[i];
      b.px[i] = pnx;
      b.py[i] = pny;
      b.pz[i] = pnz;
      b.vx[i] = vnx;
      b.vy[i] = vny;
      b.vz[i] = vnz;
      b.ax[i] = anx;
      b.ay[i] = any;
      b.az[i] = anz;
      b.speed[i] = speed;
    }
    while (next_snapshot < args.snapshot_count && args.snapshot_step[next_snapshot] == n) {
      const double s = args.snapshot_fraction[next_snapshot];
      const double s2 = s * s, s3 = s2 * s;
      const double c0 = 2 * s3 - 3 * s2 + 1, c1 = (s3 - 2 * s2 + s) * h, c2 = -2 * s3 + 3 * s2,
                   c3 = (s3 - s2) * h;
      const double d0 = 6 * s2 - 6 * s, d1 = (3 * s2 - 4 * s + 1) * h, d2 = -6 * s2 + 6 * s,
                   d3 = (3 * s2 - 2 * s) * h;
      KinematicsBatch& out = args.snapshots[next_snapshot];
      double* const ox = out.px.data() + args.lane0;
      double* const oy = out.py.data() + args.lane0;
      double* const oz = out.pz.data() + args.lane0;
      double* const ovx = out.vx.data() + args.lane0;
      double* const ovy = out.vy.data() + args.lane0;
      double* const ovz = out.vz.data() + args.lane0;
      for (int i = 0; i < args.lanes; ++i) {
        ox[i] = c0 * b.qx[i] + c1 * b.ux[i] + c2 * b.px[i] + c3 * b.vx[i];
        oy[i] = c0 * b.qy[i] + c1 * b.uy[i] + c2 * b.py[i] + c3 * b.vy[i];
        oz[i] = c0 * b.qz[i] + c1 * b.uz[i] + c2 * b.pz[i] + c3 * b.vz[i];
        ovx[i] = (d0 * b.qx[i] + d1 * b.ux[i] + d2 * b.px[i] + d3 * b.vx[i]) / h;
        ovy[i] = (d0 * b.qy[i] + d1 * b.uy[i] + d2 * b.py[i] + d3 * b.vy[i]) / h;
        ovz[i] = (d0 * b.qz[i] + d1 * b.uz[i] + d2 * b.pz[i] + d3 * b.vz[i]) / h;
      }
      ++next_snapshot;
    }
  }
}

// The initial acceleration and speed, then all steps.
template <bool kConstantK>
[[gnu::always_inline]] inline void run_block_model(const KernelArgs& args) {
  Block& b = *args.block;
  const FlightModel& model = *args.model;
  for (int i = 0; i < kLanes; ++i) {
    accel<kConstantK>(b, model, i, model.gravity(), model.magnus_coefficient(), b.vx[i], b.vy[i],
                      b.vz[i], b.ax[i], b.ay[i], b.az[i], b.speed[i]);
  }
  if (args.rk4) {
    run_block_steps<kConstantK, true>(args);
  } else {
    run_block_steps<kConstantK, false>(args);
  }
}

[[gnu::always_inline]] inline void run_block(const KernelArgs& args) {
  if (args.all_constant_k) {
    run_block_model<true>(args);
  } else {
    run_block_model<false>(args);
  }
}

// The same kernel for three instruction sets (FMA contraction in the wider two changes only
// the last bits; the tests hold every build to 1e-12 m of Predictor).
void run_block_baseline(const KernelArgs& args) { run_block(args); }
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define INTERCEPT_BATCH_X86_CLONES 1
__attribute__((target("avx2,fma"))) void run_block_avx2(const KernelArgs& args) { run_block(args); }
__attribute__((target("avx512f,avx512dq,avx512vl,avx512bw,avx512cd,avx2,fma"))) void
run_block_avx512(const KernelArgs& args) {
  run_block(args);
}
#endif

bool cpu_has(BatchPredictor::Simd simd) {
  switch (simd) {
    case BatchPredictor::Simd::kBaseline:
      return true;
#ifdef INTERCEPT_BATCH_X86_CLONES
    case BatchPredictor::Simd::kAvx2Fma:
      __builtin_cpu_init();
      return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    case BatchPredictor::Simd::kAvx512:
      __builtin_cpu_init();
      return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") &&
             __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
             __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512bw") &&
             __builtin_cpu_supports("avx512cd");
#else
    default:
      return false;
#endif
  }
  return false;
}

bool lane_finite(const BallStateBatch& s, Eigen::Index i) {
  const double sum =
      s.px[i] + s.py[i] + s.pz[i] + s.vx[i] + s.vy[i] + s.vz[i] + s.wx[i] + s.wy[i] + s.wz[i];
  const double k = s.drag_k[i];
  return std::isfinite(sum) && (std::isnan(k) || (std::isfinite(k) && k >= 0.0));
}

void fill_nan(KinematicsBatch& batch, Eigen::Index i) {
  batch.px[i] = batch.py[i] = batch.pz[i] = kNaN;
  batch.vx[i] = batch.vy[i] = batch.vz[i] = kNaN;
}

}  // namespace

// --- SoA containers ------------------------------------------------------------------------
void BallStateBatch::resize(Eigen::Index n) {
  const Eigen::Index old = size();
  for (Eigen::ArrayXd* a : {&px, &py, &pz, &vx, &vy, &vz, &wx, &wy, &wz, &drag_k}) {
    if (a->size() != n) a->conservativeResize(n);
  }
  if (n > old) {
    for (Eigen::ArrayXd* a : {&px, &py, &pz, &vx, &vy, &vz, &wx, &wy, &wz}) {
      a->tail(n - old).setZero();
    }
    drag_k.tail(n - old).setConstant(kNaN);
  }
}

void BallStateBatch::set(Eigen::Index i, const BallState& state) {
  px[i] = state.p_world.x();
  py[i] = state.p_world.y();
  pz[i] = state.p_world.z();
  vx[i] = state.v_world.x();
  vy[i] = state.v_world.y();
  vz[i] = state.v_world.z();
  wx[i] = state.spin_world.x();
  wy[i] = state.spin_world.y();
  wz[i] = state.spin_world.z();
  drag_k[i] = state.drag_k.value_or(kNaN);
}

void KinematicsBatch::resize(Eigen::Index n) {
  for (Eigen::ArrayXd* a : {&px, &py, &pz, &vx, &vy, &vz}) {
    if (a->size() != n) a->resize(n);
  }
}

// --- BatchPredictor ------------------------------------------------------------------------
const char* to_string(BatchPredictor::Simd simd) {
  switch (simd) {
    case BatchPredictor::Simd::kBaseline:
      return "baseline";
    case BatchPredictor::Simd::kAvx2Fma:
      return "avx2-fma";
    case BatchPredictor::Simd::kAvx512:
      return "avx512";
  }
  return "?";
}

BatchPredictor::Simd BatchPredictor::best_supported_simd() {
  if (cpu_has(Simd::kAvx512)) return Simd::kAvx512;
  if (cpu_has(Simd::kAvx2Fma)) return Simd::kAvx2Fma;
  return Simd::kBaseline;
}

void BatchPredictor::set_simd(Simd simd) {
  if (!cpu_has(simd)) {
    throw Error(std::string("batch predictor: this CPU has no ") + to_string(simd) + " kernel");
  }
  simd_ = simd;
}

BatchPredictor::BatchPredictor(const FlightModel& model, const PredictorOptions& options,
                               std::vector<double> snapshot_times_s)
    : model_(model), options_(options), snapshot_times_s_(std::move(snapshot_times_s)) {
  options_.validate();
  if (options_.integrator == IntegratorKind::kRk45) {
    throw Error("batch predictor: integrator must be paper-euler or rk4 (fixed steps), got rk45");
  }
  if (options_.stop.kind != StopRule::Kind::kHorizon) {
    throw Error("batch predictor: the stop rule must be a horizon");
  }
  span_ = std::min(options_.stop.horizon_s, options_.max_horizon_s);
  // Predictor's grid: t_n = n h exactly, the last step ends on the span.
  const double h = options_.dt_s;
  const double min_step = 1e-12 * std::max(1.0, span_);
  double elapsed = 0.0;
  std::vector<double> edges{0.0};
  while (elapsed < span_) {
    const bool last = elapsed + h >= span_ - min_step;
    const double next = last ? span_ : static_cast<double>(step_s_.size() + 1) * h;
    step_s_.push_back(next - elapsed);
    edges.push_back(next);
    elapsed = next;
  }
  double previous = 0.0;
  for (std::size_t j = 0; j < snapshot_times_s_.size(); ++j) {
    const double tau = snapshot_times_s_[j];
    if (!(std::isfinite(tau) && tau >= previous && tau <= span_)) {
      std::ostringstream msg;
      msg << "batch predictor: snapshot_times_s[" << j << "] = " << tau
          << " must be finite, ascending and in [0, " << span_ << "] s";
      throw Error(msg.str());
    }
    previous = tau;
    // The step n with t_n <= tau < t_n+1 (the last step for tau = span).
    const auto upper = std::upper_bound(edges.begin(), edges.end(), tau);
    auto n = static_cast<int>(upper - edges.begin()) - 1;
    n = std::min(n, static_cast<int>(step_s_.size()) - 1);
    const double fraction = std::clamp(
        (tau - edges[static_cast<std::size_t>(n)]) / step_s_[static_cast<std::size_t>(n)], 0.0,
        1.0);
    snapshot_step_.push_back(n);
    snapshot_fraction_.push_back(fraction);
  }
  simd_ = best_supported_simd();
}

int BatchPredictor::predict(double t0_s, const BallStateBatch& states, BatchPath& path) const {
  const Eigen::Index n = states.size();
  const std::size_t snapshot_count = snapshot_times_s_.size();
  path.snapshot_t_s.resize(snapshot_count);
  path.snapshots.resize(snapshot_count);
  for (std::size_t j = 0; j < snapshot_count; ++j) {
    path.snapshot_t_s[j] = t0_s + snapshot_times_s_[j];
    path.snapshots[j].resize(n);
  }
  path.final_t_s = t0_s + span_;
  path.final_state.resize(n);
  path.status.assign(static_cast<std::size_t>(n), PredictStatus::kOk);
  path.steps = static_cast<int>(step_s_.size());
  bool sizes_ok = true;
  for (const Eigen::ArrayXd* a : {&states.py, &states.pz, &states.vx, &states.vy, &states.vz,
                                  &states.wx, &states.wy, &states.wz, &states.drag_k}) {
    sizes_ok = sizes_ok && a->size() == n;
  }
  if (!sizes_ok) {  // a batch whose arrays disagree: nothing is predicted
    std::fill(path.status.begin(), path.status.end(), PredictStatus::kNotFinite);
    for (Eigen::Index i = 0; i < n; ++i) {
      fill_nan(path.final_state, i);
      for (KinematicsBatch& s : path.snapshots) fill_nan(s, i);
    }
    return 0;
  }

  const bool morrison = model_.options().drag.kind == DragModel::Kind::kMorrison;
  const double model_k = morrison ? 0.0 : model_.drag_parameter(1.0);
  void (*kernel)(const KernelArgs&) = run_block_baseline;
#ifdef INTERCEPT_BATCH_X86_CLONES
  if (simd_ == Simd::kAvx2Fma) kernel = run_block_avx2;
  if (simd_ == Simd::kAvx512) kernel = run_block_avx512;
#endif
  Block block;
  KernelArgs args;
  args.block = &block;
  args.model = &model_;
  args.step_s = step_s_.data();
  args.step_count = static_cast<int>(step_s_.size());
  args.rk4 = options_.integrator == IntegratorKind::kRk4;
  args.snapshot_step = snapshot_step_.data();
  args.snapshot_fraction = snapshot_fraction_.data();
  args.snapshot_count = static_cast<int>(snapshot_count);
  args.snapshots = path.snapshots.data();

  int ok = 0;
  for (Eigen::Index lane0 = 0; lane0 < n; lane0 += kLanes) {
    const int lanes = static_cast<int>(std::min<Eigen::Index>(kLanes, n - lane0));
    args.lane0 = lane0;
    args.lanes = lanes;
    args.all_constant_k = true;
    for (int i = 0; i < kLanes; ++i) {
      const Eigen::Index s = lane0 + i;
      const bool valid = i < lanes && lane_finite(states, s);
      if (i < lanes && !valid) path.status[static_cast<std::size_t>(s)] = PredictStatus::kNotFinite;
      // Padding and refused lanes fly a resting ball with k = 0 (cheap, finite).
      block.px[i] = valid ? states.px[s] : 0.0;
      block.py[i] = valid ? states.py[s] : 0.0;
      block.pz[i] = valid ? states.pz[s] : 0.0;
      block.vx[i] = valid ? states.vx[s] : 0.0;
      block.vy[i] = valid ? states.vy[s] : 0.0;
      block.vz[i] = valid ? states.vz[s] : 0.0;
      block.wx[i] = valid ? states.wx[s] : 0.0;
      block.wy[i] = valid ? states.wy[s] : 0.0;
      block.wz[i] = valid ? states.wz[s] : 0.0;
      const bool own_k = valid && !std::isnan(states.drag_k[s]);
      block.model_drag[i] = valid && !own_k && morrison;
      block.k[i] = own_k ? states.drag_k[s] : (valid ? model_k : 0.0);
      block.bad[i] = 0.0;
      args.all_constant_k = args.all_constant_k && !block.model_drag[i];
    }
    kernel(args);
    for (int i = 0; i < lanes; ++i) {
      const Eigen::Index s = lane0 + i;
      path.final_state.px[s] = block.px[i];
      path.final_state.py[s] = block.py[i];
      path.final_state.pz[s] = block.pz[i];
      path.final_state.vx[s] = block.vx[i];
      path.final_state.vy[s] = block.vy[i];
      path.final_state.vz[s] = block.vz[i];
      PredictStatus& status = path.status[static_cast<std::size_t>(s)];
      if (status == PredictStatus::kOk && block.bad[i] != 0.0) status = PredictStatus::kDiverged;
      if (status == PredictStatus::kOk) {
        ++ok;
      } else {
        fill_nan(path.final_state, s);
        for (KinematicsBatch& snapshot : path.snapshots) fill_nan(snapshot, s);
      }
    }
  }
  return ok;
}

}  // namespace intercept::prediction
