//! Stereo calibration of OpenCV's 13 real pairs (9x6 board, corners given: OpenCV 4.10's own, from
//! `$LUSAR_DATA/opencv-stereo/opencv-4.10-reference`), all parameters free, including the closed-form
//! initialisation and both mono calibrations, with covariance: the work of `cv2.stereoCalibrate(flags=0)`.
//! `bench/calibration/run.sh` runs this and OpenCV side by side and prints the ratio of medians.
//! Data through `lusar-testdata`: with `LUSAR_DATA` set a missing file fails; unset and absent, it prints SKIP and
//! benchmarks nothing.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use lusar_camera::calibration::{CalibrationView, MonoOptions, StereoOptions, calibrate_stereo};
use nalgebra::{Point2, Point3};

const PAIRS: [u32; 13] = [1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14];

/// One side's 13 views from OpenCV's corner files (`lusar-testdata`: a missing file fails when `LUSAR_DATA` is set,
/// and gives `None` after a `SKIP` when it is not).
fn views(side: &str) -> Option<Vec<CalibrationView>> {
    let board: Vec<Point3<f64>> = (0..6)
        .flat_map(|r| (0..9).map(move |c| Point3::new(c as f64, r as f64, 0.0)))
        .collect();
    PAIRS
        .iter()
        .map(|i| {
            let path = lusar_testdata::data_file(&format!(
                "opencv-stereo/opencv-4.10-reference/corners_{side}/{side}{i:02}.txt"
            ))?;
            let text = std::fs::read_to_string(&path)
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            let pts: Vec<Point2<f64>> = text
                .lines()
                .filter(|l| !l.trim().is_empty())
                .map(|l| {
                    let v: Vec<f64> = l
                        .split_whitespace()
                        .map(|s| {
                            s.parse()
                                .unwrap_or_else(|e| panic!("{}: {s:?}: {e}", path.display()))
                        })
                        .collect();
                    assert_eq!(v.len(), 2, "{}: bad row {l:?}", path.display());
                    Point2::new(v[0], v[1])
                })
                .collect();
            Some(CalibrationView::new(format!("{i:02}"), board.clone(), pts))
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let (Some(left), Some(right)) = (views("left"), views("right")) else {
        return;
    };
    let (mono, stereo) = (MonoOptions::default(), StereoOptions::default());
    let once =
        calibrate_stereo(&left, &right, 640, 480, &mono, &stereo).unwrap_or_else(|e| panic!("{e}"));
    println!(
        "lusar stereo (all free): rms {:.6} px, T {:?}, {} iterations in the joint solve",
        once.rms_px,
        once.right_from_left.translation.vector.as_slice(),
        once.summary.iterations
    );
    c.bench_function("stereo_calibration_13_pairs_all_free", |b| {
        b.iter(|| {
            calibrate_stereo(
                black_box(&left),
                black_box(&right),
                640,
                480,
                &mono,
                &stereo,
            )
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
