//! Rectification of rigs whose distortion folds inside the image (issue 14): a wide-angle scope (k1 = -0.3 alone) and
//! OpenCV's stereo sample calibrated from its first 6 to 10 pairs only (the fitted k3 < 0 folds at the corners). The
//! whole-image rectification never fails; pixels beyond the fold are left out of the valid regions and have no source
//! in the maps; asking for one such pixel is still the typed error.
//!
//! The OpenCV sample through `lusar-testdata`: with `LUSAR_DATA` set a missing file fails; unset and absent, SKIP.

mod common;

use std::path::PathBuf;

use lusar_camera::calibration::{CalibrationView, MonoOptions, StereoOptions, calibrate_stereo};
use lusar_camera::{
    CameraError, CameraModel, Distortion, PixelRect, Rectification, RectifyScaling, Side, StereoRig,
};
use nalgebra::{Isometry3, Point2, Point3, Translation3, UnitQuaternion, Vector3};

const PAIRS: [u32; 13] = [1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14];
/// The failing subsets: the first 6 to 10 pairs.
const FEW_PAIRS: std::ops::RangeInclusive<usize> = 6..=10;
/// Map entries are `f32`: half an ulp at 640 is 3e-5 px.
const MAP_F32_PX: f64 = 1e-4;

/// A scope-like rig with k1 = -0.3 alone: `r_d = r - 0.3 r³` peaks at r_d = 0.7027, 351 px from the centre at
/// f = 500, so each image's corners (~400 px away) are beyond the fold.
fn folded_rig() -> StereoRig {
    let camera = |cx: f64, cy: f64| {
        CameraModel::new(
            640,
            480,
            500.0,
            500.0,
            cx,
            cy,
            0.0,
            Distortion {
                k1: -0.3,
                ..Distortion::NONE
            },
        )
        .unwrap()
    };
    StereoRig::new(
        camera(322.0, 238.0),
        camera(317.0, 243.0),
        Isometry3::from_parts(
            Translation3::new(-5.0, 0.1, 0.2),
            UnitQuaternion::from_scaled_axis(Vector3::new(0.01, -0.03, 0.005)),
        ),
    )
    .unwrap()
}

/// The image corners beyond a camera's fold (they do not undistort).
fn folded_corners(c: &CameraModel) -> usize {
    let (w, h) = (f64::from(c.width() - 1), f64::from(c.height() - 1));
    [(0.0, 0.0), (w, 0.0), (0.0, h), (w, h)]
        .iter()
        .filter(|(u, v)| c.undistort(&Point2::new(*u, *v)).is_err())
        .count()
}

/// Checks every rectified pixel centre inside `region` (all of the image for `None`): its map entry exists, lies
/// inside the source image, and undistorts (is inside the fold). Returns how many pixels were checked.
fn region_has_valid_sources(rect: &Rectification, side: Side, region: Option<PixelRect>) -> usize {
    let (camera, map) = (
        match side {
            Side::Left => &rect.left,
            Side::Right => &rect.right,
        },
        rect.map(side).unwrap(),
    );
    let region = region.unwrap_or(PixelRect {
        x0: 0.0,
        y0: 0.0,
        x1: f64::from(rect.width - 1),
        y1: f64::from(rect.height - 1),
    });
    let (c0, r0, nc, nr) = region.pixel_roi().expect("a non-empty valid region");
    let (c1, r1) = (c0 + nc - 1, r0 + nr - 1);
    let (w, h) = (camera.width(), camera.height());
    let mut n = 0;
    for v in r0..=r1 {
        for u in c0..=c1 {
            let e = map
                .get(u, v)
                .unwrap_or_else(|| panic!("{side:?} ({u}, {v}) has no source (beyond the fold)"));
            let (x, y) = (f64::from(e[0]), f64::from(e[1]));
            assert!(
                x >= -MAP_F32_PX
                    && y >= -MAP_F32_PX
                    && x <= f64::from(w - 1) + MAP_F32_PX
                    && y <= f64::from(h - 1) + MAP_F32_PX,
                "{side:?} ({u}, {v}) -> ({x}, {y}) outside the source image"
            );
            if u % 7 == 0 && v % 7 == 0 {
                let px = Point2::new(
                    x.clamp(0.0, f64::from(w - 1)),
                    y.clamp(0.0, f64::from(h - 1)),
                );
                camera
                    .undistort(&px)
                    .unwrap_or_else(|e| panic!("{side:?} ({u}, {v}) -> {px:?}: {e}"));
            }
            n += 1;
        }
    }
    n
}

