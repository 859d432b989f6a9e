//! Shared helpers for the integration tests: the OpenCV stereo sample (found through `lusar-testdata`), its
//! reference corners, rendered boards (exact, [`render`], or by the virtual lab, [`lab_board`]) and natural-like
//! images.
#![allow(dead_code)]

pub mod board_cases;
pub mod lab_board;
pub mod natural;
pub mod render;

use std::path::{Path, PathBuf};

/// The OpenCV stereo sample folder (`opencv-stereo` of the data folder), or `None` after printing SKIP when
/// `LUSAR_DATA` is unset and the sample is absent; with `LUSAR_DATA` set, a missing sample fails the test
/// (`lusar_testdata::data_file`).
pub fn stereo_dir() -> Option<PathBuf> {
    lusar_testdata::data_file("opencv-stereo/opencv-4.10-reference/corners_left/left01.txt")?;
    lusar_testdata::data_file("opencv-stereo")
}

/// The 26 image names (`left01`, ..., `right14`).
pub fn stereo_names() -> Vec<String> {
    let mut v = Vec::new();
    for side in ["left", "right"] {
        for k in [1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14] {
            v.push(format!("{side}{k:02}"));
        }
    }
    v
}

/// OpenCV 4.10's 54 corners of image `name`.
pub fn opencv_corners(dir: &Path, name: &str) -> Vec<[f64; 2]> {
    let side = if name.starts_with("left") {
        "left"
    } else {
        "right"
    };
    let text = std::fs::read_to_string(
        dir.join(format!("opencv-4.10-reference/corners_{side}/{name}.txt")),
    )
    .unwrap();
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|t| t.parse().unwrap()).collect();
            [v[0], v[1]]
        })
        .collect()
}

/// Median of a slice (copied).
pub fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    if s.is_empty() {
        return f64::NAN;
    }
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// A natural-scene-like image (see [`natural::natural_like`]).
pub fn natural_like(w: u32, h: u32, seed: u64) -> lusar_vision::GreyImage {
    natural::natural_like(w, h, seed)
}
