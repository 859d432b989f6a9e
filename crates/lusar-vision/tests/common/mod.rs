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

/// A natural-scene-like image: smooth random blobs, a few hard-edged rectangles and mild noise (seeded).
pub fn natural_like(w: u32, h: u32, seed: u64) -> lusar_vision::GreyImage {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let blobs: Vec<(f64, f64, f64, f64)> = (0..40)
        .map(|_| {
            (
                rng.random_range(0.0..w as f64),
                rng.random_range(0.0..h as f64),
                rng.random_range(10.0..80.0),
                rng.random_range(-60.0..60.0),
            )
        })
        .collect();
    let rects: Vec<(f64, f64, f64, f64, f64)> = (0..12)
        .map(|_| {
            let (x, y) = (
                rng.random_range(0.0..w as f64),
                rng.random_range(0.0..h as f64),
            );
            (
                x,
                y,
                x + rng.random_range(20.0..200.0),
                y + rng.random_range(20.0..150.0),
                rng.random_range(-50.0..50.0),
            )
        })
        .collect();
    let mut data = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            let (xf, yf) = (x as f64, y as f64);
            let mut v = 128.0;
            for &(bx, by, r, a) in &blobs {
                v += a * (-((xf - bx).powi(2) + (yf - by).powi(2)) / (2.0 * r * r)).exp();
            }
            for &(x0, y0, x1, y1, a) in &rects {
                if xf >= x0 && xf < x1 && yf >= y0 && yf < y1 {
                    v += a;
                }
            }
            v += rng.random_range(-3.0..3.0);
            data.push(v.round().clamp(0.0, 255.0) as u8);
        }
    }
    lusar_vision::GreyImage::from_raw(w, h, data).unwrap()
}
