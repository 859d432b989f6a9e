//! The outlier rule: corners and views flagged by k-sigma on robust statistics.
//!
//! # Rule
//! With the residuals `eᵢ = π(…) − qᵢ` of the corners in use:
//! - **corners:** `σ_r = 1.4826 · MAD` of all their x and y components together (the median absolute deviation
//!   from the median, scaled to estimate σ for Gaussian noise: `lusar_geometry::stats::mad`); a corner is an outlier
//!   when `|eᵢ| > k_c σ_r`;
//! - **views:** with each view's RMS `ρ_v` over its corners in use, a view is an outlier when
//!   `ρ_v > median(ρ) + k_v · MAD(ρ)` (one-sided: a view that fits better than the others is not suspicious).
//!
//! Corners are flagged first; the view RMS values are computed over the corners that are not flagged, so that one
//! bad corner does not cost its whole view. Both robust σ's are floored at `MIN_ROBUST_SIGMA_PX` (0.01 px).
//!
//! The calibration drops what is flagged, re-solves from the current values, and repeats up to
//! `OutlierOptions::max_rounds` times or until nothing is flagged; each drop is recorded with its reason
//! ([`Dropped`]).

use lusar_geometry::stats::{mad, median};

use crate::error::{CameraError, Result};

/// Floor of the robust standard deviations of the rule (px). Without it, residuals at round-off level (exact
/// synthetic corners) or a set of near-identical view RMS values would make any difference an "outlier"; no corner
/// detector localises to better than ~0.01 px, so differences below `k ×` this are not evidence of anything.
pub(crate) const MIN_ROBUST_SIGMA_PX: f64 = 0.01;

/// Why something was dropped.
#[derive(Debug, Clone, PartialEq)]
pub enum DropReason {
    /// A corner whose residual exceeded the corner threshold.
    CornerOutlier {
        /// Its residual `|e|` (px).
        residual_px: f64,
        /// The threshold `k_c σ_r` (px).
        threshold_px: f64,
    },
    /// A view whose RMS exceeded the view threshold.
    ViewOutlier {
        /// Its RMS (px).
        rms_px: f64,
        /// The threshold `median + k_v MAD` (px).
        threshold_px: f64,
    },
}

/// A record of one dropped corner or view.
#[derive(Debug, Clone, PartialEq)]
pub struct Dropped {
    /// The view's name.
    pub view: String,
    /// The corner's id (`None` when the whole view was dropped).
    pub point_id: Option<u32>,
    /// The outlier round (1-based) that dropped it.
    pub round: usize,
    /// Why.
    pub reason: DropReason,
}

/// What one application of the rule flags.
#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) struct Flags {
    /// `(view, point)` indices of flagged corners, with residual and threshold.
    pub corners: Vec<(usize, usize, f64, f64)>,
    /// Indices of flagged views, with RMS and threshold.
    pub views: Vec<(usize, f64, f64)>,
}

/// Applies the rule (module documentation) to `residuals[view][point]` (norms, px) restricted to `active` corners of
/// `view_active` views.
pub(crate) fn flag_outliers(
    residuals: &[Vec<[f64; 2]>],
    active: &[Vec<bool>],
    view_active: &[bool],
    corner_k: f64,
    view_k: f64,
) -> Result<Flags> {
    let stat = |e: lusar_geometry::GeometryError| CameraError::Solver {
        context: "outlier statistics".into(),
        source: e,
    };
    let mut components = Vec::new();
    for (v, (res, act)) in residuals.iter().zip(active).enumerate() {
        if view_active[v] {
            for (e, _) in res.iter().zip(act).filter(|(_, a)| **a) {
                components.extend_from_slice(e);
            }
        }
    }
    let mut flags = Flags::default();
    if components.is_empty() {
        return Ok(flags);
    }
    let threshold = corner_k * mad(&components).map_err(stat)?.max(MIN_ROBUST_SIGMA_PX);
    let mut view_rms = Vec::new();
    for (v, (res, act)) in residuals.iter().zip(active).enumerate() {
        if !view_active[v] {
            continue;
        }
        let (mut s, mut n) = (0.0, 0usize);
        for (p, (e, &a)) in res.iter().zip(act).enumerate() {
            if !a {
                continue;
            }
            let norm = e[0].hypot(e[1]);
            if norm > threshold {
                flags.corners.push((v, p, norm, threshold));
            } else {
                s += norm * norm;
                n += 1;
            }
        }
        view_rms.push((
            v,
            if n > 0 {
                (s / n as f64).sqrt()
            } else {
                f64::INFINITY
            },
        ));
    }
    let values: Vec<f64> = view_rms.iter().map(|x| x.1.min(f64::MAX)).collect();
    let vt = median(&values).map_err(stat)?
        + view_k * mad(&values).map_err(stat)?.max(MIN_ROBUST_SIGMA_PX);
    for &(v, rms) in &view_rms {
        if rms > vt {
            flags.views.push((v, rms, vt));
        }
    }
    // A corner of a dropped view is recorded with the view, not on its own.
    flags
        .corners
        .retain(|c| !flags.views.iter().any(|v| v.0 == c.0));
    Ok(flags)
}
