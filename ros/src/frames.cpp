#include <Eigen/Geometry>

#include "intercept/ros/bag_io.hpp"

namespace intercept::ros {

std::optional<Eigen::Isometry3d> find_mount(const std::map<std::string, FrameTransform>& transforms,
                                            const std::string& camera_frame,
                                            const std::string& body_frame) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  std::string frame = camera_frame;
  for (std::size_t depth = 0; depth <= transforms.size(); ++depth) {
    if (!body_frame.empty() && frame == body_frame) return T;
    const auto it = transforms.find(frame);
    if (it == transforms.end()) {
      if (body_frame.empty() && depth > 0) return T;  // the chain's root
      return std::nullopt;
    }
    T = it->second.T_parent_child * T;
    frame = it->second.parent_frame;
  }
  return std::nullopt;  // a cycle
}

}  // namespace intercept::ros
