//! Helpers shared by the integration tests.
#![allow(dead_code)]

use lusar_camera::{CameraModel, Distortion};

/// The strong-distortion camera of the undistortion requirement: 640x480, fx = 500, k1 = -0.3 with realistic k2, p1,
/// p2, k3 (the image corner sits at undistorted r ≈ 1.05, well inside the fold at r² ≈ 2.1).
pub fn strong_camera() -> CameraModel {
    CameraModel::new(
        640,
        480,
        500.0,
        502.0,
        322.0,
        238.0,
        0.0,
        Distortion {
            k1: -0.3,
            k2: 0.1,
            p1: 1e-3,
            p2: -5e-4,
            k3: -0.02,
        },
    )
    .unwrap()
}

/// Parses "x y" rows.
pub fn read_points(path: &std::path::Path) -> Vec<nalgebra::Point2<f64>> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|s| s.parse().unwrap()).collect();
            assert_eq!(v.len(), 2, "{}: bad row {l}", path.display());
            nalgebra::Point2::new(v[0], v[1])
        })
        .collect()
}

/// The median of a list (sorted copy).
pub fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The python with OpenCV for interop tests (`LUSAR_PYTHON`, which `.ci/run` points at its venv); `None` after
/// printing `SKIP` when it is unset.
pub fn python() -> Option<std::path::PathBuf> {
    match std::env::var_os("LUSAR_PYTHON") {
        Some(p) => Some(std::path::PathBuf::from(p)),
        None => {
            println!("SKIP: OpenCV interop needs a python with cv2 (set LUSAR_PYTHON)");
            None
        }
    }
}

/// Runs `tests/python/opencv_interop.py` with `args` and returns its stdout; fails the test if it fails.
pub fn run_interop(py: &std::path::Path, args: &[&str]) -> String {
    let script =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/opencv_interop.py");
    let out = std::process::Command::new(py)
        .arg(script)
        .args(args)
        .output()
        .expect("run LUSAR_PYTHON");
    assert!(
        out.status.success(),
        "python failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}
