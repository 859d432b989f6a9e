//! Mono calibration: closed-form start, bundle adjustment of intrinsics and board poses, covariance, outliers.
//! The formulation is in the [module documentation](crate::calibration).

use lusar_geometry::lsq::{
    BlockId, CovarianceOptions, Loss, Problem, Summary, TerminationReason, covariance, solve,
};
use lusar_geometry::transform::{isometry_from_params, params_from_isometry};
use nalgebra::{DMatrix, Isometry3, Matrix3, Matrix6, SMatrix, Vector2, Vector6};

use super::homography::board_to_image_homography;
use super::input::{
    CalibrationView, MIN_POINTS_PER_VIEW, MIN_VIEWS, check_points_inside, validate_views,
};
use super::options::MonoOptions;
use super::outliers::{DropReason, Dropped, flag_outliers};
use super::residuals::{BoardCornerResidual, IntrinsicsMap};
use super::zhang::{
    InitMethod, focal_lengths_at_principal_point, pose_from_homography, zhang_camera_matrix,
};
use crate::error::{CameraError, Result};
use crate::intrinsics::{CameraModel, INTRINSIC_NAMES, IntrinsicParams, NUM_INTRINSICS};

/// One view's result.
#[derive(Debug, Clone, PartialEq)]
pub struct MonoView {
    /// The view's name.
    pub name: String,
    /// `camera_from_board` at the solution (for a dropped view: from the last solve that used it).
    pub camera_from_board: Isometry3<f64>,
    /// Covariance of `[rvec, tvec]` of `camera_from_board` (zero for a dropped view).
    pub pose_covariance: Matrix6<f64>,
    /// RMS (px) over the view's corners in use (`sqrt(Σ|e|²/n)`).
    pub rms_px: f64,
    /// Residual `projected − observed` (px) of every point of the view, in input order (dropped ones included).
    pub residuals: Vec<Vector2<f64>>,
    /// Whether each point was used in the final solve.
    pub used: Vec<bool>,
    /// Whether the view was used in the final solve.
    pub view_used: bool,
}

/// The result of [`calibrate_mono`].
#[derive(Debug, Clone, PartialEq)]
pub struct MonoCalibration {
    /// The calibrated camera.
    pub camera: CameraModel,
    /// Covariance of the ten intrinsics `[fx, fy, cx, cy, skew, k1, k2, p1, p2, k3]` (zero rows for fixed ones; with
    /// a fixed aspect ratio `fx` carries `a²·var(fy)`).
    pub intrinsics_covariance: SMatrix<f64, 10, 10>,
    /// Standard deviations of the ten intrinsics (square roots of the diagonal).
    pub intrinsics_std: IntrinsicParams,
    /// Joint covariance of `[θ (10), ξ_v (6) for each used view in order]`, for projection uncertainty.
    pub joint_covariance: DMatrix<f64>,
    /// Indices (into [`MonoCalibration::views`]) of the views in [`MonoCalibration::joint_covariance`].
    pub joint_views: Vec<usize>,
    /// The residual variance `σ̂² = Σ|e|² / (2N − n)` (px²) that scales the covariance.
    pub variance_px2: f64,
    /// Per view.
    pub views: Vec<MonoView>,
    /// Overall RMS as OpenCV's `calibrateCamera`: `sqrt(Σ|e|² / N)` over the N corners used (px).
    pub rms_px: f64,
    /// Number of corners used.
    pub num_points: usize,
    /// What the outlier rule dropped and why.
    pub dropped: Vec<Dropped>,
    /// How the camera matrix was initialised.
    pub init_method: InitMethod,
    /// The final solver run (stop rule, iterations, costs).
    pub summary: Summary,
    /// Outlier rounds that dropped something.
    pub outlier_rounds: usize,
    /// Intrinsic components held fixed.
    pub fixed_components: Vec<usize>,
    /// How the intrinsics block maps to the ten intrinsics (fixed aspect ratio).
    pub map: IntrinsicsMap,
}

/// Maps a geometry error into the crate's, with context.
pub(crate) fn solver_error(
    context: &str,
) -> impl Fn(lusar_geometry::GeometryError) -> CameraError + '_ {
    move |e| CameraError::Solver {
        context: context.to_string(),
        source: e,
    }
}

