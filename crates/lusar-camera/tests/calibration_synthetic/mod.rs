//! Synthetic calibration data with known truth, shared by the calibration tests.
#![allow(dead_code)]

use lusar_camera::calibration::CalibrationView;
use lusar_camera::{CameraModel, Distortion};
use lusar_geometry::transform::isometry_from_params;
use nalgebra::{Isometry3, Point2, Point3, Vector3, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// Board square (mm): a laparoscopic calibration target.
pub const SQUARE_MM: f64 = 3.0;
pub const COLS: usize = 9;
pub const ROWS: usize = 6;

/// A laparoscope-like left camera (1280x1024).
pub fn left_camera() -> CameraModel {
    CameraModel::new(
        1280,
        1024,
        1050.0,
        1046.0,
        642.0,
        508.0,
        0.0,
        Distortion::from_array([-0.21, 0.06, 1.0e-3, -5.0e-4, 0.02]),
    )
    .unwrap()
}

/// The right camera of the rig.
pub fn right_camera() -> CameraModel {
    CameraModel::new(
        1280,
        1024,
        1041.0,
        1039.0,
        631.0,
        515.0,
        0.0,
        Distortion::from_array([-0.19, 0.05, -8.0e-4, 6.0e-4, 0.01]),
    )
    .unwrap()
}

/// `right_from_left`: 4.5 mm baseline, slightly converged.
pub fn right_from_left() -> Isometry3<f64> {
    isometry_from_params(&Vector6::new(0.002, -0.03, 0.004, -4.5, 0.05, 0.1))
}

pub fn board() -> Vec<Point3<f64>> {
    (0..ROWS)
        .flat_map(|r| {
            (0..COLS).map(move |c| Point3::new(c as f64 * SQUARE_MM, r as f64 * SQUARE_MM, 0.0))
        })
        .collect()
}

/// `n` board poses `left_from_board` at tilts up to `max_tilt` rad, each fully visible (with a margin) in both
/// cameras.
pub fn poses(seed: u64, n: usize, max_tilt: f64) -> Vec<Isometry3<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (l, r, rl) = (left_camera(), right_camera(), right_from_left());
    let centre = Vector3::new(4.0 * SQUARE_MM, 2.5 * SQUARE_MM, 0.0);
    let mut out = Vec::new();
    while out.len() < n {
        let w = Vector3::new(
            rng.random_range(-max_tilt..max_tilt),
            rng.random_range(-max_tilt..max_tilt),
            rng.random_range(-0.4..0.4),
        );
        let rot = lusar_geometry::rotation::rotation_from_vector(&w);
        let c = Vector3::new(
            rng.random_range(-6.0..6.0),
            rng.random_range(-5.0..5.0),
            rng.random_range(40.0..70.0),
        );
        let t = c - rot * centre;
        let pose = isometry_from_params(&Vector6::new(w.x, w.y, w.z, t.x, t.y, t.z));
        let visible = board().iter().all(|b| {
            let inside = |cam: &CameraModel, p: Point3<f64>| {
                cam.project(&p)
                    .map(|q| q.x > 20.0 && q.y > 20.0 && q.x < 1260.0 && q.y < 1004.0)
                    .unwrap_or(false)
            };
            inside(&l, pose * b) && inside(&r, rl * pose * b)
        });
        if visible {
            out.push(pose);
        }
    }
    out
}

/// Views of `camera` at `camera_from_board` poses with Gaussian noise `sigma` px per axis.
pub fn views(
    camera: &CameraModel,
    poses: &[Isometry3<f64>],
    sigma: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<CalibrationView> {
    let noise = Normal::new(0.0, sigma.max(1e-300)).unwrap();
    poses
        .iter()
        .enumerate()
        .map(|(i, pose)| {
            let b = board();
            let q: Vec<Point2<f64>> = b
                .iter()
                .map(|p| {
                    let q = camera.project(&(pose * p)).unwrap();
                    if sigma > 0.0 {
                        Point2::new(q.x + noise.sample(rng), q.y + noise.sample(rng))
                    } else {
                        q
                    }
                })
                .collect();
            CalibrationView::new(format!("view{i:02}"), b, q)
        })
        .collect()
}
