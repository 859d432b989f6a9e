//! Detection time per image: the 26 real 640x480 images of OpenCV's stereo sample (9x6 board), and the "not found"
//! path at 720x486 (blank, uniform noise, a natural-scene-like image of smooth blobs and edges).
//!
//! `cargo bench -p lusar-vision` (reads `LUSAR_DATA`, default `shared/data` beside the workspace root).

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use lusar_vision::{BoardSpec, DetectorConfig, GreyImage, detect_board};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn data_dir() -> PathBuf {
    std::env::var_os("LUSAR_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"))
        })
}

/// A natural-scene-like image: smooth random blobs, a few hard-edged shapes and mild noise.
pub fn natural_like(w: u32, h: u32, seed: u64) -> GreyImage {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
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
    GreyImage::from_raw(w, h, data).unwrap_or_else(|_| unreachable!())
}

fn bench(c: &mut Criterion) {
    let board = BoardSpec::new(9, 6).unwrap_or_else(|_| unreachable!());
    let cfg = DetectorConfig::default();
    let dir = data_dir().join("opencv-stereo");
    let mut g = c.benchmark_group("real_640x480");
    g.sample_size(20)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_millis(800));
    let mut found_any = false;
    for side in ["left", "right"] {
        for k in [1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14] {
            let name = format!("{side}{k:02}");
            let Ok(img) = GreyImage::load(dir.join(format!("{name}.jpg"))) else {
                continue;
            };
            found_any = true;
            g.bench_function(&name, |b| {
                b.iter(|| detect_board(black_box(&img), &board, &cfg))
            });
        }
    }
    if !found_any {
        println!("SKIP: real images (set LUSAR_DATA)");
    }
    g.finish();
    let mut g = c.benchmark_group("not_found_720x486");
    g.sample_size(30)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1));
    let blank = GreyImage::filled(720, 486, 128).unwrap_or_else(|_| unreachable!());
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let noise = GreyImage::from_raw(
        720,
        486,
        (0..720 * 486).map(|_| rng.random::<u8>()).collect(),
    )
    .unwrap_or_else(|_| unreachable!());
    let natural = natural_like(720, 486, 11);
    for (name, img) in [("blank", &blank), ("noise", &noise), ("natural", &natural)] {
        g.bench_function(name, |b| {
            b.iter(|| detect_board(black_box(img), &board, &cfg))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
