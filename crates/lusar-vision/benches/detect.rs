//! Detection time per image: the 26 real 640x480 images of OpenCV's stereo sample (9x6 board), and the "not found"
//! path at 720x486 (blank, uniform noise, a natural-scene-like image of smooth blobs and edges).
//!
//! `cargo bench -p lusar-vision` (the real images through `lusar-testdata`: `LUSAR_DATA`, or `shared/data` beside
//! the repository; with `LUSAR_DATA` set, a missing image fails).

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use lusar_vision::{BoardSpec, DetectorConfig, GreyImage, detect_board};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[allow(dead_code)]
#[path = "../tests/common/natural.rs"]
mod natural;

use natural::natural_like;

fn bench(c: &mut Criterion) {
    let board = BoardSpec::new(9, 6).unwrap_or_else(|_| unreachable!());
    let cfg = DetectorConfig::default();
    let dir = lusar_testdata::data_file("opencv-stereo");
    let mut g = c.benchmark_group("real_640x480");
    g.sample_size(20)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_millis(800));
    // Without the sample (and LUSAR_DATA unset) `data_file` has printed SKIP; with LUSAR_DATA set it fails.
    if let Some(dir) = &dir {
        for side in ["left", "right"] {
            for k in [1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14] {
                let name = format!("{side}{k:02}");
                let path = dir.join(format!("{name}.jpg"));
                let img =
                    GreyImage::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                g.bench_function(&name, |b| {
                    b.iter(|| detect_board(black_box(&img), &board, &cfg))
                });
            }
        }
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