/// Checks that every valid source pixel of the border, and the fold where it crosses the image, appears inside the
/// rectified image (alpha = 1). Returns how many border pixels were beyond the fold.
fn all_valid_sources_are_kept(rect: &Rectification, side: Side) -> usize {
    let camera = match side {
        Side::Left => &rect.left,
        Side::Right => &rect.right,
    };
    let (w, h) = (camera.width(), camera.height());
    let mut border: Vec<Point2<f64>> = (0..w)
        .flat_map(|u| [(f64::from(u), 0.0), (f64::from(u), f64::from(h - 1))])
        .chain((0..h).flat_map(|v| [(0.0, f64::from(v)), (f64::from(w - 1), f64::from(v))]))
        .map(|(u, v)| Point2::new(u, v))
        .collect();
    // the fold curve, just inside it, where it is inside the image
    let r = camera.radial_limit_sq().sqrt() * (1.0 - 1e-9);
    if r.is_finite() {
        border.extend(
            (0..3600)
                .map(|i| f64::from(i) * std::f64::consts::TAU / 3600.0)
                .map(|t| {
                    camera
                        .project(&Point3::new(r * t.cos(), r * t.sin(), 1.0))
                        .unwrap()
                })
                .filter(|p| camera.contains_pixel(p.x, p.y) && p.x >= 0.0 && p.y >= 0.0)
                .filter(|p| p.x <= f64::from(w - 1) && p.y <= f64::from(h - 1)),
        );
    }
    let (tol, bw, bh) = (1e-6, f64::from(rect.width - 1), f64::from(rect.height - 1));
    let mut beyond = 0;
    for p in &border {
        match rect.rectify_pixels(side, &[*p]) {
            Ok(q) => {
                let q = q[0];
                assert!(
                    q.x >= -tol && q.y >= -tol && q.x <= bw + tol && q.y <= bh + tol,
                    "{side:?}: source {p:?} -> {q:?} outside the rectified image"
                );
            }
            Err(CameraError::UndistortNotConverged { .. }) => beyond += 1,
            Err(e) => panic!("{side:?}: {p:?}: {e}"),
        }
    }
    beyond
}

#[test]
fn a_rig_folding_at_its_corners_rectifies_and_keeps_only_valid_pixels() {
    let rig = folded_rig();
    assert_eq!(folded_corners(&rig.left), 4);
    assert_eq!(folded_corners(&rig.right), 4);
    for scaling in [
        RectifyScaling::ValidOnly,
        RectifyScaling::Alpha(0.5),
        RectifyScaling::AllSource,
    ] {
        let rect = rig
            .rectify(scaling)
            .unwrap_or_else(|e| panic!("{scaling:?}: {e}"));
        for side in [Side::Left, Side::Right] {
            let region = rect.valid_region(side).unwrap();
            let n = region_has_valid_sources(&rect, side, Some(region));
            println!(
                "{scaling:?} {side:?}: f {:.2}, valid region [{:.2}, {:.2}] x [{:.2}, {:.2}], {n} pixels with a valid source",
                rect.new_k[(0, 0)],
                region.x0,
                region.x1,
                region.y0,
                region.y1
            );
            assert!(n > 100_000, "{n}");
        }
    }
    let valid = rig.rectify(RectifyScaling::ValidOnly).unwrap();
    for side in [Side::Left, Side::Right] {
        assert_eq!(region_has_valid_sources(&valid, side, None), 640 * 480);
    }
    let all = rig.rectify(RectifyScaling::AllSource).unwrap();
    let mut no_source = 0;
    for side in [Side::Left, Side::Right] {
        let beyond = all_valid_sources_are_kept(&all, side);
        assert!(beyond > 0, "{side:?}: no border pixel beyond the fold");
        let map = all.map(side).unwrap();
        no_source += (0..480)
            .flat_map(|v| (0..640).map(move |u| (u, v)))
            .filter(|&(u, v)| map.get(u, v).is_none())
            .count();
    }
    // alpha = 1 reaches the fold, so some rectified pixels (beyond it) have no source at all
    println!("AllSource: {no_source} rectified pixels beyond the fold (no source)");
    assert!(no_source > 0);
}

