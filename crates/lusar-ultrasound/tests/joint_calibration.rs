//! The joint bundle adjustment on a synthetic tracked N-wire calibration with a known answer: a 5 mm-baseline rig
//! above a three-N phantom, a two-row marker on the probe, every pixel and echo exact or with Gaussian noise.

use lusar_camera::CameraModel;
use lusar_camera::distortion::Distortion;
use lusar_geometry::transform::{difference, isometry_from_params, params_from_isometry};
use lusar_ultrasound::calibration::joint::check_echo_jacobian;
use lusar_ultrasound::calibration::{
    JointFrame, JointInput, JointOptions, RigPrior, StereoPixel, UsCalibration, calibrate_jointly,
};
use lusar_ultrasound::config::phantom::PhantomDefinition;
use nalgebra::{DMatrix, Isometry3, Point2, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

mod common;
use common::{iso, phantom, sweep_pose, wire_crossing};

const SPACING: [f64; 2] = [0.1, 0.1];

struct Scene {
    left: CameraModel,
    right: CameraModel,
    right_from_left: Isometry3<f64>,
    camera_from_phantom: Isometry3<f64>,
    probe_from_image: Isometry3<f64>,
    phantom: PhantomDefinition,
    fiducials: Vec<Point3<f64>>,
    marker: Vec<Point3<f64>>,
}

fn camera(fx: f64, cx: f64, k1: f64) -> CameraModel {
    CameraModel::new(
        640,
        480,
        fx,
        fx,
        cx,
        240.0,
        0.0,
        Distortion::from_array([k1, 0.01, 0.0, 0.0, 0.0]),
    )
    .unwrap()
}

fn scene() -> Scene {
    let probe_from_image = iso([0.1, -0.05, 0.2], [3.0, -25.0, 1.0]);
    // The marker: two rows at different elevations above the image's top edge (image frame), carried to the probe.
    let mut marker = Vec::new();
    for (y, z) in [(-30.0, -4.0), (-34.0, 4.0)] {
        for k in 0..6 {
            marker.push(probe_from_image * Point3::new(2.0 + 7.0 * k as f64, y, z));
        }
    }
    Scene {
        left: camera(800.0, 320.0, -0.1),
        right: camera(805.0, 318.0, -0.12),
        right_from_left: iso([0.002, -0.01, 0.001], [-5.0, 0.05, 0.1]),
        // phantom +z toward the camera, its centre ~130 mm deep
        camera_from_phantom: Isometry3::from_parts(
            Translation3::new(-25.0, 20.0, 142.0),
            UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_basis_unchecked(&[
                Vector3::new(1.0, 0.0, 0.0),
                Vector3::new(0.0, -1.0, 0.0),
                Vector3::new(0.0, 0.0, -1.0),
            ])),
        ),
        probe_from_image,
        phantom: phantom(),
        fiducials: vec![
            Point3::new(0.0, 0.0, 30.0),
            Point3::new(55.0, 0.0, 30.0),
            Point3::new(0.0, 40.0, 30.0),
            Point3::new(55.0, 42.0, 26.0),
        ],
        marker,
    }
}

struct Noise {
    corner: f64,
    fiducial: f64,
    echo: f64,
}

fn gauss(rng: &mut ChaCha8Rng, sd: f64) -> f64 {
    if sd > 0.0 {
        Normal::new(0.0, sd).unwrap().sample(rng)
    } else {
        0.0
    }
}

