//! Prints what each stage of the detector found in one image: `cargo run -p lusar-vision --example inspect -- IMG COLS ROWS`.
use lusar_vision::{BoardSpec, DetectorConfig, GreyImage, grid, identify, saddle};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 4 {
        eprintln!("usage: inspect IMAGE COLS ROWS");
        return Ok(());
    }
    let img = GreyImage::load(&args[1])?;
    let board = BoardSpec::new(args[2].parse()?, args[3].parse()?)?;
    let cfg = DetectorConfig::default();
    let map = saddle::ResponseMap::compute(&img);
    let cands = saddle::find_saddles(&map, cfg.relative_threshold, cfg.min_contrast);
    let links = grid::link(&map, &cands, cfg.max_square_px);
    let deg: Vec<usize> = (0..5)
        .map(|d| links.neighbours.iter().filter(|n| n.len() == d).count())
        .collect();
    println!(
        "max response {:.0}, candidates {}, link degrees 0..4: {deg:?}",
        map.max_response,
        cands.len()
    );
    for seed in 0..cands.len() {
        if links.neighbours[seed].len() == 4 {
            if let Some(c) = grid::grow(&cands, &links, seed) {
                println!(
                    "seed {seed}: component {} conflict {}",
                    c.ids.len(),
                    c.conflict
                );
                break;
            }
        }
    }
    match lusar_vision::find_grid(&img, &cfg, board.cols, board.rows)? {
        None => println!("no grid"),
        Some(f) => {
            println!(
                "grid {} nodes, bounds {:?}",
                f.grid.nodes.len(),
                f.grid.bounds()
            );
            if let Some((i0, j0, i1, j1)) = f.grid.bounds() {
                for j in j0..=j1 {
                    for i in i0..=i1 {
                        if !f.grid.nodes.contains_key(&(i, j)) {
                            let pr = f.grid.predict((i, j)).unwrap();
                            let r =
                                lusar_vision::refine::refine(&img, pr[0], pr[1], 5.0, cfg.refine);
                            println!("  missing ({i},{j}) predicted {pr:?} refined {r:?}");
                            let p0 = f.grid.nodes[&(i - 1, j)];
                            let p1 = f.grid.nodes[&(i, j - 1)];
                            let ai = [(pr[0] - p0[0]) as f32 / 30.0, (pr[1] - p0[1]) as f32 / 30.0];
                            let aj = [(pr[0] - p1[0]) as f32 / 30.0, (pr[1] - p1[1]) as f32 / 30.0];
                            let n = |v: [f32; 2]| {
                                let l = (v[0] * v[0] + v[1] * v[1]).sqrt();
                                [v[0] / l, v[1] / l]
                            };
                            for rad in [1.5f32, 2.0, 3.0, 4.0] {
                                println!(
                                    "   ring r={rad}: {:?}",
                                    saddle::ring_contrast(
                                        &f.map,
                                        pr[0] as f32,
                                        pr[1] as f32,
                                        &[n(ai), n(aj)],
                                        rad
                                    )
                                );
                            }
                            println!(
                                "   edge to (i-1): {:?}",
                                grid::edge_between(
                                    &f.map,
                                    [pr[0] as f32, pr[1] as f32],
                                    [p0[0] as f32, p0[1] as f32],
                                    10.0
                                )
                            );
                            println!(
                                "   edge to (j-1): {:?}",
                                grid::edge_between(
                                    &f.map,
                                    [pr[0] as f32, pr[1] as f32],
                                    [p1[0] as f32, p1[1] as f32],
                                    10.0
                                )
                            );
                        }
                    }
                }
            }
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
    Ok(())
}
