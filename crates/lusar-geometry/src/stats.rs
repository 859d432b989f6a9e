//! The paper's statistics (accuracy, precision, RMS, mean ± sd over groups) and robust statistics.
//!
//! # Definitions (as in the paper's point-reconstruction experiment)
//! For estimates `x_1 … x_n` of one true point `x*` (mm):
//! - **accuracy** = `|x̄ - x*|`, the distance of the mean estimate from the truth;
//! - **precision** = `(1/n) Σ |x_i - x̄|`, the mean distance of the estimates from their centroid.
//!
//! Standard deviations are sample standard deviations (divisor `n - 1`). [`mad`] is the median absolute deviation
//! scaled by 1.4826 so that it estimates σ for Gaussian data (the consistency constant `1 / Φ⁻¹(3/4)`).

use nalgebra::{Point3, Vector3};

use crate::error::{GeometryError, Result};

/// `1 / Φ⁻¹(3/4)`: makes the median absolute deviation a consistent estimator of σ for Gaussian data.
pub const MAD_TO_SIGMA: f64 = 1.482_602_218_505_602;

/// Mean, sample standard deviation and count of a group of values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeanSd {
    /// Arithmetic mean.
    pub mean: f64,
    /// Sample standard deviation (divisor `n - 1`; 0 for a single value).
    pub sd: f64,
    /// Number of values.
    pub n: usize,
}

impl std::fmt::Display for MeanSd {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let p = f.precision().unwrap_or(2);
        write!(f, "{:.p$} ± {:.p$}", self.mean, self.sd)
    }
}

fn check_values(what: &'static str, values: &[f64]) -> Result<()> {
    if values.is_empty() {
        return Err(GeometryError::TooFew {
            what,
            needed: 1,
            got: 0,
        });
    }
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(GeometryError::NonFinite { what, index: i });
    }
    Ok(())
}

fn check_points(what: &'static str, points: &[Point3<f64>]) -> Result<()> {
    if points.is_empty() {
        return Err(GeometryError::TooFew {
            what,
            needed: 1,
            got: 0,
        });
    }
    if let Some(i) = points
        .iter()
        .position(|p| !p.coords.iter().all(|v| v.is_finite()))
    {
        return Err(GeometryError::NonFinite { what, index: i });
    }
    Ok(())
}

