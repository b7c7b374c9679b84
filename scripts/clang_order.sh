#!/usr/bin/env bash
# Builds the grid-ordering tests (tests/order_test.cpp and the library) with clang into
# build-clang/ (or $CIRCLECAL_CLANG_BUILD_DIR) and runs them: the ordering's random trials
# must not depend on the compiler (argument evaluation order, inlining, floating-point
# contraction). The tests need calib_circles, which is built too. Extra arguments go to the test binary, e.g. --gtest_filter='OrderGrid.Partial*'.
# ORDER_SEED=N in the environment runs the random trials on other data.
#   scripts/clang_order.sh [GTEST_ARGS...]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${CIRCLECAL_CLANG_BUILD_DIR:-$root/build-clang}
jobs=${CIRCLECAL_JOBS:-$(nproc)}
"$root/scripts/install_deps.sh" --extra
generator=()
command -v ninja >/dev/null 2>&1 && generator=(-G Ninja)
if [[ ! -f "$build/CMakeCache.txt" ]]; then
  CC=${CC:-clang} CXX=${CXX:-clang++} cmake -S "$root" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=Release \
    -DCIRCLECAL_TEST_GLOB=order_test.cpp -DCIRCLECAL_BUILD_BENCH=OFF
fi
cmake --build "$build" -j "$jobs" --target circlecal_tests
"$build/tests/circlecal_tests" --gtest_filter='OrderGrid.*' "$@"
