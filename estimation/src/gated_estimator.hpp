#pragma once
// Private: the let-through of Estimator::update_without_gate, shared by the
// estimators with an outlier gate (ekf-*, ukf-drag, the window fits and the
// smoothers). While update_without_gate() runs, gate_open() is true and the
// estimator's update() must not reject the sample by its gate; every other
// check stays (estimator.hpp).

#include "intercept/estimation/estimator.hpp"

namespace intercept::estimation::detail {

class GatedEstimator : public Estimator {
 public:
  UpdateResult update_without_gate(const Measurement& measurement) final {
    gate_open_ = true;
    const UpdateResult result = update(measurement);
    gate_open_ = false;
    return result;
  }

 protected:
  bool gate_open() const { return gate_open_; }

 private:
  bool gate_open_ = false;
};

}  // namespace intercept::estimation::detail
