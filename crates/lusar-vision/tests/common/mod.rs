//! Shared helpers for the integration tests: data location, OpenCV reference corners.
#![allow(dead_code)]

pub mod render;

use std::path::PathBuf;

/// `LUSAR_DATA`, or `shared/data` beside the workspace root.
pub fn data_dir() -> PathBuf {
    std::env::var_os("LUSAR_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"))
        })
}

/// The OpenCV stereo sample folder, or `None` (after printing SKIP) if absent.
pub fn stereo_dir() -> Option<PathBuf> {
    let dir = data_dir().join("opencv-stereo");
    if dir
        .join("opencv-4.10-reference/corners_left/left01.txt")
        .is_file()
    {
        Some(dir)
    } else {
        println!(
            "SKIP: OpenCV stereo sample not found at {} (set LUSAR_DATA)",
            dir.display()
        );
        None
    }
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
pub fn opencv_corners(dir: &std::path::Path, name: &str) -> Vec<[f64; 2]> {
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
