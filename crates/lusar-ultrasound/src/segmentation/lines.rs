//! Candidate lines: three dots in a row, spaced as an N pattern's echoes (PLUS's `PlusFidLineFinder`).
//!
//! 1. **Pairs** (`FindLines2Points`): two candidates whose distance is within [`LINE_LENGTH_TOLERANCE_MM`] of a
//!    pattern's wire-1-to-wire-3 distance (strictly, in PLUS's rounded pixels) and whose direction is within the
//!    searched angle range `(MinThetaDegrees, MaxThetaDegrees)`. A line has no orientation, so an angle and the
//!    same plus or minus 180° are one (PLUS's `AcceptAngleRad` tests both halves; for ranges containing 0°, as
//!    PLUS's configurations have, the two rules are the same).
//! 2. **Triples** (`FindLinesNPoints`): a third candidate at most `CollinearPointsMaxDistanceFromLineMm` from the
//!    pair's infinite line, at a distance from the pair's start point within
//!    [`MIDDLE_WIRE_DISTANCE_TOLERANCE_MM`] of the pattern's wire-1-to-wire-2 distance, and on the end point's side
//!    of the start point. The triple's line is the total-least-squares fit through the three centroids (PLUS's
//!    QR + SVD gives the same line); its angle must be in the searched range too.
//!
//! The start point of a line is its end point with the larger x (PLUS: "closest to the marked side of the probe");
//! the end point is the other end. Lines are ranked by the sum of their candidates' intensities, brightest first
//! (ties keep the order found).
//!
//! [`LINE_LENGTH_TOLERANCE_MM`]: super::params::LINE_LENGTH_TOLERANCE_MM
//! [`MIDDLE_WIRE_DISTANCE_TOLERANCE_MM`]: super::params::MIDDLE_WIRE_DISTANCE_TOLERANCE_MM

use std::collections::HashSet;
use std::f64::consts::PI;

use super::params::PixelSettings;
use super::result::{CandidateLine, DotCandidate};

/// `true` when a line at `angle` (radians, either orientation) lies in the open range `theta`.
pub(crate) fn accept_angle(angle: f64, theta: (f64, f64)) -> bool {
    [angle, angle - PI, angle + PI]
        .iter()
        .any(|&a| a > theta.0 && a < theta.1)
}

/// Distance from `p` to the infinite line through `a` and `b` (0-length lines: the distance to `a`).
pub(crate) fn distance_to_line(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len = dx.hypot(dy);
    if len == 0.0 {
        return (p[0] - a[0]).hypot(p[1] - a[1]);
    }
    ((p[0] - a[0]) * dy - (p[1] - a[1]) * dx).abs() / len
}

fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// A two-candidate line.
#[derive(Debug, Clone, Copy)]
struct Pair {
    start: usize,
    end: usize,
    intensity: f64,
}

/// Reusable buffers of the line search.
#[derive(Debug, Clone, Default)]
pub(crate) struct LineFinder {
    pairs: Vec<Pair>,
    seen_pairs: Vec<bool>,
    seen_triples: HashSet<[usize; 3]>,
}

