//! Strip markers: checkerboards only two squares across (the probe's 6x2 and 7x2 boards on tape).
//!
//! ## Model and ids
//! A strip of `squares_long x squares_short` squares (`squares_short` must be 2) has a vertex grid of
//! `(squares_long + 1) x 3` points: vertex `(c, r)`, `c in 0..=squares_long`, `r in 0..=2`, has the id
//! `r * (squares_long + 1) + c` (row-major) and the model position `(c, r) * square_mm` (mm). Row `r = 1` holds the
//! `squares_long - 1` inner saddle points (`c = 1..squares_long-1`); rows 0 and 2 and columns 0 and `squares_long` are
//! the border vertices, where the pattern meets the tape. Square `(i, j)` (between vertices `(i, j)` and
//! `(i+1, j+1)`) has the colour [`StripSpec::first_square`] iff `i + j` is even (default dark, as [`crate::board`]); chirality as
//! [`crate::board`]: seen from the front, `d_c.x * d_r.y - d_c.y * d_r.x > 0` in the image (y down).
//!
//! ## Limits
//! - Partial views need at least 3 inner corners (`MIN_INNER`) and one visible end of the strip (with tape beyond);
//!   a partial view of a 180°-symmetric strip (6x2) gives nothing.
//! - A partial view of the *other* strip (a 6x2 end seen while searching a 7x2) cannot be told apart from this one;
//!   full views of the wrong length give nothing, and so does a 7x2 cut by the image edge searched as a 6x2
//!   (`cut_longer_strip_is_not_a_shorter_one`: an end is taken as tape only where the tape is seen).
//! - A colour-inverted 7x2 is indistinguishable from the 7x2 turned by 180°: [`StripSpec::first_square`] must be
//!   right.
//! - On the 40 rendered random views of `tests/strip_render.rs` (`random_partial_never_wrong`), 36 give ids and 4
//!   give nothing: all four are partial views of the 6x2 (above).
//! - [`detect_strip_in`] sees only its region: a strip cut by the region's edge is a partial view.
//! - Only the longest saddle row of the image is examined: with two strips in view the other one's row may be
//!   taken (the caller paints found strips out and searches again, as `lusar-tracking`'s `detect_marker` does).
//! - A strongly foreshortened face (across length under half the along length, e.g. the probe's tilted face seen
//!   obliquely) gets no measured across vector (`MAX_V_RATIO`) and then no border vertices, or is not found;
//!   dim strips (contrast under twice `min_contrast`) give their inner corners only.
//!
//! ## Method
//! 1. Saddle candidates ([`crate::saddle`]; at half resolution, and at full resolution only when that finds no
//!    complete row, near the half resolution's X-junction-like peaks), linked into collinear runs of evenly spaced saddles
//!    joined by one edge each ([`crate::grid::edge_between`]); the longest run is the strip's inner row. Inner corners
//!    are refined by [`crate::refine`] (half window `0.4 x` the spacing, then again with `0.4 x` the smaller of the
//!    along and across square sides once the across vector is measured: on a foreshortened face the first window
//!    reaches the tape, which took the inner corners of the virtual lab's narrow views from 0.117 to 0.077 px RMS).
//! 2. Local square vectors `u` (along the row, from the spacing) and `v` (across: the direction of the edge between
//!    the two squares at each inner corner, fitted to edge points; its length where that edge ends at the tape on
//!    either side; then corrected by a first refinement of the long-border vertices). A saddle missed at an end of
//!    the row (the pattern visibly continues) is predicted and refined; one missed inside it is bridged.
//! 3. Square colours at `q ± u/2 ± v/2` must alternate as a checkerboard. Each end of the row is classified by the
//!    samples one square further out (or, where those leave the image, a quarter square past the end's edge):
//!    uniform and contrasting with a square = the board ends there (tape), opposite
//!    colours = the pattern continues, anything else (or out of the image) = unknown.
//! 4. Identification: every placement of the observed run on the model (two directions x offsets) consistent with
//!    the colours and the end evidence; exactly one gives ids. A full view of a 180°-symmetric strip (`squares_long`
//!    even: the 6x2) has two; then, as [`crate::board`] does for symmetric boards, vertex 0 is the one nearer the
//!    image's top-left pixel (a documented convention, full views only). Partial views of symmetric strips give
//!    nothing.
//! 5. Border vertices ([`crate::strip_border`]): each is the intersection of two lines fitted to sub-pixel edge
//!    points (50 % crossings of short profiles): a long-border vertex is where its column's edge line (measured
//!    between the inner corner and both borders) meets the long border's line, fitted locally (two squares either
//!    way) to the edge points of the dark *and* light squares along that border; an end column's row vertex is
//!    where the row edge meets the end edge; an outer corner is where the end edge meets the long border's line
//!    (flagged [`StripPoint::measured`]` = false` when its square has no edge against the tape). No corner refiner is
//!    used there: the gradient refiner's window takes in the probe body's edge 0.4 square beyond the long borders
//!    and is pulled up to 0.2 square outward.
//! 6. A second edge near a border must not pull a vertex: the border profiles reach at most `BEYOND_REACH` (0.2)
//!    of the across square past the border, each border is measured twice (at the prediction, then centred on the
//!    line through the first pass), fitted lines with outliers or a scatter above 0.02 square are not used, and a
//!    vertex is kept only near its prediction, at a plausible distance from its inner corner, and in line with the
//!    other columns' across lengths and slants (leave-one-out trend, 10 %). Strips dimmer than twice the detector's
//!    `min_contrast` get no border vertices (their light squares and tape sink into the noise).
//!    On the virtual lab's probe views (`lusar-sim`'s `tests/probe_frames.rs`, narrow / wide rig) this gives
//!    681 / 816 border vertices at 0.14 / 0.10 px RMS (worst 0.95 / 0.53 px), against 232 / 605 at 0.18 / 0.07 px for
//!    the previous refine-then-validate method.

