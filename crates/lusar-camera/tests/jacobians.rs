//! Projection and undistortion round trips, and every analytic Jacobian against central finite differences.
//!
//! Tolerance: each Jacobian column must agree with its central difference to 1e-6 relative, plus the rounding bound
//! of a central difference, `FD_ROUNDING · |pixel| / h` (the pixel is computed to ~1 ulp; dividing the difference of
//! two such values by `2h` amplifies that to `eps · |pixel| / h`). Steps: the pixel is affine in each intrinsic
//! separately, so a central difference is exact up to rounding at any step and a large step (1e-3 relative) is used;
//! for the point and the pose, `h = 1e-6 · max(1, |value|)` balances truncation (`h² f'''/6`, ~1e-10 here) and
//! rounding.

mod common;

use lusar_camera::{CameraModel, Distortion, IntrinsicParams, NUM_INTRINSICS};
use lusar_geometry::transform::isometry_from_params;
use nalgebra::{DMatrix, Point2, Point3, Vector6};
use proptest::prelude::*;

/// Relative agreement required of every Jacobian column.
const JACOBIAN_RELATIVE_TOLERANCE: f64 = 1e-6;
/// Multiple of machine epsilon allowed for the rounding of each pixel value in a central difference.
const FD_ROUNDING: f64 = 8.0 * f64::EPSILON;
/// Re-distortion residual required of undistortion (pixels).
const ROUND_TRIP_PX: f64 = 1e-9;

/// Camera intrinsics in realistic ranges for laparoscopes and the OpenCV sample (fx 400-1200, barrel k1 down to -0.3).
fn camera_strategy() -> impl Strategy<Value = CameraModel> {
    (
        400.0..1200.0f64,
        0.97..1.03f64,
        -30.0..30.0f64,
        -30.0..30.0f64,
        -1.0..1.0f64,
        -0.3..0.05f64,
        0.0..0.2f64,
        -2e-3..2e-3f64,
        -2e-3..2e-3f64,
        -0.05..0.2f64,
    )
        .prop_map(|(fx, aspect, dcx, dcy, skew, k1, k2, p1, p2, k3)| {
            CameraModel::new(
                640,
                480,
                fx,
                fx * aspect,
                319.5 + dcx,
                239.5 + dcy,
                skew,
                Distortion { k1, k2, p1, p2, k3 },
            )
            .unwrap()
        })
}

/// A camera-frame point in the field of view of the camera's pinhole image, kept to 80% of the fold radius².
fn point_in_view(camera: &CameraModel, sx: f64, sy: f64, z: f64) -> Point3<f64> {
    let mut x = sx * 320.0 / camera.fx();
    let mut y = sy * 240.0 / camera.fy();
    let r2 = x * x + y * y;
    let cap = 0.8 * camera.radial_limit_sq();
    if r2 > cap {
        let s = (cap / r2).sqrt();
        x *= s;
        y *= s;
    }
    Point3::new(x * z, y * z, z)
}

fn step(value: f64) -> f64 {
    1e-6 * value.abs().max(1.0)
}

/// Checks an analytic Jacobian (2 x n) against central differences of `f` (which maps parameters to a pixel).
fn check_columns(
    name: &str,
    analytic: &DMatrix<f64>,
    x0: &[f64],
    steps: &[f64],
    f: impl Fn(&[f64]) -> Point2<f64>,
) {
    for c in 0..x0.len() {
        let h = steps[c];
        let mut plus = x0.to_vec();
        plus[c] += h;
        let mut minus = x0.to_vec();
        minus[c] -= h;
        let (fp, fm) = (f(&plus), f(&minus));
        let fd = (fp - fm) / (2.0 * h);
        let a = analytic.column(c);
        let err = ((a[0] - fd.x).powi(2) + (a[1] - fd.y).powi(2)).sqrt();
        let norm = (a[0] * a[0] + a[1] * a[1]).sqrt();
        let rounding = FD_ROUNDING * fp.coords.abs().max() / h;
        assert!(
            err <= JACOBIAN_RELATIVE_TOLERANCE * norm + rounding,
            "{name} column {c}: analytic ({}, {}) vs FD ({}, {}), err {err:e}, norm {norm:e}",
            a[0],
            a[1],
            fd.x,
            fd.y
        );
    }
}

