#!/usr/bin/env bash
# Builds the libFuzzer targets (tests/fuzz/) and the library they call with clang, ASan and
# UBSan into build-fuzz/ (or $CIRCLECAL_FUZZ_BUILD_DIR; only the library and the two
# targets are built) and runs each for SECONDS (default 60) on a copy of its seed
# corpus, then prints the executions per target. A crash, sanitizer report or leak fails
# the script; the input is left in the build dir as crash-* (add it to
# tests/fuzz/regressions/, which tests/fuzz_regressions_test.cpp replays).
#   scripts/fuzz.sh [SECONDS]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
seconds=${1:-60}
build=${CIRCLECAL_FUZZ_BUILD_DIR:-$root/build-fuzz}
jobs=${CIRCLECAL_JOBS:-$(nproc)}
"$root/scripts/install_deps.sh" --extra
generator=()
command -v ninja >/dev/null 2>&1 && generator=(-G Ninja)
if [[ ! -f "$build/CMakeCache.txt" ]]; then
  CC=${CC:-clang} CXX=${CXX:-clang++} cmake -S "$root" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g" "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O1 -g" \
    -DCIRCLECAL_SANITIZE=ON -DCIRCLECAL_FUZZ=ON -DCIRCLECAL_BUILD_TESTS=OFF -DCIRCLECAL_BUILD_BENCH=OFF \
    -DCIRCLECAL_BUILD_APP=OFF
elif ! grep -q "CIRCLECAL_FUZZ:BOOL=ON" "$build/CMakeCache.txt"; then
  echo "fuzz.sh: $build was configured without -DCIRCLECAL_FUZZ=ON; remove it or set CIRCLECAL_FUZZ_BUILD_DIR" >&2
  exit 2
fi
cmake --build "$build" -j "$jobs" --target fuzz_image fuzz_config
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
status=0
for target in image config; do
  corpus="$build/corpus_$target"
  mkdir -p "$corpus"
  cp -n "$root/tests/fuzz/corpus_$target"/* "$corpus/" 2>/dev/null || true
  cp -n "$root/tests/fuzz/regressions/$target"/* "$corpus/" 2>/dev/null || true
  log="$build/fuzz_$target.log"
  start=$(date +%s)
  # -rss_limit_mb: a run that allocates beyond this is a finding too. -timeout: one input
  # taking longer than 10 s is a finding (a hang).
  if ! (cd "$build" && "./tests/fuzz/fuzz_$target" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 \
          -max_len=65536 -print_final_stats=1 "$corpus" >"$log" 2>&1); then
    status=1
    echo "fuzz_$target: FAILED, see $log"
    grep -E "ERROR|SUMMARY|crash-|timeout-|leak-|oom-|invariant" "$log" | head -20 || true
  fi
  execs=$(grep -oE "stat::number_of_executed_units: *[0-9]+" "$log" | grep -oE "[0-9]+$" || echo "?")
  echo "fuzz_$target: $execs executions in $(( $(date +%s) - start )) s, corpus $(ls "$corpus" | wc -l) inputs"
done
exit $status
