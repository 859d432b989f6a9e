//! Why a frame was rejected: the pattern rule that came closest to accepting it and by how much, and over a
//! recording, which rule rejected most frames and what to change.
//!
//! # The closest miss
//! A rejected frame failed every combination, so "the" reason is the combination that came closest. Each rule
//! gives a *excess*, the measured value over its limit (`value / limit` for an upper limit, `limit / value` for a
//! lower one, `|value - expected| / tolerance` for a window); a combination's excess is its worst rule's. The
//! frame's reason is the rule of the combination with the smallest excess:
//! - **too few lines** (`NoLines`, `TooFewLines`): over every triple of candidates not already a line, with each
//!   pattern's expected lengths: the end echoes' distance against the N's width
//!   ([`super::params::LINE_LENGTH_TOLERANCE_MM`], scaled by `ApproximateSpacingMmPerPixel`), the line's angle
//!   against `MinThetaDegrees`/`MaxThetaDegrees`, the middle echo's distance from the line
//!   (`CollinearPointsMaxDistanceFromLineMm`) and from the start echo (the middle-wire window);
//! - **no matching set** (`NoMatchingLines`): over the sets of as many lines as patterns among the
//!   [`MAX_LINES_EXPLAINED`] brightest, each pair's angle (`AngleToleranceDegrees`), distance
//!   (`MaxLinePairDistanceErrorPercent`, reported as the percentage error against the nearer end of the N
//!   planes' distances) and shift (`MaxLineShiftMm`), as the labelling tests them.
//!
//! Values are in the device set's units (mm at the configured spacing, degrees, percent).

use std::fmt;

use super::SegmentationConfig;
use super::labelling::{lines_share_candidate, pair_angle, pair_distance, pair_shift};
use super::lines::{accept_angle, distance_to_line};
use super::params::{PhantomModel, PixelSettings};
use super::result::{CandidateLine, DotCandidate, FrameSegmentation, SegmentationFailure};

/// Lines considered when explaining a frame without a matching set: the brightest 16 (sets of 3 among them: 560),
/// as the labelling tries the brightest first.
pub const MAX_LINES_EXPLAINED: usize = 16;

/// A pattern rule of the segmentation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Rule {
    /// The end echoes' distance against the N's width (set by `ApproximateSpacingMmPerPixel`).
    LineLength,
    /// The line's angle against the searched range.
    LineAngle,
    /// The middle echo's distance from the line of the end echoes.
    Collinearity,
    /// The middle echo's distance from the start echo.
    MiddleWire,
    /// The angle between two patterns' lines.
    AngleBetweenLines,
    /// The distance between two patterns' lines against the N planes' distances.
    LinePairDistance,
    /// The shift along the lines between two patterns' middles.
    LineShift,
}

impl Rule {
    /// The PLUS `Segmentation` attribute that sets the rule's limit.
    pub fn parameter(self) -> &'static str {
        match self {
            Self::LineLength => "ApproximateSpacingMmPerPixel",
            Self::LineAngle => "MinThetaDegrees/MaxThetaDegrees",
            Self::Collinearity => "CollinearPointsMaxDistanceFromLineMm",
            Self::MiddleWire => "ApproximateSpacingMmPerPixel",
            Self::AngleBetweenLines => "AngleToleranceDegrees",
            Self::LinePairDistance => "MaxLinePairDistanceErrorPercent",
            Self::LineShift => "MaxLineShiftMm",
        }
    }

    fn what(self) -> &'static str {
        match self {
            Self::LineLength => "distance between a line's end echoes",
            Self::LineAngle => "line angle",
            Self::Collinearity => "middle echo's distance from the line",
            Self::MiddleWire => "middle echo's distance from the start echo",
            Self::AngleBetweenLines => "angle between lines",
            Self::LinePairDistance => "distance error between lines",
            Self::LineShift => "shift between lines",
        }
    }
}

/// The rule that came closest to accepting a frame, and its figures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RuleMiss {
    /// The rule.
    pub rule: Rule,
    /// The measured value (mm, degrees or percent, see [`Self::unit`]).
    pub value: f64,
    /// The limit, or the expected value of a window.
    pub limit: f64,
    /// A window's half-width (0 for a plain limit).
    pub tolerance: f64,
    /// The unit of the three figures.
    pub unit: &'static str,
    /// Value over limit (see the module docs); above 1 for a miss.
    pub excess: f64,
}

