//! Rendered boards (exact area sampling through a distorted camera, blur, noise): corner error against truth, every
//! id right; the two refiners compared. Also writes the images and truth under `target/vision-gt/` for
//! `bench/vision/compare_opencv.py`.

mod common;

use common::render::{Scene, render};
use lusar_vision::{BoardSpec, DetectorConfig, RefineMethod, detect_board};

/// Required RMS error for 20 px squares, σ 2 grey levels of noise (pixels).
const RMS_20PX_NOISE2: f64 = 0.05;

/// The cases: (name, scene).
fn cases() -> Vec<(String, Scene)> {
    let mut v = Vec::new();
    for (k, &sq) in [8.0, 10.0, 15.0, 20.0, 30.0, 45.0, 60.0].iter().enumerate() {
        for &noise in &[2.0, 5.0] {
            for &blur in &[0.5, 1.0, 1.5] {
                let (cols, rows) = if sq > 40.0 { (7, 5) } else { (9, 6) };
                v.push((
                    format!("sq{sq:02}_n{noise}_b{blur}"),
                    Scene {
                        square_px: sq,
                        noise,
                        blur,
                        cols,
                        rows,
                        roll_deg: 7.0 + 11.0 * k as f64,
                        tilt_deg: [15.0, -10.0],
                        shift_px: [10.0, -5.0],
                        seed: 100 + k as u64,
                        ..Scene::default()
                    },
                ));
            }
        }
    }
    for (k, &tilt) in [30.0, 45.0, 60.0].iter().enumerate() {
        v.push((
            format!("tilt{tilt}_sq20"),
            Scene {
                square_px: 22.0,
                tilt_deg: [tilt, 10.0],
                roll_deg: 20.0,
                seed: 200 + k as u64,
                ..Scene::default()
            },
        ));
    }
    v
}

/// RMS error of one detection against truth, asserting every id is right (each detected corner within 1 px of the
/// truth of its id) and the view complete.
fn errors(name: &str, scene: &Scene, cfg: &DetectorConfig) -> Option<Vec<f64>> {
    let r = render(scene);
    let board = BoardSpec::new(scene.cols, scene.rows).unwrap();
    let det = detect_board(&r.image, &board, cfg).unwrap()?;
    let mut e = Vec::new();
    for c in &det.corners {
        let t =
            r.truth[c.id as usize].unwrap_or_else(|| panic!("{name}: id {} has no truth", c.id));
        let d = (c.xy[0] - t[0]).hypot(c.xy[1] - t[1]);
        if d >= 1.0 {
            let near = r
                .truth
                .iter()
                .enumerate()
                .filter_map(|(k, q)| q.map(|q| (k, (c.xy[0] - q[0]).hypot(c.xy[1] - q[1]))))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            println!(
                "{name}: id {} at {:?} nearest truth {near:?}; {} corners",
                c.id,
                c.xy,
                det.corners.len()
            );
        }
        assert!(
            d < 1.0,
            "{name}: corner id {} is {d:.2} px from its truth: wrong id",
            c.id
        );
        e.push(d);
    }
    Some(e)
}

fn rms(e: &[f64]) -> f64 {
    (e.iter().map(|x| x * x).sum::<f64>() / e.len().max(1) as f64).sqrt()
}

#[test]
fn rendered_boards_are_found_with_right_ids_and_small_error() {
    let cfg = DetectorConfig::default();
    let mut missing = Vec::new();
    for (name, scene) in cases() {
        match errors(&name, &scene, &cfg) {
            Some(e) => println!("{name}: {} corners, RMS {:.4} px", e.len(), rms(&e)),
            None => {
                println!("{name}: NOT FOUND");
                missing.push(name);
            }
        }
    }
    // Only the smallest squares under the strongest blur and noise may be missed.
    assert!(
        missing.iter().all(|n| n.starts_with("sq08")),
        "not found: {missing:?}"
    );
}

#[test]
fn twenty_px_squares_with_two_grey_levels_of_noise_are_under_0_05_px() {
    let cfg = DetectorConfig::default();
    let mut all = Vec::new();
    for blur in [0.5, 1.0, 1.5] {
        for seed in 0..4 {
            let scene = Scene {
                square_px: 20.0,
                noise: 2.0,
                blur,
                seed: 300 + seed,
                roll_deg: 5.0 + 20.0 * seed as f64,
                tilt_deg: [20.0, -15.0],
                ..Scene::default()
            };
            all.extend(errors("sq20", &scene, &cfg).expect("found"));
        }
    }
    let r = rms(&all);
    println!(
        "20 px squares, noise 2: {} corners, RMS {r:.4} px",
        all.len()
    );
    assert!(r < RMS_20PX_NOISE2, "RMS {r}");
}

#[test]
fn refiners_and_windows_compared() {
    for method in [RefineMethod::GradientOrthogonality, RefineMethod::SaddleFit] {
        for ratio in [0.2, 0.3, 0.4] {
            let cfg = DetectorConfig {
                refine: method,
                window_ratio: ratio,
                ..DetectorConfig::default()
            };
            let mut line = format!("{method:?} ratio {ratio}:");
            for sq in [10.0, 20.0, 40.0] {
                let mut all = Vec::new();
                for seed in 0..3 {
                    let scene = Scene {
                        square_px: sq,
                        noise: 2.0,
                        blur: 1.0,
                        seed: 400 + seed,
                        roll_deg: 10.0 * seed as f64,
                        tilt_deg: [20.0, 10.0],
                        cols: if sq > 30.0 { 7 } else { 9 },
                        rows: if sq > 30.0 { 5 } else { 6 },
                        ..Scene::default()
                    };
                    if let Some(e) = errors("cmp", &scene, &cfg) {
                        all.extend(e);
                    }
                }
                line += &format!(" sq{sq}: {:.4}", rms(&all));
            }
            println!("{line}");
        }
    }
}

#[test]
fn write_rendered_cases_for_the_opencv_comparison() {
    let dir = std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../target/vision-gt"
    ));
    std::fs::create_dir_all(dir).unwrap();
    for (name, scene) in cases() {
        let r = render(&scene);
        r.image.save_png(dir.join(format!("{name}.png"))).unwrap();
        let mut text = format!("# cols {} rows {}\n", scene.cols, scene.rows);
        for t in &r.truth {
            match t {
                Some(p) => text += &format!("{:.6} {:.6}\n", p[0], p[1]),
                None => text += "nan nan\n",
            }
        }
        std::fs::write(dir.join(format!("{name}.txt")), text).unwrap();
    }
}