use crate::board::SquareColour;
use crate::detector::DetectorConfig;
use crate::error::{Result, VisionError};
use crate::grid::edge_between;
use crate::image::{GreyImage, Roi};
use crate::refine::{self, RefineMethod};
use crate::saddle::{self, ResponseMap};

/// Two neighbouring saddles of the row must be within this angle (radians) of one of each one's edge directions.
const LINK_ANGLE_COS: f32 = 0.966; // cos 15°
/// Successive spacings along a run may differ by at most this ratio (perspective changes the spacing slowly).
const MAX_SPACING_RATIO: f64 = 1.3;
/// Successive steps of a run may turn by at most this (radians): lens distortion bends rows only slightly.
const MAX_TURN_RAD: f64 = 0.15;
/// Shortest link (pixels): below, a saddle pair is noise or the same corner.
const MIN_LINK_PX: f32 = 3.5;
/// Images smaller than this (either side) are searched at full resolution only.
const MIN_HALF_SIDE: u32 = 64;
/// The full-resolution search covers the half resolution's pre-checked saddle peaks with this margin (pixels): a
/// strip's inner corners are 10-20 px apart, and the half resolution's pre-check (radius 2 half-resolution pixels)
/// passes on most of them, so every missed one lies within two squares of a seen one.
pub const FULL_RES_MARGIN_PX: f32 = 40.0;
/// A candidate two steps beyond a run's end closes a one-saddle gap if within this fraction of the step of its
/// prediction.
const GAP_TOLERANCE: f64 = 0.15;
/// Contrast (grey levels) assumed when classifying an end before the strip's contrast is measured.
const ROUGH_CONTRAST: f32 = 40.0;
/// Positions (fractions of a square) along an edge segment where edge points are measured: away from its ends.
pub(crate) const EDGE_SAMPLES: [f64; 5] = [0.2, 0.35, 0.5, 0.65, 0.8];
/// Half length of an edge profile (fraction of a square): inside the squares either side, short of the next edge.
pub(crate) const EDGE_PROFILE_REACH: f64 = 0.3;
/// Step of an edge profile (pixels).
pub(crate) const EDGE_PROFILE_STEP_PX: f64 = 0.25;
/// The edge profile is first scanned every this many steps (1 px), then step by step where it crosses.
const COARSE_STEPS: usize = 4;
/// Fewest edge points for a line (one clean segment gives up to 5).
const MIN_EDGE_POINTS: usize = 3;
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
/// Fewest inner corners accepted (fewer give no reliable square vector or parity).
const MIN_INNER: usize = 3;
/// Fewest inner corners whose four squares are all in the image, for the colour parity (each gives it alone; two
/// that agree guard against one misread).
const MIN_COLOURED: usize = 2;
/// Half window of the inner-corner refinement as a fraction of the spacing (as the detector's default).
const INNER_WINDOW_RATIO: f64 = 0.4;
/// Half window of the border-vertex refinement as a fraction of the spacing: a third of a square reaches no other
/// vertex.
const BORDER_WINDOW_RATIO: f64 = 0.33;
/// Smallest / largest half window (pixels).
const MIN_HALF_WINDOW: f64 = 2.0;
/// Largest half window (pixels).
const MAX_HALF_WINDOW: f64 = 8.0;
/// A refined border vertex may move at most this fraction of the spacing from its prediction.
const MAX_BORDER_SHIFT: f64 = 0.3;
/// Two tape samples differing by more than this fraction of the square contrast are not one tape.
const TAPE_UNIFORMITY: f32 = 0.35;
/// A square "contrasts" with the tape when they differ by at least this fraction of the square contrast.
const TAPE_CONTRAST: f32 = 0.35;
/// Where an end is classified (squares beyond the last inner corner) when the next square's centre (1.5) is out of
/// the image: past the end column's edge (1.0) by more than its blur, with [`NEAR_BEYOND_RADIUS`] keeping the
/// samples clear of it (1.15-1.35 squares).
const NEAR_BEYOND_SQUARES: f64 = 1.25;
/// Sample radius (fraction of a square) of the samples at [`NEAR_BEYOND_SQUARES`].
const NEAR_BEYOND_RADIUS: f64 = 0.1;
/// Sample radius (fraction of the spacing) around a square's centre for its mean grey level.
const SAMPLE_RADIUS: f64 = 0.2;
/// How far beyond a border (fraction of a square) edge profiles and tape samples may reach. The paper's probe faces
/// are 9 mm wide and carry two 3.2 mm squares, leaving 1.3 mm (0.4 square) of tape beyond each long border before
/// the probe body's dark edge; half of it (0.2) stays clear of that edge's blur at the rendered views' 10-20 px
/// squares. Reaching further lets the second edge pull the border's 50 % crossing and the tape level.
pub(crate) const BEYOND_REACH: f64 = 0.2;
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

