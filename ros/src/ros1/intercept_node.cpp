// intercept_node (ROS 1, roscpp): depth clouds and odometry in, MAVROS position setpoints out.
//
// Subscribes ~cloud_topic (sensor_msgs/PointCloud2, default /camera/depth/color/points),
// ~odom_topic (nav_msgs/Odometry, default /mavros/local_position/odom) and /tf_static (the
// camera mount: the chain from ~body_frame, default base_link, to the cloud's frame; unless
// ~extrinsics X,Y,Z,QX,QY,QZ,QW is given). Per cloud: detection -> estimator (~estimator,
// default ekf-drag-magnus) -> prediction -> planner (~planner, default fastest), then publishes
//   ~setpoint_topic   geometry_msgs/PoseStamped (default /mavros/setpoint_position/local; ENU,
//                     frame ~world_frame, default map; stamp = the cloud's), when planned;
//   ~estimate         geometry_msgs/PointStamped, and ~estimate_covariance
//                     geometry_msgs/PoseWithCovarianceStamped (position block), with an estimate;
//   ~predicted_path   nav_msgs/Path, with a prediction;
//   ~processing_time  std_msgs/Float64: the node's own time per cloud [s], from the start of its
//                     processing to the last message published (wall-clock, steady_clock);
//   ~processing_cpu_time  the same span in the callback thread's CPU time [s]
//                     (CLOCK_THREAD_CPUTIME_ID: what the node computed, without the scheduler's
//                     preemptions).
// ~estimate, ~estimate_covariance and ~predicted_path are built only while subscribed.
// A cloud is processed once odometry stamped at or after it has arrived (its pose interpolated,
// not extrapolated), or after waiting ~max_odometry_gap (default 0.05 s). The cloud
// subscription keeps one message and the node one waiting cloud (a newer one replaces it: stale
// frames are dropped, never queued); the callbacks do no I/O (publishing is queued by roscpp;
// per-frame logging only with ~log_frames: stage times, see process()). ~catch_radius (the
// planners' PlannerConfig::catch_radius_m), ~camera/width, height, hfov, fx, fy, cx, cy (the
// intrinsics behind the planners' image observation: cat-mouse-yaw yaws on it; CameraModel in
// pipeline.hpp, defaults the sim's camera), ~realtime_priority (0 off, 1..99: SCHED_FIFO for the
// callback thread). Bad parameters exit 2 with the library's message.

#include <geometry_msgs/PointStamped.h>
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/PoseWithCovarianceStamped.h>
#include <nav_msgs/Odometry.h>
#include <nav_msgs/Path.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/Float64.h>
#include <tf2_msgs/TFMessage.h>

#include <pthread.h>
#include <sched.h>
#include <time.h>

#include <cerrno>
#include <cstring>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "conversions.hpp"
#include "intercept/prediction/error.hpp"
#include "intercept/ros/bag_io.hpp"
#include "intercept/ros/node_core.hpp"