/// The initial camera matrix and how it was found.
fn initial_camera_matrix(
    homographies: &[Matrix3<f64>],
    width: u32,
    height: u32,
    options: &MonoOptions,
) -> Result<(Matrix3<f64>, [f64; 5], InitMethod)> {
    if let Some(g) = &options.intrinsic_guess {
        if (g.width(), g.height()) != (width, height) {
            return Err(CameraError::CalibrationInput(format!(
                "intrinsic guess is for {}x{} images, the views are {width}x{height}",
                g.width(),
                g.height()
            )));
        }
        return Ok((g.k_matrix(), g.distortion().to_array(), InitMethod::Guess));
    }
    let centre = (
        0.5 * (f64::from(width) - 1.0),
        0.5 * (f64::from(height) - 1.0),
    );
    let zhang = if options.fix_principal_point {
        None
    } else {
        zhang_camera_matrix(homographies, width, height, options.fix_skew)
    };
    if let Some(mut k) = zhang {
        if options.fix_aspect_ratio {
            k[(0, 0)] = k[(1, 1)];
        }
        return Ok((k, [0.0; 5], InitMethod::Zhang));
    }
    let (fx, fy) = focal_lengths_at_principal_point(
        homographies,
        centre.0,
        centre.1,
        options.fix_aspect_ratio,
    )?;
    Ok((
        Matrix3::new(fx, 0.0, centre.0, 0.0, fy, centre.1, 0.0, 0.0, 1.0),
        [0.0; 5],
        InitMethod::CentredPrincipalPoint,
    ))
}

/// The state of a mono solve: the problem and its blocks.
struct MonoProblem {
    problem: Problem,
    intrinsics: BlockId,
    poses: Vec<Option<BlockId>>,
}

fn build_problem(
    views: &[CalibrationView],
    theta: &[f64; 10],
    poses: &[Vector6<f64>],
    active: &[Vec<bool>],
    view_active: &[bool],
    fixed: &[usize],
    map: IntrinsicsMap,
) -> Result<MonoProblem> {
    let mut problem = Problem::new();
    let intrinsics = problem.add_parameter_block(theta);
    problem
        .set_components_fixed(intrinsics, fixed)
        .map_err(solver_error("fixed intrinsics"))?;
    let mut pose_ids = Vec::with_capacity(views.len());
    for (v, view) in views.iter().enumerate() {
        if !view_active[v] {
            pose_ids.push(None);
            continue;
        }
        let id = problem.add_parameter_block(poses[v].as_slice());
        problem
            .mark_eliminated(id)
            .map_err(solver_error("pose block"))?;
        for (p, (b, q)) in view.board_points.iter().zip(&view.image_points).enumerate() {
            if active[v][p] {
                problem
                    .add_residual_block(
                        BoardCornerResidual {
                            board: *b,
                            observed: *q,
                            map,
                        },
                        &[id, intrinsics],
                        Loss::Squared,
                    )
                    .map_err(solver_error("residual block"))?;
            }
        }
        pose_ids.push(Some(id));
    }
    Ok(MonoProblem {
        problem,
        intrinsics,
        poses: pose_ids,
    })
}

/// Residuals of every point of every view at `theta`, `poses` (`None` where a point cannot be projected: reported
/// as an infinite residual, which the outlier rule always flags).
fn all_residuals(
    views: &[CalibrationView],
    theta: &[f64; 10],
    poses: &[Vector6<f64>],
) -> Vec<Vec<[f64; 2]>> {
    use lusar_geometry::lsq::ResidualBlock;
    views
        .iter()
        .zip(poses)
        .map(|(view, pose)| {
            view.board_points
                .iter()
                .zip(&view.image_points)
                .map(|(b, q)| {
                    let block = BoardCornerResidual {
                        board: *b,
                        observed: *q,
                        map: IntrinsicsMap::default(),
                    };
                    let mut r = [0.0; 2];
                    if block.evaluate(&[pose.as_slice(), theta], &mut r, None) {
                        r
                    } else {
                        [f64::INFINITY; 2]
                    }
                })
                .collect()
        })
        .collect()
}

