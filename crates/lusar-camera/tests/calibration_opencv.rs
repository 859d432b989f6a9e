//! Mono and stereo calibration on OpenCV 4.10's own corners of its stereo sample (13 pairs, 9x6 board, square 1),
//! compared with OpenCV 4.10's `calibrateCamera` / `stereoCalibrate` on the same corners
//! (`opencv-stereo/opencv-4.10-reference/results_opencv-4.10.0.yml`). With `LUSAR_DATA` set a
//! missing file fails; unset and absent, the test prints `SKIP` (`lusar-testdata`).
#![allow(clippy::excessive_precision)]

mod common;

use std::path::{Path, PathBuf};

use lusar_camera::calibration::{
    CalibrationView, MonoOptions, OutlierOptions, StereoOptions, calibrate_mono, refine_stereo,
};
use lusar_geometry::rotation::vector_from_rotation;
use nalgebra::{Matrix3, Point3, Rotation3, Vector3};

const PAIRS: [u32; 13] = [1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14];
/// Required agreement of the RMS with OpenCV's (px), from the task.
const RMS_TOLERANCE_PX: f64 = 0.001;
/// Required agreement of fx, fy, cx, cy with OpenCV's (px), from the task.
const K_TOLERANCE_PX: f64 = 0.05;
/// Agreement of T with OpenCV's (squares): its printed figures have 5 decimals.
const T_TOLERANCE: f64 = 1e-4;

/// The OpenCV 4.10 reference folder (`None` after a `SKIP` only when `LUSAR_DATA` is unset and the data absent).
fn reference_dir() -> Option<PathBuf> {
    let yml =
        lusar_testdata::data_file("opencv-stereo/opencv-4.10-reference/results_opencv-4.10.0.yml")?;
    yml.parent().map(PathBuf::from)
}

/// The 9x6 board in squares, OpenCV's row-major order.
fn board() -> Vec<Point3<f64>> {
    (0..6)
        .flat_map(|r| (0..9).map(move |c| Point3::new(c as f64, r as f64, 0.0)))
        .collect()
}

fn views(dir: &Path, side: &str) -> Vec<CalibrationView> {
    PAIRS
        .iter()
        .map(|i| {
            let pts = common::read_points(&dir.join(format!("corners_{side}/{side}{i:02}.txt")));
            CalibrationView::new(format!("{i:02}"), board(), pts)
        })
        .collect()
}

fn yaml_numbers(text: &str, key: &str) -> Vec<f64> {
    let start = text.find(&format!("\n{key}:")).unwrap() + 1;
    let data = &text[start..];
    let first = data.lines().next().unwrap();
    if !first.contains("!!opencv-matrix") {
        return vec![first.split(':').nth(1).unwrap().trim().parse().unwrap()];
    }
    let open = data.find("data: [").unwrap();
    let close = data[open..].find(']').unwrap() + open;
    data[open + 7..close]
        .split(',')
        .map(|s| s.trim().parse().unwrap())
        .collect()
}

fn opencv_like() -> MonoOptions {
    MonoOptions {
        outliers: OutlierOptions::disabled(),
        ..Default::default()
    }
}

