//! The detector trait ([`BoardDetector`]), its configuration and the default checkerboard detector.
//!
//! ## Pipeline
//! On an image pyramid (half resolution, then coarser levels for large squares, then full resolution; see
//! [`find_grid`]): [`crate::saddle`] (response, candidates) → [`crate::grid`] (links, growing by ids, prediction of missing
//! corners) → [`crate::refine`] (sub-pixel, window tied to the local square size) → [`crate::identify`] (board ids,
//! or nothing when ambiguous). Each stage can end the search: too few candidates, no seed with four links, no
//! component of [`DetectorConfig::min_corners`], no unique placement. Blank, noisy or natural images stop in the
//! first two stages, which is the fast "not found" path.
//!
//! ## Output
//! Corners are sorted by id (`r * cols + c`, see [`crate::board`]); a complete view has every id once. Positions are
//! pixels with `(0, 0)` the centre of the top-left pixel, x right, y down.

use crate::board::BoardSpec;
use crate::error::{Result, VisionError};
use crate::grid::{self, Grid, GridId, len2d};
use crate::identify;
use crate::image::GreyImage;
use crate::refine::{self, RefineMethod};
use crate::saddle::{self, ResponseMap};

/// Images smaller than this (pixels, either side) are searched at full resolution only.
const MIN_HALF_RES_SIDE: u32 = 64;
/// Coarser pyramid levels (1/4, 1/8, ...) are searched while they are at least this large (pixels, either side):
/// smaller levels hold too few pixels per square of any board worth finding there (a 10-square board across 128 px
/// has 13 px squares, near the saddle ring's smallest).
const MIN_COARSE_LEVEL_SIDE: u32 = 128;
/// Rounds of predicting missing corners; each round can add one ring of rows/columns. Enough for any board.
const MAX_PREDICTION_ROUNDS: usize = 64;
/// A predicted corner must be confirmed within this fraction of the local spacing of its prediction.
const PREDICTION_RADIUS_FRACTION: f64 = 0.3;
/// Half window (pixels) used to confirm a predicted corner: small, so that nothing but the nearest saddle is seen.
const CONFIRM_HALF_WINDOW_PX: f64 = 3.0;
/// The final refinement may move a corner by at most this fraction of the local spacing from its coarse position
/// (candidate peak or confirmed prediction, both within about half a pixel); a larger move means the window met
/// something else (the board's outline, an occluder), and the refinement is redone with half the window.
const MAX_REFINE_SHIFT_FRACTION: f64 = 0.05;
/// Two refined corners closer than this (pixels) are the same corner twice: the grid is not trusted.
const DUPLICATE_PX: f64 = 1.0;

/// The detector's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct DetectorConfig {
    /// A saddle peak must reach this fraction of the image's largest response. Default 0.03: a corner at a sixth of
    /// the best corner's contrast (R scales with contrast²) under uneven light still passes.
    pub relative_threshold: f32,
    /// Smallest ring contrast of a corner (grey levels). Default 12: well above the noise of the smoothed image
    /// (σ ≈ 0.3 × the pixel noise), below the contrast of a dimly lit printed board. Raised automatically to
    /// [`saddle::NOISE_CONTRAST_FACTOR`] × the image's noise level on noisy images.
    pub min_contrast: f32,
    /// Longest link between neighbouring corners (pixels), i.e. the largest square searched for. Default 200
    /// (a third of a 640-px image).
    pub max_square_px: f32,
    /// The sub-pixel refiner. Default [`RefineMethod::GradientOrthogonality`]: lower homography residuals on the real
    /// images (`tests/homography.rs`: 0.19 px against 0.20 for [`RefineMethod::SaddleFit`] and 0.21 for OpenCV),
    /// where curved, JPEG-compressed edges bias the quadratic fit; on the rendered boards of
    /// `tests/ground_truth.rs` the saddle fit is 2-3x more accurate (0.013 px against 0.03 px at 20 px squares).
    pub refine: RefineMethod,
    /// Half window of the refiner as a fraction of the shortest neighbour distance. Default 0.4: on the rendered
    /// boards the gradient refiner's RMS at 10 px squares is 0.15 / 0.074 / 0.052 px for 0.2 / 0.3 / 0.4; on the real
    /// images 0.3 and 0.4 agree with OpenCV equally (median 0.069 px).
    pub window_ratio: f64,
    /// Smallest half window (pixels). Default 2.0 (a 5x5 window, as small as gradients allow).
    pub min_half_window: f64,
    /// Largest half window (pixels). Default 8.0: beyond, curvature from lens distortion outweighs the extra pixels.
    pub max_half_window: f64,
    /// Fewest corners reported for a partial view. Default 6 (two rows of three: what a homography needs, with one
    /// spare pair).
    pub min_corners: usize,
}