fn as_dmatrix<const C: usize>(m: &nalgebra::SMatrix<f64, 2, C>) -> DMatrix<f64> {
    DMatrix::from_column_slice(2, C, m.as_slice())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn camera_point_jacobians_match_finite_differences(
        camera in camera_strategy(), sx in -1.0..1.0f64, sy in -1.0..1.0f64, z in 50.0..500.0f64,
    ) {
        let p = point_in_view(&camera, sx, sy, z);
        let proj = camera.project_with_jacobians(&p).unwrap();
        let (px, d_point) = camera.project_with_point_jacobian(&p).unwrap();
        prop_assert_eq!(px, proj.pixel);
        prop_assert_eq!(d_point, proj.d_point);

        let x0 = [p.x, p.y, p.z];
        let steps: Vec<f64> = x0.iter().map(|v| step(*v)).collect();
        check_columns("d_point", &as_dmatrix(&proj.d_point), &x0, &steps, |q| {
            camera.project(&Point3::new(q[0], q[1], q[2])).unwrap()
        });

        let params = camera.to_params();
        let steps: Vec<f64> = params.iter().map(|v| 1e-3 * v.abs().max(1.0)).collect();
        check_columns("d_intrinsics", &as_dmatrix(&proj.d_intrinsics), params.as_slice(), &steps, |q| {
            let c = CameraModel::from_params(640, 480, &IntrinsicParams::from_column_slice(q)).unwrap();
            c.project(&p).unwrap()
        });
    }

    #[test]
    fn world_point_jacobians_match_finite_differences(
        camera in camera_strategy(),
        rx in -2.0..2.0f64, ry in -2.0..2.0f64, rz in -2.0..2.0f64,
        sx in -1.0..1.0f64, sy in -1.0..1.0f64, z in 80.0..500.0f64,
        bx in -50.0..50.0f64, by in -50.0..50.0f64, bz in -20.0..20.0f64,
    ) {
        // Choose the pose, then a world point whose camera-frame image is in view.
        let rotation_only = isometry_from_params(&Vector6::new(rx, ry, rz, 0.0, 0.0, 0.0));
        let p_cam = point_in_view(&camera, sx, sy, z);
        let p_world = Point3::new(bx, by, bz);
        // t = p_cam - R p_world so that camera_from_world * p_world = p_cam
        let t = p_cam.coords - rotation_only.rotation * p_world.coords;
        let pose = Vector6::new(rx, ry, rz, t.x, t.y, t.z);

        let wp = camera.project_world_with_jacobians(&pose, &p_world).unwrap();
        let direct = camera.project(&p_cam).unwrap();
        prop_assert!((wp.pixel - direct).norm() < 1e-9);

        let steps: Vec<f64> = pose.iter().map(|v| step(*v)).collect();
        check_columns("d_pose", &as_dmatrix(&wp.d_pose), pose.as_slice(), &steps, |q| {
            let iso = isometry_from_params(&Vector6::from_column_slice(q));
            camera.project(&(iso * p_world)).unwrap()
        });
        let x0 = [p_world.x, p_world.y, p_world.z];
        let steps: Vec<f64> = x0.iter().map(|v| step(*v)).collect();
        let iso = isometry_from_params(&pose);
        check_columns("d_world_point", &as_dmatrix(&wp.d_point), &x0, &steps, |q| {
            camera.project(&(iso * Point3::new(q[0], q[1], q[2]))).unwrap()
        });
        let params = camera.to_params();
        let steps: Vec<f64> = params.iter().map(|v| 1e-3 * v.abs().max(1.0)).collect();
        prop_assert_eq!(steps.len(), NUM_INTRINSICS);
        check_columns("d_intrinsics (world)", &as_dmatrix(&wp.d_intrinsics), params.as_slice(), &steps, |q| {
            let c = CameraModel::from_params(640, 480, &IntrinsicParams::from_column_slice(q)).unwrap();
            c.project(&(iso * p_world)).unwrap()
        });
    }

    #[test]
    fn projection_undistortion_round_trip(
        camera in camera_strategy(), sx in -1.0..1.0f64, sy in -1.0..1.0f64, z in 10.0..1000.0f64,
    ) {
        let p = point_in_view(&camera, sx, sy, z);
        let px = camera.project(&p).unwrap();
        let n = camera.undistort(&px).unwrap();
        // re-distorting gives the pixel back
        let again = camera.pixel_from_normalised(&n.coords);
        prop_assert!((again - px).norm() <= ROUND_TRIP_PX, "residual {:e}", (again - px).norm());
        // and the undistorted point is the original direction
        prop_assert!((n.x - p.x / p.z).abs() < 1e-9 && (n.y - p.y / p.z).abs() < 1e-9);
    }
}

#[test]
fn jacobian_at_k1_minus_0_3_image_corner() {
    // Deterministic check at the strongest distortion and the far corner of the image.
    let camera = common::strong_camera();
    let n = camera.undistort(&Point2::new(639.0, 479.0)).unwrap();
    let p = Point3::new(n.x * 200.0, n.y * 200.0, 200.0);
    let proj = camera.project_with_jacobians(&p).unwrap();
    assert!((proj.pixel - Point2::new(639.0, 479.0)).norm() < ROUND_TRIP_PX);
    let x0 = [p.x, p.y, p.z];
    let steps: Vec<f64> = x0.iter().map(|v| step(*v)).collect();
    check_columns(
        "d_point corner",
        &as_dmatrix(&proj.d_point),
        &x0,
        &steps,
        |q| camera.project(&Point3::new(q[0], q[1], q[2])).unwrap(),
    );
}
