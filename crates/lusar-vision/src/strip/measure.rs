//! Step 2 of [`crate::strip`]: the row measured. The coarse inner row is completed at its ends, its corners are
//! refined ([`crate::refine`]), and the local square vectors are measured: `u` along the row (from the spacing),
//! `v` across it (the direction of the edge between the column's two squares, fitted to edge points, and its
//! length where that edge ends at the tape on either side; then corrected by a first refinement of the
//! long-border vertices). The inner corners are then refined again in a window no wider than the shorter square
//! side, or, where `v` could not be measured (a face too foreshortened or too dim for its edges), in the smallest
//! window: the along-spacing window reached the tape there and put every other inner corner of the virtual lab's
//! dim 7x2 faces 0.5-1.0 px off (inner saddles of the narrow-rig study 0.076 -> 0.042 px RMS per axis, their
//! per-frame mean offset 0.029 -> 0.009 px).

use crate::image::GreyImage;
use crate::refine::{self, RefineMethod};

use super::config::StripConfig;
use super::edges::{
    BEYOND_REACH, EDGE_PROFILE_REACH, EDGE_PROFILE_STEP_PX, SAMPLE_RADIUS, TAPE_CONTRAST,
    TAPE_UNIFORMITY, edge_points, sample,
};
use super::identify::{End, classify_end, colour_parity};
use super::plane::{P, add, fit_line, intersect, line_dist, mul, norm, perp, sub};

/// Contrast (grey levels) assumed when classifying an end before the strip's contrast is measured.
const ROUGH_CONTRAST: f32 = 40.0;
/// A sharpened vertex may move at most this fraction of a square from its gradient-refined position.
const MAX_SHARPEN_SHIFT: f64 = 0.15;
/// Edge points of the column edge through an inner corner are measured out to this fraction of a square.
const V_EDGE_REACH: f64 = 0.7;
/// The end of the column edge (the tape) is searched from / to these fractions of a square from the corner.
const V_SEARCH_FROM: f64 = 0.5;
/// See [`V_SEARCH_FROM`].
const V_SEARCH_TO: f64 = 1.8;
/// The two squares either side of the column edge are sampled this fraction of a square away from it.
const V_SIDE_OFFSET: f64 = 0.3;
/// Largest ratio of the across and along square lengths accepted (either way). Oblique faces foreshorten one side:
/// the virtual lab's views of the probe's top face give 0.6 (ratio 1.7), which 1.5 rejected, leaving those columns'
/// border vertices unchecked. [`V_SEARCH_FROM`] = 0.5 cannot measure below 0.5 (ratio 2) anyway.
const MAX_V_RATIO: f64 = 1.9;
/// A refined corner or border vertex may move at most this fraction of the spacing from its prediction.
const MAX_BORDER_SHIFT: f64 = 0.3;
/// Tape samples beyond a border are centred this fraction of a square past it (clear of the border's blur, inside
/// [`BEYOND_REACH`] with [`TAPE_SAMPLE_RADIUS`]).
const TAPE_SAMPLE_OUT: f64 = 0.14;
/// Sample radius (fraction of a square) of the tape samples beyond a border.
const TAPE_SAMPLE_RADIUS: f64 = 0.06;
/// A border vertex farther than this fraction of a square from the lines the other points give (its column's edge
/// through the inner corner, its long border through the other border vertices, the inner row for an end column's
/// vertex) is rejected, not reported: a missing vertex costs the pose solvers one point, a wrong one biases them
/// (they weight all points equally). Correct vertices lie within ~0.02 square of those lines on the rendered views
/// (0.05 px RMS at 10-20 px squares); 0.08 square is 1 px at 12 px squares.
const MAX_BORDER_LINE_DIST: f64 = 0.08;
/// A long-border vertex whose distance from its inner corner (along the column) differs from the measured square
/// length across the strip (where the column's two squares stop differing, [`estimate_v`]) by more than this
/// fraction of it is rejected: the probe body's edge lies 0.4 square beyond the border on the paper's faces (see
/// [`BEYOND_REACH`]) and a vertex caught by it is collinear with its column and with other caught vertices.
const MAX_BORDER_LENGTH_ERR: f64 = 0.08;