/// A strip marker's specification.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StripSpec {
    /// Squares along the strip (6 or 7 on the probe).
    pub squares_long: u32,
    /// Squares across (must be 2).
    pub squares_short: u32,
    /// Square side (mm), 3.175 on the probe.
    pub square_mm: f64,
    /// Colour of square `(0, 0)` (between vertices `(0, 0)` and `(1, 1)`); squares `(i, j)` with `i + j` even
    /// share it. [`SquareColour::Dark`] by [`StripSpec::new`].
    pub first_square: SquareColour,
}

impl StripSpec {
    /// A strip of `squares_long x 2` squares of `square_mm` with a dark first square, validated.
    pub fn new(squares_long: u32, square_mm: f64) -> Result<Self> {
        let spec = StripSpec {
            squares_long,
            squares_short: 2,
            square_mm,
            first_square: SquareColour::Dark,
        };
        spec.validate()?;
        Ok(spec)
    }

    /// Checks the spec: `squares_short == 2`, `3 <= squares_long <= 1000`, positive finite square size.
    pub fn validate(&self) -> Result<()> {
        if self.squares_short != 2 || self.squares_long < 3 || self.squares_long > 1000 {
            return Err(VisionError::InvalidBoard {
                cols: self.squares_long,
                rows: self.squares_short,
                reason: "a strip needs 2 squares across and 3..=1000 along",
            });
        }
        if !(self.square_mm.is_finite() && self.square_mm > 0.0) {
            return Err(VisionError::InvalidConfig {
                field: "square_mm",
                value: self.square_mm,
                reason: "must be positive and finite",
            });
        }
        Ok(())
    }

    /// Vertex columns (`squares_long + 1`).
    pub fn vertex_cols(&self) -> u32 {
        self.squares_long + 1
    }

