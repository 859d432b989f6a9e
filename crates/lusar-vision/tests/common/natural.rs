//! A natural-scene-like test image: smooth random blobs, a few hard-edged rectangles and mild noise (seeded), for
//! the "nothing found" paths. Shared by the tests and the benches (`#[path]`).

use lusar_vision::GreyImage;
use rand::{Rng, SeedableRng};

/// A natural-scene-like image: smooth random blobs, a few hard-edged rectangles and mild noise (seeded).
pub fn natural_like(w: u32, h: u32, seed: u64) -> GreyImage {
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
    GreyImage::from_raw(w, h, data).unwrap_or_else(|e| panic!("natural_like: {e}"))
}
