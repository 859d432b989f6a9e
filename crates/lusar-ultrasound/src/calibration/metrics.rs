//! Calibration metrics.

use super::{UsCalibration, WirePoint};
use crate::error::{Result, UltrasoundError};

/// PLUS's 3D reprojection error (PRE3D) of each point: `|calibration(image_px) - probe_mm|` (mm).
pub fn reprojection_errors_3d(calibration: &UsCalibration, points: &[WirePoint]) -> Vec<f64> {
    points
        .iter()
        .map(|p| (calibration.map_pixel(&p.image_px) - p.probe_mm).norm())
        .collect()
}

/// The mean of the lowest `keep` fraction (`0 < keep ≤ 1`) of the values: PLUS reports PRE3D with `keep = 0.95`.
/// PLUS keeps `floor(keep · n)` values (at least one).
pub fn trimmed_mean(values: &[f64], keep: f64) -> Result<f64> {
    if values.is_empty() || !(keep > 0.0 && keep <= 1.0) {
        return Err(UltrasoundError::Calibration(format!(
            "trimmed mean of {} values keeping {keep}",
            values.len()
        )));
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let k = ((keep * v.len() as f64).floor() as usize).max(1);
    Ok(v[..k].iter().sum::<f64>() / k as f64)
}