    /// Number of vertices (`(squares_long + 1) * 3`).
    pub fn len(&self) -> usize {
        self.vertex_cols() as usize * (self.squares_short as usize + 1)
    }

    /// Whether the model has no vertices (never, for a valid spec).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Model position (mm) of vertex `id`, `None` outside the grid.
    pub fn model_point(&self, id: u32) -> Option<[f64; 2]> {
        ((id as usize) < self.len()).then(|| {
            let (c, r) = (id % self.vertex_cols(), id / self.vertex_cols());
            [c as f64 * self.square_mm, r as f64 * self.square_mm]
        })
    }
}

/// One identified strip point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StripPoint {
    /// Vertex id `r * (squares_long + 1) + c`.
    pub id: u32,
    /// Pixel position `[x, y]`.
    pub xy: [f64; 2],
    /// Whether the point was refined on image structure (`false`: intersection of two fitted border lines, for a
    /// corner with no contrast against the tape).
    pub measured: bool,
}

/// A detected strip.
#[derive(Debug, Clone, PartialEq)]
pub struct StripDetection {
    /// The strip searched for.
    pub spec: StripSpec,
    /// Identified points, sorted by id.
    pub points: Vec<StripPoint>,
}

pub(crate) type P = [f64; 2];

pub(crate) fn add(a: P, b: P) -> P {
    [a[0] + b[0], a[1] + b[1]]
}
pub(crate) fn sub(a: P, b: P) -> P {
    [a[0] - b[0], a[1] - b[1]]
}
pub(crate) fn mul(a: P, s: f64) -> P {
    [a[0] * s, a[1] * s]
}
pub(crate) fn norm(a: P) -> f64 {
    a[0].hypot(a[1])
}
/// The perpendicular giving the board's chirality: `u.x * v.y - u.y * v.x > 0`.
fn perp(u: P) -> P {
    [-u[1], u[0]]
}

/// Mean grey level in a small disc (9 bilinear samples); `None` if outside the image.
fn sample(img: &GreyImage, p: P, r: f64) -> Option<f32> {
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

/// Finds the longest collinear, evenly spaced run of linked saddles.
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

fn half_window(ratio: f64, s: f64) -> f64 {
    (ratio * s).clamp(MIN_HALF_WINDOW, MAX_HALF_WINDOW)
}

/// What lies beyond one end of the row.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum End {
    /// Uniform tape: the board ends one square beyond the last inner corner.
    Tape,
    /// The checker pattern continues.
    Continues,
    /// Out of the image or unclear.
    Unknown,
}

