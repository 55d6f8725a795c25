#include "intercept/planning/catch_probability_planner.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "feedforward.hpp"

namespace intercept::planning {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr int kSlackBisections = 8;
// A near-best candidate this close to the current target keeps it [m].
constexpr double kKeepTargetM = 0.3;
// Below this the best candidate is as good as unreachable: the last target is kept.
constexpr double kNegligibleProbability = 0.05;
constexpr int kCrossingBisections = 30;
// A sample this close to the plane constraint counts as on it [m].
constexpr double kOnPlaneM = 1e-6;
constexpr int kDiscAngles = 16;
// A position variance below this per axis [m^2] counts as it (an oracle's exact path).
constexpr double kVarianceFloor = 1e-8;
// Detections older than this do not enter the flight test's speed [s].
constexpr double kSpeedWindowS = 0.1;
// The flight test's speed needs at least this many detections in its window: a stereo camera's
// depth noise at 6 m (centimetres per frame) makes a two-point difference over one frame read
// metres per second, and sent the UAV towards the thrower while the ball was still in the hand.
constexpr int kSpeedMinDetections = 3;

/// Position covariance at time t, linear in time between the path's points.
Eigen::Matrix3d position_covariance_at(const prediction::PredictedPath& path, double t) {
  if (path.covariance.size() != path.points.size() || path.points.empty()) {
    return Eigen::Matrix3d::Zero();
  }
  const auto& points = path.points;
  if (!(t > points.front().t_s)) return path.covariance.front().topLeftCorner<3, 3>();
  if (t >= points.back().t_s) return path.covariance.back().topLeftCorner<3, 3>();
  const auto upper =
      std::upper_bound(points.begin(), points.end(), t,
                       [](double x, const prediction::PathPoint& q) { return x < q.t_s; });
  const auto i = static_cast<std::size_t>(upper - points.begin());
  const double h = points[i].t_s - points[i - 1].t_s;
  const double s = h > 0.0 ? (t - points[i - 1].t_s) / h : 1.0;
  return (1.0 - s) * path.covariance[i - 1].topLeftCorner<3, 3>() +
         s * path.covariance[i].topLeftCorner<3, 3>();
}

/// An orthonormal basis (rows) of the plane normal to the unit vector n.
Eigen::Matrix<double, 2, 3> plane_basis(const Eigen::Vector3d& n) {
  const Eigen::Vector3d helper =
      std::abs(n.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
  const Eigen::Vector3d e1 = n.cross(helper).normalized();
  const Eigen::Vector3d e2 = n.cross(e1);
  Eigen::Matrix<double, 2, 3> basis;
  basis.row(0) = e1.transpose();
  basis.row(1) = e2.transpose();
  return basis;
}

/// The ball's crossing of the plane through p with unit normal m: its in-plane covariance
/// (2x2, in `basis`) and the crossing time's variance, to first order. With the crossing time
/// a function of the state, m . p(t*) = const, a position error dp moves the crossing by
/// Phi dp, Phi = I - v m^T / (m . v) (along v onto the plane), and its time by
/// -m . dp / (m . v).
struct Crossing {
  Eigen::Matrix2d covariance = Eigen::Matrix2d::Zero();
  double time_variance = 0.0;
  Eigen::Matrix<double, 2, 3> basis;
};

Crossing crossing_of(const Eigen::Matrix3d& P, const Eigen::Vector3d& v, const Eigen::Vector3d& m) {
  Crossing c;
  c.basis = plane_basis(m);
  const double mv = m.dot(v);
  if (!(std::abs(mv) > 1e-6)) {  // moving along the plane: no crossing time to speak of
    c.covariance = c.basis * P * c.basis.transpose();
    return c;
  }
  const Eigen::Matrix3d phi = Eigen::Matrix3d::Identity() - v * m.transpose() / mv;
  c.covariance = c.basis * (phi * P * phi.transpose()) * c.basis.transpose();
  c.time_variance = std::max(0.0, m.dot(P * m)) / (mv * mv);
  return c;
}

}  // namespace

double disc_probability(const Eigen::Matrix2d& covariance, double radius_m) {
  if (!covariance.allFinite() || !std::isfinite(radius_m) || !(radius_m > 0.0)) return 0.0;
  // Eigenvalues of the symmetric part, each at least the floor.
  const double a = covariance(0, 0), c = covariance(1, 1);
  const double b = 0.5 * (covariance(0, 1) + covariance(1, 0));
  const double mean = 0.5 * (a + c);
  const double half_gap = std::hypot(0.5 * (a - c), b);
  const double l1 = std::max(mean + half_gap, kVarianceFloor);
  const double l2 = std::max(mean - half_gap, kVarianceFloor);
  const double rho2 = radius_m * radius_m;
  // Midpoint rule over a quarter period (q(phi) is even and pi-periodic).
  double sum = 0.0;
  for (int k = 0; k < kDiscAngles; ++k) {
    const double phi = (0.5 * std::numbers::pi) * (k + 0.5) / kDiscAngles;
    const double cs = std::cos(phi), sn = std::sin(phi);
    sum += -std::expm1(-0.5 * rho2 / (l1 * cs * cs + l2 * sn * sn));
  }
  return std::clamp(sum / kDiscAngles, 0.0, 1.0);
}

double offset_disc_probability(const Eigen::Matrix2d& covariance, const Eigen::Vector2d& centre,
                               double radius_m) {
  const double centred = disc_probability(covariance, radius_m);
  if (!(centred > 0.0) || !centre.allFinite()) return 0.0;
  Eigen::Matrix2d blurred = 0.5 * (covariance + covariance.transpose());
  blurred.diagonal().array() += 0.25 * radius_m * radius_m + kVarianceFloor;
  const double m2 = centre.dot(blurred.ldlt().solve(centre));
  return std::isfinite(m2) ? centred * std::exp(-0.5 * m2) : 0.0;
}

const char* to_string(CatchPlanDebug::Status status) {
  switch (status) {
    case CatchPlanDebug::Status::kNotInFlight:
      return "not-in-flight";
    case CatchPlanDebug::Status::kConfirming:
      return "confirming";
    case CatchPlanDebug::Status::kTarget:
      return "target";
    case CatchPlanDebug::Status::kHedge:
      return "hedge";
    case CatchPlanDebug::Status::kCommitted:
      return "committed";
    case CatchPlanDebug::Status::kBestEffort:
      return "best-effort";
    case CatchPlanDebug::Status::kHold:
      return "hold";
    case CatchPlanDebug::Status::kBadUavState:
      return "bad-uav-state";
  }
  return "unknown";
}

CatchProbabilityPlanner::CatchProbabilityPlanner(const PlannerConfig& config)
    : config_((config.validate(), config)),
      reach_(config.reach),
      feedforward_(config.feedforward.value_or(Feedforward::kTracking)),
      tracker_(std::make_unique<ReferenceTracker>(config)),
      plane_(detail::unit_plane(config.plane)),
      cat_mouse_(config, /*yaw_to_ball=*/true),
      candidates_(static_cast<std::size_t>(config.max_samples)) {}

CatchProbabilityPlanner::~CatchProbabilityPlanner() = default;

void CatchProbabilityPlanner::reset(const Setpoint& hold) {
  if (hold.finite()) {
    hold_ = hold;
    hold_.p_world = project(hold.p_world);
    hold_.v_world.setZero();
    hold_.a_world.setZero();
    has_hold_ = true;
  }
  cat_mouse_.reset(hold_);
  last_ = hold_;
  has_target_ = false;
  target_ = hold_.p_world;
  target_t_s_ = 0.0;
  yaw_rad_ = hold_.yaw_rad;
  detection_count_ = 0;
  detection_head_ = 0;
  in_flight_ = false;
  slow_since_s_ = kNaN;
  debug_ = CatchPlanDebug{};
  tracker_->reset();
}

void CatchProbabilityPlanner::remember_detection(const PlannerInput& input) {
  if (!input.latest_detection_world || !input.latest_detection_world->allFinite() ||
      !std::isfinite(input.latest_detection_t_s)) {
    return;
  }
  if (detection_count_ > 0) {
    const Detection& newest = detections_[(detection_head_ + detection_count_ - 1) % kDetections];
    if (!(input.latest_detection_t_s > newest.t_s)) return;  // the same (or an older) one
  }
  const Detection d{input.latest_detection_t_s, *input.latest_detection_world};
  if (detection_count_ < kDetections) {
    detections_[(detection_head_ + detection_count_) % kDetections] = d;
    detection_count_ += 1;
  } else {
    detections_[detection_head_] = d;
    detection_head_ = (detection_head_ + 1) % kDetections;
  }
}

double CatchProbabilityPlanner::detected_speed(double now) const {
  if (detection_count_ < kSpeedMinDetections) return 0.0;
  const Detection& newest = detections_[(detection_head_ + detection_count_ - 1) % kDetections];
  if (now - newest.t_s > config_.catch_flight_lost_s) return 0.0;
  // The least-squares velocity of the detections within the window ending at the newest one.
  int n = 0;
  double st = 0.0, stt = 0.0;
  Eigen::Vector3d sp = Eigen::Vector3d::Zero(), stp = Eigen::Vector3d::Zero();
  for (int k = detection_count_ - 1; k >= 0; --k) {
    const Detection& d = detections_[(detection_head_ + k) % kDetections];
    const double t = d.t_s - newest.t_s;  // <= 0
    if (-t > kSpeedWindowS) break;
    n += 1;
    st += t;
    stt += t * t;
    sp += d.p_world;
    stp += t * d.p_world;
  }
  const double den = n * stt - st * st;
  if (n < kSpeedMinDetections || !(den > 0.0)) return 0.0;
  return ((n * stp - st * sp) / den).norm();
}

bool CatchProbabilityPlanner::usable(const Eigen::Vector3d& p) const {
  return p.allFinite() && p.z() >= config_.min_height_m && p.z() <= config_.max_height_m;
}

Eigen::Vector3d CatchProbabilityPlanner::project(const Eigen::Vector3d& p) const {
  if (!config_.plane) return p;
  return detail::project_onto(plane_, p);
}

Setpoint CatchProbabilityPlanner::finish(Setpoint setpoint, const PlannerInput& input) {
  setpoint.p_world = project(setpoint.p_world);
  tracker_->apply(feedforward_, input.t_s, input.uav, setpoint);
  if (config_.plane) detail::keep_in_plane(plane_, setpoint);
  if (!setpoint.finite()) setpoint = has_target_ && target_.allFinite() ? last_ : hold_;
  last_ = setpoint;
  return setpoint;
}

Setpoint CatchProbabilityPlanner::plan(const PlannerInput& input) {
  debug_ = CatchPlanDebug{};
  const UavState& uav = input.uav;
  if (!detail::finite_state(uav) || !std::isfinite(input.t_s)) {
    debug_.status = CatchPlanDebug::Status::kBadUavState;
    return last_;
  }
  if (!has_hold_) {  // never reset: hold where the UAV is
    hold_ = Setpoint{};
    hold_.p_world = project(uav.p_world);
    hold_.yaw_rad = uav.yaw_rad;
    has_hold_ = true;
    target_ = hold_.p_world;
    yaw_rad_ = hold_.yaw_rad;
    cat_mouse_.reset(hold_);
  }
  const double now = input.t_s;
  remember_detection(input);
  debug_.detected_speed_m_s = detected_speed(now);

  const prediction::PredictedPath* path = input.path;
  const bool have_path = path != nullptr && !path->points.empty() && input.ball != nullptr &&
                         std::isfinite(path->points.front().t_s) &&
                         std::isfinite(path->points.back().t_s);
  const bool seen_recently = input.latest_detection_world &&
                             now - input.latest_detection_t_s <= config_.catch_flight_lost_s;
  const bool fast = debug_.detected_speed_m_s > config_.catch_flight_speed_m_s;
  // Out of view is not the end of a flight: it ends when the ball has not been seen for
  // catch_flight_lost_s and the predicted path (if any) is over too.
  const bool path_ahead = have_path && path->points.back().t_s > now;
  if (!seen_recently && !(in_flight_ && path_ahead)) {
    in_flight_ = false;
    slow_since_s_ = kNaN;
  } else if (!in_flight_ && have_path && fast) {
    in_flight_ = true;
  }
  if (in_flight_ || fast) {
    slow_since_s_ = kNaN;
  } else if (std::isnan(slow_since_s_)) {
    slow_since_s_ = now;
  }
  if (!in_flight_ && seen_recently && !(now - slow_since_s_ >= config_.catch_hold_confirm_s)) {
    // Not yet known to be held or carried (a throw's first frames in the hand): stay.
    debug_.status = CatchPlanDebug::Status::kConfirming;
    has_target_ = false;
    Setpoint setpoint;
    setpoint.p_world = target_;
    setpoint.yaw_rad = yaw_rad_;
    return finish(setpoint, input);
  }
  if (!in_flight_) {
    // Held, carried or not seen: cat-mouse-yaw, its setpoint at most catch_follow_step_m from
    // the UAV. Its target becomes the hold when a flight starts.
    Setpoint setpoint = cat_mouse_.plan(input);
    const Eigen::Vector3d step = setpoint.p_world - uav.p_world;
    const double step_m = step.norm();
    if (config_.catch_follow_step_m > 0.0 && step_m > config_.catch_follow_step_m) {
      setpoint.p_world = uav.p_world + (config_.catch_follow_step_m / step_m) * step;
    }
    debug_.status = CatchPlanDebug::Status::kNotInFlight;
    has_target_ = false;
    target_ = setpoint.p_world;
    yaw_rad_ = setpoint.yaw_rad;
    last_ = setpoint;
    return setpoint;
  }

  // Yaw: face the ball where it is now.
  Eigen::Vector3d ball_now = Eigen::Vector3d::Constant(kNaN);
  if (have_path) ball_now = path->at(now).p_world;
  if (!ball_now.allFinite() && input.latest_detection_world)
    ball_now = *input.latest_detection_world;
  yaw_rad_ = detail::yaw_towards(uav.p_world, ball_now, config_.min_yaw_distance_m, yaw_rad_);

  Setpoint setpoint;
  setpoint.yaw_rad = yaw_rad_;
  if (!have_path) {
    debug_.status = CatchPlanDebug::Status::kHold;
    setpoint.p_world = target_;
    return finish(setpoint, input);
  }

  const bool committed = has_target_ && config_.catch_commit_s > 0.0 && target_t_s_ >= now &&
                         target_t_s_ - now <= config_.catch_commit_s;
  const Eigen::Vector3d& p0 = uav.p_world;
  const Eigen::Vector3d& v0 = uav.v_world;
  const double t_first = std::max(now, path->points.front().t_s);
  const double t_last = path->points.back().t_s;
  const double r = config_.catch_radius_m;
  std::size_t count = 0;
  double best_probability = 0.0;
  double best_spread = 0.0;
  double nearest_d2 = std::numeric_limits<double>::infinity();
  Eigen::Vector3d nearest_p = target_;
  double nearest_t = target_t_s_;
  // P_i of a candidate point p at time t crossing the plane normal to m (unit).
  const auto probability_of = [&](double t, const Eigen::Vector3d& p, const Eigen::Vector3d& v,
                                  const Eigen::Vector3d& m, double& spread, double& slack) {
    slack = -1.0;
    const Crossing crossing = crossing_of(position_covariance_at(*path, t), v, m);
    spread = std::sqrt(std::max(0.0, crossing.covariance.trace()));
    const double tau =
        t - now - config_.margin_s - config_.catch_time_sigmas * std::sqrt(crossing.time_variance);
    if (!(tau > 0.0) || !reach_.can_reach(p0, v0, p, tau)) {
      if (!config_.catch_offset_candidates) return 0.0;
      // Unreachable mean: the reachable point q nearest to p on the way from the UAV (bisection
      // on the segment), and the chance that the ball comes within r of q instead.
      if (!reach_.can_reach(p0, v0, p0, tau)) return 0.0;
      double lo = 0.0, hi = 1.0;
      for (int k = 0; k < kSlackBisections; ++k) {
        const double mid = 0.5 * (lo + hi);
        (reach_.can_reach(p0, v0, p0 + mid * (p - p0), tau) ? lo : hi) = mid;
      }
      const Eigen::Vector2d offset = crossing.basis * ((1.0 - lo) * (p0 - p));
      return offset_disc_probability(crossing.covariance, offset, r);
    }
    debug_.reachable += 1;
    // The slack: how far beyond p, within the crossing plane, the UAV could still get.
    const Eigen::Vector3d away = crossing.basis.transpose() * (crossing.basis * (p - p0));
    const Eigen::Vector3d u = away.norm() > 1e-6 ? Eigen::Vector3d(away.normalized())
                                                 : Eigen::Vector3d(crossing.basis.row(0));
    const double s_max = r + 3.0 * spread;
    double lo = 0.0, hi = s_max;
    if (s_max > 0.0 && reach_.can_reach(p0, v0, p + s_max * u, tau)) {
      lo = s_max;
    } else {
      for (int k = 0; k < kSlackBisections && s_max > 0.0; ++k) {
        const double mid = 0.5 * (lo + hi);
        (reach_.can_reach(p0, v0, p + mid * u, tau) ? lo : hi) = mid;
      }
    }
    slack = lo;
    return disc_probability(crossing.covariance, r + lo);
  };
  const auto add = [&](double t, const Eigen::Vector3d& p, double probability, double spread,
                       double slack) {
    if (committed) {
      const double d2 = (p - target_).squaredNorm();
      if (d2 < nearest_d2) {
        nearest_d2 = d2;
        nearest_p = p;
        nearest_t = t;
      }
    }
    candidates_[count++] = Candidate{t, p, probability, spread, slack};
    if (probability > best_probability) {
      best_probability = probability;
      best_spread = spread;
    }
  };
  bool have_prev = false;
  double t_prev = 0.0, f_prev = 0.0;
  for (int i = 0; i < config_.max_samples && t_first <= t_last; ++i) {
    double t = t_first + i * config_.sample_dt_s;
    const bool last_sample = t >= t_last;
    if (last_sample) t = t_last;
    const prediction::PathPoint point = path->at(t);
    if (!config_.plane) {
      if (usable(point.p_world) && point.v_world.allFinite()) {
        const double speed = point.v_world.norm();
        const Eigen::Vector3d m =
            speed > 1e-6 ? Eigen::Vector3d(point.v_world / speed) : Eigen::Vector3d::UnitZ();
        double spread = 0.0, slack = 0.0;
        const double probability =
            probability_of(t, point.p_world, point.v_world, m, spread, slack);
        add(t, point.p_world, probability, spread, slack);
      }
    } else if (point.p_world.allFinite()) {
      // Only the path's crossings of the constraint plane are candidates (as fastest's).
      const double f = plane_.normal.dot(point.p_world) - plane_.offset_m;
      const bool on_plane = std::abs(f) <= kOnPlaneM;
      const bool crossing =
          on_plane || (have_prev && std::abs(f_prev) > kOnPlaneM && (f_prev < 0.0) != (f < 0.0));
      double t_cross = t;
      if (crossing && !on_plane) {
        double lo = t_prev, hi = t, f_lo = f_prev;
        for (int k = 0; k < kCrossingBisections; ++k) {
          const double mid = 0.5 * (lo + hi);
          const double f_mid = plane_.normal.dot(path->at(mid).p_world) - plane_.offset_m;
          if ((f_mid < 0.0) == (f_lo < 0.0)) {
            lo = mid;
            f_lo = f_mid;
          } else {
            hi = mid;
          }
        }
        t_cross = 0.5 * (lo + hi);
      }
      t_prev = t;
      f_prev = f;
      have_prev = true;
      if (crossing) {
        const prediction::PathPoint at = path->at(t_cross);
        const Eigen::Vector3d p = project(at.p_world);
        if (usable(p) && at.v_world.allFinite()) {
          double spread = 0.0, slack = 0.0;
          const double probability =
              probability_of(t_cross, p, at.v_world, plane_.normal, spread, slack);
          add(t_cross, p, probability, spread, slack);
        }
      }
    }
    if (last_sample) break;
  }
  debug_.candidates = static_cast<int>(count);
  debug_.best_probability = best_probability;

  if (committed && nearest_d2 < std::numeric_limits<double>::infinity()) {
    target_ = nearest_p;
    target_t_s_ = nearest_t;
    debug_.status = CatchPlanDebug::Status::kCommitted;
    debug_.target_t_s = nearest_t;
  } else if (best_probability > kNegligibleProbability &&
             (best_probability >= config_.catch_hedge_probability || best_spread <= r)) {
    // Among the near-best: the one at the current target (within kKeepTargetM: no jumping
    // between equally good points), else the earliest whose mean is reachable, else the earliest.
    const Candidate* kept = nullptr;
    const Candidate* earliest_reachable = nullptr;
    const Candidate* earliest = nullptr;
    double kept_d2 = kKeepTargetM * kKeepTargetM;
    for (std::size_t k = 0; k < count; ++k) {
      const Candidate& c = candidates_[k];
      if (c.probability < (1.0 - config_.catch_probability_tie) * best_probability) continue;
      if (earliest == nullptr) earliest = &c;
      if (earliest_reachable == nullptr && c.slack_m >= 0.0) earliest_reachable = &c;
      const double d2 = (c.p_world - target_).squaredNorm();
      if (has_target_ && d2 <= kept_d2) {
        kept_d2 = d2;
        kept = &c;
      }
    }
    const Candidate* chosen =
        kept != nullptr ? kept : (earliest_reachable != nullptr ? earliest_reachable : earliest);
    target_ = chosen->p_world;
    target_t_s_ = chosen->t_s;
    has_target_ = true;
    debug_.status = CatchPlanDebug::Status::kTarget;
    debug_.target_t_s = target_t_s_;
  } else if (best_probability > kNegligibleProbability) {
    // Hedge: the probability-weighted mean of the candidates; its time is the weighted mean's.
    Eigen::Vector3d weighted = Eigen::Vector3d::Zero();
    double weight = 0.0, weighted_t = 0.0;
    for (std::size_t k = 0; k < count; ++k) {
      weighted += candidates_[k].probability * candidates_[k].p_world;
      weighted_t += candidates_[k].probability * candidates_[k].t_s;
      weight += candidates_[k].probability;
    }
    target_ = project(weighted / weight);
    target_.z() = std::clamp(target_.z(), config_.min_height_m, config_.max_height_m);
    // Hedging never commits: the time stays beyond commit_s so the next frame chooses afresh.
    target_t_s_ = weighted_t / weight;
    has_target_ = false;
    debug_.status = CatchPlanDebug::Status::kHedge;
    debug_.target_t_s = target_t_s_;
  } else if (config_.best_effort_when_unreachable && count > 0) {
    // No candidate has a usable chance, and the reach model is conservative (the closed loop
    // arrives a median 8% sooner, test_reach_model.cpp): fly to the least-late candidate, as
    // fastest's best effort does, rather than hold.
    const Candidate* least_late = &candidates_[0];
    double least_lateness = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < count; ++k) {
      const Candidate& c = candidates_[k];
      const double lateness = reach_.min_time(p0, v0, c.p_world) - (c.t_s - now - config_.margin_s);
      if (lateness < least_lateness) {
        least_lateness = lateness;
        least_late = &c;
      }
    }
    target_ = least_late->p_world;
    target_t_s_ = least_late->t_s;
    has_target_ = true;
    debug_.status = CatchPlanDebug::Status::kBestEffort;
    debug_.target_t_s = target_t_s_;
  } else {
    debug_.status = CatchPlanDebug::Status::kHold;
  }
  setpoint.p_world = target_;
  return finish(setpoint, input);
}

}  // namespace intercept::planning
