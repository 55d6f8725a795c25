#pragma once
// Counts calls of the global operator new in this test binary (allocation_counter.cpp
// replaces it), so a test can check that a per-frame call does not allocate.

#include <cstddef>

namespace intercept::testing {

/// Number of global operator new calls so far.
std::size_t allocation_count();

}  // namespace intercept::testing