/// Classifies the end beyond corner `q` in direction `w` (one square vector), with `v` across.
fn classify_end(img: &GreyImage, q: P, w: P, v: P, s: f64, contrast: f32) -> End {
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

/// Detects and identifies a strip marker; `Ok(None)` when there is none or its ids are ambiguous.
///
/// The search runs at half resolution first; only if that finds no complete inner row does it run at full
/// resolution, and then only within [`FULL_RES_MARGIN_PX`] of the X-junction-like structure the half resolution saw
/// (none: no strip). For video, [`detect_strip_in`] restricts the whole search to a predicted region.
pub fn detect_strip(
    img: &GreyImage,
    spec: &StripSpec,
    cfg: &DetectorConfig,
) -> Result<Option<StripDetection>> {
    spec.validate()?;
    cfg.validate()?;
    let n_sq = spec.squares_long as i64;
    let half = img
        .half()
        .filter(|_| img.width() >= MIN_HALF_SIDE && img.height() >= MIN_HALF_SIDE);
    // The half image's noise is half the full one's (2x2 means of independent noise).
    let noise = half.as_ref().map_or_else(
        || saddle::noise_level(img),
        |h| 2.0 * saddle::noise_level(h),
    );
    let min_contrast = cfg.min_contrast.max(saddle::NOISE_CONTRAST_FACTOR * noise);
    let Some(coarse) = inner_row(img, half.as_ref(), n_sq, min_contrast, cfg) else {
        return Ok(None);
    };
    identify_strip(img, spec, cfg, min_contrast, coarse)
}

/// As [`detect_strip`], searching only the pixels of `roi` (e.g. around the pose predicted from the previous
/// frame): the strip, with a margin of about a square, must lie inside it, and what lies outside counts as unseen.
/// Points are in the whole image's pixels. Errors as [`detect_strip`], and [`VisionError::EmptyRoi`] if `roi` has
/// no pixel in the image.
pub fn detect_strip_in(
    img: &GreyImage,
    spec: &StripSpec,
    cfg: &DetectorConfig,
    roi: Roi,
) -> Result<Option<StripDetection>> {
    let crop = img.crop(roi).ok_or(VisionError::EmptyRoi {
        x: roi.x,
        y: roi.y,
        width: roi.width,
        height: roi.height,
        image_width: img.width(),
        image_height: img.height(),
    })?;
    let mut det = detect_strip(&crop, spec, cfg)?;
    if let Some(d) = det.as_mut() {
        for p in &mut d.points {
            p.xy = [p.xy[0] + roi.x as f64, p.xy[1] + roi.y as f64];
        }
    }
    Ok(det)
}

/// The coarse inner row (saddle positions, in order along the strip), searched at half resolution and then, if
/// that is incomplete, at full resolution near the half resolution's X-junction-like structure; `None` when no row
/// of the right length range is found.
fn inner_row(
    img: &GreyImage,
    half: Option<&GreyImage>,
    n_sq: i64,
    min_contrast: f32,
    cfg: &DetectorConfig,
) -> Option<Vec<P>> {
    let mut coarse: Vec<P> = Vec::new();
    let mut region = Some(Roi::full(img));
    if let Some(h) = half {
        // Half resolution sees the larger squares' corners, whose full-resolution ring meets the tape; its
        // smoothing (σ = 2 full-resolution pixels) lowers the contrast, hence the halved threshold.
        let mc = 0.5 * min_contrast;
        let map = ResponseMap::compute_level(h, 2);
        let search = saddle::search_saddles(&map, cfg.relative_threshold, mc, true);
        if search.saddles.len() >= MIN_INNER {
            coarse = find_row(&map, &search.saddles, cfg.max_square_px, 0.5 * mc);
        }
        if coarse.len() as i64 >= n_sq - 1 {
            // Complete (or too long: the wrong strip, which full resolution cannot shorten).
            return (coarse.len() as i64 == n_sq - 1).then_some(coarse);
        }
        region = if search.prechecked < MIN_INNER {
            None
        } else {
            search
                .prechecked_bounds
                .and_then(|b| Roi::around(b, FULL_RES_MARGIN_PX, img.width(), img.height()))
        };
    }
    if let Some(region) = region {
        let map = ResponseMap::compute_roi(img, 1, region);
        let cands =
            saddle::search_saddles(&map, cfg.relative_threshold, min_contrast, true).saddles;
        if cands.len() >= MIN_INNER {
            let row = find_row(&map, &cands, cfg.max_square_px, 0.5 * min_contrast);
            if row.len() > coarse.len() {
                coarse = row;
            }
        }
    }
    (coarse.len() >= MIN_INNER && (coarse.len() as i64) < n_sq).then_some(coarse)
}

/// Steps 2-5 of [`detect_strip`] on the coarse inner row.
fn identify_strip(
    img: &GreyImage,
    spec: &StripSpec,
    cfg: &DetectorConfig,
    min_contrast: f32,
    mut coarse: Vec<P>,
) -> Result<Option<StripDetection>> {
    let n_sq = spec.squares_long as i64;
    // A saddle missed at an end of the row (the pattern visibly continues): predicted, refined, kept if it moved
    // little (its colours are checked below with every other corner).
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
            let hw = half_window(INNER_WINDOW_RATIO, s);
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
    let m = coarse.len();
    // Refine the inner corners.
    let mut q: Vec<P> = Vec::with_capacity(m);
    for (k, &c) in coarse.iter().enumerate() {
        let nb = if k + 1 < m {
            coarse[k + 1]
        } else {
            coarse[k - 1]
        };
        let hw = half_window(INNER_WINDOW_RATIO, norm(sub(nb, c)));
        let Some(r) = refine::refine(img, c[0], c[1], hw, cfg.refine) else {
            return Ok(None);
        };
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
    // Parity: D_k = (diag q±(u+v)/2) - (anti-diagonal); sign alternates with k.
    let mut contrast_sum = 0.0f32;
    let mut coloured = 0;
    let mut parity: Option<bool> = None; // true: observed square (k = 0 side, -v side) of corner 0 is dark... see below
    for k in 0..m {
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
            return Ok(None);
        }
        // Square before corner k on the -v side is at q - u/2 - v/2 (part of "mm"): dark iff d < 0.
        let dark_before_minus = d < 0.0;
        // Observed square a = k on the -v side; normalise to a = 0: flips with each k.
        let p0 = dark_before_minus ^ (k % 2 == 1);
        if parity.is_some_and(|p| p != p0) {
            return Ok(None);
        }
        parity = Some(p0);
        contrast_sum += d.abs();
        coloured += 1;
    }
    let Some(dark00) = parity.filter(|_| coloured >= MIN_COLOURED) else {
        return Ok(None);
    };
    let contrast = contrast_sum / coloured as f32; // bright minus dark
    // Measure v: the direction of the edge between the two squares across the row, its length where that edge ends
    // at the tape on either side (perspective foreshortens across and along the strip differently).
    // The column edge's direction at each corner, where measured: border vertices are validated against it.
    let mut column_dir: Vec<Option<P>> = vec![None; m];
    for k in 0..m {
        if let Some(x) = estimate_v(img, q[k], u[k], contrast) {
            v[k] = x;
            column_dir[k] = Some(x);
        }
    }
    // Improve v from the long-border vertices of the middle corners (perspective: v is not exactly perp(u)).
    for k in 0..m {
        let s = norm(u[k]);
        let mut acc = [0.0, 0.0];
        let mut cnt = 0.0;
        for sign in [1.0, -1.0] {
            let pred = add(q[k], mul(v[k], sign));
            if let Some(r) = refine_border(img, pred, u[k], mul(v[k], sign), s, contrast, false)
                && column_dir[k].is_none_or(|d| on_column(r, q[k], d, s))
            {
                acc = add(acc, mul(sub(r, q[k]), sign));
                cnt += 1.0;
            }
        }
        if cnt > 0.0 {
            v[k] = mul(acc, 1.0 / cnt);
        }
    }
    // Re-refine the inner corners in a window no wider than the square across the strip: on a foreshortened face
    // a window of 0.4 x the along spacing reaches the tape beyond the long borders, whose edges pull the corner.
    for k in 0..m {
        let side = norm(u[k]).min(norm(v[k]));
        if side < norm(u[k]) {
            let hw = half_window(INNER_WINDOW_RATIO, side);
            if let Some(r) = refine::refine(img, q[k][0], q[k][1], hw, cfg.refine)
                && norm(sub([r.x, r.y], q[k])) < MAX_BORDER_SHIFT * side
            {
                q[k] = [r.x, r.y];
            }
        }
    }
    let s_first = norm(u[0]);
    let s_last = norm(u[m - 1]);
    let end0 = classify_end(img, q[0], mul(u[0], -1.0), v[0], s_first, contrast);
    let end1 = classify_end(img, q[m - 1], u[m - 1], v[m - 1], s_last, contrast);
    if end0 == End::Continues || end1 == End::Continues {
        // A longer board, or a missed corner: not trusted.
        return Ok(None);
    }
    // Placements: forward (observed k -> c = c0 + k, observed -v side -> r = 0) or reverse (k -> c = c0 - k,
    // -v side -> r = 2). Observed square a (between corners a-1 and a) on the -v side is dark iff (a even) == dark00.
    let mut placements: Vec<(bool, i64)> = Vec::new();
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
                placements.push((forward, c0));
            }
        }
    }
    let full = end0 == End::Tape && end1 == End::Tape && m as i64 == n_sq - 1;
    let vc = spec.vertex_cols() as i64;
    let id_of = |forward: bool, c0: i64, k: i64, side: i64| -> i64 {
        // side: -1 (-v), 0 (row), 1 (+v).
        let c = if forward { c0 + k } else { c0 - k };
        let r = if forward { 1 + side } else { 1 - side };
        r * vc + c
    };
    let chosen = match placements.as_slice() {
        [one] => *one,
        [a, b] if full => {
            // Symmetric strip, full view: vertex 0 nearer the image's top-left pixel.
            let v0 = |p: (bool, i64)| {
                let (k, side) = if p.0 { (-1, -1) } else { (m as i64, 1) };
                let base = if k < 0 {
                    sub(q[0], u[0])
                } else {
                    add(q[m - 1], u[m - 1])
                };
                let vv = if k < 0 { v[0] } else { v[m - 1] };
                norm(add(base, mul(vv, side as f64)))
            };
            if v0(*a) <= v0(*b) { *a } else { *b }
        }
        _ => return Ok(None),
    };
    let (forward, c0) = chosen;
    let mut points: Vec<StripPoint> = Vec::new();
    let mut push = |id: i64, xy: P, measured: bool| {
        if let Ok(id) = u32::try_from(id) {
            points.push(StripPoint { id, xy, measured });
        }
    };
    for (k, &qk) in q.iter().enumerate() {
        push(id_of(forward, c0, k as i64, 0), qk, true);
    }
    // Border vertices: intersections of fitted edge lines (crate::strip_border).
    let row = crate::strip_border::Row {
        q: &q,
        u: &u,
        v: &v,
        column_dir: &column_dir,
        ends: [end0 == End::Tape, end1 == End::Tape],
        contrast,
        min_contrast,
    };
    for b in crate::strip_border::border_vertices(img, &row) {
        push(id_of(forward, c0, b.col, b.side), b.xy, b.measured);
    }
    points.sort_by_key(|p| p.id);
    points.dedup_by_key(|p| p.id);
    Ok(Some(StripDetection {
        spec: *spec,
        points,
    }))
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