impl fmt::Display for RuleMiss {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let u = self.unit;
        if self.tolerance > 0.0 {
            write!(
                f,
                "{} {:.2}{u}, expected {:.2} ± {:.2}{u} ({})",
                self.rule.what(),
                self.value,
                self.limit,
                self.tolerance,
                self.rule.parameter()
            )
        } else {
            write!(
                f,
                "{} {:.2}{u}, tolerance {:.2}{u} ({})",
                self.rule.what(),
                self.value,
                self.limit,
                self.rule.parameter()
            )
        }
    }
}

fn upper(rule: Rule, value: f64, limit: f64, unit: &'static str) -> Option<RuleMiss> {
    (value > limit).then(|| RuleMiss {
        rule,
        value,
        limit,
        tolerance: 0.0,
        unit,
        excess: if limit > 0.0 {
            value / limit
        } else {
            f64::INFINITY
        },
    })
}

fn window(
    rule: Rule,
    value: f64,
    expected: f64,
    tolerance: f64,
    unit: &'static str,
) -> Option<RuleMiss> {
    let e = (value - expected).abs();
    (e >= tolerance).then(|| RuleMiss {
        rule,
        value,
        limit: expected,
        tolerance,
        unit,
        excess: if tolerance > 0.0 {
            e / tolerance
        } else {
            f64::INFINITY
        },
    })
}

fn worst(misses: impl IntoIterator<Item = Option<RuleMiss>>) -> Option<RuleMiss> {
    misses
        .into_iter()
        .flatten()
        .max_by(|a, b| a.excess.total_cmp(&b.excess))
}

fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// The closest miss of a triple of candidates for pattern `p`; `None` when it passes (it is a line).
fn triple_miss(
    dots: &[DotCandidate],
    t: [usize; 3],
    p: usize,
    px: &PixelSettings,
    s: f64,
) -> Option<RuleMiss> {
    let q = t.map(|i| dots[i].position_px);
    let pairs = [(0, 1, 2), (0, 2, 1), (1, 2, 0)];
    let (mut a, mut b, mut m) = pairs[0];
    for &(i, j, k) in &pairs[1..] {
        if distance(q[i], q[j]) > distance(q[a], q[b]) {
            (a, b, m) = (i, j, k);
        }
    }
    let (start, end) = if q[a][0] >= q[b][0] { (a, b) } else { (b, a) };
    let (length, length_tol) = px.line_length.get(p).copied()?;
    let (offset, offset_tol) = px.middle_offset.get(p).copied()?;
    let angle = (q[end][1] - q[start][1]).atan2(q[end][0] - q[start][0]);
    let angle_miss = (!accept_angle(angle, px.theta_rad)).then(|| {
        // degrees beyond the nearer end of the range, for the line taken in its orientation closest to it
        let deg = |r: f64| r.to_degrees();
        let folded = [
            angle,
            angle - std::f64::consts::PI,
            angle + std::f64::consts::PI,
        ]
        .into_iter()
        .map(|x| {
            if x < px.theta_rad.0 {
                px.theta_rad.0 - x
            } else {
                (x - px.theta_rad.1).max(0.0)
            }
        })
        .fold(f64::INFINITY, f64::min);
        let limit = deg(px.theta_rad.1.abs().max(px.theta_rad.0.abs()));
        RuleMiss {
            rule: Rule::LineAngle,
            value: limit + deg(folded),
            limit,
            tolerance: 0.0,
            unit: "°",
            excess: (limit + deg(folded)) / limit.max(f64::EPSILON),
        }
    });
    worst([
        window(
            Rule::LineLength,
            distance(q[start], q[end]) * s,
            length * s,
            length_tol * s,
            " mm",
        ),
        angle_miss,
        upper(
            Rule::Collinearity,
            distance_to_line(q[m], q[start], q[end]) * s,
            px.collinear_max_distance * s,
            " mm",
        ),
        window(
            Rule::MiddleWire,
            distance(q[start], q[m]) * s,
            offset * s,
            offset_tol * s,
            " mm",
        ),
    ])
}

