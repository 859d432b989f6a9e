//! The strip detector's settings ([`StripConfig`]): the saddle search, the sub-pixel windows and the contrast
//! needed for border vertices. Every field is used by [`super::detect_strip`]; each default says where it comes
//! from.

use crate::detector::DetectorConfig;
use crate::error::{Result, VisionError};
use crate::refine::RefineMethod;

use super::row::MIN_LINK_PX;

/// Fewest inner corners any configuration may accept: a row of one corner has no square vector (the spacing to a
/// neighbour), and the colour parity needs two corners that agree.
const MIN_INNER_CORNERS_FLOOR: usize = 2;
/// Largest half window (pixels) a configuration may ask for: far beyond any strip square of a real camera.
const MAX_HALF_WINDOW_LIMIT: f64 = 64.0;

/// Settings of [`super::detect_strip`].
///
/// [`StripConfig::default`] gives the values documented on each field. [`StripConfig::from`] a
/// [`DetectorConfig`] takes the fields the two detectors share (saddle search, refiner and its window) from the
/// board detector's settings and the strip's own fields from the defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct StripConfig {
    /// A saddle peak must reach this fraction of the image's largest response. Default 0.03, as
    /// [`DetectorConfig::relative_threshold`]: a corner at a sixth of the best corner's contrast (the response
    /// scales with contrast²) under uneven light still passes.
    pub relative_threshold: f32,
    /// Smallest ring contrast of an inner corner (grey levels). Default 12, as [`DetectorConfig::min_contrast`]
    /// (well above the smoothed image's noise, below a dimly lit print). Raised automatically to
    /// [`crate::saddle::NOISE_CONTRAST_FACTOR`] × the image's noise level; the half-resolution search uses half of
    /// it (its smoothing lowers the contrast). A row whose colour samples differ by less is not a strip.
    pub min_contrast: f32,
    /// Longest link between neighbouring inner corners (pixels): the largest square searched for. Default 200, as
    /// [`DetectorConfig::max_square_px`] (a third of a 640-px image; the probe's squares are 10-20 px in the
    /// rendered views).
    pub max_square_px: f32,
    /// The sub-pixel refiner of the inner corners. Default [`RefineMethod::GradientOrthogonality`], as
    /// [`DetectorConfig::refine`] (lower homography residuals on real images, see `tests/homography.rs`). Border
    /// vertices are intersections of fitted edge lines, not refined corners (see [`crate::strip`], step 5).
    pub refine: RefineMethod,
    /// Half window of the inner-corner refinement as a fraction of the square: first of the spacing along the
    /// row, then of the smaller of the along and across square sides once the across vector is measured. Default
    /// 0.4, as [`DetectorConfig::window_ratio`] (rendered boards at 10 px squares: 0.15 / 0.074 / 0.052 px RMS for
    /// 0.2 / 0.3 / 0.4); the second pass took the virtual lab's narrow views from 0.117 to 0.077 px RMS.
    pub window_ratio: f64,
    /// Half window of the check refinement at a long-border vertex (which corrects the across vector before the
    /// border lines are fitted), as a fraction of the shorter square side. Default 0.33 (geometry: a third of a
    /// square reaches no other vertex).
    pub border_window_ratio: f64,
    /// Smallest half window (pixels). Default 2.0, as [`DetectorConfig::min_half_window`] (a 5x5 window, as
    /// small as gradients allow).
    pub min_half_window: f64,
    /// Largest half window (pixels). Default 8.0, as [`DetectorConfig::max_half_window`] (beyond, curvature from
    /// lens distortion outweighs the extra pixels).
    pub max_half_window: f64,
    /// Fewest inner corners the saddle search must find in a row (before a corner missed at an end is predicted):
    /// a partial view needs this many, with one end of the strip in view. Default 3: fewer give no reliable square
    /// vector or colour parity (an end corner's square vector comes from one neighbour only). At least 2 (one
    /// corner has no square vector).
    pub min_inner_corners: usize,
    /// When the half-resolution search finds no complete row, the full-resolution search covers the half
    /// resolution's pre-checked saddle peaks with this margin (pixels). Default 40 (geometry: a strip's inner
    /// corners are 10-20 px apart and the half resolution's pre-check passes on most of them, so every missed one
    /// lies within two squares of a seen one).
    pub full_res_margin_px: f32,
    /// Border vertices are measured only on strips whose square contrast is at least this many times the smallest
    /// contrast in use (`min_contrast`, raised with the noise). Default 2.0 (measured: on the virtual lab's faces
    /// turned from the light, 20-25 grey levels against 12, the light squares' and the tape's steps sink into the
    /// noise and the fitted lines put vertices up to 3.6 px off). Dimmer strips give their inner corners only.
    pub border_contrast_ratio: f32,
}

