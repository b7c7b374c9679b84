#!/usr/bin/env bash
# A rig's .cameramodel files in mrcal's own stereo tool: renders a small stereo rig
# (render rig), calibrates it (calibrate on its rig.yaml), then runs mrcal-stereo on one
# image pair with camera-left.cameramodel and camera-right.cameramodel and checks that
# mrcal's rectified pair has the true baseline (the distance between the rectified camera
# centres, from the extrinsics we wrote) within 0.5 mm, and that it wrote the rectified
# images and the disparity.
#   scripts/rig_mrcal_stereo_check.sh [BUILD_DIR]      (default: build/)
# Exit 77 (skip) when mrcal-stereo or python3-mrcal is missing.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build}
app="$build/app/calib_circles"
command -v mrcal-stereo >/dev/null 2>&1 || { echo "mrcal-stereo not installed: skipping"; exit 77; }
py=""
for candidate in python3 /usr/bin/python3; do
  if "$candidate" -c 'import mrcal' >/dev/null 2>&1; then py=$candidate; break; fi
done
[[ -n "$py" ]] || { echo "python3-mrcal not importable: skipping"; exit 77; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$app" render rig --out "$tmp/rig" --size 640x480 --views 8 --grid asymmetric:4x7 --spacing-m 0.015 --radius-m 0.005 \
  --baseline-m 0.1 --snr 40 >/dev/null
"$app" calibrate --config "$tmp/rig/rig.yaml" >/dev/null
cal="$tmp/rig/calib"
mkdir -p "$tmp/stereo"
mrcal-stereo --az-fov-deg 40 --el-fov-deg 30 --outdir "$tmp/stereo" --force \
  "$cal/camera-left.cameramodel" "$cal/camera-right.cameramodel" "$tmp/rig/left/left_03.png" "$tmp/rig/right/right_03.png" \
  >"$tmp/stereo.log" 2>&1 || { cat "$tmp/stereo.log"; exit 1; }
for f in left_03-rectified.png right_03-rectified.png left_03-disparity.png rectified0.cameramodel rectified1.cameramodel; do
  [[ -s "$tmp/stereo/$f" ]] || { echo "mrcal-stereo wrote no $f"; cat "$tmp/stereo.log"; exit 1; }
done
"$py" - "$tmp/stereo/rectified0.cameramodel" "$tmp/stereo/rectified1.cameramodel" "$tmp/rig/truth.json" << 'PY'
import json, sys
import numpy as np
import mrcal
r0, r1 = mrcal.cameramodel(sys.argv[1]), mrcal.cameramodel(sys.argv[2])
# Camera centres in the reference frame: -R^T t of each rt_cam_ref.
c0 = mrcal.transform_point_rt(r0.extrinsics_rt_toref(), np.zeros(3))
c1 = mrcal.transform_point_rt(r1.extrinsics_rt_toref(), np.zeros(3))
baseline = float(np.linalg.norm(c1 - c0))
truth = json.load(open(sys.argv[3]))
t = np.array(truth["cameras"][1]["cam_from_ref"]["translation_m"])
true_baseline = float(np.linalg.norm(t))
print(f"mrcal-stereo's rectified baseline {baseline:.6f} m, true {true_baseline:.6f} m, error {baseline - true_baseline:+.2e} m")
sys.exit(0 if abs(baseline - true_baseline) < 5e-4 else 1)
PY
