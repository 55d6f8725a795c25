#pragma once
// A prior over a ball's drag parameter and spin, learned from recorded tracks
// (`intercept fit TRACKS... --prior-out PRIOR.json`) and fed to the
// estimators that estimate k and spin (`--prior PRIOR.json`).
//
// Parameters y = [k, spin_v, spin_side, spin_up]: k [1/m] (a = g - k |v| v + ...)
// and the spin [rad/s] in the velocity frame of the flight, whose columns are
//   e_v    = v / |v|                       (along the velocity)
//   e_side = (z x v) / |z x v|             (horizontal, to the left of v)
//   e_up   = e_v x e_side                  (perpendicular to v, upward)
// so spin_world = V(v) [spin_v, spin_side, spin_up]^T with V = [e_v e_side e_up]
// (a rotation). The frame turns with the velocity about the vertical, so the
// prior is invariant under the rotations about z that replays apply. A vertical
// v (|z x v| < 1e-9 |v|) takes e_side = the world y axis.
//
// The prior is Gaussian, y ~ N(mean, covariance), pooled over the ballistic
// segments of the files it was fitted on. Estimators convert it into the
// world frame at their first velocity estimate: spin_world ~ N(V m_s, V S_ss V^T),
// cov(k, spin_world) = S_ks V^T.
//
// PRIOR.json (schema, all keys written; readers need the first six):
//   {"model": "drag" | "drag-magnus",           the fit model it came from
//    "frame": "velocity",
//    "parameters": ["k", "spin_v", "spin_side", "spin_up"],
//    "mean": [4 numbers], "covariance": [[4 numbers] x 4],
//    "segments": N, "files": N,                 what it was pooled from
//    "sources": ["path", ...]}                  the files (optional)
// A "drag" prior carries spin mean 0 and the covariance its writer chose for
// spin (the drag model fits none); estimators with spin then use only k.

#include <Eigen/Core>

#include <cstddef>
#include <span>
#include <string>
#include <vector>

namespace intercept::estimation {

struct FlightPrior {
  std::string model = "drag-magnus";
  Eigen::Vector4d mean = Eigen::Vector4d::Zero();            ///< [k, spin_v, spin_side, spin_up]
  Eigen::Matrix4d covariance = Eigen::Matrix4d::Identity();  ///< of mean's layout
  std::size_t segments = 0;
  std::size_t files = 0;
  std::vector<std::string> sources;

  /// True when the prior carries spin (model "drag-magnus").
  bool has_spin() const { return model == "drag-magnus"; }
  double k_mean() const { return mean[0]; }
  double k_sigma() const;
  /// Throws intercept::Error naming the field: model not drag / drag-magnus, a
  /// non-finite mean, k mean < 0, a covariance not symmetric positive definite.
  void validate() const;
};

/// The velocity frame V(v) = [e_v e_side e_up] of the header (a rotation).
/// Precondition: v finite and non-zero (a zero v gives the world axes).
Eigen::Matrix3d velocity_frame(const Eigen::Vector3d& v_world);

/// The prior's spin mean and covariance, and the k-spin cross-covariance, in
/// the world frame for a flight with velocity v_world.
struct WorldSpinPrior {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();
  Eigen::RowVector3d k_cross = Eigen::RowVector3d::Zero();  ///< cov(k, spin_world)
};
WorldSpinPrior spin_prior_in_world(const FlightPrior& prior, const Eigen::Vector3d& v_world);

/// One fitted segment's contribution: its k, its spin in the world frame and
/// the velocity that fixes its frame (the fit's v at its start).
struct PriorSample {
  double k = 0.0;
  Eigen::Vector3d spin_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_world = Eigen::Vector3d::Zero();
};

/// The Gaussian of the samples (sample mean and unbiased covariance of y),
/// with the covariance's diagonal floored at (1e-3 1/m)^2 for k and (1 rad/s)^2
/// for spin so a prior from few or identical segments stays positive definite.
/// A "drag" model's spin (zero in its fits) gets mean 0 and spin_sigma_drag^2 on
/// the diagonal. Throws intercept::Error for fewer than 2 samples or a bad model.
FlightPrior fit_flight_prior(std::span<const PriorSample> samples, const std::string& model,
                             double spin_sigma_drag = 300.0);

/// JSON text of the schema above (one object, pretty-printed).
std::string to_json(const FlightPrior& prior);
/// Parses and validates; `source` names the input in errors (e.g. the path).
FlightPrior flight_prior_from_json(const std::string& text, const std::string& source);
/// Reads and validates PRIOR.json; throws intercept::Error naming the path.
FlightPrior read_flight_prior(const std::string& path);
/// Writes to_json(prior) to path; throws intercept::Error when it cannot.
void write_flight_prior(const std::string& path, const FlightPrior& prior);

}  // namespace intercept::estimation