impl Default for DetectorConfig {
    fn default() -> Self {
        DetectorConfig {
            relative_threshold: 0.03,
            min_contrast: 12.0,
            max_square_px: 200.0,
            refine: RefineMethod::GradientOrthogonality,
            window_ratio: 0.4,
            min_half_window: 2.0,
            max_half_window: 8.0,
            min_corners: 6,
        }
    }
}

impl DetectorConfig {
    /// Checks every field's range.
    pub fn validate(&self) -> Result<()> {
        let bad = |field, value: f64, reason| {
            Err(VisionError::InvalidConfig {
                field,
                value,
                reason,
            })
        };
        if !(self.relative_threshold >= 0.0 && self.relative_threshold < 1.0) {
            return bad(
                "relative_threshold",
                self.relative_threshold as f64,
                "must be in [0, 1)",
            );
        }
        if !(self.min_contrast >= 0.0 && self.min_contrast < 255.0) {
            return bad(
                "min_contrast",
                self.min_contrast as f64,
                "must be in [0, 255)",
            );
        }
        if !(self.max_square_px > grid::MIN_LINK_PX) || !self.max_square_px.is_finite() {
            return bad(
                "max_square_px",
                self.max_square_px as f64,
                "must be finite and above MIN_LINK_PX",
            );
        }
        if !(self.window_ratio > 0.0 && self.window_ratio <= 1.0) {
            return bad("window_ratio", self.window_ratio, "must be in (0, 1]");
        }
        if !(self.min_half_window >= 1.0
            && self.min_half_window <= self.max_half_window
            && self.max_half_window <= 64.0)
        {
            return bad(
                "min_half_window",
                self.min_half_window,
                "need 1 <= min_half_window <= max_half_window <= 64",
            );
        }
        if self.min_corners < 4 {
            return bad("min_corners", self.min_corners as f64, "must be at least 4");
        }
        Ok(())
    }
}

/// One detected corner.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Corner {
    /// Index into the board's inner-corner grid, `r * cols + c`.
    pub id: u32,
    /// Board column `c`.
    pub col: u32,
    /// Board row `r`.
    pub row: u32,
    /// Sub-pixel position `[x, y]` (pixels).
    pub xy: [f64; 2],
    /// Quality: ring contrast in grey levels (bright minus dark squares next to the corner).
    pub contrast: f32,
}

/// A detected board.
#[derive(Debug, Clone, PartialEq)]
pub struct BoardDetection {
    /// The board searched for.
    pub board: BoardSpec,
    /// The corners found, sorted by id.
    pub corners: Vec<Corner>,
}

impl BoardDetection {
    /// Whether every corner of the board was found.
    pub fn is_complete(&self) -> bool {
        self.corners.len() == self.board.len()
    }
}

/// A checkerboard detector: `Ok(None)` means no board (or no unambiguous part of one) in the image.
pub trait BoardDetector {
    /// Detects `board` in `image`.
    fn detect(&self, image: &GreyImage, board: &BoardSpec) -> Result<Option<BoardDetection>>;
}

