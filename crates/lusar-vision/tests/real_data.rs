//! The 26 real images of OpenCV's stereo sample: every corner found with OpenCV's id, positions within 0.1 px
//! (median) and 0.5 px (worst) of OpenCV 4.10's `findChessboardCorners + cornerSubPix(5x5)`.
//!
//! The sample is found through `lusar-testdata` (`LUSAR_DATA` set: a missing file fails; unset and absent: SKIP).

mod common;

use lusar_vision::{BoardSpec, DetectorConfig, GreyImage, detect_board};

/// Required median distance to OpenCV's corners (pixels); OpenCV's own variants differ by 0.05-0.14 px.
const MEDIAN_PX: f64 = 0.1;
/// Required worst distance (pixels).
const MAX_PX: f64 = 0.5;

#[test]
fn all_26_images_match_opencv_ids_and_positions() {
    let Some(dir) = common::stereo_dir() else {
        return;
    };
    let board = BoardSpec::new(9, 6).unwrap();
    let cfg = DetectorConfig::default();
    let mut all = Vec::new();
    let mut missing = 0;
    for name in common::stereo_names() {
        let img = GreyImage::load(dir.join(format!("{name}.jpg"))).unwrap();
        let det = detect_board(&img, &board, &cfg).unwrap();
        let Some(det) = det else {
            println!("{name}: NOT FOUND");
            missing += 1;
            continue;
        };
        assert!(
            det.is_complete(),
            "{name}: {} of 54 corners",
            det.corners.len()
        );
        let reference = common::opencv_corners(&dir, &name);
        let d: Vec<f64> = det
            .corners
            .iter()
            .map(|c| {
                let r = reference[c.id as usize];
                (c.xy[0] - r[0]).hypot(c.xy[1] - r[1])
            })
            .collect();
        let worst = d.iter().cloned().fold(0.0, f64::max);
        println!(
            "{name}: median {:.3} px, max {:.3} px",
            common::median(&d),
            worst
        );
        all.extend(d);
    }
    assert_eq!(missing, 0, "boards not found");
    let med = common::median(&all);
    let worst = all.iter().cloned().fold(0.0, f64::max);
    println!(
        "ALL: {} corners, median {med:.4} px, max {worst:.4} px",
        all.len()
    );
    assert!(med < MEDIAN_PX, "median {med}");
    assert!(worst < MAX_PX, "max {worst}");
}
