#!/usr/bin/env bash
# The real-data jobs (the main job before `lusar experiment paper` existed): the most complete real jobs on real data.
#  1. N-wire ultrasound calibration of PLUS's real fCal 1.2 recording (188 calibration + 94 validation frames): the
#     project's own wire segmentation, probe_from_image with its uncertainty, PLUS's 3D reprojection error on the
#     validation sequence; results in target/real-data-jobs/ (JSON, and PLUS's ImageToProbe XML).
#  2. Triangulation of every corner of OpenCV's real stereo sample (13 pairs) through OpenCV 4.10's stereo
#     calibration, with covariances: neighbouring corners come out 1 square apart when everything is right.
#  3. Stereo calibration of the same sample from the images, with the project's own corners: both cameras and
#     right_from_left with their standard deviations, the PNG report, and the triangulation of step 2 repeated
#     through this calibration instead of OpenCV's.
set -euo pipefail
cd "$(dirname "$0")/.."
DATA="${LUSAR_DATA:-../shared/data}"
FCAL="$DATA/plus-fcal-1.2"
REF="$DATA/opencv-stereo/opencv-4.10-reference"
for d in "$FCAL" "$REF"; do
  if [ ! -d "$d" ]; then
    echo "real-data-jobs: $d not found (set LUSAR_DATA to the folder holding the shared datasets)" >&2
    exit 2
  fi
done
OUT=target/real-data-jobs
mkdir -p "$OUT"
cargo build -q -p lusar
LUSAR=target/debug/lusar

echo "== 1. ultrasound calibration (PLUS fCal 1.2, real data)"
"$LUSAR" calibrate ultrasound \
  --plus-config "$FCAL/PlusDeviceSet_fCal_Sim_SpatialCalibration_1.2.xml" \
  --calibration "$FCAL/fCal_Test_Calibration_3NWires.igs.mha" \
  --validation "$FCAL/fCal_Test_Validation_3NWires.igs.mha" \
  -o "$OUT/ultrasound-calibration.json" --force
echo "   (PLUS's own result on the same data: validation PRE3D 95% trimmed mean 1.247 mm)"

echo
echo "== 2. stereo triangulation (OpenCV stereo sample, real data)"
"$LUSAR" triangulate \
  --rig "$REF/results_opencv-4.10.0.yml" \
  --left "$REF"/corners_left/left*.txt \
  --right "$REF"/corners_right/right*.txt \
  --board 9x6 -o "$OUT/triangulated.json" --force

echo
echo "== 3. stereo calibration from the images (OpenCV stereo sample, own corners)"
STEREO="$DATA/opencv-stereo"
"$LUSAR" calibrate stereo --board 9x6 --square 1 \
  --left "$STEREO"/left*.jpg --right "$STEREO"/right*.jpg \
  -o "$OUT/stereo-rig.yml" --report "$OUT/stereo-report" --force
echo "   (OpenCV 4.10 on OpenCV's corners, intrinsics fixed: RMS 0.21755 px, T = [-3.32812, 0.03736, 0.01481] squares)"
"$LUSAR" triangulate \
  --rig "$OUT/stereo-rig.yml" \
  --left "$REF"/corners_left/left*.txt \
  --right "$REF"/corners_right/right*.txt \
  --board 9x6 -o "$OUT/triangulated-own-rig.json" --force
