//! Stereo calibration: `right_from_left` from the two mono calibrations, then a joint refinement.
//! The formulation is in the [module documentation](crate::calibration).

use lusar_geometry::average::mean_pose;
use lusar_geometry::lsq::{
    BlockId, CovarianceOptions, Loss, Problem, Summary, TerminationReason, covariance, solve,
};
use lusar_geometry::stats::{k_sigma_outliers, median};
use lusar_geometry::transform::{isometry_from_params, params_from_isometry};
use nalgebra::{DMatrix, Isometry3, Point2, Vector3, Vector6};

use super::input::{CalibrationView, MIN_VIEWS, check_stereo_pairing};
use super::mono::{MonoCalibration, calibrate_mono, solver_error};
use super::options::{MonoOptions, StereoOptions};
use super::residuals::{BoardCornerResidual, RightCornerResidual};
use crate::error::{CameraError, Result};
use crate::intrinsics::{CameraModel, IntrinsicParams};
use crate::stereo::StereoRig;

/// `k` of the rule that leaves out per-view relative poses before averaging them into the initial
/// `right_from_left`: a view's relative pose is left out when its rotation angle or translation distance from the
/// first mean exceeds the median by `k` robust standard deviations. 3: the relative poses of good views agree to
/// ~0.1°, a view with a wrong pose in either camera is off by degrees.
pub(crate) const RELATIVE_POSE_OUTLIER_K: f64 = 3.0;

/// Summary statistics of the symmetric epipolar distances (px) of all corners seen in both images.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpipolarStats {
    /// Number of corner pairs.
    pub count: usize,
    /// Mean (px).
    pub mean_px: f64,
    /// Median (px).
    pub median_px: f64,
    /// RMS (px).
    pub rms_px: f64,
    /// Largest (px).
    pub max_px: f64,
}

/// One stereo view's result.
#[derive(Debug, Clone, PartialEq)]
pub struct StereoView {
    /// The view's name.
    pub name: String,
    /// Whether it was used (used by both mono calibrations).
    pub used: bool,
    /// `left_from_board` at the solution (the left mono pose for unused views).
    pub left_from_board: Isometry3<f64>,
    /// RMS (px) of the left camera's corners in use.
    pub left_rms_px: f64,
    /// RMS (px) of the right camera's corners in use.
    pub right_rms_px: f64,
}

/// The result of [`refine_stereo`] / [`calibrate_stereo`].
#[derive(Debug, Clone, PartialEq)]
pub struct StereoCalibration {
    /// Left camera.
    pub left: CameraModel,
    /// Right camera.
    pub right: CameraModel,
    /// `right_from_left` (OpenCV's `R`, `T`).
    pub right_from_left: Isometry3<f64>,
    /// Covariance of `[θ_l (10), θ_r (10), rvec (3), tvec (3)]` (zero rows for fixed parameters), poses
    /// marginalised.
    pub covariance: DMatrix<f64>,
    /// Standard deviations of the rotation vector of `right_from_left` (rad).
    pub rotation_std: Vector3<f64>,
    /// Standard deviations of `T` (board units).
    pub translation_std: Vector3<f64>,
    /// Standard deviations of the left intrinsics.
    pub left_std: IntrinsicParams,
    /// Standard deviations of the right intrinsics.
    pub right_std: IntrinsicParams,
    /// `sqrt(Σ|e|² / (N_l + N_r))` over both cameras' corners in use (OpenCV's stereo RMS, px).
    pub rms_px: f64,
    /// Corners in use, left and right.
    pub num_points: (usize, usize),
    /// The residual variance `σ̂²` (px²) scaling the covariance.
    pub variance_px2: f64,
    /// Epipolar distances of the corners in use in both images.
    pub epipolar: EpipolarStats,
    /// Per view.
    pub views: Vec<StereoView>,
    /// `right_from_left` before the joint refinement (robust mean of the per-view relative poses).
    pub initial_right_from_left: Isometry3<f64>,
    /// Views left out of that mean by `RELATIVE_POSE_OUTLIER_K` (3) MADs.
    pub initial_outlier_views: Vec<String>,
    /// The solver run.
    pub summary: Summary,
}

