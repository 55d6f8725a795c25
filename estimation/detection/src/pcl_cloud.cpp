#include "intercept/detection/pcl_cloud.hpp"

#include "detector_core.hpp"

namespace intercept::detection {

Detection detect(Detector& detector, const pcl::PointCloud<pcl::PointXYZRGB>& cloud) {
  const bool consistent =
      static_cast<std::size_t>(cloud.width) * cloud.height == cloud.points.size();
  return DetectorCore::detect(detector, cloud.points.data(),
                              consistent ? cloud.width : cloud.points.size(),
                              consistent ? cloud.height : 1);
}

ColoredCloud from_pcl(const pcl::PointCloud<pcl::PointXYZRGB>& cloud) {
  ColoredCloud out;
  const bool consistent =
      static_cast<std::size_t>(cloud.width) * cloud.height == cloud.points.size();
  out.resize(consistent ? cloud.width : cloud.points.size(), consistent ? cloud.height : 1);
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    const pcl::PointXYZRGB& p = cloud.points[i];
    ColoredPoint& q = out.points[i];
    q.x = p.x;
    q.y = p.y;
    q.z = p.z;
    q.r = p.r;
    q.g = p.g;
    q.b = p.b;
    q.a = p.a;
  }
  return out;
}

pcl::PointCloud<pcl::PointXYZRGB> to_pcl(const ColoredCloud& cloud) {
  pcl::PointCloud<pcl::PointXYZRGB> out;
  out.points.resize(cloud.points.size());
  const bool consistent = cloud.width * cloud.height == cloud.points.size();
  out.width = static_cast<std::uint32_t>(consistent ? cloud.width : cloud.points.size());
  out.height = static_cast<std::uint32_t>(consistent ? cloud.height : 1);
  bool dense = true;
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    const ColoredPoint& p = cloud.points[i];
    pcl::PointXYZRGB& q = out.points[i];
    q.x = p.x;
    q.y = p.y;
    q.z = p.z;
    q.r = p.r;
    q.g = p.g;
    q.b = p.b;
    q.a = p.a;
    dense = dense && std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z);
  }
  out.is_dense = dense;
  return out;
}

}  // namespace intercept::detection