#[test]
fn a_pixel_beyond_the_fold_is_still_a_typed_error() {
    let rig = folded_rig();
    let rect = rig.rectify(RectifyScaling::ValidOnly).unwrap();
    for side in [Side::Left, Side::Right] {
        match rect.rectify_pixels(side, &[Point2::new(320.0, 240.0), Point2::new(0.0, 0.0)]) {
            Err(CameraError::UndistortNotConverged {
                pixel, residual_px, ..
            }) => {
                assert_eq!(pixel, [0.0, 0.0]);
                assert!(residual_px > 1.0, "residual {residual_px} px");
            }
            other => panic!("{side:?}: expected UndistortNotConverged, got {other:?}"),
        }
    }
    assert!(matches!(
        rig.left.undistort(&Point2::new(639.0, 479.0)),
        Err(CameraError::UndistortNotConverged { .. })
    ));
    assert!(matches!(
        rig.rectify(RectifyScaling::Alpha(1.5)),
        Err(CameraError::InvalidParameter { name: "alpha", .. })
    ));
    assert!(rig.rectify(RectifyScaling::Alpha(f64::NAN)).is_err());
}

fn reference_dir() -> Option<PathBuf> {
    let yml =
        lusar_testdata::data_file("opencv-stereo/opencv-4.10-reference/results_opencv-4.10.0.yml")?;
    yml.parent().map(PathBuf::from)
}

/// The 9x6 board in squares, OpenCV's row-major order.
fn board() -> Vec<Point3<f64>> {
    (0..6)
        .flat_map(|r| (0..9).map(move |c| Point3::new(f64::from(c), f64::from(r), 0.0)))
        .collect()
}

#[test]
fn opencv_sample_from_few_pairs_rectifies_despite_its_fold() {
    let Some(dir) = reference_dir() else { return };
    let views = |side: &str, n: usize| -> Vec<CalibrationView> {
        PAIRS[..n]
            .iter()
            .map(|i| {
                let pts =
                    common::read_points(&dir.join(format!("corners_{side}/{side}{i:02}.txt")));
                CalibrationView::new(format!("{i:02}"), board(), pts)
            })
            .collect()
    };
    let mut folded_fits = 0;
    for n in FEW_PAIRS {
        let cal = calibrate_stereo(
            &views("left", n),
            &views("right", n),
            640,
            480,
            &MonoOptions::default(),
            &StereoOptions::default(),
        )
        .unwrap();
        let rig = cal.rig().unwrap();
        let folds = (folded_corners(&rig.left), folded_corners(&rig.right));
        if folds.0 + folds.1 > 0 {
            folded_fits += 1;
        }
        // the default (alpha = 0) rectification of the stored record, and alpha = 1
        let record = cal
            .to_record("test", Some(RectifyScaling::ValidOnly))
            .unwrap();
        let valid = record.rectification.unwrap();
        for side in [Side::Left, Side::Right] {
            assert_eq!(region_has_valid_sources(&valid, side, None), 640 * 480);
        }
        let all = rig.rectify(RectifyScaling::AllSource).unwrap();
        for side in [Side::Left, Side::Right] {
            let region = all.valid_region(side).unwrap();
            region_has_valid_sources(&all, side, Some(region));
            all_valid_sources_are_kept(&all, side);
        }
        println!(
            "first {n} pairs: RMS {:.3} px, corners beyond the fold: left {}, right {}; alpha 0 f {:.2}, alpha 1 f {:.2}",
            cal.rms_px,
            folds.0,
            folds.1,
            valid.new_k[(0, 0)],
            all.new_k[(0, 0)]
        );
    }
    // the case: these calibrations fold inside the image
    assert!(folded_fits > 0, "no calibration from 6-10 pairs folds");
}
