//! The optimal pose estimator: `camera_from_probe` minimising the reprojection error of the model points in both
//! images at once (a stereo pose bundle adjustment), with its 6x6 covariance and the Cramér-Rao bound.
//!
//! ## Mathematics
//! With `x = [rvec, tvec]` of `camera_from_probe`, model point `b_i` (probe frame), observed pixel `z_ik` in
//! camera `k` (left: `c_k_from_left = I`; right: the rig's `right_from_left`) and projection `π_k`:
//!
//! ```text
//! r_ik(x) = π_k(c_k_from_left · T(x) · b_i) − z_ik
//! ∂r_ik/∂x = ∂π_k/∂p · R_{k,left} · ∂(T(x) b_i)/∂x          (2x6, analytic: lusar_camera, lusar_geometry)
//! x̂ = argmin Σ ρ(|r_ik|²)                                   (lusar_geometry::lsq, Levenberg-Marquardt)
//! Σ_x = σ² (Σ J_ikᵀ J_ik)⁻¹
//! ```
//!
//! Under independent Gaussian corner noise of σ px per axis, `x̂` (with `ρ(s) = s`) is the maximum-likelihood
//! estimate, and `σ² (JᵀJ)⁻¹` at the true pose is the Cramér-Rao bound ([`cramer_rao_bound`]): no unbiased
//! estimator from these pixels does better. Triangulating first (the paper's method) discards how the errors are
//! shaped: on the 5 mm-baseline rig each triangulated point's depth is ~20x worse than its lateral position, and the
//! unweighted registration mixes them. A Huber loss ([`crate::PoseConfig::huber_k`]) bounds the pull of a bad
//! corner.
//!
//! ## Start
//! The paper's pose (unweighted) when at least 3 stereo points are usable; otherwise (one camera only, or too few
//! stereo pairs) the homography of the face with the most points in the camera with the most observations
//! ([`crate::planar_pose`]), mapped to the left frame.
//!
//! ## Outliers
//! After the fit, observations farther than `max(OUTLIER_PX, OUTLIER_SIGMAS σ)` from their reprojection are dropped
//! and the pose is refitted once from the first solution (stereo pairs are already filtered by their epipolar
//! distance; this also catches a misplaced corner seen by one camera only).
//!
//! ## σ
//! [`crate::SigmaSource::Known`]: the configured corner noise. [`crate::SigmaSource::Estimated`]: `σ̂² = 2F/(m − 6)`
//! from the `m` scalar residuals (needs `m > 6`).

use lusar_camera::{CameraModel, StereoRig};
use lusar_geometry::lsq::{
    self, CovarianceOptions, Loss, Problem, ResidualBlock, SolverOptions, VarianceScale,
    write_row_major,
};
use lusar_geometry::transform::{
    isometry_from_params, params_from_isometry, transform_point_with_jacobians,
};
use nalgebra::{Isometry3, Matrix2x6, Matrix6, Point2, Point3, Vector6};

use crate::error::Result;
use crate::marker::ProbeMarker;
use crate::observation::{MarkerObservations, Side};
use crate::paper::{self, MIN_STEREO_POINTS};
use crate::planar_pose::planar_pose;
use crate::pose::{
    MIN_POINT_SPREAD_MM, MIN_POSE_POINTS, NotTracked, PoseConfig, PoseEstimate, PoseMethod,
    PoseOutcome, SigmaSource, conditioning_failure, line_spread_mm,
};

/// An observation farther than this (px) from its reprojection at the fitted pose is a misplaced or misidentified
/// corner (a square is ~10 px on the narrow rig): it is dropped and the pose refitted once.
pub const OUTLIER_PX: f64 = 1.0;
/// ... or farther than this many corner-noise σ, when that is larger.
pub const OUTLIER_SIGMAS: f64 = 6.0;

/// Reprojection residual of one model point in one camera of the rig, for `lsq` (2 residuals, one 6-parameter
/// block: `[rvec, tvec]` of `camera_from_probe`).
#[derive(Clone, Debug)]
pub struct ReprojectionResidual {
    /// The camera that saw the point.
    pub camera: CameraModel,
    /// That camera's frame from the left camera's (identity for the left camera).
    pub camera_from_left: Isometry3<f64>,
    /// The model point (probe frame, mm).
    pub point: Point3<f64>,
    /// The observed distorted pixel.
    pub observed: Point2<f64>,
}