/// Distance of `p` from the line through `c` with direction `d` (any length).
pub(crate) fn line_dist(p: P, c: P, d: P) -> f64 {
    let w = sub(p, c);
    (w[0] * d[1] - w[1] * d[0]).abs() / norm(d).max(1e-12)
}

/// Intersection of line (a1, a2) with line (b1, b2).
pub(crate) fn intersect(a1: P, a2: P, b1: P, b2: P) -> Option<P> {
    let (da, db) = (sub(a2, a1), sub(b2, b1));
    let den = da[0] * db[1] - da[1] * db[0];
    if den.abs() < 1e-9 * norm(da) * norm(db) {
        return None;
    }
    let w = sub(b1, a1);
    let t = (w[0] * db[1] - w[1] * db[0]) / den;
    Some(add(a1, mul(da, t)))
}

/// Refines a border vertex predicted at `pred`: `along` is the square vector along the border, `out` the outward
/// one. For a T-junction (`corner == false`) the two squares inside must differ and the tape beyond be uniform;
/// for an outer corner the one square inside must contrast with the tape. `None` when unverified.
fn refine_border(
    img: &GreyImage,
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
    let hw = half_window(BORDER_WINDOW_RATIO, s);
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

/// Positions where an edge crosses the segment `start + t * along` (`t` in 0.2..0.8), found on profiles along the
/// unit normal `n` as the crossing of the mean of the two sides' levels; nothing where the two sides do not differ by
/// [`TAPE_CONTRAST`] x `contrast` (no edge: e.g. a bright square on bright tape).
#[allow(clippy::too_many_arguments)]
fn edge_points(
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

/// A profile sample: its step index and (offset along the normal in pixels, grey level).
type Sample = (usize, (f64, f64));

/// Total-least-squares line through points: (centroid, unit direction); `None` for fewer than
/// [`MIN_EDGE_POINTS`].
pub(crate) fn fit_line(pts: &[P]) -> Option<(P, P)> {
    if pts.len() < MIN_EDGE_POINTS {
        return None;
    }
    let n = pts.len() as f64;
    let c = mul(pts.iter().fold([0.0, 0.0], |a, &p| add(a, p)), 1.0 / n);
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in pts {
        let d = sub(*p, c);
        sxx += d[0] * d[0];
        sxy += d[0] * d[1];
        syy += d[1] * d[1];
    }
    let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    Some((c, [theta.cos(), theta.sin()]))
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

/// The square vector across the strip at inner corner `q` (see [`detect_strip`]'s step 2): direction from edge
/// points on the column edge through `q`, length from where the two squares either side of it stop differing
/// (the tape), averaged over both sides. `None` if either is not measured.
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
