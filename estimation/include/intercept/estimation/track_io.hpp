#pragma once
// Reading and writing track files (ARCHITECTURE.md, "Track files").
//
// Format: text, one header line, then one sample per line.
//   - Columns: t, x, y, z required (t may also be named `time` or
//     `timestamp`; names in any letter case); sx, sy, sz optional (all three
//     or none): per-axis standard deviation [m]. Other columns are ignored.
//   - Delimiter detected from the header: `,` if it has one, else `;`, else
//     tab, else runs of spaces. Fields may be padded with spaces. One
//     delimiter per file: a header name holding another delimiter (`t,x;y,z`)
//     or `|`, or a header that is one single field (`t|x|y|z`, `t:x:y:z`), is
//     an error saying so; a data row whose field count or number does not
//     parse and that holds another delimiter (or a decimal comma) says that
//     too, naming its line.
//   - Every data row has as many fields as the header; numbers are plain
//     decimal or exponent notation, finite; sigma > 0; time [s] strictly
//     increasing. Blank lines are ignored; CRLF line ends and a UTF-8 BOM are
//     accepted.
//   - Units: metres and seconds.
// Every problem throws intercept::Error "FILE:LINE: what (column 'x': 'text')".
// With ReadOptions::skip_bad_rows a bad data row (wrong field count, text in
// a number, non-finite value, bad sigma, time not after the previous kept
// row) is skipped and counted in ReadStats instead; a bad or missing header,
// an unreadable file and a file without any good row are still errors.
//
// Up axis. Positions are stored in the ENU world frame, z up. A y-up file
// (UpAxis::kY, `--up y`: x right, y up, z towards the viewer, as the seed
// paper's frame) is rotated by +90 deg about x on reading:
//   (x, y, z)_yup -> (x, -z, y)_enu,   R = [1 0 0; 0 0 -1; 0 1 0], det R = +1,
// so the file's up axis y becomes z and its z (towards the viewer) becomes
// -y. Sigmas are permuted the same way: (sx, sy, sz) -> (sx, sz, sy).
// write_track always writes z-up (ENU) files.
//
// Time units. ReadOptions::time_scale multiplies the time column. The reader
// does not judge the sample period; the segmentation does, before it segments
// (check_time_column in segmentation.hpp), so every command that splits tracks
// refuses a time column in the wrong unit.

#include <cstddef>
#include <istream>
#include <optional>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

#include "intercept/estimation/track.hpp"

namespace intercept::estimation {

enum class UpAxis { kZ, kY };

/// "z" or "y"; throws intercept::Error naming the text otherwise.
UpAxis parse_up_axis(const std::string& text);
const char* to_string(UpAxis axis);

/// The rotation into ENU z-up applied on reading (identity for kZ).
Eigen::Vector3d to_enu(const Eigen::Vector3d& p_file, UpAxis up);

struct ReadOptions {
  UpAxis up = UpAxis::kZ;
  bool skip_bad_rows = false;
  /// Multiplies the time column on reading (`--time-scale S`): 1e-3 for a file in
  /// milliseconds, 1e-9 for nanoseconds. Must be finite and > 0 (TrackReader throws
  /// intercept::Error naming time_scale otherwise). Times are checked (strictly
  /// increasing) after scaling.
  double time_scale = 1.0;
};

/// What reading found. first_skipped names the first skipped row's problem.
struct ReadStats {
  std::size_t rows_read = 0;     ///< data rows kept
  std::size_t rows_skipped = 0;  ///< bad data rows skipped (only with skip_bad_rows)
  std::string first_skipped;     ///< "FILE:LINE: ..." of the first skipped row, or empty
};

/// Streaming reader: parses the header on construction, then one sample per
/// next() call. Throws intercept::Error as described above.
class TrackReader {
 public:
  /// `source` names the stream in messages (a file name). The stream must
  /// outlive the reader.
  TrackReader(std::istream& in, std::string source, const ReadOptions& options = {});

  /// The next good sample, or nullopt at the end of the stream.
  std::optional<TrackSample> next();

  bool has_sigma() const { return sigma_columns_[0] >= 0; }
  const ReadStats& stats() const { return stats_; }
  /// Throws intercept::Error "FILE:1: header only: no data rows" (or naming
  /// the first skipped row when every row was skipped) unless next() has
  /// returned at least one sample. Call it at the end of the stream.
  void require_rows() const;
  const std::string& source() const { return source_; }

 private:
  bool read_line(std::string& line);
  [[noreturn]] void fail(const std::string& what) const;

  std::istream& in_;
  std::string source_;
  ReadOptions options_;
  char delimiter_ = ',';  // ' ' means runs of blanks
  std::size_t field_count_ = 0;
  int t_column_ = -1;
  int p_columns_[3] = {-1, -1, -1};
  int sigma_columns_[3] = {-1, -1, -1};
  std::size_t line_number_ = 0;
  std::optional<double> last_t_;
  ReadStats stats_;
  std::string line_;
  std::vector<std::string_view> fields_;
};

/// Reads a whole track; throws intercept::Error (also when it has no sample).
Track read_track(const std::string& path, const ReadOptions& options = {},
                 ReadStats* stats = nullptr);
Track read_track(std::istream& in, const std::string& source, const ReadOptions& options = {},
                 ReadStats* stats = nullptr);

/// Reads the whole file row by row without keeping the samples (memory O(1)):
/// the checks and errors of read_track, for a first pass over a file too long
/// to hold. Returns what reading found.
ReadStats scan_track(const std::string& path, const ReadOptions& options = {});

/// Writes `t,x,y,z` (plus `,sx,sy,sz` when every sample has a sigma) with
/// shortest round-trip number formatting. Throws intercept::Error if the
/// track does not validate, if only some samples have a sigma, or the file
/// cannot be written.
void write_track(std::ostream& out, const Track& track);
void write_track(const std::string& path, const Track& track);

}  // namespace intercept::estimation
