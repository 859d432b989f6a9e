//! Undistortion over the whole image for strong barrel distortion, and its typed failure where the model is not
//! invertible.

mod common;

use lusar_camera::{CameraError, CameraModel, Distortion};
use nalgebra::{Matrix3, Point2, Point3};

/// Re-distortion residual required everywhere in the image (pixels).
const GRID_RESIDUAL_PX: f64 = 1e-9;

/// Undistorts every pixel centre and the image's outer edges (-0.5 and size - 0.5) and returns the worst re-distortion
/// residual.
fn worst_residual_over_image(camera: &CameraModel) -> f64 {
    let (w, h) = (camera.width(), camera.height());
    let mut us: Vec<f64> = (0..w).map(f64::from).collect();
    us.extend([-0.5, f64::from(w) - 0.5]);
    let mut vs: Vec<f64> = (0..h).map(f64::from).collect();
    vs.extend([-0.5, f64::from(h) - 0.5]);
    let mut worst: f64 = 0.0;
    for &v in &vs {
        for &u in &us {
            let px = Point2::new(u, v);
            let n = camera
                .undistort(&px)
                .unwrap_or_else(|e| panic!("pixel ({u}, {v}): {e}"));
            let back = camera.pixel_from_normalised(&n.coords);
            worst = worst.max((back - px).norm());
            assert!(n.coords.norm_squared() < camera.radial_limit_sq());
        }
    }
    worst
}

#[test]
fn converges_over_whole_640x480_image_at_k1_minus_0_3() {
    let camera = common::strong_camera();
    let worst = worst_residual_over_image(&camera);
    println!(
        "640x480 fx=500 k1=-0.3 k2=0.1 p1=1e-3 p2=-5e-4 k3=-0.02: worst re-distortion residual {worst:.3e} px"
    );
    assert!(worst <= GRID_RESIDUAL_PX, "worst residual {worst:e} px");
}

#[test]
fn converges_over_whole_720x486_image_at_k1_minus_0_3() {
    // The paper's laparoscope image size, fx = 700, k1 = -0.3 and a positive k3 as calibrations of wide lenses give.
    let camera = CameraModel::new(
        720,
        486,
        700.0,
        690.0,
        360.0,
        243.0,
        0.3,
        Distortion {
            k1: -0.3,
            k2: 0.08,
            p1: -8e-4,
            p2: 1.2e-3,
            k3: 0.05,
        },
    )
    .unwrap();
    let worst = worst_residual_over_image(&camera);
    println!("720x486 fx=700 k1=-0.3: worst re-distortion residual {worst:.3e} px");
    assert!(worst <= GRID_RESIDUAL_PX, "worst residual {worst:e} px");
}

#[test]
fn not_invertible_beyond_the_fold_gives_typed_error() {
    // k1 = -0.3 alone: the radial mapping r -> r (1 - 0.3 r²) peaks at r² = 1/0.9, with distorted radius
    // r_d* = sqrt(1/0.9) · 2/3 = 0.70273. Pixels farther than fx · r_d* from the principal point have no preimage.
    let fx = 500.0;
    let camera = CameraModel::new(
        640,
        480,
        fx,
        fx,
        320.0,
        240.0,
        0.0,
        Distortion {
            k1: -0.3,
            ..Distortion::NONE
        },
    )
    .unwrap();
    let rd_max = (1.0f64 / 0.9).sqrt() * 2.0 / 3.0;
    let (mut converged, mut failed) = (0usize, 0usize);
    for v in (0..480).step_by(3) {
        for u in (0..640).step_by(3) {
            let px = Point2::new(f64::from(u), f64::from(v));
            let rd = ((px.x - 320.0).powi(2) + (px.y - 240.0).powi(2)).sqrt() / fx;
            match camera.undistort(&px) {
                Ok(n) => {
                    assert!(
                        rd < rd_max,
                        "pixel ({u}, {v}) at r_d = {rd} beyond the fold converged"
                    );
                    let back = camera.pixel_from_normalised(&n.coords);
                    assert!((back - px).norm() <= GRID_RESIDUAL_PX);
                    converged += 1;
                }
                Err(CameraError::UndistortNotConverged {
                    pixel, residual_px, ..
                }) => {
                    // near the peak Newton slows down (the Jacobian vanishes there); 1e-3 in radius is ~0.35 px
                    assert!(
                        rd > rd_max * (1.0 - 1e-3),
                        "pixel ({u}, {v}) at r_d = {rd} inside the fold failed"
                    );
                    assert_eq!(pixel, [px.x, px.y]);
                    assert!(residual_px > 0.0);
                    failed += 1;
                }
                Err(e) => panic!("unexpected error {e}"),
            }
        }
    }
    assert!(
        converged > 0 && failed > 0,
        "converged {converged}, failed {failed}"
    );
    println!("k1 = -0.3 only: {converged} pixels converged, {failed} beyond the fold refused");
}

#[test]
fn batch_undistortion_and_map_agree_with_projection() {
    let camera = common::strong_camera();
    let new_k = Matrix3::new(400.0, 0.0, 320.0, 0.0, 400.0, 240.0, 0.0, 0.0, 1.0);
    let pixels: Vec<Point2<f64>> = (0..50)
        .map(|i| Point2::new(10.0 + 12.0 * f64::from(i), 5.0 + 9.5 * f64::from(i)))
        .collect();
    let out = camera.undistort_pixels(&pixels, &new_k).unwrap();
    for (px, q) in pixels.iter().zip(&out) {
        let n = camera.undistort(px).unwrap();
        assert!(
            (q.x - (400.0 * n.x + 320.0)).abs() < 1e-9
                && (q.y - (400.0 * n.y + 240.0)).abs() < 1e-9
        );
    }
    // A failing pixel fails the batch with its own coordinates.
    let weak = CameraModel::new(
        640,
        480,
        500.0,
        500.0,
        320.0,
        240.0,
        0.0,
        Distortion {
            k1: -0.3,
            ..Distortion::NONE
        },
    )
    .unwrap();
    match weak.undistort_pixels(&[Point2::new(320.0, 240.0), Point2::new(0.0, 0.0)], &new_k) {
        Err(CameraError::UndistortNotConverged { pixel, .. }) => assert_eq!(pixel, [0.0, 0.0]),
        other => panic!("expected UndistortNotConverged, got {other:?}"),
    }

    // The map sends each new pixel to the distorted pixel of the same ray; f32 storage rounds to half an ulp
    // (3e-5 px at 640), so entries agree with the f64 projection to 1e-4 px.
    let map = camera.undistort_image_map(&new_k, 640, 480).unwrap();
    let k_inv = new_k.try_inverse().unwrap();
    for v in (0..480).step_by(7) {
        for u in (0..640).step_by(7) {
            let ray = k_inv * nalgebra::Vector3::new(f64::from(u), f64::from(v), 1.0);
            let expected = camera.project(&Point3::from(ray)).unwrap();
            let e = map.get(u, v).unwrap();
            assert!(
                (f64::from(e[0]) - expected.x).abs() < 1e-4
                    && (f64::from(e[1]) - expected.y).abs() < 1e-4
            );
            // and undistorting the source gives the new pixel back
            let back = camera.undistort_pixels(&[expected], &new_k).unwrap()[0];
            assert!((back - Point2::new(f64::from(u), f64::from(v))).norm() < 1e-8);
        }
    }
}