/// Mean and sample standard deviation of `values`.
pub fn mean_sd(values: &[f64]) -> Result<MeanSd> {
    check_values("values", values)?;
    let n = values.len();
    let mean = values.iter().sum::<f64>() / n as f64;
    let sd = if n > 1 {
        (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    } else {
        0.0
    };
    Ok(MeanSd { mean, sd, n })
}

/// Mean ± sd of each group (e.g. of the accuracies of repeated calibrations, one group per table cell).
pub fn mean_sd_groups(groups: &[Vec<f64>]) -> Result<Vec<MeanSd>> {
    groups.iter().map(|g| mean_sd(g)).collect()
}

/// Root mean square of `values`.
pub fn rms(values: &[f64]) -> Result<f64> {
    check_values("values", values)?;
    Ok((values.iter().map(|v| v * v).sum::<f64>() / values.len() as f64).sqrt())
}

/// The centroid (mean) of points.
pub fn centroid(points: &[Point3<f64>]) -> Result<Point3<f64>> {
    check_points("points", points)?;
    let sum = points
        .iter()
        .fold(Vector3::zeros(), |acc, p| acc + p.coords);
    Ok(Point3::from(sum / points.len() as f64))
}

/// The paper's accuracy: distance (mm) of the mean estimate from the true point.
pub fn accuracy(estimates: &[Point3<f64>], truth: &Point3<f64>) -> Result<f64> {
    if !truth.coords.iter().all(|v| v.is_finite()) {
        return Err(GeometryError::NonFinite {
            what: "true point",
            index: 0,
        });
    }
    Ok((centroid(estimates)? - truth).norm())
}

/// The paper's precision: mean distance (mm) of the estimates from their centroid.
pub fn precision(estimates: &[Point3<f64>]) -> Result<f64> {
    let c = centroid(estimates)?;
    Ok(estimates.iter().map(|p| (p - c).norm()).sum::<f64>() / estimates.len() as f64)
}

/// The `q`-quantile (`0 ≤ q ≤ 1`) with linear interpolation between order statistics (type 7, as numpy's default).
pub fn quantile(values: &[f64], q: f64) -> Result<f64> {
    check_values("values", values)?;
    if !(0.0..=1.0).contains(&q) {
        return Err(GeometryError::InvalidArgument(format!(
            "quantile must be in [0, 1], got {q}"
        )));
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let pos = q * (v.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = pos.ceil() as usize;
    Ok(v[lo] + (v[hi] - v[lo]) * (pos - lo as f64))
}

/// The median of `values`.
pub fn median(values: &[f64]) -> Result<f64> {
    quantile(values, 0.5)
}

/// The median absolute deviation from the median, scaled by [`MAD_TO_SIGMA`] (a robust σ).
pub fn mad(values: &[f64]) -> Result<f64> {
    let m = median(values)?;
    let dev: Vec<f64> = values.iter().map(|v| (v - m).abs()).collect();
    Ok(median(&dev)? * MAD_TO_SIGMA)
}

/// Flags values more than `k` robust standard deviations ([`mad`]) from the median: `true` marks an outlier.
/// If the robust σ is zero (more than half the values identical) only values different from the median are flagged.
pub fn k_sigma_outliers(values: &[f64], k: f64) -> Result<Vec<bool>> {
    if !(k.is_finite() && k > 0.0) {
        return Err(GeometryError::InvalidArgument(format!(
            "k must be positive, got {k}"
        )));
    }
    let m = median(values)?;
    let s = mad(values)?;
    Ok(values.iter().map(|v| (v - m).abs() > k * s).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn accuracy_and_precision_by_hand() {
        let truth = Point3::new(0.0, 0.0, 0.0);
        let est = [Point3::new(1.0, 0.0, 0.0), Point3::new(3.0, 0.0, 0.0)];
        assert_relative_eq!(accuracy(&est, &truth).unwrap(), 2.0);
        assert_relative_eq!(precision(&est).unwrap(), 1.0);
        let est = [
            Point3::new(1.0, 1.0, 0.0),
            Point3::new(-1.0, -1.0, 0.0),
            Point3::new(1.0, -1.0, 0.0),
            Point3::new(-1.0, 1.0, 0.0),
        ];
        assert_relative_eq!(accuracy(&est, &truth).unwrap(), 0.0);
        assert_relative_eq!(precision(&est).unwrap(), 2f64.sqrt());
    }

    #[test]
    fn summaries() {
        let m = mean_sd(&[1.0, 2.0, 3.0, 4.0]).unwrap();
        assert_relative_eq!(m.mean, 2.5);
        assert_relative_eq!(m.sd, (5.0f64 / 3.0).sqrt());
        assert_eq!(format!("{m:.1}"), "2.5 ± 1.3");
        assert_relative_eq!(rms(&[3.0, 4.0]).unwrap(), 12.5f64.sqrt());
        assert_relative_eq!(median(&[5.0, 1.0, 3.0]).unwrap(), 3.0);
        assert_relative_eq!(quantile(&[1.0, 2.0, 3.0, 4.0], 0.25).unwrap(), 1.75);
        let flags = k_sigma_outliers(&[1.0, 1.1, 0.9, 1.05, 0.95, 50.0], 3.0).unwrap();
        assert_eq!(flags, vec![false, false, false, false, false, true]);
    }

    #[test]
    fn empty_and_nan_are_errors() {
        assert!(mean_sd(&[]).is_err());
        assert!(rms(&[1.0, f64::NAN]).is_err());
        assert!(precision(&[]).is_err());
        assert!(accuracy(&[Point3::origin()], &Point3::new(f64::NAN, 0.0, 0.0)).is_err());
        assert!(quantile(&[1.0], 1.5).is_err());
    }
}
