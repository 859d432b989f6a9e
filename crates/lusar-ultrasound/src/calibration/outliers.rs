//! Iterative outlier rejection for the calibration.
//!
//! Solve, compute each point's PRE3D, drop the points farther than `k` robust standard deviations above the median
//! (the robust σ is the scaled median absolute deviation, [`lusar_geometry::stats::mad`]), and solve again, until no
//! point is dropped or [`MAX_REJECTION_ROUNDS`] is reached. A wrong segmentation (an echo labelled as the wrong wire)
//! puts a point centimetres off; this removes it without trimming the honest tail of the error distribution.

use lusar_geometry::stats::{mad, median};

use super::{UsCalibration, WirePoint, reprojection_errors_3d};
use crate::error::{Result, UltrasoundError};

/// Rounds of rejection: each round can only remove points, and two or three settle real data.
pub(crate) const MAX_REJECTION_ROUNDS: usize = 10;

/// The default `k`: 3 robust σ keeps 99.7 % of Gaussian errors.
pub const DEFAULT_REJECTION_K: f64 = 3.0;

/// The result of a calibration with outlier rejection.
#[derive(Debug, Clone, PartialEq)]
pub struct RobustCalibration {
    /// The calibration on the kept points.
    pub calibration: UsCalibration,
    /// `kept[i]` says whether point `i` of the input was used.
    pub kept: Vec<bool>,
    /// Rounds run.
    pub rounds: usize,
}

/// Runs `solve` with iterative k-sigma rejection of PRE3D outliers.
pub fn solve_with_rejection<F>(points: &[WirePoint], k: f64, solve: F) -> Result<RobustCalibration>
where
    F: Fn(&[WirePoint]) -> Result<UsCalibration>,
{
    if !(k.is_finite() && k > 0.0) {
        return Err(UltrasoundError::Calibration(format!(
            "rejection k must be positive, got {k}"
        )));
    }
    let mut kept = vec![true; points.len()];
    for round in 1..=MAX_REJECTION_ROUNDS {
        let used: Vec<WirePoint> = points
            .iter()
            .zip(&kept)
            .filter(|(_, k)| **k)
            .map(|(p, _)| p.clone())
            .collect();
        let calibration = solve(&used)?;
        let errors = reprojection_errors_3d(&calibration, points);
        let kept_errors: Vec<f64> = errors
            .iter()
            .zip(&kept)
            .filter(|(_, k)| **k)
            .map(|(e, _)| *e)
            .collect();
        let limit = median(&kept_errors)? + k * mad(&kept_errors)?;
        let next: Vec<bool> = kept
            .iter()
            .zip(&errors)
            .map(|(k, e)| *k && *e <= limit)
            .collect();
        if next == kept || round == MAX_REJECTION_ROUNDS {
            // `calibration` was solved on exactly the points marked in `kept`.
            return Ok(RobustCalibration {
                calibration,
                kept,
                rounds: round,
            });
        }
        kept = next;
    }
    Err(UltrasoundError::Calibration(
        "outlier rejection ran no round".into(),
    ))
}
