//! `lusar calibrate stereo` rectifies by default, and must not fail where a camera's fitted distortion folds inside
//! the image (issue 14): every rig of `lusar simulate paper` (the narrow rigs' wide-angle scope, k1 = -0.3, folds at
//! the corners), and OpenCV's stereo sample from its first 6 pairs only. `--alpha` chooses the kept area.
//!
//! OpenCV's sample through `lusar-testdata`: with `LUSAR_DATA` set a missing file fails; unset and absent, SKIP.

use std::path::{Path, PathBuf};

use lusar_camera::{CalibratedRig, PIXEL_ROI_ROUNDING_PX};
use serde_json::Value;

mod common;
use common::{lusar, s, stderr};

/// The paper preset's rigs (`docs/virtual-lab.md`).
const RIGS: [&str; 3] = ["narrow-100", "narrow-160", "wide"];
/// The board of the lab's calibration views: inner corners and square (mm).
const LAB_BOARD: (&str, &str) = ("7x9", "5");

fn run_ok(args: &[&str]) -> String {
    let o = lusar(args);
    assert!(o.status.success(), "lusar {args:?}: {}", stderr(&o));
    String::from_utf8(o.stdout).unwrap()
}

/// `lusar calibrate stereo` with default options (plus `extra`) on paired images; returns the JSON summary, the
/// stderr and the record written.
fn calibrate(
    left: &[PathBuf],
    right: &[PathBuf],
    board: (&str, &str),
    extra: &[&str],
    out: &Path,
) -> (Value, String, CalibratedRig) {
    let mut args = vec![
        "calibrate",
        "stereo",
        "--board",
        board.0,
        "--square",
        board.1,
        "--json",
        "-o",
        s(out),
    ];
    args.push("--left");
    args.extend(left.iter().map(|p| s(p)));
    args.push("--right");
    args.extend(right.iter().map(|p| s(p)));
    args.extend(extra);
    let o = lusar(&args);
    assert!(
        o.status.success(),
        "calibrate stereo: exit {:?}: {}",
        o.status.code(),
        stderr(&o)
    );
    let summary: Value = serde_json::from_slice(&o.stdout).unwrap();
    (
        summary,
        stderr(&o),
        lusar_camera::formats::read_rig(out).unwrap(),
    )
}

fn sorted_images(dir: &Path, prefix: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().unwrap().to_str().unwrap().starts_with(prefix))
        .collect();
    v.sort();
    v
}

/// The valid region `[x0, y0, x1, y1]` of the summary for one side.
fn region(summary: &Value, side: &str) -> Vec<f64> {
    summary["rectification"][format!("valid_{side}")]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect()
}

#[test]
fn every_rig_of_the_paper_preset_calibrates_with_default_options() {
    let d = lusar_testdata::scratch("rectify-cli-lab");
    let lab = d.join("lab");
    run_ok(&["simulate", "paper", "--out", s(&lab), "--only", "board"]);
    let mut folded = Vec::new();
    for rig in RIGS {
        let views = lab.join(rig).join("board");
        let (left, right) = (
            sorted_images(&views, "left_"),
            sorted_images(&views, "right_"),
        );
        assert!(
            left.len() >= 6 && left.len() == right.len(),
            "{rig}: {} / {} views",
            left.len(),
            right.len()
        );
        let (summary, err, record) = calibrate(
            &left,
            &right,
            LAB_BOARD,
            &[],
            &d.join(format!("{rig}.json")),
        );
        let rect = record
            .rectification
            .as_ref()
            .unwrap_or_else(|| panic!("{rig}: no rectification stored"));
        let (w, h) = (f64::from(rect.width - 1), f64::from(rect.height - 1));
        // alpha 0 (the default): the whole rectified image is valid in both
        assert_eq!(summary["rectification"]["alpha"].as_f64(), Some(0.0));
        for side in ["left", "right"] {
            let r = region(&summary, side);
            let d = [r[0], r[1], w - r[2], h - r[3]]
                .iter()
                .fold(0.0_f64, |m, v| m.max(v.abs()));
            assert!(
                d <= PIXEL_ROI_ROUNDING_PX,
                "{rig} {side}: valid region {r:?}, last pixel ({w}, {h})"
            );
        }
        let beyond: Vec<u64> = summary["rectification"]["corners_beyond_fold"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap())
            .collect();
        if beyond.iter().sum::<u64>() > 0 {
            assert!(
                err.contains("beyond the fitted distortion's fold"),
                "{rig}: no note in {err:?}"
            );
            folded.push(rig);
        }
        println!(
            "{rig}: {} pairs, RMS {:.4} px, rectified f {:.2} px, image corners beyond the fold (left, right) {beyond:?}",
            left.len(),
            summary["rms_px"].as_f64().unwrap(),
            rect.new_k[(0, 0)]
        );
    }
    // the case: the narrow rigs' scope folds at the image corners
    assert!(
        folded.contains(&"narrow-100"),
        "rigs with folded corners: {folded:?}"
    );
}

#[test]
fn opencv_sample_from_six_pairs_rectifies_and_alpha_widens_the_view() {
    let Some(first) = lusar_testdata::data_file("opencv-stereo/left01.jpg") else {
        return;
    };
    let dir = first.parent().unwrap();
    let pairs = [1, 2, 3, 4, 5, 6];
    let (left, right): (Vec<PathBuf>, Vec<PathBuf>) = pairs
        .iter()
        .map(|i| {
            (
                dir.join(format!("left{i:02}.jpg")),
                dir.join(format!("right{i:02}.jpg")),
            )
        })
        .unzip();
    let d = lusar_testdata::scratch("rectify-cli-opencv");
    let board = ("9x6", "30");
    let (s0, _, r0) = calibrate(&left, &right, board, &[], &d.join("alpha0.json"));
    let (s1, _, r1) = calibrate(
        &left,
        &right,
        board,
        &["--alpha", "1"],
        &d.join("alpha1.json"),
    );
    let (f0, f1) = (
        r0.rectification.as_ref().unwrap().new_k[(0, 0)],
        r1.rectification.as_ref().unwrap().new_k[(0, 0)],
    );
    println!(
        "first 6 pairs: alpha 0 f {f0:.2} px, valid left {:?}; alpha 1 f {f1:.2} px, valid left {:?}",
        region(&s0, "left"),
        region(&s1, "left")
    );
    assert!(f1 < f0, "alpha 1 must see more: f {f1} vs {f0}");
    let v1 = region(&s1, "left");
    assert!(
        v1[0] > 0.0 && v1[1] > 0.0 && v1[2] < 639.0 && v1[3] < 479.0,
        "{v1:?}"
    );

    // bad alphas are bad input, in one line
    let mut args = vec![
        "calibrate",
        "stereo",
        "--board",
        "9x6",
        "--square",
        "30",
        "--alpha",
        "1.5",
        "--left",
    ];
    args.extend(left.iter().map(|p| s(p)));
    args.push("--right");
    args.extend(right.iter().map(|p| s(p)));
    let o = lusar(&args);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(stderr(&o).trim_end().lines().count(), 1, "{}", stderr(&o));
    assert!(stderr(&o).contains("--alpha"), "{}", stderr(&o));
    args.push("--no-rectify");
    args[7] = "1";
    let o = lusar(&args);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--no-rectify"), "{}", stderr(&o));
}