/// The measured inner row.
#[derive(Debug, Clone)]
pub(crate) struct MeasuredRow {
    /// Refined inner corners, in order along the row.
    pub(crate) q: Vec<P>,
    /// Square vectors along the row at each corner.
    pub(crate) u: Vec<P>,
    /// Square vectors across the row (towards `+v`, the chirality of [`perp`]) at each corner.
    pub(crate) v: Vec<P>,
    /// Direction of each corner's column edge, where measured.
    pub(crate) column_dir: Vec<Option<P>>,
    /// Whether observed square 0 on the `-v` side is dark.
    pub(crate) dark00: bool,
    /// Mean dark-light contrast of the squares (grey levels).
    pub(crate) contrast: f32,
}

/// Measures the coarse row of a strip of `n_sq` squares along (see the module documentation); `None` when a corner
/// cannot be refined or the colours do not alternate.
pub(crate) fn measure_row(
    img: &GreyImage,
    cfg: &StripConfig,
    n_sq: i64,
    min_contrast: f32,
    mut coarse: Vec<P>,
) -> Option<MeasuredRow> {
    grow_ends(img, cfg, n_sq, min_contrast, &mut coarse);
    let m = coarse.len();
    // Refine the inner corners.
    let mut q: Vec<P> = Vec::with_capacity(m);
    for (k, &c) in coarse.iter().enumerate() {
        let nb = if k + 1 < m {
            coarse[k + 1]
        } else {
            coarse[k - 1]
        };
        let hw = cfg.half_window(cfg.window_ratio, norm(sub(nb, c)));
        let r = refine::refine(img, c[0], c[1], hw, cfg.refine)?;
        q.push([r.x, r.y]);
    }
    // Local square vectors.
    let u: Vec<P> = (0..m)
        .map(|k| {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(m - 1));
            mul(sub(q[b], q[a]), 1.0 / (b - a) as f64)
        })
        .collect();
    let mut v: Vec<P> = u.iter().map(|&x| perp(x)).collect();
    let (dark00, contrast) = colour_parity(img, &q, &u, &v, min_contrast)?;
    // Measure v: the direction of the edge between the two squares across the row, its length where that edge ends
    // at the tape on either side (perspective foreshortens across and along the strip differently).
    // The column edge's direction at each corner, where measured: border vertices are validated against it.
    let mut column_dir: Vec<Option<P>> = vec![None; m];
    // Whether v at each corner was measured (edge or border vertices) rather than assumed perpendicular.
    let mut v_measured = vec![false; m];
    for k in 0..m {
        if let Some(x) = estimate_v(img, q[k], u[k], contrast) {
            v[k] = x;
            column_dir[k] = Some(x);
            v_measured[k] = true;
        }
    }
    // Improve v from the long-border vertices of the middle corners (perspective: v is not exactly perp(u)).
    for k in 0..m {
        let s = norm(u[k]);
        let mut acc = [0.0, 0.0];
        let mut cnt = 0.0;
        for sign in [1.0, -1.0] {
            let pred = add(q[k], mul(v[k], sign));
            if let Some(r) =
                refine_border(img, cfg, pred, u[k], mul(v[k], sign), s, contrast, false)
                && column_dir[k].is_none_or(|d| on_column(r, q[k], d, s))
            {
                acc = add(acc, mul(sub(r, q[k]), sign));
                cnt += 1.0;
            }
        }
        if cnt > 0.0 {
            v[k] = mul(acc, 1.0 / cnt);
            v_measured[k] = true;
        }
    }
    // Re-refine the inner corners in a window no wider than the square across the strip: on a foreshortened face
    // a window of `window_ratio` x the along spacing reaches the tape beyond the long borders, whose edges pull the
    // corner.
    // Where v was not measured the across side is unknown (a face too foreshortened for `estimate_v`, or too dim
    // for its edges): the smallest window, which cannot reach the tape of any strip the saddle search finds (on
    // the virtual lab's dim 7x2 faces the along-spacing window put every other inner corner 0.5-1.0 px off).
    for k in 0..m {
        let side = norm(u[k]).min(norm(v[k]));
        if !v_measured[k] {
            if let Some(r) = refine::refine(img, q[k][0], q[k][1], cfg.min_half_window, cfg.refine)
                && norm(sub([r.x, r.y], q[k])) < MAX_BORDER_SHIFT * side
            {
                q[k] = [r.x, r.y];
            }
        } else if side < norm(u[k]) {
            let hw = cfg.half_window(cfg.window_ratio, side);
            if let Some(r) = refine::refine(img, q[k][0], q[k][1], hw, cfg.refine)
                && norm(sub([r.x, r.y], q[k])) < MAX_BORDER_SHIFT * side
            {
                q[k] = [r.x, r.y];
            }
        }
    }
    Some(MeasuredRow {
        q,
        u,
        v,
        column_dir,
        dark00,
        contrast,
    })
}

