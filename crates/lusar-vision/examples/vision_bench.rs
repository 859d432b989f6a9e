//! The Rust side of `bench/vision/compare_opencv.py`; prints one JSON object per line.
//!
//! - `vision_bench time REPEATS COLS ROWS IMAGE...`: median detection time per image (one thread) and corners found.
//! - `vision_bench gt DIR`: for every `NAME.png` with a `NAME.txt` truth file (first line `# cols C rows R`, then one
//!   `x y` per id, `nan nan` where outside), the RMS error of the detected corners against the truth of their ids.
use std::time::Instant;

use lusar_vision::{BoardSpec, DetectorConfig, GreyImage, detect_board};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let cfg = DetectorConfig::default();
    match args.get(1).map(String::as_str) {
        Some("time") if args.len() >= 6 => {
            let repeats: usize = args[2].parse()?;
            let board = BoardSpec::new(args[3].parse()?, args[4].parse()?)?;
            for path in &args[5..] {
                let img = GreyImage::load(path)?;
                let mut found = 0;
                let mut times = Vec::with_capacity(repeats);
                for _ in 0..repeats {
                    let t = Instant::now();
                    let det = detect_board(std::hint::black_box(&img), &board, &cfg)?;
                    times.push(t.elapsed().as_secs_f64() * 1e3);
                    found = det.map_or(0, |d| d.corners.len());
                }
                times.sort_by(|a, b| a.total_cmp(b));
                println!(
                    "{{\"image\": \"{path}\", \"median_ms\": {:.4}, \"corners\": {found}}}",
                    times[times.len() / 2]
                );
            }
        }
        Some("gt") if args.len() >= 3 => {
            let mut names: Vec<_> = std::fs::read_dir(&args[2])?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "png"))
                .collect();
            names.sort();
            for png in names {
                let text = std::fs::read_to_string(png.with_extension("txt"))?;
                let mut lines = text.lines();
                let head: Vec<u32> = lines
                    .next()
                    .unwrap_or("")
                    .split_whitespace()
                    .filter_map(|t| t.parse().ok())
                    .collect();
                let [cols, rows] = head[..] else { continue };
                let truth: Vec<[f64; 2]> = lines
                    .map(|l| {
                        let v: Vec<f64> = l
                            .split_whitespace()
                            .filter_map(|t| t.parse().ok())
                            .collect();
                        [
                            v.first().copied().unwrap_or(f64::NAN),
                            v.get(1).copied().unwrap_or(f64::NAN),
                        ]
                    })
                    .collect();
                let img = GreyImage::load(&png)?;
                let det = detect_board(&img, &BoardSpec::new(cols, rows)?, &cfg)?;
                let (mut ss, mut n, mut wrong) = (0.0, 0, 0);
                for c in det.iter().flat_map(|d| &d.corners) {
                    let t = truth[c.id as usize];
                    let d2 = (c.xy[0] - t[0]).powi(2) + (c.xy[1] - t[1]).powi(2);
                    if d2 > 1.0 {
                        wrong += 1;
                    }
                    ss += d2;
                    n += 1;
                }
                let rms = if n > 0 {
                    (ss / n as f64).sqrt()
                } else {
                    f64::NAN
                };
                let name = png
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default();
                println!(
                    "{{\"name\": \"{name}\", \"corners\": {n}, \"of\": {}, \"rms_px\": {rms:.5}, \"wrong\": {wrong}}}",
                    cols * rows
                );
            }
        }
        _ => eprintln!("usage: vision_bench time REPEATS COLS ROWS IMAGE... | vision_bench gt DIR"),
    }
    Ok(())
}
