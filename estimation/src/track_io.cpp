#include "intercept/estimation/track_io.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string_view>
#include <system_error>
#include <vector>

#include "intercept/prediction/error.hpp"

namespace intercept::estimation {
namespace {

constexpr const char* kAxisNames[3] = {"x", "y", "z"};
constexpr const char* kSigmaNames[3] = {"sx", "sy", "sz"};

std::string_view trim(std::string_view s, bool keep_tabs) {
  const auto blank = [keep_tabs](char c) { return c == ' ' || (!keep_tabs && c == '\t'); };
  while (!s.empty() && blank(s.front())) s.remove_prefix(1);
  while (!s.empty() && blank(s.back())) s.remove_suffix(1);
  return s;
}

bool is_blank(std::string_view s) {
  return std::all_of(s.begin(), s.end(), [](char c) { return c == ' ' || c == '\t'; });
}

// Splits into `fields` (views into `line`); ' ' means runs of blanks.
void split(std::string_view line, char delimiter, std::vector<std::string_view>& fields) {
  fields.clear();
  if (delimiter == ' ') {
    std::size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
      if (i >= line.size()) break;
      const std::size_t start = i;
      while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
      fields.push_back(line.substr(start, i - start));
    }
    return;
  }
  std::size_t start = 0;
  while (true) {
    const std::size_t end = line.find(delimiter, start);
    const std::string_view field =
        line.substr(start, end == std::string_view::npos ? std::string_view::npos : end - start);
    fields.push_back(trim(field, delimiter == '\t'));
    if (end == std::string_view::npos) break;
    start = end + 1;
  }
}

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// Strict: the whole field is one number (an optional leading '+' allowed).
bool parse_double(std::string_view field, double& value) {
  if (!field.empty() && field.front() == '+') field.remove_prefix(1);
  if (field.empty()) return false;
  const auto result = std::from_chars(field.data(), field.data() + field.size(), value);
  return result.ec == std::errc() && result.ptr == field.data() + field.size();
}

std::string format_double(double value) {
  std::array<char, 64> buffer{};
  const auto result = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
  return std::string(buffer.data(), result.ptr);
}

const char* delimiter_name(char delimiter) {
  switch (delimiter) {
    case ',':
      return "','";
    case ';':
      return "';'";
    case '\t':
      return "tab";
    case '|':
      return "'|'";
    default:
      return "spaces";
  }
}

// A delimiter-like character in `text` that is not the file's `delimiter`
// ('\0' if none): another of ',', ';', tab, or '|'. Tabs pad the fields of
// ',' and ';' files, so inside a whole row they count only with `tabs_count`.
char foreign_delimiter(std::string_view text, char delimiter, bool tabs_count = true) {
  for (const char c : {',', ';', '\t', '|'}) {
    if (c == delimiter || (delimiter == ' ' && c == '\t')) continue;
    if (c == '\t' && !tabs_count) continue;
    if (text.find(c) != std::string_view::npos) return c;
  }
  return '\0';
}

// " (the row holds ';' but the file's delimiter is ','; ...)" or empty.
std::string delimiter_hint(std::string_view text, char delimiter) {
  const char c = foreign_delimiter(text, delimiter, delimiter == '\t' || delimiter == ' ');
  if (c == '\0') return {};
  std::string hint = std::string(" (this holds ") + delimiter_name(c) +
                     " but the header's delimiter is " + delimiter_name(delimiter) +
                     ": one delimiter per file";
  if (c == ',') hint += "; numbers take a decimal point, not a comma";
  return hint + ")";
}

// Thrown inside a row and either rethrown as an Error or counted as skipped.
struct RowError {
  std::string what;
};

}  // namespace

// ---------------------------------------------------------------------------
UpAxis parse_up_axis(const std::string& text) {
  const std::string t = lower(text);
  if (t == "z") return UpAxis::kZ;
  if (t == "y") return UpAxis::kY;
  throw Error("up axis: expected 'z' or 'y', got '" + text + "'");
}

const char* to_string(UpAxis axis) { return axis == UpAxis::kY ? "y" : "z"; }

