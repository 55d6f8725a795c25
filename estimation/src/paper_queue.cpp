// paper-queue: the seed paper's Step 1, the baseline every comparison shows.
//
// A queue of the latest N detections (PaperQueueOptions::queue_size, the
// paper's N = 5). The velocity is the least-squares slope of position against
// time per axis over the queue (paper Eq. 1):
//
//   i_dot = (n sum(t i) - sum(i) sum(t)) / (n sum(t^2) - (sum t)^2),  i in {x, y, z}
//
// evaluated in the centred form sum((t - t_mean)(i - i_mean)) / sum((t - t_mean)^2),
// which is the same quantity in exact arithmetic but does not cancel
// catastrophically for absolute time stamps. The estimate's position is the
// latest raw detection (the paper predicts from it); there is no covariance
// and no drag parameter, so the predictor applies its own model's drag
// (Morrison by default: "drag as in the paper").
//
// Choice: the paper only predicts once its queue is full; we give an estimate
// as soon as the regression is defined (2 samples) and keep growing the queue
// to N. The first sample of a track is kInitializing.
//
// No outlier gate (the paper has none). Non-finite and stale measurements are
// rejected with their status, and so (kNumericalFailure, queue unchanged) is a
// finite one whose regression overflows; a gap longer than CommonOptions::gap_reset_s
// empties the queue and starts it again from the new sample (kReset).

#include <Eigen/Core>

#include <algorithm>
#include <memory>
#include <vector>

#include "estimator_factories.hpp"
#include "recursive_estimator_support.hpp"

namespace intercept::estimation {
namespace {

class PaperQueueEstimator final : public Estimator {
 public:
  explicit PaperQueueEstimator(const EstimatorConfig& config)
      : gap_reset_s_(config.common.gap_reset_s),
        capacity_(config.paper_queue.queue_size),
        times_(static_cast<std::size_t>(capacity_)),
        positions_(static_cast<std::size_t>(capacity_)) {}

  UpdateResult update(const Measurement& measurement) override {
    UpdateResult result;
    if (const auto settled = detail::settle_admission(
            clock_.admit(measurement, gap_reset_s_), measurement, [this](const Measurement& first) {
              clear_queue();
              push(first);  // one sample: no regression yet
              clock_.accept(first.t_s);
            })) {
      result.status = *settled;
      return result;
    }
    // Finite input can still overflow the regression (|p| ~ 1e306 m, or times
    // 1e-300 s apart): such an update is refused and the queue kept as it was.
    const Eigen::Vector3d velocity = least_squares_slope_with(measurement);
    if (!velocity.allFinite()) {
      result.status = UpdateStatus::kNumericalFailure;
      return result;
    }
    push(measurement);
    velocity_ = velocity;
    clock_.accept(measurement.t_s);
    result.status = UpdateStatus::kAccepted;
    return result;
  }

  std::optional<Estimate> estimate() const override {
    if (count_ < 2) return std::nullopt;
    Estimate estimate;
    estimate.t_s = times_[newest_index()];
    estimate.p_world = positions_[newest_index()];
    estimate.v_world = velocity_;
    // The oldest queued sample: slot head_ once the ring is full, else slot 0.
    estimate.track_start_s = times_[count_ == capacity_ ? static_cast<std::size_t>(head_) : 0];
    return estimate;
  }

  void reset() override {
    clock_.clear();
    clear_queue();
  }

  std::string name() const override { return "paper-queue"; }

 private:
  std::size_t newest_index() const {
    return static_cast<std::size_t>((head_ + capacity_ - 1) % capacity_);
  }

  void clear_queue() {
    head_ = 0;
    count_ = 0;
    velocity_.setZero();
  }

  // Appends to the ring (dropping the oldest when full).
  void push(const Measurement& measurement) {
    times_[static_cast<std::size_t>(head_)] = measurement.t_s;
    positions_[static_cast<std::size_t>(head_)] = measurement.p_world;
    head_ = (head_ + 1) % capacity_;
    if (count_ < capacity_) ++count_;
  }

  // Paper Eq. 1 per axis, centred, over the queue as push(next) would leave it
  // (next in slot head_, over the oldest when full; nothing is written); times
  // relative to next. Needs a held sample (count_ >= 1).
  Eigen::Vector3d least_squares_slope_with(const Measurement& next) const {
    const int count = std::min(count_ + 1, capacity_);
    const auto tau = [&](int i) {
      return i == head_ ? 0.0 : times_[static_cast<std::size_t>(i)] - next.t_s;
    };
    const auto p = [&](int i) -> const Eigen::Vector3d& {
      return i == head_ ? next.p_world : positions_[static_cast<std::size_t>(i)];
    };
    double tau_mean = 0.0;
    Eigen::Vector3d p_mean = Eigen::Vector3d::Zero();
    for (int i = 0; i < count; ++i) {
      tau_mean += tau(i);
      p_mean += p(i);
    }
    tau_mean /= count;
    p_mean /= count;
    double s_tt = 0.0;
    Eigen::Vector3d s_tp = Eigen::Vector3d::Zero();
    for (int i = 0; i < count; ++i) {
      const double dtau = tau(i) - tau_mean;
      s_tt += dtau * dtau;
      s_tp += dtau * (p(i) - p_mean);
    }
    return s_tp / s_tt;  // s_tt > 0: times are strictly increasing
  }

  double gap_reset_s_;
  int capacity_;
  // Ring buffer of the latest `capacity_` samples; the order inside does not
  // matter to the regression. Sized once at construction.
  std::vector<double> times_;
  std::vector<Eigen::Vector3d> positions_;
  int head_ = 0;   // next slot to write
  int count_ = 0;  // samples held (<= capacity_)
  Eigen::Vector3d velocity_ = Eigen::Vector3d::Zero();
  detail::MeasurementClock clock_;
};

}  // namespace

namespace detail {
std::unique_ptr<Estimator> make_paper_queue(const EstimatorConfig& config) {
  return std::make_unique<PaperQueueEstimator>(config);
}
}  // namespace detail

}  // namespace intercept::estimation
