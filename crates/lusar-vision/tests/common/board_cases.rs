//! The rendered 9x6 / 7x5 board cases of `tests/ground_truth.rs`, also written out by the example
//! `rendered_cases` for `bench/vision/compare_opencv.py` (included there with `#[path]`).

use super::render::Scene;

/// Square sizes (pixels at the board's centre) of the size sweep.
pub const SQUARES_PX: [f64; 7] = [8.0, 10.0, 15.0, 20.0, 30.0, 45.0, 60.0];
/// Noise levels (grey levels, σ) of the sweep.
pub const NOISES: [f64; 2] = [2.0, 5.0];
/// Blur levels (pixels, σ) of the sweep.
pub const BLURS: [f64; 3] = [0.5, 1.0, 1.5];
/// Out-of-plane tilts (degrees) of the tilt cases (22 px squares, noise 2).
pub const TILTS_DEG: [f64; 3] = [30.0, 45.0, 60.0];

/// The cases: (name, scene); every board is wholly in the image.
pub fn cases() -> Vec<(String, Scene)> {
    let mut v = Vec::new();
    for (k, &sq) in SQUARES_PX.iter().enumerate() {
        for &noise in &NOISES {
            for &blur in &BLURS {
                let (cols, rows) = if sq > 40.0 { (7, 5) } else { (9, 6) };
                v.push((
                    format!("sq{sq:02}_n{noise}_b{blur}"),
                    Scene {
                        square_px: sq,
                        noise,
                        blur,
                        cols,
                        rows,
                        roll_deg: 7.0 + 11.0 * k as f64,
                        tilt_deg: [15.0, -10.0],
                        shift_px: [10.0, -5.0],
                        seed: 100 + k as u64,
                        ..Scene::default()
                    },
                ));
            }
        }
    }
    for (k, &tilt) in TILTS_DEG.iter().enumerate() {
        v.push((
            format!("tilt{tilt}_sq20"),
            Scene {
                square_px: 22.0,
                tilt_deg: [tilt, 10.0],
                roll_deg: 20.0,
                seed: 200 + k as u64,
                ..Scene::default()
            },
        ));
    }
    v
}
