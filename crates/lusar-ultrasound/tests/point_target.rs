//! Point-target reconstruction: the propagated covariance against Monte-Carlo sampling of the same model, and
//! `reconstruct_points` over a small synthetic sequence (statuses, the mapped point, bad input).
//!
//! The virtual lab's pinhead frames are tested in `crates/lusar-sim/tests/pinhead_reconstruction.rs`.

use lusar_geometry::transform::{isometry_from_params, params_from_isometry};
use lusar_ultrasound::calibration::UsCalibration;
use lusar_ultrasound::point_target::map::Matrix8;
use lusar_ultrasound::point_target::{
    CalibrationWithCovariance, ImagePoint, PointStatus, PointTargetFailure, ReconstructionConfig,
    TrackedPose, map_point, reconstruct_points,
};
use lusar_ultrasound::sequence::{FrameFields, ImageStatus, PixelType, Sequence};
use nalgebra::{DMatrix, DVector, Matrix3, Matrix6, Point2, Point3, SymmetricEigen, Vector6};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Monte-Carlo samples per case: the sample covariance's eigenvalues then scatter by about `√(2/N)` = 1 %.
const SAMPLES: usize = 20_000;
/// The propagated covariance must agree with the sampled one within this relative amount on every axis of the
/// propagated ellipsoid (measured: within 2.2 %, the sampling scatter; the model's nonlinearity at these sizes is far
/// smaller). Leaving `R_c` out of the calibration's Jacobian gives ratios of 0.82-1.37 and fails it (checked).
const MC_TOLERANCE: f64 = 0.10;

/// A covariance `A Aᵀ` with standard deviations near `sd` and correlations from a fixed pattern.
fn covariance(sd: &[f64]) -> DMatrix<f64> {
    let n = sd.len();
    let a = DMatrix::from_fn(n, n, |r, c| {
        let coupling = if r == c {
            1.0
        } else {
            0.35 * (((r * 7 + c * 3) % 5) as f64 - 2.0) / 2.0
        };
        coupling * sd[r]
    });
    &a * a.transpose()
}

fn fixed<const N: usize>(m: &DMatrix<f64>) -> nalgebra::SMatrix<f64, N, N> {
    nalgebra::SMatrix::<f64, N, N>::from_fn(|r, c| m[(r, c)])
}

/// Draws `N(0, C)` samples through the Cholesky factor of `C`.
struct Gaussian {
    l: DMatrix<f64>,
}

impl Gaussian {
    fn new(c: &DMatrix<f64>) -> Self {
        Self {
            l: c.clone().cholesky().expect("positive definite").l(),
        }
    }

    fn sample(&self, rng: &mut ChaCha8Rng) -> DVector<f64> {
        let z = DVector::from_fn(self.l.nrows(), |_, _| StandardNormal.sample(rng));
        &self.l * z
    }
}

struct Case {
    calibration: UsCalibration,
    camera_from_probe: nalgebra::Isometry3<f64>,
    px: Point2<f64>,
    pose_cov: DMatrix<f64>,
    cal_cov: DMatrix<f64>,
    px_cov: DMatrix<f64>,
    elevation_sd_mm: f64,
}

fn case() -> Case {
    Case {
        calibration: UsCalibration {
            probe_from_image: isometry_from_params(&Vector6::new(
                1.62, -0.03, 0.05, -13.7, 0.4, 0.45,
            )),
            spacing_mm: [0.1, 0.098],
        },
        camera_from_probe: isometry_from_params(&Vector6::new(0.4, 2.6, -0.3, 12.0, -8.0, 104.0)),
        px: Point2::new(143.2, 96.7),
        // The narrow rig's tracking: depth (z) the worst.
        pose_cov: covariance(&[2e-3, 2e-3, 1e-3, 0.1, 0.1, 0.8]),
        cal_cov: covariance(&[4e-3, 4e-3, 4e-3, 0.3, 0.3, 0.3, 1e-3, 1e-3]),
        px_cov: covariance(&[0.7, 1.1]),
        elevation_sd_mm: 0.3,
    }
}

