#pragma once
// The UAV's odometry (nav_msgs/Odometry or geometry_msgs/PoseStamped, T_world_body: world ENU,
// body FLU) kept by stamp, and the pose at a camera frame's stamp.
//
// at(t): the sample with that stamp; else, between the two samples around t, position linear
// and orientation slerp (Eigen's), s = (t - t_a) / (t_b - t_a), as the sim's agent does; past
// the newest sample, its position moved on at its velocity when it has one (orientation held);
// before the oldest, the oldest. Every case only when a sample lies within max_gap_s of t
// (else empty: "no odometry within 50 ms of a cloud"). The uncertainty is the earlier sample's.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstddef>
#include <optional>
#include <vector>

namespace intercept::ros {

struct OdometrySample {
  double t_s = 0.0;  ///< header.stamp [s]
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_world_body = Eigen::Quaterniond::Identity();
  /// The body's velocity in the world frame [m/s], when the message has one (Odometry).
  std::optional<Eigen::Vector3d> v_world;
  /// The message's own reported uncertainty, isotropic 1 sigma: position [m], attitude [rad]
  /// (from the pose covariance's diagonal; 0 when it reports none).
  double position_sigma_m = 0.0;
  double attitude_sigma_rad = 0.0;
};

class PoseHistory {
 public:
  /// `capacity` samples at most (the oldest dropped first; 0: unbounded). A bounded history
  /// reserves its memory once: add() does not allocate.
  explicit PoseHistory(std::size_t capacity = 0);

  /// Inserts by stamp (a sample with an existing stamp replaces it).
  void add(const OdometrySample& sample);
  void clear() { samples_.clear(); }
  std::size_t size() const { return samples_.size(); }
  bool empty() const { return samples_.empty(); }

  /// The pose at t (see the header); empty when no sample lies within max_gap_s.
  std::optional<OdometrySample> at(double t_s, double max_gap_s) const;
  /// |t - the nearest sample's stamp| [s]; infinity when empty.
  double nearest_gap_s(double t_s) const;

 private:
  std::size_t capacity_ = 0;
  std::vector<OdometrySample> samples_;  // sorted by t_s
};

}  // namespace intercept::ros