/// A saddle missed at an end of the row (the pattern visibly continues): predicted, refined, kept if it moved
/// little (its colours are checked later with every other corner). Grows `coarse` up to `n_sq - 1` corners.
fn grow_ends(
    img: &GreyImage,
    cfg: &StripConfig,
    n_sq: i64,
    min_contrast: f32,
    coarse: &mut Vec<P>,
) {
    for _ in 0..n_sq {
        if coarse.len() as i64 >= n_sq - 1 {
            break;
        }
        let mut grown = false;
        for front in [false, true] {
            let l = coarse.len();
            let (last, prev) = if front {
                (coarse[0], coarse[1])
            } else {
                (coarse[l - 1], coarse[l - 2])
            };
            let step = sub(last, prev);
            let s = norm(step);
            // Rough contrast: the end's classification only needs "opposite colours beyond".
            let c_est = 2.0 * min_contrast;
            if classify_end(img, last, step, perp(step), s, c_est.max(ROUGH_CONTRAST))
                != End::Continues
            {
                continue;
            }
            let pred = add(last, step);
            let hw = cfg.half_window(cfg.window_ratio, s);
            if let Some(r) = refine::refine(img, pred[0], pred[1], hw, cfg.refine)
                && norm(sub([r.x, r.y], pred)) < MAX_BORDER_SHIFT * s
            {
                if front {
                    coarse.insert(0, [r.x, r.y]);
                } else {
                    coarse.push([r.x, r.y]);
                }
                grown = true;
                if coarse.len() as i64 >= n_sq - 1 {
                    break;
                }
            }
        }
        if !grown {
            break;
        }
    }
}

/// Whether border vertex `p` lies where the column through inner corner `q` with measured across vector `d` (the
/// square across the strip, [`estimate_v`]) ends: within [`MAX_BORDER_LINE_DIST`] x `s` of the column's line and
/// within [`MAX_BORDER_LENGTH_ERR`] of `|d|` from `q` along it.
fn on_column(p: P, q: P, d: P, s: f64) -> bool {
    let len = norm(d).max(1e-9);
    let w = sub(p, q);
    let along = (w[0] * d[0] + w[1] * d[1]).abs() / len;
    line_dist(p, q, d) < MAX_BORDER_LINE_DIST * s
        && (along - len).abs() < MAX_BORDER_LENGTH_ERR * len
}

/// Refines a border vertex predicted at `pred`: `along` is the square vector along the border, `out` the outward
/// one. For a T-junction (`corner == false`) the two squares inside must differ and the tape beyond be uniform;
/// for an outer corner the one square inside must contrast with the tape. `None` when unverified.
#[allow(clippy::too_many_arguments)]
fn refine_border(
    img: &GreyImage,
    cfg: &StripConfig,
    pred: P,
    along: P,
    out: P,
    s: f64,
    contrast: f32,
    corner: bool,
) -> Option<P> {
    let r = SAMPLE_RADIUS * s;
    let at = |a: f64, b: f64| sample(img, add(pred, add(mul(along, a), mul(out, b))), r);
    // Tape beyond the border: close to it (the probe body's edge may be near, see BEYOND_REACH).
    let tape_at = |a: f64, b: f64| {
        sample(
            img,
            add(pred, add(mul(along, a), mul(out, b))),
            TAPE_SAMPLE_RADIUS * s.min(norm(out)),
        )
    };
    let (o, t) = (TAPE_SAMPLE_OUT, TAPE_SAMPLE_OUT);
    if corner {
        // The square is inward (-out) and towards the strip (-along side is beyond the end: `along` points away).
        let inside = at(-0.5, -0.5)?;
        let tape = [tape_at(t, o)?, tape_at(-0.5, o)?, tape_at(t, -0.5)?];
        let t = tape.iter().sum::<f32>() / 3.0;
        let spread = tape.iter().fold(0.0f32, |a, &x| a.max((x - t).abs()));
        if spread > TAPE_UNIFORMITY * contrast || (inside - t).abs() < TAPE_CONTRAST * contrast {
            return None;
        }
    } else {
        let (a, b) = (at(-0.5, -0.5)?, at(0.5, -0.5)?);
        let (t0, t1) = (tape_at(-0.5, o)?, tape_at(0.5, o)?);
        let t = 0.5 * (t0 + t1);
        if (a - b).abs() < TAPE_CONTRAST * contrast
            || (t0 - t1).abs() > TAPE_UNIFORMITY * contrast
            || (t - a).abs().max((t - b).abs()) < TAPE_CONTRAST * contrast
        {
            return None;
        }
    }
    // The window and shift limits in units of the shorter square side: a foreshortened side leaves proportionally
    // less tape (and so less room before the probe body's edge) in pixels.
    let s = s.min(norm(out));
    let hw = cfg.half_window(cfg.border_window_ratio, s);
    // Gradient orthogonality whatever `cfg.refine` says: the result is only checked here and then replaced by the
    // intersection of the two edge lines through it (`sharpen`).
    let res = refine::refine(
        img,
        pred[0],
        pred[1],
        hw,
        RefineMethod::GradientOrthogonality,
    )?;
    let p = [res.x, res.y];
    // Only the line intersection is reported: the gradient refiner alone is pulled by a nearby second edge.
    if norm(sub(p, pred)) >= MAX_BORDER_SHIFT * s {
        return None;
    }
    sharpen(img, p, along, out, contrast, corner)
}

