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
use lusar_models::marker::ProbeMarker;
use nalgebra::{Matrix3, Matrix3x6, Matrix6, Point3, Vector6};

use crate::error::Result;
use crate::observation::MarkerObservations;
use crate::pose::{
    MIN_POINT_SPREAD_MM, NotTracked, PoseConfig, PoseEstimate, PoseMethod, PoseOutcome,
    SigmaSource, conditioning_failure, line_spread_mm,
};
use crate::stereo_reprojection::reprojection_rms;

/// Fewest stereo points for the paper's method: three non-collinear points fix a rigid pose.
pub(crate) const MIN_STEREO_POINTS: usize = 3;
/// Gauss-Newton iterations of the weighted registration (it starts at the closed form; 2-3 suffice).
const WEIGHTED_ITERATIONS: usize = 10;
/// The weighted registration stops when a step is smaller than this (rad or mm).
const WEIGHTED_STEP_TOLERANCE: f64 = 1e-12;

/// One triangulated stereo point.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct StereoPoint {
    /// The marker id.
    pub(crate) id: u32,
    /// Its model position (probe frame, mm).
    pub(crate) model: Point3<f64>,
    /// Its triangulated position (left-camera frame, mm).
    pub(crate) measured: Point3<f64>,
    /// Its covariance per unit pixel variance (mm² / px²): multiply by σ².
    pub(crate) unit_covariance: Matrix3<f64>,
    /// The sum of its squared reprojection residuals in both images (px²).
    pub(crate) residual_sq_px: f64,
}

/// The stereo points of a frame: ids seen by both cameras, within `max_epipolar_px` of their epipolar lines,
/// triangulated (points that cannot be triangulated, e.g. behind the rig, are left out).
pub(crate) fn stereo_points(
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

/// A rigid fit of model points to measured points with its covariance per unit pixel variance.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct RigidFit {
    /// `[rvec, tvec]` of `measured_from_model`.
    pub(crate) params: Vector6<f64>,
    /// Its 6x6 covariance per unit pixel variance (multiply by σ²).
    pub(crate) unit_covariance: Matrix6<f64>,
    /// RMS of `|measured_i − T model_i|` (mm).
    pub(crate) fre_mm: f64,
}

/// Absolute orientation of `model` onto `measured` (unweighted, or weighted by the inverse `unit_covariances`) with
/// the first-order covariance (steps 2-3 of the module documentation); `Err` says why there is no pose.
pub(crate) fn fit_rigid(
    model: &[Point3<f64>],
    measured: &[Point3<f64>],
    unit_covariances: &[Matrix3<f64>],
    weighted: bool,
) -> std::result::Result<RigidFit, NotTracked> {
    if model.len() < MIN_STEREO_POINTS || measured.len() != model.len() {
        return Err(NotTracked::TooFewPoints {
            what: "stereo points",
            got: model.len().min(measured.len()),
            needed: MIN_STEREO_POINTS,
        });
    }
    let spread_mm = line_spread_mm(model);
    if spread_mm < MIN_POINT_SPREAD_MM {
        return Err(NotTracked::Collinear { spread_mm });
    }
    let closed = register_rigid(model, measured).map_err(|e| NotTracked::IllConditioned {
        detail: "the closed-form registration refuses the points".into(),
        source: Some(e),
    })?;
    let mut x = params_from_isometry(&closed.a_from_b);
    let jacobian = |x: &Vector6<f64>, b: &Point3<f64>| -> (Point3<f64>, Matrix3x6<f64>) {
        let (p, j, _) = transform_point_with_jacobians(x, b);
        (p, j)
    };
    let mut weights = Vec::with_capacity(model.len());
    if weighted {
        for (i, c) in unit_covariances.iter().enumerate() {
            weights.push(c.try_inverse().ok_or_else(|| NotTracked::IllConditioned {
                detail: format!("point {i} has a singular triangulation covariance"),
                source: None,
            })?);
        }
        for _ in 0..WEIGHTED_ITERATIONS {
            let mut h = Matrix6::zeros();
            let mut g = Vector6::zeros();
            for ((b, a), w) in model.iter().zip(measured).zip(&weights) {
                let (q, j) = jacobian(&x, b);
                h += j.transpose() * w * j;
                g += j.transpose() * w * (a - q);
            }
            let step =
                h.cholesky()
                    .map(|c| c.solve(&g))
                    .ok_or_else(|| NotTracked::IllConditioned {
                        detail: "weighted registration: singular normal equations".into(),
                        source: None,
                    })?;
            x += step;
            if step.amax() < WEIGHTED_STEP_TOLERANCE {
                break;
            }
        }
    }
    let mut a = Matrix6::zeros();
    let mut bsum = Matrix6::zeros();
    let mut sum_sq_mm = 0.0;
    for (k, (b, m)) in model.iter().zip(measured).enumerate() {
        let (q, j) = jacobian(&x, b);
        sum_sq_mm += (m - q).norm_squared();
        if weighted {
            a += j.transpose() * weights[k] * j;
        } else {
            a += j.transpose() * j;
            bsum += j.transpose() * unit_covariances[k] * j;
        }
    }
    let a_inv = a.try_inverse().ok_or_else(|| NotTracked::IllConditioned {
        detail: "registration normal equations are singular".into(),
        source: None,
    })?;
    let unit_covariance = if weighted {
        a_inv
    } else {
        a_inv * bsum * a_inv
    };
    Ok(RigidFit {
        params: x,
        unit_covariance,
        fre_mm: (sum_sq_mm / model.len() as f64).sqrt(),
    })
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
pub(crate) fn register_points(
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
    let covs: Vec<Matrix3<f64>> = points.iter().map(|p| p.unit_covariance).collect();
    let fit = match fit_rigid(&model, &measured, &covs, config.weighted_registration) {
        Ok(f) => f,
        Err(reason) => return Ok(PoseOutcome::NotTracked(reason)),
    };
    let (x, unit_cov) = (fit.params, fit.unit_covariance);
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
        method: PoseMethod::TriangulateRegister,
        camera_from_probe,
        covariance,
        sigma_px,
        sigma_source,
        fre_mm: Some(fit.fre_mm),
        reprojection_rms_px: rms,
        points_used: points.len(),
        observations_used: 2 * points.len(),
        ids,
    }))
}
