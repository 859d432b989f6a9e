//! Step 5 of [`crate::strip`]: a strip's border vertices as intersections of fitted edge lines.
//!
//! ## Mathematics
//! Every border vertex is where two straight edges of the printed pattern meet, so it is computed as the
//! intersection of two lines, each fitted (total least squares) to sub-pixel edge points: the 50 % crossings of
//! short grey-level profiles across the edge, measured where the edge is (away from the vertices' blur).
//! - A **long-border vertex** of inner column `k` (vertex row 0 or 2): the column's edge line (through the inner
//!   corner `q_k`, fitted to the edge between the column's two squares, the measured row's `column_dir`) meets the
//!   long border's line, fitted *locally* to the edge points of the border segments within
//!   [`LOCAL_SQUARES`] squares of the vertex (lens distortion bends a long border slightly).
//! - An **end column's row vertex**: the row edge between the end column's two squares (through the last inner
//!   corner) meets the end edge (where the squares meet the tape beyond the strip's end).
//! - An **outer corner**: the end edge meets the long border's line.
//!
//! The long border is measured on *every* square along it, the dark ones (strong contrast with the mid-grey tape)
//! and the light ones where they differ from the tape by [`EDGE_MIN_CONTRAST`] of the square contrast, so a vertex
//! between a light square and the tape still has a well determined border line from its neighbours. No corner
//! refiner is used on the border: with the probe body's dark edge 0.4 square beyond the long borders, the gradient
//! refiner's window takes in that second edge and is pulled up to 0.2 square outward.
//!
//! Each long border is first measured at the predicted positions (`q_k ± v_k`), a line is fitted to all its points,
//! and it is measured again centred on that line, so the profiles (reaching only [`BEYOND_REACH`] past the border,
//! clear of the probe body's edge) straddle the edge even when the prediction was off.
//!
//! ## Validation (a wrong vertex biases the pose solvers, a missing one only costs a point)
//! - Only segments between columns whose across vector was measured are used (an unmeasured one is a guess).
//! - A fitted line is kept only when its points' RMS distance is below [`MAX_FIT_RMS`] of a square (after dropping
//!   outliers farther than [`OUTLIER_SQUARES`]).
//! - A vertex is kept only within [`MAX_PREDICTION_SHIFT`] of a square from its prediction, at a plausible
//!   distance from its inner corner ([`LENGTH_RATIO`]), and in line with the other vertices of its border: its
//!   distance from its base and its offset along the row within [`MAX_LENGTH_DEVIATION`] of the other columns'
//!   trend (`consistent_lengths`).
//! - Strips dimmer than [`super::StripConfig::border_contrast_ratio`] times the detector's smallest contrast get
//!   none.

use crate::image::GreyImage;

use super::edges::{BEYOND_REACH, EDGE_PROFILE_REACH, EDGE_PROFILE_STEP_PX, EDGE_SAMPLES};
use super::plane::{P, add, fit_line, intersect, line_dist, mul, norm, sub};

/// An edge across a border segment is measured when its two sides differ by at least this fraction of the square
/// contrast: the light squares of the probe's strips differ from its mid-grey tape by only ~0.25 of the
/// dark-light contrast (30 of 120 grey levels on the virtual lab's views), several times the noise.
const EDGE_MIN_CONTRAST: f32 = 0.15;
/// A column edge (between a dark and a light square) is measured where its sides differ by this fraction of the
/// square contrast.
const COLUMN_MIN_CONTRAST: f32 = 0.35;
/// Where (fractions of the segment from the inner corner to the border) a column edge is measured: near the
/// inner corner, whose X-junction blurs both sides alike, and short of the border, whose T-junction with the
/// tape does not (a light square barely changes next to the mid-grey tape, a dark one brightens), which pulls the
/// crossings and turns the line.
const COLUMN_SAMPLES: [f64; 4] = [0.15, 0.3, 0.45, 0.6];
/// Squares either side of a long-border vertex whose border segments give its local line: two squares cover
/// both colours on each side, short enough for lens distortion's curvature to stay below the edge noise.
const LOCAL_SQUARES: i64 = 2;
/// Fewest edge points for a local border line.
const MIN_LINE_POINTS: usize = 4;
/// Edge points farther than this fraction of a square from their line are outliers (e.g. a profile caught by the
/// probe body's edge); they are dropped, worst first, before the line is refitted.
const OUTLIER_SQUARES: f64 = 0.04;
/// A fitted line whose points' RMS distance exceeds this fraction of a square is not trusted (the rendered views'
/// edge points scatter by ~0.01 square).
const MAX_FIT_RMS: f64 = 0.02;
/// A vertex farther than this fraction of a square from its prediction is rejected: the predictions (inner corner
/// plus measured square vectors) are good to ~0.15 square, a vertex on the wrong structure is ~0.4 square off.
const MAX_PREDICTION_SHIFT: f64 = 0.3;
/// Shortest and longest ratio of a vertex's distance from its inner corner to the square side along that
/// direction's prediction.
const LENGTH_RATIO: (f64, f64) = (0.75, 1.3);

