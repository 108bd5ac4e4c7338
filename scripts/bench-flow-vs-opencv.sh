#!/usr/bin/env bash
# Times our Farnebäck (`gazestab flow`) against OpenCV's cv2.calcOpticalFlowFarneback on the
# same frames, with the paper's parameters (pyr_scale 0.5, levels 3, winsize 15, iterations 3,
# poly_n 5, poly_sigma 1.2, box window), at 640×480 and 320×240, and checks that the two
# fields agree. One run: creates a temporary virtualenv with opencv-python-headless (PyPI),
# builds the release binary, makes the frame pairs, prints medians and ratios.
#
# Usage: scripts/bench-flow-vs-opencv.sh            (ROUNDS=5 rounds of REPEAT=20 calls each)
#        REPEAT=50 ROUNDS=9 scripts/bench-flow-vs-opencv.sh
#        GAZESTAB_SIMD=avx2 scripts/bench-flow-vs-opencv.sh   (cap our SIMD level: portable|avx2)
set -euo pipefail

repo="$(cd "$(dirname "$0")/.." && pwd)"
repeat="${REPEAT:-20}"
work="$(mktemp -d "${TMPDIR:-/tmp}/bench-flow.XXXXXX")"
trap 'rm -rf "$work"' EXIT

echo "== virtualenv with opencv-python-headless in $work/venv"
python3 -m venv "$work/venv"
"$work/venv/bin/pip" install --quiet --disable-pip-version-check opencv-python-headless numpy

echo "== building gazestab (release)"
(cd "$repo" && cargo build --release --quiet --bin gazestab)
target="${CARGO_TARGET_DIR:-$repo/target}"
case "$target" in /*) ;; *) target="$repo/$target" ;; esac
bin="$target/release/gazestab"

echo "== frame pairs"
"$work/venv/bin/python" - "$repo/tests/data/farneback" "$work" <<'PY'
import os, sys, cv2, numpy as np
ref, out = sys.argv[1], sys.argv[2]
f0, f1 = (os.path.join(ref, f"trans_320x240_f{i}.png") for i in (0, 1))
if os.path.exists(f0) and os.path.exists(f1):
    a, b = (cv2.imread(f, cv2.IMREAD_GRAYSCALE) for f in (f0, f1))
    src = "reference trans pair (shift 1.7, -0.8 px)"
else:
    # Textured frames shifted by (1.7, -0.8) px when the reference data is absent.
    y, x = np.mgrid[0:240, 0:320].astype(np.float64)
    tex = lambda dx, dy: np.round(128 + 80 * (np.sin((x - dx) * 0.21) * np.cos((y - dy) * 0.17)
                                              + 0.5 * np.sin(((x - dx) + 2 * (y - dy)) * 0.07))).astype(np.uint8)
    a, b = tex(0, 0), tex(1.7, -0.8)
    src = "synthetic texture (shift 1.7, -0.8 px)"
for (w, h) in [(640, 480), (320, 240)]:
    for i, img in enumerate((a, b)):
        img = img if img.shape == (h, w) else cv2.resize(img, (w, h), interpolation=cv2.INTER_LINEAR)
        cv2.imwrite(os.path.join(out, f"f{i}_{w}x{h}.png"), img)
print(f"frames from the {src}, 640x480 by 2x bilinear enlargement")
PY

rounds="${ROUNDS:-5}"
echo "== timing: $rounds rounds, each ours then OpenCV, median of $repeat calls each (ours over $((repeat + 1)), the first of which sizes the workspace)"
echo "   (alternating rounds expose both to the same machine load; the ratio is the median of the rounds' ratios)"
printf '%-9s %12s %12s %8s %12s %14s %14s %8s\n' size ours_ms opencv_ms ratio ratio_range mean_diff_px max_diff_px simd
for size in 640x480 320x240; do
  p="$work/f0_$size.png"; n="$work/f1_$size.png"
  : > "$work/ours_$size.txt"
  "$work/venv/bin/python" - "$p" "$n" "$repeat" "$work/ours_$size.flo" "$size" "$rounds" "$bin" <<'PY'
import json, subprocess, sys, time, cv2, numpy as np
p, n, repeat, flo, size, rounds, binary = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4], sys.argv[5], int(sys.argv[6]), sys.argv[7]
a, b = (cv2.imread(f, cv2.IMREAD_GRAYSCALE) for f in (p, n))
args = (None, 0.5, 3, 15, 3, 5, 1.2, 0)
ref = cv2.calcOpticalFlowFarneback(a, b, *args)
ours_r, cv_r = [], []
for _ in range(rounds):
    out = subprocess.run([binary, "flow", p, n, "--repeat", str(repeat + 1), "--json", "--out", flo],
                         check=True, capture_output=True, text=True).stdout
    j = json.loads(out)
    ours_r.append(j["elapsed_ms"])
    simd = j.get("simd", "?")
    ts = []
    for _ in range(repeat):
        t = time.perf_counter(); cv2.calcOpticalFlowFarneback(a, b, *args); ts.append(time.perf_counter() - t)
    cv_r.append(float(np.median(ts)) * 1e3)
ratios = [c / o for c, o in zip(cv_r, ours_r)]
raw = np.fromfile(flo, dtype="<f4")
w, h = raw[1:3].view("<i4")
ours = raw[3:].reshape(h, w, 2)
d = np.abs(ours.astype(np.float64) - ref)
rng = f"{min(ratios):.1f}-{max(ratios):.1f}"
print(f"{size:<9} {np.median(ours_r):12.2f} {np.median(cv_r):12.2f} {np.median(ratios):7.2f}x {rng:>12} {d.mean():14.2e} {d.max():14.2e} {simd:>8}")
PY
done
echo "(ours_ms, opencv_ms: medians over the rounds; ratio = OpenCV time / our time; OpenCV $("$work/venv/bin/python" -c 'import cv2; print(cv2.__version__)'), $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg))"
