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
//! x̂ = argmin Σ ρ(|r_ik|²)                                   (Levenberg-Marquardt, lusar_geometry::lsq's rules)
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
//! The paper's closed form (unweighted absolute orientation, [`lusar_geometry::registration`]) on the stereo points
//! triangulated by the midpoint of their rays, when at least 3 non-collinear stereo points are usable; otherwise (one camera only, or too few
//! stereo pairs) the homography of the face with the most points in the camera with the most observations
//! (`planar_pose`), mapped to the left frame.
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
use lusar_geometry::lsq::{Loss, ResidualBlock, write_row_major};
use lusar_geometry::registration::register_rigid;
use lusar_geometry::transform::{
    isometry_from_params, params_from_isometry, transform_point_with_jacobians,
};
use lusar_models::marker::ProbeMarker;
use nalgebra::{Isometry3, Matrix2x6, Matrix3, Matrix6, Point2, Point3, Vector6};

use crate::error::Result;
use crate::observation::{MarkerObservations, Side};
use crate::planar_pose::planar_pose;
use crate::pose::{
    MIN_POINT_SPREAD_MM, MIN_POSE_POINTS, NotTracked, PoseConfig, PoseEstimate, PoseMethod,
    PoseOutcome, SigmaSource, conditioning_failure, line_spread_mm,
};
use crate::triangulate_register::MIN_STEREO_POINTS;

/// An observation farther than this (px) from its reprojection at the fitted pose is a misplaced or misidentified
/// corner (a square is ~10 px on the narrow rig): it is dropped and the pose refitted once.
pub(crate) const OUTLIER_PX: f64 = 1.0;
/// ... or farther than this many corner-noise σ, when that is larger.
pub(crate) const OUTLIER_SIGMAS: f64 = 6.0;