/// The closest miss of two lines as the labelling tests them; `None` when they are compatible.
fn pair_miss(
    dots: &[DotCandidate],
    earlier: &CandidateLine,
    later: &CandidateLine,
    px: &PixelSettings,
    model: &PhantomModel,
    config: &SegmentationConfig,
) -> Option<RuleMiss> {
    let s = config.spacing_mm_per_px;
    let distance_percent = config.line_pair_distance_error_percent;
    let angle = pair_angle(earlier, later);
    if angle >= px.angle_tolerance_rad {
        if angle >= px.line_pair_angle_rad.0 && angle <= px.line_pair_angle_rad.1 {
            return None;
        }
        return upper(
            Rule::AngleBetweenLines,
            angle.to_degrees(),
            px.angle_tolerance_rad.to_degrees(),
            "°",
        );
    }
    let d = pair_distance(dots, earlier, later);
    let (lo, hi) = px.line_pair_distance;
    // As a percentage error against the nearer end of the N planes' distances, the unit of
    // MaxLinePairDistanceErrorPercent.
    let error_percent = model.plane_distance_error_percent(d * s);
    let distance_miss = if d > hi || d < lo {
        Some(RuleMiss {
            rule: Rule::LinePairDistance,
            value: error_percent,
            limit: distance_percent,
            tolerance: 0.0,
            unit: " %",
            excess: if d > hi {
                d / hi
            } else {
                lo / d.max(f64::EPSILON)
            },
        })
    } else {
        None
    };
    let shift = pair_shift(dots, earlier, later);
    worst([
        distance_miss,
        upper(
            Rule::LineShift,
            shift.abs() * s,
            px.max_line_shift * s,
            " mm",
        ),
    ])
}

/// Smallest worst-pair excess over sets of `k` lines from `from` on, extending `chosen`.
fn best_set(
    misses: &[Vec<Option<RuleMiss>>],
    k: usize,
    chosen: &mut Vec<usize>,
    from: usize,
    current: Option<RuleMiss>,
    best: &mut Option<RuleMiss>,
) {
    if chosen.len() == k {
        if let Some(c) = current
            && best.is_none_or(|b| c.excess < b.excess)
        {
            *best = Some(c);
        }
        return;
    }
    for next in from..misses.len() {
        let mut worst_here = current;
        let mut shared = false;
        for &c in chosen.iter() {
            match misses[next][c] {
                Some(m) if m.excess.is_infinite() => shared = true,
                Some(m) if worst_here.is_none_or(|w| m.excess > w.excess) => worst_here = Some(m),
                _ => {}
            }
        }
        if shared
            || worst_here
                .zip(*best)
                .is_some_and(|(w, b)| w.excess >= b.excess)
        {
            continue;
        }
        chosen.push(next);
        best_set(misses, k, chosen, next + 1, worst_here, best);
        chosen.pop();
    }
}

/// The rule that came closest to accepting a rejected frame (see the module docs); `None` for a labelled frame,
/// or a failure no pattern rule explains (no candidates, an empty region, the search limit).
pub fn closest_miss(
    seg: &FrameSegmentation,
    config: &SegmentationConfig,
    model: &PhantomModel,
) -> Option<RuleMiss> {
    let px = PixelSettings::new(config, model);
    let s = config.spacing_mm_per_px;
    let dots = &seg.candidates;
    match seg.failure()? {
        SegmentationFailure::NoLines { .. } | SegmentationFailure::TooFewLines { .. } => {
            let mut best: Option<RuleMiss> = None;
            let n = dots.len();
            for i in 0..n {
                for j in i + 1..n {
                    for k in j + 1..n {
                        for p in 0..model.patterns.len() {
                            if let Some(m) = triple_miss(dots, [i, j, k], p, &px, s)
                                && best.is_none_or(|b| m.excess < b.excess)
                            {
                                best = Some(m);
                            }
                        }
                    }
                }
            }
            best
        }
        SegmentationFailure::NoMatchingLines { .. } => {
            let lines = &seg.lines[..seg.lines.len().min(MAX_LINES_EXPLAINED)];
            let shared = RuleMiss {
                rule: Rule::LinePairDistance,
                value: 0.0,
                limit: 0.0,
                tolerance: 0.0,
                unit: "",
                excess: f64::INFINITY,
            };
            let misses: Vec<Vec<Option<RuleMiss>>> = (0..lines.len())
                .map(|later| {
                    (0..lines.len())
                        .map(|earlier| {
                            if earlier >= later {
                                None
                            } else if lines_share_candidate(&lines[earlier], &lines[later]) {
                                Some(shared)
                            } else {
                                pair_miss(dots, &lines[earlier], &lines[later], &px, model, config)
                            }
                        })
                        .collect()
                })
                .collect();
            let mut best = None;
            best_set(
                &misses,
                model.patterns.len(),
                &mut Vec::new(),
                0,
                None,
                &mut best,
            );
            best
        }
        _ => None,
    }
}