impl StereoCalibration {
    /// The calibrated rig.
    pub fn rig(&self) -> Result<StereoRig> {
        StereoRig::new(self.left.clone(), self.right.clone(), self.right_from_left)
    }
}

/// Mono-calibrates both cameras with `mono` options, then refines the pair ([`refine_stereo`]).
pub fn calibrate_stereo(
    left: &[CalibrationView],
    right: &[CalibrationView],
    width: u32,
    height: u32,
    mono: &MonoOptions,
    options: &StereoOptions,
) -> Result<StereoCalibration> {
    check_stereo_pairing(left, right)?;
    let l = calibrate_mono(left, width, height, mono)?;
    let r = calibrate_mono(right, width, height, mono)?;
    refine_stereo(left, right, &l, &r, options)
}

/// The robust mean of the per-view relative poses `right_from_board · left_from_board⁻¹` (views used by both),
/// and the names of the views left out.
fn initial_extrinsics(
    views: &[usize],
    names: &[&str],
    left: &MonoCalibration,
    right: &MonoCalibration,
) -> Result<(Isometry3<f64>, Vec<String>)> {
    let rel: Vec<Isometry3<f64>> = views
        .iter()
        .map(|&v| right.views[v].camera_from_board * left.views[v].camera_from_board.inverse())
        .collect();
    let err = solver_error("initial right_from_left");
    let first = mean_pose(&rel, None).map_err(&err)?;
    let angles: Vec<f64> = rel
        .iter()
        .map(|p| (first.rotation.inverse() * p.rotation).angle())
        .collect();
    let dists: Vec<f64> = rel
        .iter()
        .map(|p| (p.translation.vector - first.translation.vector).norm())
        .collect();
    let fa = k_sigma_outliers(&angles, RELATIVE_POSE_OUTLIER_K).map_err(&err)?;
    let fd = k_sigma_outliers(&dists, RELATIVE_POSE_OUTLIER_K).map_err(&err)?;
    let ma = median(&angles).map_err(&err)?;
    let md = median(&dists).map_err(&err)?;
    // One-sided: only poses farther than typical are left out.
    let out: Vec<bool> = (0..rel.len())
        .map(|i| (fa[i] && angles[i] > ma) || (fd[i] && dists[i] > md))
        .collect();
    let kept: Vec<Isometry3<f64>> = rel
        .iter()
        .zip(&out)
        .filter(|(_, o)| !**o)
        .map(|(p, _)| *p)
        .collect();
    let mean = if !kept.is_empty() {
        mean_pose(&kept, None).map_err(&err)?
    } else {
        first
    };
    let names = views
        .iter()
        .zip(&out)
        .filter(|(_, o)| **o)
        .map(|(&v, _)| names[v].to_string())
        .collect();
    Ok((mean, names))
}

