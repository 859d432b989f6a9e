//! Strip-marker detection time per 720x486 frame (the da Vinci's SD frame size): the probe's 6x2 and 7x2 strips
//! rendered through a distorted camera (10-20 px squares, blur 0.7 px, noise 2 grey levels; the poses of
//! `tests/strip_render.rs`), full views and views cut by the image edge, and frames with no strip (blank, rendered
//! background with noise 2 and 30 grey levels, natural-like: the images of `no_strip_gives_nothing`).
//!
//! `cargo bench -p lusar-vision --bench strip`. The target (issue 3) is under 1 ms per frame.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use lusar_vision::{GreyImage, StripConfig, StripSpec, detect_strip};

#[allow(dead_code, clippy::all)]
#[path = "../tests/common/render.rs"]
mod render;

#[allow(dead_code)]
#[path = "../tests/common/natural.rs"]
mod natural;

use render::{Scene, render};

fn scene(n: u32, sq: f64, tilt: [f64; 2], roll: f64, shift: [f64; 2], seed: u64) -> Scene {
    Scene {
        width: 720,
        height: 486,
        cols: n - 1,
        rows: 1,
        square_px: sq,
        tilt_deg: tilt,
        roll_deg: roll,
        shift_px: shift,
        margin_squares: 1.0,
        blur: 0.7,
        noise: 2.0,
        seed,
        ..Scene::default()
    }
}

fn bench(c: &mut Criterion) {
    let cfg = StripConfig::default();
    let mut g = c.benchmark_group("strip_720x486");
    g.sample_size(30)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1));
    // Name, squares along, square (px), tilt (deg), roll (deg), shift (px).
    type View = (&'static str, u32, f64, [f64; 2], f64, [f64; 2]);
    let views: [View; 6] = [
        ("6x2_sq12", 6, 12.0, [10.0, -8.0], 15.0, [0.0, 0.0]),
        ("6x2_sq20", 6, 20.0, [20.0, 5.0], 60.0, [40.0, -30.0]),
        ("7x2_sq10", 7, 10.0, [5.0, 15.0], -10.0, [-80.0, 50.0]),
        ("7x2_sq16", 7, 16.0, [-15.0, 12.0], -30.0, [0.0, 0.0]),
        ("7x2_cut", 7, 16.0, [8.0, 6.0], 0.0, [-345.0, 0.0]),
        ("6x2_cut", 6, 14.0, [8.0, 6.0], 180.0, [0.0, 236.0]),
    ];
    for (k, (name, n, sq, tilt, roll, shift)) in views.into_iter().enumerate() {
        let img = render(&scene(n, sq, tilt, roll, shift, 100 + k as u64)).image;
        let spec = StripSpec::new(n, 3.175).unwrap_or_else(|_| unreachable!());
        let found = detect_strip(&img, &spec, &cfg).ok().flatten();
        println!(
            "{name}: {} of {} points",
            found.map_or(0, |d| d.points.len()),
            spec.len()
        );
        g.bench_function(name, |b| {
            b.iter(|| detect_strip(black_box(&img), &spec, &cfg))
        });
    }
    let blank = GreyImage::filled(720, 486, 128).unwrap_or_else(|_| unreachable!());
    let empty = render(&scene(7, 15.0, [0.0, 0.0], 0.0, [5000.0, 5000.0], 9)).image;
    let noisy = render(&Scene {
        noise: 30.0,
        ..scene(7, 15.0, [0.0, 0.0], 0.0, [5000.0, 5000.0], 9)
    })
    .image;
    let natural = natural::natural_like(720, 486, 5);
    let spec = StripSpec::new(7, 3.175).unwrap_or_else(|_| unreachable!());
    for (name, img) in [
        ("blank", &blank),
        ("no_strip_noise2", &empty),
        ("no_strip_noise30", &noisy),
        ("natural", &natural),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| detect_strip(black_box(img), &spec, &cfg))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
