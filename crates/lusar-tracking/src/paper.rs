//! The paper's pose estimator: triangulate the points seen by both cameras, then register the marker model to them.
//!
//! ## Mathematics
//! 1. Every stereo point `i` (left and right pixels of one id, within [`crate::PoseConfig::max_epipolar_px`] of
//!    each other's epipolar lines) is triangulated by reprojection-error minimisation
//!    (`lusar_geometry::triangulation`, [`Method::Refined`]), giving `a_i` in the left-camera frame with covariance
//!    `σ² C_i`, `C_i = (J_iᵀ J_i)⁻¹`.
//! 2. Absolute orientation of the model points `b_i` (probe frame) onto `a_i`: the pose `x = [rvec, tvec]` of
//!    `camera_from_probe` minimising `Σ |a_i − T(x) b_i|²` (Arun / Umeyama closed form,
//!    `lusar_geometry::registration`), or, with [`crate::PoseConfig::weighted_registration`],
//!    `Σ (a_i − T(x) b_i)ᵀ C_i⁻¹ (a_i − T(x) b_i)` (Gauss-Newton from the closed form). The narrow rig's depth
//!    is ~`Z / b` times worse than its lateral resolution, so the weights matter there.
//! 3. Covariance, first order in the triangulation errors, with `J_i = ∂(T(x) b_i)/∂x` (3x6) at the estimate:
//!    unweighted `Σ_x = A⁻¹ (Σ J_iᵀ σ²C_i J_i) A⁻¹`, `A = Σ J_iᵀ J_i` (the sandwich: the estimator ignores the
//!    covariances, its error does not); weighted `Σ_x = σ² (Σ J_iᵀ C_i⁻¹ J_i)⁻¹`. The triangulated points are
//!    independent (each uses its own pixels), so no cross terms.
//! 4. σ is the configured corner noise, or estimated from the triangulation residuals: each stereo point has 4
//!    pixel coordinates and 3 unknowns, so `σ̂² = Σ |reprojection residuals|² / n`.
//!
//! The FRE is the RMS of `|a_i − T(x) b_i|` (mm).

use lusar_camera::StereoRig;
use lusar_geometry::registration::register_rigid;
use lusar_geometry::transform::{
    isometry_from_params, params_from_isometry, transform_point_with_jacobians,
};
use lusar_geometry::triangulation::{Method, triangulate};
use lusar_geometry::view::View;
use nalgebra::{Matrix3, Matrix3x6, Matrix6, Point3, Vector6};

use crate::error::Result;
use crate::marker::ProbeMarker;
use crate::observation::MarkerObservations;
use crate::optimal::reprojection_rms;
use crate::pose::{
    MIN_POINT_SPREAD_MM, NotTracked, PoseConfig, PoseEstimate, PoseMethod, PoseOutcome,
    SigmaSource, conditioning_failure, line_spread_mm,
};

/// Fewest stereo points for the paper's method: three non-collinear points fix a rigid pose.
pub const MIN_STEREO_POINTS: usize = 3;
/// Gauss-Newton iterations of the weighted registration (it starts at the closed form; 2-3 suffice).
const WEIGHTED_ITERATIONS: usize = 10;
/// The weighted registration stops when a step is smaller than this (rad or mm).
const WEIGHTED_STEP_TOLERANCE: f64 = 1e-12;

/// One triangulated stereo point.
#[derive(Clone, Debug, PartialEq)]
pub struct StereoPoint {
    /// The marker id.
    pub id: u32,
    /// Its model position (probe frame, mm).
    pub model: Point3<f64>,
    /// Its triangulated position (left-camera frame, mm).
    pub measured: Point3<f64>,
    /// Its covariance per unit pixel variance (mm² / px²): multiply by σ².
    pub unit_covariance: Matrix3<f64>,
    /// The sum of its squared reprojection residuals in both images (px²).
    pub residual_sq_px: f64,
}

/// The stereo points of a frame: ids seen by both cameras, within `max_epipolar_px` of their epipolar lines,
/// triangulated (points that cannot be triangulated, e.g. behind the rig, are left out).
pub fn stereo_points(
    rig: &StereoRig,
    marker: &ProbeMarker,
    observations: &MarkerObservations,
    max_epipolar_px: f64,
) -> Vec<StereoPoint> {
    let left = rig.left_view();
    let right = rig.right_view();
    let views: [&dyn View; 2] = [&left, &right];
    let mut out = Vec::new();
    for o in observations.points() {
        let (Some(l), Some(r), Some(mp)) = (o.left, o.right, marker.point(o.id)) else {
            continue;
        };
        match rig.epipolar_distance(&l, &r) {
            Ok(d) if d <= max_epipolar_px => {}
            _ => continue,
        }
        let Ok(t) = triangulate(&views, &[l, r], Method::Refined, 1.0) else {
            continue;
        };
        if !(t.point.z > 0.0) {
            continue;
        }
        out.push(StereoPoint {
            id: o.id,
            model: mp.position,
            measured: t.point,
            unit_covariance: t.covariance,
            residual_sq_px: t.reprojection_px.iter().map(|e| e * e).sum(),
        });
    }
    out
}