/// The project's own detector (saddle candidates, grid growing by ids, gradient-orthogonality refinement).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CheckerboardDetector {
    /// Its settings.
    pub config: DetectorConfig,
}

impl BoardDetector for CheckerboardDetector {
    fn detect(&self, image: &GreyImage, board: &BoardSpec) -> Result<Option<BoardDetection>> {
        detect_board(image, board, &self.config)
    }
}

/// A grid found in an image before board ids are given: local ids from `(0, 0)`, refined positions.
#[derive(Debug, Clone)]
pub struct FoundGrid {
    /// Refined node positions by local id (`(0, 0)` is the grid's first node; chirality as the board's).
    pub grid: Grid,
    /// Ring contrast by local id.
    pub contrast: grid::IdMap<GridId, f32>,
    /// The smoothed image and response, for further tests on the grid.
    pub map: ResponseMap,
}

fn unit(v: [f64; 2]) -> [f32; 2] {
    let n = (v[0] * v[0] + v[1] * v[1]).sqrt().max(1e-12);
    [(v[0] / n) as f32, (v[1] / n) as f32]
}

/// Local grid axes at `id` from its neighbours.
fn axes_at(g: &Grid, id: GridId) -> Option<([f32; 2], [f32; 2])> {
    let diff = |a: GridId, b: GridId| {
        let (p, q) = (g.nodes.get(&a)?, g.nodes.get(&b)?);
        Some([p[0] - q[0], p[1] - q[1]])
    };
    let (i, j) = id;
    let ai = diff((i + 1, j), (i, j))
        .or_else(|| diff((i, j), (i - 1, j)))
        .or_else(|| diff((i + 1, j + 1), (i, j + 1)))
        .or_else(|| diff((i + 1, j - 1), (i, j - 1)))
        .or_else(|| diff((i, j + 1), (i - 1, j + 1)))
        .or_else(|| diff((i, j - 1), (i - 1, j - 1)))?;
    let aj = diff((i, j + 1), (i, j))
        .or_else(|| diff((i, j), (i, j - 1)))
        .or_else(|| diff((i + 1, j + 1), (i + 1, j)))
        .or_else(|| diff((i - 1, j + 1), (i - 1, j)))
        .or_else(|| diff((i + 1, j), (i + 1, j - 1)))
        .or_else(|| diff((i - 1, j), (i - 1, j - 1)))?;
    Some((unit(ai), unit(aj)))
}

fn half_window(cfg: &DetectorConfig, spacing: f64) -> f64 {
    (cfg.window_ratio * spacing).clamp(cfg.min_half_window, cfg.max_half_window)
}

