//! The OpenCV stereo sample (13 real pairs, 640x480, k1 ≈ -0.28) with OpenCV 4.10's calibration and corners.
//!
//! Data through `lusar-testdata`: with `LUSAR_DATA` set a missing file fails; unset and absent, the tests print `SKIP`.
// The expected values are the file's decimal text, verbatim (17 significant digits), so that equality is exact.
#![allow(clippy::excessive_precision)]

mod common;

use std::path::PathBuf;

use lusar_camera::{RectifyScaling, Side, StereoRig};
use lusar_geometry::view::View;
use nalgebra::{Matrix3, Point2};

/// Median symmetric epipolar distance required (pixels). OpenCV's stereo RMS reprojection error on these pairs is
/// 0.2175 px, so corner noise alone puts epipolar distances around 0.1-0.2 px; 0.3 px leaves room for that and
/// nothing for a convention error (a transposed R or a wrong skew moves every distance by pixels).
const EPIPOLAR_MEDIAN_PX: f64 = 0.3;
/// Worst single corner allowed (pixels): a few times the RMS.
const EPIPOLAR_MAX_PX: f64 = 1.5;

/// The OpenCV 4.10 reference folder (`None` after a `SKIP` only when `LUSAR_DATA` is unset and the data absent).
fn reference_dir() -> Option<PathBuf> {
    let yml =
        lusar_testdata::data_file("opencv-stereo/opencv-4.10-reference/results_opencv-4.10.0.yml")?;
    yml.parent().map(PathBuf::from)
}

/// The file's 3x3 matrix `key` (row-major), read independently of the crate's reader.
fn file_matrix(text: &str, key: &str) -> Matrix3<f64> {
    let start = text.find(&format!("\n{key}: !!opencv-matrix")).unwrap();
    let data = &text[start..];
    let open = data.find('[').unwrap();
    let close = data.find(']').unwrap();
    let values: Vec<f64> = data[open + 1..close]
        .split(',')
        .map(|s| s.trim().parse().unwrap())
        .collect();
    Matrix3::from_row_slice(&values)
}

/// Corners of left01 (of 54) whose rectified position must fall inside the rectified map (the audit's figure).
const MIN_CORNERS_IN_MAP: usize = 50;

const PAIRS: [u32; 13] = [1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14];

#[test]
fn opencv_reference_rig_matches_file() {
    let Some(dir) = reference_dir() else { return };
    let path = dir.join("results_opencv-4.10.0.yml");
    let rig = StereoRig::from_opencv_yaml(&path).unwrap();
    assert_eq!((rig.left.width(), rig.left.height()), (640, 480));
    assert_eq!((rig.right.width(), rig.right.height()), (640, 480));
    assert_eq!(rig.left.fx(), 532.78886421137565);
    assert_eq!(rig.left.fy(), 532.91351331781925);
    assert_eq!(rig.left.cx(), 342.48108823575285);
    assert_eq!(rig.left.cy(), 233.91316152126225);
    assert_eq!(rig.left.skew(), 0.0);
    assert_eq!(
        rig.left.distortion().to_array(),
        [
            -0.28110205394424542,
            0.02726457200747839,
            0.0012177640943482572,
            -0.00012973195938425372,
            0.15850859290169084
        ]
    );
    assert_eq!(rig.right.fx(), 537.42990356237965);
    assert_eq!(rig.right.cy(), 248.89442477942083);
    assert_eq!(rig.right.distortion().k3, -0.066314701215405919);
    assert_eq!(
        rig.right_from_left.translation.vector.x,
        -3.3281243322099159
    );
    let t_file = [
        -3.3281243322099159f64,
        0.037360807678199263,
        0.014812535975926404,
    ];
    let baseline_file = t_file.iter().map(|x| x * x).sum::<f64>().sqrt();
    assert!(
        (rig.baseline() - baseline_file).abs() < 1e-14,
        "baseline {}",
        rig.baseline()
    );

    // E and F as OpenCV computed them from the same R, T, K (F scaled so that F[2][2] = 1).
    let text = std::fs::read_to_string(&path).unwrap();
    let e_file = file_matrix(&text, "E");
    let e = rig.essential();
    // R is re-orthonormalised on reading (the file's R is orthonormal to ~1e-16), so E agrees to ~1e-15 relative.
    assert!(
        (e - e_file).amax() < 1e-12 * e_file.amax(),
        "E differs by {}",
        (e - e_file).amax()
    );
    let f_file = file_matrix(&text, "F");
    let f = rig.fundamental();
    let f = f / f[(2, 2)];
    for i in 0..3 {
        for j in 0..3 {
            let tol = 1e-9 * f_file[(i, j)].abs().max(1e-9);
            assert!(
                (f[(i, j)] - f_file[(i, j)]).abs() < tol,
                "F[{i}][{j}] = {} vs {}",
                f[(i, j)],
                f_file[(i, j)]
            );
        }
    }
}

