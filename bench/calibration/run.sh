#!/usr/bin/env bash
# Stereo calibration side by side with OpenCV 4.10 (opencv-python-headless), in one run: OpenCV's 13 real pairs with
# corners given (OpenCV 4.10's own), all parameters free, initialisation included, one thread each.
# Prints both medians, both RMS values and the ratio of medians (OpenCV / lusar).
#   bash bench/calibration/run.sh            (LUSAR_DATA defaults to ../shared/data beside the repository)
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
data="${LUSAR_DATA:-$root/../shared/data}"
ref="$data/opencv-stereo/opencv-4.10-reference"
venv="$root/target/venv"
if [ ! -x "$venv/bin/python" ]; then python3 -m venv "$venv"; fi
"$venv/bin/python" -c "import cv2, numpy" 2>/dev/null || "$venv/bin/pip" install -q opencv-python-headless==4.10.0.84 numpy
cd "$root"
out="$(LUSAR_DATA="$data" cargo bench -q -p lusar-camera --bench stereo_calibration -- --noplot 2>&1)"
echo "$out" | grep -E "lusar stereo|time:" || true
est="$root/target/criterion/stereo_calibration_13_pairs_all_free/new/estimates.json"
ours_ms="$("$venv/bin/python" -c "import json,sys; print(json.load(open(sys.argv[1]))['median']['point_estimate']/1e6)" "$est")"
cv="$("$venv/bin/python" "$root/bench/calibration/compare_opencv.py" --ref "$ref")"
echo "$cv"
cv_ms="$(echo "$cv" | awk '/opencv_median_ms/ {print $2}')"
ours_rms="$(echo "$out" | sed -n 's/.*rms \([0-9.]*\) px.*/\1/p' | head -1)"
echo "lusar_median_ms $ours_ms"
echo "lusar_rms $ours_rms"
"$venv/bin/python" -c "import sys; print(f'ratio_of_medians (opencv / lusar) {float(sys.argv[1]) / float(sys.argv[2]):.2f}')" "$cv_ms" "$ours_ms"
