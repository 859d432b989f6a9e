//! Which corners are better? Per view, the corners are undistorted with OpenCV 4.10's reference calibration and a
//! homography from board coordinates to undistorted normalised coordinates is fitted (normalised DLT, Hartley 1997);
//! its RMS residual (in pixels: normalised units × fx) measures how well the corners fit a plane seen through the
//! calibrated camera. Ours are compared with OpenCV's `findChessboardCorners + cornerSubPix(5x5)` on the same images.
//!
//! The sample is found through `lusar-testdata` (`LUSAR_DATA` set: a missing file fails; unset and absent: SKIP).

mod common;

use lusar_camera::{CameraModel, StereoRig};
use lusar_vision::{BoardSpec, DetectorConfig, GreyImage, RefineMethod, detect_board};
use nalgebra::{DMatrix, Matrix3, Point2, Vector3};

/// Largest ratio of our RMS homography residual to OpenCV's, for either refiner (measured 0.92 and 0.94).
const MAX_RATIO_TO_OPENCV: f64 = 1.05;

/// RMS homography residual (pixels) of 54 pixel corners in id order.
fn residual(cam: &CameraModel, corners: &[[f64; 2]], cols: usize) -> f64 {
    let n: Vec<Point2<f64>> = corners
        .iter()
        .map(|c| cam.undistort(&Point2::new(c[0], c[1])).unwrap())
        .collect();
    let b: Vec<[f64; 2]> = (0..corners.len())
        .map(|k| [(k % cols) as f64, (k / cols) as f64])
        .collect();
    // Hartley normalisation of both point sets.
    let norm = |p: &[[f64; 2]]| {
        let m = p.len() as f64;
        let (cx, cy) = (
            p.iter().map(|q| q[0]).sum::<f64>() / m,
            p.iter().map(|q| q[1]).sum::<f64>() / m,
        );
        let d = p.iter().map(|q| (q[0] - cx).hypot(q[1] - cy)).sum::<f64>() / m;
        let s = std::f64::consts::SQRT_2 / d;
        Matrix3::new(s, 0.0, -s * cx, 0.0, s, -s * cy, 0.0, 0.0, 1.0)
    };
    let np: Vec<[f64; 2]> = n.iter().map(|q| [q.x, q.y]).collect();
    let (tb, tn) = (norm(&b), norm(&np));
    let mut a = DMatrix::<f64>::zeros(2 * b.len(), 9);
    for (k, (bp, q)) in b.iter().zip(&np).enumerate() {
        let x = tb * Vector3::new(bp[0], bp[1], 1.0);
        let y = tn * Vector3::new(q[0], q[1], 1.0);
        let (u, v) = (y.x / y.z, y.y / y.z);
        let r0 = [x.x, x.y, x.z, 0.0, 0.0, 0.0, -u * x.x, -u * x.y, -u * x.z];
        let r1 = [0.0, 0.0, 0.0, x.x, x.y, x.z, -v * x.x, -v * x.y, -v * x.z];
        for c in 0..9 {
            a[(2 * k, c)] = r0[c];
            a[(2 * k + 1, c)] = r1[c];
        }
    }
    let svd = (a.transpose() * &a).symmetric_eigen();
    let (imin, _) = svd
        .eigenvalues
        .iter()
        .enumerate()
        .min_by(|x, y| x.1.total_cmp(y.1))
        .unwrap();
    let h = svd.eigenvectors.column(imin);
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    let hm = tn.try_inverse().unwrap() * hn * tb;
    let ss: f64 = b
        .iter()
        .zip(&np)
        .map(|(bp, q)| {
            let y = hm * Vector3::new(bp[0], bp[1], 1.0);
            ((y.x / y.z - q[0]) * cam.fx()).powi(2) + ((y.y / y.z - q[1]) * cam.fy()).powi(2)
        })
        .sum();
    (ss / b.len() as f64).sqrt()
}

#[test]
fn homography_residuals_ours_vs_opencv() {
    let Some(dir) = common::stereo_dir() else {
        return;
    };
    let rig =
        StereoRig::from_opencv_yaml(dir.join("opencv-4.10-reference/results_opencv-4.10.0.yml"))
            .unwrap();
    let board = BoardSpec::new(9, 6).unwrap();
    for method in [RefineMethod::GradientOrthogonality, RefineMethod::SaddleFit] {
        let cfg = DetectorConfig {
            refine: method,
            ..DetectorConfig::default()
        };
        let (mut ours, mut theirs) = (Vec::new(), Vec::new());
        let names = common::stereo_names();
        for name in &names {
            let cam = if name.starts_with("left") {
                &rig.left
            } else {
                &rig.right
            };
            let img = GreyImage::load(dir.join(format!("{name}.jpg"))).unwrap();
            let det = detect_board(&img, &board, &cfg)
                .unwrap()
                .unwrap_or_else(|| panic!("{method:?} {name}: no board"));
            assert!(
                det.is_complete(),
                "{method:?} {name}: {} of 54 corners",
                det.corners.len()
            );
            let mine: Vec<[f64; 2]> = det.corners.iter().map(|c| c.xy).collect();
            ours.push(residual(cam, &mine, 9));
            theirs.push(residual(cam, &common::opencv_corners(&dir, name), 9));
        }
        let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
        println!(
            "{method:?}: {} views, homography RMS residual ours {:.4} px (median per view {:.4}), OpenCV {:.4} px (median {:.4})",
            ours.len(),
            rms(&ours),
            common::median(&ours),
            rms(&theirs),
            common::median(&theirs)
        );
        // Measured: 0.193 px (gradient orthogonality, the default) and 0.196 px (saddle fit) against 0.209 px.
        assert_eq!(ours.len(), names.len(), "{method:?}: views");
        assert!(
            rms(&ours) <= rms(&theirs) * MAX_RATIO_TO_OPENCV,
            "{method:?}: our corners fit worse than OpenCV's"
        );
    }
}