/// The paper's method on a frame's observations (see the module documentation).
pub fn estimate(
    rig: &StereoRig,
    marker: &ProbeMarker,
    observations: &MarkerObservations,
    config: &PoseConfig,
) -> Result<PoseOutcome> {
    if observations.is_empty() {
        return Ok(PoseOutcome::NotTracked(NotTracked::NoMarker));
    }
    let points = stereo_points(rig, marker, observations, config.max_epipolar_px);
    register_points(rig, marker, observations, &points, config)
}

/// Registration and covariance of already triangulated stereo points (steps 2-4 of the module documentation).
pub fn register_points(
    rig: &StereoRig,
    marker: &ProbeMarker,
    observations: &MarkerObservations,
    points: &[StereoPoint],
    config: &PoseConfig,
) -> Result<PoseOutcome> {
    if points.len() < MIN_STEREO_POINTS {
        return Ok(PoseOutcome::NotTracked(NotTracked::TooFewPoints {
            what: "stereo points",
            got: points.len(),
            needed: MIN_STEREO_POINTS,
        }));
    }
    let model: Vec<Point3<f64>> = points.iter().map(|p| p.model).collect();
    let measured: Vec<Point3<f64>> = points.iter().map(|p| p.measured).collect();
    let spread_mm = line_spread_mm(&model);
    if spread_mm < MIN_POINT_SPREAD_MM {
        return Ok(PoseOutcome::NotTracked(NotTracked::Collinear { spread_mm }));
    }
    let closed = match register_rigid(&model, &measured) {
        Ok(r) => r,
        Err(e) => {
            return Ok(PoseOutcome::NotTracked(NotTracked::IllConditioned {
                detail: e.to_string(),
            }));
        }
    };
    let mut x = params_from_isometry(&closed.a_from_b);
    let jacobian = |x: &Vector6<f64>, b: &Point3<f64>| -> (Point3<f64>, Matrix3x6<f64>) {
        let (p, j, _) = transform_point_with_jacobians(x, b);
        (p, j)
    };
    let mut weights = Vec::with_capacity(points.len());
    if config.weighted_registration {
        for p in points {
            match p.unit_covariance.try_inverse() {
                Some(w) => weights.push(w),
                None => {
                    return Ok(PoseOutcome::NotTracked(NotTracked::IllConditioned {
                        detail: format!("point {} has a singular triangulation covariance", p.id),
                    }));
                }
            }
        }
        for _ in 0..WEIGHTED_ITERATIONS {
            let mut h = Matrix6::zeros();
            let mut g = Vector6::zeros();
            for (p, w) in points.iter().zip(&weights) {
                let (q, j) = jacobian(&x, &p.model);
                let r = p.measured - q;
                h += j.transpose() * w * j;
                g += j.transpose() * w * r;
            }
            let Some(step) = h.cholesky().map(|c| c.solve(&g)) else {
                return Ok(PoseOutcome::NotTracked(NotTracked::IllConditioned {
                    detail: "weighted registration: singular normal equations".into(),
                }));
            };
            x += step;
            if step.amax() < WEIGHTED_STEP_TOLERANCE {
                break;
            }
        }
    }
    // Covariance per unit pixel variance.
    let mut a = Matrix6::zeros();
    let mut b = Matrix6::zeros();
    let mut sum_sq_mm = 0.0;
    for (k, p) in points.iter().enumerate() {
        let (q, j) = jacobian(&x, &p.model);
        sum_sq_mm += (p.measured - q).norm_squared();
        if config.weighted_registration {
            a += j.transpose() * weights[k] * j;
        } else {
            a += j.transpose() * j;
            b += j.transpose() * p.unit_covariance * j;
        }
    }
    let Some(a_inv) = a.try_inverse() else {
        return Ok(PoseOutcome::NotTracked(NotTracked::IllConditioned {
            detail: "registration normal equations are singular".into(),
        }));
    };
    let unit_cov = if config.weighted_registration {
        a_inv
    } else {
        a_inv * b * a_inv
    };
    let (sigma_px, sigma_source) = match config.sigma {
        SigmaSource::Known => (config.corner_sigma_px, SigmaSource::Known),
        SigmaSource::Estimated => {
            let ssr: f64 = points.iter().map(|p| p.residual_sq_px).sum();
            ((ssr / points.len() as f64).sqrt(), SigmaSource::Estimated)
        }
    };
    let covariance = unit_cov * (sigma_px * sigma_px);
    let covariance = 0.5 * (covariance + covariance.transpose());
    if let Some(reason) = conditioning_failure(&covariance, config) {
        return Ok(PoseOutcome::NotTracked(reason));
    }
    let camera_from_probe = isometry_from_params(&x);
    let ids: Vec<u32> = points.iter().map(|p| p.id).collect();
    let rms = reprojection_rms(rig, marker, observations, &ids, &camera_from_probe);
    Ok(PoseOutcome::Tracked(PoseEstimate {
        method: PoseMethod::Paper,
        camera_from_probe,
        covariance,
        sigma_px,
        sigma_source,
        fre_mm: Some((sum_sq_mm / points.len() as f64).sqrt()),
        reprojection_rms_px: rms,
        points_used: points.len(),
        observations_used: 2 * points.len(),
        ids,
    }))
}
