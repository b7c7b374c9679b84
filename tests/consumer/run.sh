#!/usr/bin/env bash
# Installs the built library into a temporary prefix, then configures, builds and runs the
# consumer project (tests/consumer) against it: find_package(circlecal) as a user does it.
# Usage: run.sh BUILD_DIR [WORK_DIR]
set -euo pipefail
build=$1
here=$(cd "$(dirname "$0")" && pwd)
if [ $# -ge 2 ]; then
  work=$2
  mkdir -p "$work"
else
  work=$(mktemp -d)
  trap 'rm -rf "$work"' EXIT
fi
cmake --install "$build" --prefix "$work/prefix" > "$work/install.log"
generator=()
command -v ninja > /dev/null && generator=(-G Ninja)
cmake -S "$here" -B "$work/build" "${generator[@]}" -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$work/prefix" \
  > "$work/configure.log" || { cat "$work/configure.log"; exit 1; }
cmake --build "$work/build" -j2 > "$work/build.log" || { cat "$work/build.log"; exit 1; }
"$work/build/consumer"
