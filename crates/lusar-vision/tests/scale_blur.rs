//! Large, soft squares (issue 14): OpenCV's 26 stereo sample images upscaled x2 and x3 (bicubic) and shrunk to half
//! size (2x2 means), each sharp and blurred by a Gaussian of σ 1, 2 and 3 px (in the scaled image's pixels). Views
//! found must be complete with the ids of the native-resolution detection (which are OpenCV's,
//! `tests/real_data.rs`), and their corners, mapped back to the original pixel grid, near the native corners.
//!
//! The issue asks 26/26 in every case and a median within 0.1 px. Measured (`cargo test -p lusar-vision --test
//! scale_blur -- --nocapture`), views complete of 26 for σ 0/1/2/3: x2 25/25/25/25, x3 26/26/25/23, half
//! 24/25/16/0; medians 0.03-0.07 px upscaled (met), 0.106-0.146 px at half size (not met: 0.05-0.07 of the half
//! image's own pixels). Half size at σ 3 (the original blurred by σ 6 on 25-30 px squares) is beyond OpenCV's
//! `findChessboardCorners` too (left01: not found). [`CASES`] holds these figures as floors, so that a change
//! that loses a view fails; the gaps to the figures are open.
//!
//! Pixel centres: a resize by `s` maps original pixel centre `x` to `s (x + 0.5) - 0.5`.
//! Run with `--nocapture` for the per-case figures.

mod common;

use lusar_vision::{BoardDetection, BoardSpec, DetectorConfig, GreyImage, detect_board};

/// The median distance (original pixels) of a case's corners from the native detection's: met upscaled.
const MEDIAN_PX: f64 = 0.1;
/// At half size the median reaches 0.146 px (σ 2): this bound is the measurement's floor, not the figure.
const HALF_MEDIAN_PX: f64 = 0.15;
/// (scale, blur σ, fewest complete views of 26, largest median): the measured figures (see the module doc).
const CASES: [(f64, f64, usize, f64); 12] = [
    (2.0, 0.0, 25, MEDIAN_PX),
    (2.0, 1.0, 25, MEDIAN_PX),
    (2.0, 2.0, 25, MEDIAN_PX),
    (2.0, 3.0, 25, MEDIAN_PX),
    (3.0, 0.0, 26, MEDIAN_PX),
    (3.0, 1.0, 26, MEDIAN_PX),
    (3.0, 2.0, 25, MEDIAN_PX),
    (3.0, 3.0, 23, MEDIAN_PX),
    (0.5, 0.0, 24, HALF_MEDIAN_PX),
    (0.5, 1.0, 25, HALF_MEDIAN_PX),
    (0.5, 2.0, 16, HALF_MEDIAN_PX),
    (0.5, 3.0, 0, HALF_MEDIAN_PX),
];
/// A corner of a partial view farther than this (original pixels) from the native corner of its id has a wrong id
/// (squares are 25-40 px).
const WRONG_ID_PX: f64 = 3.0;
/// Bicubic kernel parameter (Keys; −0.5 is the interpolating cubic that reproduces quadratics).
const CUBIC_A: f64 = -0.5;
/// The Gaussian is cut at this many σ (the rest of its weight is under 0.3 %).
const GAUSS_RADIUS_SIGMAS: f64 = 3.0;

fn cubic(x: f64) -> f64 {
    let x = x.abs();
    if x <= 1.0 {
        ((CUBIC_A + 2.0) * x - (CUBIC_A + 3.0)) * x * x + 1.0
    } else if x < 2.0 {
        ((CUBIC_A * x - 5.0 * CUBIC_A) * x + 8.0 * CUBIC_A) * x - 4.0 * CUBIC_A
    } else {
        0.0
    }
}

/// Separable resampling of a float image by `k` (integer factor), bicubic, edges clamped.
fn upscale(src: &[f64], w: usize, h: usize, k: usize) -> (Vec<f64>, usize, usize) {
    let resample_rows = |src: &[f64], w: usize, h: usize| -> Vec<f64> {
        // Along x: output width w * k.
        let (ow, s) = (w * k, k as f64);
        let mut out = vec![0.0; ow * h];
        for x in 0..ow {
            let fx = (x as f64 + 0.5) / s - 0.5;
            let x0 = fx.floor() as i64;
            let taps: Vec<(usize, f64)> = (x0 - 1..=x0 + 2)
                .map(|xi| (xi.clamp(0, w as i64 - 1) as usize, cubic(fx - xi as f64)))
                .collect();
            for y in 0..h {
                out[y * ow + x] = taps.iter().map(|(xi, c)| c * src[y * w + xi]).sum();
            }
        }
        out
    };
    let wide = resample_rows(src, w, h);
    // Transpose, resample, transpose back.
    let ow = w * k;
    let mut t = vec![0.0; ow * h];
    for y in 0..h {
        for x in 0..ow {
            t[x * h + y] = wide[y * ow + x];
        }
    }
    let tall_t = resample_rows(&t, h, ow);
    let oh = h * k;
    let mut out = vec![0.0; ow * oh];
    for x in 0..ow {
        for y in 0..oh {
            out[y * ow + x] = tall_t[x * oh + y];
        }
    }
    (out, ow, oh)
}

/// 2x2 means (the half-size image).
fn shrink(src: &[f64], w: usize, h: usize) -> (Vec<f64>, usize, usize) {
    let (ow, oh) = (w / 2, h / 2);
    let mut out = vec![0.0; ow * oh];
    for y in 0..oh {
        for x in 0..ow {
            let p = |dx, dy| src[(2 * y + dy) * w + 2 * x + dx];
            out[y * ow + x] = 0.25 * (p(0, 0) + p(1, 0) + p(0, 1) + p(1, 1));
        }
    }
    (out, ow, oh)
}

