//! Stage timings of the board detector, medians over images and repeats (a profiling aid, not a benchmark: speed
//! targets live in `benches/` and `bench/vision/`):
//! `cargo run --profile bench -p lusar-vision --example timing -- COLS ROWS IMAGE...`.
//!
//! Stages as `find_grid` runs them at half resolution: `half` (2x2 reduction), `noise`, `map` (smoothing and
//! response), `saddles` (candidates), `links`; `rest` is the whole detection minus these (growing, prediction,
//! sub-pixel refinement, checks, identification, and the full-resolution pass when it runs).
use std::hint::black_box;
use std::time::Instant;

use lusar_vision::{BoardSpec, DetectorConfig, GreyImage, detect_board, find_grid, grid, saddle};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 4 {
        return Err("usage: timing COLS ROWS IMAGE...".into());
    }
    let board = BoardSpec::new(args[1].parse()?, args[2].parse()?)?;
    let cfg = DetectorConfig::default();
    let names = ["half", "noise", "map", "saddles", "links", "whole", "rest"];
    let mut t: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    let mut full_res = 0;
    let mut counts = Vec::new();
    for path in &args[3..] {
        let img = GreyImage::load(path)?;
        if find_grid(&img, &cfg, board.cols, board.rows)?.is_some_and(|f| f.map.scale == 1) {
            full_res += 1;
        }
        for _ in 0..20 {
            let t0 = Instant::now();
            let half = img.half().ok_or("image too small")?;
            let t1 = Instant::now();
            let noise = saddle::noise_level(&half);
            let t2 = Instant::now();
            let map = saddle::ResponseMap::compute_level(&half, 2);
            let t3 = Instant::now();
            let min_contrast = cfg.min_contrast.max(saddle::NOISE_CONTRAST_FACTOR * noise);
            let cands = saddle::find_saddles(&map, cfg.relative_threshold, min_contrast);
            let t4 = Instant::now();
            let links = grid::link(&map, &cands, cfg.max_square_px);
            let t5 = Instant::now();
            counts.push(cands.len() as f64);
            black_box(links);
            let det = detect_board(black_box(&img), &board, &cfg)?;
            let t6 = Instant::now();
            black_box(det);
            let ms = |a: Instant, b: Instant| (b - a).as_secs_f64() * 1e3;
            let stages = [
                ms(t0, t1),
                ms(t1, t2),
                ms(t2, t3),
                ms(t3, t4),
                ms(t4, t5),
                ms(t5, t6),
            ];
            let rest = stages[5] - stages[..5].iter().sum::<f64>();
            for (k, v) in stages.into_iter().chain([rest]).enumerate() {
                t[k].push(v);
            }
        }
    }
    for (name, v) in names.iter().zip(t) {
        print!("{name} {:.3} ms  ", median(v));
    }
    println!("\nmedian candidates at half resolution {}", median(counts));
    println!(
        "{full_res} of {} images used the full-resolution grid",
        args.len() - 3
    );
    Ok(())
}
