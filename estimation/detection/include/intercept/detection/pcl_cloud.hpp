#pragma once
// PCL entry points of the detection module: the only public header that
// includes PCL. Include it only in code that links PCL itself; the rest of
// the project uses detector.hpp (ColoredCloud) and pcd_io.hpp.
//
// pcl::PointXYZRGB and ColoredPoint share a layout, but no cloud is
// reinterpreted: detect() runs the Detector's templated per-frame path on the
// PCL points directly (no copy), and from_pcl / to_pcl copy field by field.
// Frames and units as in detector.hpp (camera optical frame, metres).

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "intercept/detection/colored_point.hpp"
#include "intercept/detection/detection.hpp"
#include "intercept/detection/detector.hpp"
#include "intercept/detection/pcd_io.hpp"

namespace intercept::detection {

/// Detector::detect on a PCL cloud (organized when height > 1). No copy, no allocation
/// in steady state, never throws.
Detection detect(Detector& detector, const pcl::PointCloud<pcl::PointXYZRGB>& cloud);

ColoredCloud from_pcl(const pcl::PointCloud<pcl::PointXYZRGB>& cloud);
pcl::PointCloud<pcl::PointXYZRGB> to_pcl(const ColoredCloud& cloud);

}  // namespace intercept::detection
