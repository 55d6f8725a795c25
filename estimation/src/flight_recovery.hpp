#pragma once
// Private: the recovery mechanism every estimator shares (the registry wraps
// each one in a RecoveringEstimator). Real camera streams hold more than one
// free flight: the thrower's hand before the release, bounces, hits. A run of
// samples an estimator rejects, or cannot explain, that agree with each other
// is a new flight, not noise; the wrapper restarts the estimator from them.
//
// The test both rules use ("arc test"): n samples (t_i, z_i, R_i) are one free
// flight when the whitened linear least-squares fit
//   z_i = p0 + v0 tau_i + (a_m + b) tau_i^2 / 2 + e_i,   tau_i = t_i - t_n,
//   e_i ~ N(0, R_i + s_m^2 I),   b ~ N(0, sigma_b^2 I)
// leaves a chi-square below its 99.9% quantile with 3n - 6 degrees of freedom
// (9 unknowns, 3 prior rows; Wilson-Hilferty). a_m is the estimator's flight
// model (gravity and drag, no spin) at the samples' mean velocity; b absorbs
// the Magnus force and drag error over the short span (RecoveryOptions:
// accel_bias_sigma, model_sigma_m), as the offline segmentation's test does
// (segmentation.hpp).
//
// Rules, per update (after the wrapped estimator's own update):
//   1. rejected run: kOutlier samples since the last accepted one are kept
//      (kNumericalFailure neither extends nor ends the run: a sample the
//      estimator could not process says nothing of the flight; nor does one
//      not after the run's newest, so the run is in time order); once the
//      newest confirm_samples of them pass the
//      arc test, the estimator is reset and fed those samples (a bounce, a hit,
//      a release the gate refused). When the run and the flight's accepted
//      samples of the last young_span_s are one arc together, the estimator
//      was overconfident rather than facing a new flight: the run is let
//      through its gate (Estimator::update_without_gate; the same flight
//      continues); if the estimator cannot absorb it (kNumericalFailure, its
//      state kept), the flight restarts from the run after all. Estimators without a gate
//      (paper-queue, which leaves UpdateResult::gate NaN) have their accepted samples tested
//      instead: a sample that fails the arc test with the flight's last
//      monitor_samples samples counts as rejected for this rule.
//   2. young flight: while the current flight holds at most young_samples
//      samples within young_span_s of its first, every accepted sample (from
//      the 4th) re-tests all of them (the change-point test below on the
//      schedule of kChangePointEverySampleUpTo). If they fail the arc test as a whole, the
//      estimator restarts from the longest passing suffix (at least 3 samples,
//      else the newest 2). If they pass, a change-point test asks whether the
//      oldest m <= max_shed_samples belong to the flight: the arc fit is
//      repeated with a step in acceleration (the release: c (tau - tau_c)^2 / 2)
//      or in velocity (an impact: d (tau - tau_c)) acting on the samples before
//      sample m only, and the likelihood ratio
//        chi2(arc) - chi2(arc + step at m) > 21.11 (chi-square, 3 dof, 99.99%)
//      sheds the m (and step) with the largest ratio. This is far more
//      sensitive to a change at the start than the joint test, whose 3n - 6
//      degrees of freedom dilute it. A flight started across an impact, or on
//      the hand's samples before the release, sheds those that stand out of
//      the noise (rule 3 takes the hand's last ones). Last, the
//      flight's first start_window samples must pass the arc test by
//      themselves (the offline segmentation's start rule, segmentation.hpp
//      step 1); the oldest are shed until they do.
//   3. start guard: a flight the recovery started (by rule 1, or by a rule 2
//      shed, of the first flight too; not a start or gap reset of the
//      estimator's own), once it holds guard_after_samples
//      samples and is still young, drops its samples within
//        tau = sqrt(4 sigma / guard_accel)
//      of its first (at least its first, keeping at least 3), once. A release is
//      a step in acceleration: the samples within tau before it lie within
//      2 sigma of the flight, so rule 2 cannot shed them, and the change may
//      lie up to tau after the flight's first sample. Waiting for
//      guard_after_samples lets rule 2 first shed what it can see. A restart
//      by rule 2 arms the guard again; the guard's own restart does not. With
//      12 samples and young_span_s 0.15 s (11 frames) it acts at frame rates
//      above 73 Hz only: the 30 Hz sim never sees it.
// Each sample is whitened once as it joins the flight, and prefix sums of the
// fit's moments (ArcMoments) make the test of any run of a young flight O(1);
// a change-point candidate costs a Schur complement of the arc's factorised
// normal equations, not a fit of its own.
// A restart returns kReset; Estimate::track_start_s is then the first sample
// of the run. Steady state (an old flight, accepted samples) costs a copy of
// the sample into a ring; nothing allocates after construction.

