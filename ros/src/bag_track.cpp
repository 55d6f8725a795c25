#include "intercept/ros/bag_track.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "intercept/detection/detection.hpp"
#include "intercept/prediction/error.hpp"
#include "intercept/ros/bag_io.hpp"
#include "intercept/ros/pipeline.hpp"

namespace intercept::ros {
namespace {

std::string topic_list(const BagReader& bag) {
  std::string list;
  for (const TopicInfo& topic : bag.topics()) {
    if (!list.empty()) list += ", ";
    list += topic.name + " [" + topic.type + "]";
  }
  return list.empty() ? "none" : list;
}

const TopicInfo* find_topic(const BagReader& bag, const std::string& name) {
  for (const TopicInfo& topic : bag.topics()) {
    if (topic.name == name) return &topic;
  }
  return nullptr;
}

std::string seconds(double t) {
  char text[64];
  std::snprintf(text, sizeof text, "%.9f", t);
  return text;
}

// Pass 1: odometry and transforms (small), so that pass 2 can interpolate at every cloud.
struct PoseCollector final : BagHandler {
  PoseHistory* poses = nullptr;
  std::string body_frame;
  std::map<std::string, FrameTransform>* transforms = nullptr;  // by child frame
  void on_cloud(const PointCloudMessage&) override {}
  void on_odometry(const OdometrySample& pose, const std::string& frame) override {
    poses->add(pose);
    if (!frame.empty()) body_frame = frame;
  }
  void on_transform(const FrameTransform& transform) override {
    (*transforms)[transform.child_frame] = transform;
  }
};

struct CloudProcessor final : BagHandler {
  const BagTrackOptions* options = nullptr;
  const BagReader* bag = nullptr;
  const PoseHistory* poses = nullptr;
  const std::map<std::string, FrameTransform>* transforms = nullptr;
  std::string body_frame;
  detection::Detector* detector = nullptr;
  BagTrackReport* report = nullptr;
  std::map<std::string, Eigen::Isometry3d> mounts;
  detection::ColoredCloud cloud;

  void on_odometry(const OdometrySample&, const std::string&) override {}
  void on_transform(const FrameTransform&) override {}
  void on_cloud(const PointCloudMessage& message) override {
    const std::string where =
        bag->path() + ": " + options->cloud_topic + " at t=" + seconds(message.t_stamp_s) + ": ";
    report->clouds += 1;
    report->cloud_frame = message.frame_id;
    std::string error;
    const std::optional<CloudLayout> layout = cloud_layout(message, error);
    if (!layout) throw Error(where + error);
    const DecodeStatus decoded = decode_cloud(message, *layout, cloud);
    if (decoded != DecodeStatus::kOk) {
      throw Error(where + "cannot decode the cloud (" + to_string(decoded) + ")");
    }
    const std::optional<OdometrySample> pose =
        poses->at(message.t_stamp_s, options->max_pose_gap_s);
    if (!pose) {
      const double gap = poses->nearest_gap_s(message.t_stamp_s);
      throw Error(where + "no odometry on " + options->odometry_topic + " within " +
                  std::to_string(static_cast<int>(std::lround(options->max_pose_gap_s * 1e3))) +
                  " ms of the cloud (nearest " +
                  (std::isfinite(gap) ? seconds(gap) + " s away" : std::string("none")) + ")");
    }
    Eigen::Isometry3d T_body_camera;
    if (options->T_body_camera) {
      T_body_camera = *options->T_body_camera;
    } else {
      auto it = mounts.find(message.frame_id);
      if (it == mounts.end()) {
        const auto mount = find_mount(*transforms, message.frame_id, body_frame);
        if (!mount) {
          throw Error(where + "no /tf_static transform from '" +
                      (body_frame.empty() ? std::string("the body") : body_frame) +
                      "' to the cloud's frame '" + message.frame_id +
                      "' (give the mount with --extrinsics X,Y,Z,QX,QY,QZ,QW)");
        }
        it = mounts.emplace(message.frame_id, *mount).first;
      }
      T_body_camera = it->second;
    }
    const detection::Detection detection = detector->detect(cloud);
    if (!detection.found()) {
      report->skipped[detection::to_string(detection.status)] += 1;
      return;
    }
    const auto measurement = world_measurement(detection, *pose, T_body_camera, message.t_stamp_s);
    if (!measurement) {
      report->skipped[detection::to_string(detection.status)] += 1;
      return;
    }
    estimation::TrackSample sample;
    sample.t_s = measurement->t_s;
    sample.p_world = measurement->p_world;
    sample.sigma_m = measurement->R.diagonal().cwiseSqrt();
    report->track.samples.push_back(sample);
    report->detected += 1;
  }
};

}  // namespace

BagTrackReport read_bag_track(const std::vector<std::string>& paths,
                              const BagTrackOptions& options) {
  if (paths.empty()) throw Error("no bag given");
  if (!(options.max_pose_gap_s >= 0.0)) throw Error("max_pose_gap_s must be >= 0");
  detection::Detector detector(options.detector);
  std::vector<std::unique_ptr<BagReader>> bags;
  for (const std::string& path : paths) bags.push_back(open_bag_reader(path));

  BagTrackReport report;
  PoseHistory poses;
  std::map<std::string, FrameTransform> transforms;
  PoseCollector collector;
  collector.poses = &poses;
  collector.transforms = &transforms;
  for (const auto& bag : bags) {
    for (const std::string* topic : {&options.cloud_topic, &options.odometry_topic}) {
      if (find_topic(*bag, *topic) == nullptr) {
        throw Error(bag->path() + ": no topic '" + *topic + "' (the bag has: " + topic_list(*bag) +
                    ")");
      }
    }
    report.odometry_type = find_topic(*bag, options.odometry_topic)->type;
    bag->read("", options.odometry_topic, !options.T_body_camera.has_value(), collector);
  }

  CloudProcessor processor;
  processor.options = &options;
  processor.poses = &poses;
  processor.transforms = &transforms;
  processor.body_frame = collector.body_frame;
  processor.detector = &detector;
  processor.report = &report;
  for (const auto& bag : bags) {
    processor.bag = bag.get();
    bag->read(options.cloud_topic, "", false, processor);
  }

  std::vector<estimation::TrackSample>& samples = report.track.samples;
  std::stable_sort(samples.begin(), samples.end(),
                   [](const auto& a, const auto& b) { return a.t_s < b.t_s; });
  const auto last = std::unique(samples.begin(), samples.end(),
                                [](const auto& a, const auto& b) { return a.t_s == b.t_s; });
  const auto duplicates = static_cast<int>(samples.end() - last);
  if (duplicates > 0) {
    report.skipped["duplicate-time"] += duplicates;
    report.detected -= duplicates;
    samples.erase(last, samples.end());
  }
  report.track.source = paths.front();
  return report;
}

}  // namespace intercept::ros
