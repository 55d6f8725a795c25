#pragma once
// The pluggable estimator interface. Build one by name with make_estimator()
// (estimator_registry.hpp); every estimator gets the same measurements and
// returns the same Estimate, so they can be compared and swapped freely.
//
// Contract of update() (the per-frame path): never throws; rejects a
// non-finite measurement (kNotFinite), a time not after the last accepted one
// (kStale) and, for the filters and the smoother, an innovation outside the
// chi-square gate (kOutlier), leaving the state exactly as it was; a gap
// longer than the configured limit restarts the track (kReset).

#include <optional>
#include <string>

#include "intercept/estimation/measurement.hpp"

namespace intercept::estimation {

class Estimator {
 public:
  virtual ~Estimator() = default;
  virtual UpdateResult update(const Measurement& measurement) = 0;
  /// update() with the outlier gate skipped: the let-through the shared
  /// recovery uses for a run of rejected samples that agree with the flight
  /// (the estimator was overconfident). Every other check stays. Estimators
  /// without a gate: update().
  virtual UpdateResult update_without_gate(const Measurement& measurement) {
    return update(measurement);
  }
  /// The current estimate at the time of the last accepted measurement, or
  /// nullopt while initialising.
  virtual std::optional<Estimate> estimate() const = 0;
  /// Forget everything (a new throw).
  virtual void reset() = 0;
  /// The registry name, e.g. "ekf-drag".
  virtual std::string name() const = 0;
  /// True for the recursive Kalman-type filters (ekf-*, ukf-*): O(1) work per
  /// update, a state and covariance predicted and corrected every frame. Tests
  /// select by it (the filters' long-run covariance checks).
  virtual bool is_filter() const { return false; }
  /// True when the estimator reads EstimatorConfig::prior (it estimates k, and
  /// spin where its model has it); estimators without such parameters ignore it.
  virtual bool uses_flight_prior() const { return false; }
};

}  // namespace intercept::estimation