/// Largest relative departure of a border vertex's distance from its base (see `consistent_lengths`) from what
/// the other columns give: perspective changes the square lengths by a few per cent per square on the virtual
/// lab's views, a vertex caught by the probe body's edge (0.4 square beyond the border) is ~30 % off.
const MAX_LENGTH_DEVIATION: f64 = 0.1;

/// One border vertex in the observed row's coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct BorderVertex {
    /// Observed column: `0..m` the inner corners' columns, `-1` and `m` the end columns.
    pub(crate) col: i64,
    /// Side: `-1` (the `-v` long border), `0` (the inner row), `1` (the `+v` long border).
    pub(crate) side: i64,
    /// Pixel position.
    pub(crate) xy: P,
    /// Whether both lines through it were measured next to it (`false`: an outer corner of a square with no
    /// contrast against the tape, from lines measured elsewhere).
    pub(crate) measured: bool,
}

/// The observed row (see [`border_vertices`]).
pub(crate) struct Row<'a> {
    /// Refined inner corners, in order.
    pub(crate) q: &'a [P],
    /// Square vectors along the row at each corner.
    pub(crate) u: &'a [P],
    /// Square vectors across (towards `+v`) at each corner.
    pub(crate) v: &'a [P],
    /// Direction of each corner's column edge, where measured.
    pub(crate) column_dir: &'a [Option<P>],
    /// Whether the board ends (tape) beyond the first / last inner corner.
    pub(crate) ends: [bool; 2],
    /// Dark-light contrast of the squares (grey levels).
    pub(crate) contrast: f32,
    /// The detector's smallest visible contrast (grey levels; its `min_contrast`, raised with the image noise).
    pub(crate) min_contrast: f32,
    /// Strips whose `contrast` is under this many times `min_contrast` get no border vertices
    /// ([`super::StripConfig::border_contrast_ratio`]).
    pub(crate) contrast_ratio: f32,
}

/// An edge point with the square (observed index: square `j` lies between columns `j` and `j + 1`) it was
/// measured on.
type EdgePoint = (i64, P);

impl Row<'_> {
    fn m(&self) -> i64 {
        self.q.len() as i64
    }
    /// Inner corner index nearest observed column `j`.
    fn near(&self, j: i64) -> usize {
        j.clamp(0, self.m() - 1) as usize
    }
    /// Predicted vertex of column `j` (`-1..=m`) on side `side`.
    fn predicted(&self, j: i64, side: i64) -> P {
        let k = self.near(j);
        let base = if j < 0 {
            sub(self.q[0], self.u[0])
        } else if j >= self.m() {
            add(self.q[k], self.u[k])
        } else {
            self.q[k]
        };
        add(base, mul(self.v[k], side as f64))
    }
    /// Across square length (px) near column `j`.
    fn across(&self, j: i64) -> f64 {
        norm(self.v[self.near(j)])
    }
    /// Along square length (px) near column `j`.
    fn along(&self, j: i64) -> f64 {
        norm(self.u[self.near(j)])
    }
    /// Smallest step (grey levels) for an edge point: `fraction` of the square contrast.
    fn step(&self, fraction: f32) -> f32 {
        fraction * self.contrast
    }
    /// Whether the across vector of column `j` (of its nearest inner corner for an end column) was measured.
    fn measured(&self, j: i64) -> bool {
        self.column_dir[self.near(j)].is_some()
    }
    /// First and last vertex column with a known board end.
    fn columns(&self) -> (i64, i64) {
        (
            if self.ends[0] { -1 } else { 0 },
            if self.ends[1] { self.m() } else { self.m() - 1 },
        )
    }
}

