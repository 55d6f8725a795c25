#pragma once
// A coloured 3-D point with the memory layout of pcl::PointXYZRGB, without PCL.
//
// The sim renders into these and detection reads them, so the per-frame path
// never needs PCL headers; intercept/detection/pcl_cloud.hpp accepts
// pcl::PointCloud<pcl::PointXYZRGB> directly. Coordinates are in the camera
// optical frame (x right, y down, z forward) [m]; an invalid pixel of an
// organized cloud has x = y = z = NaN (as PCL and the RealSense driver do).

#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

namespace intercept::detection {

struct alignas(16) ColoredPoint {
  float x = std::numeric_limits<float>::quiet_NaN();
  float y = std::numeric_limits<float>::quiet_NaN();
  float z = std::numeric_limits<float>::quiet_NaN();
  float w_pad = 1.0f;  ///< PCL's data[3]
  std::uint8_t b = 0;  ///< PCL's byte order inside the packed rgba word
  std::uint8_t g = 0;
  std::uint8_t r = 0;
  std::uint8_t a = 255;
  std::uint8_t pad[12] = {};
};
static_assert(sizeof(ColoredPoint) == 32, "ColoredPoint mirrors pcl::PointXYZRGB (32 bytes)");

/// An organized cloud (row-major, width x height, as a depth image) or an
/// unorganized one (height 1).
struct ColoredCloud {
  std::size_t width = 0;
  std::size_t height = 0;
  std::vector<ColoredPoint> points;

  bool organized() const { return height > 1; }
  void resize(std::size_t new_width, std::size_t new_height) {
    width = new_width;
    height = new_height;
    points.resize(new_width * new_height);
  }
};

}  // namespace intercept::detection
