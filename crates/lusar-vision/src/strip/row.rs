//! Step 1 of [`crate::strip`]: the strip's inner row. Saddle candidates ([`crate::saddle`]) are linked to their
//! neighbours along an edge direction when one edge joins them ([`crate::grid::edge_between`]), and the longest
//! collinear, evenly spaced run of links is the row of inner corners (a strip two squares across has exactly one).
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

/// The coarse inner row (saddle positions, in order along the strip) of a strip of `n_sq` squares along, searched
/// at half resolution (`half`, when given) and then, if that is incomplete, at full resolution near the half
/// resolution's X-junction-like structure; `None` when no row of `cfg.min_inner_corners..n_sq` corners is found.
pub(crate) fn inner_row(
    img: &GreyImage,
    half: Option<&GreyImage>,
    n_sq: i64,
    min_contrast: f32,
    cfg: &StripConfig,
) -> Option<Vec<P>> {
    let min_inner = cfg.min_inner_corners;
    let mut coarse: Vec<P> = Vec::new();
    let mut region = Some(Roi::full(img));
    if let Some(h) = half {
        // Half resolution sees the larger squares' corners, whose full-resolution ring meets the tape; its
        // smoothing (σ = 2 full-resolution pixels) lowers the contrast, hence the halved threshold.
        let mc = 0.5 * min_contrast;
        let map = ResponseMap::compute_level(h, 2);
        let search = saddle::search_saddles(&map, cfg.relative_threshold, mc, true);
        if search.saddles.len() >= min_inner {
            coarse = find_row(&map, &search.saddles, cfg.max_square_px, 0.5 * mc);
        }
        if coarse.len() as i64 >= n_sq - 1 {
            // Complete (or too long: the wrong strip, which full resolution cannot shorten).
            return (coarse.len() as i64 == n_sq - 1).then_some(coarse);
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
            let row = find_row(&map, &cands, cfg.max_square_px, 0.5 * min_contrast);
            if row.len() > coarse.len() {
                coarse = row;
            }
        }
    }
    (coarse.len() >= min_inner && (coarse.len() as i64) < n_sq).then_some(coarse)
}

/// Finds the longest collinear, evenly spaced run of linked saddles: links are at most `max_px` long and need an
/// edge of at least `min_step` grey levels between their saddles.
fn find_row(map: &ResponseMap, cands: &[saddle::Saddle], max_px: f32, min_step: f32) -> Vec<P> {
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
    let mut best: Vec<P> = Vec::new();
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
            if run.len() > best.len() {
                best = run;
            }
        }
    }
    best
}
