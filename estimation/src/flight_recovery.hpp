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
//      estimator could not process says nothing of the flight); once the
//      newest confirm_samples of them pass the
//      arc test, the estimator is reset and fed those samples (a bounce, a hit,
//      a release the gate refused). When the run and the flight's accepted
//      samples of the last young_span_s are one arc together, the estimator
//      was overconfident rather than facing a new flight: the run is let
//      through its gate (Estimator::update_without_gate; the same flight
//      continues); if the estimator cannot absorb it (kNumericalFailure, its
//      state kept), the flight restarts from the run after all. Estimators without a gate (paper-queue,
//      which leaves UpdateResult::gate NaN) have their accepted samples tested
//      instead: a sample that fails the arc test with the flight's last
//      monitor_samples samples counts as rejected for this rule.
//   2. young flight: while the current flight holds at most young_samples
//      samples within young_span_s of its first, every accepted sample (from
//      the 4th) re-tests all of them. If they fail the arc test as a whole, the
//      estimator restarts from the longest passing suffix (at least 3 samples,
//      else the newest 2). If they pass, a change-point test asks whether the
//      oldest m <= max_shed_samples belong to the flight: the arc fit is
//      repeated with a step in acceleration (the release: c (tau - tau_c)^2 / 2)
//      or in velocity (an impact: d (tau - tau_c)) acting on the samples before
//      sample m only, and the likelihood ratio
//        chi2(arc) - chi2(arc + step at m) > 21.11 (chi-square, 3 dof, 99.99%)
//      sheds the m (and step) with the largest ratio. This is far more
//      sensitive to a change at the start than the joint test, whose 3n - 6
//      degrees of freedom dilute it. A flight started on the hand's last
//      samples before the release, or across an impact, sheds them. Last, the
//      flight's first start_window samples must pass the arc test by
//      themselves (the offline segmentation's start rule, segmentation.hpp
//      step 1); the oldest are shed until they do.
// A restart returns kReset; Estimate::track_start_s is then the first sample
// of the run. Steady state (an old flight, accepted samples) costs a copy of
// the sample into a ring; nothing allocates after construction.

#include <array>
#include <cstddef>
#include <memory>
#include <span>
#include <string>

#include "intercept/estimation/estimator.hpp"
#include "intercept/estimation/estimator_config.hpp"
#include "intercept/prediction/flight_model.hpp"

namespace intercept::estimation::detail {

class RecoveringEstimator;

/// The arc test above. `samples` in time order, at most kCapacity (32).
bool is_one_free_flight(std::span<const Measurement> samples, const prediction::FlightModel& model,
                        const RecoveryOptions& options);
/// Rule 2: how many of the oldest samples of a young flight to shed (0: none).
std::size_t samples_to_shed(std::span<const Measurement> samples,
                            const prediction::FlightModel& model, const RecoveryOptions& options);

class RecoveringEstimator final : public Estimator {
 public:
  static constexpr std::size_t kCapacity = 32;

  RecoveringEstimator(std::unique_ptr<Estimator> inner, const EstimatorConfig& config);

  UpdateResult update(const Measurement& measurement) override;
  std::optional<Estimate> estimate() const override { return inner_->estimate(); }
  void reset() override;
  UpdateResult update_without_gate(const Measurement& measurement) override {
    return inner_->update_without_gate(measurement);
  }
  std::string name() const override { return inner_->name(); }
  bool is_filter() const override { return inner_->is_filter(); }

 private:
  // Fixed-capacity ring, oldest first; push over a full ring drops the oldest.
  class Ring {
   public:
    void push(const Measurement& m);
    void clear() { size_ = 0; }
    std::size_t size() const { return size_; }
    // Copies the newest `count` samples, oldest first, into out (contiguous).
    std::span<const Measurement> newest(std::size_t count,
                                        std::array<Measurement, kCapacity>& out) const;

   private:
    std::array<Measurement, kCapacity> slots_;
    std::size_t head_ = 0;  // next slot to write
    std::size_t size_ = 0;
  };

  UpdateResult restart_from(std::span<const Measurement> run);
  UpdateResult restart_on_run(std::span<const Measurement> run);
  void start_flight(const Measurement& m);

  std::unique_ptr<Estimator> inner_;
  RecoveryOptions options_;
  prediction::FlightModel model_;
  Ring flight_;                   // the current flight's samples (the newest kCapacity)
  Ring rejected_;                 // the current run of rejected samples
  std::size_t flight_count_ = 0;  // samples in the current flight (not capped)
  double flight_start_s_ = 0.0;
  std::array<Measurement, kCapacity> scratch_;
  std::array<Measurement, kCapacity> replay_;
  std::array<Measurement, kCapacity> combined_;
};

}  // namespace intercept::estimation::detail
