#!/usr/bin/env bash
# Runs every libFuzzer target for a bounded time and fails on any crash,
# invariant violation, leak, timeout or out-of-memory input.
#   scripts/fuzz.sh                               # each target 30 s
#   FUZZ_SECONDS=600 scripts/fuzz.sh              # each target 10 minutes
#   FUZZ_TARGETS="fuzz_cli_args" scripts/fuzz.sh  # only some targets
#   FUZZ_SKIP_BUILD=1 scripts/fuzz.sh             # use the tree as it is
#   FUZZ_SEED=1 scripts/fuzz.sh                   # libFuzzer's -seed (CI): the same mutations
#                                                 # every run; default a new seed each run
# Builds the targets in the sanitizer tree (scripts/sanitize.sh --build-only)
# if needed, builds the corpora (tests/fuzz/make_corpus.py: committed seeds plus
# the recorded tracks in ../shared/data/tracks), and runs FUZZ_JOBS targets at
# once (default: the number of cores). Corpora grow in build-asan/fuzz/corpus
# and are kept between runs; crashing inputs go to build-asan/fuzz/artifacts;
# logs to build-asan/fuzz/logs. Reproduce a crash with
#   build-asan/bin/<target> build-asan/fuzz/artifacts/<target>/crash-...
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BUILD_ASAN_DIR:-$root/build-asan}"
seconds="${FUZZ_SECONDS:-30}"
jobs="${FUZZ_JOBS:-$(nproc)}"
targets=(${FUZZ_TARGETS:-fuzz_track_reader fuzz_detection_config fuzz_pcd_detect fuzz_cli_args fuzz_estimator_stream})
shared="${INTERCEPT_SHARED_DIR:-$root/../shared}"

if [ "${FUZZ_SKIP_BUILD:-0}" != 1 ]; then
  BUILD_ASAN_DIR="$build" "$root/scripts/sanitize.sh" --build-only
fi
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:check_initialization_order=1:strict_init_order=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}"
if [ -x /usr/lib/llvm-14/bin/llvm-symbolizer ]; then
  export ASAN_SYMBOLIZER_PATH=/usr/lib/llvm-14/bin/llvm-symbolizer
fi

fuzz="$build/fuzz"
mkdir -p "$fuzz/corpus" "$fuzz/logs" "$fuzz/artifacts"
python3 "$root/tests/fuzz/make_corpus.py" --seeds "$root/tests/fuzz/seeds" --shared "$shared" \
  --out "$fuzz/corpus"

declare -A dict=(
  [fuzz_track_reader]=track.dict [fuzz_detection_config]=detection_config.dict
  [fuzz_pcd_detect]=pcd.dict [fuzz_cli_args]=cli.dict)

run_one() {
  local target="$1"
  local args=(-max_total_time="$seconds" -max_len=4096 -timeout=30 -rss_limit_mb=3072
              -print_final_stats=1 -artifact_prefix="$fuzz/artifacts/$target/")
  if [ -n "${FUZZ_SEED:-}" ]; then
    args+=(-seed="$FUZZ_SEED")
  fi
  if [ -n "${dict[$target]:-}" ]; then
    args+=(-dict="$root/tests/fuzz/dict/${dict[$target]}")
  fi
  mkdir -p "$fuzz/artifacts/$target"
  local rc=0
  "$build/bin/$target" "${args[@]}" "$fuzz/corpus/$target" >"$fuzz/logs/$target.log" 2>&1 || rc=$?
  echo "$rc" >"$fuzz/logs/$target.rc"
}

echo "fuzz: ${#targets[@]} targets, $seconds s each, $jobs at once"
status=0
for target in "${targets[@]}"; do
  [ -x "$build/bin/$target" ] || { echo "fuzz: $build/bin/$target missing"; exit 1; }
  rm -f "$fuzz/logs/$target.rc"
  run_one "$target" &
  while [ "$(jobs -rp | wc -l)" -ge "$jobs" ]; do sleep 1; done
done
wait
for target in "${targets[@]}"; do
  result=FAILED
  [ "$(cat "$fuzz/logs/$target.rc" 2>/dev/null)" = 0 ] && result=ok
  [ "$result" = ok ] || status=1
  log="$fuzz/logs/$target.log"
  runs="$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)"
  corpus="$(ls "$fuzz/corpus/$target" | wc -l)"
  printf 'fuzz: %-22s %-6s %10s executions, corpus %5s inputs (log %s)\n' \
    "$target" "$result" "${runs:-?}" "$corpus" "$log"
  if [ "$result" = FAILED ]; then
    grep -E '^(==[0-9]+==ERROR|fuzz invariant|SUMMARY|.*runtime error)' "$log" | head -5 || true
    tail -n 40 "$log"
  fi
done
exit "$status"
