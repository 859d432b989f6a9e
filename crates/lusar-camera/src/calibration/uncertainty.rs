//! Projection uncertainty: how far a point's reprojection would move (px, one standard deviation) if the
//! calibration were repeated with new corner noise.
//!
//! # What is computed
//! For a pixel `q` and a distance `d` (board units, measured from the optical centre along the pixel's ray), the
//! point is `p = d · r / |r|` with `r` the undistorted ray of `q` under the calibrated camera. The calibration's
//! parameters `θ` (intrinsics) and `ξᵥ` (board poses) have the joint covariance `Σ` of
//! [`MonoCalibration::joint_covariance`] (first order, `σ̂² (JᵀJ)⁻¹`). Two linearisations are offered
//! ([`UncertaintyMode`]):
//!
//! - [`UncertaintyMode::MeanFrames`] (default; mrcal's formulation, see its "projection uncertainty" document):
//!   the point is held fixed relative to the *boards*, not to the camera. A perturbed solution moves the camera
//!   frame together with the poses, so the point is carried into each board's frame (`bᵥ = T_v⁻¹ p`) and back with
//!   the perturbed poses, averaged over the N views: `p' = (1/N) Σᵥ T_v(ξᵥ') bᵥ`, `q' = π(θ', p')`. With
//!   `G = [∂q'/∂θ, ∂q'/∂ξ₁, …, ∂q'/∂ξ_N]`, the pixel covariance is `Σ_q = G Σ Gᵀ`. This is where the distance
//!   matters: near the boards the pose uncertainty largely cancels the intrinsics', far away it does not.
//! - [`UncertaintyMode::IntrinsicsOnly`]: the point is held fixed in the camera frame and only the intrinsics move:
//!   `Σ_q = J_θ Σ_θθ J_θᵀ`. `Σ_θθ` is the marginal covariance (the poses' uncertainty is integrated over), but
//!   the correlated motion of the camera frame is ignored, so this overstates the uncertainty (a principal point
//!   error that a small camera rotation would absorb is counted in full); it does not depend on `d`.
//!
//! # What is and is not included
//! Included: the corner noise as estimated by `σ̂²` (independent, isotropic, Gaussian), propagated through all free
//! parameters, to first order. Not included: model error (a lens the 5-term model does not describe, a board that
//! is not flat), bias from outliers that were not caught, the second-order terms, and the uncertainty of the pixel
//! `q` itself. The reported figure is `√λ_max(Σ_q)`, the standard deviation in the worst direction (as mrcal).

use lusar_geometry::transform::transform_point_with_jacobians;
use nalgebra::{DMatrix, Matrix2, Point2, Point3, SymmetricEigen};

use super::mono::MonoCalibration;
use super::residuals::project_with_jacobians;
use crate::error::{CameraError, Result};

/// Which linearisation [`projection_uncertainty`] uses (module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum UncertaintyMode {
    /// The point fixed relative to the mean of the board frames (mrcal); depends on the distance.
    #[default]
    MeanFrames,
    /// The point fixed in the camera frame, intrinsics only.
    IntrinsicsOnly,
}

/// The predicted uncertainty of one pixel's reprojection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProjectionUncertainty {
    /// The 2x2 covariance of the reprojected pixel (px²).
    pub covariance_px2: Matrix2<f64>,
    /// `√λ_max`: the standard deviation in the worst direction (px).
    pub worst_sd_px: f64,
}