/// Refines a stereo pair jointly from its mono calibrations (see the [module documentation](crate::calibration)).
///
/// Uses the views and corners each mono calibration used (a view dropped by either is left out). Errors when the
/// views do not pair up, fewer than [`MIN_VIEWS`] views are usable by both, the mono calibrations are not of these
/// views, or the solver fails.
pub fn refine_stereo(
    left: &[CalibrationView],
    right: &[CalibrationView],
    left_mono: &MonoCalibration,
    right_mono: &MonoCalibration,
    options: &StereoOptions,
) -> Result<StereoCalibration> {
    check_stereo_pairing(left, right)?;
    if left_mono.views.len() != left.len() || right_mono.views.len() != right.len() {
        return Err(CameraError::CalibrationInput(format!(
            "stereo: the mono calibrations have {} and {} views, the input {}",
            left_mono.views.len(),
            right_mono.views.len(),
            left.len()
        )));
    }
    let used: Vec<usize> = (0..left.len())
        .filter(|&v| left_mono.views[v].view_used && right_mono.views[v].view_used)
        .collect();
    if used.len() < MIN_VIEWS {
        return Err(CameraError::TooFewViews {
            needed: MIN_VIEWS,
            got: used.len(),
        });
    }
    let names: Vec<&str> = left.iter().map(|v| v.name.as_str()).collect();
    let (initial, initial_outlier_views) =
        initial_extrinsics(&used, &names, left_mono, right_mono)?;
    let err = solver_error("stereo problem");
    let mut problem = Problem::new();
    let theta_l = problem.add_parameter_block(left_mono.camera.to_params().as_slice());
    let theta_r = problem.add_parameter_block(right_mono.camera.to_params().as_slice());
    let extrinsic = problem.add_parameter_block(params_from_isometry(&initial).as_slice());
    if options.fix_intrinsics {
        problem.set_block_fixed(theta_l).map_err(&err)?;
        problem.set_block_fixed(theta_r).map_err(&err)?;
    } else {
        problem
            .set_components_fixed(theta_l, &left_mono.fixed_components)
            .map_err(&err)?;
        problem
            .set_components_fixed(theta_r, &right_mono.fixed_components)
            .map_err(&err)?;
    }
    let mut pose_ids: Vec<Option<BlockId>> = vec![None; left.len()];
    let (mut n_l, mut n_r) = (0, 0);
    for &v in &used {
        let id = problem.add_parameter_block(
            params_from_isometry(&left_mono.views[v].camera_from_board).as_slice(),
        );
        problem.mark_eliminated(id).map_err(&err)?;
        pose_ids[v] = Some(id);
        for (p, (b, q)) in left[v]
            .board_points
            .iter()
            .zip(&left[v].image_points)
            .enumerate()
        {
            if left_mono.views[v].used[p] {
                let block = BoardCornerResidual {
                    board: *b,
                    observed: *q,
                    map: left_mono.map,
                };
                problem
                    .add_residual_block(block, &[id, theta_l], Loss::Squared)
                    .map_err(&err)?;
                n_l += 1;
            }
        }
        for (p, (b, q)) in right[v]
            .board_points
            .iter()
            .zip(&right[v].image_points)
            .enumerate()
        {
            if right_mono.views[v].used[p] {
                let block = RightCornerResidual {
                    board: *b,
                    observed: *q,
                    map: right_mono.map,
                };
                problem
                    .add_residual_block(block, &[id, extrinsic, theta_r], Loss::Squared)
                    .map_err(&err)?;
                n_r += 1;
            }
        }
    }
    let summary =
        solve(&mut problem, &options.solver).map_err(solver_error("stereo bundle adjustment"))?;
    if let TerminationReason::Failed(m) = &summary.termination {
        return Err(CameraError::CalibrationSolver(format!(
            "stereo bundle adjustment failed: {m}"
        )));
    }
    let cov = covariance(
        &problem,
        &[theta_l, theta_r, extrinsic],
        &CovarianceOptions::default(),
    )
    .map_err(|e| CameraError::Solver {
        context:
            "stereo covariance (blocks: 0 left intrinsics, 1 right intrinsics, 2 right_from_left)"
                .into(),
        source: e,
    })?;
    let values = |id: BlockId| -> Result<Vec<f64>> {
        Ok(problem.values(id).map_err(solver_error("values"))?.to_vec())
    };
    let (w, h) = (left_mono.camera.width(), left_mono.camera.height());
    let full_l = left_mono.map.full(&values(theta_l)?);
    let full_r = right_mono.map.full(&values(theta_r)?);
    let left_cam = CameraModel::from_params(w, h, &IntrinsicParams::from_column_slice(&full_l))?;
    let right_cam = CameraModel::from_params(
        right_mono.camera.width(),
        right_mono.camera.height(),
        &IntrinsicParams::from_column_slice(&full_r),
    )?;
    let right_from_left = isometry_from_params(&Vector6::from_column_slice(&values(extrinsic)?));
    let mut matrix = cov.matrix().clone();
    for (offset, map) in [(0usize, left_mono.map), (10, right_mono.map)] {
        if let (Some(a), false) = (map.aspect, options.fix_intrinsics) {
            let n = matrix.nrows();
            for j in 0..n {
                matrix[(offset, j)] = a * matrix[(offset + 1, j)];
            }
            for i in 0..n {
                matrix[(i, offset)] = a * matrix[(i, offset + 1)];
            }
            matrix[(offset, offset)] = a * a * matrix[(offset + 1, offset + 1)];
        }
    }
    let sd = |i: usize| matrix[(i, i)].max(0.0).sqrt();
    let rig = StereoRig::new(left_cam.clone(), right_cam.clone(), right_from_left)?;
    // Residuals, per-view RMS and epipolar distances.
    let (mut total, mut epi) = (0.0, Vec::new());
    let mut out_views = Vec::with_capacity(left.len());
    for v in 0..left.len() {
        let Some(id) = pose_ids[v] else {
            out_views.push(StereoView {
                name: left[v].name.clone(),
                used: false,
                left_from_board: left_mono.views[v].camera_from_board,
                left_rms_px: f64::NAN,
                right_rms_px: f64::NAN,
            });
            continue;
        };
        let left_from_board = isometry_from_params(&Vector6::from_column_slice(&values(id)?));
        let right_from_board = right_from_left * left_from_board;
        let mut side = |cam: &CameraModel,
                        pose: &Isometry3<f64>,
                        view: &CalibrationView,
                        mono: &MonoCalibration|
         -> Result<f64> {
            let (mut s, mut n) = (0.0, 0usize);
            for (p, (b, q)) in view.board_points.iter().zip(&view.image_points).enumerate() {
                if mono.views[v].used[p] {
                    let e = cam.project(&(pose * b))? - q;
                    s += e.norm_squared();
                    n += 1;
                }
            }
            total += s;
            Ok((s / n.max(1) as f64).sqrt())
        };
        let left_rms_px = side(&left_cam, &left_from_board, &left[v], left_mono)?;
        let right_rms_px = side(&right_cam, &right_from_board, &right[v], right_mono)?;
        for p in 0..left[v].len() {
            if left_mono.views[v].used[p] && right_mono.views[v].used[p] {
                let ql: Point2<f64> = left[v].image_points[p];
                epi.push(rig.epipolar_distance(&ql, &right[v].image_points[p])?);
            }
        }
        out_views.push(StereoView {
            name: left[v].name.clone(),
            used: true,
            left_from_board,
            left_rms_px,
            right_rms_px,
        });
    }
    let epipolar = if epi.is_empty() {
        EpipolarStats {
            count: 0,
            mean_px: f64::NAN,
            median_px: f64::NAN,
            rms_px: f64::NAN,
            max_px: f64::NAN,
        }
    } else {
        EpipolarStats {
            count: epi.len(),
            mean_px: epi.iter().sum::<f64>() / epi.len() as f64,
            median_px: median(&epi).map_err(solver_error("epipolar statistics"))?,
            rms_px: (epi.iter().map(|d| d * d).sum::<f64>() / epi.len() as f64).sqrt(),
            max_px: epi.iter().copied().fold(0.0, f64::max),
        }
    };
    let left_std = IntrinsicParams::from_fn(|i, _| sd(i));
    let right_std = IntrinsicParams::from_fn(|i, _| sd(10 + i));
    Ok(StereoCalibration {
        left: left_cam,
        right: right_cam,
        right_from_left,
        rotation_std: Vector3::new(sd(20), sd(21), sd(22)),
        translation_std: Vector3::new(sd(23), sd(24), sd(25)),
        left_std,
        right_std,
        covariance: matrix,
        rms_px: (total / (n_l + n_r) as f64).sqrt(),
        num_points: (n_l, n_r),
        variance_px2: cov.variance_factor(),
        epipolar,
        views: out_views,
        initial_right_from_left: initial,
        initial_outlier_views,
        summary,
    })
}
