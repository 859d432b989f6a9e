//! Stage timings of the detector on one image: `cargo run --profile bench -p lusar-vision --example timing -- IMG`.
use std::time::Instant;

use lusar_vision::{BoardSpec, DetectorConfig, GreyImage, grid, saddle};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args().nth(1).ok_or("usage: timing IMAGE")?;
    let img = if path == "noise" {
        let mut s = 1u64;
        let data = (0..720 * 486)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (s >> 56) as u8
            })
            .collect();
        GreyImage::from_raw(720, 486, data)?
    } else {
        GreyImage::load(&path)?
    };
    let cfg = DetectorConfig::default();
    let board = BoardSpec::new(9, 6)?;
    let half = img.half().ok_or("tiny")?;
    for _ in 0..5 {
        let t = Instant::now();
        for _ in 0..20 {
            std::hint::black_box(saddle::ResponseMap::compute(std::hint::black_box(&img)));
        }
        let t1 = Instant::now();
        for _ in 0..20 {
            std::hint::black_box(saddle::ResponseMap::compute_level(
                std::hint::black_box(&half),
                2,
            ));
        }
        let t2 = Instant::now();
        for _ in 0..20 {
            std::hint::black_box(lusar_vision::detect_board(
                std::hint::black_box(&img),
                &board,
                &cfg,
            )?);
        }
        println!(
            "response full {:?} half {:?} detect {:?}",
            (t1 - t) / 20,
            (t2 - t1) / 20,
            t2.elapsed() / 20
        );
    }
    for _ in 0..3 {
        let t0 = Instant::now();
        let map = saddle::ResponseMap::compute_level(&half, 2);
        let t1 = Instant::now();
        let cands = saddle::find_saddles(
            &map,
            cfg.relative_threshold,
            cfg.min_contrast.max(2.5 * saddle::noise_level(&img)),
        );
        let t2 = Instant::now();
        let links = grid::link(&map, &cands, cfg.max_square_px);
        let t3 = Instant::now();
        let det = lusar_vision::detect_board(&img, &board, &cfg)?;
        let t4 = Instant::now();
        println!(
            "response {:?}, saddles {:?} ({}), links {:?} ({} with 4), full detect {:?} -> {}",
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
