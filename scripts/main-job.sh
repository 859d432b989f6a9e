#!/usr/bin/env bash
# The main job, until `lusar experiment paper` exists: triangulate every corner of OpenCV's real stereo sample (13
# pairs, 9x6 board, strong barrel distortion) through OpenCV 4.10's stereo calibration, with covariances, and report
# the reprojection error and the spacing of neighbouring corners (1 square when the calibration and triangulation are
# right). Extra arguments are passed to `lusar triangulate` (e.g. --json, -o points.json, --method linear).
set -euo pipefail
cd "$(dirname "$0")/.."
DATA="${LUSAR_DATA:-../shared/data}"
REF="$DATA/opencv-stereo/opencv-4.10-reference"
if [ ! -d "$REF" ]; then
  echo "main-job: $REF not found (set LUSAR_DATA to the folder holding opencv-stereo/)" >&2
  exit 2
fi
exec cargo run -q -p lusar -- triangulate \
  --rig "$REF/results_opencv-4.10.0.yml" \
  --left "$REF"/corners_left/left*.txt \
  --right "$REF"/corners_right/right*.txt \
  --board 9x6 "$@"
