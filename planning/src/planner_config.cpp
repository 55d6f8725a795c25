#include "intercept/planning/planner_config.hpp"

#include <cmath>
#include <sstream>

#include "intercept/prediction/error.hpp"

namespace intercept::planning {
namespace {

void fail(const char* field, const char* rule, double value) {
  std::ostringstream message;
  message << "PlannerConfig: " << field << " must be " << rule << ", got " << value;
  throw Error(message.str());
}

}  // namespace

void PlannerConfig::validate() const {
  reach.validate();
  if (!(std::isfinite(margin_s) && margin_s >= 0.0)) fail("margin_s", "finite and >= 0", margin_s);
  if (!(std::isfinite(catch_radius_m) && catch_radius_m > 0.0)) {
    fail("catch_radius_m", "finite and > 0", catch_radius_m);
  }
  if (!std::isfinite(min_height_m)) fail("min_height_m", "finite", min_height_m);
  if (!(std::isfinite(max_height_m) && max_height_m > min_height_m)) {
    fail("max_height_m", "finite and > min_height_m", max_height_m);
  }
  if (!(std::isfinite(sample_dt_s) && sample_dt_s > 0.0)) {
    fail("sample_dt_s", "finite and > 0", sample_dt_s);
  }
  if (!(max_samples >= 2)) fail("max_samples", ">= 2", max_samples);
  if (!(yaw_image_threshold > 0.0 && yaw_image_threshold <= 1.0)) {
    fail("yaw_image_threshold", "in (0, 1]", yaw_image_threshold);
  }
  if (!(std::isfinite(min_yaw_distance_m) && min_yaw_distance_m >= 0.0)) {
    fail("min_yaw_distance_m", "finite and >= 0", min_yaw_distance_m);
  }
  if (feedforward && *feedforward != Feedforward::kNone && *feedforward != Feedforward::kProfile &&
      *feedforward != Feedforward::kTracking) {
    fail("feedforward", "kNone, kProfile or kTracking", static_cast<int>(*feedforward));
  }
  if (!(std::isfinite(feedforward_lookahead_s) && feedforward_lookahead_s >= 0.0)) {
    fail("feedforward_lookahead_s", "finite and >= 0", feedforward_lookahead_s);
  }
  if (!(std::isfinite(feedforward_acceleration_lead_s) && feedforward_acceleration_lead_s >= 0.0)) {
    fail("feedforward_acceleration_lead_s", "finite and >= 0", feedforward_acceleration_lead_s);
  }
  if (!(std::isfinite(feedforward_start_latency_s) && feedforward_start_latency_s >= 0.0)) {
    fail("feedforward_start_latency_s", "finite and >= 0", feedforward_start_latency_s);
  }
  if (!(std::isfinite(feedforward_position_gain) && feedforward_position_gain >= 0.0)) {
    fail("feedforward_position_gain", "finite and >= 0", feedforward_position_gain);
  }
  if (!(std::isfinite(feedforward_velocity_gain) && feedforward_velocity_gain >= 0.0)) {
    fail("feedforward_velocity_gain", "finite and >= 0", feedforward_velocity_gain);
  }
  if (!(std::isfinite(feedforward_resync_m) && feedforward_resync_m > 0.0)) {
    fail("feedforward_resync_m", "finite and > 0", feedforward_resync_m);
  }
  if (!(std::isfinite(feedforward_resync_m_s) && feedforward_resync_m_s > 0.0)) {
    fail("feedforward_resync_m_s", "finite and > 0", feedforward_resync_m_s);
  }
  if (!(std::isfinite(controller_xy_p) && controller_xy_p >= 0.0)) {
    fail("controller_xy_p", "finite and >= 0", controller_xy_p);
  }
  if (!(std::isfinite(controller_z_p) && controller_z_p >= 0.0)) {
    fail("controller_z_p", "finite and >= 0", controller_z_p);
  }
  if (!(std::isfinite(commit_s) && commit_s >= 0.0)) fail("commit_s", "finite and >= 0", commit_s);
  if (!(catch_hedge_probability >= 0.0 && catch_hedge_probability <= 1.0)) {
    fail("catch_hedge_probability", "in [0, 1]", catch_hedge_probability);
  }
  if (!(catch_probability_tie >= 0.0 && catch_probability_tie < 1.0)) {
    fail("catch_probability_tie", "in [0, 1)", catch_probability_tie);
  }
  if (!(std::isfinite(catch_flight_speed_m_s) && catch_flight_speed_m_s > 0.0)) {
    fail("catch_flight_speed_m_s", "finite and > 0", catch_flight_speed_m_s);
  }
  if (!(std::isfinite(catch_hold_confirm_s) && catch_hold_confirm_s >= 0.0)) {
    fail("catch_hold_confirm_s", "finite and >= 0", catch_hold_confirm_s);
  }
  if (!(std::isfinite(catch_follow_step_m) && catch_follow_step_m >= 0.0)) {
    fail("catch_follow_step_m", "finite and >= 0", catch_follow_step_m);
  }
  if (!(std::isfinite(catch_commit_s) && catch_commit_s >= 0.0)) {
    fail("catch_commit_s", "finite and >= 0", catch_commit_s);
  }
  if (!(std::isfinite(catch_time_sigmas) && catch_time_sigmas >= 0.0)) {
    fail("catch_time_sigmas", "finite and >= 0", catch_time_sigmas);
  }
  if (!(std::isfinite(catch_flight_lost_s) && catch_flight_lost_s > 0.0)) {
    fail("catch_flight_lost_s", "finite and > 0", catch_flight_lost_s);
  }
  if (plane) {
    if (!plane->normal.allFinite() || !(plane->normal.norm() > 1e-9)) {
      fail("plane.normal", "finite and non-zero; its norm is", plane->normal.norm());
    }
    if (!std::isfinite(plane->offset_m)) fail("plane.offset_m", "finite", plane->offset_m);
  }
}

}  // namespace intercept::planning