/// Sharpens a border vertex near `x0` as the intersection of the two edge lines through it, each fitted to edge
/// points on the segments one square either way along `u` (resp. `v`); `None` (keep `x0`) when either line has too
/// few points or the result moves more than [`MAX_SHARPEN_SHIFT`] of a square.
fn sharpen(img: &GreyImage, x0: P, u: P, v: P, contrast: f32, corner: bool) -> Option<P> {
    let s = norm(u);
    let mut lines = Vec::with_capacity(2);
    // Profiles across the border (normal `v`, outward) reach only BEYOND_REACH past it; so do the profiles across
    // the end column's edge at an outer corner (normal `u` points past the strip's end).
    for (a, b, beyond) in [
        (u, v, BEYOND_REACH),
        (
            v,
            u,
            if corner {
                BEYOND_REACH
            } else {
                EDGE_PROFILE_REACH
            },
        ),
    ] {
        let nb = mul(b, 1.0 / norm(b).max(1e-9));
        let mut pts = Vec::new();
        // Profile reach in units of the square side along the profile (foreshortening shrinks it in pixels).
        let sn = norm(b);
        edge_points(img, x0, a, nb, sn, contrast, beyond, &mut pts);
        edge_points(img, x0, mul(a, -1.0), nb, sn, contrast, beyond, &mut pts);
        lines.push(fit_line(&pts)?);
    }
    let ((c1, d1), (c2, d2)) = (lines[0], lines[1]);
    let x = intersect(c1, add(c1, d1), c2, add(c2, d2))?;
    (norm(sub(x, x0)) < MAX_SHARPEN_SHIFT * s.min(norm(v))).then_some(x)
}

/// The square vector across the strip at inner corner `q`: direction from edge points on the column edge through
/// `q`, length from where the two squares either side of it stop differing (the tape), averaged over both sides.
/// `None` if either is not measured or the across / along ratio exceeds [`MAX_V_RATIO`].
fn estimate_v(img: &GreyImage, q: P, u: P, contrast: f32) -> Option<P> {
    let s = norm(u);
    let uh = mul(u, 1.0 / s.max(1e-9));
    let v0 = perp(u);
    let mut pts = vec![q];
    let r = EDGE_PROFILE_REACH;
    edge_points(img, q, mul(v0, V_EDGE_REACH), uh, s, contrast, r, &mut pts);
    edge_points(img, q, mul(v0, -V_EDGE_REACH), uh, s, contrast, r, &mut pts);
    let (_, mut d) = fit_line(&pts)?;
    if d[0] * v0[0] + d[1] * v0[1] < 0.0 {
        d = mul(d, -1.0);
    }
    let f = |p: P| {
        img.contains(p[0] as f32, p[1] as f32, 1.0)
            .then(|| img.bilinear(p[0] as f32, p[1] as f32))
    };
    let mut len = 0.0;
    for sign in [1.0, -1.0] {
        let dd = mul(d, sign);
        let mut t = V_SEARCH_FROM * s;
        let mut found = None;
        while t < V_SEARCH_TO * s {
            let c = add(q, mul(dd, t));
            let a = f(add(c, mul(uh, V_SIDE_OFFSET * s)))?;
            let b = f(add(c, mul(uh, -V_SIDE_OFFSET * s)))?;
            if (a - b).abs() < 0.5 * contrast {
                found = Some(t);
                break;
            }
            t += EDGE_PROFILE_STEP_PX;
        }
        len += found?;
    }
    let v = mul(d, 0.5 * len);
    let ratio = norm(v) / s;
    (1.0 / MAX_V_RATIO..=MAX_V_RATIO)
        .contains(&ratio)
        .then_some(v)
}
