//! Strip markers (6x2, 7x2 squares) rendered through a distorted camera: every vertex found with its true id.
//!
//! Truth for the border vertices: a board of `(squares_long + 1) x 3` inner corners rendered with the same pose has
//! its inner corners exactly at the strip's vertices (same centre, same distance), so its truth, by id
//! `r * (squares_long + 1) + c`, is the strip's vertex truth.

mod common;

use common::lab_board::render;
use common::render::Scene;
use lusar_vision::{
    GreyImage, Roi, SquareColour, StripConfig, StripSpec, VisionError, detect_strip,
    detect_strip_in,
};

fn spec(n: u32) -> StripSpec {
    StripSpec::new(n, 3.175).unwrap()
}

fn scene(n: u32, sq: f64, tilt: [f64; 2], roll: f64, margin: f64, seed: u64) -> Scene {
    Scene {
        cols: n - 1,
        rows: 1,
        square_px: sq,
        tilt_deg: tilt,
        roll_deg: roll,
        margin_squares: margin,
        blur: 0.7,
        noise: 2.0,
        seed,
        ..Scene::default()
    }
}

/// The vertex truth of a strip scene.
fn vertex_truth(s: &Scene) -> Vec<Option<[f64; 2]>> {
    let big = Scene {
        cols: s.cols + 2,
        rows: s.rows + 2,
        width: 64,
        height: 64,
        ..s.clone()
    };
    // Truth only: render a tiny image at the same pose (principal point moves with the size, so use full size).
    let big = Scene {
        width: s.width,
        height: s.height,
        ..big
    };
    render(&big).truth
}

struct Stats {
    inner: Vec<f64>,
    border: Vec<f64>,
    inferred: Vec<f64>,
    found: usize,
}

/// Checks every id against the truth (a wrong id fails), returns errors.
fn check(name: &str, img: &GreyImage, truth: &[Option<[f64; 2]>], sp: &StripSpec) -> Option<Stats> {
    let det = detect_strip(img, sp, &StripConfig::default()).unwrap();
    let Some(det) = det else {
        println!("{name}: nothing");
        return None;
    };
    let vc = sp.squares_long + 1;
    let mut st = Stats {
        inner: vec![],
        border: vec![],
        inferred: vec![],
        found: det.points.len(),
    };
    // A symmetric strip (even length) has two valid labellings of a full view (the detector's convention: vertex 0
    // nearer the image's top-left); the renderer's is one of them. Pick the one matching the first point, then
    // every point must agree with it.
    let n = sp.len() as u32;
    let turned = sp.squares_long.is_multiple_of(2)
        && det.points.first().is_some_and(|p| {
            let near = |id: u32| {
                truth[id as usize].is_some_and(|t| (p.xy[0] - t[0]).hypot(p.xy[1] - t[1]) < 1.5)
            };
            !near(p.id) && near(n - 1 - p.id)
        });
    for p in &det.points {
        let tid = if turned { n - 1 - p.id } else { p.id };
        let t = truth[tid as usize]
            .unwrap_or_else(|| panic!("{name}: id {} reported but outside the image", p.id));
        let d = (p.xy[0] - t[0]).hypot(p.xy[1] - t[1]);
        assert!(
            d < 1.5,
            "{name}: id {} is {d:.2} px from its truth: WRONG ID",
            p.id
        );
        let (c, r) = (p.id % vc, p.id / vc);
        if !p.measured {
            st.inferred.push(d);
        } else if r == 1 && c > 0 && c < sp.squares_long {
            st.inner.push(d);
        } else {
            st.border.push(d);
        }
    }
    println!(
        "{name}: {} of {} points ({} inferred), inner RMS {:.3} px, border RMS {:.3} px, inferred RMS {:.3}",
        st.found,
        sp.len(),
        st.inferred.len(),
        rms(&st.inner),
        rms(&st.border),
        rms(&st.inferred)
    );
    Some(st)
}