namespace intercept::ros {
namespace {

/// The calling thread's CPU time [s] (CLOCK_THREAD_CPUTIME_ID: it does not advance while the
/// thread waits for a core, unlike the wall clock).
double thread_cpu_s() {
  timespec t{};
  ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

template <class T>
std::optional<T> optional_param(const ::ros::NodeHandle& nh, const std::string& name) {
  T value;
  if (nh.getParam(name, value)) return value;
  return std::nullopt;
}

std::optional<double> number_param(const ::ros::NodeHandle& nh, const std::string& name) {
  double value;
  if (nh.getParam(name, value)) return value;
  int integer;
  if (nh.getParam(name, integer)) return static_cast<double>(integer);
  if (nh.hasParam(name)) throw Error("~" + name + ": expected a number");
  return std::nullopt;
}

std::optional<int> int_param(const ::ros::NodeHandle& nh, const std::string& name) {
  const std::optional<double> value = number_param(nh, name);
  if (!value) return std::nullopt;
  if (!(std::isfinite(*value) && *value == std::floor(*value) && std::abs(*value) <= 1e9)) {
    throw Error("~" + name + ": expected an integer, got " + std::to_string(*value));
  }
  return static_cast<int>(*value);
}

template <std::size_t N, class T>
std::optional<std::array<T, N>> array_param(const ::ros::NodeHandle& nh, const std::string& name) {
  if (!nh.hasParam(name)) return std::nullopt;
  std::vector<double> values;
  if (!nh.getParam(name, values)) {
    std::string text;
    if (!nh.getParam(name, text)) throw Error("~" + name + ": expected a list of numbers");
    // "X,Y,Z,..." as one string (what `_extrinsics:=...` gives on the command line).
    std::size_t start = 0;
    while (start <= text.size()) {
      const std::size_t comma = text.find(',', start);
      const std::string item =
          text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
      char* end = nullptr;
      const double value = std::strtod(item.c_str(), &end);
      if (item.empty() || end == item.c_str() || *end != '\0' || !std::isfinite(value)) {
        throw Error("~" + name + ": '" + item + "' is not a finite number");
      }
      values.push_back(value);
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
  }
  if (values.size() != N) {
    throw Error("~" + name + ": expected " + std::to_string(N) + " numbers, got " +
                std::to_string(values.size()));
  }
  std::array<T, N> out{};
  for (std::size_t i = 0; i < N; ++i) {
    if (!std::isfinite(values[i])) throw Error("~" + name + ": not finite");
    out[i] = static_cast<T>(values[i]);
  }
  return out;
}

NodeSettings read_settings(const ::ros::NodeHandle& nh) {
  NodeSettings s;
  nh.param<std::string>("estimator", s.estimator, s.estimator);
  nh.param<std::string>("planner", s.planner, s.planner);
  nh.param<std::string>("detector_config", s.detector_config, "");
  s.rgb_min = array_param<3, int>(nh, "detection/rgb_min");
  s.rgb_max = array_param<3, int>(nh, "detection/rgb_max");
  s.ball_radius_m = number_param(nh, "detection/ball_radius");
  s.fringe_sigma = number_param(nh, "detection/fringe_sigma");
  s.gate_sigma = number_param(nh, "detection/gate_sigma");
  if (const auto m = number_param(nh, "detection/min_points")) s.min_points = static_cast<int>(*m);
  s.extrinsics = array_param<7, double>(nh, "extrinsics");
  s.max_horizontal_speed_m_s = number_param(nh, "uav/max_horizontal_speed");
  s.max_horizontal_acceleration_m_s2 = number_param(nh, "uav/max_horizontal_acceleration");
  s.max_speed_up_m_s = number_param(nh, "uav/max_speed_up");
  s.max_speed_down_m_s = number_param(nh, "uav/max_speed_down");
  s.max_acceleration_up_m_s2 = number_param(nh, "uav/max_acceleration_up");
  s.max_acceleration_down_m_s2 = number_param(nh, "uav/max_acceleration_down");
  s.max_tilt_deg = number_param(nh, "uav/max_tilt_deg");
  s.min_height_m = number_param(nh, "uav/min_height");
  s.max_height_m = number_param(nh, "uav/max_height");
  if (const auto gap = number_param(nh, "max_odometry_gap")) s.max_pose_gap_s = *gap;
  s.catch_radius_m = number_param(nh, "catch_radius");
  s.camera_width = int_param(nh, "camera/width");
  s.camera_height = int_param(nh, "camera/height");
  s.camera_hfov_rad = number_param(nh, "camera/hfov");
  s.camera_fx = number_param(nh, "camera/fx");
  s.camera_fy = number_param(nh, "camera/fy");
  s.camera_cx = number_param(nh, "camera/cx");
  s.camera_cy = number_param(nh, "camera/cy");
  return s;
}

class InterceptNode {
 public:
  InterceptNode(::ros::NodeHandle& nh, ::ros::NodeHandle& private_nh, const NodeSettings& settings)
      : core_(settings) {
    private_nh.param<std::string>("world_frame", world_frame_, "map");
    private_nh.param<std::string>("body_frame", body_frame_, "base_link");
    private_nh.param<bool>("log_frames", log_frames_, false);
    std::string cloud_topic, odom_topic, setpoint_topic;
    private_nh.param<std::string>("cloud_topic", cloud_topic, "/camera/depth/color/points");
    private_nh.param<std::string>("odom_topic", odom_topic, "/mavros/local_position/odom");
    private_nh.param<std::string>("setpoint_topic", setpoint_topic,
                                  "/mavros/setpoint_position/local");
    setpoint_ = nh.advertise<geometry_msgs::PoseStamped>(setpoint_topic, 10);
    estimate_ = private_nh.advertise<geometry_msgs::PointStamped>("estimate", 10);
    covariance_ =
        private_nh.advertise<geometry_msgs::PoseWithCovarianceStamped>("estimate_covariance", 10);
    path_ = private_nh.advertise<nav_msgs::Path>("predicted_path", 10);
    timing_ = private_nh.advertise<std_msgs::Float64>("processing_time", 10);
    cpu_timing_ = private_nh.advertise<std_msgs::Float64>("processing_cpu_time", 10);
    const ::ros::TransportHints hints = ::ros::TransportHints().tcpNoDelay();
    odometry_sub_ = nh.subscribe(odom_topic, 50, &InterceptNode::on_odometry, this, hints);
    tf_sub_ = nh.subscribe("/tf_static", 10, &InterceptNode::on_tf_static, this, hints);
    cloud_sub_ = nh.subscribe(cloud_topic, 1, &InterceptNode::on_cloud, this, hints);
    max_wait_s_ = settings.max_pose_gap_s;
    timer_ = nh.createTimer(::ros::Duration(0.005), &InterceptNode::on_timer, this);
    ROS_INFO("intercept_node: %s -> %s, %s and %s, setpoints on %s", cloud_topic.c_str(),
             "detection", settings.estimator.c_str(), settings.planner.c_str(),
             setpoint_topic.c_str());
  }

 private:
  void on_odometry(const nav_msgs::Odometry::ConstPtr& message) {
    core_.on_odometry(ros1::sample_of(*message));
    if (message->header.stamp > newest_odometry_) newest_odometry_ = message->header.stamp;
    if (pending_ && newest_odometry_ >= pending_->header.stamp) process();
  }

  // A cloud waits (in one slot: a newer cloud replaces it, the older is dropped) until odometry
  // stamped at or after it has arrived, so its pose is interpolated, never extrapolated, and the
  // node's result does not depend on which of two topics' messages arrived first; after
  // ~max_odometry_gap of waiting it is processed with what there is.
  void on_cloud(const sensor_msgs::PointCloud2::ConstPtr& message) {
    if (message->header.stamp <= last_stamp_) return;  // stale or duplicate: dropped
    last_stamp_ = message->header.stamp;
    if (pending_) dropped_ += 1;
    pending_ = message;
    pending_arrival_ = std::chrono::steady_clock::now();
    if (newest_odometry_ >= message->header.stamp) process();
  }

  void on_timer(const ::ros::TimerEvent&) {
    if (!pending_) return;
    const double waited =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - pending_arrival_).count();
    if (waited >= max_wait_s_) process();
  }

  void on_tf_static(const tf2_msgs::TFMessage::ConstPtr& message) {
    for (const geometry_msgs::TransformStamped& t : message->transforms) {
      transforms_[t.child_frame_id] = {t.header.frame_id, t.child_frame_id,
                                       ros1::isometry_of(t.transform)};
    }
    mount_frame_.clear();  // looked up again for the next cloud
  }

  void process() {
    const sensor_msgs::PointCloud2::ConstPtr message = pending_;
    pending_.reset();
    const auto start = std::chrono::steady_clock::now();
    const double cpu_start = thread_cpu_s();
    const double waited = std::chrono::duration<double>(start - pending_arrival_).count();
    ros1::cloud_of(*message, cloud_);
    if (!tf_mount_given_ && mount_frame_ != cloud_.frame_id) {
      if (const auto mount = find_mount(transforms_, cloud_.frame_id, body_frame_)) {
        core_.set_mount(*mount);
        mount_frame_ = cloud_.frame_id;
      }
    }
    const auto converted = std::chrono::steady_clock::now();
    const NodeFrame& frame = core_.on_cloud(cloud_);
    const auto processed = std::chrono::steady_clock::now();
    const std_msgs::Header header = header_of(message->header.stamp);
    if (frame.has_setpoint) {
      geometry_msgs::PoseStamped setpoint;
      setpoint.header = header;
      setpoint.pose.position.x = frame.setpoint_world.x();
      setpoint.pose.position.y = frame.setpoint_world.y();
      setpoint.pose.position.z = frame.setpoint_world.z();
      setpoint.pose.orientation.w = std::cos(0.5 * frame.setpoint_yaw_rad);
      setpoint.pose.orientation.z = std::sin(0.5 * frame.setpoint_yaw_rad);
      setpoint_.publish(setpoint);
    }
    // The diagnostics (for RViz) are built only for a topic somebody subscribes to: the
    // setpoint goes out first and the rest costs nothing when nobody listens.
    geometry_msgs::PointStamped point;
    point.header = header;
    point.point.x = frame.estimate_world.x();
    point.point.y = frame.estimate_world.y();
    point.point.z = frame.estimate_world.z();
    if (frame.has_estimate && estimate_.getNumSubscribers() > 0) estimate_.publish(point);
    if (frame.has_estimate && covariance_.getNumSubscribers() > 0) {
      geometry_msgs::PoseWithCovarianceStamped pose;
      pose.header = header;
      pose.pose.pose.position = point.point;
      pose.pose.pose.orientation.w = 1.0;
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c)
          pose.pose.covariance[r * 6 + c] = frame.estimate_covariance(r, c);
      }
      covariance_.publish(pose);
    }
    if (!frame.path.empty() && path_.getNumSubscribers() > 0) {
      nav_msgs::Path path;
      path.header = header;
      path.poses.resize(frame.path.size());
      for (std::size_t i = 0; i < frame.path.size(); ++i) {
        geometry_msgs::PoseStamped& p = path.poses[i];
        p.header.frame_id = world_frame_;
        p.header.stamp.fromSec(std::max(0.0, frame.path[i].first));
        p.pose.position.x = frame.path[i].second.x();
        p.pose.position.y = frame.path[i].second.y();
        p.pose.position.z = frame.path[i].second.z();
        p.pose.orientation.w = 1.0;
      }
      path_.publish(path);
    }
    const auto end = std::chrono::steady_clock::now();
    const double seconds = std::chrono::duration<double>(end - start).count();
    const double cpu_seconds = thread_cpu_s() - cpu_start;
    std_msgs::Float64 timing;
    timing.data = seconds;
    timing_.publish(timing);
    timing.data = cpu_seconds;
    cpu_timing_.publish(timing);
    if (log_frames_) {
      // One line per cloud for tests and tuning (ROS_INFO's output is buffered by rosconsole):
      // wall-clock and thread CPU time of the whole processing, then the stages' wall-clock
      // times (the PointCloud2 view and mount, the pipeline's five, the publishing), and the
      // newest odometry stamp the node had (an offline run fed the same odometry gets the same).
      const auto ms = [](std::chrono::steady_clock::duration d) {
        return std::chrono::duration<double, std::milli>(d).count();
      };
      ROS_INFO(
          "frame stamp=%.9f status=%s detected=%d setpoint=%d processing_ms=%.3f cpu_ms=%.3f "
          "convert_ms=%.3f decode_ms=%.3f detect_ms=%.3f update_ms=%.3f predict_ms=%.3f "
          "plan_ms=%.3f publish_ms=%.3f path=%zu waited_ms=%.3f dropped=%d odometry=%.9f",
          message->header.stamp.toSec(), frame.status.c_str(), frame.detected ? 1 : 0,
          frame.has_setpoint ? 1 : 0, 1e3 * seconds, 1e3 * cpu_seconds, ms(converted - start),
          1e3 * frame.decode_s, 1e3 * frame.detect_s, 1e3 * frame.update_s, 1e3 * frame.predict_s,
          1e3 * frame.plan_s, ms(end - processed), frame.path.size(), 1e3 * waited, dropped_,
          newest_odometry_.toSec());
    } else {
      ROS_DEBUG_THROTTLE(1.0, "intercept_node: %s, %.2f ms", frame.status.c_str(), 1e3 * seconds);
    }
    if (frame.status == "no-mount") {
      ROS_WARN_THROTTLE(5.0,
                        "intercept_node: no /tf_static chain from '%s' to '%s' yet "
                        "(or set ~extrinsics)",
                        body_frame_.c_str(), cloud_.frame_id.c_str());
    }
  }