/// The sample covariance of the camera point with the enabled sources drawn, and the propagated one.
fn sampled_and_propagated(
    c: &Case,
    pose: bool,
    cal: bool,
    image: bool,
) -> (Matrix3<f64>, Matrix3<f64>) {
    let zero = |n: usize| DMatrix::zeros(n, n);
    let pose_cov = if pose { c.pose_cov.clone() } else { zero(6) };
    let cal_cov = if cal { c.cal_cov.clone() } else { zero(8) };
    let px_cov = if image { c.px_cov.clone() } else { zero(2) };
    let elevation = if image { c.elevation_sd_mm } else { 0.0 };
    let mapped = map_point(
        &ImagePoint {
            px: c.px,
            covariance_px: fixed::<2>(&px_cov),
            elevation_sd_mm: elevation,
        },
        &CalibrationWithCovariance {
            calibration: c.calibration.clone(),
            covariance: fixed::<8>(&cal_cov) as Matrix8,
        },
        &TrackedPose {
            camera_from_probe: c.camera_from_probe,
            covariance: fixed::<6>(&pose_cov) as Matrix6<f64>,
        },
    )
    .unwrap();
    let direct = c.camera_from_probe * c.calibration.map_pixel(&c.px);
    assert!((mapped.camera_mm - direct).norm() < 1e-9);
    let parts = mapped.covariance_from_pose
        + mapped.covariance_from_calibration
        + mapped.covariance_from_image;
    assert!((parts - mapped.covariance).abs().max() < 1e-9 * mapped.covariance.abs().max());

    let pc = params_from_isometry(&c.camera_from_probe);
    let pi = params_from_isometry(&c.calibration.probe_from_image);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (gp, gc, gu) = (
        pose.then(|| Gaussian::new(&c.pose_cov)),
        cal.then(|| Gaussian::new(&c.cal_cov)),
        image.then(|| Gaussian::new(&c.px_cov)),
    );
    let mut points = Vec::with_capacity(SAMPLES);
    for _ in 0..SAMPLES {
        let dp = gp
            .as_ref()
            .map_or(DVector::zeros(6), |g| g.sample(&mut rng));
        let dc = gc
            .as_ref()
            .map_or(DVector::zeros(8), |g| g.sample(&mut rng));
        let du = gu
            .as_ref()
            .map_or(DVector::zeros(2), |g| g.sample(&mut rng));
        let dz: f64 = if image {
            let n: f64 = StandardNormal.sample(&mut rng);
            elevation * n
        } else {
            0.0
        };
        // The perturbation of the parameter vectors themselves (the convention `map` documents).
        let camera_from_probe = isometry_from_params(&(pc + Vector6::from_fn(|i, _| dp[i])));
        let probe_from_image = isometry_from_params(&(pi + Vector6::from_fn(|i, _| dc[i])));
        let [sx, sy] = c.calibration.spacing_mm;
        let p = Point3::new(
            (sx + dc[6]) * (c.px.x + du[0]),
            (sy + dc[7]) * (c.px.y + du[1]),
            dz,
        );
        points.push(camera_from_probe * probe_from_image * p);
    }
    let mean = points
        .iter()
        .fold(nalgebra::Vector3::zeros(), |a, p| a + p.coords)
        / SAMPLES as f64;
    let mut s = Matrix3::zeros();
    for p in &points {
        let d = p.coords - mean;
        s += d * d.transpose();
    }
    (s / (SAMPLES - 1) as f64, mapped.covariance)
}

/// The eigenvalues of `P^{-1/2} S P^{-1/2}`: all 1 when the sampled `S` equals the propagated `P`.
fn whitened_eigenvalues(s: &Matrix3<f64>, p: &Matrix3<f64>) -> [f64; 3] {
    let e = SymmetricEigen::new(*p);
    let inv_sqrt = e.eigenvectors
        * Matrix3::from_diagonal(&e.eigenvalues.map(|v| 1.0 / v.sqrt()))
        * e.eigenvectors.transpose();
    let w = SymmetricEigen::new(inv_sqrt * s * inv_sqrt);
    let mut v = [w.eigenvalues[0], w.eigenvalues[1], w.eigenvalues[2]];
    v.sort_by(f64::total_cmp);
    v
}

#[test]
fn propagated_covariance_matches_monte_carlo() {
    let c = case();
    for (name, pose, cal, image) in [
        ("tracking", true, false, false),
        ("calibration", false, true, false),
        ("image point", false, false, true),
        ("all three", true, true, true),
    ] {
        let (s, p) = sampled_and_propagated(&c, pose, cal, image);
        let ev = whitened_eigenvalues(&s, &p);
        let sd: Vec<String> = (0..3).map(|i| format!("{:.3}", p[(i, i)].sqrt())).collect();
        println!(
            "{name}: propagated sd (mm) [{}]; sampled/propagated variance ratios on the ellipsoid's axes {ev:.4?}",
            sd.join(", ")
        );
        for v in ev {
            assert!(
                (v - 1.0).abs() < MC_TOLERANCE,
                "{name}: sampled over propagated variance {v:.4} ({ev:?})"
            );
        }
    }
}

