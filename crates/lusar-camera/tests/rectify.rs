//! Bouguet rectification on a synthetic rig: rows agree, Q reprojects, maps stay inside the source images.

use lusar_camera::{CameraModel, Distortion, PixelRect, RectifyScaling, Side, StereoRig};
use nalgebra::{Isometry3, Point2, Point3, Translation3, UnitQuaternion, Vector3};

/// Noise-free rectified corresponding points must share a row to this (pixels): undistortion converges to ~1e-13 px
/// and the rest is closed-form.
const ROW_AGREEMENT_PX: f64 = 1e-9;
/// Map entries are `f32`: half an ulp at 640 is 3e-5 px.
const MAP_F32_PX: f64 = 1e-4;

fn rig() -> StereoRig {
    // A laparoscope-like rig: 5 mm baseline would be realistic, but the geometry is scale-free; use the OpenCV sample's
    // shape (baseline along -x) with a rotation of a few degrees and strong distortion.
    let left = CameraModel::new(
        640,
        480,
        530.0,
        531.0,
        338.0,
        236.0,
        0.0,
        Distortion {
            k1: -0.28,
            k2: 0.03,
            p1: 1e-3,
            p2: -1e-4,
            k3: 0.15,
        },
    )
    .unwrap();
    let right = CameraModel::new(
        640,
        480,
        537.0,
        536.5,
        327.0,
        249.0,
        0.0,
        Distortion {
            k1: -0.3,
            k2: 0.15,
            p1: -8e-4,
            p2: 3e-4,
            k3: -0.066,
        },
    )
    .unwrap();
    let right_from_left = Isometry3::from_parts(
        Translation3::new(-5.0, 0.2, -0.3),
        UnitQuaternion::from_scaled_axis(Vector3::new(0.02, -0.05, 0.01)),
    );
    StereoRig::new(left, right, right_from_left).unwrap()
}

/// Scene points seen by both cameras (inside both images).
fn scene(rig: &StereoRig) -> Vec<Point3<f64>> {
    let mut pts = Vec::new();
    for i in 0..15 {
        for j in 0..11 {
            let z = 40.0 + 7.0 * f64::from((i * 7 + j * 3) % 11);
            let p = Point3::new(
                (f64::from(i) - 7.0) * 0.075 * z,
                (f64::from(j) - 5.0) * 0.08 * z,
                z,
            );
            let (Ok(l), Ok(r)) = (
                rig.left.project(&p),
                rig.right.project(&(rig.right_from_left * p)),
            ) else {
                continue;
            };
            if rig.left.contains_pixel(l.x, l.y) && rig.right.contains_pixel(r.x, r.y) {
                pts.push(p);
            }
        }
    }
    assert!(pts.len() > 100, "only {} points in view", pts.len());
    pts
}

#[test]
fn rectified_rows_agree_and_q_reprojects() {
    let rig = rig();
    for scaling in [RectifyScaling::ValidOnly, RectifyScaling::AllSource] {
        let rect = rig.rectify(scaling).unwrap();
        // R2 x_r = R1 x_l + T' with T' along x only
        let t_rect = rect.rectified_from_right * rig.right_from_left.translation.vector;
        assert!(
            t_rect.y.abs() < 1e-12 && t_rect.z.abs() < 1e-12,
            "T' = {t_rect:?}"
        );
        assert!(
            (t_rect.x - rect.rectified_tx).abs() < 1e-12
                && (rect.rectified_tx.abs() - rig.baseline()).abs() < 1e-12
        );
        let r_rel = rect.rectified_from_right * rig.right_from_left.rotation.to_rotation_matrix();
        assert!((r_rel.matrix() - rect.rectified_from_left.matrix()).amax() < 1e-14);

        let pts = scene(&rig);
        let left_px: Vec<Point2<f64>> = pts.iter().map(|p| rig.left.project(p).unwrap()).collect();
        let right_px: Vec<Point2<f64>> = pts
            .iter()
            .map(|p| rig.right.project(&(rig.right_from_left * p)).unwrap())
            .collect();
        let l = rect.rectify_pixels(Side::Left, &left_px).unwrap();
        let r = rect.rectify_pixels(Side::Right, &right_px).unwrap();
        let mut worst_row: f64 = 0.0;
        let mut worst_q: f64 = 0.0;
        for ((p, a), b) in pts.iter().zip(&l).zip(&r) {
            worst_row = worst_row.max((a.y - b.y).abs());
            let q = rect.reproject(a.x, a.y, a.x - b.x).unwrap();
            let expected = rect.rectified_from_left * p;
            worst_q = worst_q.max((q - expected).norm() / expected.coords.norm());
            // P1 projects the rectified-left point to the rectified pixel
            let h = rect.p1 * expected.to_homogeneous();
            assert!((h.x / h.z - a.x).abs() < 1e-9 && (h.y / h.z - a.y).abs() < 1e-9);
            // P2 too, for the same point in rectified-left coordinates
            let h2 = rect.p2 * expected.to_homogeneous();
            assert!((h2.x / h2.z - b.x).abs() < 1e-8 && (h2.y / h2.z - b.y).abs() < 1e-9);
        }
        println!(
            "{scaling:?}: f = {:.3}, worst row difference {worst_row:.2e} px, worst Q relative error {worst_q:.2e}",
            rect.new_k[(0, 0)]
        );
        assert!(
            worst_row <= ROW_AGREEMENT_PX,
            "row difference {worst_row:e}"
        );
        assert!(worst_q < 1e-10, "Q reprojection relative error {worst_q:e}");
        assert!(rect.reproject(100.0, 100.0, 0.0).is_none());
    }
}

