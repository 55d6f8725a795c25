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
// Conditional part (optional; "drag-magnus" priors from `fit --prior-out`): the
// shot kinds of the recorded play differ (a launch, a bounce off the table, a
// hit) and so do their k and spin, which one Gaussian blurs into one wide
// cloud. The conditional part keeps the well-determined segments as
// components i with features x_i = [|v_h|, v_up] of their start velocity
// (horizontal speed and vertical velocity [m/s]: invariant under rotations
// about z) and parameters y_i. A flight whose velocity is v (features x) gets
// the Gaussian of the kernel mixture (Nadaraya-Watson with a background):
//   w_i = exp(-1/2 sum_j ((x_j - x_ij) / h_j)^2),   w_0 = background_weight,
//   p(y | x) = (w_0 N(m_0, S_0) + sum_i w_i delta(y - y_i)) / (w_0 + sum_i w_i),
// moment-matched to one Gaussian (the mean and covariance of that mixture, its
// diagonal then floored at fit_flight_prior's floors), with N(m_0, S_0) the
// estimator's own prior without a learned one (its k and spin settings) and
// w_0 > 0. Far from every component (sum_i w_i << w_0) an estimator behaves as
// without a prior; among many it follows them. The velocity is the flight's
// first: the filters' and smoothers' two-point velocity, the window fits'
// solution propagated back to their first sample, `fit`'s at its t_ref.
// Components: converged ballistic segments whose fitted spin_side and spin_up
// standard deviations are <= PriorOptions::component_max_spin_sigma.
//
// PRIOR.json (schema, all keys written; readers need the first five):
//   {"model": "drag" | "drag-magnus",           the fit model it came from
//    "frame": "velocity",
//    "parameters": ["k", "spin_v", "spin_side", "spin_up"],
//    "mean": [4 numbers], "covariance": [[4 numbers] x 4],
//    "segments": N, "files": N,                 what it was pooled from
//    "sources": ["path", ...],                  the files (optional)
//    "conditional": {                           optional (see above)
//      "features": ["speed_horizontal", "velocity_up"],
//      "bandwidth": [h_1, h_2],                 [m/s], > 0
//      "background_weight": w_0,                > 0
//      "components": [[x_1, x_2, k, spin_v, spin_side, spin_up], ...]}}
// A "drag" prior carries spin mean 0 and the covariance its writer chose for
// spin (the drag model fits none); estimators with spin then use only k. It
// has no conditional part.

#include <Eigen/Core>

#include <cstddef>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace intercept::estimation {

/// One component of the conditional part: features [|v_h|, v_up] [m/s] and
/// parameters [k, spin_v, spin_side, spin_up] (velocity frame).
struct PriorComponent {
  Eigen::Vector2d features = Eigen::Vector2d::Zero();
  Eigen::Vector4d parameters = Eigen::Vector4d::Zero();
};

/// The conditional part of a prior (header): the kernel mixture's settings and components.
struct ConditionalPrior {
  /// h [m/s] and w_0: PriorOptions' defaults (chosen there).
  Eigen::Vector2d bandwidth = Eigen::Vector2d::Constant(0.5);
  double background_weight = 0.1;
  std::vector<PriorComponent> components;
};

struct FlightPrior {
  std::string model = "drag-magnus";
  Eigen::Vector4d mean = Eigen::Vector4d::Zero();            ///< [k, spin_v, spin_side, spin_up]
  Eigen::Matrix4d covariance = Eigen::Matrix4d::Identity();  ///< of mean's layout
  std::size_t segments = 0;
  std::size_t files = 0;
  std::vector<std::string> sources;
  /// The conditional part (header); absent: the one Gaussian above for every flight.
  std::optional<ConditionalPrior> conditional;

  /// True when the prior carries spin (model "drag-magnus").
  bool has_spin() const { return model == "drag-magnus"; }
  double k_mean() const { return mean[0]; }
  double k_sigma() const;
  /// Throws intercept::Error naming the field: model not drag / drag-magnus, a
  /// non-finite mean, k mean < 0, a covariance not symmetric positive definite;
  /// a conditional part on a "drag" prior, with no components, a bandwidth not
  /// finite and > 0, a background weight not finite and >= 0, or a component
  /// not finite or with k < 0.
  void validate() const;
};

