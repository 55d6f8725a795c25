#pragma once
// A point cloud as sensor_msgs/PointCloud2 lays it out, without ROS: the fields (name, byte
// offset, datatype, count), the point and row steps and the raw bytes. The ROS adapters (ROS 1:
// src/ros1/; a ROS 2 adapter would do the same) copy a message's fields into this form and point
// at its data; decode_cloud() turns it into the detector's ColoredCloud.
//
// Accepted layouts: FLOAT32 x, y, z (any offsets inside the point) and a packed colour field
// named `rgb` or `rgba` (4 bytes, FLOAT32 or UINT32 datatype, the PCL / RealSense convention:
// the 32-bit word 0xAARRGGBB stored little-endian, i.e. bytes b, g, r, a), any point_step
// (16 and 32 are the common ones), organised (height > 1) or not (height 1). Little-endian data
// only. Coordinates: the cloud's own frame (frame_id; the camera optical frame, x right, y
// down, z forward) [m]; NaN marks an invalid pixel of an organised cloud.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "intercept/detection/colored_point.hpp"

namespace intercept::ros {

/// sensor_msgs/PointField's datatype codes.
enum class FieldType : std::uint8_t {
  kInt8 = 1,
  kUint8 = 2,
  kInt16 = 3,
  kUint16 = 4,
  kInt32 = 5,
  kUint32 = 6,
  kFloat32 = 7,
  kFloat64 = 8
};

struct PointField {
  std::string name;
  std::uint32_t offset = 0;
  std::uint8_t datatype = 0;  ///< FieldType's code
  std::uint32_t count = 1;
};

/// One cloud message: its header, layout and a view of its bytes (owned by the caller).
struct PointCloudMessage {
  double t_stamp_s = 0.0;  ///< header.stamp [s]
  std::string frame_id;    ///< header.frame_id
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  std::uint32_t point_step = 0;
  std::uint32_t row_step = 0;
  bool is_bigendian = false;
  std::vector<PointField> fields;
  const std::uint8_t* data = nullptr;
  std::size_t data_size = 0;
};

/// Where x, y, z and the colour sit inside one point [bytes].
struct CloudLayout {
  std::uint32_t x = 0, y = 0, z = 0, color = 0;
  bool rgba = false;  ///< the colour field is named rgba (else rgb)
};

/// The layout of `message`'s fields, or empty with `error` set, e.g. "cloud has no rgb or rgba
/// field (fields: x, y, z, intensity)" or "field 'x' is FLOAT64, expected FLOAT32".
std::optional<CloudLayout> cloud_layout(const PointCloudMessage& message, std::string& error);

/// "x, y, z, rgb": the fields' names, for messages.
std::string field_names(const PointCloudMessage& message);

enum class DecodeStatus {
  kOk,
  kBadLayout,  ///< fields or steps unusable (cloud_layout's error)
  kBigEndian,  ///< is_bigendian data (not supported)
  kTruncated,  ///< fewer bytes than height x row_step, or a field beyond point_step
};
const char* to_string(DecodeStatus status);

/// Decodes `message` with `layout` into `out` (resized to width x height; reuses its memory, so
/// a caller keeping `out` between frames does not allocate in steady state). Never throws.
DecodeStatus decode_cloud(const PointCloudMessage& message, const CloudLayout& layout,
                          detection::ColoredCloud& out);

/// How encode_cloud lays out points: point_step 16 (x, y, z, rgb at 0, 4, 8, 12) or 32 (PCL's
/// PointXYZRGB: x, y, z at 0, 4, 8, colour at 16); the colour field named rgb or rgba;
/// organised (every pixel, NaN included) or unorganised (only the finite points, height 1).
struct CloudEncoding {
  std::uint32_t point_step = 32;
  bool rgba = false;
  bool organized = true;
};

/// `cloud` as a message's fields and bytes (into `bytes`, which `message.data` then views);
/// t_stamp_s and frame_id are the caller's. Throws intercept::Error for a point_step other than
/// 16 or 32.
void encode_cloud(const detection::ColoredCloud& cloud, const CloudEncoding& encoding,
                  std::vector<std::uint8_t>& bytes, PointCloudMessage& message);

}  // namespace intercept::ros
