//! Issue 15's fixtures: stereo calibrations of the narrow rig at a focus from synthetic board corners (with their
//! covariance), and probe poses with the marker at a given distance.

use lusar_camera::calibration::{CalibrationView, MonoOptions, StereoOptions, calibrate_stereo};
use lusar_camera::formats::CalibratedRig;
use lusar_sim::apparatus::BoardTarget;
use lusar_sim::poses::{RigCameras, sample_board_views};
use lusar_sim::{MAX_ATTEMPTS_PER_POSE, RigSpec};
use lusar_tracking::ProbeMarker;
use nalgebra::{Isometry3, Point2, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// Board views per calibration (the lab's apparatus has 20; 16 is the paper's focus sweep).
pub const BOARD_VIEWS: usize = 16;
/// Corner noise of the board calibrations (px per axis): the lab's board detections, ~0.1 px.
pub const BOARD_NOISE_PX: f64 = 0.1;

/// A stereo calibration of the narrow rig at `focus`: [`BOARD_VIEWS`] views of the lab's 8x10 board sampled by
/// `lusar_sim::poses::sample_board_views` at that focus, the true projections of its inner corners plus Gaussian
/// noise of [`BOARD_NOISE_PX`], calibrated by `lusar_camera::calibrate_stereo` (its covariance comes with it).
pub fn calibrate(focus: f64, seed: u64) -> CalibratedRig {
    let spec = RigSpec::narrow(focus);
    let cams = RigCameras::new(&spec).unwrap();
    // A smaller board close up (the 8x10 board of 5 mm squares does not fit the view at 60 mm).
    let board = BoardTarget {
        views: BOARD_VIEWS,
        square_mm: 5.0 * (focus / 100.0).min(1.0),
        margin_mm: 5.0 * (focus / 100.0).min(1.0),
        ..BoardTarget::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(1000 * seed + focus as u64);
    let poses = sample_board_views(&spec, &cams, &board, MAX_ATTEMPTS_PER_POSE, &mut rng).unwrap();
    let noise = Normal::new(0.0, BOARD_NOISE_PX).unwrap();
    let [nx, ny] = board.squares;
    let corners: Vec<Point3<f64>> = (0..ny - 1)
        .flat_map(|j| {
            (0..nx - 1).map(move |i| {
                Point3::new(
                    f64::from(i) * board.square_mm,
                    f64::from(j) * board.square_mm,
                    0.0,
                )
            })
        })
        .collect();
    let (mut left, mut right) = (Vec::new(), Vec::new());
    for (v, pose) in poses.iter().enumerate() {
        for (camera, c_from_l, out) in [
            (&cams.left, Isometry3::identity(), &mut left),
            (&cams.right, cams.right_from_left, &mut right),
        ] {
            let px: Vec<Point2<f64>> = corners
                .iter()
                .map(|b| {
                    let q = camera.project(&(c_from_l * (pose * b))).unwrap();
                    Point2::new(q.x + noise.sample(&mut rng), q.y + noise.sample(&mut rng))
                })
                .collect();
            out.push(CalibrationView::new(format!("v{v}"), corners.clone(), px));
        }
    }
    let cal = calibrate_stereo(
        &left,
        &right,
        spec.width,
        spec.height,
        &MonoOptions::default(),
        &StereoOptions::default(),
    )
    .unwrap();
    cal.to_record(
        format!("focus_lab test, focus {focus} mm, seed {seed}"),
        None,
    )
    .unwrap()
}

/// Probe poses of one (focus, seed): the marker's centre `focus` mm from the left camera, seen at the lab's view tilt
/// (20° about y, 10° about x) with a jitter of ±3/±4/±5 mm (scaled by `focus / 110`) and ±12/±10/±15°.
pub fn poses(marker: &ProbeMarker, focus: f64, seed: u64, n: usize) -> Vec<Isometry3<f64>> {
    let pts = marker.points();
    let centroid = pts
        .iter()
        .fold(Vector3::zeros(), |s, p| s + p.position.coords)
        / pts.len() as f64;
    let mut rng = ChaCha8Rng::seed_from_u64(7919 * seed + focus as u64);
    let k = focus / 110.0;
    (0..n)
        .map(|_| {
            let tilt = Rotation3::from_axis_angle(&Vector3::y_axis(), 20f64.to_radians())
                * Rotation3::from_axis_angle(&Vector3::x_axis(), 10f64.to_radians());
            let jitter = Rotation3::from_euler_angles(
                rng.random_range(-12.0f64..12.0).to_radians(),
                rng.random_range(-10.0f64..10.0).to_radians(),
                rng.random_range(-15.0f64..15.0).to_radians(),
            );
            // camera_from_probe: the probe turned by (jitter · tilt)⁻¹ so that the camera sees it along the tilt.
            let r = (jitter * tilt).inverse();
            let t = Vector3::new(
                k * rng.random_range(-3.0..3.0),
                k * rng.random_range(-4.0..4.0),
                focus + k * rng.random_range(-5.0..5.0),
            ) - r * centroid;
            Isometry3::from_parts(
                Translation3::from(t),
                UnitQuaternion::from_rotation_matrix(&r),
            )
        })
        .collect()
}