/// Finds the largest trustworthy grid of X-junctions, at most `max_w x max_h` (either way round), with refined
/// positions; `None` if there is none of `cfg.min_corners`.
///
/// The search runs first at half resolution (a quarter of the work; enough for squares of about 12 px and more);
/// unless that finds the complete `max_w x max_h` grid, on coarser levels (1/4, 1/8, ... while at least
/// [`MIN_COARSE_LEVEL_SIDE`] px) for large, soft squares, the largest grid kept, stopping at a complete one; then
/// at full resolution. Final positions are always refined on the full-resolution image, in a window of
/// `window_ratio` x the local spacing capped at `max_half_window` x (level scale / 2) for a grid found on a coarse
/// level (OpenCV's sample upscaled x3: median 0.195 -> 0.074 px from the native corners with the cap growing).
/// Measured on OpenCV's sample (`tests/scale_blur.rs`): complete views of 26 upscaled x2 25, x3 26 (10 and 0 of 26
/// with half and full resolution only).
pub fn find_grid(
    image: &GreyImage,
    cfg: &DetectorConfig,
    max_w: u32,
    max_h: u32,
) -> Result<Option<FoundGrid>> {
    cfg.validate()?;
    let target = max_w as usize * max_h as usize;
    let mut best: Option<FoundGrid> = None;
    let mut noise = None;
    let big_enough = image.width() >= MIN_HALF_RES_SIDE && image.height() >= MIN_HALF_RES_SIDE;
    if let Some(half) = image.half().filter(|_| big_enough) {
        // The half image's noise is half the full one's (2x2 means of independent noise).
        let n = saddle::noise_level(&half);
        noise = Some(2.0 * n);
        let map = ResponseMap::compute_level(&half, 2);
        let (found, prechecked) = find_grid_on(image, map, n, cfg, max_w, max_h)?;
        best = found;
        if best.as_ref().is_some_and(|b| b.grid.nodes.len() >= target) {
            return Ok(best);
        }
        // No X-junction-like structure at all at half resolution: full resolution has none either (the fast
        // "not found" path for blank, smooth and noisy images).
        if prechecked < cfg.min_corners {
            return Ok(best);
        }
        // Coarser levels for large, soft squares (a close or upscaled board): each level's squares are half the
        // last's, until one gives the whole board.
        let mut level = half;
        let mut scale = 2usize;
        while let Some(next) = level
            .half()
            .filter(|l| l.width() >= MIN_COARSE_LEVEL_SIDE && l.height() >= MIN_COARSE_LEVEL_SIDE)
        {
            level = next;
            scale *= 2;
            let n = saddle::noise_level(&level);
            let map = ResponseMap::compute_level(&level, scale);
            let (found, _) = find_grid_on(image, map, n, cfg, max_w, max_h)?;
            if let Some(f) = found
                && best
                    .as_ref()
                    .is_none_or(|b| f.grid.nodes.len() > b.grid.nodes.len())
            {
                best = Some(f);
            }
            if best.as_ref().is_some_and(|b| b.grid.nodes.len() >= target) {
                return Ok(best);
            }
        }
    }
    let noise = noise.unwrap_or_else(|| saddle::noise_level(image));
    let (full, _) = find_grid_on(image, ResponseMap::compute(image), noise, cfg, max_w, max_h)?;
    Ok(match (best, full) {
        (Some(b), Some(f)) => Some(if f.grid.nodes.len() >= b.grid.nodes.len() {
            f
        } else {
            b
        }),
        (b, f) => f.or(b),
    })
}