impl Default for StripConfig {
    fn default() -> Self {
        StripConfig {
            relative_threshold: 0.03,
            min_contrast: 12.0,
            max_square_px: 200.0,
            refine: RefineMethod::GradientOrthogonality,
            window_ratio: 0.4,
            border_window_ratio: 0.33,
            min_half_window: 2.0,
            max_half_window: 8.0,
            min_inner_corners: 3,
            full_res_margin_px: 40.0,
            border_contrast_ratio: 2.0,
        }
    }
}

impl From<&DetectorConfig> for StripConfig {
    /// The shared fields (`relative_threshold`, `min_contrast`, `max_square_px`, `refine`, `window_ratio`,
    /// `min_half_window`, `max_half_window`) from `cfg`, the strip's own from [`StripConfig::default`].
    fn from(cfg: &DetectorConfig) -> Self {
        StripConfig {
            relative_threshold: cfg.relative_threshold,
            min_contrast: cfg.min_contrast,
            max_square_px: cfg.max_square_px,
            refine: cfg.refine,
            window_ratio: cfg.window_ratio,
            min_half_window: cfg.min_half_window,
            max_half_window: cfg.max_half_window,
            ..StripConfig::default()
        }
    }
}

impl StripConfig {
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
                f64::from(self.relative_threshold),
                "must be in [0, 1)",
            );
        }
        if !(self.min_contrast >= 0.0 && self.min_contrast < 255.0) {
            return bad(
                "min_contrast",
                f64::from(self.min_contrast),
                "must be in [0, 255)",
            );
        }
        if !(self.max_square_px > MIN_LINK_PX) || !self.max_square_px.is_finite() {
            return bad(
                "max_square_px",
                f64::from(self.max_square_px),
                "must be finite and above the shortest link (3.5 px)",
            );
        }
        if !(self.window_ratio > 0.0 && self.window_ratio <= 1.0) {
            return bad("window_ratio", self.window_ratio, "must be in (0, 1]");
        }
        if !(self.border_window_ratio > 0.0 && self.border_window_ratio <= 1.0) {
            return bad(
                "border_window_ratio",
                self.border_window_ratio,
                "must be in (0, 1]",
            );
        }
        if !(self.min_half_window >= 1.0
            && self.min_half_window <= self.max_half_window
            && self.max_half_window <= MAX_HALF_WINDOW_LIMIT)
        {
            return bad(
                "min_half_window",
                self.min_half_window,
                "need 1 <= min_half_window <= max_half_window <= 64",
            );
        }
        if self.min_inner_corners < MIN_INNER_CORNERS_FLOOR {
            return bad(
                "min_inner_corners",
                self.min_inner_corners as f64,
                "must be at least 2",
            );
        }
        if !(self.full_res_margin_px >= 0.0 && self.full_res_margin_px.is_finite()) {
            return bad(
                "full_res_margin_px",
                f64::from(self.full_res_margin_px),
                "must be finite and not negative",
            );
        }
        if !(self.border_contrast_ratio >= 0.0 && self.border_contrast_ratio.is_finite()) {
            return bad(
                "border_contrast_ratio",
                f64::from(self.border_contrast_ratio),
                "must be finite and not negative",
            );
        }
        Ok(())
    }

    /// The refiner's half window (pixels) for a square of `side` pixels: `ratio × side`, clamped to
    /// `[min_half_window, max_half_window]`.
    pub(crate) fn half_window(&self, ratio: f64, side: f64) -> f64 {
        (ratio * side).clamp(self.min_half_window, self.max_half_window)
    }
}