Eigen::Vector3d to_enu(const Eigen::Vector3d& p_file, UpAxis up) {
  if (up == UpAxis::kZ) return p_file;
  return {p_file.x(), -p_file.z(), p_file.y()};
}

// ---------------------------------------------------------------------------
bool Track::has_sigma() const {
  return !samples.empty() && std::all_of(samples.begin(), samples.end(), [](const TrackSample& s) {
    return s.sigma_m.has_value();
  });
}

double Track::median_period_s() const {
  if (samples.size() < 2) return 0.0;
  std::vector<double> dt;
  dt.reserve(samples.size() - 1);
  for (std::size_t i = 1; i < samples.size(); ++i)
    dt.push_back(samples[i].t_s - samples[i - 1].t_s);
  const std::size_t mid = dt.size() / 2;
  std::nth_element(dt.begin(), dt.begin() + static_cast<std::ptrdiff_t>(mid), dt.end());
  double median = dt[mid];
  if (dt.size() % 2 == 0) {
    const double lower_half =
        *std::max_element(dt.begin(), dt.begin() + static_cast<std::ptrdiff_t>(mid));
    median = 0.5 * (median + lower_half);
  }
  return median;
}

Measurement Track::measurement(std::size_t i, double default_sigma_m) const {
  const TrackSample& s = samples.at(i);
  Measurement m;
  m.t_s = s.t_s;
  m.p_world = s.p_world;
  const Eigen::Vector3d sigma = s.sigma_m ? *s.sigma_m : Eigen::Vector3d::Constant(default_sigma_m);
  m.R = sigma.cwiseAbs2().asDiagonal();
  return m;
}

std::vector<Measurement> Track::measurements(double default_sigma_m) const {
  std::vector<Measurement> out;
  out.reserve(samples.size());
  for (std::size_t i = 0; i < samples.size(); ++i) out.push_back(measurement(i, default_sigma_m));
  return out;
}

void Track::validate() const {
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const TrackSample& s = samples[i];
    std::ostringstream where;
    where << (source.empty() ? "track" : source) << ": sample " << i << ": ";
    if (!std::isfinite(s.t_s) || !s.p_world.allFinite()) {
      throw Error(where.str() + "time and position must be finite");
    }
    if (s.sigma_m && !(s.sigma_m->allFinite() && s.sigma_m->minCoeff() > 0.0)) {
      throw Error(where.str() + "sigma must be finite and > 0");
    }
    if (i > 0 && !(s.t_s > samples[i - 1].t_s)) {
      std::ostringstream msg;
      msg << where.str() << "time " << s.t_s << " is not after the previous sample's "
          << samples[i - 1].t_s;
      throw Error(msg.str());
    }
  }
}