impl LineFinder {
    /// Fills `lines` with the three-candidate lines of `dots`, brightest first.
    pub(crate) fn find(
        &mut self,
        dots: &[DotCandidate],
        px: &PixelSettings,
        lines: &mut Vec<CandidateLine>,
    ) {
        lines.clear();
        let n = dots.len();
        if n < 3 {
            return;
        }
        let pos = |i: usize| dots[i].position_px;
        self.pairs.clear();
        self.seen_pairs.clear();
        self.seen_pairs.resize(n * n, false);
        for &(length, tolerance) in &px.line_length {
            for i in 0..n - 1 {
                for j in i + 1..n {
                    let (a, b) = (pos(i), pos(j));
                    if !((distance(a, b) - length).abs() < tolerance) {
                        continue;
                    }
                    if !accept_angle((b[1] - a[1]).atan2(b[0] - a[0]), px.theta_rad) {
                        continue;
                    }
                    if std::mem::replace(&mut self.seen_pairs[i * n + j], true) {
                        continue;
                    }
                    let (start, end) = if a[0] >= b[0] { (i, j) } else { (j, i) };
                    self.pairs.push(Pair {
                        start,
                        end,
                        intensity: dots[i].intensity + dots[j].intensity,
                    });
                }
            }
        }
        self.pairs
            .sort_by(|a, b| b.intensity.total_cmp(&a.intensity));

        self.seen_triples.clear();
        for &(offset, tolerance) in &px.middle_offset {
            for pair in &self.pairs {
                let (s, e) = (pos(pair.start), pos(pair.end));
                let along = [e[0] - s[0], e[1] - s[1]];
                for k in 0..n {
                    if k == pair.start || k == pair.end {
                        continue;
                    }
                    let p = pos(k);
                    if distance_to_line(p, s, e) > px.collinear_max_distance {
                        continue;
                    }
                    if !((distance(s, p) - offset).abs() < tolerance) {
                        continue;
                    }
                    if along[0] * (p[0] - s[0]) + along[1] * (p[1] - s[1]) < 0.0 {
                        continue;
                    }
                    let mut triple = [pair.start, pair.end, k];
                    triple.sort_unstable();
                    if self.seen_triples.contains(&triple) {
                        continue;
                    }
                    let line = fit_line(dots, triple);
                    let angle = line.direction[1].atan2(line.direction[0]);
                    if accept_angle(angle, px.theta_rad) {
                        self.seen_triples.insert(triple);
                        lines.push(line);
                    }
                }
            }
        }
        lines.sort_by(|a, b| b.intensity.total_cmp(&a.intensity));
    }
}

/// The line through three candidates: end points, total-least-squares direction, intensity.
fn fit_line(dots: &[DotCandidate], triple: [usize; 3]) -> CandidateLine {
    let p = triple.map(|i| dots[i].position_px);
    // End points: the pair farthest apart; start = the one with the larger x.
    let pairs = [(0, 1), (0, 2), (1, 2)];
    let (mut a, mut b) = pairs[0];
    for &(i, j) in &pairs[1..] {
        if distance(p[i], p[j]) > distance(p[a], p[b]) {
            (a, b) = (i, j);
        }
    }
    let (start, end) = if p[a][0] >= p[b][0] { (a, b) } else { (b, a) };
    // Principal axis of the centred points.
    let mx = (p[0][0] + p[1][0] + p[2][0]) / 3.0;
    let my = (p[0][1] + p[1][1] + p[2][1]) / 3.0;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for q in &p {
        let (dx, dy) = (q[0] - mx, q[1] - my);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let mut direction = [theta.cos(), theta.sin()];
    if direction[0] < 0.0 || (direction[0] == 0.0 && direction[1] < 0.0) {
        direction = [-direction[0], -direction[1]];
    }
    CandidateLine {
        candidates: triple,
        start: triple[start],
        end: triple[end],
        direction,
        intensity: triple.iter().map(|&i| dots[i].intensity).sum(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angles_are_unoriented() {
        let range = (-70f64.to_radians(), 70f64.to_radians());
        assert!(accept_angle(0.0, range));
        assert!(accept_angle(PI, range));
        assert!(accept_angle(-PI + 0.1, range));
        assert!(!accept_angle(PI / 2.0, range));
        assert!(!accept_angle(-PI / 2.0, range));
        assert!(accept_angle(69f64.to_radians(), range));
        assert!(!accept_angle(71f64.to_radians(), range));
        assert!(accept_angle((180.0f64 - 69.0).to_radians(), range));
    }

    #[test]
    fn fitted_direction_follows_the_points() {
        let dot = |x: f64, y: f64| DotCandidate {
            position_px: [x, y],
            intensity: 1.0,
            area_px: 1,
            minor_semi_axis_px: 0.5,
        };
        let dots = [dot(0.0, 0.0), dot(10.0, 10.0), dot(20.0, 20.0)];
        let line = fit_line(&dots, [0, 1, 2]);
        let s = std::f64::consts::FRAC_1_SQRT_2;
        assert!((line.direction[0] - s).abs() < 1e-12 && (line.direction[1] - s).abs() < 1e-12);
        assert_eq!((line.start, line.end), (2, 0));
        assert!((distance_to_line([0.0, 1.0], [0.0, 0.0], [1.0, 0.0]) - 1.0).abs() < 1e-15);
    }
}