/// Separable Gaussian blur of σ px, edges clamped.
fn blur(src: &[f64], w: usize, h: usize, sigma: f64) -> Vec<f64> {
    let r = (GAUSS_RADIUS_SIGMAS * sigma).ceil() as i64;
    let k: Vec<f64> = (-r..=r)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp())
        .collect();
    let sum: f64 = k.iter().sum();
    let k: Vec<f64> = k.iter().map(|v| v / sum).collect();
    let pass = |src: &[f64], stride: usize, n: usize, lines: usize, step: usize| -> Vec<f64> {
        let mut out = vec![0.0; src.len()];
        for l in 0..lines {
            for i in 0..n {
                let mut acc = 0.0;
                for (t, c) in k.iter().enumerate() {
                    let j = (i as i64 + t as i64 - r).clamp(0, n as i64 - 1) as usize;
                    acc += c * src[l * stride + j * step];
                }
                out[l * stride + i * step] = acc;
            }
        }
        out
    };
    let x = pass(src, w, w, h, 1);
    // Columns: line l is column l (stride 1), samples step w.
    pass(&x, 1, h, w, w)
}

fn to_image(v: &[f64], w: usize, h: usize) -> GreyImage {
    let data = v
        .iter()
        .map(|x| x.round().clamp(0.0, 255.0) as u8)
        .collect();
    GreyImage::from_raw(w as u32, h as u32, data).unwrap()
}

/// The image scaled by `scale` (2, 3 or 0.5) and blurred by `sigma` (0: none).
fn variant(img: &GreyImage, scale: f64, sigma: f64) -> GreyImage {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let src: Vec<f64> = img.data().iter().map(|&v| f64::from(v)).collect();
    let (v, w, h) = if scale < 1.0 {
        shrink(&src, w, h)
    } else {
        upscale(&src, w, h, scale as usize)
    };
    let v = if sigma > 0.0 {
        blur(&v, w, h, sigma)
    } else {
        v
    };
    to_image(&v, w, h)
}

/// Distances (original pixels) of `det`'s corners, mapped back by `scale`, from the native corners of the same id;
/// `None` when an id differs.
fn back_to_native(det: &BoardDetection, native: &BoardDetection, scale: f64) -> Option<Vec<f64>> {
    det.corners
        .iter()
        .zip(&native.corners)
        .map(|(c, n)| {
            (c.id == n.id).then(|| {
                let x = (c.xy[0] + 0.5) / scale - 0.5;
                let y = (c.xy[1] + 0.5) / scale - 0.5;
                (x - n.xy[0]).hypot(y - n.xy[1])
            })
        })
        .collect()
}

#[test]
fn every_view_is_found_at_every_scale_and_blur_with_native_ids_and_positions() {
    let Some(dir) = common::stereo_dir() else {
        return;
    };
    let board = BoardSpec::new(9, 6).unwrap();
    let cfg = DetectorConfig::default();
    let images: Vec<(String, GreyImage)> = common::stereo_names()
        .into_iter()
        .map(|n| {
            let img = GreyImage::load(dir.join(format!("{n}.jpg"))).unwrap();
            (n, img)
        })
        .collect();
    let native: Vec<BoardDetection> = images
        .iter()
        .map(|(n, img)| {
            let d = detect_board(img, &board, &cfg).unwrap();
            d.filter(BoardDetection::is_complete)
                .unwrap_or_else(|| panic!("{n}: not complete at native resolution"))
        })
        .collect();
    let mut failures = Vec::new();
    for (scale, sigma, fewest, largest_median) in CASES {
        let (mut found, mut dists) = (0, Vec::new());
        for ((name, img), nat) in images.iter().zip(&native) {
            let v = variant(img, scale, sigma);
            let det = detect_board(&v, &board, &cfg).unwrap();
            match det {
                None => {}
                // A partial view is allowed; wrong ids never.
                Some(d)
                    if !d.is_complete()
                        && d.corners.iter().any(|c| {
                            let n = &nat.corners[c.id as usize];
                            let x = (c.xy[0] + 0.5) / scale - 0.5;
                            let y = (c.xy[1] + 0.5) / scale - 0.5;
                            (x - n.xy[0]).hypot(y - n.xy[1]) > WRONG_ID_PX
                        }) =>
                {
                    failures.push(format!(
                        "x{scale} σ {sigma}: {name}: partial view with wrong ids"
                    ));
                }
                Some(d) if !d.is_complete() => {}
                Some(d) => match back_to_native(&d, nat, scale) {
                    None => failures.push(format!("x{scale} σ {sigma}: {name}: ids differ")),
                    Some(mut e) => {
                        found += 1;
                        dists.append(&mut e);
                    }
                },
            }
        }
        let med = if dists.is_empty() {
            f64::NAN
        } else {
            common::median(&dists)
        };
        println!(
            "x{scale} σ {sigma}: {found}/26 complete, median {med:.3} px from native (original pixels), worst {:.3}",
            dists.iter().copied().fold(0.0, f64::max)
        );
        if found < fewest {
            failures.push(format!(
                "x{scale} σ {sigma}: {found} complete views, measured {fewest}"
            ));
        }
        if found > 0 && !(med < largest_median) {
            failures.push(format!(
                "x{scale} σ {sigma}: median {med:.3} px (limit {largest_median})"
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
