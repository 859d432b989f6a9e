//! Stage timings of the detector on one image (half resolution, as the detector searches first):
//! `cargo run --profile bench -p lusar-vision --example timing -- IMAGE`.
use std::hint::black_box;
use std::time::Instant;

use lusar_vision::{BoardSpec, DetectorConfig, GreyImage, detect_board, grid, saddle};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args().nth(1).ok_or("usage: timing IMAGE")?;
    let img = GreyImage::load(&path)?;
    let half = img.half().ok_or("image too small")?;
    let cfg = DetectorConfig::default();
    let board = BoardSpec::new(9, 6)?;
    for _ in 0..5 {
        let t0 = Instant::now();
        let map = saddle::ResponseMap::compute_level(&half, 2);
        let t1 = Instant::now();
        let min_contrast = cfg
            .min_contrast
            .max(saddle::NOISE_CONTRAST_FACTOR * saddle::noise_level(&half));
        let cands = saddle::find_saddles(&map, cfg.relative_threshold, min_contrast);
        let t2 = Instant::now();
        let links = grid::link(&map, &cands, cfg.max_square_px);
        let t3 = Instant::now();
        let det = detect_board(black_box(&img), &board, &cfg)?;
        let t4 = Instant::now();
        println!(
            "response {:?}, saddles {:?} ({}), links {:?} ({} with 4), whole detection {:?} -> {} corners",
            t1 - t0,
            t2 - t1,
            cands.len(),
            t3 - t2,
            links.neighbours.iter().filter(|n| n.len() == 4).count(),
            t4 - t3,
            det.map_or(0, |d| d.corners.len())
        );
    }
    Ok(())
}