const W: usize = 100;
const H: usize = 80;

/// A frame with a bright Gaussian spot at `(x0, y0)` px on a dim textured background (no spot: `None`).
fn frame(spot: Option<(f64, f64)>) -> Vec<u8> {
    (0..W * H)
        .map(|i| {
            let (x, y) = ((i % W) as f64, (i / W) as f64);
            let texture = 25.0 + 8.0 * ((x * 0.9).sin() * (y * 1.3).cos());
            let echo = spot.map_or(0.0, |(x0, y0)| {
                let (dx, dy) = ((x - x0) / 2.5, (y - y0) / 1.3);
                200.0 * (-0.5 * (dx * dx + dy * dy)).exp()
            });
            (texture + echo).round().clamp(0.0, 255.0) as u8
        })
        .collect()
}

#[test]
fn reconstruct_points_reports_every_frame() {
    let mut seq = Sequence::new(W, H, PixelType::U8);
    let ok = FrameFields {
        image_status: Some(ImageStatus::Ok),
        ..Default::default()
    };
    let invalid = FrameFields {
        image_status: Some(ImageStatus::Invalid),
        ..Default::default()
    };
    let spots = [(40.0, 30.0), (60.5, 50.25), (50.0, 40.0)];
    seq.push_frame(&frame(Some(spots[0])), ok.clone()).unwrap();
    seq.push_frame(&frame(Some(spots[1])), ok.clone()).unwrap();
    seq.push_frame(&frame(Some(spots[2])), invalid).unwrap();
    // A frame of fine texture only: its blobs are smaller than an echo.
    seq.push_frame(&frame(None), ok).unwrap();
    let c = case();
    let calibration = CalibrationWithCovariance::exact(c.calibration.clone());
    let pose = TrackedPose {
        camera_from_probe: c.camera_from_probe,
        covariance: fixed::<6>(&c.pose_cov),
    };
    let poses = vec![Some(pose.clone()), None, Some(pose.clone()), Some(pose)];
    let config = ReconstructionConfig {
        elevation_sd_mm: 0.2,
        ..Default::default()
    };
    let out = reconstruct_points(&seq, &poses, &calibration, &config).unwrap();
    assert_eq!(out.len(), 4);
    assert_eq!(
        out.iter().map(|e| e.frame).collect::<Vec<_>>(),
        [0, 1, 2, 3]
    );
    // Frame 0: found where the spot is and mapped through the calibration and the pose.
    assert_eq!(out[0].status, PointStatus::Reconstructed);
    let t = out[0].target.as_ref().unwrap();
    assert!((t.px - Point2::new(40.0, 30.0)).norm() < 0.15, "{}", t.px);
    let p = out[0].point.as_ref().unwrap();
    let expected = c.camera_from_probe * c.calibration.map_pixel(&t.px);
    assert!((p.camera_mm - expected).norm() < 1e-9);
    assert!(p.covariance_from_calibration.abs().max() == 0.0);
    assert!(p.covariance_from_pose.trace() > 0.0 && p.covariance_from_image.trace() > 0.0);
    // Frame 1: found, but not tracked.
    assert_eq!(out[1].status, PointStatus::NotTracked);
    assert!((out[1].target.as_ref().unwrap().px - Point2::new(60.5, 50.25)).norm() < 0.15);
    assert!(out[1].point.is_none());
    // Frame 2: INVALID image, reported.
    assert_eq!(out[2].status, PointStatus::ImageInvalid);
    // Frame 3: no target.
    assert!(
        matches!(
            &out[3].status,
            PointStatus::NoTarget(PointTargetFailure::NoBlob { .. })
        ),
        "{:?}",
        out[3].status
    );
    assert!(out[3].status.to_string().starts_with("no target: no blob"));
    assert!(out[3].target.is_none() && out[3].point.is_none());

    // Bad input.
    let e = reconstruct_points(&seq, &poses[..3], &calibration, &config).unwrap_err();
    assert!(e.to_string().contains("3 poses for 4 frames"), "{e}");
    let wide = Sequence::new(W, H, PixelType::U16);
    let e = reconstruct_points(&wide, &[], &calibration, &config).unwrap_err();
    assert!(e.to_string().contains("16-bit"), "{e}");
    let mut bad = config.clone();
    bad.segmentation.threshold_fraction = 2.0;
    assert!(reconstruct_points(&seq, &poses, &calibration, &bad).is_err());
}
