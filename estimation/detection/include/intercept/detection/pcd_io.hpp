#pragma once
// PCD files (PCL's point cloud format) to and from ColoredCloud, through PCL's
// own reader and writer (pcl::PCDReader / pcl::PCDWriter), without PCL in
// this header. ASCII, binary and binary-compressed files are read; organized
// clouds keep their width x height. Coordinates as stored (the camera optical
// frame for depth-camera clouds) [m].

#include <string>

#include "intercept/detection/colored_point.hpp"

namespace intercept::detection {

enum class PcdFormat { kAscii, kBinary, kBinaryCompressed };

/// Reads fields x, y, z and rgb (or rgba). Throws intercept::Error naming the
/// file for a missing, unreadable, malformed or truncated file or one without
/// those fields. PCL's own console messages are silenced while reading.
ColoredCloud read_pcd(const std::string& path);

/// Writes x, y, z, rgb (ASCII with 9 significant digits: floats round-trip
/// exactly). Throws intercept::Error naming the file when it cannot be written.
void write_pcd(const std::string& path, const ColoredCloud& cloud,
               PcdFormat format = PcdFormat::kBinary);

}  // namespace intercept::detection