#[test]
fn corners_satisfy_epipolar_geometry_and_rectify_to_equal_rows() {
    let Some(dir) = reference_dir() else { return };
    let rig = StereoRig::from_opencv_yaml(dir.join("results_opencv-4.10.0.yml")).unwrap();
    let rect = rig.rectify(RectifyScaling::ValidOnly).unwrap();
    let (mut epipolar, mut row_disparity) = (Vec::new(), Vec::new());
    let mut per_pair = Vec::new();
    for n in PAIRS {
        let left = common::read_points(&dir.join(format!("corners_left/left{n:02}.txt")));
        let right = common::read_points(&dir.join(format!("corners_right/right{n:02}.txt")));
        assert_eq!((left.len(), right.len()), (54, 54), "pair {n}");
        let d: Vec<f64> = left
            .iter()
            .zip(&right)
            .map(|(l, r)| rig.epipolar_distance(l, r).unwrap())
            .collect();
        per_pair.push((n, common::median(&d)));
        epipolar.extend(d);
        let l = rect.rectify_pixels(Side::Left, &left).unwrap();
        let r = rect.rectify_pixels(Side::Right, &right).unwrap();
        row_disparity.extend(l.iter().zip(&r).map(|(a, b)| (a.y - b.y).abs()));

        // Triangulation views agree with the rig: both normalise every corner.
        let (lv, rv) = (rig.left_view(), rig.right_view());
        assert!(
            left.iter().all(|p| lv.normalize(p).is_some())
                && right.iter().all(|p| rv.normalize(p).is_some())
        );
    }
    let median = common::median(&epipolar);
    let max = epipolar.iter().cloned().fold(0.0, f64::max);
    let row_median = common::median(&row_disparity);
    let row_max = row_disparity.iter().cloned().fold(0.0, f64::max);
    println!(
        "symmetric epipolar distance over {} corners: median {median:.4} px, max {max:.4} px",
        epipolar.len()
    );
    println!("per pair medians: {per_pair:.3?}");
    println!(
        "rectified |y_left - y_right| (f = {:.2}): median {row_median:.4} px, max {row_max:.4} px",
        rect.new_k[(0, 0)]
    );
    assert!(
        median < EPIPOLAR_MEDIAN_PX,
        "median epipolar distance {median} px"
    );
    assert!(max < EPIPOLAR_MAX_PX, "max epipolar distance {max} px");
    // The row disparity measures the same mismatch as the epipolar distance (a point off its epipolar line is off the
    // other's row by that much), in rectified pixels (f'/f ≈ 0.97 of the original), so the same bounds apply.
    assert!(
        row_median < EPIPOLAR_MEDIAN_PX,
        "median row disparity {row_median} px"
    );
    assert!(row_max < EPIPOLAR_MAX_PX, "max row disparity {row_max} px");
}

#[test]
fn left_corners_reproject_through_rectification_map() {
    // The rectification map sends the rectified corner back to (almost) the detected corner.
    let Some(dir) = reference_dir() else { return };
    let rig = StereoRig::from_opencv_yaml(dir.join("results_opencv-4.10.0.yml")).unwrap();
    let rect = rig.rectify(RectifyScaling::ValidOnly).unwrap();
    let map = rect.map(Side::Left).unwrap();
    let left = common::read_points(&dir.join("corners_left/left01.txt"));
    let rectified = rect.rectify_pixels(Side::Left, &left).unwrap();
    assert_eq!(left.len(), 54);
    let mut checked = 0;
    for (orig, q) in left.iter().zip(&rectified) {
        let (u, v) = (q.x.round(), q.y.round());
        if u < 0.0 || v < 0.0 || u >= f64::from(map.width) || v >= f64::from(map.height) {
            continue;
        }
        checked += 1;
        let src = map.get(u as u32, v as u32).unwrap();
        // nearest map pixel is within half a pixel of the corner's rectified position in each axis: the source is
        // within ~0.71 px times the local magnification (< 1.5 here) of the corner
        let d = (Point2::new(f64::from(src[0]), f64::from(src[1])) - orig).norm();
        assert!(
            d < 1.1,
            "corner {orig:?}: map source {src:?} is {d} px away"
        );
    }
    // The valid-only rectified image crops the border, so a corner or two near the edge may fall outside the map;
    // a map or a rectification that sends corners elsewhere leaves almost none inside.
    println!(
        "{checked} of {} corners inside the rectified map",
        left.len()
    );
    assert!(
        checked >= MIN_CORNERS_IN_MAP,
        "only {checked} of {} corners fall inside the rectified map",
        left.len()
    );
}