/// Rejections by rule over a recording, and what to change.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RejectionSummary {
    /// Frames rejected by the segmentation.
    pub rejected: usize,
    /// Per rule (sorted by count, most first): frames whose closest miss it was, and the largest value among them.
    pub by_rule: Vec<(Rule, usize, RuleMiss)>,
    /// Frames rejected for a reason no pattern rule explains, by that reason's text.
    pub other: Vec<(String, usize)>,
}

/// Largest-value margin of a suggested tolerance: the value the worst frame needs, times 1.5 (as the tuning's
/// [`super::tuning::TOLERANCE_MARGIN`]).
const SUGGESTION_MARGIN: f64 = super::tuning::TOLERANCE_MARGIN;

impl RejectionSummary {
    /// Adds one rejected frame: its closest miss, or its failure when no rule explains it.
    pub fn add(&mut self, miss: Option<RuleMiss>, failure: Option<SegmentationFailure>) {
        self.rejected += 1;
        match miss {
            Some(m) => match self.by_rule.iter_mut().find(|(r, _, _)| *r == m.rule) {
                Some((_, n, w)) => {
                    *n += 1;
                    if m.excess > w.excess {
                        *w = m;
                    }
                }
                None => self.by_rule.push((m.rule, 1, m)),
            },
            None => {
                let text = failure.map_or_else(|| "unknown".to_string(), |f| f.to_string());
                match self.other.iter_mut().find(|(t, _)| *t == text) {
                    Some((_, n)) => *n += 1,
                    None => self.other.push((text, 1)),
                }
            }
        }
        self.by_rule
            .sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    }

    /// The suggested change for the rule that rejected most frames, if any.
    pub fn suggestion(&self) -> Option<String> {
        let (rule, n, worst) = self.by_rule.first()?;
        let need = worst.value * SUGGESTION_MARGIN;
        Some(match rule {
            Rule::LineLength | Rule::MiddleWire => format!(
                "{n} frames: line lengths disagree with the phantom's N widths (worst {worst}): check \
                 ApproximateSpacingMmPerPixel and the morphology sizes (a disc larger than the echoes erases \
                 them), or let lusar tune them (drop --no-tune)"
            ),
            Rule::LineAngle => format!(
                "{n} frames: lines steeper than the searched range (worst {worst}): widen \
                 MinThetaDegrees/MaxThetaDegrees to ±{:.0}",
                need.min(89.0)
            ),
            Rule::AngleBetweenLines
            | Rule::Collinearity
            | Rule::LinePairDistance
            | Rule::LineShift => format!(
                "{n} frames: {} rejects them (worst {worst}): raise {} to {need:.2}",
                rule.parameter(),
                rule.parameter()
            ),
        })
    }
}

impl fmt::Display for RejectionSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{} frames rejected by the segmentation:", self.rejected)?;
        for (rule, n, worst) in &self.by_rule {
            writeln!(f, "  {n:>5}  {:<38} worst: {worst}", rule.parameter())?;
        }
        for (text, n) in &self.other {
            writeln!(f, "  {n:>5}  {text}")?;
        }
        if let Some(s) = self.suggestion() {
            write!(f, "suggestion: {s}")?;
        }
        Ok(())
    }
}
