#!/usr/bin/env bash
# Opens the report.html that `calibrate` writes in a real browser (headless Chromium):
#
#   scripts/report_html_check.sh [BUILD_DIR]      (default: build/)
#
# 1. `calib_circles calibrate --config config/demo.yaml --bias none --crossval` into a temp dir;
# 2. chromium --headless --dump-dom on file://.../report.html, offline (no network needed:
#    every image is a data: URI), with the console on stderr;
# 3. checks that the inline script found every <img> decoded (data-images-ok="N/N", N >= 6, the cross-validation map included),
#    that fx (to 6 decimals) and the RMS (4 decimals) from report.json are in the DOM, and
#    that the console logged no error. Exit 77 (skip) when chromium is not installed.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build}
app=$build/app/calib_circles
browser=$(command -v chromium || command -v chromium-browser || true)
[ -n "$browser" ] || { echo "chromium not found: skipped"; exit 77; }
[ -x "$app" ] || { echo "no $app (build first)"; exit 1; }
py=/usr/bin/python3
[ -x "$py" ] || py=python3

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$app" calibrate --config "$root/config/demo.yaml" --bias none --crossval --out "$tmp/out" > "$tmp/calibrate.log"
[ -f "$tmp/out/report.html" ] || { echo "no report.html written"; exit 1; }
# --virtual-time-budget lets the load event (and the inline script) run before the dump.
HOME=$tmp "$browser" --headless --disable-gpu --no-sandbox --no-first-run --user-data-dir="$tmp/profile" \
  --enable-logging=stderr --v=0 --virtual-time-budget=5000 --dump-dom "file://$tmp/out/report.html" \
  > "$tmp/dom.html" 2> "$tmp/console.log" || { cat "$tmp/console.log"; echo "chromium failed"; exit 1; }

"$py" - "$tmp/dom.html" "$tmp/out/report.json" "$tmp/console.log" << 'PYEOF'
import json, re, sys
dom = open(sys.argv[1]).read()
report = json.load(open(sys.argv[2]))
console = open(sys.argv[3]).read()
m = re.search(r'data-images-ok="(\d+)/(\d+)"', dom)
assert m, "the inline script did not run (no data-images-ok in the DOM)"
ok, total = int(m.group(1)), int(m.group(2))
print(f"images decoded: {ok} of {total}")
assert total >= 6 and ok == total, f"only {ok} of {total} images decoded"
fx = next(p["value"] for p in report["parameters"] if p["name"] == "fx")
rms = report["rms_reprojection_error_px"]
for text in (f"{fx:.6f}", f"{rms:.4f}"):
    assert text in dom, f"{text} (from report.json) not in the DOM"
print(f"fx {fx:.6f} and RMS {rms:.4f} px are in the DOM")
errors = [l for l in console.splitlines() if "CONSOLE" in l or "Uncaught" in l]
assert not errors, "console errors:\n" + "\n".join(errors)
assert "http://" not in dom and "https://" not in dom, "the report refers to the network"
print("no console errors, nothing fetched from the network")
PYEOF