#include <array>
#include <cstddef>
#include <memory>
#include <span>
#include <string>

#include <Eigen/Core>

#include "intercept/estimation/estimator.hpp"
#include "intercept/estimation/estimator_config.hpp"
#include "intercept/prediction/flight_model.hpp"

namespace intercept::estimation::detail {

/// The most samples the recovery keeps of a flight (its ring, its young
/// flight, its replays): RecoveryOptions::young_samples' upper bound.
inline constexpr std::size_t kRecoveryCapacity = 32;

/// The arc test's whitening of a sample: omega = (sym(R) + model_sigma_m^2 I)^-1.
bool whiten(const Measurement& m, double model_variance, Eigen::Matrix3d& omega);

/// Where the arc test's sums are taken: u = (t - t0_s) / unit_s, z = p - p0_world.
struct ArcFrame {
  double t0_s = 0.0;
  Eigen::Vector3d p0_world = Eigen::Vector3d::Zero();
  double unit_s = 1.0;
};

/// Sums of whitened samples, all the arc fit needs of them:
///   M_k = sum u^k omega (k = 0..4),  N_k = sum u^k omega z (k = 0..2),  Q = sum z' omega z.
/// The sums of a run of samples are differences of prefix sums (minus).
struct ArcMoments {
  ArcMoments();
  void add(const Measurement& m, const Eigen::Matrix3d& omega, const ArcFrame& frame);
  ArcMoments minus(const ArcMoments& earlier) const;
  std::array<Eigen::Matrix3d, 5> M;
  std::array<Eigen::Vector3d, 3> N;
  double Q = 0.0;
  int count = 0;
};

/// The arc test above on samples given by their moments; a_model is the flight
/// model's acceleration at their mean velocity [m/s^2].
bool passes_arc_test(const ArcMoments& moments, const ArcFrame& frame,
                     const Eigen::Vector3d& a_model, const RecoveryOptions& options);

/// The arc test above. `samples` in time order.
bool is_one_free_flight(std::span<const Measurement> samples, const prediction::FlightModel& model,
                        const RecoveryOptions& options);

/// The current flight's first kCapacity samples, whitened once as they come,
/// with prefix sums of their moments: rule 2 tests any run of them in O(1).
class YoungFlight {
 public:
  static constexpr std::size_t kCapacity = kRecoveryCapacity;
  /// unit_s: the frame's time unit (young_span_s), for conditioning.
  void clear(double unit_s);
  /// Appends a sample; past kCapacity samples the flight is not young and the
  /// sample is not kept.
  void push(const Measurement& m, double model_variance);
  std::size_t size() const { return size_; }
  /// False once a sample could not be whitened.
  bool valid() const { return valid_; }
  const ArcFrame& frame() const { return frame_; }
  double t_s(std::size_t i) const { return t_s_[i]; }
  const Eigen::Vector3d& p_world(std::size_t i) const { return p_world_[i]; }
  /// Moments of samples [first, end).
  ArcMoments moments(std::size_t first, std::size_t end) const {
    return prefix_[end].minus(prefix_[first]);
  }
  /// The arc test on samples [first, end), the model at their mean velocity.
  bool passes(std::size_t first, std::size_t end, const prediction::FlightModel& model,
              const RecoveryOptions& options) const;
  /// passes(0, window), remembered once true: the first `window` samples do not
  /// change until clear() (`window` must be the same on every call).
  bool passes_start(std::size_t window, const prediction::FlightModel& model,
                    const RecoveryOptions& options);