/// [`find_grid`] on one response map; `noise` is the map level's noise level (grey levels). Also returns the number
/// of peaks that passed the saddle pre-check.
fn find_grid_on(
    image: &GreyImage,
    map: ResponseMap,
    noise: f32,
    cfg: &DetectorConfig,
    max_w: u32,
    max_h: u32,
) -> Result<(Option<FoundGrid>, usize)> {
    let min_contrast = cfg.min_contrast.max(saddle::NOISE_CONTRAST_FACTOR * noise);
    let (cands, prechecked) =
        saddle::find_saddles_counted(&map, cfg.relative_threshold, min_contrast);
    if cands.len() < cfg.min_corners {
        return Ok((None, prechecked));
    }
    let links = grid::link(&map, &cands, cfg.max_square_px);
    let mut used = vec![false; cands.len()];
    let mut best: Option<grid::Component> = None;
    let target = max_w as usize * max_h as usize;
    // Seeds with four links first (interior corners); then three (the rows of a two-row strip have no interior).
    let seeds = (0..cands.len())
        .filter(|&k| links.neighbours[k].len() == 4)
        .chain((0..cands.len()).filter(|&k| links.neighbours[k].len() == 3));
    for seed in seeds {
        if used[seed] {
            continue;
        }
        let Some(comp) = grid::grow(&cands, &links, seed) else {
            continue;
        };
        for &k in comp.ids.values() {
            used[k] = true;
        }
        if comp.conflict || comp.ids.len() < cfg.min_corners.min(4) {
            continue;
        }
        if best.as_ref().is_none_or(|b| comp.ids.len() > b.ids.len()) {
            let done = comp.ids.len() >= target;
            best = Some(comp);
            if done {
                break;
            }
        }
    }
    let Some(comp) = best else {
        return Ok((None, prechecked));
    };
    let mut g = Grid::default();
    let mut contrast = grid::IdMap::default();
    for (&id, &k) in &comp.ids {
        g.nodes.insert(id, [cands[k].x as f64, cands[k].y as f64]);
        contrast.insert(id, cands[k].contrast);
    }
    g.drop_inconsistent();
    let (long, short) = (max_w.max(max_h) as i32, max_w.min(max_h) as i32);
    if !g.trim_to(long, short) {
        return Ok((None, prechecked));
    }
    // Predict and confirm missing corners, holes first and then outwards, within the board's extent.
    for _ in 0..MAX_PREDICTION_ROUNDS {
        let Some((i0, j0, i1, j1)) = g.bounds() else {
            break;
        };
        let (w, h) = (i1 - i0 + 1, j1 - j0 + 1);
        let grow_i = |nw: i32| nw <= long && (nw <= short || h <= short);
        let grow_j = |nh: i32| nh <= long && (nh <= short || w <= short);
        let (ri0, ri1) = (
            if grow_i(w + 1) { i0 - 1 } else { i0 },
            if grow_i(w + 1) { i1 + 1 } else { i1 },
        );
        let (rj0, rj1) = (
            if grow_j(h + 1) { j0 - 1 } else { j0 },
            if grow_j(h + 1) { j1 + 1 } else { j1 },
        );
        let mut added = Vec::new();
        for j in rj0..=rj1 {
            for i in ri0..=ri1 {
                if g.nodes.contains_key(&(i, j)) {
                    continue;
                }
                let Some(pred) = g.predict((i, j)) else {
                    continue;
                };
                if !image.contains(pred[0] as f32, pred[1] as f32, 2.0) {
                    continue;
                }
                if let Some((p, c)) = confirm_predicted(image, &map, &g, (i, j), pred, cfg) {
                    added.push(((i, j), p, c));
                }
            }
        }
        // Growing outwards may only add rows or columns while the board can still hold them.
        let mut any = false;
        for (id, p, c) in added {
            let mut trial = g.clone();
            trial.nodes.insert(id, p);
            if let Some((a0, b0, a1, b1)) = trial.bounds() {
                let (tw, th) = (a1 - a0 + 1, b1 - b0 + 1);
                if tw.max(th) > long || tw.min(th) > short {
                    continue;
                }
            }
            g.nodes.insert(id, p);
            contrast.insert(id, c);
            any = true;
        }
        if !any {
            break;
        }
    }
    g.drop_inconsistent();
    // Sub-pixel refinement with a window tied to the local square size. A grid found on a level coarser than
    // half resolution has squares too large (or too soft) for the finer levels: its largest window grows with the
    // level's scale.
    let level_max = cfg.max_half_window * (map.scale as f64 / 2.0).max(1.0);
    let mut refined = Grid::default();
    for (&id, p) in &g.nodes {
        let spacing = g
            .min_spacing(id)
            .unwrap_or(cfg.min_half_window / cfg.window_ratio);
        let mut half = (cfg.window_ratio * spacing).clamp(cfg.min_half_window, level_max);
        let max_shift = (MAX_REFINE_SHIFT_FRACTION * spacing).max(1.0);
        loop {
            let r = refine::refine(image, p[0], p[1], half, cfg.refine);
            if let Some(r) = r.filter(|r| len2d(r.x - p[0], r.y - p[1]) <= max_shift) {
                refined.nodes.insert(id, [r.x, r.y]);
                break;
            }
            if half <= cfg.min_half_window {
                break;
            }
            half = (0.5 * half).max(cfg.min_half_window);
        }
    }
    // The refined corner must still look like an X-junction along the grid's axes (an occluder's edge or corner
    // inside the window pulls the refinement off the junction).
    let ids: Vec<GridId> = refined.nodes.keys().copied().collect();
    let mut off = Vec::new();
    for id in ids {
        let (Some(p), Some((ai, aj)), Some(sp)) = (
            refined.nodes.get(&id),
            axes_at(&refined, id),
            refined.min_spacing(id),
        ) else {
            continue;
        };
        if grid::confirm_saddle(&map, *p, ai, aj, sp).is_none_or(|c| c < 0.5 * min_contrast) {
            off.push(id);
        }
    }
    for id in off {
        refined.nodes.remove(&id);
    }
    verify_nodes(&map, &mut refined, &contrast);
    refined.drop_misfits();
    // Duplicates mean the grid folded onto itself.
    let pts: Vec<[f64; 2]> = refined.nodes.values().copied().collect();
    for (k, a) in pts.iter().enumerate() {
        for b in &pts[k + 1..] {
            if len2d(a[0] - b[0], a[1] - b[1]) < DUPLICATE_PX {
                return Ok((None, prechecked));
            }
        }
    }
    if refined.nodes.len() < cfg.min_corners {
        return Ok((None, prechecked));
    }
    // Shift local ids to start at (0, 0).
    let Some((i0, j0, _, _)) = refined.bounds() else {
        return Ok((None, prechecked));
    };
    let grid = Grid {
        nodes: refined
            .nodes
            .iter()
            .map(|(&(i, j), &p)| ((i - i0, j - j0), p))
            .collect(),
    };
    let contrast = grid
        .nodes
        .keys()
        .map(|&(i, j)| {
            (
                (i, j),
                contrast.get(&(i + i0, j + j0)).copied().unwrap_or(0.0),
            )
        })
        .collect();
    Ok((
        Some(FoundGrid {
            grid,
            contrast,
            map,
        }),
        prechecked,
    ))
}

