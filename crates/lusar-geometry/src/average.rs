//! Averages of rotations and rigid transforms.
//!
//! # Mathematics
//! - [`chordal_mean`]: the rotation nearest (Frobenius norm) to the weighted mean of the rotation matrices, by SVD
//!   projection onto SO(3). Closed form; it equals the geodesic mean to second order in the spread.
//! - [`geodesic_mean`]: the Karcher (intrinsic) mean minimising `Σ w_i θ(R, R_i)²`, by fixed-point iteration
//!   `R ← R · exp(Σ w_i log(Rᵀ R_i) / Σ w_i)` started from the chordal mean.
//! - [`mean_pose`]: the geodesic mean of the rotations with the weighted arithmetic mean of the translations.
//!
//! Rotations more than 90° from the chordal mean make a mean meaningless (the average of a half turn and the
//! identity is not defined); [`geodesic_mean`] returns an error if any sample is that far from the mean it found.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::error::{GeometryError, Result};
use crate::rotation::{nearest_rotation, rotation_from_vector, vector_from_rotation};

/// Convergence threshold (radians) of the geodesic mean's update: well below the 1e-9 rad at which poses are reported.
pub(crate) const GEODESIC_MEAN_TOLERANCE: f64 = 1e-13;

/// Iterations of the geodesic mean: it converges linearly with a small rate for clustered samples (a handful of steps).
pub(crate) const GEODESIC_MEAN_MAX_ITERATIONS: usize = 100;

/// The largest angle (radians) a sample may lie from the mean for the mean to be meaningful.
pub(crate) const MAX_SPREAD_RAD: f64 = std::f64::consts::FRAC_PI_2;

fn weights_or_ones(n: usize, weights: Option<&[f64]>) -> Result<Vec<f64>> {
    let w = match weights {
        Some(w) if w.len() != n => {
            return Err(GeometryError::LengthMismatch {
                what: "samples and weights",
                left: n,
                right: w.len(),
            });
        }
        Some(w) => w.to_vec(),
        None => vec![1.0; n],
    };
    if let Some((i, x)) = w
        .iter()
        .enumerate()
        .find(|(_, x)| !x.is_finite() || **x < 0.0)
    {
        return Err(GeometryError::InvalidWeight(format!("weight {i} is {x}")));
    }
    if !(w.iter().sum::<f64>() > 0.0) {
        return Err(GeometryError::InvalidWeight("all weights are zero".into()));
    }
    Ok(w)
}

/// The chordal L2 mean of rotations (optionally weighted).
pub fn chordal_mean(
    rotations: &[Rotation3<f64>],
    weights: Option<&[f64]>,
) -> Result<Rotation3<f64>> {
    if rotations.is_empty() {
        return Err(GeometryError::TooFew {
            what: "rotations",
            needed: 1,
            got: 0,
        });
    }
    let w = weights_or_ones(rotations.len(), weights)?;
    let mut m = Matrix3::zeros();
    for (r, wi) in rotations.iter().zip(&w) {
        if r.matrix().iter().any(|x| !x.is_finite()) {
            return Err(GeometryError::NonFinite {
                what: "rotations",
                index: 0,
            });
        }
        m += r.matrix() * *wi;
    }
    Ok(nearest_rotation(&m))
}

/// The geodesic (Karcher) mean of rotations (optionally weighted).
pub fn geodesic_mean(
    rotations: &[Rotation3<f64>],
    weights: Option<&[f64]>,
) -> Result<Rotation3<f64>> {
    let w = weights_or_ones(rotations.len(), weights)?;
    let wsum: f64 = w.iter().sum();
    let mut mean = chordal_mean(rotations, Some(&w))?;
    for _ in 0..GEODESIC_MEAN_MAX_ITERATIONS {
        let step = rotations
            .iter()
            .zip(&w)
            .fold(Vector3::zeros(), |acc, (r, wi)| {
                acc + vector_from_rotation(&(mean.inverse() * r)) * *wi
            })
            / wsum;
        mean *= rotation_from_vector(&step);
        if step.norm() < GEODESIC_MEAN_TOLERANCE {
            break;
        }
    }
    for (i, r) in rotations.iter().enumerate() {
        let angle = vector_from_rotation(&(mean.inverse() * r)).norm();
        if angle > MAX_SPREAD_RAD {
            return Err(GeometryError::Degenerate(format!(
                "rotation {i} is {:.1} degrees from the mean: the rotations are too spread to average",
                angle.to_degrees()
            )));
        }
    }
    Ok(mean)
}

/// The mean of rigid transforms: geodesic mean of the rotations, arithmetic mean of the translations.
pub fn mean_pose(poses: &[Isometry3<f64>], weights: Option<&[f64]>) -> Result<Isometry3<f64>> {
    let w = weights_or_ones(poses.len(), weights)?;
    let rotations: Vec<Rotation3<f64>> = poses
        .iter()
        .map(|p| p.rotation.to_rotation_matrix())
        .collect();
    let r = geodesic_mean(&rotations, Some(&w))?;
    let wsum: f64 = w.iter().sum();
    let t = poses.iter().zip(&w).fold(Vector3::zeros(), |acc, (p, wi)| {
        acc + p.translation.vector * *wi
    }) / wsum;
    Ok(Isometry3::from_parts(
        Translation3::from(t),
        UnitQuaternion::from_rotation_matrix(&r),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rotation::angle_between;

    #[test]
    fn symmetric_samples_average_to_the_centre() {
        let centre = rotation_from_vector(&Vector3::new(0.3, -0.2, 1.0));
        let d = 0.2;
        let rs: Vec<_> = [Vector3::x(), -Vector3::x(), Vector3::y(), -Vector3::y()]
            .iter()
            .map(|a| centre * rotation_from_vector(&(a * d)))
            .collect();
        assert!(angle_between(&geodesic_mean(&rs, None).unwrap(), &centre) < 1e-12);
        assert!(angle_between(&chordal_mean(&rs, None).unwrap(), &centre) < 1e-12);
        // an asymmetric pair: the geodesic mean is the exact midpoint
        let a = rotation_from_vector(&Vector3::new(0.0, 0.0, 0.1));
        let b = rotation_from_vector(&Vector3::new(0.0, 0.0, 1.3));
        let m = geodesic_mean(&[a, b], Some(&[1.0, 3.0])).unwrap();
        assert!((vector_from_rotation(&m).z - 1.0).abs() < 1e-12);
    }

    #[test]
    fn too_spread_or_empty_is_an_error() {
        let rs = [
            Rotation3::identity(),
            rotation_from_vector(&Vector3::new(0.0, 0.0, 2.0)),
            rotation_from_vector(&Vector3::new(0.0, 0.0, -2.0)),
        ];
        assert!(geodesic_mean(&rs, None).is_err());
        assert!(chordal_mean(&[], None).is_err());
        assert!(mean_pose(&[Isometry3::identity()], Some(&[0.0])).is_err());
    }
}
