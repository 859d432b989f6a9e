//! Rectification against a real peer: OpenCV's `cv2.stereoRectify` (`CALIB_ZERO_DISPARITY`, alpha 0 and 1) on OpenCV
//! 4.10's calibration of its own stereo sample (`opencv-stereo/opencv-4.10-reference`). Needs `LUSAR_PYTHON` (a
//! python with opencv-python-headless and numpy, as `.ci/run` sets up) and the data (`lusar-testdata`); prints SKIP
//! without them.
//!
//! lusar computes the same rectification as OpenCV (the same rotations, principal point, focal length rule and valid
//! regions) without OpenCV's two approximations: `stereoRectify` undistorts with 5 fixed-point iterations and no
//! convergence test (at this sample's right-image corners that leaves ~0.8 px of undistortion error), and samples
//! each image edge at only 9 points (missing the innermost point of a curved edge by up to ~0.8 px of the alpha = 0
//! focal length). The script `tests/python/opencv_interop.py rectify` therefore writes OpenCV's scaling out
//! (`replica`), shows that with OpenCV's settings it reproduces cv2's own P1, P2 and validPixROIs, and evaluates it
//! once more with converged undistortion (`cv2.undistortPointsIter`, 1000 iterations) and edges sampled every 1/4 px
//! (`converged`). lusar must match `converged` to [`EXACT_AGREEMENT_PX`]; its differences from cv2's raw output are
//! printed (they are the size of OpenCV's approximations).

mod common;

use lusar_camera::formats::matrix::row_major;
use lusar_camera::{PixelRect, RectifyScaling, Side, StereoRig};
use nalgebra::{Matrix3, Matrix3x4};
use serde_json::{Value, json};

/// Required agreement of the replica, run with OpenCV's settings, with cv2.stereoRectify's own focal length and
/// principal point (pixels): cv2 keeps its undistorted points in `float32` (3e-5 px at 640 px).
const REPLICA_AGREEMENT_PX: f64 = 1e-4;
/// Required agreement of lusar's focal length, principal point and valid-region corners with OpenCV's rectification
/// computed without its approximations (pixels): both sample the edges every 1/4 px, which finds an edge's innermost
/// point to ~1e-5 px; undistortion converges to 1e-10 px on both sides.
const EXACT_AGREEMENT_PX: f64 = 1e-3;
/// Required agreement of `R1`, `R2` with cv2's (the same closed form, in doubles on both sides).
const ROTATION_AGREEMENT: f64 = 1e-12;
/// Float32 rounding of cv2's points (3e-5 px at 640) and its rescaling of the scale-1 rectangles: a float region side
/// this close to a whole pixel may round either way.
const ROI_ROUNDING_SLACK_PX: f64 = 1e-3;

fn numbers(v: &Value) -> Vec<f64> {
    match v.as_array() {
        Some(a) => a.iter().flat_map(numbers).collect(),
        None => vec![v.as_f64().unwrap()],
    }
}

/// OpenCV's rounding of a float valid region `[x0, y0, x1, y1]` to its `validPixROI`:
/// `Rect(ceil(x0), ceil(y0), floor(w), floor(h))` intersected with the image.
fn opencv_roi(r: &[f64], w: u32, h: u32) -> [i64; 4] {
    let (x, y) = (r[0].ceil() as i64, r[1].ceil() as i64);
    let (rw, rh) = ((r[2] - r[0]).floor() as i64, (r[3] - r[1]).floor() as i64);
    let (x0, y0) = (x.max(0), y.max(0));
    let (x1, y1) = ((x + rw).min(i64::from(w)), (y + rh).min(i64::from(h)));
    [x0, y0, (x1 - x0).max(0), (y1 - y0).max(0)]
}

