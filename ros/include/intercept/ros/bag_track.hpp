#pragma once
// Recorded bags -> a track file's samples (`intercept bag`): for every cloud on the cloud topic,
// the detection module's bias-corrected ball centre and covariance, put in the world frame (ENU)
// with the odometry pose at the cloud's stamp (PoseHistory::at: position linear, orientation
// slerp) and the camera mount T_body_camera:
//   p_world = T_world_body(t) T_body_camera p_camera,
//   R_world = R_wc C R_wc^T + sigma_p^2 I + sigma_th^2 (|r|^2 I - r r^T)
// (pipeline.hpp's world_measurement, the sim agent's maths), one sample (t = the cloud's stamp,
// sigma = sqrt(diag R_world)) per detection.
//
// The mount: the /tf_static chain from the odometry's body frame (Odometry's child_frame_id; for
// PoseStamped the chain's root) down to the cloud's frame_id, or BagTrackOptions::T_body_camera.
// Several bags are read in turn with one odometry history and one set of transforms (a
// recording split into files); the track is sorted by time.
//
// Errors (intercept::Error, `intercept bag` exits 2): a missing topic (the message lists the
// bag's topics and types), a topic of the wrong type, a cloud without x, y, z or colour fields
// (naming the fields it has), a cloud with no odometry within max_pose_gap_s of its stamp, no
// transform for the cloud's frame, a bag that cannot be opened.

#include <Eigen/Geometry>

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "intercept/detection/detector.hpp"
#include "intercept/estimation/track.hpp"

namespace intercept::ros {

struct BagTrackOptions {
  std::string cloud_topic = "/camera/depth/color/points";
  /// nav_msgs/Odometry or geometry_msgs/PoseStamped (e.g. /mavros/local_position/pose).
  std::string odometry_topic = "/mavros/local_position/odom";
  /// Overrides /tf_static: the camera optical frame in the body frame.
  std::optional<Eigen::Isometry3d> T_body_camera;
  detection::DetectorOptions detector;
  double max_pose_gap_s = 0.05;
};

struct BagTrackReport {
  estimation::Track track;
  int clouds = 0;    ///< clouds read
  int detected = 0;  ///< of those, with the ball detected (the track's samples)
  /// Clouds without a sample, by reason (detection::to_string of the status, "duplicate-time").
  std::map<std::string, int> skipped;
  std::string cloud_frame;  ///< the clouds' frame_id
  std::string odometry_type;
};

/// Reads the bags (each through open_bag_reader) into one track; see the header for the errors.
BagTrackReport read_bag_track(const std::vector<std::string>& paths,
                              const BagTrackOptions& options);

}  // namespace intercept::ros