fn rms(v: &[f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

#[test]
fn full_strips_all_points() {
    let mut all_inner = vec![];
    let mut all_border = vec![];
    let mut all_inf = vec![];
    let mut k = 0;
    for n in [6u32, 7] {
        for (sq, tilt, roll, margin) in [
            (12.0, [10.0, -8.0], 15.0, 1.0),
            (16.0, [-15.0, 12.0], -30.0, 1.0),
            (20.0, [20.0, 5.0], 60.0, 1.0),
            (10.0, [5.0, 15.0], -10.0, 1.0),
            (14.0, [12.0, -10.0], 25.0, 0.0),
            (18.0, [-8.0, 18.0], -50.0, 0.0),
        ] {
            k += 1;
            let s = scene(n, sq, tilt, roll, margin, k);
            let r = render(&s);
            let truth = vertex_truth(&s);
            let sp = spec(n);
            let name = format!("{n}x2 sq {sq} tilt {tilt:?} roll {roll} margin {margin}");
            let st =
                check(&name, &r.image, &truth, &sp).unwrap_or_else(|| panic!("{name}: not found"));
            assert_eq!(st.found, sp.len(), "{name}: not all points");
            all_inner.extend(st.inner);
            all_border.extend(st.border);
            all_inf.extend(st.inferred);
        }
    }
    println!(
        "ALL: inner RMS {:.3} px (n {}), measured border RMS {:.3} px (n {}), inferred corners RMS {:.3} px (n {})",
        rms(&all_inner),
        all_inner.len(),
        rms(&all_border),
        all_border.len(),
        rms(&all_inf),
        all_inf.len()
    );
    assert!(rms(&all_inner) < 0.1);
    assert!(rms(&all_border) < 0.3);
}

#[test]
fn wrong_length_gives_nothing() {
    // A 7x2 strip searched as 6x2 and vice versa: nothing.
    for (n, other) in [(6u32, 7u32), (7, 6)] {
        let s = scene(n, 15.0, [10.0, 5.0], 20.0, 1.0, 3);
        let r = render(&s);
        let det = detect_strip(&r.image, &spec(other), &StripConfig::default()).unwrap();
        assert!(det.is_none(), "{n}x2 reported as {other}x2");
    }
}

/// Fewest points over the eight views of `partial_strips_never_wrong` (measured 174: every view identified, the
/// 7x2s cut at their far end with 21 of 24 points).
const PARTIAL_MIN_POINTS: usize = 165;

#[test]
fn partial_strips_never_wrong() {
    let (mut reported, mut views, mut identified) = (0, 0, 0);
    for n in [6u32, 7] {
        for (shift, roll) in [
            (-300.0, 0.0),
            (300.0, 180.0),
            (-290.0, 10.0),
            (305.0, -20.0),
        ] {
            let mut s = scene(n, 16.0, [8.0, 6.0], roll, 1.0, 7);
            s.shift_px = [shift, 0.0];
            let r = render(&s);
            let truth = vertex_truth(&s);
            let name = format!("{n}x2 partial shift {shift} roll {roll}");
            views += 1;
            if let Some(st) = check(&name, &r.image, &truth, &spec(n)) {
                reported += st.found;
                identified += 1;
            }
        }
    }
    println!("partial: {identified} of {views} views, {reported} points reported in total");
    assert_eq!(identified, views, "views identified");
    assert!(
        reported >= PARTIAL_MIN_POINTS,
        "{reported} points, at least {PARTIAL_MIN_POINTS} expected"
    );
}

/// Blank, natural-like and noise images hold no strip (their detection time is measured in `benches/strip.rs`).
#[test]
fn no_strip_gives_nothing() {
    let blank = GreyImage::filled(640, 480, 128).unwrap();
    let natural = common::natural_like(640, 480, 5);
    let mut noise = Scene {
        noise: 30.0,
        ..scene(6, 15.0, [0.0, 0.0], 0.0, 1.0, 9)
    };
    noise.shift_px = [5000.0, 5000.0];
    let noisy = render(&noise).image;
    for (name, img) in [("blank", blank), ("natural", natural), ("noise", noisy)] {
        for n in [6, 7] {
            let det = detect_strip(&img, &spec(n), &StripConfig::default()).unwrap();
            assert!(
                det.is_none(),
                "{name} {n}x2: false strip with {:?} points",
                det.map(|d| d.points.len())
            );
        }
    }
}

/// The photographic negative of a strip on bright tape: a strip with a bright first square on a dark body.
#[test]
fn dark_body_inverted() {
    // The poses and seeds of the first two views of `full_strips_all_points`.
    for n in [6u32, 7] {
        let k0 = if n == 6 { 0 } else { 6 };
        for (k, (sq, tilt, roll)) in [(12.0, [10.0, -8.0], 15.0), (16.0, [-15.0, 12.0], -30.0)]
            .into_iter()
            .enumerate()
        {
            let s = scene(n, sq, tilt, roll, 1.0, k0 + k as u64 + 1);
            let r = render(&s);
            let inv: Vec<u8> = r.image.data().iter().map(|&x| 255 - x).collect();
            let img = GreyImage::from_raw(r.image.width(), r.image.height(), inv).unwrap();
            let sp = StripSpec {
                first_square: SquareColour::Bright,
                ..spec(n)
            };
            let name = format!("inverted {n}x2 sq {sq} roll {roll}");
            let st = check(&name, &img, &vertex_truth(&s), &sp)
                .unwrap_or_else(|| panic!("{name}: not found"));
            assert_eq!(st.found, sp.len(), "{name}: not all points");
        }
    }
}

/// Many poses with one end cut by the image edge (or not): every reported id right (checked in `check`).
#[test]
fn random_partial_never_wrong() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(42);
    let (mut views, mut reported, mut points, mut cut) = (0, 0, 0, 0);
    for i in 0..40u64 {
        let n = if i % 2 == 0 { 6 } else { 7 };
        let mut s = scene(
            n,
            rng.random_range(10.0..20.0),
            [rng.random_range(-20.0..20.0), rng.random_range(-20.0..20.0)],
            rng.random_range(-180.0..180.0),
            if i % 3 == 0 { 0.0 } else { 1.0 },
            1000 + i,
        );
        s.shift_px = [
            rng.random_range(-330.0..330.0),
            rng.random_range(-250.0..250.0),
        ];
        let r = render(&s);
        let truth = vertex_truth(&s);
        let visible = truth.iter().filter(|t| t.is_some()).count();
        views += 1;
        if visible < truth.len() {
            cut += 1;
        }
        if let Some(st) = check(
            &format!("random {i} {n}x2 ({visible} visible)"),
            &r.image,
            &truth,
            &spec(n),
        ) {
            reported += 1;
            points += st.found;
        }
    }
    println!(
        "random: {views} views ({cut} cut), {reported} reported, {points} points, no wrong id"
    );
    // The views that give nothing are partial views of the 6x2, whose 180° symmetry leaves two labellings.
    assert!(reported >= 36, "only {reported} of {views} views reported");
}

/// A 7x2 strip pushed out of the image step by step: once its far end is cut, the part left can look like a whole
/// 6x2 whose tape lies just past the image edge. Searched as a 6x2 it must give nothing at every step (the end
/// beyond the last inner corner is then out of the image or shows the pattern continuing, never tape); searched as
/// a 7x2, every id it gives must be right.
/// Fewest of the 48 steps of `cut_longer_strip_is_not_a_shorter_one` identified as the 7x2 they are (measured 48).
const CUT_MIN_AS_SEVEN: usize = 46;

#[test]
fn cut_longer_strip_is_not_a_shorter_one() {
    let (mut as_seven, mut steps) = (0, 0);
    for (roll, sign) in [(0.0, 1.0), (180.0, 1.0), (0.0, -1.0), (90.0, 1.0)] {
        for k in 0..12 {
            let along = 250.0 + 8.0 * k as f64;
            let mut s = scene(7, 16.0, [6.0, -4.0], roll, 1.0, 50 + k);
            s.shift_px = if roll == 90.0 {
                [0.0, sign * (along - 80.0)]
            } else {
                [sign * along, 0.0]
            };
            let r = render(&s);
            let det = detect_strip(&r.image, &spec(6), &StripConfig::default()).unwrap();
            assert!(
                det.is_none(),
                "cut 7x2 (roll {roll}, shift {:?}) reported as a 6x2 with {} points",
                s.shift_px,
                det.map_or(0, |d| d.points.len())
            );
            let name = format!("cut 7x2 roll {roll} shift {:?}", s.shift_px);
            if check(&name, &r.image, &vertex_truth(&s), &spec(7)).is_some() {
                as_seven += 1;
            }
            steps += 1;
        }
    }
    println!("cut 7x2: {as_seven} of {steps} steps identified as 7x2, none as 6x2");
    // Measured: all 48 (a cut 7x2 keeps an end with tape and at least three inner corners at every step).
    assert!(
        as_seven >= CUT_MIN_AS_SEVEN,
        "only {as_seven} of {steps} steps identified as 7x2"
    );
}

/// The region search (for video: around the predicted pose) finds the same points as the whole-image search, in
/// the whole image's pixels; a region with no pixel in the image is an error naming it.
#[test]
fn region_search_matches_the_whole_image() {
    let s = scene(7, 15.0, [10.0, 5.0], 20.0, 1.0, 3);
    let r = render(&s);
    let cfg = StripConfig::default();
    let whole = detect_strip(&r.image, &spec(7), &cfg)
        .unwrap()
        .expect("whole image: strip");
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for p in &whole.points {
        (x0, y0, x1, y1) = (
            x0.min(p.xy[0]),
            y0.min(p.xy[1]),
            x1.max(p.xy[0]),
            y1.max(p.xy[1]),
        );
    }
    // Two squares of margin around the strip's vertices; an even origin keeps the half-resolution pixel grid (an
    // odd one moves the coarse candidates, and the refined points then differ within the refiner's convergence).
    let m = 30.0;
    let roi = Roi {
        x: ((x0 - m) as u32) & !1,
        y: ((y0 - m) as u32) & !1,
        width: (x1 - x0 + 2.0 * m) as u32,
        height: (y1 - y0 + 2.0 * m) as u32,
    };
    let part = detect_strip_in(&r.image, &spec(7), &cfg, roi)
        .unwrap()
        .expect("region: strip");
    assert_eq!(part.points.len(), whole.points.len());
    for (a, b) in part.points.iter().zip(&whole.points) {
        assert_eq!(a.id, b.id);
        let d = (a.xy[0] - b.xy[0]).hypot(a.xy[1] - b.xy[1]);
        // Equal up to f32 rounding of the sample positions (the crop shifts their coordinates).
        assert!(d < 1e-3, "id {}: {d} px apart", a.id);
    }
    // Elsewhere: nothing; outside the image: an error.
    let empty = Roi {
        x: 0,
        y: 0,
        width: 100,
        height: 100,
    };
    assert!(
        detect_strip_in(&r.image, &spec(7), &cfg, empty)
            .unwrap()
            .is_none()
    );
    let outside = Roi {
        x: 700,
        y: 10,
        width: 50,
        height: 50,
    };
    let err = detect_strip_in(&r.image, &spec(7), &cfg, outside).unwrap_err();
    assert!(matches!(err, VisionError::EmptyRoi { x: 700, .. }), "{err}");
}