fn pixels(
    s: &Scene,
    left_from_model: &Isometry3<f64>,
    points: &[Point3<f64>],
    sd: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<StereoPixel> {
    points
        .iter()
        .map(|m| {
            let p = left_from_model * m;
            let mut jitter =
                |q: Point2<f64>| Point2::new(q.x + gauss(rng, sd), q.y + gauss(rng, sd));
            StereoPixel {
                model: *m,
                left: Some(jitter(s.left.project(&p).unwrap())),
                right: Some(jitter(s.right.project(&(s.right_from_left * p)).unwrap())),
            }
        })
        .collect()
}

fn perturb(x: &Isometry3<f64>, rot: f64, trans: f64, rng: &mut ChaCha8Rng) -> Isometry3<f64> {
    let d = iso(
        [gauss(rng, rot), gauss(rng, rot), gauss(rng, rot)],
        [gauss(rng, trans), gauss(rng, trans), gauss(rng, trans)],
    );
    d * x
}

/// The true rig covariance of the prior the test draws the start rig from (diagonal).
fn rig_sd() -> [f64; 26] {
    let cam = [1.0, 1.0, 1.0, 1.0, 0.0, 0.002, 0.002, 1e-4, 1e-4, 0.0];
    let mut sd = [0.0; 26];
    sd[..10].copy_from_slice(&cam);
    sd[10..20].copy_from_slice(&cam);
    sd[20..23].copy_from_slice(&[2e-4; 3]);
    sd[23..].copy_from_slice(&[0.02; 3]);
    sd
}

/// A tracked calibration of `n` frames; the start of every unknown drawn around the truth.
fn input<'a>(
    s: &'a Scene,
    rig: &'a RigPrior,
    n: usize,
    noise: &Noise,
    rng: &mut ChaCha8Rng,
) -> JointInput<'a> {
    let frames = (0..n)
        .map(|i| {
            let phantom_from_image = sweep_pose(rng, 0.25);
            let image_from_phantom = phantom_from_image.inverse();
            let echoes = s
                .phantom
                .patterns
                .iter()
                .map(|p| {
                    Some(p.wires.clone().map(|w| {
                        let c = wire_crossing(&image_from_phantom, &w);
                        Point2::new(
                            c.x / SPACING[0] + gauss(rng, noise.echo),
                            c.y / SPACING[1] + gauss(rng, noise.echo),
                        )
                    }))
                })
                .collect();
            let camera_from_probe =
                s.camera_from_phantom * phantom_from_image * s.probe_from_image.inverse();
            JointFrame {
                frame: i,
                camera_from_probe: perturb(&camera_from_probe, 0.005, 0.5, rng),
                marker: pixels(s, &camera_from_probe, &s.marker, noise.corner, rng),
                echoes,
            }
        })
        .collect();
    JointInput {
        rig,
        phantom: &s.phantom,
        camera_from_phantom: perturb(&s.camera_from_phantom, 0.01, 1.0, rng),
        fiducials: pixels(s, &s.camera_from_phantom, &s.fiducials, noise.fiducial, rng),
        start: UsCalibration {
            probe_from_image: perturb(&s.probe_from_image, 0.01, 1.0, rng),
            spacing_mm: SPACING,
        },
        frames,
    }
}

/// The rig drawn from its prior around the truth (`sd_scale` 0: the truth itself).
fn rig(s: &Scene, sd_scale: f64, rng: &mut ChaCha8Rng) -> RigPrior {
    let sd = rig_sd();
    let mut draw = |c: &CameraModel, off: usize| {
        let mut p = c.to_params();
        for i in 0..10 {
            p[i] += gauss(rng, sd[off + i] * sd_scale);
        }
        CameraModel::from_params(c.width(), c.height(), &p).unwrap()
    };
    let left = draw(&s.left, 0);
    let right = draw(&s.right, 10);
    let mut eta = params_from_isometry(&s.right_from_left);
    for i in 0..6 {
        eta[i] += gauss(rng, sd[20 + i] * sd_scale);
    }
    RigPrior {
        left,
        right,
        right_from_left: isometry_from_params(&eta),
        covariance: Some(DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
            26,
            sd.iter().map(|v| v * v),
        ))),
    }
}

#[test]
fn the_echo_residuals_jacobians_match_central_differences() {
    let s = scene();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut worst: f64 = 0.0;
    let prior = rig(&s, 0.0, &mut rng);
    let noise = Noise {
        corner: 0.0,
        fiducial: 0.0,
        echo: 0.0,
    };
    // At the (perturbed) starts of a real configuration: the wires cross the image at their usual angles.
    let input = input(&s, &prior, 10, &noise, &mut rng);
    let psi = params_from_isometry(&input.start.probe_from_image);
    let phi = params_from_isometry(&input.camera_from_phantom);
    for f in &input.frames {
        let xi = params_from_isometry(&f.camera_from_probe);
        for w in s.phantom.wires() {
            let e = Point2::new(rng.random_range(0.0..400.0), rng.random_range(0.0..400.0));
            let r = check_echo_jacobian(&w.front, &w.direction(), &e, SPACING, [&psi, &xi, &phi])
                .unwrap();
            worst = worst.max(r);
        }
    }
    assert!(worst < 1e-6, "largest relative Jacobian error {worst:.2e}");
}