// Levenberg-Marquardt of [`refine`]: the defaults of `lusar_geometry::lsq::SolverOptions` (whose general machinery
// the pose used before; the same rules on one fixed-size 6-parameter block are several times faster).
/// Most iterations (accepted and rejected steps); from the paper's closed form 3-5 suffice.
const LM_MAX_ITERATIONS: usize = 100;
/// Stop when an accepted step lowers the cost by at most this fraction of it.
const LM_FUNCTION_TOLERANCE: f64 = 1e-10;
/// Stop when the step is this small relative to the parameters.
const LM_PARAMETER_TOLERANCE: f64 = 1e-10;
/// Stop when the largest gradient component is this small.
const LM_GRADIENT_TOLERANCE: f64 = 1e-10;
/// First damping `λ` (relative to the clamped diagonal of `JᵀJ`).
const LM_INITIAL_LAMBDA: f64 = 1e-4;
/// Smallest damping after a good step.
const LM_MIN_LAMBDA: f64 = 1e-16;
/// Give up when the damping exceeds this (no step lowers the cost).
const LM_MAX_LAMBDA: f64 = 1e16;
/// The damping's diagonal is clamped to `[LM_MIN_DIAGONAL, LM_MAX_DIAGONAL]`.
const LM_MIN_DIAGONAL: f64 = 1e-6;
/// See [`LM_MIN_DIAGONAL`].
const LM_MAX_DIAGONAL: f64 = 1e32;
/// A step is accepted when the cost falls by more than this fraction of the model's predicted decrease.
const LM_MIN_RELATIVE_DECREASE: f64 = 1e-3;
/// Smallest relative pivot of the damped step's factorisation.
const LM_STEP_MIN_RELATIVE_PIVOT: f64 = 1e-14;
/// Rays whose directions' squared sine is below this are parallel (no midpoint): 1e-12 is ~1 µrad.
const PARALLEL_RAYS: f64 = 1e-12;
/// Smallest relative pivot of the covariance's factorisation: below it a parameter is a linear combination of the
/// others to ~12 digits and the covariance would have ~4 significant digits left (`lsq::CovarianceOptions`).
const COVARIANCE_MIN_RELATIVE_PIVOT: f64 = 1e-12;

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
pub(crate) fn start_pose(
    rig: &StereoRig,
    marker: &ProbeMarker,
    observations: &MarkerObservations,
) -> Option<Isometry3<f64>> {
    // The paper's closed form (unweighted absolute orientation) on midpoint-triangulated stereo points: the start
    // needs no covariance and no refined triangulation, only a pose in the minimum's basin. Pairs were already
    // checked against the epipolar geometry.
    let (mut model, mut measured) = (Vec::new(), Vec::new());
    for o in observations.points() {
        if let (Some(l), Some(r), Some(mp)) = (o.left, o.right, marker.point(o.id))
            && let Some(p) = midpoint(rig, &l, &r)
        {
            model.push(mp.position);
            measured.push(p);
        }
    }
    if model.len() >= MIN_STEREO_POINTS
        && line_spread_mm(&model) >= MIN_POINT_SPREAD_MM
        && let Ok(fit) = register_rigid(&model, &measured)
    {
        return Some(fit.a_from_b);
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
    let (fi, f, px) = best?;
    let camera = match side {
        Side::Left => &rig.left,
        Side::Right => &rig.right,
    };
    let cam_from_face = planar_pose(camera, &f, &px)?;
    let cam_from_probe = cam_from_face * marker.faces[fi].probe_from_face.inverse();
    Some(match side {
        Side::Left => cam_from_probe,
        Side::Right => rig.right_from_left.inverse() * cam_from_probe,
    })
}

/// The midpoint of the shortest segment between the rays of a stereo pair (left-camera frame); `None` when a
/// pixel cannot be undistorted, the rays are parallel or the point is not in front of both cameras.
fn midpoint(rig: &StereoRig, left: &Point2<f64>, right: &Point2<f64>) -> Option<Point3<f64>> {
    let a = rig.left.undistort_ray(left).ok()?;
    let rl = rig.right_from_left.rotation.inverse();
    // Right camera centre and ray in the left frame.
    let c = -(rl * rig.right_from_left.translation.vector);
    let b = rl * rig.right.undistort_ray(right).ok()?;
    let (aa, ab, bb, ac, bc) = (a.dot(&a), a.dot(&b), b.dot(&b), a.dot(&c), b.dot(&c));
    let d = aa * bb - ab * ab;
    if !(d > PARALLEL_RAYS * aa * bb) {
        return None;
    }
    // Minimise |s a − (c + u b)|².
    let s = (bb * ac - ab * bc) / d;
    let u = (ab * ac - aa * bc) / d;
    (s > 0.0 && u > 0.0).then(|| Point3::from(0.5 * (a * s + c + b * u)))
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
    let Some(start) = start_pose(rig, marker, &obs) else {
        return Ok(PoseOutcome::NotTracked(NotTracked::IllConditioned {
            detail: "no starting pose (degenerate points)".into(),
            source: None,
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
    let rays = rays_for(rig, marker, observations, ids);
    let m = 2 * rays.len();
    let loss = match config.huber_k {
        Some(k) => Loss::Huber(k * config.corner_sigma_px),
        None => Loss::Squared,
    };
    let variance_of = |cost: f64| match config.sigma {
        SigmaSource::Known => Some((
            config.corner_sigma_px * config.corner_sigma_px,
            SigmaSource::Known,
        )),
        SigmaSource::Estimated if m > 6 => {
            Some((2.0 * cost / (m - 6) as f64, SigmaSource::Estimated))
        }
        SigmaSource::Estimated => None,
    };
    let (x, eqs) = match solve_lm(&rays, params_from_isometry(&start), loss) {
        Ok(s) => s,
        Err(detail) => {
            return Ok(PoseOutcome::NotTracked(NotTracked::IllConditioned {
                detail: detail.into(),
                source: None,
            }));
        }
    };
    let Some((variance, sigma_source)) = variance_of(eqs.cost) else {
        return Ok(PoseOutcome::NotTracked(NotTracked::TooFewPoints {
            what: "residuals to estimate sigma",
            got: m,
            needed: 7,
        }));
    };
    let Some(information_inv) = cholesky_inverse6(&eqs.h) else {
        return Ok(PoseOutcome::NotTracked(NotTracked::IllConditioned {
            detail: "the normal equations are singular: the pose is unobservable from these points"
                .into(),
            source: None,
        }));
    };
    let c = information_inv * variance;
    let covariance = Matrix6::from_fn(|r, k| 0.5 * (c[(r, k)] + c[(k, r)]));
    if let Some(reason) = conditioning_failure(&covariance, config) {
        return Ok(PoseOutcome::NotTracked(reason));
    }
    let camera_from_probe = isometry_from_params(&x);
    // RMS of the plain (not robustified) residuals at the solution: every ray was projected there.
    let rms = (eqs.squared_px / rays.len().max(1) as f64).sqrt();
    if !(rms <= OUTLIER_PX.max(OUTLIER_SIGMAS * config.corner_sigma_px)) {
        return Ok(PoseOutcome::NotTracked(NotTracked::IllConditioned {
            detail: format!(
                "reprojection RMS {rms:.2} px: no pose fits the observations (a wrong start or ids)"
            ),
            source: None,
        }));
    }
    Ok(PoseOutcome::Tracked(PoseEstimate {
        method: PoseMethod::StereoReprojection,
        camera_from_probe,
        covariance,
        sigma_px: variance.sqrt(),
        sigma_source,
        fre_mm: None,
        reprojection_rms_px: rms,
        points_used: ids.len(),
        observations_used: rays.len(),
        ids: ids.to_vec(),
    }))
}

/// One single-image observation prepared for [`solve_lm`]: the camera, its pose from the left camera (with the
/// rotation as a matrix, used by every Jacobian), the model point and the observed pixel.
pub(crate) struct Ray<'a> {
    pub(crate) camera: &'a CameraModel,
    pub(crate) camera_from_left: Isometry3<f64>,
    pub(crate) rotation: Matrix3<f64>,
    pub(crate) point: Point3<f64>,
    pub(crate) observed: Point2<f64>,
}

/// One [`Ray`] per single-image observation of `ids` (the order of [`residuals_for`]).
pub(crate) fn rays_for<'a>(
    rig: &'a StereoRig,
    marker: &ProbeMarker,
    observations: &MarkerObservations,
    ids: &[u32],
) -> Vec<Ray<'a>> {
    let mut out = Vec::with_capacity(2 * ids.len());
    let right_rotation = *rig.right_from_left.rotation.to_rotation_matrix().matrix();
    for &id in ids {
        let (Some(o), Some(mp)) = (observations.get(id), marker.point(id)) else {
            continue;
        };
        for (side, camera, camera_from_left, rotation) in [
            (
                Side::Left,
                &rig.left,
                Isometry3::identity(),
                Matrix3::identity(),
            ),
            (Side::Right, &rig.right, rig.right_from_left, right_rotation),
        ] {
            if let Some(px) = o.pixel(side) {
                out.push(Ray {
                    camera,
                    camera_from_left,
                    rotation,
                    point: mp.position,
                    observed: px,
                });
            }
        }
    }
    out
}

/// The Gauss-Newton normal equations of the (robustified) residuals at one pose.
pub(crate) struct Normal {
    /// `½ Σ ρ(|r|²)`.
    pub(crate) cost: f64,
    /// `Σ |r|²` of the plain residuals (px²).
    pub(crate) squared_px: f64,
    /// `J̃ᵀJ̃`.
    pub(crate) h: Matrix6<f64>,
    /// `J̃ᵀr̃` (the gradient of the cost).
    pub(crate) g: Vector6<f64>,
}

/// The normal equations at pose parameters `x`; `None` when a point cannot be projected or a value is not finite.
fn linearize(rays: &[Ray], x: &Vector6<f64>, loss: Loss) -> Option<Normal> {
    let mut n = Normal {
        cost: 0.0,
        squared_px: 0.0,
        h: Matrix6::zeros(),
        g: Vector6::zeros(),
    };
    for ray in rays {
        let (p_left, j_pose, _) = transform_point_with_jacobians(x, &ray.point);
        let p_cam = ray.camera_from_left * p_left;
        let (px, dp) = ray.camera.project_with_point_jacobian(&p_cam).ok()?;
        let mut j: Matrix2x6<f64> = dp * ray.rotation * j_pose;
        let mut r = px - ray.observed;
        let s = r.norm_squared();
        let (rho, rho1) = loss.evaluate(s);
        n.cost += 0.5 * rho;
        n.squared_px += s;
        if !loss.is_squared() {
            let w = rho1.sqrt();
            r *= w;
            j *= w;
        }
        n.h += j.transpose() * j;
        n.g += j.transpose() * r;
    }
    (n.cost.is_finite() && n.h.iter().all(|v| v.is_finite())).then_some(n)
}

/// Levenberg-Marquardt on the 6 pose parameters from `x`, with the update, damping and stopping rules of
/// `lusar_geometry::lsq::solve` at its default options (the constants below), specialised to one 6-parameter
/// block (fixed-size matrices, no boxed residuals). Returns the solution and its normal equations (for the
/// covariance), or why it failed.
pub(crate) fn solve_lm(
    rays: &[Ray],
    mut x: Vector6<f64>,
    loss: Loss,
) -> std::result::Result<(Vector6<f64>, Normal), &'static str> {
    let mut eqs = linearize(rays, &x, loss)
        .ok_or("the starting pose cannot be evaluated (a point projects behind a camera)")?;
    let mut lambda = LM_INITIAL_LAMBDA;
    let mut nu = 2.0;
    if eqs.g.amax() <= LM_GRADIENT_TOLERANCE {
        return Ok((x, eqs));
    }
    for _ in 0..LM_MAX_ITERATIONS {
        let scaling =
            Vector6::from_fn(|i, _| eqs.h[(i, i)].clamp(LM_MIN_DIAGONAL, LM_MAX_DIAGONAL));
        let mut a = eqs.h;
        for i in 0..6 {
            a[(i, i)] += lambda * scaling[i];
        }
        let step = cholesky6(&a, LM_STEP_MIN_RELATIVE_PIVOT).map(|l| solve_cholesky6(&l, &-eqs.g));
        let mut accepted = None;
        if let Some(step) = step.filter(|s| s.iter().all(|v| v.is_finite())) {
            if step.norm() <= LM_PARAMETER_TOLERANCE * (x.norm() + LM_PARAMETER_TOLERANCE) {
                return Ok((x, eqs));
            }
            // Decrease predicted by the model: ½ (λ δᵀDδ − gᵀδ).
            let predicted = 0.5
                * (0..6)
                    .map(|i| lambda * scaling[i] * step[i] * step[i] - eqs.g[i] * step[i])
                    .sum::<f64>();
            let x_trial = x + step;
            if let Some(trial) = linearize(rays, &x_trial, loss)
                && predicted > 0.0
            {
                let actual = eqs.cost - trial.cost;
                let rho = actual / predicted;
                if rho > LM_MIN_RELATIVE_DECREASE {
                    accepted = Some((rho, actual, x_trial, trial));
                }
            }
        }
        match accepted {
            Some((rho, actual, x_new, trial)) => {
                let previous_cost = eqs.cost;
                x = x_new;
                eqs = trial;
                lambda = (lambda * (1.0 / 3.0f64).max(1.0 - (2.0 * rho - 1.0).powi(3)))
                    .max(LM_MIN_LAMBDA);
                nu = 2.0;
                if actual <= LM_FUNCTION_TOLERANCE * previous_cost
                    || eqs.g.amax() <= LM_GRADIENT_TOLERANCE
                {
                    return Ok((x, eqs));
                }
            }
            None => {
                lambda *= nu;
                nu *= 2.0;
                if lambda > LM_MAX_LAMBDA {
                    return Err("the solver stopped: no step lowered the cost");
                }
            }
        }
    }
    // Not converged within the iterations: the best pose found (its covariance and reprojection check decide).
    Ok((x, eqs))
}

/// Cholesky factor `L` (lower) of a 6x6 symmetric matrix; `None` when a pivot falls below `min_relative_pivot`
/// of its diagonal entry (as `lusar_geometry::lsq`'s factorisation).
fn cholesky6(a: &Matrix6<f64>, min_relative_pivot: f64) -> Option<Matrix6<f64>> {
    let mut l = Matrix6::zeros();
    for j in 0..6 {
        let original = a[(j, j)];
        let d = original - (0..j).map(|k| l[(j, k)] * l[(j, k)]).sum::<f64>();
        if !(original > 0.0 && original.is_finite() && d > min_relative_pivot * original) {
            return None;
        }
        let ljj = d.sqrt();
        l[(j, j)] = ljj;
        for i in j + 1..6 {
            let s = (0..j).map(|k| l[(i, k)] * l[(j, k)]).sum::<f64>();
            l[(i, j)] = (a[(i, j)] - s) / ljj;
        }
    }
    Some(l)
}

/// Solves `L Lᵀ x = b`.
fn solve_cholesky6(l: &Matrix6<f64>, b: &Vector6<f64>) -> Vector6<f64> {
    let mut y = *b;
    for i in 0..6 {
        let s = (0..i).map(|k| l[(i, k)] * y[k]).sum::<f64>();
        y[i] = (y[i] - s) / l[(i, i)];
    }
    for i in (0..6).rev() {
        let s = (i + 1..6).map(|k| l[(k, i)] * y[k]).sum::<f64>();
        y[i] = (y[i] - s) / l[(i, i)];
    }
    y
}

/// `A⁻¹` of a symmetric positive definite 6x6 matrix by Cholesky, refused (as `lusar_geometry::lsq::covariance`
/// at its default options) when a pivot falls below [`COVARIANCE_MIN_RELATIVE_PIVOT`] of its diagonal entry.
pub(crate) fn cholesky_inverse6(a: &Matrix6<f64>) -> Option<Matrix6<f64>> {
    let l = cholesky6(a, COVARIANCE_MIN_RELATIVE_PIVOT)?;
    let mut inv = Matrix6::zeros();
    for c in 0..6 {
        let col = solve_cholesky6(&l, &Vector6::from_fn(|i, _| f64::from(u8::from(i == c))));
        inv.set_column(c, &col);
    }
    Some(inv)
}