/// The predicted reprojection uncertainty at `pixel` for a point `distance` along its ray (module documentation).
///
/// Errors when the distance is not positive and finite, or the pixel cannot be undistorted or reprojected.
pub fn projection_uncertainty(
    calibration: &MonoCalibration,
    pixel: &Point2<f64>,
    distance: f64,
    mode: UncertaintyMode,
) -> Result<ProjectionUncertainty> {
    if !(distance.is_finite() && distance > 0.0) {
        return Err(CameraError::InvalidParameter {
            name: "distance",
            value: distance,
            reason: "must be positive and finite",
        });
    }
    let cam = &calibration.camera;
    let ray = cam.undistort_ray(pixel)?;
    let p = Point3::from(ray * (distance / ray.norm()));
    let theta: [f64; 10] = cam.to_params().into();
    let (_, j_p, j_theta) =
        project_with_jacobians(&theta, &p).ok_or(CameraError::BehindCamera {
            x: p.x,
            y: p.y,
            z: p.z,
        })?;
    let n_views = calibration.joint_views.len();
    let dim = calibration.joint_covariance.nrows();
    let mut g = DMatrix::zeros(2, dim);
    g.view_mut((0, 0), (2, 10)).copy_from(&j_theta);
    if mode == UncertaintyMode::MeanFrames && n_views > 0 {
        for (k, &v) in calibration.joint_views.iter().enumerate() {
            let pose = calibration.views[v].camera_from_board;
            let b = pose.inverse() * p;
            let params = lusar_geometry::transform::params_from_isometry(&pose);
            let (_, j_pose, _) = transform_point_with_jacobians(&params, &b);
            let block = j_p * j_pose / n_views as f64;
            g.view_mut((0, 10 + 6 * k), (2, 6)).copy_from(&block);
        }
    }
    let c = &g * &calibration.joint_covariance * g.transpose();
    let covariance_px2 = Matrix2::new(c[(0, 0)], c[(0, 1)], c[(1, 0)], c[(1, 1)]);
    let worst = SymmetricEigen::new(covariance_px2)
        .eigenvalues
        .iter()
        .copied()
        .fold(0.0f64, f64::max);
    Ok(ProjectionUncertainty {
        covariance_px2,
        worst_sd_px: worst.max(0.0).sqrt(),
    })
}

/// [`ProjectionUncertainty::worst_sd_px`] over a `cols x rows` grid of the image.
#[derive(Debug, Clone, PartialEq)]
pub struct UncertaintyGrid {
    /// Pixel x of each grid column.
    pub xs: Vec<f64>,
    /// Pixel y of each grid row.
    pub ys: Vec<f64>,
    /// `worst_sd_px` row by row (`values[r * cols + c]`); NaN where a pixel could not be evaluated (beyond the
    /// distortion's valid region).
    pub values: Vec<f64>,
}

/// Evaluates [`projection_uncertainty`] on a grid of `cols x rows` pixels spanning the image centres of its corner
/// pixels (`0 … width − 1`, `0 … height − 1`). Errors when `cols` or `rows` is below 2 or the distance is invalid.
pub fn projection_uncertainty_grid(
    calibration: &MonoCalibration,
    distance: f64,
    cols: usize,
    rows: usize,
    mode: UncertaintyMode,
) -> Result<UncertaintyGrid> {
    if cols < 2 || rows < 2 {
        return Err(CameraError::CalibrationInput(format!(
            "uncertainty grid needs at least 2x2 points, got {cols}x{rows}"
        )));
    }
    let (w, h) = (
        f64::from(calibration.camera.width()) - 1.0,
        f64::from(calibration.camera.height()) - 1.0,
    );
    let xs: Vec<f64> = (0..cols)
        .map(|c| w * c as f64 / (cols - 1) as f64)
        .collect();
    let ys: Vec<f64> = (0..rows)
        .map(|r| h * r as f64 / (rows - 1) as f64)
        .collect();
    let mut values = Vec::with_capacity(cols * rows);
    for &y in &ys {
        for &x in &xs {
            match projection_uncertainty(calibration, &Point2::new(x, y), distance, mode) {
                Ok(u) => values.push(u.worst_sd_px),
                Err(CameraError::InvalidParameter { .. }) => {
                    return Err(CameraError::InvalidParameter {
                        name: "distance",
                        value: distance,
                        reason: "must be positive and finite",
                    });
                }
                Err(_) => values.push(f64::NAN),
            }
        }
    }
    Ok(UncertaintyGrid { xs, ys, values })
}
