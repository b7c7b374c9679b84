# Sourced by scripts/mrcal_crosscheck.sh and scripts/mrcal_uncertainty_check.sh (argument:
# the build directory): our plain-model calibration of the demo set and mrcal's solve of
# the same points (our outliers skipped in its corners cache), in $tmp/ours and
# $tmp/mrcal_inliers; $tmp/corners_all.vnl holds every point. Exits 77 (skip) without mrcal.
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build}
app=$build/app/calib_circles
command -v mrcal-calibrate-cameras > /dev/null || { echo "mrcal-calibrate-cameras not found: skipped"; exit 77; }
# python3-mrcal lives in the system interpreter (a pyenv python3 may not see it).
py=/usr/bin/python3
[ -x "$py" ] || py=python3
"$py" -c 'import mrcal' 2> /dev/null || { echo "python3 mrcal module not found: skipped"; exit 77; }
[ -x "$app" ] || { echo "no $app (build first)"; exit 1; }

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cd "$root"  # image names in the cache are relative, as the glob given to mrcal

# mrcal models the projected centres: ours runs without its bias model here.
"$app" calibrate --config config/demo.yaml --bias none --out "$tmp/ours" > "$tmp/ours.log"
"$app" detect --grid symmetric:10x8 --format mrcal data/demo/view_*.png > "$tmp/corners_all.vnl" 2> "$tmp/detect.log"

# Mark our outliers in the cache: per image (by file name), the k-th row is point k.
"$py" - "$tmp/ours/report.json" "$tmp/corners_all.vnl" "$tmp/corners_inliers.vnl" << 'EOF'
import json, os, sys
report = json.load(open(sys.argv[1]))
paths = [os.path.basename(p) for p in report["image_paths"]]
drop = {(paths[o["view"]], o["point"]) for o in report["outliers"]}
count = {}
with open(sys.argv[2]) as src, open(sys.argv[3], "w") as dst:
    for line in src:
        if line.startswith("#"):
            dst.write(line)
            continue
        f = line.split()
        name = os.path.basename(f[0])
        k = count.get(name, 0)
        count[name] = k + 1
        if (name, k) in drop:
            f[3] = "-"
        dst.write(" ".join(f) + "\n")
print(f"{len(drop)} of {sum(count.values())} points rejected by ours are skipped by mrcal too")
EOF

run_mrcal() {  # corners-cache outdir
  mkdir -p "$2"
  mrcal-calibrate-cameras --corners-cache "$1" --lensmodel LENSMODEL_OPENCV5 --focal 800 \
    --object-spacing 0.025 --object-width-n 10 --object-height-n 8 \
    --skip-calobject-warp-solve --skip-regularization --skip-outlier-rejection \
    --outdir "$2" 'data/demo/view_*.png' > "$2/log" 2>&1 || { cat "$2/log"; exit 1; }
}
run_mrcal "$tmp/corners_inliers.vnl" "$tmp/mrcal_inliers"