/// Calibrates one camera from views of a planar board (see the [module documentation](crate::calibration)).
///
/// Errors: invalid input ([`validate_views`], [`check_points_inside`], options, a guess of another image size), a
/// closed form that cannot determine the focal length, too few views or points left after dropping outliers, a solver
/// failure, and
/// [`CameraError::IllConditioned`] when the normal equations are singular or a focal length's relative standard
/// deviation exceeds [`MonoOptions::max_focal_relative_sd`].
pub fn calibrate_mono(
    views: &[CalibrationView],
    width: u32,
    height: u32,
    options: &MonoOptions,
) -> Result<MonoCalibration> {
    if width == 0 || height == 0 {
        return Err(CameraError::InvalidImageSize { width, height });
    }
    validate_views(views)?;
    check_points_inside(views, width, height)?;
    options.validate()?;
    let homographies: Vec<Matrix3<f64>> = views
        .iter()
        .map(|v| board_to_image_homography(&v.name, &v.board_points, &v.image_points))
        .collect::<Result<_>>()?;
    let (k, dist, init_method) = initial_camera_matrix(&homographies, width, height, options)?;
    let mut poses = Vec::with_capacity(views.len());
    for (v, h) in views.iter().zip(&homographies) {
        let pose = pose_from_homography(&k, h).ok_or_else(|| {
            CameraError::IllConditioned(format!(
                "view {}: no board pose in front of the camera fits its homography",
                v.name
            ))
        })?;
        poses.push(params_from_isometry(&pose));
    }
    let fixed = options.fixed_components();
    let map = IntrinsicsMap {
        aspect: options.fix_aspect_ratio.then(|| k[(0, 0)] / k[(1, 1)]),
    };
    let mut theta = [
        k[(0, 0)],
        k[(1, 1)],
        k[(0, 2)],
        k[(1, 2)],
        if options.fix_skew && options.intrinsic_guess.is_none() {
            0.0
        } else {
            k[(0, 1)]
        },
        dist[0],
        dist[1],
        dist[2],
        dist[3],
        dist[4],
    ];
    let mut active: Vec<Vec<bool>> = views.iter().map(|v| vec![true; v.len()]).collect();
    let mut view_active = vec![true; views.len()];
    let mut dropped = Vec::new();
    let mut outlier_rounds = 0;
    let (mp, summary) = loop {
        let mut mp = build_problem(views, &theta, &poses, &active, &view_active, &fixed, map)?;
        let summary =
            solve(&mut mp.problem, &options.solver).map_err(solver_error("bundle adjustment"))?;
        if let TerminationReason::Failed(m) = &summary.termination {
            return Err(CameraError::CalibrationSolver(format!(
                "bundle adjustment failed: {m}"
            )));
        }
        theta.copy_from_slice(
            mp.problem
                .values(mp.intrinsics)
                .map_err(solver_error("values"))?,
        );
        for (v, id) in mp.poses.iter().enumerate() {
            if let Some(id) = id {
                poses[v] = Vector6::from_column_slice(
                    mp.problem.values(*id).map_err(solver_error("values"))?,
                );
            }
        }
        let o = &options.outliers;
        if !o.enabled || outlier_rounds >= o.max_rounds {
            break (mp, summary);
        }
        let residuals = all_residuals(views, &map.full(&theta), &poses);
        let flags = flag_outliers(&residuals, &active, &view_active, o.corner_k, o.view_k)?;
        if flags.corners.is_empty() && flags.views.is_empty() {
            break (mp, summary);
        }
        outlier_rounds += 1;
        for &(v, rms_px, threshold_px) in &flags.views {
            view_active[v] = false;
            dropped.push(Dropped {
                view: views[v].name.clone(),
                point_id: None,
                round: outlier_rounds,
                reason: DropReason::ViewOutlier {
                    rms_px,
                    threshold_px,
                },
            });
        }
        for &(v, p, residual_px, threshold_px) in &flags.corners {
            active[v][p] = false;
            dropped.push(Dropped {
                view: views[v].name.clone(),
                point_id: Some(views[v].point_ids[p]),
                round: outlier_rounds,
                reason: DropReason::CornerOutlier {
                    residual_px,
                    threshold_px,
                },
            });
        }
        let used_views = view_active.iter().filter(|&&a| a).count();
        if used_views < MIN_VIEWS {
            return Err(CameraError::TooFewViews {
                needed: MIN_VIEWS,
                got: used_views,
            });
        }
        for (v, view) in views.iter().enumerate() {
            let n = active[v].iter().filter(|&&a| a).count();
            if view_active[v] && n < MIN_POINTS_PER_VIEW {
                return Err(CameraError::TooFewPoints {
                    view: format!("{} (after dropping outlier corners)", view.name),
                    needed: MIN_POINTS_PER_VIEW,
                    got: n,
                });
            }
        }
    };
    finish(
        views,
        width,
        height,
        mp,
        summary,
        theta,
        poses,
        active,
        view_active,
        dropped,
        init_method,
        outlier_rounds,
        fixed,
        map,
        options,
    )
}

