#include "intercept/ros/pose_history.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace intercept::ros {

PoseHistory::PoseHistory(std::size_t capacity) : capacity_(capacity) {
  if (capacity_ > 0) samples_.reserve(capacity_);
}

void PoseHistory::add(const OdometrySample& sample) {
  auto it = std::lower_bound(samples_.begin(), samples_.end(), sample.t_s,
                             [](const OdometrySample& s, double t) { return s.t_s < t; });
  if (it != samples_.end() && it->t_s == sample.t_s) {
    *it = sample;
    return;
  }
  if (capacity_ > 0 && samples_.size() == capacity_) {
    if (it == samples_.begin()) return;  // older than everything kept in a full history
    const auto index = it - samples_.begin();
    samples_.erase(samples_.begin());
    it = samples_.begin() + (index - 1);
  }
  samples_.insert(it, sample);
}

double PoseHistory::nearest_gap_s(double t_s) const {
  double gap = std::numeric_limits<double>::infinity();
  auto it = std::lower_bound(samples_.begin(), samples_.end(), t_s,
                             [](const OdometrySample& s, double t) { return s.t_s < t; });
  if (it != samples_.end()) gap = std::min(gap, std::abs(it->t_s - t_s));
  if (it != samples_.begin()) gap = std::min(gap, std::abs(std::prev(it)->t_s - t_s));
  return gap;
}

std::optional<OdometrySample> PoseHistory::at(double t_s, double max_gap_s) const {
  if (!(nearest_gap_s(t_s) <= max_gap_s)) return std::nullopt;
  auto it = std::lower_bound(samples_.begin(), samples_.end(), t_s,
                             [](const OdometrySample& s, double t) { return s.t_s < t; });
  if (it != samples_.end() && it->t_s == t_s) return *it;
  if (it == samples_.begin()) return samples_.front();  // older than every sample
  const OdometrySample& before = *std::prev(it);
  if (it == samples_.end()) {  // newer than every sample: at its velocity
    OdometrySample out = before;
    out.t_s = t_s;
    if (before.v_world) out.p_world = before.p_world + (t_s - before.t_s) * *before.v_world;
    return out;
  }
  const OdometrySample& after = *it;
  const double s = (t_s - before.t_s) / (after.t_s - before.t_s);
  OdometrySample out = before;
  out.t_s = t_s;
  out.p_world = before.p_world + s * (after.p_world - before.p_world);
  out.q_world_body = before.q_world_body.slerp(s, after.q_world_body);
  if (before.v_world && after.v_world) {
    out.v_world = *before.v_world + s * (*after.v_world - *before.v_world);
  }
  return out;
}

}  // namespace intercept::ros
