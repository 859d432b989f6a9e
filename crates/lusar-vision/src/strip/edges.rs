//! Grey-level measurements the strip detector is built on: mean levels of small discs (a square's colour, the
//! tape) and sub-pixel edge points (the 50 % crossing of a short profile across an edge).
//!
//! ## Edge points
//! A profile `x + t n` (`n` the unit normal of the edge, `t` in pixels) is sampled bilinearly every
//! [`EDGE_PROFILE_STEP_PX`]; its ends' levels `lo` and `hi` must differ by [`TAPE_CONTRAST`] of the square
//! contrast (otherwise there is no edge, e.g. a bright square on bright tape), and the edge point is where the
//! profile crosses `(lo + hi) / 2`, interpolated linearly between the two samples around it. A profile that
//! crosses twice (no clean edge) gives nothing.

use crate::image::GreyImage;

use super::plane::{P, add, mul};

/// Positions (fractions of a square) along an edge segment where edge points are measured: away from its ends.
pub(crate) const EDGE_SAMPLES: [f64; 5] = [0.2, 0.35, 0.5, 0.65, 0.8];
/// Half length of an edge profile (fraction of a square): inside the squares either side, short of the next edge.
pub(crate) const EDGE_PROFILE_REACH: f64 = 0.3;
/// Step of an edge profile (pixels).
pub(crate) const EDGE_PROFILE_STEP_PX: f64 = 0.25;
/// The edge profile is first scanned every this many steps (1 px), then step by step where it crosses.
const COARSE_STEPS: usize = 4;
/// How far beyond a border (fraction of a square) edge profiles and tape samples may reach. The paper's probe faces
/// are 9 mm wide and carry two 3.2 mm squares, leaving 1.3 mm (0.4 square) of tape beyond each long border before
/// the probe body's dark edge; half of it (0.2) stays clear of that edge's blur at the rendered views' 10-20 px
/// squares. Reaching further lets the second edge pull the border's 50 % crossing and the tape level.
pub(crate) const BEYOND_REACH: f64 = 0.2;
/// Two tape samples differing by more than this fraction of the square contrast are not one tape.
pub(crate) const TAPE_UNIFORMITY: f32 = 0.35;
/// A square "contrasts" with the tape (and an edge is seen) when the two sides differ by at least this fraction of
/// the square contrast.
pub(crate) const TAPE_CONTRAST: f32 = 0.35;
/// Sample radius (fraction of the spacing) around a square's centre for its mean grey level.
pub(crate) const SAMPLE_RADIUS: f64 = 0.2;

/// Mean grey level in a small disc (9 bilinear samples on a 3x3 lattice of pitch `r`); `None` if outside the
/// image.
pub(crate) fn sample(img: &GreyImage, p: P, r: f64) -> Option<f32> {
    let mut s = 0.0f32;
    for dy in [-1.0, 0.0, 1.0] {
        for dx in [-1.0, 0.0, 1.0] {
            let (x, y) = ((p[0] + dx * r) as f32, (p[1] + dy * r) as f32);
            if !img.contains(x, y, 1.0) {
                return None;
            }
            s += img.bilinear(x, y);
        }
    }
    Some(s / 9.0)
}

/// A profile sample: its step index and (offset along the normal in pixels, grey level).
type Sample = (usize, (f64, f64));

/// Positions where an edge crosses the segment `start + t * along` (`t` at [`EDGE_SAMPLES`]), found on profiles
/// along the unit normal `n` reaching [`EDGE_PROFILE_REACH`] x `s` behind and `beyond` (at most the same) x `s`
/// ahead (see the module documentation), appended to `out`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn edge_points(
    img: &GreyImage,
    start: P,
    along: P,
    n: P,
    s: f64,
    contrast: f32,
    beyond: f64,
    out: &mut Vec<P>,
) {
    let reach = EDGE_PROFILE_REACH * s;
    let reach_pos = beyond.min(EDGE_PROFILE_REACH) * s;
    let f = |p: P| {
        img.contains(p[0] as f32, p[1] as f32, 1.0)
            .then(|| img.bilinear(p[0] as f32, p[1] as f32) as f64)
    };
    for t in EDGE_SAMPLES {
        let x = add(start, mul(along, t));
        let (Some(lo), Some(hi)) = (f(add(x, mul(n, -reach))), f(add(x, mul(n, reach_pos)))) else {
            continue;
        };
        if (hi - lo).abs() < (TAPE_CONTRAST * contrast) as f64 {
            continue;
        }
        let mid = 0.5 * (lo + hi);
        let steps = ((reach + reach_pos) / EDGE_PROFILE_STEP_PX).ceil() as usize;
        let at = |i: usize| {
            let d = (-reach + i as f64 * EDGE_PROFILE_STEP_PX).min(reach_pos);
            f(add(x, mul(n, d))).map(|v| (d, v))
        };
        let crosses =
            |(_, pv): (f64, f64), (_, v): (f64, f64)| (pv - mid) * (v - mid) <= 0.0 && pv != v;
        // Every COARSE_STEPS-th profile step first: the (single) interval where the profile crosses the mid level,
        // then the steps inside it: the crossing the full profile gives, at about a third of the samples. A second
        // crossing seen at either level (no clean edge) rejects the profile; a wiggle that crosses twice inside one
        // other 1 px interval is not seen.
        // The profile's two ends are `lo` and `hi` (the same points as steps 0 and `steps`).
        let at = |i: usize| {
            let d = (-reach + i as f64 * EDGE_PROFILE_STEP_PX).min(reach_pos);
            match i {
                0 => Some((d, lo)),
                _ if i == steps && d == reach_pos => Some((d, hi)),
                _ => at(i),
            }
        };
        let coarse = (0..=steps)
            .step_by(COARSE_STEPS)
            .chain((!steps.is_multiple_of(COARSE_STEPS)).then_some(steps));
        let mut prev: Option<Sample> = None;
        let mut bracket: Option<(Sample, Sample)> = None;
        let mut twice = false;
        for i in coarse {
            let Some(cur) = at(i) else {
                break;
            };
            if let Some(p) = prev
                && crosses(p.1, cur)
            {
                if bracket.is_some() {
                    twice = true;
                    break;
                }
                bracket = Some((p, (i, cur)));
            }
            prev = Some((i, cur));
        }
        let mut found: Option<f64> = None;
        if let (Some(((i0, a), (i1, b))), false) = (bracket, twice) {
            let mut prev = a;
            for i in i0 + 1..=i1 {
                let Some(cur) = (if i == i1 { Some(b) } else { at(i) }) else {
                    break;
                };
                if crosses(prev, cur) {
                    if found.is_some() {
                        found = None;
                        break;
                    }
                    let ((pd, pv), (d, v)) = (prev, cur);
                    found = Some(pd + (mid - pv) / (v - pv) * (d - pd));
                }
                prev = cur;
            }
        }
        if let Some(d) = found {
            out.push(add(x, mul(n, d)));
        }
    }
}