impl ReprojectionResidual {
    /// The predicted pixel and `∂pixel/∂x` at pose parameters `x`; `None` if the point cannot be projected.
    pub fn project(&self, x: &Vector6<f64>) -> Option<(Point2<f64>, Matrix2x6<f64>)> {
        let (p_left, j_pose, _) = transform_point_with_jacobians(x, &self.point);
        let p_cam = self.camera_from_left * p_left;
        let (px, dp) = self.camera.project_with_point_jacobian(&p_cam).ok()?;
        let r = self.camera_from_left.rotation.to_rotation_matrix();
        Some((px, dp * r.matrix() * j_pose))
    }
}

impl ResidualBlock for ReprojectionResidual {
    fn num_residuals(&self) -> usize {
        2
    }

    fn parameter_block_sizes(&self) -> &[usize] {
        &[6]
    }

    fn evaluate(
        &self,
        params: &[&[f64]],
        residuals: &mut [f64],
        jacobians: Option<&mut [&mut [f64]]>,
    ) -> bool {
        let Some(p) = params.first().filter(|p| p.len() == 6) else {
            return false;
        };
        let x = Vector6::from_column_slice(p);
        let Some((px, j)) = self.project(&x) else {
            return false;
        };
        residuals[0] = px.x - self.observed.x;
        residuals[1] = px.y - self.observed.y;
        if let Some(jac) = jacobians
            && let Some(j0) = jac.first_mut()
        {
            write_row_major(&j, j0);
        }
        true
    }
}

/// One residual per single-image observation of `ids`.
fn residuals_for(
    rig: &StereoRig,
    marker: &ProbeMarker,
    observations: &MarkerObservations,
    ids: &[u32],
) -> Vec<ReprojectionResidual> {
    let mut out = Vec::new();
    for &id in ids {
        let (Some(o), Some(mp)) = (observations.get(id), marker.point(id)) else {
            continue;
        };
        for (side, camera, camera_from_left) in [
            (Side::Left, &rig.left, Isometry3::identity()),
            (Side::Right, &rig.right, rig.right_from_left),
        ] {
            if let Some(px) = o.pixel(side) {
                out.push(ReprojectionResidual {
                    camera: camera.clone(),
                    camera_from_left,
                    point: mp.position,
                    observed: px,
                });
            }
        }
    }
    out
}

/// RMS (px, per observation: `sqrt(mean |r|²)`) of the reprojection residuals of the observations of `ids` at
/// `camera_from_probe`; points that cannot be projected are left out (NaN when none can).
pub fn reprojection_rms(
    rig: &StereoRig,
    marker: &ProbeMarker,
    observations: &MarkerObservations,
    ids: &[u32],
    camera_from_probe: &Isometry3<f64>,
) -> f64 {
    let x = params_from_isometry(camera_from_probe);
    let (mut sum, mut n) = (0.0, 0usize);
    for r in residuals_for(rig, marker, observations, ids) {
        if let Some((px, _)) = r.project(&x) {
            sum += (px - r.observed).norm_squared();
            n += 1;
        }
    }
    if n == 0 {
        f64::NAN
    } else {
        (sum / n as f64).sqrt()
    }
}

/// The Cramér-Rao bound of `[rvec, tvec]` of `camera_from_probe` for the given observations (which ids on which
/// side; the pixel values are not used) at the pose `camera_from_probe`, for corner noise `sigma_px` per axis:
/// `σ² (Σ JᵀJ)⁻¹`. `None` when singular or a point cannot be projected.
pub fn cramer_rao_bound(
    rig: &StereoRig,
    marker: &ProbeMarker,
    observations: &MarkerObservations,
    camera_from_probe: &Isometry3<f64>,
    sigma_px: f64,
) -> Option<Matrix6<f64>> {
    let x = params_from_isometry(camera_from_probe);
    let ids: Vec<u32> = observations.points().iter().map(|p| p.id).collect();
    let mut info = Matrix6::zeros();
    for r in residuals_for(rig, marker, observations, &ids) {
        let (_, j) = r.project(&x)?;
        info += j.transpose() * j;
    }
    info.try_inverse().map(|c| c * (sigma_px * sigma_px))
}

