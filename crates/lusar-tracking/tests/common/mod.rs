//! Shared test fixtures: the narrow rig, the 22 reconstruction-like poses, synthetic observations, and stereo pairs
//! rendered by the virtual lab (`lusar_sim::PairRenderer`) through a test's own rig.
#![allow(dead_code)]

pub mod focus;

use lusar_camera::{CameraModel, Distortion, StereoRig};
use lusar_geometry::rotation::{EulerOrder, rotation_from_euler};
use lusar_sim::{Lab, PairRenderer, RigSpec};
use lusar_tracking::{MarkerObservations, PointObservation, ProbeMarker, Side};
use lusar_vision::GreyImage;
use nalgebra::{Isometry3, Point2, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// Image size of the narrow rig (the da Vinci's SD cameras).
pub const WIDTH: u32 = 720;
/// Image height.
pub const HEIGHT: u32 = 486;
/// Focal length (px): a wide-angle lens on 720x486.
pub const F_PX: f64 = 430.0;
/// Baseline (mm).
pub const BASELINE_MM: f64 = 5.0;

/// The narrow stereo rig: 5 mm baseline, barrel distortion, slightly different cameras.
pub fn narrow_rig() -> StereoRig {
    let left = CameraModel::new(
        WIDTH,
        HEIGHT,
        F_PX,
        F_PX * 1.002,
        359.5,
        242.5,
        0.0,
        Distortion::from_array([-0.30, 0.12, 0.0, 0.0, 0.0]),
    )
    .unwrap();
    let right = CameraModel::new(
        WIDTH,
        HEIGHT,
        F_PX * 0.998,
        F_PX,
        361.0,
        241.0,
        0.0,
        Distortion::from_array([-0.29, 0.11, 0.0, 0.0, 0.0]),
    )
    .unwrap();
    let right_from_left = Isometry3::from_parts(
        Translation3::new(-BASELINE_MM, 0.02, 0.05),
        UnitQuaternion::from_scaled_axis(Vector3::new(0.002, 0.004, -0.001)),
    );
    StereoRig::new(left, right, right_from_left).unwrap()
}

/// The pose around which the 22 poses are drawn: the probe's top towards the camera, the marker ~100 mm away.
pub fn base_pose() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 110.0),
        UnitQuaternion::identity(),
    )
}

/// The 22 reconstruction-like poses: position jitter within 6 x 8 x 10 mm, rotations within ±22/16/28 degrees
/// (about x, y, z) around [`base_pose`].
pub fn reconstruction_poses(seed: u64) -> Vec<Isometry3<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..22)
        .map(|_| {
            let t = Vector3::new(
                rng.random_range(-3.0..3.0),
                rng.random_range(-4.0..4.0),
                rng.random_range(-5.0..5.0),
            );
            let a = [
                rng.random_range(-22.0f64..22.0).to_radians(),
                rng.random_range(-16.0f64..16.0).to_radians(),
                rng.random_range(-28.0f64..28.0).to_radians(),
            ];
            let r = rotation_from_euler(EulerOrder::Xyz, a);
            let b = base_pose();
            Isometry3::from_parts(
                Translation3::from(b.translation.vector + t),
                UnitQuaternion::from_rotation_matrix(&r) * b.rotation,
            )
        })
        .collect()
}

/// Exact projections of every marker point that faces the camera and falls inside the image, in both cameras.
pub fn exact_observations(
    rig: &StereoRig,
    marker: &ProbeMarker,
    camera_from_probe: &Isometry3<f64>,
) -> MarkerObservations {
    let mut pts = Vec::new();
    for p in marker.points() {
        let mut sides = [None, None];
        for (k, (cam, c_from_l)) in [
            (&rig.left, Isometry3::identity()),
            (&rig.right, rig.right_from_left),
        ]
        .into_iter()
        .enumerate()
        {
            let c_from_probe = c_from_l * camera_from_probe;
            let pc = c_from_probe * p.position;
            let n = c_from_probe.rotation * p.normal;
            if n.dot(&pc.coords) >= 0.0 {
                continue;
            }
            if let Ok(px) = cam.project(&pc)
                && px.x > 2.0
                && px.y > 2.0
                && px.x < WIDTH as f64 - 3.0
                && px.y < HEIGHT as f64 - 3.0
            {
                sides[k] = Some(px);
            }
        }
        if sides[0].is_some() || sides[1].is_some() {
            pts.push(PointObservation {
                id: p.id,
                left: sides[0],
                right: sides[1],
            });
        }
    }
    MarkerObservations::from_points(marker, pts).unwrap()
}

/// `exact` with Gaussian noise of `sigma` px per axis added to every pixel.
pub fn noisy(exact: &MarkerObservations, sigma: f64, rng: &mut ChaCha8Rng) -> MarkerObservations {
    let n = Normal::new(0.0, sigma).unwrap();
    let mut jitter = |p: Point2<f64>| Point2::new(p.x + n.sample(rng), p.y + n.sample(rng));
    let pts: Vec<PointObservation> = exact
        .points()
        .iter()
        .map(|p| PointObservation {
            id: p.id,
            left: p.left.map(&mut jitter),
            right: p.right.map(&mut jitter),
        })
        .collect();
    let mut out = MarkerObservations::new();
    for p in pts {
        let p: PointObservation = p;
        if let Some(l) = p.left {
            out.set(p.id, Side::Left, l);
        }
        if let Some(r) = p.right {
            out.set(p.id, Side::Right, r);
        }
    }
    out
}

/// Distance (mm) at which the rendered pairs are focused: the tests' poses put the marker about this far away.
pub const RENDER_FOCUS_MM: f64 = 110.0;

/// The virtual lab's image of a frame as the detector takes it.
pub fn grey(f: &lusar_sim::GreyFrame) -> GreyImage {
    GreyImage::from_raw(f.width(), f.height(), f.data().to_vec()).unwrap()
}

/// The left and right images of the virtual lab's probe (`ProbeMarker::paper` on its body, with tape) at
/// `camera_from_probe` (left camera) through `rig`, exposed as the lab's narrow rig focused at
/// [`RENDER_FOCUS_MM`] (lighting, defocus and in-focus blur, vignetting, sensor noise); `seed` drives the noise.
pub fn render_stereo(
    rig: &StereoRig,
    camera_from_probe: &Isometry3<f64>,
    seed: u64,
) -> (GreyImage, GreyImage) {
    let lab = Lab::paper().unwrap();
    assert_eq!(lab.models.marker, ProbeMarker::paper());
    let renderer = PairRenderer::new(rig, lab.exposure(&RigSpec::narrow(RENDER_FOCUS_MM))).unwrap();
    let (l, r) = renderer
        .render_probe(&lab, camera_from_probe, None, seed)
        .unwrap();
    (grey(&l), grey(&r))
}

/// The speed benchmark's rig (narrow, distorted), shared by `benches/track.rs` and `tests/roi_path.rs`.
pub fn bench_rig() -> StereoRig {
    let cam = |fx: f64, k1: f64| {
        CameraModel::new(
            720,
            486,
            fx,
            fx,
            359.5,
            242.5,
            0.0,
            Distortion::from_array([k1, 0.12, 0.0, 0.0, 0.0]),
        )
        .unwrap()
    };
    StereoRig::new(
        cam(430.0, -0.30),
        cam(429.0, -0.29),
        Isometry3::from_parts(
            Translation3::new(-5.0, 0.02, 0.05),
            UnitQuaternion::identity(),
        ),
    )
    .unwrap()
}