// ---------------------------------------------------------------------------
TrackReader::TrackReader(std::istream& in, std::string source, const ReadOptions& options)
    : in_(in), source_(std::move(source)), options_(options) {
  if (!(std::isfinite(options_.time_scale) && options_.time_scale > 0.0)) {
    throw Error(source_ + ": time_scale (--time-scale) must be finite and > 0, got " +
                format_double(options_.time_scale));
  }
  std::string header;
  if (!read_line(header)) {
    line_number_ = std::max<std::size_t>(line_number_, 1);
    fail("empty file: expected a header line with the columns t,x,y,z");
  }
  std::string_view view(header);
  if (view.size() >= 3 && std::memcmp(view.data(), "\xEF\xBB\xBF", 3) == 0) view.remove_prefix(3);
  if (view.find(',') != std::string_view::npos) {
    delimiter_ = ',';
  } else if (view.find(';') != std::string_view::npos) {
    delimiter_ = ';';
  } else if (view.find('\t') != std::string_view::npos) {
    delimiter_ = '\t';
  } else {
    delimiter_ = ' ';
  }
  std::vector<std::string_view> fields;
  split(view, delimiter_, fields);
  field_count_ = fields.size();
  if (fields.size() == 1) {
    fail("header: one single column '" + std::string(fields[0]) +
         "': the delimiter is not one of ',', ';', tab or spaces (required columns: t,x,y,z)");
  }
  for (const std::string_view field : fields) {
    const char c = foreign_delimiter(field, delimiter_);
    if (c != '\0') {
      fail("header: column '" + std::string(field) + "' holds " + delimiter_name(c) +
           " but the header's delimiter is " + delimiter_name(delimiter_) +
           " (one delimiter per file: ',', ';', tab or spaces)");
    }
  }
  std::vector<std::string> names;
  for (std::size_t c = 0; c < fields.size(); ++c) {
    const std::string name = lower(fields[c]);
    if (!name.empty() && std::find(names.begin(), names.end(), name) != names.end()) {
      fail("header: duplicate column '" + name + "'");
    }
    names.push_back(name);
    const int column = static_cast<int>(c);
    if (name == "t" || name == "time" || name == "timestamp") {
      if (t_column_ >= 0) fail("header: more than one time column (t, time, timestamp)");
      t_column_ = column;
    }
    for (int a = 0; a < 3; ++a) {
      if (name == kAxisNames[a]) p_columns_[a] = column;
      if (name == kSigmaNames[a]) sigma_columns_[a] = column;
    }
  }
  std::string found;
  for (const std::string& name : names) found += (found.empty() ? "" : ", ") + name;
  const auto missing = [&](const std::string& what) {
    fail("header: missing column " + what +
         " (required: t (or time, timestamp), x, y, z; found: " + found + ")");
  };
  if (t_column_ < 0) missing("'t'");
  for (int a = 0; a < 3; ++a) {
    if (p_columns_[a] < 0) missing(std::string("'") + kAxisNames[a] + "'");
  }
  const int sigma_present = static_cast<int>(std::count_if(
      std::begin(sigma_columns_), std::end(sigma_columns_), [](int c) { return c >= 0; }));
  if (sigma_present != 0 && sigma_present != 3) {
    for (int a = 0; a < 3; ++a) {
      if (sigma_columns_[a] < 0) {
        fail(std::string("header: missing column '") + kSigmaNames[a] +
             "' (sx, sy, sz must be all present or all absent)");
      }
    }
  }
}

bool TrackReader::read_line(std::string& line) {
  while (std::getline(in_, line)) {
    ++line_number_;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (!is_blank(line)) return true;
  }
  if (in_.bad()) fail("read error");
  return false;
}

void TrackReader::fail(const std::string& what) const {
  std::ostringstream msg;
  msg << source_ << ":" << line_number_ << ": " << what;
  throw Error(msg.str());
}

void TrackReader::require_rows() const {
  if (stats_.rows_read > 0) return;
  std::ostringstream msg;
  if (stats_.rows_skipped == 0) {
    msg << source_ << ":1: header only: no data rows";
  } else {
    msg << stats_.first_skipped << " (no good data rows: all " << stats_.rows_skipped
        << " skipped)";
  }
  throw Error(msg.str());
}

