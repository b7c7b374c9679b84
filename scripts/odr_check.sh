#!/usr/bin/env bash
# Links calib_circles (the library's every part and the CLI) with GCC's link-time
# optimisation into build-odr/ (or $CIRCLECAL_ODR_BUILD_DIR), where the linker sees every
# translation unit's types at once and a One Definition Rule violation is an error: two
# different definitions of one name in two files (a class, an enum, an inline function)
# compile and link silently otherwise, and a program then runs one of them where the other
# was meant. Nothing is run; the product's own builds do not use LTO (it bought no speed,
# docs/profile.md).
#   scripts/odr_check.sh
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${CIRCLECAL_ODR_BUILD_DIR:-$root/build-odr}
jobs=${CIRCLECAL_JOBS:-$(nproc)}
"$root/scripts/install_deps.sh"
generator=()
command -v ninja >/dev/null 2>&1 && generator=(-G Ninja)
if [[ ! -f "$build/CMakeCache.txt" ]]; then
  cmake -S "$root" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=Release -DCIRCLECAL_BUILD_BENCH=OFF -DCIRCLECAL_BUILD_TESTS=OFF \
    -DCIRCLECAL_BUILD_PYTHON=OFF -DCMAKE_INTERPROCEDURAL_OPTIMIZATION=ON -DCMAKE_CXX_FLAGS="-Wodr" \
    -DCMAKE_EXE_LINKER_FLAGS="-Werror=odr -Wodr -flto=${jobs}"
fi
cmake --build "$build" -j "$jobs" --target calib_circles
echo "odr_check: calib_circles links with LTO and no ODR violation"
