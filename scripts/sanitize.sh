#!/usr/bin/env bash
# Builds intercept with clang, AddressSanitizer and UndefinedBehaviorSanitizer
# (every intercept target; -O2, line tables; UBSan skips third-party headers:
# cmake/sanitizer-ignorelist.txt) in build-asan/ and runs the whole test suite
# there (unit, integration, CLI, consumer, and the fuzz targets' short seed
# runs; not the notebooks and the campaign tests, which the normal suite executes, nor the benchmark
# and the Python package: an ASan-instrumented extension would need the ASan runtime preloaded
# into the interpreter).
# The same tree carries libFuzzer's coverage instrumentation and the fuzz
# executables, which scripts/fuzz.sh runs. About 10 min to build and 8 min
# to test on the 2-core machine.
#   scripts/sanitize.sh                 # deps, configure, build, ctest
#   scripts/sanitize.sh --build-only    # deps, configure, build (used by fuzz.sh)
#   scripts/sanitize.sh -R integration  # extra arguments go to ctest
# The tree is configured without the ROS module (-DINTERCEPT_WITH_ROS=OFF): CI's proof that the
# project configures, builds and passes without ROS (the normal suite builds and tests ros/).
# BUILD_ASAN_DIR overrides the tree (default build-asan beside this script's repo).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BUILD_ASAN_DIR:-$root/build-asan}"
build_only=0
if [ "${1:-}" = "--build-only" ]; then
  build_only=1
  shift
fi

"$root/scripts/deps.sh"

# clang 14 (Debian 12) for the tree; CC/CXX also reach the consumer test's own configure.
export CC=clang-14 CXX=clang++-14
# Report, then stop, at the first error of either sanitizer; leaks are errors too.
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:check_initialization_order=1:strict_init_order=1:detect_stack_use_after_return=1:strict_string_checks=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}"
if [ -x /usr/lib/llvm-14/bin/llvm-symbolizer ]; then
  export ASAN_SYMBOLIZER_PATH=/usr/lib/llvm-14/bin/llvm-symbolizer
fi

start=$(date +%s)
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Debug \
  -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 \
  "-DINTERCEPT_SANITIZE=address;undefined" -DINTERCEPT_BUILD_FUZZERS=ON -DINTERCEPT_BUILD_BENCH=OFF \
  -DINTERCEPT_WITH_PYTHON=OFF \
  -DINTERCEPT_WITH_ROS=OFF
cmake --build "$build" -j"$(nproc)"
echo "sanitize: build took $(( $(date +%s) - start )) s"
[ "$build_only" -eq 1 ] && exit 0

start=$(date +%s)
cd "$build"
# The notebooks (label notebook) are Python documents run by the normal suite; here only C++.
# The campaign tests (label campaign: thousands of episodes for statistics and pinned numbers)
# also run only in the normal suite; the code they drive is covered here by the unit tests.
# So do two statistical suites over recorded tracks and many rendered frames (ReplayPam.*,
# StereoDetector.*: about 2 min each here); the same code runs here under FlightLibrary.*,
# PenalisedSpline.* and StereoCamera.*.
# Three tests pin values printed from the Release build to the last bit (estimates
# without a learned prior equal those of the code before it): exact only under
# the Release build's flags, so they too run in the normal suite only.
ctest --output-on-failure -j"$(nproc)" --timeout 1800 -LE "notebook|campaign" \
  -E "^(ReplayPam|StereoDetector)\.|WithoutAPrior(TheFiltersGiveTheValuesPinned|TheEstimatesAreBitForBit)" "$@"
echo "sanitize: ctest took $(( $(date +%s) - start )) s"