/// Whether cv2's `roi` is the rounding of the float region `r` moved by at most [`ROI_ROUNDING_SLACK_PX`].
fn rounds_to(r: &[f64], roi: &[f64], w: u32, h: u32) -> bool {
    let e = ROI_ROUNDING_SLACK_PX;
    let candidates: Vec<[i64; 4]> = [-e, 0.0, e]
        .iter()
        .flat_map(|d0| {
            [-e, 0.0, e].map(|d1| opencv_roi(&[r[0] + d0, r[1] + d0, r[2] + d1, r[3] + d1], w, h))
        })
        .collect();
    (0..4).all(|i| candidates.iter().any(|c| c[i] as f64 == roi[i]))
}

/// The four corners' distances (pixels) between two rectangles.
fn corner_differences(a: &PixelRect, b: &PixelRect) -> [f64; 4] {
    [
        (a.x0 - b.x0).hypot(a.y0 - b.y0),
        (a.x1 - b.x1).hypot(a.y0 - b.y0),
        (a.x0 - b.x0).hypot(a.y1 - b.y1),
        (a.x1 - b.x1).hypot(a.y1 - b.y1),
    ]
}

fn rect(v: &[f64]) -> PixelRect {
    PixelRect {
        x0: v[0],
        y0: v[1],
        x1: v[2],
        y1: v[3],
    }
}

fn max(v: impl IntoIterator<Item = f64>) -> f64 {
    v.into_iter().fold(0.0, f64::max)
}