/// The 50 % crossing on the profile `x + t n`, `t` in `[-reach_in, reach_out]` (pixels), between its two ends'
/// levels; `None` when they differ by less than `min_step`, the profile leaves the image, or it crosses twice.
fn crossing(
    img: &GreyImage,
    x: P,
    n: P,
    reach_in: f64,
    reach_out: f64,
    min_step: f32,
) -> Option<P> {
    let f = |t: f64| {
        let p = add(x, mul(n, t));
        img.contains(p[0] as f32, p[1] as f32, 1.0)
            .then(|| img.bilinear(p[0] as f32, p[1] as f32))
    };
    let (lo, hi) = (f(-reach_in)?, f(reach_out)?);
    if (hi - lo).abs() < min_step {
        return None;
    }
    let mid = 0.5 * (lo + hi);
    let steps = ((reach_in + reach_out) / EDGE_PROFILE_STEP_PX)
        .ceil()
        .max(1.0) as usize;
    let mut found = None;
    let mut prev = (-reach_in, lo);
    for i in 1..=steps {
        let t = (-reach_in + i as f64 * EDGE_PROFILE_STEP_PX).min(reach_out);
        let v = f(t)?;
        if (prev.1 - mid) * (v - mid) <= 0.0 && prev.1 != v {
            if found.is_some() {
                return None;
            }
            found = Some(prev.0 + f64::from((mid - prev.1) / (v - prev.1)) * (t - prev.0));
        }
        prev = (t, v);
    }
    found.map(|t| add(x, mul(n, t)))
}

/// Edge points on the segment `a -> b` (at [`EDGE_SAMPLES`] of it), on profiles along the unit normal `n`
/// (pointing out of the board) reaching `reach_in` inside and `reach_out` outside.
#[allow(clippy::too_many_arguments)]
fn segment_points(
    img: &GreyImage,
    a: P,
    b: P,
    n: P,
    reach_in: f64,
    reach_out: f64,
    min_step: f32,
    fractions: &[f64],
    out: &mut Vec<P>,
) {
    for &t in fractions {
        let x = add(a, mul(sub(b, a), t));
        if let Some(p) = crossing(img, x, n, reach_in, reach_out, min_step) {
            out.push(p);
        }
    }
}

/// Unit normal of `d` oriented along `towards`.
fn normal(d: P, towards: P) -> P {
    let n = [-d[1], d[0]];
    let l = norm(n).max(1e-12);
    let n = mul(n, 1.0 / l);
    if n[0] * towards[0] + n[1] * towards[1] < 0.0 {
        mul(n, -1.0)
    } else {
        n
    }
}

/// Robust total-least-squares line: outliers beyond `outlier` px dropped worst first; `None` with fewer than
/// `min` points left or an RMS distance above `max_rms` px.
fn robust_line(pts: &[P], min: usize, outlier: f64, max_rms: f64) -> Option<(P, P)> {
    let mut pts = pts.to_vec();
    loop {
        if pts.len() < min.max(2) {
            return None;
        }
        let (c, d) = fit_line(&pts)?;
        let (worst, dist) = pts
            .iter()
            .enumerate()
            .map(|(i, p)| (i, line_dist(*p, c, d)))
            .fold((0, -1.0), |a, b| if b.1 > a.1 { b } else { a });
        if dist > outlier {
            pts.swap_remove(worst);
            continue;
        }
        let rms = (pts.iter().map(|p| line_dist(*p, c, d).powi(2)).sum::<f64>() / pts.len() as f64)
            .sqrt();
        return (rms <= max_rms).then_some((c, d));
    }
}

