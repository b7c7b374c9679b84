#!/usr/bin/env bash
# Our projection uncertainty against mrcal's on the demo set (data/demo, opencv5):
#
#   scripts/mrcal_uncertainty_check.sh [BUILD_DIR]      (default: build/)
#
# The same points as scripts/mrcal_crosscheck.sh (ours with --bias none, our outliers
# skipped in mrcal's corners cache, mrcal-calibrate-cameras with LENSMODEL_OPENCV5, a flat
# board, no regularisation, no outlier rejection of its own). Then
# mrcal.projection_uncertainty(..., atinfinity=True, what='rms-stdev') on mrcal's solution,
# on the same pixel samples as ours (every 16 px; over the whole image and inside the convex
# hull of the observed dots, report.json's observed_region_px), against report.json's
# projection_uncertainty. Passes when both RMS figures agree within 10%; exit 77 (skip)
# when mrcal is not installed.
set -euo pipefail
source "$(dirname "$0")/mrcal_demo_solve.sh" "${1:-}"

"$py" - "$tmp/ours/report.json" "$tmp/mrcal_inliers/camera-0.cameramodel" << 'EOF'
import json, sys
import numpy as np
import mrcal
ours = json.load(open(sys.argv[1]))
model = mrcal.cameramodel(sys.argv[2])
u = ours["projection_uncertainty"]
assert u is not None and u["range_m"] is None, u
w, h = model.imagersize()
xs, ys = np.meshgrid(np.arange(0, w, 16.0), np.arange(0, h, 16.0))
q = np.stack((xs.ravel(), ys.ravel()), axis=-1)
hull = np.array(ours["observed_region_px"])
def inside(q):
    # the hull turns with positive cross products (projection_diff.hpp's convex_hull)
    ok = np.ones(len(q), dtype=bool)
    for a, b in zip(hull, np.roll(hull, -1, axis=0)):
        ok &= (b[0] - a[0]) * (q[:, 1] - a[1]) - (b[1] - a[1]) * (q[:, 0] - a[0]) >= -1e-9
    return ok
v = mrcal.unproject(q, *model.intrinsics())
good = np.all(np.isfinite(v), axis=-1)
s = mrcal.projection_uncertainty(v[good], model=model, atinfinity=True, what="rms-stdev")
rms_image = np.sqrt(np.mean(s ** 2))
obs = inside(q[good])
rms_obs = np.sqrt(np.mean(s[obs] ** 2))
ok = True
for name, m, o in (("observed region", rms_obs, u["rms_px_observed"]), ("whole image", rms_image, u["rms_px_image"])):
    rel = o / m - 1.0
    ok = ok and abs(rel) <= 0.10
    print(f"{name:>16}: mrcal rms-stdev {m:.5f} px, ours {o:.5f} px ({100 * rel:+.1f}%)")
print("PASS: within 10% of mrcal" if ok else "FAIL: more than 10% from mrcal's figure")
sys.exit(0 if ok else 1)
EOF
