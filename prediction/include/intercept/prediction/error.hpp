#pragma once
// intercept::Error: the one exception type of the library.
//
// Thrown for bad input or configuration (at construction or when reading a
// file), never from the per-frame path, which reports a status instead. The
// message names what was wrong: the file and line, or the option and value.

#include <stdexcept>
#include <string>

namespace intercept {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

}  // namespace intercept