/// Edge points of the long border on side `side` (`±1`), one profile set per square, centred on `centre(j)` (the
/// border's current estimate at column `j`).
fn long_border_points(
    img: &GreyImage,
    row: &Row,
    side: i64,
    centre: &dyn Fn(i64) -> P,
) -> Vec<EdgePoint> {
    let (lo, hi) = row.columns();
    let min_step = row.step(EDGE_MIN_CONTRAST);
    let mut out = Vec::new();
    for j in lo..hi {
        // Only between columns whose across vector was measured (an unmeasured one is a guess, `perp(u)`).
        if !(row.measured(j) && row.measured(j + 1)) {
            continue;
        }
        let (a, b) = (centre(j), centre(j + 1));
        let k = row.near(j);
        let n = normal(sub(b, a), mul(row.v[k], side as f64));
        let s = row.across(j);
        let mut pts = Vec::new();
        segment_points(
            img,
            a,
            b,
            n,
            EDGE_PROFILE_REACH * s,
            BEYOND_REACH * s,
            min_step,
            &EDGE_SAMPLES,
            &mut pts,
        );
        out.extend(pts.into_iter().map(|p| (j, p)));
    }
    out
}

/// The local line of a long border at column `j` (segments within [`LOCAL_SQUARES`]).
fn local_line(pts: &[EdgePoint], j: i64, s: f64) -> Option<(P, P)> {
    let local: Vec<P> = pts
        .iter()
        .filter(|(sq, _)| *sq >= j - LOCAL_SQUARES && *sq < j + LOCAL_SQUARES)
        .map(|(_, p)| *p)
        .collect();
    robust_line(
        &local,
        MIN_LINE_POINTS,
        OUTLIER_SQUARES * s,
        MAX_FIT_RMS * s,
    )
}

/// Whether `x`, a vertex predicted at `pred` at a distance `expected` (px) from `from`, is plausible.
fn plausible(x: P, pred: P, from: P, expected: f64, s: f64) -> bool {
    let r = norm(sub(x, from)) / expected.max(1e-9);
    norm(sub(x, pred)) < MAX_PREDICTION_SHIFT * s && (LENGTH_RATIO.0..=LENGTH_RATIO.1).contains(&r)
}