#[test]
fn rectification_matches_cv2_stereo_rectify_at_alpha_0_and_1() {
    let Some(py) = common::python() else { return };
    let Some(yml) =
        lusar_testdata::data_file("opencv-stereo/opencv-4.10-reference/results_opencv-4.10.0.yml")
    else {
        return;
    };
    let rig = StereoRig::from_opencv_yaml(&yml).unwrap();
    let (w, h) = (rig.left.width(), rig.left.height());
    let rows = |m: &Matrix3<f64>| {
        row_major(m)
            .chunks(3)
            .map(<[f64]>::to_vec)
            .collect::<Vec<_>>()
    };
    let input = json!({
        "K1": rows(&rig.left.k_matrix()), "D1": rig.left.distortion().to_array(),
        "K2": rows(&rig.right.k_matrix()), "D2": rig.right.distortion().to_array(),
        "R": rows(rig.right_from_left.rotation.to_rotation_matrix().matrix()),
        "T": rig.right_from_left.translation.vector.as_slice(),
        "size": [w, h], "alphas": [0.0, 1.0],
    });
    let path = lusar_testdata::scratch("rectify_opencv").join("rig.json");
    std::fs::write(&path, input.to_string()).unwrap();
    let out: Value =
        serde_json::from_str(common::run_interop(&py, &["rectify", path.to_str().unwrap()]).trim())
            .unwrap();
    let image = rect(&[0.0, 0.0, f64::from(w - 1), f64::from(h - 1)]);
    for cv in out["results"].as_array().unwrap() {
        let alpha = cv["alpha"].as_f64().unwrap();
        let ours = rig.rectify(RectifyScaling::Alpha(alpha)).unwrap();
        let (p1, p2) = (
            Matrix3x4::from_row_slice(&numbers(&cv["P1"])),
            Matrix3x4::from_row_slice(&numbers(&cv["P2"])),
        );

        // R1, R2 and the form of P1, P2 (equal principal points, the baseline in P2[0][3]) as cv2's
        for (name, mine) in [
            ("R1", &ours.rectified_from_left),
            ("R2", &ours.rectified_from_right),
        ] {
            let theirs = Matrix3::from_row_slice(&numbers(&cv[name]));
            let d = (mine.matrix() - theirs).amax();
            assert!(
                d < ROTATION_AGREEMENT,
                "alpha {alpha}: {name} differs by {d:e}"
            );
        }
        let nonzero = |m: &Matrix3x4<f64>| -> Vec<usize> {
            (0..12).filter(|i| row_major(m)[*i] != 0.0).collect()
        };
        assert_eq!(nonzero(&ours.p1), nonzero(&p1), "alpha {alpha}: P1's form");
        assert_eq!(nonzero(&ours.p2), nonzero(&p2), "alpha {alpha}: P2's form");
        let tx = p2[(0, 3)] / p2[(0, 0)];
        assert!(
            (ours.rectified_tx - tx).abs() <= 1e-12 * tx.abs(),
            "alpha {alpha}: T'x {} vs cv2 {tx}",
            ours.rectified_tx
        );
        assert_eq!((p1[(0, 2)], p1[(1, 2)]), (p2[(0, 2)], p2[(1, 2)]));

        // the replica with OpenCV's settings is cv2.stereoRectify
        let replica = &cv["replica"];
        let (f_cv, c_cv) = (p1[(0, 0)], [p1[(0, 2)], p1[(1, 2)]]);
        let c_rep = numbers(&replica["c"]);
        let d_rep = max([
            (replica["f"].as_f64().unwrap() - f_cv).abs(),
            (c_rep[0] - c_cv[0]).abs(),
            (c_rep[1] - c_cv[1]).abs(),
        ]);
        assert!(
            d_rep < REPLICA_AGREEMENT_PX,
            "alpha {alpha}: the replica differs from cv2 by {d_rep} px"
        );
        let rois = numbers(&cv["roi"]);
        for i in 0..2 {
            let inner = numbers(&replica["inner"][i]);
            let roi = &rois[4 * i..4 * i + 4];
            assert!(
                rounds_to(&inner, roi, w, h),
                "alpha {alpha}: the replica's region {inner:?} does not round to cv2's validPixROI {roi:?}"
            );
        }

        // lusar is the replica without OpenCV's approximations
        let exact = &cv["converged"];
        let c_exact = numbers(&exact["c"]);
        let (f, c) = (ours.new_k[(0, 0)], [ours.new_k[(0, 2)], ours.new_k[(1, 2)]]);
        let mut worst_exact = max([
            (f - exact["f"].as_f64().unwrap()).abs(),
            (c[0] - c_exact[0]).abs(),
            (c[1] - c_exact[1]).abs(),
        ]);
        let mut worst_cv2_corner: f64 = 0.0;
        for (i, side) in [Side::Left, Side::Right].into_iter().enumerate() {
            let mine = ours.valid_region(side).unwrap();
            let theirs = rect(&numbers(&exact["inner"][i])).intersect(&image);
            let cv2_region = rect(&numbers(&replica["inner"][i])).intersect(&image);
            let d = corner_differences(&mine, &theirs);
            let d_cv2 = corner_differences(&mine, &cv2_region);
            worst_exact = worst_exact.max(max(d));
            worst_cv2_corner = worst_cv2_corner.max(max(d_cv2));
            println!(
                "alpha {alpha} {side:?}: valid region [{:.3}, {:.3}] x [{:.3}, {:.3}] (cv2 roi {:?}); corners vs \
                 cv2 {:.3} {:.3} {:.3} {:.3} px, vs cv2 without its approximations {:.1e} px",
                mine.x0,
                mine.x1,
                mine.y0,
                mine.y1,
                &rois[4 * i..4 * i + 4],
                d_cv2[0],
                d_cv2[1],
                d_cv2[2],
                d_cv2[3],
                max(d)
            );
        }
        println!(
            "alpha {alpha}: f {f:.4} (cv2 {f_cv:.4}, {:+.4} px), c ({:.4}, {:.4}) (cv2 {:+.4}, {:+.4} px); worst \
             valid-region corner vs cv2 {worst_cv2_corner:.3} px; vs cv2 without its approximations: worst \
             {worst_exact:.1e} px",
            f - f_cv,
            c[0],
            c[1],
            c[0] - c_cv[0],
            c[1] - c_cv[1],
        );
        assert!(
            worst_exact <= EXACT_AGREEMENT_PX,
            "alpha {alpha}: differs from OpenCV's rectification without its approximations by {worst_exact} px"
        );
    }
}
