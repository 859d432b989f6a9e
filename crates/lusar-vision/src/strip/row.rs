//! Step 1 of [`crate::strip`]: candidate inner rows. Saddle candidates ([`crate::saddle`]) are linked to their
//! neighbours along an edge direction when one edge joins them ([`crate::grid::edge_between`]); every maximal
//! collinear, evenly spaced run of links (one not contained in a longer run) is a candidate row of inner corners
//! (a strip two squares across has exactly one). Runs longer than the strip's `squares_long - 1` corners belong to
//! another, longer strip and are not candidates; the others are ranked complete first, then by length, and the
//! caller measures and identifies them in that order until one gives ids (at most [`MAX_ROW_CANDIDATES`]). Taking
//! only the longest run lost the 6x2 face whenever the 7x2's row was in view but could not be identified (a dim,
//! foreshortened top face): four of the virtual lab's 22 narrow-rig reconstruction frames of seed 1.
//!
//! The search runs at half resolution first (a quarter of the work; it sees the larger squares' corners, whose
//! full-resolution ring meets the tape), then, only if that finds no complete row, at full resolution within
//! [`StripConfig::full_res_margin_px`] of the half resolution's X-junction-like peaks (none: no strip, the fast
//! "not found" path).

use crate::grid::edge_between;
use crate::image::{GreyImage, Roi};
use crate::saddle::{self, ResponseMap};

use super::config::StripConfig;
use super::plane::{P, add, mul, norm, sub};

/// Two neighbouring saddles of the row must be within this angle of one of each one's edge directions (the cosine
/// of 15°).
const LINK_ANGLE_COS: f32 = 0.966;
/// Successive spacings along a run may differ by at most this ratio (perspective changes the spacing slowly).
const MAX_SPACING_RATIO: f64 = 1.3;
/// Successive steps of a run may turn by at most this (radians): lens distortion bends rows only slightly.
const MAX_TURN_RAD: f64 = 0.15;
/// Shortest link (pixels): below, a saddle pair is noise or the same corner.
pub(crate) const MIN_LINK_PX: f32 = 3.5;
/// A candidate two steps beyond a run's end closes a one-saddle gap if within this fraction of the step of its
/// prediction.
const GAP_TOLERANCE: f64 = 0.15;
/// Most candidate rows measured and identified per search: the strip's own row, the other strip's, and a couple
/// of runs along the probe body's edges or the background cover a real scene; more only costs time on an image
/// without the strip.
pub(crate) const MAX_ROW_CANDIDATES: usize = 4;

/// A shorter run with a saddle within this fraction of its spacing of a longer run's saddle lies along that run
/// (the same corner seen twice is well under a pixel apart; neighbouring corners a whole spacing).
const OVERLAP_FRACTION: f64 = 0.5;

/// A run of saddles: positions in order along it (gap fills included) and the candidate indices it used.
struct Run {
    points: Vec<P>,
    used: Vec<usize>,
}

/// The candidate inner rows (saddle positions, in order along the strip) of a strip of `n_sq` squares along, best
/// first (see the module documentation), searched at half resolution (`half`, when given) and then, if that finds
/// no complete row, at full resolution near the half resolution's X-junction-like structure. Every candidate has
/// `cfg.min_inner_corners..n_sq` corners; empty when there is none.
pub(crate) fn inner_rows(
    img: &GreyImage,
    half: Option<&GreyImage>,
    n_sq: i64,
    min_contrast: f32,
    cfg: &StripConfig,
) -> Vec<Vec<P>> {
    let min_inner = cfg.min_inner_corners;
    let mut runs: Vec<Vec<P>> = Vec::new();
    let mut region = Some(Roi::full(img));
    if let Some(h) = half {
        // Half resolution sees the larger squares' corners, whose full-resolution ring meets the tape; its
        // smoothing (σ = 2 full-resolution pixels) lowers the contrast, hence the halved threshold.
        let mc = 0.5 * min_contrast;
        let map = ResponseMap::compute_level(h, 2);
        let search = saddle::search_saddles(&map, cfg.relative_threshold, mc, true);
        if search.saddles.len() >= min_inner {
            runs = find_rows(&map, &search.saddles, cfg.max_square_px, 0.5 * mc);
        }
        let rows = select(runs.clone(), n_sq, min_inner);
        if rows.iter().any(|r| r.len() as i64 == n_sq - 1) {
            return rows;
        }
        region = if search.prechecked < min_inner {
            None
        } else {
            search
                .prechecked_bounds
                .and_then(|b| Roi::around(b, cfg.full_res_margin_px, img.width(), img.height()))
        };
    }
    if let Some(region) = region {
        let map = ResponseMap::compute_roi(img, 1, region);
        let cands =
            saddle::search_saddles(&map, cfg.relative_threshold, min_contrast, true).saddles;
        if cands.len() >= min_inner {
            let mut full = find_rows(&map, &cands, cfg.max_square_px, 0.5 * min_contrast);
            // Full resolution first at equal length: it sees the smaller squares' corners better.
            full.append(&mut runs);
            runs = full;
        }
    }
    select(runs, n_sq, min_inner)
}

