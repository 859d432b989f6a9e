#!/usr/bin/env bash
# Side-by-side comparison of lusar-vision with OpenCV 4.10 (opencv-python-headless), in one run:
# speed on the 26 real images of OpenCV's stereo sample, and accuracy on the rendered ground-truth boards.
# Installs what it needs in a venv under target/; builds the Rust side with the bench profile (lusar-vision only).
#   bash bench/vision/run.sh            (LUSAR_DATA defaults to ../shared/data beside the repository)
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
# LUSAR_VENV: an existing venv with opencv-python-headless 4.10 and numpy (default: one created under target/).
venv="${LUSAR_VENV:-$root/target/venv}"
if [ ! -x "$venv/bin/python" ]; then python3 -m venv "$venv"; fi
"$venv/bin/python" -c "import cv2, numpy" 2>/dev/null || "$venv/bin/pip" install -q opencv-python-headless==4.10.0.84 numpy
cd "$root"
# The rendered images are written by an example.
cargo run -q --profile bench -p lusar-vision --example rendered_cases -- "$root/target/vision-gt" >/dev/null
cargo build -q --profile bench -p lusar-vision --example vision_bench
exec "$venv/bin/python" "$root/bench/vision/compare_opencv.py" --bin "$root/target/release/examples/vision_bench" "$@"
