#!/usr/bin/env bash
# Cross-check of our calibration against mrcal's on the demo set (data/demo, opencv5).
#
#   scripts/mrcal_crosscheck.sh [BUILD_DIR]      (default: build/)
#
# 1. `calib_circles calibrate --config config/demo.yaml --bias none` (ours, with the plain
#    projected-centre model that mrcal also uses; its outlier rounds drop some points).
# 2. `calib_circles detect --format mrcal` writes mrcal's corners cache of the same centres;
#    the points our calibration rejected get level "-" (mrcal: "skip this point"), so both
#    solvers see exactly the same observations.
# 3. mrcal-calibrate-cameras with LENSMODEL_OPENCV5 (same parameters and order as ours,
#    docs/conventions.md), a flat board (--skip-calobject-warp-solve), no regularisation and
#    no outlier rejection of its own. mrcal's board is object-width-n points per row,
#    row-major, point (i, j) at (j, i) * spacing: the same layout and order as our
#    symmetric grid, so the cache rows map one to one.
# 4. Compares the intrinsics: |ours - mrcal| <= 2 sigma_ours for every parameter, else exit 1.
#    Also prints (not checked) mrcal on all points against ours, to show what the outlier
#    rounds move. Exit 77 (skip) when mrcal-calibrate-cameras or python3-mrcal is missing.
set -euo pipefail
source "$(dirname "$0")/mrcal_demo_solve.sh" "${1:-}"
run_mrcal "$tmp/corners_all.vnl" "$tmp/mrcal_all"

"$py" - "$tmp/ours/report.json" "$tmp/mrcal_inliers/camera-0.cameramodel" "$tmp/mrcal_all/camera-0.cameramodel" \
  data/demo/truth.json << 'EOF'
import json, sys
import mrcal
ours = json.load(open(sys.argv[1]))
assert ours["model"] == "opencv5", ours["model"]
same = mrcal.cameramodel(sys.argv[2])
allp = mrcal.cameramodel(sys.argv[3])
truth = json.load(open(sys.argv[4]))["camera"]["params"]
assert same.intrinsics()[0] == "LENSMODEL_OPENCV5"
print(f"ours: RMS {ours['rms_reprojection_error_px']:.5f} px, {len(ours['outliers'])} outliers")
print(f"{'param':>5} {'ours':>14} {'sigma':>10} {'mrcal same pts':>14} {'diff/sigma':>10} "
      f"{'mrcal all pts':>14} {'diff/sigma':>10} {'truth':>10}")
ok = True
for p, m1, m2, t in zip(ours["parameters"], same.intrinsics()[1], allp.intrinsics()[1], truth):
    z1 = (p["value"] - m1) / p["sigma"]
    z2 = (p["value"] - m2) / p["sigma"]
    ok = ok and abs(z1) <= 2.0
    print(f"{p['name']:>5} {p['value']:14.8g} {p['sigma']:10.3g} {m1:14.8g} {z1:+10.4f} {m2:14.8g} {z2:+10.3f} {t:10.6g}")
print("PASS: |ours - mrcal| <= 2 sigma for every parameter (same points)" if ok else
      "FAIL: ours and mrcal differ by more than 2 sigma")
sys.exit(0 if ok else 1)
EOF