#[test]
fn exact_data_give_back_every_unknown() {
    let s = scene();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let prior = rig(&s, 0.0, &mut rng);
    let zero = Noise {
        corner: 0.0,
        fiducial: 0.0,
        echo: 0.0,
    };
    let input = input(&s, &prior, 12, &zero, &mut rng);
    let (r0, t0) = difference(&input.start.probe_from_image, &s.probe_from_image);
    assert!(
        t0 > 0.3 || r0 > 0.003,
        "the start must be off for the test to mean anything"
    );
    let options = JointOptions {
        variance_passes: 0,
        ..JointOptions::default()
    };
    let out = calibrate_jointly(&input, &options).unwrap();
    let (r, t) = difference(
        &out.calibration.calibration.probe_from_image,
        &s.probe_from_image,
    );
    assert!(
        t < 1e-6 && r < 1e-8,
        "probe_from_image off by {t:.2e} mm, {r:.2e} rad"
    );
    let (r, t) = difference(&out.camera_from_phantom, &s.camera_from_phantom);
    assert!(
        t < 1e-6 && r < 1e-8,
        "camera_from_phantom off by {t:.2e} mm, {r:.2e} rad"
    );
    assert!(out.echoes.rms_px < 1e-6 && out.corners.rms_px < 1e-6);
    assert_eq!(out.echoes.residuals, 12 * 9 * 2);
}

/// Over many noisy calibrations the error of `probe_from_image` is distributed as its reported covariance says:
/// the normalised squared error (NEES) averages 6, its degrees of freedom.
#[test]
fn the_covariance_describes_the_error_over_repeated_calibrations() {
    let s = scene();
    let noise = Noise {
        corner: 0.15,
        fiducial: 0.3,
        echo: 0.4,
    };
    let options = JointOptions {
        corner_sigma_px: noise.corner,
        fiducial_sigma_px: noise.fiducial,
        echo_sigma_px: noise.echo,
        variance_passes: 0,
        ..JointOptions::default()
    };
    let runs = 40;
    let mut nees = Vec::new();
    for seed in 0..runs {
        let mut rng = ChaCha8Rng::seed_from_u64(100 + seed);
        let prior = rig(&s, 1.0, &mut rng);
        let input = input(&s, &prior, 10, &noise, &mut rng);
        let out = calibrate_jointly(&input, &options).unwrap();
        let e = params_from_isometry(&out.calibration.calibration.probe_from_image)
            - params_from_isometry(&s.probe_from_image);
        let c = out.calibration.covariance.view((0, 0), (6, 6)).into_owned();
        let inv = c.try_inverse().unwrap();
        let e = nalgebra::DVector::from_column_slice(e.as_slice());
        nees.push((e.transpose() * inv * e)[(0, 0)]);
    }
    let mean = nees.iter().sum::<f64>() / runs as f64;
    // chi²(6) over 40 runs: the mean has SD sqrt(12/40) = 0.55; [4.4, 7.6] is about ±3 SD.
    assert!(
        (4.4..7.6).contains(&mean),
        "mean NEES {mean:.2} (6 expected)"
    );
}

/// Started from σ's three times too large, the variance components find the true noise levels.
#[test]
fn the_noise_levels_are_estimated_from_the_fit() {
    let s = scene();
    let noise = Noise {
        corner: 0.15,
        fiducial: 0.3,
        echo: 0.4,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let prior = rig(&s, 1.0, &mut rng);
    let input = input(&s, &prior, 30, &noise, &mut rng);
    let options = JointOptions {
        corner_sigma_px: 3.0 * noise.corner,
        fiducial_sigma_px: noise.fiducial,
        echo_sigma_px: 3.0 * noise.echo,
        ..JointOptions::default()
    };
    let out = calibrate_jointly(&input, &options).unwrap();
    for (what, got, truth) in [
        ("corner", out.corners.sigma_px, noise.corner),
        ("echo", out.echoes.sigma_px, noise.echo),
    ] {
        assert!(
            (got / truth - 1.0).abs() < 0.1,
            "{what} σ {got:.3} px for a true {truth}"
        );
    }
}
