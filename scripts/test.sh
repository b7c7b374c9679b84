#!/usr/bin/env bash
# The test command: installs dependencies, builds, and runs the whole GoogleTest suite
# under ctest. Exits non-zero on any failure.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${CIRCLECAL_BUILD_DIR:-$root/build}
"$root/scripts/build.sh"
ctest --test-dir "$build" --output-on-failure -j "$(nproc)"