/// Features [|v_h|, v_up] [m/s] of a velocity (world frame, z up).
Eigen::Vector2d prior_features(const Eigen::Vector3d& v_world);

/// The Gaussian prior for a flight whose velocity is v_world: `prior`'s own
/// Gaussian when it has no conditional part (or v_world is not finite, or the
/// mixture's moments are not finite and positive definite), else the moment-matched
/// kernel mixture of the header with the background N(background_mean,
/// background_covariance) (velocity-frame layout [k, spin_v, spin_side, spin_up]:
/// the estimator's own prior). The result carries model, mean, covariance,
/// segments and files (no sources, no conditional part) and passes validate().
/// Precondition: prior validated, background covariance SPD.
FlightPrior condition_on_velocity(const FlightPrior& prior, const Eigen::Vector3d& v_world,
                                  const Eigen::Vector4d& background_mean,
                                  const Eigen::Matrix4d& background_covariance);
/// The same with the background N([k_mean, 0, 0, 0], diag(k_sigma^2, spin_sigma^2 I3)).
FlightPrior condition_on_velocity(const FlightPrior& prior, const Eigen::Vector3d& v_world,
                                  double k_mean, double k_sigma, double spin_sigma);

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
  /// Standard deviations of the fitted spin_side and spin_up [rad/s] (the fit's
  /// covariance in the velocity frame); infinite when unknown (no covariance).
  double spin_side_sigma = std::numeric_limits<double>::infinity();
  double spin_up_sigma = std::numeric_limits<double>::infinity();
};

struct PriorOptions {
  /// A "drag" model's spin (zero in its fits) gets mean 0 and this sigma [rad/s].
  double spin_sigma_drag = 300.0;
  /// "drag-magnus": write the conditional part (header).
  bool conditional = true;
  /// Components are the samples with spin_side_sigma and spin_up_sigma <= this
  /// [rad/s]. Settings chosen by 2-fold cross-validation over the pam-o80
  /// tracks (odd / even files, ekf-drag-magnus conditioned at its two-point
  /// velocity, observe 0.1 s, horizon 0.15 s; mean of the two folds' median
  /// errors, 11.7 mm without a prior): 20 / 30 / 60 rad/s gave 7.7 / 7.5 / 7.5 mm.
  double component_max_spin_sigma = 30.0;
  /// h [m/s]: 0.25 / 0.5 / 1.0 gave 7.7 / 7.5 / 8.4 mm (at background weight 1).
  Eigen::Vector2d bandwidth = ConditionalPrior{}.bandwidth;
  /// w_0 (> 0), in units of one component's weight at zero distance: 0 / 0.1 /
  /// 0.3 / 1 gave 7.4 / 7.4 / 7.3 / 7.5 mm for ekf-drag-magnus (0 by editing a
  /// PRIOR.json before it was refused). Not 0: a flight far from every recorded
  /// one (further than about 2 bandwidths from the nearest component at 0.1)
  /// falls back to the estimator's own prior instead of taking its nearest
  /// components' spin, and the mixture's covariance stays positive definite.
  double background_weight = ConditionalPrior{}.background_weight;
  /// Throws intercept::Error naming the first invalid field.
  void validate() const;
};

/// The Gaussian of the samples (sample mean and unbiased covariance of y),
/// with the covariance's diagonal floored at (1e-3 1/m)^2 for k and (1 rad/s)^2
/// for spin so a prior from few or identical segments stays positive definite,
/// and ("drag-magnus", options.conditional, at least one sample qualifying) the
/// conditional part of the header. Throws intercept::Error for fewer than 2
/// samples, a bad model or invalid options.
FlightPrior fit_flight_prior(std::span<const PriorSample> samples, const std::string& model,
                             const PriorOptions& options = {});

/// JSON text of the schema above (one object, pretty-printed).
std::string to_json(const FlightPrior& prior);
/// Parses and validates; `source` names the input in errors (e.g. the path).
FlightPrior flight_prior_from_json(const std::string& text, const std::string& source);
/// Reads and validates PRIOR.json; throws intercept::Error naming the path.
FlightPrior read_flight_prior(const std::string& path);
/// Writes to_json(prior) to path; throws intercept::Error when it cannot.
void write_flight_prior(const std::string& path, const FlightPrior& prior);

}  // namespace intercept::estimation