  std_msgs::Header header_of(const ::ros::Time& stamp) const {
    std_msgs::Header header;
    header.stamp = stamp;
    header.frame_id = world_frame_;
    return header;
  }

  NodeCore core_;
  bool tf_mount_given_ = core_.has_mount();
  std::string world_frame_, body_frame_;
  bool log_frames_ = false;
  ::ros::Publisher setpoint_, estimate_, covariance_, path_, timing_, cpu_timing_;
  ::ros::Subscriber odometry_sub_, tf_sub_, cloud_sub_;
  std::map<std::string, FrameTransform> transforms_;
  std::string mount_frame_;
  ::ros::Time last_stamp_;
  ::ros::Time newest_odometry_;
  sensor_msgs::PointCloud2::ConstPtr pending_;
  std::chrono::steady_clock::time_point pending_arrival_;
  double max_wait_s_ = 0.05;
  int dropped_ = 0;
  ::ros::Timer timer_;
  PointCloudMessage cloud_;
};

}  // namespace
}  // namespace intercept::ros

int main(int argc, char** argv) {
  ::ros::init(argc, argv, "intercept_node");
  ::ros::NodeHandle nh;
  ::ros::NodeHandle private_nh("~");
  std::unique_ptr<intercept::ros::InterceptNode> node;
  try {
    node = std::make_unique<intercept::ros::InterceptNode>(
        nh, private_nh, intercept::ros::read_settings(private_nh));
    // ~realtime_priority: SCHED_FIFO for this thread, the one ros::spin() runs every callback on
    // (roscpp's network threads, started with the NodeHandle, keep the default policy).
    if (const auto priority = intercept::ros::int_param(private_nh, "realtime_priority")) {
      if (*priority < 0 || *priority > 99) {
        throw intercept::Error("~realtime_priority must be 0 (off) or 1..99 (SCHED_FIFO), got " +
                               std::to_string(*priority));
      }
      if (*priority > 0) {
        sched_param param{};
        param.sched_priority = *priority;
        const int error = ::pthread_setschedparam(::pthread_self(), SCHED_FIFO, &param);
        if (error != 0) {
          throw intercept::Error("~realtime_priority: SCHED_FIFO priority " +
                                 std::to_string(*priority) + ": " + std::strerror(error));
        }
        ROS_INFO("intercept_node: callbacks at SCHED_FIFO priority %d", *priority);
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
  ::ros::spin();
  node.reset();
  return 0;
}
