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
//! - Partial views need at least [`StripConfig::min_inner_corners`] (3) inner corners and one visible end of the
//!   strip (with tape beyond);
//!   a partial view of a 180°-symmetric strip (6x2) gives nothing.
//! - A partial view of the *other* strip (a 6x2 end seen while searching a 7x2) cannot be told apart from this one;
//!   full views of the wrong length give nothing, and so does a 7x2 cut by the image edge searched as a 6x2
//!   (`cut_longer_strip_is_not_a_shorter_one`: an end is taken as tape only where the tape is seen).
//! - A colour-inverted 7x2 is indistinguishable from the 7x2 turned by 180°: [`StripSpec::first_square`] must be
//!   right.
//! - On the 40 rendered random views of `tests/strip_render.rs` (`random_partial_never_wrong`), 36 give ids and 4
//!   give nothing: all four are partial views of the 6x2 (above).
//! - [`detect_strip_in`] sees only its region: a strip cut by the region's edge is a partial view.
//! - Up to four candidate saddle rows are examined (complete ones first, then the longest): with two strips
//!   and a cluttered scene in view the strip's own row may be beyond them (the caller paints found strips out and
//!   searches again, as `lusar-tracking`'s `detect_marker` does).
//! - A strongly foreshortened face (across length under half the along length, e.g. the probe's tilted face seen
//!   obliquely) gets no measured across vector (`MAX_V_RATIO`) and then no border vertices, or is not found;
//!   dim strips (contrast under [`StripConfig::border_contrast_ratio`] (2) times `min_contrast`) give their inner
//!   corners only.
//!
//! ## Method
//! 1. (`row`) Saddle candidates ([`crate::saddle`]; at half resolution, and at full resolution only when that
//!    finds no complete row, near the half resolution's X-junction-like peaks), linked into collinear runs of evenly
//!    spaced saddles joined by one edge each (`crate::grid::edge_between`); every maximal run not longer than the
//!    strip's row is a candidate, complete ones first, and steps 2-4 run on each in turn until one gives ids.
//! 2. (`measure`) Inner corners are refined by [`crate::refine`] (half window [`StripConfig::window_ratio`]
//!    (0.4) x the spacing, then again with that ratio of the smaller of the along and across square sides once the
//!    across vector is measured: on a foreshortened face the first window reaches the tape, which took the inner
//!    corners of the virtual lab's narrow views from 0.117 to 0.077 px RMS; where the across vector cannot be
//!    measured, the smallest window, see `measure`). Local square vectors `u` (along the row, from the spacing) and `v` (across: the direction of the edge between
//!    the two squares at each inner corner, fitted to edge points; its length where that edge ends at the tape on
//!    either side; then corrected by a first refinement of the long-border vertices). A saddle missed at an end of
//!    the row (the pattern visibly continues) is predicted and refined; one missed inside it is bridged.
//! 3. (`identify`) Square colours at `q ± u/2 ± v/2` must alternate as a checkerboard. Each end of the row is classified by the
//!    samples one square further out (or, where those leave the image, a quarter square past the end's edge):
//!    uniform and contrasting with a square = the board ends there (tape), opposite
//!    colours = the pattern continues, anything else (or out of the image) = unknown.
//! 4. (`identify`) Identification: every placement of the observed run on the model (two directions x offsets) consistent with
//!    the colours and the end evidence; exactly one gives ids. A full view of a 180°-symmetric strip (`squares_long`
//!    even: the 6x2) has two; then, as [`crate::board`] does for symmetric boards, vertex 0 is the one nearer the
//!    image's top-left pixel (a documented convention, full views only). Partial views of symmetric strips give
//!    nothing.
//! 5. (`border`) Border vertices: each is the intersection of two lines fitted to sub-pixel edge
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
//!    other columns' across lengths and slants (leave-one-out trend, 10 %). Strips dimmer than
//!    [`StripConfig::border_contrast_ratio`] times `min_contrast` get no border vertices (their light squares and
//!    tape sink into the noise).
//!    On the virtual lab's probe views (`lusar-sim`'s `tests/probe_frames.rs`, narrow / wide rig) this gives
//!    681 / 816 border vertices at 0.14 / 0.10 px RMS (worst 0.95 / 0.53 px), against 232 / 605 at 0.18 / 0.07 px for
//!    the previous refine-then-validate method.

//!
//! ## Files
//! `spec` (the model and the output types), `config` (settings), `row` (step 1), `measure` (step 2),
//! `identify` (steps 3-4), `border` (steps 5-6); `edges` (disc means, edge points) and `plane` (2-D
//! vectors and lines) serve them.

mod border;
mod config;
mod edges;
mod identify;
mod measure;
mod plane;
mod row;
mod spec;

pub use config::StripConfig;
pub use spec::{StripDetection, StripPoint, StripSpec};

use crate::error::{Result, VisionError};
use crate::image::{GreyImage, Roi};
use crate::saddle;

/// Images smaller than this (either side) are searched at full resolution only.
const MIN_HALF_SIDE: u32 = 64;

/// Detects and identifies a strip marker; `Ok(None)` when there is none or its ids are ambiguous.
///
/// The search runs at half resolution first; only if that finds no complete inner row does it run at full
/// resolution, and then only within [`StripConfig::full_res_margin_px`] of the X-junction-like structure the half
/// resolution saw (none: no strip). For video, [`detect_strip_in`] restricts the whole search to a predicted region.
/// Errors: an invalid `spec` or `cfg` ([`StripSpec::validate`], [`StripConfig::validate`]).
pub fn detect_strip(
    img: &GreyImage,
    spec: &StripSpec,
    cfg: &StripConfig,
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
    // The first candidate row that measures and identifies (see `row`).
    let Some((row, placement)) = row::inner_rows(img, half.as_ref(), n_sq, min_contrast, cfg)
        .into_iter()
        .find_map(|coarse| {
            let row = measure::measure_row(img, cfg, n_sq, min_contrast, coarse)?;
            let placement = identify::place(img, spec, &row)?;
            Some((row, placement))
        })
    else {
        return Ok(None);
    };
    let vc = spec.vertex_cols() as i64;
    let mut points: Vec<StripPoint> = Vec::new();
    let mut push = |id: i64, xy: plane::P, measured: bool| {
        if let Ok(id) = u32::try_from(id) {
            points.push(StripPoint { id, xy, measured });
        }
    };
    for (k, &qk) in row.q.iter().enumerate() {
        push(placement.id(vc, k as i64, 0), qk, true);
    }
    // Border vertices: intersections of fitted edge lines.
    let border_row = border::Row {
        q: &row.q,
        u: &row.u,
        v: &row.v,
        column_dir: &row.column_dir,
        ends: placement.tape,
        contrast: row.contrast,
        min_contrast,
        contrast_ratio: cfg.border_contrast_ratio,
    };
    for b in border::border_vertices(img, &border_row) {
        push(placement.id(vc, b.col, b.side), b.xy, b.measured);
    }
    points.sort_by_key(|p| p.id);
    points.dedup_by_key(|p| p.id);
    Ok(Some(StripDetection {
        spec: *spec,
        points,
    }))
}

/// As [`detect_strip`], searching only the pixels of `roi` (e.g. around the pose predicted from the previous
/// frame): the strip, with a margin of about a square, must lie inside it, and what lies outside counts as unseen.
/// Points are in the whole image's pixels. Errors as [`detect_strip`], and [`VisionError::EmptyRoi`] if `roi` has
/// no pixel in the image.
pub fn detect_strip_in(
    img: &GreyImage,
    spec: &StripSpec,
    cfg: &StripConfig,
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