/// All border vertices of an identified row that can be measured (see the module documentation).
pub(crate) fn border_vertices(img: &GreyImage, row: &Row) -> Vec<BorderVertex> {
    let m = row.m();
    let mut out = Vec::new();
    if m < 1 || row.contrast < row.contrast_ratio * row.min_contrast {
        return out;
    }
    let mut long_pts: [Vec<EdgePoint>; 2] = [Vec::new(), Vec::new()];
    let mut global: [Option<(P, P)>; 2] = [None, None];
    for (si, side) in [(0usize, -1i64), (1, 1)] {
        // First pass at the predictions, then centred on the line through all of them.
        let first = long_border_points(img, row, side, &|j| row.predicted(j, side));
        let all: Vec<P> = first.iter().map(|(_, p)| *p).collect();
        let s_mean = row.across(m / 2);
        let Some((c, d)) = robust_line(&all, MIN_LINE_POINTS, 0.1 * s_mean, f64::INFINITY) else {
            continue;
        };
        global[si] = Some((c, d));
        let on_line = |j: i64| {
            let k = row.near(j);
            let base = row.predicted(j, 0);
            intersect(base, add(base, row.v[k]), c, add(c, d)).unwrap_or(row.predicted(j, side))
        };
        long_pts[si] = long_border_points(img, row, side, &on_line);
    }
    // Column lines: the edge between each inner corner's two columns of squares, measured from the corner to
    // both long borders (where the first pass put them), through the corner.
    let column: Vec<Option<(P, P)>> = (0..m)
        .map(|k| {
            let ku = k as usize;
            let q = row.q[ku];
            let dir = row.column_dir[ku]?;
            let su = row.along(k);
            let mut pts = vec![q];
            for (si, side) in [(0usize, -1.0), (1, 1.0)] {
                let far = add(q, mul(row.v[ku], side));
                let b = global[si]
                    .and_then(|(c, d)| intersect(q, add(q, dir), c, add(c, d)))
                    .filter(|b| norm(sub(*b, far)) < MAX_PREDICTION_SHIFT * row.across(k))
                    .unwrap_or(far);
                let n = normal(sub(b, q), row.u[ku]);
                segment_points(
                    img,
                    q,
                    b,
                    n,
                    EDGE_PROFILE_REACH * su,
                    EDGE_PROFILE_REACH * su,
                    row.step(COLUMN_MIN_CONTRAST),
                    &COLUMN_SAMPLES,
                    &mut pts,
                );
            }
            robust_line(
                &pts,
                MIN_LINE_POINTS,
                OUTLIER_SQUARES * su,
                MAX_FIT_RMS * su,
            )
        })
        .collect();
    // Long-border vertices of the inner columns.
    for (si, side) in [(0usize, -1i64), (1, 1)] {
        for k in 0..m {
            let Some((cq, cd)) = column[k as usize] else {
                continue;
            };
            let s = row.across(k);
            let Some((c, d)) = local_line(&long_pts[si], k, s) else {
                continue;
            };
            let Some(x) = intersect(cq, add(cq, cd), c, add(c, d)) else {
                continue;
            };
            if plausible(x, row.predicted(k, side), row.q[k as usize], s, s) {
                out.push(BorderVertex {
                    col: k,
                    side,
                    xy: x,
                    measured: true,
                });
            }
        }
    }
    // End columns.
    for (e, j, k) in [(0usize, -1i64, 0i64), (1, m, m - 1)] {
        if !row.ends[e] || !row.measured(j) {
            continue;
        }
        let ku = k as usize;
        let dir = if e == 0 { -1.0 } else { 1.0 };
        let w = mul(row.u[ku], dir);
        let (su, sv) = (row.along(k), row.across(k));
        let min_step = row.step(EDGE_MIN_CONTRAST);
        let t_pred = row.predicted(j, 0);
        // The end edge, on both of the end column's squares.
        let mut halves: [Vec<P>; 2] = [Vec::new(), Vec::new()];
        for (hi_, side) in [(0usize, -1i64), (1, 1)] {
            let b = row.predicted(j, side);
            let n = normal(sub(b, t_pred), w);
            segment_points(
                img,
                t_pred,
                b,
                n,
                EDGE_PROFILE_REACH * su,
                BEYOND_REACH * su,
                min_step,
                &EDGE_SAMPLES,
                &mut halves[hi_],
            );
        }
        let both = halves[0].len() >= 2 && halves[1].len() >= 2;
        let all: Vec<P> = halves.concat();
        let end_line = if both {
            robust_line(
                &all,
                MIN_LINE_POINTS,
                OUTLIER_SQUARES * su,
                MAX_FIT_RMS * su,
            )
        } else {
            // One square only: its direction from the nearest column edge, its offset from the points.
            let d = row.column_dir[ku].unwrap_or(row.v[ku]);
            (all.len() >= 3).then(|| {
                let c = mul(
                    all.iter().fold([0.0, 0.0], |a, p| add(a, *p)),
                    1.0 / all.len() as f64,
                );
                (c, d)
            })
        };
        let Some((ec, ed)) = end_line else {
            continue;
        };
        // The row edge between the end column's two squares, through the last inner corner.
        let mut row_pts = vec![row.q[ku]];
        let n = normal(w, row.v[ku]);
        segment_points(
            img,
            row.q[ku],
            t_pred,
            n,
            EDGE_PROFILE_REACH * sv,
            EDGE_PROFILE_REACH * sv,
            row.step(COLUMN_MIN_CONTRAST),
            &COLUMN_SAMPLES,
            &mut row_pts,
        );
        let t = fit_line(&row_pts)
            .and_then(|(rc, rd)| intersect(ec, add(ec, ed), rc, add(rc, rd)))
            .filter(|&t| plausible(t, t_pred, row.q[ku], su, su))
            .filter(|&t| {
                (norm(sub(t, row.q[ku])) / su.max(1e-9) - 1.0).abs() < MAX_LENGTH_DEVIATION
            });
        if let Some(t) = t {
            out.push(BorderVertex {
                col: j,
                side: 0,
                xy: t,
                measured: true,
            });
        }
        // Outer corners.
        for (si, side) in [(0usize, -1i64), (1, 1)] {
            let Some((c, d)) = local_line(&long_pts[si], j, sv) else {
                continue;
            };
            let Some(x) = intersect(ec, add(ec, ed), c, add(c, d)) else {
                continue;
            };
            let from = t.unwrap_or(t_pred);
            if !plausible(x, row.predicted(j, side), from, sv, sv) {
                continue;
            }
            let end_square = if e == 0 { -1 } else { m - 1 };
            let on_square = long_pts[si]
                .iter()
                .filter(|(sq, _)| *sq == end_square)
                .count();
            out.push(BorderVertex {
                col: j,
                side,
                xy: x,
                measured: halves[si].len() >= 2 && on_square >= 2,
            });
        }
    }
    consistent_lengths(&mut out, row);
    out
}

