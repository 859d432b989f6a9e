//! The point-reconstruction statistics of the paper and of the literature, for estimates of one fixed point.
//!
//! # Definitions
//! For estimates `x_1 … x_n` of one point whose reference (or true) position is `x*` (mm), with `x̄` their mean:
//! - **accuracy** (the paper's, a trueness) = `|x̄ − x*|` ([`lusar_geometry::stats::accuracy`]);
//! - **precision** (the paper's) = `(1/n) Σ |x_i − x̄|` ([`lusar_geometry::stats::precision`]);
//! - **mean distance** = `(1/n) Σ |x_i − x*|`: Hsu et al.'s point reconstruction accuracy (per-frame error, mean);
//! - **RMS distance** = `√((1/n) Σ |x_i − x*|²)`; the largest distance;
//! - **per axis** (the frame the points are given in: for camera points, x, y and depth z): the mean error
//!   `x̄ − x*`, the RMS error and the sample standard deviation (divisor `n − 1`; 0 for one estimate).
//!
//! `RMS² = |x̄ − x*|² + (1/n) Σ |x_i − x̄|²`: the RMS combines the shared bias (accuracy) and the spread.

use lusar_geometry::stats::{accuracy, centroid, precision, rms};
use nalgebra::{Point3, Vector3};

use crate::error::Result;

/// Statistics of estimates of one point against its reference (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointStatistics {
    /// Number of estimates.
    pub n: usize,
    /// Their mean (mm).
    pub mean_mm: Point3<f64>,
    /// The paper's accuracy `|x̄ − x*|` (mm).
    pub accuracy_mm: f64,
    /// The paper's precision `(1/n) Σ |x_i − x̄|` (mm).
    pub precision_mm: f64,
    /// Mean per-estimate distance `(1/n) Σ |x_i − x*|` (mm).
    pub mean_distance_mm: f64,
    /// RMS distance from the reference (mm).
    pub rms_distance_mm: f64,
    /// Largest distance from the reference (mm).
    pub max_distance_mm: f64,
    /// Mean error per axis, `x̄ − x*` (mm).
    pub mean_error_mm: Vector3<f64>,
    /// RMS error per axis (mm).
    pub rms_error_mm: Vector3<f64>,
    /// Sample standard deviation per axis (mm).
    pub sd_mm: Vector3<f64>,
}

/// The statistics of `estimates` against `reference`: an error for no estimate or a non-finite value.
pub fn point_statistics(
    estimates: &[Point3<f64>],
    reference: &Point3<f64>,
) -> Result<PointStatistics> {
    let accuracy_mm = accuracy(estimates, reference)?;
    let precision_mm = precision(estimates)?;
    let mean_mm = centroid(estimates)?;
    let n = estimates.len();
    let distances: Vec<f64> = estimates.iter().map(|p| (p - reference).norm()).collect();
    let rms_distance_mm = rms(&distances)?;
    let mean_distance_mm = distances.iter().sum::<f64>() / n as f64;
    let max_distance_mm = distances.iter().copied().fold(0.0, f64::max);
    let mut rms_error_mm = Vector3::zeros();
    let mut sd_mm = Vector3::zeros();
    for axis in 0..3 {
        let errors: Vec<f64> = estimates
            .iter()
            .map(|p| p[axis] - reference[axis])
            .collect();
        rms_error_mm[axis] = rms(&errors)?;
        sd_mm[axis] = lusar_geometry::stats::mean_sd(&errors)?.sd;
    }
    Ok(PointStatistics {
        n,
        mean_mm,
        accuracy_mm,
        precision_mm,
        mean_distance_mm,
        rms_distance_mm,
        max_distance_mm,
        mean_error_mm: mean_mm - reference,
        rms_error_mm,
        sd_mm,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn statistics_by_hand() {
        let reference = Point3::new(0.0, 0.0, 100.0);
        let est = [
            Point3::new(1.0, 0.0, 100.0),
            Point3::new(3.0, 0.0, 100.0),
            Point3::new(2.0, 0.0, 104.0),
            Point3::new(2.0, 0.0, 96.0),
        ];
        let s = point_statistics(&est, &reference).unwrap();
        assert_eq!(s.n, 4);
        assert_relative_eq!(s.accuracy_mm, 2.0);
        assert_relative_eq!(s.mean_error_mm, Vector3::new(2.0, 0.0, 0.0));
        assert_relative_eq!(s.precision_mm, (1.0 + 1.0 + 4.0 + 4.0) / 4.0);
        let d = [1.0, 3.0, 20f64.sqrt(), 20f64.sqrt()];
        assert_relative_eq!(s.mean_distance_mm, d.iter().sum::<f64>() / 4.0);
        assert_relative_eq!(s.max_distance_mm, 20f64.sqrt());
        // RMS² = accuracy² + mean squared spread about the mean.
        assert_relative_eq!(
            s.rms_distance_mm.powi(2),
            4.0 + (1.0 + 1.0 + 16.0 + 16.0) / 4.0,
            epsilon = 1e-12
        );
        assert_relative_eq!(s.rms_error_mm[0], (1.0f64 + 9.0 + 4.0 + 4.0).sqrt() / 2.0);
        assert_relative_eq!(s.rms_error_mm[2], (32.0f64 / 4.0).sqrt());
        assert_relative_eq!(s.sd_mm[2], (32.0f64 / 3.0).sqrt());
        assert!(point_statistics(&[], &reference).is_err());
        assert!(point_statistics(&est, &Point3::new(f64::NAN, 0.0, 0.0)).is_err());
    }
}