/// Fraction of a local spacing by which the fourth corner of a grid cell may miss the parallelogram of the other
/// three (perspective and barrel distortion over one cell stay well below; a node on a neighbouring corner misses by
/// about one spacing).
const MAX_PARALLELOGRAM_FRACTION: f64 = 0.3;

/// Drops, until none is left, every node that is not joined to each present 4-neighbour by a single edge, or that
/// breaks the parallelogram of a complete cell. A node on the wrong corner fails both; a dropped corner costs little,
/// a wrong id a calibration.
fn verify_nodes(map: &ResponseMap, g: &mut Grid, contrast: &grid::IdMap<GridId, f32>) {
    loop {
        let mut bad = Vec::new();
        for (&(i, j), p) in &g.nodes {
            let c0 = contrast.get(&(i, j)).copied().unwrap_or(0.0);
            let pf = [p[0] as f32, p[1] as f32];
            let mut ok = true;
            for (di, dj) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
                if let Some(q) = g.nodes.get(&(i + di, j + dj)) {
                    let c1 = contrast.get(&(i + di, j + dj)).copied().unwrap_or(0.0);
                    let step = grid::EDGE_CONTRAST_FRACTION * c0.min(c1);
                    if grid::edge_between(map, pf, [q[0] as f32, q[1] as f32], step).is_none() {
                        ok = false;
                    }
                }
            }
            for (di, dj) in [(1, 1), (1, -1), (-1, 1), (-1, -1)] {
                if let (Some(a), Some(b), Some(d)) = (
                    g.nodes.get(&(i + di, j)),
                    g.nodes.get(&(i, j + dj)),
                    g.nodes.get(&(i + di, j + dj)),
                ) {
                    let pred = [a[0] + b[0] - p[0], a[1] + b[1] - p[1]];
                    let spacing =
                        0.5 * (len2d(a[0] - p[0], a[1] - p[1]) + len2d(b[0] - p[0], b[1] - p[1]));
                    if len2d(pred[0] - d[0], pred[1] - d[1]) > MAX_PARALLELOGRAM_FRACTION * spacing
                    {
                        ok = false;
                    }
                }
            }
            if !ok {
                bad.push((i, j));
            }
        }
        if bad.is_empty() {
            return;
        }
        for id in bad {
            g.nodes.remove(&id);
        }
    }
}

