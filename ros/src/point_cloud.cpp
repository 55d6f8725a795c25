#include "intercept/ros/point_cloud.hpp"

#include <cmath>
#include <cstddef>
#include <cstring>

#include "intercept/prediction/error.hpp"

namespace intercept::ros {
namespace {

const char* type_name(std::uint8_t datatype) {
  switch (static_cast<FieldType>(datatype)) {
    case FieldType::kInt8:
      return "INT8";
    case FieldType::kUint8:
      return "UINT8";
    case FieldType::kInt16:
      return "INT16";
    case FieldType::kUint16:
      return "UINT16";
    case FieldType::kInt32:
      return "INT32";
    case FieldType::kUint32:
      return "UINT32";
    case FieldType::kFloat32:
      return "FLOAT32";
    case FieldType::kFloat64:
      return "FLOAT64";
  }
  return "unknown";
}

const PointField* find_field(const PointCloudMessage& message, const char* name) {
  for (const PointField& field : message.fields) {
    if (field.name == name) return &field;
  }
  return nullptr;
}

float read_float(const std::uint8_t* p) {
  float value;
  std::memcpy(&value, p, sizeof value);
  return value;
}

void write_float(std::uint8_t* p, float value) { std::memcpy(p, &value, sizeof value); }

}  // namespace

std::string field_names(const PointCloudMessage& message) {
  std::string names;
  for (const PointField& field : message.fields) {
    if (!names.empty()) names += ", ";
    names += field.name;
  }
  return names.empty() ? "none" : names;
}

std::optional<CloudLayout> cloud_layout(const PointCloudMessage& message, std::string& error) {
  CloudLayout layout;
  std::uint32_t* targets[3] = {&layout.x, &layout.y, &layout.z};
  const char* axes[3] = {"x", "y", "z"};
  for (int i = 0; i < 3; ++i) {
    const PointField* field = find_field(message, axes[i]);
    if (field == nullptr) {
      error = std::string("cloud has no '") + axes[i] + "' field (fields: " + field_names(message) +
              ")";
      return std::nullopt;
    }
    if (field->datatype != static_cast<std::uint8_t>(FieldType::kFloat32)) {
      error = std::string("field '") + axes[i] + "' is " + type_name(field->datatype) +
              ", expected FLOAT32";
      return std::nullopt;
    }
    *targets[i] = field->offset;
  }
  const PointField* color = find_field(message, "rgb");
  layout.rgba = color == nullptr;
  if (color == nullptr) color = find_field(message, "rgba");
  if (color == nullptr) {
    error = "cloud has no rgb or rgba field (fields: " + field_names(message) + ")";
    return std::nullopt;
  }
  if (color->datatype != static_cast<std::uint8_t>(FieldType::kFloat32) &&
      color->datatype != static_cast<std::uint8_t>(FieldType::kUint32) &&
      color->datatype != static_cast<std::uint8_t>(FieldType::kInt32)) {
    error = "field '" + color->name + "' is " + type_name(color->datatype) +
            ", expected a packed 4-byte colour (FLOAT32 or UINT32)";
    return std::nullopt;
  }
  layout.color = color->offset;
  for (std::uint32_t offset : {layout.x, layout.y, layout.z, layout.color}) {
    if (static_cast<std::uint64_t>(offset) + 4 > message.point_step) {
      error = "a field lies beyond point_step " + std::to_string(message.point_step);
      return std::nullopt;
    }
  }
  return layout;
}

const char* to_string(DecodeStatus status) {
  switch (status) {
    case DecodeStatus::kOk:
      return "ok";
    case DecodeStatus::kBadLayout:
      return "bad-layout";
    case DecodeStatus::kBigEndian:
      return "big-endian";
    case DecodeStatus::kTruncated:
      return "truncated";
  }
  return "unknown";
}

DecodeStatus decode_cloud(const PointCloudMessage& message, const CloudLayout& layout,
                          detection::ColoredCloud& out) {
  if (message.is_bigendian) return DecodeStatus::kBigEndian;
  for (std::uint32_t offset : {layout.x, layout.y, layout.z, layout.color}) {
    if (static_cast<std::uint64_t>(offset) + 4 > message.point_step)
      return DecodeStatus::kBadLayout;
  }
  const std::uint64_t width = message.width, height = message.height;
  const std::uint64_t row_step = message.row_step;
  if (row_step < width * message.point_step) return DecodeStatus::kTruncated;
  if (height > 0 && (height - 1) * row_step + width * message.point_step > message.data_size) {
    return DecodeStatus::kTruncated;
  }
  if (height > 0 && width > 0 && message.data == nullptr) return DecodeStatus::kTruncated;
  out.resize(static_cast<std::size_t>(width), static_cast<std::size_t>(height));
  detection::ColoredPoint* point = out.points.data();
  static_assert(
      offsetof(detection::ColoredPoint, y) == 4 && offsetof(detection::ColoredPoint, z) == 8 &&
          offsetof(detection::ColoredPoint, g) == offsetof(detection::ColoredPoint, b) + 1 &&
          offsetof(detection::ColoredPoint, r) == offsetof(detection::ColoredPoint, b) + 2 &&
          offsetof(detection::ColoredPoint, a) == offsetof(detection::ColoredPoint, b) + 3,
      "ColoredPoint: x, y, z and b, g, r, a contiguous");
  if (layout.y == layout.x + 4 && layout.z == layout.x + 8) {  // the usual x, y, z block
    for (std::uint64_t row = 0; row < height; ++row) {
      const std::uint8_t* p = message.data + row * row_step;
      for (std::uint64_t column = 0; column < width; ++column, p += message.point_step, ++point) {
        auto* bytes = reinterpret_cast<unsigned char*>(point);  // ColoredPoint is standard-layout
        std::memcpy(bytes + offsetof(detection::ColoredPoint, x), p + layout.x, 12);
        point->w_pad = 1.0f;
        std::memcpy(bytes + offsetof(detection::ColoredPoint, b), p + layout.color,
                    4);  // little-endian 0xAARRGGBB: b, g, r, a
        if (!layout.rgba) point->a = 255;
      }
    }
    return DecodeStatus::kOk;
  }
  for (std::uint64_t row = 0; row < height; ++row) {
    const std::uint8_t* p = message.data + row * row_step;
    for (std::uint64_t column = 0; column < width; ++column, p += message.point_step, ++point) {
      point->x = read_float(p + layout.x);
      point->y = read_float(p + layout.y);
      point->z = read_float(p + layout.z);
      point->w_pad = 1.0f;
      const std::uint8_t* c = p + layout.color;  // little-endian 0xAARRGGBB: b, g, r, a
      point->b = c[0];
      point->g = c[1];
      point->r = c[2];
      point->a = layout.rgba ? c[3] : 255;
    }
  }
  return DecodeStatus::kOk;
}

void encode_cloud(const detection::ColoredCloud& cloud, const CloudEncoding& encoding,
                  std::vector<std::uint8_t>& bytes, PointCloudMessage& message) {
  if (encoding.point_step != 16 && encoding.point_step != 32) {
    throw Error("encode_cloud: point_step must be 16 or 32, got " +
                std::to_string(encoding.point_step));
  }
  const std::uint32_t color_offset = encoding.point_step == 16 ? 12 : 16;
  const auto f32 = static_cast<std::uint8_t>(FieldType::kFloat32);
  message.fields = {{"x", 0, f32, 1},
                    {"y", 4, f32, 1},
                    {"z", 8, f32, 1},
                    {encoding.rgba ? "rgba" : "rgb", color_offset, f32, 1}};
  message.point_step = encoding.point_step;
  message.is_bigendian = false;
  std::size_t count = cloud.points.size();
  if (!encoding.organized) {
    count = 0;
    for (const detection::ColoredPoint& point : cloud.points) {
      if (std::isfinite(point.x) && std::isfinite(point.y) && std::isfinite(point.z)) count += 1;
    }
  }
  const bool organized = encoding.organized && cloud.width * cloud.height == cloud.points.size();
  message.width = static_cast<std::uint32_t>(organized ? cloud.width : count);
  message.height = static_cast<std::uint32_t>(organized ? cloud.height : 1);
  message.row_step = message.width * message.point_step;
  bytes.assign(count * encoding.point_step, 0);
  std::uint8_t* p = bytes.data();
  for (const detection::ColoredPoint& point : cloud.points) {
    const bool finite = std::isfinite(point.x) && std::isfinite(point.y) && std::isfinite(point.z);
    if (!encoding.organized && !finite) continue;
    write_float(p + 0, point.x);
    write_float(p + 4, point.y);
    write_float(p + 8, point.z);
    std::uint8_t* c = p + color_offset;
    c[0] = point.b;
    c[1] = point.g;
    c[2] = point.r;
    c[3] = encoding.rgba ? point.a : 0;
    p += encoding.point_step;
  }
  message.data = bytes.data();
  message.data_size = bytes.size();
}

}  // namespace intercept::ros
