//! Rendered boards (exact area sampling through a distorted camera, blur, noise): every corner found with its
//! id, its error against the truth within a bound per class of case; the two refiners and their windows compared.
//! The same cases are written out for `bench/vision/compare_opencv.py` by the example `rendered_cases`.

mod common;

use common::board_cases::cases;
use common::render::{Scene, render};
use lusar_vision::{BoardSpec, DetectorConfig, RefineMethod, detect_board};

/// Required RMS error for 20 px squares, σ 2 grey levels of noise (pixels).
const RMS_20PX_NOISE2: f64 = 0.05;
/// Largest RMS error (pixels) per case of the sweep, by noise (σ 2 or 5 grey levels) and square size (under 15 px
/// or not). Measured worst cases: 0.040 (sq15, blur 1.5), 0.085 (sq08, blur 1.5), 0.091 (sq15, blur 1.5), 0.216
/// (sq08, blur 1.5); each bound is about 1.4-1.5 times that.
const MAX_CASE_RMS: [[f64; 2]; 2] = [[0.12, 0.06], [0.3, 0.13]];
/// Largest RMS error (pixels) at squares of 20 px and more for every refiner and window of
/// `refiners_and_windows_compared` (measured worst: 0.049, the gradient refiner with the 0.2 window at 20 px).
const MAX_COMPARED_RMS_20PX: f64 = 0.1;

/// Errors of one detection against truth (pixels, in id order), asserting every id is right (each detected
/// corner within 1 px of the truth of its id) and the view complete; `None` if nothing was found.
fn errors(name: &str, scene: &Scene, cfg: &DetectorConfig) -> Option<Vec<f64>> {
    let r = render(scene);
    let board = BoardSpec::new(scene.cols, scene.rows).unwrap();
    let det = detect_board(&r.image, &board, cfg).unwrap()?;
    assert!(
        det.is_complete(),
        "{name}: {} of {} corners (the whole board is in view)",
        det.corners.len(),
        board.len()
    );
    let mut e = Vec::new();
    for c in &det.corners {
        let t =
            r.truth[c.id as usize].unwrap_or_else(|| panic!("{name}: id {} has no truth", c.id));
        let d = (c.xy[0] - t[0]).hypot(c.xy[1] - t[1]);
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
    let mut found = 0;
    for (name, scene) in cases() {
        match errors(&name, &scene, &cfg) {
            Some(e) => {
                let r = rms(&e);
                let bound = MAX_CASE_RMS[usize::from(scene.noise > 2.0)]
                    [usize::from(scene.square_px >= 15.0)];
                println!("{name}: {} corners, RMS {r:.4} px (bound {bound})", e.len());
                assert!(r < bound, "{name}: RMS {r:.4} px, bound {bound}");
                found += 1;
            }
            None => {
                println!("{name}: NOT FOUND");
                missing.push(name);
            }
        }
    }
    // Only the smallest squares may be missed (measured: none is).
    assert!(
        missing.iter().all(|n| n.starts_with("sq08")),
        "not found: {missing:?}"
    );
    assert!(found >= cases().len() - 6, "{found} cases found");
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
    assert_eq!(all.len(), 12 * 54, "every corner of the 12 views");
    assert!(r < RMS_20PX_NOISE2, "RMS {r}");
}

/// The two refiners and three window ratios on 9x6 / 7x5 boards at 10, 20 and 40 px squares (three views each):
/// every view found complete, the errors small at 20 px and more, and the two documented comparisons of
/// [`DetectorConfig`] hold: on rendered boards the saddle fit beats the gradient refiner, and the gradient
/// refiner's error at 10 px squares falls as its window grows from 0.2 to 0.4 of the spacing.
#[test]
fn refiners_and_windows_compared() {
    let sizes = [10.0, 20.0, 40.0];
    let ratios = [0.2, 0.3, 0.4];
    // rms[method][ratio][size]
    let mut table = [[[0.0f64; 3]; 3]; 2];
    for (mi, method) in [RefineMethod::GradientOrthogonality, RefineMethod::SaddleFit]
        .into_iter()
        .enumerate()
    {
        for (ri, &ratio) in ratios.iter().enumerate() {
            let cfg = DetectorConfig {
                refine: method,
                window_ratio: ratio,
                ..DetectorConfig::default()
            };
            let mut line = format!("{method:?} ratio {ratio}:");
            for (si, &sq) in sizes.iter().enumerate() {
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
                    let name = format!("{method:?} ratio {ratio} sq {sq} seed {seed}");
                    all.extend(
                        errors(&name, &scene, &cfg).unwrap_or_else(|| panic!("{name}: not found")),
                    );
                }
                table[mi][ri][si] = rms(&all);
                line += &format!(" sq{sq}: {:.4}", table[mi][ri][si]);
                if sq >= 20.0 {
                    assert!(
                        table[mi][ri][si] < MAX_COMPARED_RMS_20PX,
                        "{method:?} ratio {ratio} sq {sq}: RMS {:.4}",
                        table[mi][ri][si]
                    );
                }
            }
            println!("{line}");
        }
    }
    // Measured at the default window (0.4): 0.052 / 0.027 / 0.027 px against 0.014 / 0.013 / 0.014 px.
    for si in 0..sizes.len() {
        assert!(
            table[1][2][si] < table[0][2][si],
            "sq {}: the saddle fit is not better on rendered boards",
            sizes[si]
        );
    }
    // Measured: 0.151 / 0.073 / 0.052 px.
    assert!(
        table[0][0][0] > table[0][1][0] && table[0][1][0] > table[0][2][0],
        "gradient refiner at 10 px squares: {:?} for windows {ratios:?}",
        table[0].map(|r| r[0])
    );
}