/// The starting pose (see the module documentation), or why there is none.
fn start_pose(
    rig: &StereoRig,
    marker: &ProbeMarker,
    observations: &MarkerObservations,
    config: &PoseConfig,
) -> Result<Option<Isometry3<f64>>> {
    let stereo = paper::stereo_points(rig, marker, observations, config.max_epipolar_px);
    if stereo.len() >= MIN_STEREO_POINTS {
        let unweighted = PoseConfig {
            weighted_registration: false,
            // The start only needs a pose: no conditioning limit on it.
            max_position_sd_mm: f64::MAX,
            max_rotation_sd_rad: f64::MAX,
            ..config.clone()
        };
        if let PoseOutcome::Tracked(p) =
            paper::register_points(rig, marker, observations, &stereo, &unweighted)?
        {
            return Ok(Some(p.camera_from_probe));
        }
    }
    // One camera: the face with the most points in the camera with the most observations.
    let side = if observations.num_on(Side::Left) >= observations.num_on(Side::Right) {
        Side::Left
    } else {
        Side::Right
    };
    type FacePoints = (usize, Vec<Point2<f64>>, Vec<Point2<f64>>);
    let mut best: Option<FacePoints> = None;
    for (fi, face) in marker.faces.iter().enumerate() {
        let (mut f, mut px) = (Vec::new(), Vec::new());
        for o in observations.points() {
            if let (Some(local), Some(p)) = (face.local_id(o.id), o.pixel(side))
                && let Some(q) = face.face_point(local)
            {
                f.push(q);
                px.push(p);
            }
        }
        if best.as_ref().is_none_or(|b| f.len() > b.1.len()) {
            best = Some((fi, f, px));
        }
    }
    let Some((fi, f, px)) = best else {
        return Ok(None);
    };
    let camera = match side {
        Side::Left => &rig.left,
        Side::Right => &rig.right,
    };
    let Some(cam_from_face) = planar_pose(camera, &f, &px) else {
        return Ok(None);
    };
    let cam_from_probe = cam_from_face * marker.faces[fi].probe_from_face.inverse();
    Ok(Some(match side {
        Side::Left => cam_from_probe,
        Side::Right => rig.right_from_left.inverse() * cam_from_probe,
    }))
}

/// The optimal method on a frame's observations (see the module documentation).
pub fn estimate(
    rig: &StereoRig,
    marker: &ProbeMarker,
    observations: &MarkerObservations,
    config: &PoseConfig,
) -> Result<PoseOutcome> {
    if observations.is_empty() {
        return Ok(PoseOutcome::NotTracked(NotTracked::NoMarker));
    }
    // Drop stereo pairs that disagree with the epipolar geometry (one side has a wrong id or a bad corner).
    let mut obs = observations.clone();
    for o in observations.points() {
        if let (Some(l), Some(r)) = (o.left, o.right) {
            match rig.epipolar_distance(&l, &r) {
                Ok(d) if d <= config.max_epipolar_px => {}
                _ => {
                    obs.clear(o.id, Side::Left);
                    obs.clear(o.id, Side::Right);
                }
            }
        }
    }
    let ids: Vec<u32> = obs
        .points()
        .iter()
        .map(|p| p.id)
        .filter(|id| marker.point(*id).is_some())
        .collect();
    let stereo = obs.num_stereo();
    let needed = if stereo >= MIN_STEREO_POINTS {
        MIN_STEREO_POINTS
    } else {
        MIN_POSE_POINTS
    };
    if ids.len() < needed {
        return Ok(PoseOutcome::NotTracked(NotTracked::TooFewPoints {
            what: "points",
            got: ids.len(),
            needed,
        }));
    }
    let model: Vec<Point3<f64>> = ids
        .iter()
        .filter_map(|id| marker.point(*id).map(|p| p.position))
        .collect();
    let spread_mm = line_spread_mm(&model);
    if spread_mm < MIN_POINT_SPREAD_MM {
        return Ok(PoseOutcome::NotTracked(NotTracked::Collinear { spread_mm }));
    }
    let Some(start) = start_pose(rig, marker, &obs, config)? else {
        return Ok(PoseOutcome::NotTracked(NotTracked::IllConditioned {
            detail: "no starting pose (degenerate points)".into(),
        }));
    };
    let first = refine(rig, marker, &obs, &ids, start, config)?;
    let PoseOutcome::Tracked(pose) = &first else {
        return Ok(first);
    };
    // One round of outlier rejection: observations far from their reprojection are dropped and the pose refitted.
    let x = params_from_isometry(&pose.camera_from_probe);
    let limit = OUTLIER_PX.max(OUTLIER_SIGMAS * config.corner_sigma_px);
    let mut cleaned = obs.clone();
    let mut dropped = 0;
    for o in obs.points() {
        let Some(mp) = marker.point(o.id) else {
            continue;
        };
        for (side, camera, c_from_l) in [
            (Side::Left, &rig.left, Isometry3::identity()),
            (Side::Right, &rig.right, rig.right_from_left),
        ] {
            if let Some(px) = o.pixel(side) {
                let r = ReprojectionResidual {
                    camera: camera.clone(),
                    camera_from_left: c_from_l,
                    point: mp.position,
                    observed: px,
                };
                if r.project(&x).is_none_or(|(q, _)| (q - px).norm() > limit) {
                    cleaned.clear(o.id, side);
                    dropped += 1;
                }
            }
        }
    }
    if dropped == 0 {
        return Ok(first);
    }
    let ids: Vec<u32> = cleaned.points().iter().map(|p| p.id).collect();
    if ids.len() < needed {
        return Ok(PoseOutcome::NotTracked(NotTracked::TooFewPoints {
            what: "points after outlier rejection",
            got: ids.len(),
            needed,
        }));
    }
    refine(rig, marker, &cleaned, &ids, pose.camera_from_probe, config)
}