/// A long-border vertex for `consistent_lengths`: (index in the output, column, distance from its base, offset
/// along the row in squares).
type Trend = (usize, f64, f64, f64);

/// Rejects long-border vertices whose distance from their column's base (inner corner, or the end column's row
/// vertex) departs by more than [`MAX_LENGTH_DEVIATION`] (relative) from the straight-line trend of the other
/// columns' on the same border, or whose offset along the row from it (in squares: the columns' slant) departs by
/// more than [`MAX_LENGTH_DEVIATION`] squares from theirs (perspective changes both slowly and nearly linearly
/// along the strip); worst first, until all agree. A border with fewer than three vertices is left as it is.
fn consistent_lengths(out: &mut Vec<BorderVertex>, row: &Row) {
    let base = |out: &[BorderVertex], col: i64| -> Option<P> {
        if (0..row.m()).contains(&col) {
            Some(row.q[col as usize])
        } else {
            out.iter()
                .find(|b| b.col == col && b.side == 0)
                .map(|b| b.xy)
        }
    };
    for side in [-1i64, 1] {
        loop {
            // Per vertex: its column, its distance from its base, and its offset along the row (in squares).
            let lens: Vec<Trend> = out
                .iter()
                .enumerate()
                .filter(|(_, b)| b.side == side)
                .filter_map(|(i, b)| {
                    let u = row.u[row.near(b.col)];
                    base(out, b.col).map(|q| {
                        let d = sub(b.xy, q);
                        let along =
                            (d[0] * u[0] + d[1] * u[1]) / (u[0] * u[0] + u[1] * u[1]).max(1e-12);
                        (i, b.col as f64, norm(d), along)
                    })
                })
                .collect();
            if lens.len() < 3 {
                break;
            }
            let mut worst: Option<(usize, f64)> = None;
            for &(i, x, l, a) in &lens {
                let others: Vec<&Trend> = lens.iter().filter(|o| o.0 != i).collect();
                let trend = |val: &dyn Fn(&Trend) -> f64| {
                    let n = others.len() as f64;
                    let mx = others.iter().map(|o| o.1).sum::<f64>() / n;
                    let my = others.iter().map(|o| val(o)).sum::<f64>() / n;
                    let sxx: f64 = others.iter().map(|o| (o.1 - mx).powi(2)).sum();
                    let sxy: f64 = others.iter().map(|o| (o.1 - mx) * (val(o) - my)).sum();
                    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
                    my + slope * (x - mx)
                };
                let dev = (l / trend(&|o| o.2).max(1e-9) - 1.0)
                    .abs()
                    .max((a - trend(&|o| o.3)).abs());
                if dev > MAX_LENGTH_DEVIATION && worst.is_none_or(|w| dev > w.1) {
                    worst = Some((i, dev));
                }
            }
            match worst {
                Some((i, _)) => {
                    out.remove(i);
                }
                None => break,
            }
        }
    }
}