/// The candidates among `runs` (longest first, stable): a run lying along a longer one (any of its saddles within
/// [`OVERLAP_FRACTION`] of its spacing of the longer run's) is part of that row, seen at the other level or broken
/// by a missed saddle, and is no candidate: tried alone it would be a partial view of the longer row, whose ends
/// a dim strip can misread (a 4-saddle piece of a dim 7x2's row, taken as its end, gave ids two squares off
/// before this rule). Of the rest, those of `min_inner..n_sq` saddles, complete ones first, at most
/// [`MAX_ROW_CANDIDATES`].
fn select(mut runs: Vec<Vec<P>>, n_sq: i64, min_inner: usize) -> Vec<Vec<P>> {
    runs.sort_by_key(|r| std::cmp::Reverse(r.len()));
    let mut seen: Vec<&Vec<P>> = Vec::new();
    let mut rows: Vec<Vec<P>> = Vec::new();
    for r in &runs {
        let spacing = r
            .windows(2)
            .map(|w| norm(sub(w[1], w[0])))
            .fold(f64::INFINITY, f64::min);
        let along = |k: &Vec<P>| {
            r.iter().any(|p| {
                k.iter()
                    .any(|q| norm(sub(*p, *q)) < OVERLAP_FRACTION * spacing)
            })
        };
        if seen.iter().any(|k| along(k)) {
            continue;
        }
        seen.push(r);
        if r.len() >= min_inner && (r.len() as i64) < n_sq {
            rows.push(r.clone());
        }
    }
    rows.sort_by_key(|r| r.len() as i64 != n_sq - 1);
    rows.truncate(MAX_ROW_CANDIDATES);
    rows
}

/// Finds the maximal collinear, evenly spaced runs of linked saddles (each not contained in a longer one), longest
/// first: links are at most `max_px` long and need an edge of at least `min_step` grey levels between their
/// saddles.
fn find_rows(
    map: &ResponseMap,
    cands: &[saddle::Saddle],
    max_px: f32,
    min_step: f32,
) -> Vec<Vec<P>> {
    let n = cands.len();
    let pts: Vec<[f32; 2]> = cands.iter().map(|c| [c.x, c.y]).collect();
    let aligned = |k: usize, d: [f32; 2], len: f32| {
        cands[k]
            .edges
            .iter()
            .any(|e| ((e[0] * d[0] + e[1] * d[1]) / len).abs() > LINK_ANGLE_COS)
    };
    // Links: for each candidate, its nearest linked neighbours (indices).
    let mut links: Vec<Vec<usize>> = vec![Vec::new(); n];
    for a in 0..n {
        for b in (a + 1)..n {
            let d = [pts[b][0] - pts[a][0], pts[b][1] - pts[a][1]];
            let len = d[0].hypot(d[1]);
            if !(MIN_LINK_PX..=max_px).contains(&len) || !aligned(a, d, len) || !aligned(b, d, len)
            {
                continue;
            }
            if edge_between(map, pts[a], pts[b], min_step).is_some() {
                links[a].push(b);
                links[b].push(a);
            }
        }
    }
    let p = |k: usize| [pts[k][0] as f64, pts[k][1] as f64];
    let mut runs: Vec<Run> = Vec::new();
    for a in 0..n {
        for &b in &links[a] {
            // Grow a run a -> b -> ... greedily forwards only (every run is found from its first pair).
            let mut used = vec![a, b];
            let mut run = vec![p(a), p(b)];
            loop {
                let (p1, p0) = (run[run.len() - 1], run[run.len() - 2]);
                let k1 = used[used.len() - 1];
                let step = sub(p1, p0);
                let pred = add(p1, step);
                let ok_step = |s: P, step: P| {
                    let ratio = norm(s) / norm(step);
                    let turn = (step[0] * s[1] - step[1] * s[0])
                        .atan2(step[0] * s[0] + step[1] * s[1])
                        .abs();
                    (1.0 / MAX_SPACING_RATIO..=MAX_SPACING_RATIO).contains(&ratio)
                        && turn < MAX_TURN_RAD
                };
                let next = links[k1]
                    .iter()
                    .copied()
                    .filter(|k| !used.contains(k))
                    .filter(|&k| ok_step(sub(p(k), p1), step))
                    .min_by(|&x, &y| norm(sub(p(x), pred)).total_cmp(&norm(sub(p(y), pred))));
                if let Some(k) = next {
                    used.push(k);
                    run.push(p(k));
                    continue;
                }
                // One missing saddle (e.g. a response plateau): a candidate two steps on, exactly in line; the gap
                // is filled by the prediction (refined and colour-checked later like every inner corner).
                let pred2 = add(p1, mul(step, 2.0));
                let far = (0..n)
                    .filter(|k| !used.contains(k))
                    .filter(|&k| norm(sub(p(k), pred2)) < GAP_TOLERANCE * norm(step))
                    .min_by(|&x, &y| norm(sub(p(x), pred2)).total_cmp(&norm(sub(p(y), pred2))));
                match far {
                    Some(k) => {
                        let mid = mul(add(p1, p(k)), 0.5);
                        used.push(k);
                        run.push(mid);
                        run.push(p(k));
                    }
                    None => break,
                }
            }
            runs.push(Run { points: run, used });
        }
    }
    // Longest first (ties: the order found), then keep each run not contained in one kept before it: a run grown
    // from a later pair of a row is that row's tail.
    runs.sort_by_key(|r| std::cmp::Reverse(r.points.len()));
    let mut kept: Vec<Run> = Vec::new();
    for r in runs {
        if !kept
            .iter()
            .any(|k| r.used.iter().all(|i| k.used.contains(i)))
        {
            kept.push(r);
        }
    }
    kept.into_iter().map(|r| r.points).collect()
}