 private:
  ArcFrame frame_;
  std::array<ArcMoments, kCapacity + 1> prefix_;
  std::array<double, kCapacity> t_s_{};
  std::array<Eigen::Vector3d, kCapacity> p_world_;
  std::size_t size_ = 0;
  bool valid_ = true;
  bool start_passed_ = false;
};

/// Rule 2's change-point test runs at every sample of a flight's first
/// kChangePointEverySampleUpTo, then at every kChangePointPeriodAfter-th: its
/// power to see a change among the oldest samples comes from the samples after
/// the change, so a strong change (a release, an impact) is seen early and a
/// later test can only find a weaker one, for which a few frames more matter
/// little. This bounds what the rule costs a young flight (BM_Update against
/// BM_UpdateWithoutRecovery in intercept_bench); the flight-recovery tests and
/// the online table in README are measured with it.
inline constexpr std::size_t kChangePointEverySampleUpTo = 12;
inline constexpr std::size_t kChangePointPeriodAfter = 4;

/// Rule 2: how many of the oldest samples of a young flight to shed (0: none);
/// the change-point test only when test_change_points.
std::size_t samples_to_shed(const YoungFlight& flight, const prediction::FlightModel& model,
                            const RecoveryOptions& options, bool test_change_points);

/// Rule 3: how many of a young flight's oldest samples the start guard drops,
/// those within tau = sqrt(4 sigma / guard_accel) of its first (at least 1,
/// leaving at least 3; 0 for fewer than 4 samples or guard_accel 0).
std::size_t samples_within_guard(const YoungFlight& flight, double guard_accel);

class RecoveringEstimator final : public Estimator {
 public:
  static constexpr std::size_t kCapacity = kRecoveryCapacity;

  RecoveringEstimator(std::unique_ptr<Estimator> inner, const EstimatorConfig& config);

  UpdateResult update(const Measurement& measurement) override;
  std::optional<Estimate> estimate() const override { return inner_->estimate(); }
  void reset() override;
  UpdateResult update_without_gate(const Measurement& measurement) override {
    return inner_->update_without_gate(measurement);
  }
  std::string name() const override { return inner_->name(); }
  bool is_filter() const override { return inner_->is_filter(); }
  bool uses_flight_prior() const override { return inner_->uses_flight_prior(); }

 private:
  // Fixed-capacity ring, oldest first; push over a full ring drops the oldest.
  class Ring {
   public:
    void push(const Measurement& m);
    void clear() { size_ = 0; }
    std::size_t size() const { return size_; }
    // The newest sample; size() > 0.
    const Measurement& newest() const { return slots_[(head_ + kCapacity - 1) % kCapacity]; }
    // Copies the newest `count` samples, oldest first, into out (contiguous).
    std::span<const Measurement> newest(std::size_t count,
                                        std::array<Measurement, kCapacity>& out) const;

   private:
    std::array<Measurement, kCapacity> slots_;
    std::size_t head_ = 0;  // next slot to write
    std::size_t size_ = 0;
  };

  // arm_guard: rule 3 is to apply to the new flight (false for rule 3's own restart).
  UpdateResult restart_from(std::span<const Measurement> run, bool arm_guard);
  void push_flight(const Measurement& m);
  void clear_flight();
  UpdateResult restart_on_run(std::span<const Measurement> run);
  void start_flight(const Measurement& m);

  std::unique_ptr<Estimator> inner_;
  RecoveryOptions options_;
  prediction::FlightModel model_;
  Ring flight_;                   // the current flight's samples (the newest kCapacity)
  YoungFlight young_;             // and its first kCapacity, for rule 2
  Ring rejected_;                 // the current run of rejected samples
  std::size_t flight_count_ = 0;  // samples in the current flight (not capped)
  double flight_start_s_ = 0.0;
  bool guard_armed_ = false;  // rule 3 still to apply to the current flight
  std::array<Measurement, kCapacity> scratch_;
  std::array<Measurement, kCapacity> replay_;
  std::array<Measurement, kCapacity> combined_;
};

}  // namespace intercept::estimation::detail
