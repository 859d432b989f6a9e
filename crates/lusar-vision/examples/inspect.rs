//! What each stage of the detector found in one image, and a diagnostic PNG of the detection:
//! `cargo run -p lusar-vision --example inspect -- IMAGE COLS ROWS [OUT.png]`.
use lusar_vision::{
    BoardSpec, DetectorConfig, GreyImage, detect_board, draw, grid, identify, saddle,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 4 {
        eprintln!("usage: inspect IMAGE COLS ROWS [OUT.png]");
        return Ok(());
    }
    let img = GreyImage::load(&args[1])?;
    let board = BoardSpec::new(args[2].parse()?, args[3].parse()?)?;
    let cfg = DetectorConfig::default();
    let map = saddle::ResponseMap::compute(&img);
    let min_contrast = cfg
        .min_contrast
        .max(saddle::NOISE_CONTRAST_FACTOR * saddle::noise_level(&img));
    let cands = saddle::find_saddles(&map, cfg.relative_threshold, min_contrast);
    let links = grid::link(&map, &cands, cfg.max_square_px);
    let degrees: Vec<usize> = (0..5)
        .map(|d| links.neighbours.iter().filter(|n| n.len() == d).count())
        .collect();
    println!(
        "full resolution: max response {:.0}, {} candidates, link degrees 0..4: {degrees:?}",
        map.max_response,
        cands.len()
    );
    // The coarser levels (the detector's pyramid): the same stages on 2x2, 4x4 and 8x8 means.
    let mut level = img.clone();
    for scale in [2usize, 4, 8] {
        let Some(next) = level.half() else { break };
        level = next;
        let map = saddle::ResponseMap::compute_level(&level, scale);
        let noise = saddle::noise_level(&level);
        let mc = cfg.min_contrast.max(saddle::NOISE_CONTRAST_FACTOR * noise);
        let cands = saddle::find_saddles(&map, cfg.relative_threshold, mc);
        let links = grid::link(&map, &cands, cfg.max_square_px);
        let degrees: Vec<usize> = (0..5)
            .map(|d| links.neighbours.iter().filter(|n| n.len() == d).count())
            .collect();
        println!(
            "level 1/{scale}: max response {:.0}, min contrast {mc:.1}, {} candidates, link degrees 0..4: {degrees:?}",
            map.max_response,
            cands.len()
        );
    }
    match lusar_vision::find_grid(&img, &cfg, board.cols, board.rows)? {
        None => println!("no grid"),
        Some(f) => {
            println!(
                "grid: {} nodes, id bounds {:?}",
                f.grid.nodes.len(),
                f.grid.bounds()
            );
            let first = identify::first_square_colour(&f.map, &f.grid);
            let (w, h) = (img.width() as usize, img.height() as usize);
            let sides = [(-1, 0), (1, 0), (0, -1), (0, 1)]
                .map(|d| (d, identify::side_evidence(&f.map, &f.grid, d, w, h)));
            println!("first square {first:?}, sides {sides:?}");
            if let Some(first) = first {
                println!(
                    "placements {:?}",
                    identify::placements(&board, &f.grid, first, &sides)
                );
            }
        }
    }
    if let Some(det) = detect_board(&img, &board, &cfg)? {
        println!("detected {} of {} corners", det.corners.len(), board.len());
        if let Some(out) = args.get(4) {
            draw::draw_detection(&img, &det).save_png(out)?;
        }
    } else {
        println!("not detected");
    }
    Ok(())
}
