#include "intercept/detection/pcd_io.hpp"

#include <pcl/PCLPointCloud2.h>
#include <pcl/common/io.h>
#include <pcl/console/print.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "intercept/detection/pcl_cloud.hpp"
#include "intercept/prediction/error.hpp"

namespace intercept::detection {
namespace {

// Silences PCL's console while reading or writing (its messages would precede
// our one-line error); restores the previous level.
class QuietPcl {
 public:
  QuietPcl() : level_(pcl::console::getVerbosityLevel()) {
    pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
  }
  ~QuietPcl() { pcl::console::setVerbosityLevel(level_); }
  QuietPcl(const QuietPcl&) = delete;
  QuietPcl& operator=(const QuietPcl&) = delete;

 private:
  pcl::console::VERBOSITY_LEVEL level_;
};

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw Error(path + ": " + what);
}

bool has_field(const pcl::PCLPointCloud2& blob, const char* name) {
  for (const auto& field : blob.fields) {
    if (field.name == name) return true;
  }
  return false;
}

// PCL's readHeader allocates POINTS (or WIDTH x HEIGHT) x point size bytes before it looks at
// the data, so a tiny file claiming 4e9 points would allocate gigabytes (found by fuzzing).
// Refuse a header whose points could not fit in the file: binary data holds point_step bytes a
// point, ASCII at least 2 bytes a value, LZF (binary_compressed) expands at most ~88 times.
// Like PCL, keys match by prefix and are read on every line (PCL reads on past DATA); the
// largest claim counts.
void check_header_size(const std::string& path, std::uintmax_t file_bytes) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  double width = 1.0, height = 1.0, points = 0.0, step = 0.0;
  std::vector<double> sizes, counts;
  std::size_t fields = 0;
  const auto first = [](const std::vector<double>& v) { return v.empty() ? 0.0 : v[0]; };
  while (std::getline(in, line)) {
    std::istringstream words(line);
    std::string key;
    words >> key;
    std::vector<double> values;
    for (double v = 0.0; words >> v;) values.push_back(v);
    if (key.rfind("WIDTH", 0) == 0) width = std::max(width, first(values));
    if (key.rfind("HEIGHT", 0) == 0) height = std::max(height, first(values));
    if (key.rfind("POINTS", 0) == 0) points = std::max(points, first(values));
    if (key.rfind("FIELDS", 0) == 0) {
      std::istringstream names(line.substr(key.size()));
      fields = 0;
      for (std::string name; names >> name;) ++fields;
    }
    if (key.rfind("SIZE", 0) == 0) sizes = values;
    if (key.rfind("COUNT", 0) == 0) counts = values;
    // PCL trusts these (a COUNT of 0 or a SIZE of 3 corrupts its heap): byte sizes 1, 2, 4, 8 and
    // counts >= 1 only, one per field.
    for (const std::vector<double>* list : {&sizes, &counts}) {
      for (const double v : *list) {
        const bool is_size = list == &sizes;
        const bool ok = is_size ? (v == 1.0 || v == 2.0 || v == 4.0 || v == 8.0)
                                : (v >= 1.0 && v == std::floor(v) && v <= 1e6);
        if (!ok) {
          std::ostringstream msg;
          msg << "header: " << (is_size ? "SIZE" : "COUNT") << " " << v
              << (is_size ? " is not 1, 2, 4 or 8 bytes" : " is not a count >= 1");
          fail(path, msg.str());
        }
      }
      if (fields > 0 && !list->empty() && list->size() != fields) {
        std::ostringstream msg;
        msg << "header: " << list->size() << " " << (list == &sizes ? "SIZE" : "COUNT")
            << " values for " << fields << " FIELDS";
        fail(path, msg.str());
      }
    }
    double line_step = 0.0;
    for (std::size_t i = 0; i < sizes.size(); ++i) {
      line_step += sizes[i] * (i < counts.size() ? counts[i] : 1.0);
    }
    step = std::max(step, line_step);
  }
  const double claimed_points = std::max(points, width * height);
  const double claimed = claimed_points * std::max(step, 1.0);
  if (!(claimed <= 128.0 * static_cast<double>(file_bytes) + 65536.0)) {
    std::ostringstream msg;
    msg << "header claims " << claimed_points << " points (" << claimed
        << " bytes), more than the file's " << file_bytes << " bytes can hold";
    fail(path, msg.str());
  }
}

// PCL's readers write, and fromPCLPointCloud2 copies, each field with its type's size at its
// offset, trusting both: a field the header gave fewer bytes than its type (SIZE 1 with no TYPE
// line) wrote past the point in readBodyASCII and read past it in the copy (heap overflows found
// by fuzz_pcd_detect). Checked on readHeader's fields, before PCL reads any data.
void check_fields_fit(const std::string& path, const pcl::PCLPointCloud2& header) {
  for (const pcl::PCLPointField& field : header.fields) {
    const std::size_t bytes = static_cast<std::size_t>(pcl::getFieldSize(field.datatype)) *
                              std::max<std::size_t>(field.count, 1);
    if (bytes == 0 || static_cast<std::size_t>(field.offset) + bytes > header.point_step) {
      std::ostringstream msg;
      msg << "header: field '" << field.name << "' (" << bytes << " bytes at offset "
          << field.offset << ") does not fit the point's " << header.point_step
          << " bytes (SIZE and TYPE disagree?)";
      fail(path, msg.str());
    }
  }
}