std::optional<TrackSample> TrackReader::next() {
  std::vector<std::string_view>& fields = fields_;
  while (read_line(line_)) {
    try {
      split(line_, delimiter_, fields);
      if (fields.size() != field_count_) {
        std::ostringstream msg;
        msg << "expected " << field_count_ << " fields (as the header), got " << fields.size()
            << delimiter_hint(line_, delimiter_);
        throw RowError{msg.str()};
      }
      const auto number = [&](int column, const char* name) {
        const std::string_view field = fields[static_cast<std::size_t>(column)];
        double value = 0.0;
        if (!parse_double(field, value)) {
          throw RowError{std::string("column '") + name + "': expected a number, got '" +
                         std::string(field) + "'" + delimiter_hint(field, delimiter_)};
        }
        if (!std::isfinite(value)) {
          throw RowError{std::string("column '") + name + "': value must be finite, got '" +
                         std::string(field) + "'"};
        }
        return value;
      };
      TrackSample sample;
      sample.t_s = number(t_column_, "t");
      if (options_.time_scale != 1.0) {
        sample.t_s *= options_.time_scale;
        if (!std::isfinite(sample.t_s)) {
          throw RowError{"column 't': time times time_scale is not finite"};
        }
      }
      Eigen::Vector3d p;
      for (int a = 0; a < 3; ++a) p[a] = number(p_columns_[a], kAxisNames[a]);
      sample.p_world = to_enu(p, options_.up);
      if (has_sigma()) {
        Eigen::Vector3d sigma;
        for (int a = 0; a < 3; ++a) {
          sigma[a] = number(sigma_columns_[a], kSigmaNames[a]);
          if (!(sigma[a] > 0.0)) {
            throw RowError{std::string("column '") + kSigmaNames[a] +
                           "': sigma must be > 0, got '" +
                           std::string(fields[static_cast<std::size_t>(sigma_columns_[a])]) + "'"};
          }
        }
        sample.sigma_m =
            options_.up == UpAxis::kY ? Eigen::Vector3d(sigma.x(), sigma.z(), sigma.y()) : sigma;
      }
      if (last_t_ && !(sample.t_s > *last_t_)) {
        std::ostringstream msg;
        msg << "column 't': time " << format_double(sample.t_s)
            << (sample.t_s == *last_t_ ? " repeats" : " is before") << " the previous row's "
            << format_double(*last_t_) << " (time must be strictly increasing)";
        throw RowError{msg.str()};
      }
      last_t_ = sample.t_s;
      ++stats_.rows_read;
      return sample;
    } catch (const RowError& e) {
      if (!options_.skip_bad_rows) fail(e.what);
      if (stats_.rows_skipped == 0) {
        std::ostringstream msg;
        msg << source_ << ":" << line_number_ << ": " << e.what;
        stats_.first_skipped = msg.str();
      }
      ++stats_.rows_skipped;
    }
  }
  return std::nullopt;
}

// ---------------------------------------------------------------------------
Track read_track(std::istream& in, const std::string& source, const ReadOptions& options,
                 ReadStats* stats) {
  TrackReader reader(in, source, options);
  Track track;
  track.source = source;
  while (std::optional<TrackSample> sample = reader.next()) track.samples.push_back(*sample);
  if (stats) *stats = reader.stats();
  reader.require_rows();
  return track;
}

ReadStats scan_track(const std::string& path, const ReadOptions& options) {
  std::ifstream in(path);
  if (!in) {
    throw Error(path + ": cannot open the track file (" + std::strerror(errno) + ")");
  }
  TrackReader reader(in, path, options);
  while (reader.next()) {
  }
  reader.require_rows();
  return reader.stats();
}

Track read_track(const std::string& path, const ReadOptions& options, ReadStats* stats) {
  std::ifstream in(path);
  if (!in) {
    throw Error(path + ": cannot open the track file (" + std::strerror(errno) + ")");
  }
  return read_track(in, path, options, stats);
}

void write_track(std::ostream& out, const Track& track) {
  track.validate();
  const bool sigma = track.has_sigma();
  if (!sigma && std::any_of(track.samples.begin(), track.samples.end(),
                            [](const TrackSample& s) { return s.sigma_m.has_value(); })) {
    throw Error((track.source.empty() ? std::string("track") : track.source) +
                ": only some samples have a sigma; a track file needs all or none");
  }
  out << (sigma ? "t,x,y,z,sx,sy,sz\n" : "t,x,y,z\n");
  for (const TrackSample& s : track.samples) {
    out << format_double(s.t_s);
    for (int a = 0; a < 3; ++a) out << ',' << format_double(s.p_world[a]);
    if (sigma) {
      for (int a = 0; a < 3; ++a) out << ',' << format_double((*s.sigma_m)[a]);
    }
    out << '\n';
  }
  if (!out)
    throw Error((track.source.empty() ? std::string("track") : track.source) + ": writing failed");
}

void write_track(const std::string& path, const Track& track) {
  std::ofstream out(path);
  if (!out) throw Error(path + ": cannot open for writing (" + std::strerror(errno) + ")");
  write_track(out, track);
  out.flush();
  if (!out) throw Error(path + ": writing failed");
}

}  // namespace intercept::estimation