/// Covariance, residuals and the conditioning check of the final solve.
#[allow(clippy::too_many_arguments)]
fn finish(
    views: &[CalibrationView],
    width: u32,
    height: u32,
    mp: MonoProblem,
    summary: Summary,
    theta: [f64; 10],
    poses: Vec<Vector6<f64>>,
    active: Vec<Vec<bool>>,
    view_active: Vec<bool>,
    dropped: Vec<Dropped>,
    init_method: InitMethod,
    outlier_rounds: usize,
    fixed: Vec<usize>,
    map: IntrinsicsMap,
    options: &MonoOptions,
) -> Result<MonoCalibration> {
    let full = map.full(&theta);
    let camera =
        CameraModel::from_params(width, height, &IntrinsicParams::from_column_slice(&full))?;
    let joint_views: Vec<usize> = (0..views.len()).filter(|&v| view_active[v]).collect();
    let mut blocks = vec![mp.intrinsics];
    blocks.extend(joint_views.iter().filter_map(|&v| mp.poses[v]));
    let cov = covariance(&mp.problem, &blocks, &CovarianceOptions::default()).map_err(|e| match e {
        lusar_geometry::GeometryError::Numerical(m) => CameraError::IllConditioned(format!(
            "the intrinsics and poses are not all determined by the views ({m}; block 0 is the intrinsics \
             [fx, fy, cx, cy, skew, k1, k2, p1, p2, k3], blocks 1.. the board poses)"
        )),
        other => CameraError::Solver {
            context: "covariance".into(),
            source: other,
        },
    })?;
    let mut joint = cov.matrix().clone();
    if let Some(a) = map.aspect {
        // fx = a fy: row and column 0 are a times those of fy.
        let n = joint.nrows();
        for j in 0..n {
            joint[(0, j)] = a * joint[(1, j)];
        }
        for i in 0..n {
            joint[(i, 0)] = a * joint[(i, 1)];
        }
        joint[(0, 0)] = a * a * joint[(1, 1)];
    }
    let intrinsics_covariance: SMatrix<f64, 10, 10> = joint.fixed_view::<10, 10>(0, 0).into_owned();
    let intrinsics_std =
        IntrinsicParams::from_fn(|i, _| intrinsics_covariance[(i, i)].max(0.0).sqrt());
    for (i, name) in INTRINSIC_NAMES.iter().enumerate().take(2) {
        let rel = intrinsics_std[i] / full[i];
        if !(rel <= options.max_focal_relative_sd) {
            let tilt_deg = views
                .iter()
                .zip(&poses)
                .map(|(_, p)| {
                    let r = isometry_from_params(p).rotation;
                    (r * nalgebra::Vector3::z())
                        .z
                        .clamp(-1.0, 1.0)
                        .acos()
                        .to_degrees()
                })
                .fold(0.0f64, f64::max);
            return Err(CameraError::IllConditioned(format!(
                "focal length {name} = {:.2} px has a relative standard deviation of {:.2} % (limit {:.2} %); the \
                 views are too close to parallel to the image plane (largest board tilt {tilt_deg:.1}°): add views \
                 tilted by 20-45°",
                full[i],
                100.0 * rel,
                100.0 * options.max_focal_relative_sd
            )));
        }
    }
    let residuals = all_residuals(views, &full, &poses);
    let mut total = 0.0;
    let mut num_points = 0;
    let mut out_views = Vec::with_capacity(views.len());
    let mut joint_index = 0;
    for (v, view) in views.iter().enumerate() {
        let (mut s, mut n) = (0.0, 0usize);
        for (e, &a) in residuals[v].iter().zip(&active[v]) {
            if a && view_active[v] {
                s += e[0] * e[0] + e[1] * e[1];
                n += 1;
            }
        }
        total += s;
        num_points += n;
        let pose_covariance = if view_active[v] {
            let o = NUM_INTRINSICS + 6 * joint_index;
            joint_index += 1;
            joint.fixed_view::<6, 6>(o, o).into_owned()
        } else {
            Matrix6::zeros()
        };
        let rms_px = if n > 0 {
            (s / n as f64).sqrt()
        } else {
            let all: f64 = residuals[v].iter().map(|e| e[0] * e[0] + e[1] * e[1]).sum();
            (all / view.len() as f64).sqrt()
        };
        out_views.push(MonoView {
            name: view.name.clone(),
            camera_from_board: isometry_from_params(&poses[v]),
            pose_covariance,
            rms_px,
            residuals: residuals[v]
                .iter()
                .map(|e| Vector2::new(e[0], e[1]))
                .collect(),
            used: active[v].iter().map(|&a| a && view_active[v]).collect(),
            view_used: view_active[v],
        });
    }
    Ok(MonoCalibration {
        camera,
        intrinsics_covariance,
        intrinsics_std,
        joint_covariance: joint,
        joint_views,
        variance_px2: cov.variance_factor(),
        views: out_views,
        rms_px: (total / num_points.max(1) as f64).sqrt(),
        num_points,
        dropped,
        init_method,
        summary,
        outlier_rounds,
        fixed_components: fixed,
        map,
    })
}
