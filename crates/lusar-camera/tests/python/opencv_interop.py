"""OpenCV FileStorage interop for lusar's YAML writer and reader (run by tests/formats_interop.rs).

  opencv_interop.py check EXPECTED.json   read each file named in EXPECTED with cv2.FileStorage and compare every
                                          key to the expected value exactly (matrices element by element, ==)
  opencv_interop.py write CAMERA.yml RIG.yml
                                          write a camera and a rig with cv2.FileStorage(WRITE); print their values
                                          as JSON on stdout for the Rust side to compare
  opencv_interop.py rectify RIG.json      cv2.stereoRectify (CALIB_ZERO_DISPARITY) of the rig in RIG.json (K1 D1 K2 D2
                                          R T, image size) for each alpha listed there; print R1 R2 P1 P2 Q and the
                                          validPixROIs, and its scaling written out (`replica`) twice: with OpenCV's
                                          approximations and without them, as JSON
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


def undistort(pts, k, d, r, p, iterations):
    """cv2.undistortPointsIter with a fixed number of iterations (OpenCV's stereoRectify uses 5)."""
    pts = np.array(pts, dtype=np.float64).reshape(-1, 1, 2)
    crit = (cv2.TERM_CRITERIA_COUNT, iterations, 0)
    return cv2.undistortPointsIter(pts, k, d, R=r, P=p, criteria=crit).reshape(-1, 2)


def rectangles(k, d, r, p, size, samples, iterations):
    """OpenCV's getUndistortRectangles with `samples` points per image edge over the pixel centres
    [0, W-1] x [0, H-1]: the inner rectangle (largest x of the left column, ...) and the outer one (bounding box),
    as [x0, y0, x1, y1]."""
    w, h = size[0] - 1, size[1] - 1
    xs, ys = np.linspace(0, w, samples), np.linspace(0, h, samples)
    left = undistort([[0, y] for y in ys], k, d, r, p, iterations)
    right = undistort([[w, y] for y in ys], k, d, r, p, iterations)
    top = undistort([[x, 0] for x in xs], k, d, r, p, iterations)
    bottom = undistort([[x, h] for x in xs], k, d, r, p, iterations)
    inner = [left[:, 0].max(), top[:, 1].max(), right[:, 0].min(), bottom[:, 1].min()]
    every = np.vstack([left, right, top, bottom])
    outer = [every[:, 0].min(), every[:, 1].min(), every[:, 0].max(), every[:, 1].max()]
    return [float(v) for v in inner], [float(v) for v in outer]


def replica(k1, d1, k2, d2, r1, r2, size, alpha, samples, iterations):
    """The scaling of cv2.stereoRectify (CALIB_ZERO_DISPARITY, horizontal rig, new size = size) written out, with
    R1, R2 taken from cv2: the principal point from the mean of the four rectified image corners, the focal length
    (1 - alpha) s0 + alpha s1 times the mean fy, and each camera's valid region (its inner rectangle) in the final
    rectified pixels. With samples=9, iterations=5 it is what cv2 computes; with many of both, the same without
    OpenCV's approximations."""
    w, h = size[0] - 1, size[1] - 1
    fc = (k1[1, 1] + k2[1, 1]) / 2
    centres = []
    for k, d, r in [(k1, d1, r1), (k2, d2, r2)]:
        corners = undistort([[0, 0], [w, 0], [0, h], [w, h]], k, d, r, None, iterations)
        centres.append(np.array([w / 2, h / 2]) - fc * corners.mean(axis=0))
    cx, cy = (centres[0] + centres[1]) / 2
    p = np.array([[fc, 0, cx, 0], [0, fc, cy, 0], [0, 0, 1, 0]])
    rects = [rectangles(k, d, r, p, size, samples, iterations) for k, d, r in [(k1, d1, r1), (k2, d2, r2)]]
    s0 = max(max(cx / (cx - i[0]), cy / (cy - i[1]), (w - cx) / (i[2] - cx), (h - cy) / (i[3] - cy))
             for i, _ in rects)
    s1 = min(min(cx / (cx - o[0]), cy / (cy - o[1]), (w - cx) / (o[2] - cx), (h - cy) / (o[3] - cy))
             for _, o in rects)
    s = s0 * (1 - alpha) + s1 * alpha
    inner = [[(i[0] - cx) * s + cx, (i[1] - cy) * s + cy, (i[2] - cx) * s + cx, (i[3] - cy) * s + cy]
             for i, _ in rects]
    return {"f": fc * s, "c": [cx, cy], "inner": inner}


def rectify(rig_path):
    with open(rig_path) as f:
        rig = json.load(f)
    k1, k2 = np.array(rig["K1"]), np.array(rig["K2"])
    d1, d2 = np.array(rig["D1"]), np.array(rig["D2"])
    r, t = np.array(rig["R"]), np.array(rig["T"]).reshape(3, 1)
    size = tuple(rig["size"])
    dense = 4 * (max(size) - 1) + 1
    out = []
    for alpha in rig["alphas"]:
        r1, r2, p1, p2, q, roi1, roi2 = cv2.stereoRectify(k1, d1, k2, d2, size, r, t, flags=cv2.CALIB_ZERO_DISPARITY,
                                                          alpha=alpha)
        out.append({"alpha": alpha, "R1": r1.tolist(), "R2": r2.tolist(), "P1": p1.tolist(), "P2": p2.tolist(),
                    "Q": q.tolist(), "roi": [list(roi1), list(roi2)],
                    "replica": replica(k1, d1, k2, d2, r1, r2, size, alpha, 9, 5),
                    "converged": replica(k1, d1, k2, d2, r1, r2, size, alpha, dense, 1000)})
    print(json.dumps({"cv2": cv2.__version__, "results": out}))


if __name__ == "__main__":
    if sys.argv[1] == "check":
        check(sys.argv[2])
    elif sys.argv[1] == "write":
        write(sys.argv[2], sys.argv[3])
    elif sys.argv[1] == "rectify":
        rectify(sys.argv[2])
    else:
        sys.exit(f"unknown mode {sys.argv[1]}")
