#include "intercept/planning/prediction_planner.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "feedforward.hpp"

namespace intercept::planning {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kBisections = 30;
// A sample this close to the plane constraint counts as on it [m].
constexpr double kOnPlaneM = 1e-6;

}  // namespace

const char* to_string(PlanDebug::Status status) {
  switch (status) {
    case PlanDebug::Status::kNewTarget:
      return "new-target";
    case PlanDebug::Status::kCommitted:
      return "committed";
    case PlanDebug::Status::kBestEffort:
      return "best-effort";
    case PlanDebug::Status::kHoldLastTarget:
      return "hold-last-target";
    case PlanDebug::Status::kHoldPoint:
      return "hold-point";
    case PlanDebug::Status::kBadUavState:
      return "bad-uav-state";
  }
  return "unknown";
}

PredictionPlanner::PredictionPlanner(Mode mode, const PlannerConfig& config)
    : mode_(mode),
      config_(config),
      reach_((config.validate(), config.reach)),
      feedforward_(config.feedforward.value_or(Feedforward::kTracking)),
      tracker_(std::make_unique<ReferenceTracker>(config)),
      plane_(detail::unit_plane(config.plane)) {}

PredictionPlanner::~PredictionPlanner() = default;

bool PredictionPlanner::usable(const Eigen::Vector3d& p) const {
  return p.allFinite() && p.z() >= config_.min_height_m && p.z() <= config_.max_height_m;
}

Eigen::Vector3d PredictionPlanner::project(const Eigen::Vector3d& p) const {
  if (!config_.plane) return p;
  return detail::project_onto(plane_, p);
}

void PredictionPlanner::reset(const Setpoint& hold) {
  if (hold.finite()) {  // a non-finite hold keeps the previous one
    hold_ = hold;
    hold_.p_world = project(hold.p_world);
    hold_.v_world.setZero();
    hold_.a_world.setZero();
    has_hold_ = true;
  }
  last_ = hold_;
  has_target_ = false;
  target_ = hold_.p_world;
  target_t_s_ = 0.0;
  yaw_rad_ = hold_.yaw_rad;
  debug_ = PlanDebug{};
  tracker_->reset();
}