#[test]
fn valid_only_maps_stay_inside_source_and_crop_no_more_than_needed() {
    let rig = rig();
    let rect = rig.rectify(RectifyScaling::ValidOnly).unwrap();
    let mut closest_to_border = f64::INFINITY;
    for (side, camera) in [(Side::Left, &rig.left), (Side::Right, &rig.right)] {
        let map = rect.map(side).unwrap();
        assert_eq!((map.width, map.height), (640, 480));
        let (w, h) = (
            f64::from(camera.width() - 1),
            f64::from(camera.height() - 1),
        );
        for v in 0..map.height {
            for u in 0..map.width {
                let e = map
                    .get(u, v)
                    .unwrap_or_else(|| panic!("{side:?} ({u}, {v}) has no source"));
                let (x, y) = (f64::from(e[0]), f64::from(e[1]));
                assert!(
                    x >= -MAP_F32_PX
                        && y >= -MAP_F32_PX
                        && x <= w + MAP_F32_PX
                        && y <= h + MAP_F32_PX,
                    "{side:?} ({u}, {v}) -> ({x}, {y}) outside the source image"
                );
                closest_to_border = closest_to_border.min(x).min(y).min(w - x).min(h - y);
                // the map's source, rectified, is the map's pixel again
                if u % 37 == 0 && v % 29 == 0 {
                    let back = rect.rectify_pixels(side, &[Point2::new(x, y)]).unwrap()[0];
                    // f32 rounding of the source (MAP_F32_PX) times the local magnification of rectification (< 2)
                    assert!(
                        (back - Point2::new(f64::from(u), f64::from(v))).norm() < 2.0 * MAP_F32_PX
                    );
                }
            }
        }
    }
    println!("ValidOnly: closest map entry to the source border {closest_to_border:.2e} px");
    // alpha = 0 crops no more than OpenCV's rule needs: the image just fits inside both cameras' inner rectangles (one
    // side on one side of one; OpenCV's rectangle sides are independent, so the point that bounds a side may lie
    // beyond the image's corner, and the map then keeps a fraction of a pixel from the source border). So both valid
    // regions are the whole image, and the slightest wider view (alpha > 0) loses some of it.
    let image = PixelRect {
        x0: 0.0,
        y0: 0.0,
        x1: 639.0,
        y1: 479.0,
    };
    for side in [Side::Left, Side::Right] {
        assert_eq!(
            rect.valid_region(side).unwrap().pixel_roi(),
            Some((0, 0, 640, 480)),
            "{side:?}"
        );
    }
    let wider = rig.rectify(RectifyScaling::Alpha(1e-3)).unwrap();
    let lost = [Side::Left, Side::Right]
        .iter()
        .map(|s| {
            let r = wider.valid_region(*s).unwrap();
            r.x0.max(r.y0).max(image.x1 - r.x1).max(image.y1 - r.y1)
        })
        .fold(0.0, f64::max);
    println!("alpha = 1e-3: the valid region loses up to {lost:.3e} px of the image");
    assert!(lost > 0.0 && lost < 1.0, "lost {lost} px");
}

#[test]
fn all_source_keeps_every_source_pixel() {
    let rig = rig();
    let rect = rig.rectify(RectifyScaling::AllSource).unwrap();
    let (w, h) = (f64::from(rect.width - 1), f64::from(rect.height - 1));
    let tol = 1e-6;
    for (side, camera) in [(Side::Left, &rig.left), (Side::Right, &rig.right)] {
        let border: Vec<Point2<f64>> = (0..camera.width())
            .flat_map(|u| {
                [
                    Point2::new(f64::from(u), 0.0),
                    Point2::new(f64::from(u), f64::from(camera.height() - 1)),
                ]
            })
            .chain((0..camera.height()).flat_map(|v| {
                [
                    Point2::new(0.0, f64::from(v)),
                    Point2::new(f64::from(camera.width() - 1), f64::from(v)),
                ]
            }))
            .collect();
        for q in rect.rectify_pixels(side, &border).unwrap() {
            assert!(
                q.x >= -tol && q.y >= -tol && q.x <= w + tol && q.y <= h + tol,
                "{side:?}: {q:?} outside"
            );
        }
    }
}

#[test]
fn vertical_rig_is_refused() {
    let r = rig();
    let vertical = StereoRig::new(
        r.left.clone(),
        r.right.clone(),
        Isometry3::translation(0.1, -5.0, 0.0),
    )
    .unwrap();
    assert!(vertical.rectify(RectifyScaling::ValidOnly).is_err());
}
