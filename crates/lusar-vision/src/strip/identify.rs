//! Steps 3 and 4 of [`crate::strip`]: the colours of the squares along the row and the strip's ids.
//!
//! ## Colour parity
//! At inner corner `q_k` with square vectors `u_k` (along) and `v_k` (across), the four squares are sampled at
//! `q_k ± u_k/2 ± v_k/2`; `D_k = (pp + mm - pm - mp) / 2` must exceed the smallest contrast and its sign must
//! alternate with `k` as on a checkerboard. The sign gives the colour of observed square 0 on the `-v` side.
//!
//! ## Ends and placements
//! Each end of the row is classified by the samples one square further out (or, where those leave the image, a
//! quarter square past the end's edge): uniform and contrasting with a square = the board ends there (tape),
//! opposite colours = the pattern continues, anything else = unknown. Every placement of the observed row on the
//! model (two directions x offsets) consistent with the colours and the ends is listed; exactly one gives ids. A
//! full view of a 180°-symmetric strip has two: vertex 0 is then the one nearer the image's top-left pixel.

use crate::board::SquareColour;
use crate::image::GreyImage;

use super::StripSpec;
use super::edges::{SAMPLE_RADIUS, TAPE_CONTRAST, TAPE_UNIFORMITY, sample};
use super::measure::MeasuredRow;
use super::plane::{P, add, mul, norm, sub};

/// Fewest inner corners whose four squares are all in the image, for the colour parity (each gives it alone; two
/// that agree guard against one misread).
const MIN_COLOURED: usize = 2;
/// Where an end is classified (squares beyond the last inner corner) when the next square's centre (1.5) is out of
/// the image: past the end column's edge (1.0) by more than its blur, with [`NEAR_BEYOND_RADIUS`] keeping the
/// samples clear of it (1.15-1.35 squares).
const NEAR_BEYOND_SQUARES: f64 = 1.25;
/// Sample radius (fraction of a square) of the samples at [`NEAR_BEYOND_SQUARES`].
const NEAR_BEYOND_RADIUS: f64 = 0.1;

/// What lies beyond one end of the row.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum End {
    /// Uniform tape: the board ends one square beyond the last inner corner.
    Tape,
    /// The checker pattern continues.
    Continues,
    /// Out of the image or unclear.
    Unknown,
}

/// Classifies the end beyond corner `q` in direction `w` (one square vector), with `v` across; `s` is the square
/// (pixels) and `contrast` the squares' dark-light contrast.
pub(crate) fn classify_end(img: &GreyImage, q: P, w: P, v: P, s: f64, contrast: f32) -> End {
    let r = SAMPLE_RADIUS * s;
    let sq = [
        sample(img, add(q, add(mul(w, 0.5), mul(v, -0.5))), r),
        sample(img, add(q, add(mul(w, 0.5), mul(v, 0.5))), r),
    ];
    let beyond = |at: f64, r: f64| {
        [
            sample(img, add(q, add(mul(w, at), mul(v, -0.5))), r),
            sample(img, add(q, add(mul(w, at), mul(v, 0.5))), r),
        ]
    };
    let mut out = beyond(1.5, r);
    if out.iter().any(Option::is_none) {
        // The next square's centre is out of the image: look just past the end's edge instead.
        out = beyond(NEAR_BEYOND_SQUARES, NEAR_BEYOND_RADIUS * s);
    }
    let ([Some(s0), Some(s1)], [Some(o0), Some(o1)]) = (sq, out) else {
        return End::Unknown;
    };
    if (o0 - o1).abs() < TAPE_UNIFORMITY * contrast {
        let t = 0.5 * (o0 + o1);
        if (t - s0).abs().max((t - s1).abs()) > TAPE_CONTRAST * contrast {
            return End::Tape;
        }
        return End::Unknown;
    }
    // Opposite colours beyond, in the checkerboard's order (the square beyond s0 is like s1).
    if (o0 - s1).abs() < TAPE_UNIFORMITY * contrast && (o1 - s0).abs() < TAPE_UNIFORMITY * contrast
    {
        return End::Continues;
    }
    End::Unknown
}