#[test]
fn mono_and_stereo_match_opencv_on_its_corners() {
    let Some(dir) = reference_dir() else { return };
    let text = std::fs::read_to_string(dir.join("results_opencv-4.10.0.yml")).unwrap();
    let (left, right) = (views(&dir, "left"), views(&dir, "right"));
    let mut monos = Vec::new();
    for (side, v) in [("left", &left), ("right", &right)] {
        let cal = calibrate_mono(v, 640, 480, &opencv_like()).unwrap();
        let rms_cv = yaml_numbers(&text, &format!("{side}_rms"))[0];
        let k_cv = yaml_numbers(&text, &format!("{side}_camera_matrix"));
        let d_cv = yaml_numbers(&text, &format!("{side}_dist_coeffs"));
        let c = &cal.camera;
        println!(
            "{side}: rms {:.6} (OpenCV {rms_cv:.6}); fx {:.4} fy {:.4} cx {:.4} cy {:.4} (OpenCV {:.4} {:.4} {:.4} {:.4}); \
             dist {:?} (OpenCV {d_cv:?}); sd {:?}; {} ({:?})",
            cal.rms_px,
            c.fx(),
            c.fy(),
            c.cx(),
            c.cy(),
            k_cv[0],
            k_cv[4],
            k_cv[2],
            k_cv[5],
            c.distortion().to_array(),
            cal.intrinsics_std.as_slice(),
            cal.summary,
            cal.init_method
        );
        assert!(
            (cal.rms_px - rms_cv).abs() < RMS_TOLERANCE_PX,
            "{side} rms {}",
            cal.rms_px
        );
        for (ours, theirs) in [
            (c.fx(), k_cv[0]),
            (c.fy(), k_cv[4]),
            (c.cx(), k_cv[2]),
            (c.cy(), k_cv[5]),
        ] {
            assert!(
                (ours - theirs).abs() < K_TOLERANCE_PX,
                "{side}: {ours} vs OpenCV {theirs}"
            );
        }
        assert_eq!(c.skew(), 0.0);
        assert!(cal.summary.is_converged(), "{}", cal.summary);
        monos.push(cal);
    }
    // Stereo with intrinsics fixed: OpenCV's CALIB_FIX_INTRINSIC.
    let fixed = StereoOptions {
        fix_intrinsics: true,
        ..Default::default()
    };
    let st = refine_stereo(&left, &right, &monos[0], &monos[1], &fixed).unwrap();
    let rms_cv = yaml_numbers(&text, "stereo_rms_fix_intrinsic")[0];
    let t_cv = yaml_numbers(&text, "T");
    let r_cv = Rotation3::from_matrix_unchecked(Matrix3::from_row_slice(&yaml_numbers(&text, "R")));
    let t = st.right_from_left.translation.vector;
    let dr =
        vector_from_rotation(&(r_cv.inverse() * st.right_from_left.rotation.to_rotation_matrix()));
    println!(
        "stereo (fixed intrinsics): rms {:.6} (OpenCV {rms_cv:.6}); T {:?} (OpenCV {t_cv:?}); R differs by {:.2e} rad; \
         σ_R {:?} rad, σ_T {:?}; epipolar {:?}; {}",
        st.rms_px,
        t.as_slice(),
        dr.norm(),
        st.rotation_std.as_slice(),
        st.translation_std.as_slice(),
        st.epipolar,
        st.summary
    );
    assert!(
        (st.rms_px - rms_cv).abs() < RMS_TOLERANCE_PX,
        "stereo rms {}",
        st.rms_px
    );
    assert!(
        (t - Vector3::from_column_slice(&t_cv)).amax() < T_TOLERANCE,
        "T {t:?}"
    );
    assert!(dr.norm() < 1e-4, "R differs by {} rad", dr.norm());
    assert!(
        st.translation_std.iter().all(|s| *s > 0.0) && st.rotation_std.iter().all(|s| *s > 0.0)
    );
    assert!(
        st.left_std.iter().all(|s| *s == 0.0),
        "fixed intrinsics have zero σ"
    );
    // All free: the joint optimum can only be lower.
    let free = refine_stereo(
        &left,
        &right,
        &monos[0],
        &monos[1],
        &StereoOptions::default(),
    )
    .unwrap();
    let tf = free.right_from_left.translation.vector;
    println!(
        "stereo (all free): rms {:.6}; T {:?} σ_T {:?}; σ_R {:?}; epipolar {:?}; {}",
        free.rms_px,
        tf.as_slice(),
        free.translation_std.as_slice(),
        free.rotation_std.as_slice(),
        free.epipolar,
        free.summary
    );
    assert!(
        free.rms_px <= st.rms_px,
        "joint rms {} > fixed {}",
        free.rms_px,
        st.rms_px
    );
    assert!(free.left_std[0] > 0.0 && free.right_std[0] > 0.0);
    assert!(free.summary.is_converged(), "{}", free.summary);
}
