"""cv2.stereoCalibrate on OpenCV's 13 real pairs (corners given), all parameters free (flags=0, default
criteria: COUNT+EPS 30 iterations / 1e-6), one thread.

Prints the median time (ms) over repeated runs and the RMS, in a form run.sh reads:
    opencv_median_ms <value>
    opencv_rms <value>
"""
import argparse
import os
import statistics
import time

import cv2
import numpy as np

PAIRS = [1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14]


def load(ref, side):
    return [np.loadtxt(os.path.join(ref, f"corners_{side}", f"{side}{i:02d}.txt"), dtype=np.float32).reshape(-1, 1, 2)
            for i in PAIRS]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--ref", required=True, help="opencv-4.10-reference folder")
    ap.add_argument("--repeats", type=int, default=30)
    a = ap.parse_args()
    cv2.setNumThreads(1)
    board = np.zeros((54, 3), np.float32)
    board[:, :2] = np.mgrid[0:9, 0:6].T.reshape(-1, 2)
    obj = [board] * len(PAIRS)
    left, right = load(a.ref, "left"), load(a.ref, "right")
    times = []
    rms = None
    for _ in range(a.repeats):
        t = time.perf_counter()
        rms, *_ = cv2.stereoCalibrate(obj, left, right, None, None, None, None, (640, 480), flags=0)
        times.append(time.perf_counter() - t)
    print(f"opencv_median_ms {1e3 * statistics.median(times):.3f}")
    print(f"opencv_rms {rms:.6f}")


if __name__ == "__main__":
    main()
