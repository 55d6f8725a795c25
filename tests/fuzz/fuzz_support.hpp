#pragma once
// Shared pieces of the libFuzzer targets (tests/fuzz/fuzz_*.cpp): invariant
// checks that abort with a message (libFuzzer then saves the input as a
// crash), a byte reader that never runs past the input, a scratch file for
// the APIs that take paths, and the matrix checks every target applies to
// estimates and detections.

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <string_view>

#include <unistd.h>

namespace intercept::fuzz {

/// Aborts (a libFuzzer crash, input saved) with a message unless `ok`.
inline void check(bool ok, const char* what, const std::string& detail = {}) {
  if (ok) return;
  std::fprintf(stderr, "fuzz invariant violated: %s%s%s\n", what, detail.empty() ? "" : ": ",
               detail.c_str());
  std::abort();
}

/// Reads fixed-size values from the fuzz input; past its end every read gives zeros.
class ByteReader {
 public:
  ByteReader(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  bool empty() const { return pos_ >= size_; }
  std::size_t remaining() const { return empty() ? 0 : size_ - pos_; }
  std::uint8_t u8() {
    std::uint8_t v = 0;
    read(&v, 1);
    return v;
  }
  std::uint16_t u16() {
    std::uint16_t v = 0;
    read(&v, sizeof v);
    return v;
  }
  /// Any bit pattern: NaN, inf, subnormal, huge and negative values included.
  double raw_double() {
    double v = 0.0;
    read(&v, sizeof v);
    return v;
  }
  /// The rest of the input as text.
  std::string_view rest() {
    const std::string_view out =
        empty() ? std::string_view{}
                : std::string_view(reinterpret_cast<const char*>(data_ + pos_), size_ - pos_);
    pos_ = size_;
    return out;
  }

 private:
  void read(void* out, std::size_t n) {
    const std::size_t k = remaining() < n ? remaining() : n;
    if (k > 0) std::memcpy(out, data_ + pos_, k);
    pos_ += n;
  }
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

/// A per-process scratch file (the APIs that only take paths); rewritten for every input.
class ScratchFile {
 public:
  explicit ScratchFile(const std::string& suffix) {
    const char* dir = std::getenv("TMPDIR");
    path_ = std::string(dir && *dir ? dir : "/tmp") + "/intercept_fuzz_" +
            std::to_string(static_cast<long>(::getpid())) + "_" + suffix;
  }
  ~ScratchFile() { std::remove(path_.c_str()); }
  ScratchFile(const ScratchFile&) = delete;
  ScratchFile& operator=(const ScratchFile&) = delete;
  const std::string& path() const { return path_; }
  void write(std::string_view bytes) const {
    std::ofstream out(path_, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    check(static_cast<bool>(out), "cannot write the scratch file", path_);
  }

 private:
  std::string path_;
};

inline bool all_finite(const Eigen::MatrixXd& m) { return m.allFinite(); }

/// Symmetric within a relative tolerance of the largest entry.
inline bool symmetric(const Eigen::MatrixXd& m, double rel_tol = 1e-9) {
  if (m.rows() != m.cols()) return false;
  const double scale = m.cwiseAbs().maxCoeff();
  return (m - m.transpose()).cwiseAbs().maxCoeff() <= rel_tol * scale;
}

/// Positive definite: Cholesky (LLT) of the symmetric part succeeds.
inline bool positive_definite(const Eigen::MatrixXd& m) {
  const Eigen::MatrixXd sym = 0.5 * (m + m.transpose());
  Eigen::LLT<Eigen::MatrixXd> llt(sym);
  return llt.info() == Eigen::Success;
}

/// Positive semi-definite within a relative tolerance (LDLT pivots >= -tol * scale).
inline bool positive_semidefinite(const Eigen::MatrixXd& m, double rel_tol = 1e-9) {
  const Eigen::MatrixXd sym = 0.5 * (m + m.transpose());
  const double scale = sym.cwiseAbs().maxCoeff();
  if (scale == 0.0) return true;
  Eigen::LDLT<Eigen::MatrixXd> ldlt(sym);
  if (ldlt.info() != Eigen::Success) return false;
  return ldlt.vectorD().minCoeff() >= -rel_tol * scale;
}

/// Sends stdout (the commands' printf/cout output) to /dev/null: libFuzzer reports on stderr.
inline void silence_stdout() {
  std::FILE* null = std::freopen("/dev/null", "w", stdout);
  check(null != nullptr, "cannot redirect stdout to /dev/null");
}

/// Captures std::cerr (the CLI's error line) for its lifetime.
class CerrCapture {
 public:
  CerrCapture() : old_(std::cerr.rdbuf(text_.rdbuf())) {}
  ~CerrCapture() { std::cerr.rdbuf(old_); }
  CerrCapture(const CerrCapture&) = delete;
  CerrCapture& operator=(const CerrCapture&) = delete;
  std::string text() const { return text_.str(); }

 private:
  std::ostringstream text_;
  std::streambuf* old_;
};

/// The CLI's stderr contract (ARCHITECTURE.md): exit 0, 1 or 2; on 1 and 2 exactly one
/// line starting "error:", the last one (earlier lines may only be "note:" lines);
/// on 0 no "error:" line.
inline void check_cli_contract(int code, const std::string& err, const std::string& argv_text) {
  check(code == 0 || code == 1 || code == 2, "exit code not in {0, 1, 2}",
        std::to_string(code) + " for " + argv_text);
  std::istringstream lines(err);
  std::string line;
  int errors = 0;
  bool last_is_error = false;
  while (std::getline(lines, line)) {
    last_is_error = line.rfind("error:", 0) == 0;
    if (last_is_error) {
      ++errors;
    } else {
      check(line.rfind("note:", 0) == 0, "stderr line neither 'error:' nor 'note:'",
            "'" + line + "' for " + argv_text);
    }
  }
  if (code == 0) {
    check(errors == 0, "exit 0 with an error line", err + " for " + argv_text);
  } else {
    check(errors == 1 && last_is_error, "failure without exactly one final 'error:' line",
          "exit " + std::to_string(code) + ", stderr '" + err + "' for " + argv_text);
    check(!err.empty() && err.back() == '\n', "error line not terminated by a newline", err);
  }
}

}  // namespace intercept::fuzz
