#!/usr/bin/env bash
# Builds the whole test suite (library, calib_circles, tests) with AddressSanitizer and
# UndefinedBehaviorSanitizer into build-asan/ (or $CIRCLECAL_ASAN_BUILD_DIR) and runs it
# under ctest. Any sanitizer finding aborts the process (-fno-sanitize-recover=all), so it
# fails its test and this script. -O1 -g, asserts on (no NDEBUG).
#   scripts/sanitize.sh [extra CMake configure arguments]
# The compiler is gcc, as for scripts/test.sh, so that both suites see the same test data
# (several tests draw Vector2d(n(rng), n(rng)), whose argument order gcc and clang
# evaluate differently); CC=clang CXX=clang++ selects clang. The libFuzzer targets have
# their own clang build (scripts/fuzz.sh).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${CIRCLECAL_ASAN_BUILD_DIR:-$root/build-asan}
jobs=${CIRCLECAL_JOBS:-$(nproc)}
"$root/scripts/install_deps.sh"
generator=()
command -v ninja >/dev/null 2>&1 && generator=(-G Ninja)
if [[ ! -f "$build/CMakeCache.txt" ]]; then
  CC=${CC:-gcc} CXX=${CXX:-g++} cmake -S "$root" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g" "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O1 -g" \
    -DCIRCLECAL_SANITIZE=ON -DCIRCLECAL_BUILD_BENCH=OFF "$@"
else
  cmake -S "$root" -B "$build" "$@" >/dev/null
fi
start=$(date +%s)
cmake --build "$build" -j "$jobs"
built=$(date +%s)
# The first finding ends the process with a non-zero exit code. Leaks are findings too;
# scripts/lsan.supp lists those inside system libraries we do not own.
export ASAN_OPTIONS=${ASAN_OPTIONS:-halt_on_error=1:detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$root/scripts/lsan.supp}
# consumer_find_package builds a separate project against the installed library; linked
# without the sanitizer runtime it cannot use an instrumented libcirclecal.a. It checks
# packaging, not memory safety, and runs in the normal suite (scripts/test.sh).
ctest --test-dir "$build" --output-on-failure -j "$jobs" --timeout 1500 -E '^consumer_find_package$'
echo "sanitize: build $((built - start)) s, tests $(( $(date +%s) - built )) s"