Setpoint PredictionPlanner::plan(const PlannerInput& input) {
  debug_ = PlanDebug{};
  const UavState& uav = input.uav;
  if (!detail::finite_state(uav) || !std::isfinite(input.t_s)) {
    debug_.status = PlanDebug::Status::kBadUavState;
    return last_;
  }
  if (!has_hold_) {
    // Never reset: hold where the UAV is rather than at the origin.
    hold_ = Setpoint{};
    hold_.p_world = project(uav.p_world);
    hold_.yaw_rad = uav.yaw_rad;
    has_hold_ = true;
    target_ = hold_.p_world;
    yaw_rad_ = hold_.yaw_rad;
  }
  const double now = input.t_s;
  const prediction::PredictedPath* path = input.path;
  const bool have_path = path != nullptr && !path->points.empty() &&
                         std::isfinite(path->points.front().t_s) &&
                         std::isfinite(path->points.back().t_s) && input.ball != nullptr;

  // Yaw: face the ball where it is now.
  Eigen::Vector3d ball_now = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  if (have_path) ball_now = path->at(now).p_world;
  if (!ball_now.allFinite() && input.ball != nullptr) ball_now = input.ball->p_world;
  if (!ball_now.allFinite() && input.latest_detection_world) {
    ball_now = *input.latest_detection_world;
  }
  yaw_rad_ = detail::yaw_towards(uav.p_world, ball_now, config_.min_yaw_distance_m, yaw_rad_);

  // Candidates.
  const bool fastest = mode_ == Mode::kFastest;
  const bool committed = has_target_ && config_.commit_s > 0.0 && target_t_s_ >= now &&
                         target_t_s_ - now <= config_.commit_s;
  bool found = false;
  Eigen::Vector3d best_p = target_;
  double best_t = 0.0;
  double best_score = kInf;  // shortest: squared distance; best effort: lateness
  double nearest_d2 = kInf;  // committed: to the current target
  Eigen::Vector3d nearest_p = target_;
  double nearest_t = 0.0;
  double late_best = kInf;
  Eigen::Vector3d late_p = target_;
  double late_t = 0.0;

  if (have_path) {
    const double t_first = std::max(now, path->points.front().t_s);
    const double t_last = path->points.back().t_s;
    const double dt = config_.sample_dt_s;
    const Eigen::Vector3d& p0 = uav.p_world;
    const Eigen::Vector3d& v0 = uav.v_world;
    const auto reachable = [&](const Eigen::Vector3d& p, double t) {
      return reach_.can_reach(p0, v0, p, t - now - config_.margin_s);
    };
    // The previous sample (plane crossings, fastest's refinement).
    bool have_prev = false;
    double t_prev = 0.0, f_prev = 0.0;
    bool prev_candidate_unreachable = false;  // fastest: the previous sample was a usable miss
    double t_prev_sample = t_first;
    for (int i = 0; i < config_.max_samples && t_first <= t_last; ++i) {
      double t = t_first + i * dt;
      const bool last_sample = t >= t_last;
      if (last_sample) t = t_last;
      const double t_sample = t;
      Eigen::Vector3d p = path->at(t).p_world;
      bool candidate = p.allFinite();
      if (config_.plane && candidate) {
        // Candidates are the crossings of the plane only. A sample within kOnPlaneM of it
        // is one (a path the predictor stopped at the plane ends there); the interval
        // after it is not another.
        const double f = plane_.normal.dot(p) - plane_.offset_m;
        const bool on_plane = std::abs(f) <= kOnPlaneM;
        const bool crossing =
            on_plane || (have_prev && std::abs(f_prev) > kOnPlaneM && (f_prev < 0.0) != (f < 0.0));
        if (crossing && !on_plane) {
          double lo = t_prev, hi = t, f_lo = f_prev;
          for (int k = 0; k < kBisections; ++k) {
            const double mid = 0.5 * (lo + hi);
            const double f_mid = plane_.normal.dot(path->at(mid).p_world) - plane_.offset_m;
            if ((f_mid < 0.0) == (f_lo < 0.0)) {
              lo = mid;
              f_lo = f_mid;
            } else {
              hi = mid;
            }
          }
          t = 0.5 * (lo + hi);
        }
        t_prev = t_sample;  // the next interval starts at this sample
        f_prev = f;
        if (crossing) p = project(path->at(t).p_world);
        have_prev = true;
        candidate = crossing && p.allFinite();
      }
      if (committed && candidate && usable(p)) {
        const double d2 = (p - target_).squaredNorm();
        if (d2 < nearest_d2) {
          nearest_d2 = d2;
          nearest_p = p;
          nearest_t = t;
        }
      }
      if (candidate && usable(p)) {
        debug_.samples += 1;
        if (!fastest && !config_.best_effort_when_unreachable && !committed) {
          // Shortest: only a nearer point can win; skip the reach test otherwise.
          const double d2 = (p - p0).squaredNorm();
          if (d2 < best_score && reachable(p, t)) {
            debug_.reachable += 1;
            best_score = d2;
            best_p = p;
            best_t = t;
            found = true;
          }
        } else if (reachable(p, t)) {
          debug_.reachable += 1;
          if (fastest) {
            if (!found) {
              found = true;
              best_p = p;
              best_t = t;
              if (prev_candidate_unreachable && !config_.plane) {
                // The earliest reachable time between the previous sample and this one.
                double lo = t_prev_sample, hi = t;
                for (int k = 0; k < kBisections; ++k) {
                  const double mid = 0.5 * (lo + hi);
                  const Eigen::Vector3d q = path->at(mid).p_world;
                  if (usable(q) && reachable(q, mid)) {
                    hi = mid;
                    best_p = q;
                    best_t = mid;
                  } else {
                    lo = mid;
                  }
                }
              }
            }
            if (!committed) break;  // committed: keep scanning for the nearest point
          } else {
            const double d2 = (p - p0).squaredNorm();
            if (d2 < best_score) {
              best_score = d2;
              best_p = p;
              best_t = t;
              found = true;
            }
          }
        } else if (config_.best_effort_when_unreachable && !found) {
          const double lateness = reach_.min_time(p0, v0, p) - (t - now - config_.margin_s);
          if (lateness < late_best) {
            late_best = lateness;
            late_p = p;
            late_t = t;
          }
        }
        prev_candidate_unreachable = !found;
      } else {
        prev_candidate_unreachable = false;
      }
      t_prev_sample = t_sample;
      if (last_sample) break;
    }
  }

  Setpoint setpoint;
  if (committed && nearest_d2 < kInf) {
    target_ = project(nearest_p);
    target_t_s_ = nearest_t;
    debug_.status = PlanDebug::Status::kCommitted;
    debug_.target_t_s = nearest_t;
  } else if (found) {
    target_ = project(best_p);
    target_t_s_ = best_t;
    has_target_ = true;
    debug_.status = PlanDebug::Status::kNewTarget;
    debug_.target_t_s = best_t;
  } else if (late_best < kInf) {
    target_ = project(late_p);
    target_t_s_ = late_t;
    has_target_ = true;
    debug_.status = PlanDebug::Status::kBestEffort;
    debug_.target_t_s = late_t;
  } else {
    debug_.status =
        has_target_ ? PlanDebug::Status::kHoldLastTarget : PlanDebug::Status::kHoldPoint;
  }
  setpoint.p_world = has_target_ ? target_ : hold_.p_world;
  setpoint.yaw_rad = yaw_rad_;
  tracker_->apply(feedforward_, now, uav, setpoint);
  if (config_.plane) detail::keep_in_plane(plane_, setpoint);
  debug_.reach_time_s = reach_.min_time(uav.p_world, uav.v_world, setpoint.p_world);
  if (!setpoint.finite()) {
    setpoint = has_target_ && target_.allFinite() ? last_ : hold_;
  }
  last_ = setpoint;
  return setpoint;
}

}  // namespace intercept::planning