/// The row's colouring: whether observed square 0 on the `-v` side is dark, and the mean dark-light contrast of
/// the coloured corners; `None` when a corner's contrast is under `min_contrast`, the parity breaks, or fewer than
/// [`MIN_COLOURED`] corners have all four squares in the image.
pub(crate) fn colour_parity(
    img: &GreyImage,
    q: &[P],
    u: &[P],
    v: &[P],
    min_contrast: f32,
) -> Option<(bool, f32)> {
    let mut contrast_sum = 0.0f32;
    let mut coloured = 0;
    let mut parity: Option<bool> = None;
    for k in 0..q.len() {
        let s = norm(u[k]);
        let r = SAMPLE_RADIUS * s;
        let at = |a: f64, b: f64| sample(img, add(q[k], add(mul(u[k], a), mul(v[k], b))), r);
        // A corner whose squares reach out of the image gives no colour evidence (the others still do).
        let (Some(pp), Some(mm), Some(pm), Some(mp)) =
            (at(0.5, 0.5), at(-0.5, -0.5), at(0.5, -0.5), at(-0.5, 0.5))
        else {
            continue;
        };
        let d = 0.5 * (pp + mm - pm - mp);
        if d.abs() < min_contrast {
            return None;
        }
        // Square before corner k on the -v side is at q - u/2 - v/2 (part of "mm"): dark iff d < 0.
        let dark_before_minus = d < 0.0;
        // Observed square a = k on the -v side; normalise to a = 0: flips with each k.
        let p0 = dark_before_minus ^ (k % 2 == 1);
        if parity.is_some_and(|p| p != p0) {
            return None;
        }
        parity = Some(p0);
        contrast_sum += d.abs();
        coloured += 1;
    }
    let dark00 = parity.filter(|_| coloured >= MIN_COLOURED)?;
    Some((dark00, contrast_sum / coloured as f32))
}

/// The row's place on the model: observed inner corner `k` is model column `c0 + k` (`forward`) or `c0 - k`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Placement {
    /// Whether the observed order runs along the model's columns (and the observed `-v` side is row 0).
    forward: bool,
    /// Model column of observed inner corner 0.
    c0: i64,
    /// Whether tape was seen beyond the first / last observed inner corner.
    pub(crate) tape: [bool; 2],
}

impl Placement {
    /// The model id of the vertex at observed column `k` (`-1..=m` with the end columns) on `side` (`-1`: the
    /// `-v` long border, `0`: the inner row, `1`: the `+v` border), for a strip of `vertex_cols` vertex columns.
    pub(crate) fn id(&self, vertex_cols: i64, k: i64, side: i64) -> i64 {
        let c = if self.forward {
            self.c0 + k
        } else {
            self.c0 - k
        };
        let r = if self.forward { 1 + side } else { 1 - side };
        r * vertex_cols + c
    }
}

/// The unique placement of the measured row on `spec`'s model (see the module documentation); `None` when the
/// pattern continues beyond an end, or no placement or several (a partial view of a symmetric strip) fit.
pub(crate) fn place(img: &GreyImage, spec: &StripSpec, row: &MeasuredRow) -> Option<Placement> {
    let (q, u, v) = (&row.q, &row.u, &row.v);
    let (dark00, contrast) = (row.dark00, row.contrast);
    let n_sq = spec.squares_long as i64;
    let m = q.len();
    let s_first = norm(u[0]);
    let s_last = norm(u[m - 1]);
    let end0 = classify_end(img, q[0], mul(u[0], -1.0), v[0], s_first, contrast);
    let end1 = classify_end(img, q[m - 1], u[m - 1], v[m - 1], s_last, contrast);
    if end0 == End::Continues || end1 == End::Continues {
        // A longer board, or a missed corner: not trusted.
        return None;
    }
    let tape = [end0 == End::Tape, end1 == End::Tape];
    // Placements: forward (observed k -> c = c0 + k, observed -v side -> r = 0) or reverse (k -> c = c0 - k,
    // -v side -> r = 2). Observed square a (between corners a-1 and a) on the -v side is dark iff (a even) == dark00.
    let mut placements: Vec<Placement> = Vec::new();
    for forward in [true, false] {
        for c0 in 1..n_sq {
            let c_of = |k: i64| if forward { c0 + k } else { c0 - k };
            let (cf, cl) = (c_of(0), c_of(m as i64 - 1));
            if cf.min(cl) < 1 || cf.max(cl) > n_sq - 1 {
                continue;
            }
            // Model square for observed square 0 on the -v side.
            let (i, j) = if forward { (c0 - 1, 0) } else { (c0, 1) };
            let model_dark = ((i + j) % 2 == 0) == (spec.first_square == SquareColour::Dark);
            if model_dark != dark00 {
                continue;
            }
            let end_ok = |e: End, c: i64, outward: i64| match e {
                End::Tape => c + outward == 0 || c + outward == n_sq,
                _ => true,
            };
            let (o0, o1) = if forward { (-1, 1) } else { (1, -1) };
            if end_ok(end0, cf, o0) && end_ok(end1, cl, o1) {
                placements.push(Placement { forward, c0, tape });
            }
        }
    }
    let full = tape[0] && tape[1] && m as i64 == n_sq - 1;
    match placements.as_slice() {
        [one] => Some(*one),
        [a, b] if full => {
            // Symmetric strip, full view: vertex 0 nearer the image's top-left pixel.
            let v0 = |p: &Placement| {
                let (k, side) = if p.forward { (-1, -1) } else { (m as i64, 1) };
                let base = if k < 0 {
                    sub(q[0], u[0])
                } else {
                    add(q[m - 1], u[m - 1])
                };
                let vv = if k < 0 { v[0] } else { v[m - 1] };
                norm(add(base, mul(vv, side as f64)))
            };
            Some(if v0(a) <= v0(b) { *a } else { *b })
        }
        _ => None,
    }
}