/// Minimises the reprojection error of `ids` from `start` and reports the pose with its covariance.
pub fn refine(
    rig: &StereoRig,
    marker: &ProbeMarker,
    observations: &MarkerObservations,
    ids: &[u32],
    start: Isometry3<f64>,
    config: &PoseConfig,
) -> Result<PoseOutcome> {
    let residuals = residuals_for(rig, marker, observations, ids);
    let m = 2 * residuals.len();
    let loss = match config.huber_k {
        Some(k) => Loss::Huber(k * config.corner_sigma_px),
        None => Loss::Squared,
    };
    let mut problem = Problem::new();
    let block = problem.add_parameter_block(params_from_isometry(&start).as_slice());
    for r in &residuals {
        problem.add_residual_block(r.clone(), &[block], loss)?;
    }
    let summary = lsq::solve(&mut problem, &SolverOptions::default())?;
    if !summary.final_cost.is_finite() {
        return Ok(PoseOutcome::NotTracked(NotTracked::IllConditioned {
            detail: format!("the solver stopped: {:?}", summary.termination),
        }));
    }
    let (variance, sigma_source) = match config.sigma {
        SigmaSource::Known => (
            VarianceScale::Known(config.corner_sigma_px * config.corner_sigma_px),
            SigmaSource::Known,
        ),
        SigmaSource::Estimated if m > 6 => (VarianceScale::Estimated, SigmaSource::Estimated),
        SigmaSource::Estimated => {
            return Ok(PoseOutcome::NotTracked(NotTracked::TooFewPoints {
                what: "residuals to estimate sigma",
                got: m,
                needed: 7,
            }));
        }
    };
    let cov = match lsq::covariance(
        &problem,
        &[block],
        &CovarianceOptions {
            variance,
            ..CovarianceOptions::default()
        },
    ) {
        Ok(c) => c,
        Err(e) => {
            return Ok(PoseOutcome::NotTracked(NotTracked::IllConditioned {
                detail: e.to_string(),
            }));
        }
    };
    let cm = cov.matrix();
    let covariance = Matrix6::from_fn(|r, c| 0.5 * (cm[(r, c)] + cm[(c, r)]));
    if let Some(reason) = conditioning_failure(&covariance, config) {
        return Ok(PoseOutcome::NotTracked(reason));
    }
    let x = Vector6::from_column_slice(problem.values(block)?);
    let camera_from_probe = isometry_from_params(&x);
    let rms = reprojection_rms(rig, marker, observations, ids, &camera_from_probe);
    if !(rms <= OUTLIER_PX.max(OUTLIER_SIGMAS * config.corner_sigma_px)) {
        return Ok(PoseOutcome::NotTracked(NotTracked::IllConditioned {
            detail: format!(
                "reprojection RMS {rms:.2} px: no pose fits the observations (a wrong start or ids)"
            ),
        }));
    }
    Ok(PoseOutcome::Tracked(PoseEstimate {
        method: PoseMethod::Optimal,
        camera_from_probe,
        covariance,
        sigma_px: cov.variance_factor().sqrt(),
        sigma_source,
        fre_mm: None,
        reprojection_rms_px: reprojection_rms(rig, marker, observations, ids, &camera_from_probe),
        points_used: ids.len(),
        observations_used: residuals.len(),
        ids: ids.to_vec(),
    }))
}
