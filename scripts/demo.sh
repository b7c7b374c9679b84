#!/usr/bin/env bash
# The main job on the bundled demo data: installs dependencies, builds, locates every dot
# of the rendered demo set in data/demo/ against the renderer's truth (data/demo/truth.json),
# then calibrates the camera from it (config/demo.yaml) and compares with the true camera.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${CIRCLECAL_BUILD_DIR:-$root/build}
"$root/scripts/build.sh"
out=${CIRCLECAL_DEMO_OUT:-$root/out/demo}
mkdir -p "$out"
"$build/app/calib_circles" locate --truth "$root/data/demo/truth.json" "$root"/data/demo/*.png > "$out/locate.vnl"
echo "located $(grep -vc '^#' "$out/locate.vnl") dots in $(ls "$root"/data/demo/*.png | wc -l) images -> $out/locate.vnl"
"$build/app/calib_circles" calibrate --config "$root/config/demo.yaml" --out "$out"