/// Confirms a predicted corner: refined near the prediction, an X-junction along the grid's axes, and joined to a
/// present neighbour by one edge.
fn confirm_predicted(
    image: &GreyImage,
    map: &ResponseMap,
    g: &Grid,
    id: GridId,
    pred: [f64; 2],
    cfg: &DetectorConfig,
) -> Option<([f64; 2], f32)> {
    let (i, j) = id;
    let neighbour = [(1, 0), (-1, 0), (0, 1), (0, -1)]
        .iter()
        .find_map(|(di, dj)| {
            g.nodes
                .get(&(i + di, j + dj))
                .map(|p| ((i + di, j + dj), *p))
        })?;
    let spacing = g.local_spacing(neighbour.0)?;
    let (ai, aj) = axes_at(g, neighbour.0)?;
    // A small window locks onto the nearest saddle; the final pass uses the full one. On a coarser level the
    // window grows with the level's scale: the corners found there are as soft, in full-resolution pixels.
    let half = half_window(cfg, spacing).min(CONFIRM_HALF_WINDOW_PX * map.scale as f64);
    let r = refine::refine(image, pred[0], pred[1], half, cfg.refine)?;
    let p = [r.x, r.y];
    if len2d(p[0] - pred[0], p[1] - pred[1]) > PREDICTION_RADIUS_FRACTION * spacing {
        return None;
    }
    let c = grid::confirm_saddle(map, p, ai, aj, spacing)?;
    if c < cfg.min_contrast {
        return None;
    }
    let step = grid::EDGE_CONTRAST_FRACTION * c;
    grid::edge_between(
        map,
        [p[0] as f32, p[1] as f32],
        [neighbour.1[0] as f32, neighbour.1[1] as f32],
        step,
    )?;
    Some((p, c))
}

/// Detects `board` in `image`: the corners it can identify, each with its id, or `None` (no board, or only an
/// ambiguous part of one). Errors only for an invalid board or configuration.
pub fn detect_board(
    image: &GreyImage,
    board: &BoardSpec,
    cfg: &DetectorConfig,
) -> Result<Option<BoardDetection>> {
    board.validate()?;
    let Some(found) = find_grid(image, cfg, board.cols, board.rows)? else {
        return Ok(None);
    };
    let g = &found.grid;
    let Some(first) = identify::first_square_colour(&found.map, g) else {
        return Ok(None);
    };
    let (w, h) = (image.width() as usize, image.height() as usize);
    let sides = [(-1, 0), (1, 0), (0, -1), (0, 1)]
        .map(|d| (d, identify::side_evidence(&found.map, g, d, w, h)));
    let mut places = identify::placements(board, g, first, &sides);
    let complete = g.nodes.len() == board.len();
    if places.len() > 1 && complete && board.colour_symmetric_180() {
        // Documented choice for colour-symmetric boards: corner 0 nearest the image's top-left.
        let corner0 = |p: &identify::Placement| {
            g.nodes
                .iter()
                .find(|(id, _)| p.map(id.0 as i64, id.1 as i64) == (0, 0))
                .map(|(_, q)| q[0] * q[0] + q[1] * q[1])
                .unwrap_or(f64::INFINITY)
        };
        places.sort_by(|a, b| corner0(a).total_cmp(&corner0(b)));
        places.truncate(1);
    }
    if places.len() != 1 {
        return Ok(None);
    }
    let place = places[0];
    let mut corners: Vec<Corner> = g
        .nodes
        .iter()
        .map(|(&(a, b), p)| {
            let (c, r) = place.map(a as i64, b as i64);
            Corner {
                id: board.id(c as u32, r as u32),
                col: c as u32,
                row: r as u32,
                xy: *p,
                contrast: found.contrast.get(&(a, b)).copied().unwrap_or(0.0),
            }
        })
        .collect();
    corners.sort_by_key(|c| c.id);
    Ok(Some(BoardDetection {
        board: *board,
        corners,
    }))
}