// readHeader sizes the data buffer when it reads POINTS, with the point size known then, and
// PCL's readers fill it with the final layout. A FIELDS, SIZE or COUNT line after POINTS (PCL
// reads on past DATA) grows the point but not the buffer: readBodyASCII wrote past it (heap
// overflow found by fuzz_pcd_detect). Refuse a buffer that does not match the final layout.
void check_buffer_matches_layout(const std::string& path, const pcl::PCLPointCloud2& header) {
  const std::size_t points = static_cast<std::size_t>(header.width) * header.height;
  const std::size_t needed = points * header.point_step;
  if (header.data.size() != needed) {
    std::ostringstream msg;
    msg << "header: POINTS gave " << header.data.size() << " bytes, but " << points
        << " points of the final layout (" << header.point_step << " bytes each) need " << needed
        << " (a FIELDS, SIZE or COUNT line after POINTS?)";
    fail(path, msg.str());
  }
}

}  // namespace

ColoredCloud read_pcd(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) fail(path, "no such file");
  check_header_size(path, std::filesystem::file_size(path, ec));
  const QuietPcl quiet;
  pcl::PCDReader reader;
  pcl::PCLPointCloud2 blob;
  Eigen::Vector4f origin;
  Eigen::Quaternionf orientation;
  int version = 0;
  // PCL 1.13's read() crashes on a file without fields (readHeader accepts any text), so the
  // header is checked first.
  int data_type = 0;
  unsigned int data_index = 0;
  int status = -1;
  try {
    status = reader.readHeader(path, blob, origin, orientation, version, data_type, data_index);
  } catch (const std::exception& e) {
    fail(path, std::string("not a readable PCD file: ") + e.what());
  }
  if (status < 0 || blob.fields.empty() || data_index == 0) {
    fail(path, "not a PCD file (no valid header with FIELDS and DATA)");
  }
  for (const char* name : {"x", "y", "z"}) {
    if (!has_field(blob, name)) fail(path, std::string("no '") + name + "' field");
  }
  if (!has_field(blob, "rgb") && !has_field(blob, "rgba")) fail(path, "no 'rgb' or 'rgba' field");
  if (static_cast<std::size_t>(blob.width) * blob.height == 0) return {};
  check_fields_fit(path, blob);
  check_buffer_matches_layout(path, blob);
  try {
    status = reader.read(path, blob, origin, orientation, version);
  } catch (const std::exception& e) {
    fail(path, std::string("not a readable PCD file: ") + e.what());
  }
  if (status < 0) fail(path, "not a readable PCD file (bad header, or truncated data)");
  const std::size_t expected = static_cast<std::size_t>(blob.width) * blob.height;
  if (blob.point_step == 0 || blob.data.size() < expected * blob.point_step) {
    std::ostringstream msg;
    msg << "truncated PCD data: " << blob.data.size() / std::max<std::size_t>(blob.point_step, 1)
        << " of " << expected << " points";
    fail(path, msg.str());
  }
  // PCD data is packed; PCL's readers fill it at point_step, but readHeader sets row_step at
  // the WIDTH line, from the point size known then. fromPCLPointCloud2 walks rows by row_step,
  // so a stale one (a COUNT line before WIDTH, then FIELDS again) read past the data
  // (heap overflow found by fuzz_pcd_detect).
  blob.row_step = blob.point_step * blob.width;
  pcl::PointCloud<pcl::PointXYZRGB> cloud;
  pcl::fromPCLPointCloud2(blob, cloud);
  return from_pcl(cloud);
}

void write_pcd(const std::string& path, const ColoredCloud& cloud, PcdFormat format) {
  const pcl::PointCloud<pcl::PointXYZRGB> pcl_cloud = to_pcl(cloud);
  const QuietPcl quiet;
  pcl::PCDWriter writer;
  int status = 0;
  try {
    switch (format) {
      case PcdFormat::kAscii:
        status = writer.writeASCII(path, pcl_cloud, 9);
        break;
      case PcdFormat::kBinary:
        status = writer.writeBinary(path, pcl_cloud);
        break;
      case PcdFormat::kBinaryCompressed:
        status = writer.writeBinaryCompressed(path, pcl_cloud);
        break;
    }
  } catch (const std::exception& e) {
    fail(path, std::string("cannot write PCD: ") + e.what());
  }
  if (status != 0) fail(path, "cannot write PCD");
}

}  // namespace intercept::detection
