//! N labelling: which lines are which pattern, and which dot of a line is wire 1, 2 or 3 (PLUS's
//! `PlusFidLabeling::FindPattern`).
//!
//! # Method
//! The phantom's patterns lie in planes; the image plane cuts each in one line of three echoes. A set of as many
//! lines as patterns is accepted when every pair of them is
//! - **parallel** (angle below `AngleToleranceDegrees`) and their distance (from the dimmer line's start point to
//!   the brighter line) within `[min, max]` of the phantom's N-plane distances widened by
//!   `MaxLinePairDistanceErrorPercent` (fCal 1.2: planes 5 and 10 mm apart, so 4.5-11 mm; iCAL: 20 mm, 16-24 mm),
//!   and their middles shifted along the line by at most `MaxLineShiftMm`; or
//! - for phantoms whose N planes are not parallel, at an angle within the planes' angles widened by the tolerance.
//!
//! Lines are tried brightest first: the first set in lexicographic order of the lines' ranks (PLUS's enumeration)
//! wins. Added to PLUS's rules: the lines of a set share no candidate (PLUS can in principle use one echo twice).
//!
//! The accepted lines are assigned to the patterns from the top of the image down (increasing y of the line's
//! middle), and within a line the echoes to wires 1, 2, 3 from right to left (decreasing x). This is PLUS's
//! convention for MF-oriented images (marked side of the transducer on the right of the image, at x = width): the
//! phantom definitions list the patterns from the transducer down and each pattern's wires from the marked side.

use super::lines::distance_to_line;
use super::params::PixelSettings;
use super::result::{CandidateLine, DotCandidate, LabelledPattern, SegmentationFailure};

/// Most line-pair checks made per frame before giving up with [`SegmentationFailure::SearchLimit`]. A clean frame
/// needs a few dozen; speckle-filled frames with the maximum of 50 candidates produce a few hundred lines (about
/// 10⁵ pairs for two patterns). The bound keeps a pathological frame from taking seconds.
pub const MAX_PAIR_CHECKS: usize = 20_000_000;

/// Whether two lines use a common candidate (the lines of one pattern set may not).
pub(crate) fn lines_share_candidate(a: &CandidateLine, b: &CandidateLine) -> bool {
    a.candidates.iter().any(|c| b.candidates.contains(c))
}

/// The angle (radians, in [0, π/2]) between two lines' directions.
pub(crate) fn pair_angle(earlier: &CandidateLine, later: &CandidateLine) -> f64 {
    let (a, b) = (later.direction, earlier.direction);
    (a[0] * b[0] + a[1] * b[1]).abs().min(1.0).acos()
}

/// The distance (pixels) of `later`'s start from the line of `earlier`: the distance between the patterns' lines.
pub(crate) fn pair_distance(
    dots: &[DotCandidate],
    earlier: &CandidateLine,
    later: &CandidateLine,
) -> f64 {
    let pos = |i: usize| dots[i].position_px;
    distance_to_line(pos(later.start), pos(earlier.start), pos(earlier.end))
}

/// The signed shift (pixels) of `earlier`'s middle from `later`'s, along `later` (0 for a line of zero length).
pub(crate) fn pair_shift(
    dots: &[DotCandidate],
    earlier: &CandidateLine,
    later: &CandidateLine,
) -> f64 {
    let pos = |i: usize| dots[i].position_px;
    let middle = |l: &CandidateLine| {
        let (s, e) = (pos(l.start), pos(l.end));
        [(s[0] + e[0]) / 2.0, (s[1] + e[1]) / 2.0]
    };
    let (m1, m2) = (middle(later), middle(earlier));
    let (s, e) = (pos(later.start), pos(later.end));
    let (ux, uy) = (e[0] - s[0], e[1] - s[1]);
    let norm = ux.hypot(uy);
    if norm > 0.0 {
        ((m2[0] - m1[0]) * ux + (m2[1] - m1[1]) * uy) / norm
    } else {
        0.0
    }
}

/// Whether lines `earlier` (brighter) and `later` can belong to one pattern set: PLUS's pair test with the line
/// ranked later as its first line.
fn compatible(
    dots: &[DotCandidate],
    earlier: &CandidateLine,
    later: &CandidateLine,
    px: &PixelSettings,
) -> bool {
    if lines_share_candidate(earlier, later) {
        return false;
    }
    let angle = pair_angle(earlier, later);
    if angle < px.angle_tolerance_rad {
        let d = pair_distance(dots, earlier, later);
        if d > px.line_pair_distance.1 || d < px.line_pair_distance.0 {
            return false;
        }
        pair_shift(dots, earlier, later).abs() <= px.max_line_shift
    } else {
        angle >= px.line_pair_angle_rad.0 && angle <= px.line_pair_angle_rad.1
    }
}

/// Finds the first compatible set of `patterns` lines (lexicographic in rank) and labels it.
pub(crate) fn label(
    dots: &[DotCandidate],
    lines: &[CandidateLine],
    patterns: usize,
    px: &PixelSettings,
) -> Result<Vec<LabelledPattern>, SegmentationFailure> {
    if lines.is_empty() {
        return Err(SegmentationFailure::NoLines {
            candidates: dots.len(),
        });
    }
    if lines.len() < patterns {
        return Err(SegmentationFailure::TooFewLines {
            lines: lines.len(),
            needed: patterns,
        });
    }
    let mut chosen: Vec<usize> = Vec::with_capacity(patterns);
    let mut checks = 0usize;
    let found = search(dots, lines, patterns, px, &mut chosen, 0, &mut checks)?;
    if !found {
        return Err(SegmentationFailure::NoMatchingLines { lines: lines.len() });
    }
    // Patterns from the top of the image down.
    let pos = |i: usize| dots[i].position_px;
    let middle_y = |l: usize| (pos(lines[l].start)[1] + pos(lines[l].end)[1]) / 2.0;
    chosen.sort_by(|&a, &b| middle_y(a).total_cmp(&middle_y(b)));
    Ok(chosen
        .iter()
        .enumerate()
        .map(|(pattern, &l)| {
            let mut candidates = lines[l].candidates;
            // Wires 1, 2, 3 from right to left.
            candidates.sort_by(|&a, &b| pos(b)[0].total_cmp(&pos(a)[0]));
            LabelledPattern {
                pattern,
                line: l,
                candidates,
                points_px: candidates.map(pos),
            }
        })
        .collect())
}

/// Depth-first search in lexicographic order: extends `chosen` with lines from `from` on that are compatible with
/// every chosen line. `Ok(true)` when `chosen` reaches `patterns` lines.
fn search(
    dots: &[DotCandidate],
    lines: &[CandidateLine],
    patterns: usize,
    px: &PixelSettings,
    chosen: &mut Vec<usize>,
    from: usize,
    checks: &mut usize,
) -> Result<bool, SegmentationFailure> {
    if chosen.len() == patterns {
        return Ok(true);
    }
    let remaining = patterns - chosen.len();
    for next in from..=lines.len().saturating_sub(remaining) {
        let mut ok = true;
        for &c in chosen.iter() {
            *checks += 1;
            if *checks > MAX_PAIR_CHECKS {
                return Err(SegmentationFailure::SearchLimit { lines: lines.len() });
            }
            if !compatible(dots, &lines[c], &lines[next], px) {
                ok = false;
                break;
            }
        }
        if ok {
            chosen.push(next);
            if search(dots, lines, patterns, px, chosen, next + 1, checks)? {
                return Ok(true);
            }
            chosen.pop();
        }
    }
    Ok(false)
}
