"""OpenCV FileStorage interop for lusar's YAML writer and reader (run by tests/formats_interop.rs).

  opencv_interop.py check EXPECTED.json   read each file named in EXPECTED with cv2.FileStorage and compare every
                                          key to the expected value exactly (matrices element by element, ==)
  opencv_interop.py write CAMERA.yml RIG.yml
                                          write a camera and a rig with cv2.FileStorage(WRITE); print their values
                                          as JSON on stdout for the Rust side to compare
"""
import json
import sys

import cv2
import numpy as np


def check(expected_path):
    with open(expected_path) as f:
        expected = json.load(f)
    n = 0
    for path, keys in expected.items():
        fs = cv2.FileStorage(path, cv2.FILE_STORAGE_READ)
        if not fs.isOpened():
            sys.exit(f"cv2 cannot open {path}")
        for key, value in keys.items():
            node = fs.getNode(key)
            if node.empty() or node.isNone():
                sys.exit(f"{path}: cv2 finds no key {key}")
            if isinstance(value, list):
                got = node.mat()
                want = np.array(value, dtype=np.float64)
                if got is None or got.shape != want.shape:
                    sys.exit(f"{path}: {key}: shape {None if got is None else got.shape}, expected {want.shape}")
                if not np.array_equal(got, want):
                    diff = np.max(np.abs(got - want))
                    sys.exit(f"{path}: {key}: values differ (max |diff| {diff:e})")
            elif isinstance(value, str):
                if node.string() != value:
                    sys.exit(f"{path}: {key}: {node.string()!r} != {value!r}")
            elif isinstance(value, int) and not isinstance(value, bool):
                if not node.isInt() or int(node.real()) != value:
                    sys.exit(f"{path}: {key}: {node.real()} is not the int {value}")
            else:
                if node.real() != value:
                    sys.exit(f"{path}: {key}: {node.real()!r} != {value!r}")
            n += 1
        fs.release()
    print(f"cv2 {cv2.__version__}: {n} values equal")


def write(camera_path, rig_path):
    k = np.array([[532.8 + 1 / 3, 0.0, 342.5 + 1 / 7], [0.0, 532.9 + 1 / 9, 233.9 - 1 / 11], [0.0, 0.0, 1.0]])
    d = np.array([[-0.281 / 3, 0.0273 / 7, 0.00122 / 9, -0.00013 / 11, 0.1585 / 13]])
    fs = cv2.FileStorage(camera_path, cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", 640)
    fs.write("image_height", 480)
    fs.write("camera_matrix", k)
    fs.write("distortion_coefficients", d)
    fs.write("avg_reprojection_error", 0.2175 / 3)
    fs.release()

    k2 = k + np.array([[1 / 13, 0, 1 / 17], [0, 1 / 19, 1 / 23], [0, 0, 0]])
    d2 = d * 1.1
    r, _ = cv2.Rodrigues(np.array([[0.005 / 3], [0.004 / 7], [-0.003 / 11]]))
    t = np.array([[-100.0 / 3], [1.0 / 7], [0.5 / 9]])
    r1, r2, p1, p2, q, _, _ = cv2.stereoRectify(k, d, k2, d2, (640, 480), r, t, flags=cv2.CALIB_ZERO_DISPARITY, alpha=0)
    fs = cv2.FileStorage(rig_path, cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", 640)
    fs.write("image_height", 480)
    for name, m in [("M1", k), ("D1", d), ("M2", k2), ("D2", d2), ("R", r), ("T", t),
                    ("R1", r1), ("R2", r2), ("P1", p1), ("P2", p2), ("Q", q)]:
        fs.write(name, m)
    fs.release()
    out = {"K": k.tolist(), "D": d.ravel().tolist(), "K2": k2.tolist(), "D2": d2.ravel().tolist(),
           "R": r.tolist(), "T": t.ravel().tolist(), "R1": r1.tolist(), "R2": r2.tolist(),
           "P1": p1.tolist(), "P2": p2.tolist(), "Q": q.tolist(), "rms": 0.2175 / 3}
    print(json.dumps(out))


if __name__ == "__main__":
    if sys.argv[1] == "check":
        check(sys.argv[2])
    elif sys.argv[1] == "write":
        write(sys.argv[2], sys.argv[3])
    else:
        sys.exit(f"unknown mode {sys.argv[1]}")
