//! Levenberg-Marquardt refinement of the calibration, with its covariance.
//!
//! # Model
//! Parameters: the pose of `probe_from_image` as `[rvec, tvec]` (see `lusar_geometry::transform`) and the spacing,
//! `[sx, sy]` ([`ScaleModel::Anisotropic`]), one `s = sx = sy` ([`ScaleModel::Isotropic`]) or none
//! ([`ScaleModel::Known`], the paper's case). Each wire point contributes the 3D residual
//!
//! ```text
//! r = R(w) (sx x, sy y, 0)ᵀ + t - q        (mm)
//! ```
//!
//! whose squared norm is PLUS's PRE3D². Jacobians: `∂r/∂[w, t]` from
//! `lusar_geometry::transform::transform_point_with_jacobians`, `∂r/∂sx = x R e₁`, `∂r/∂sy = y R e₂`.
//!
//! # Uncertainty
//! The covariance of `[rvec, tvec, scales]` is `σ̂² (JᵀJ)⁻¹` with `σ̂² = Σ|r|² / (3n - p)` (the residual variance per
//! coordinate); [`RefinedCalibration::pixel_covariance`] propagates it to the probe-frame position of any pixel. It
//! treats the wire points as independent with isotropic error, which the tracking error makes optimistic (errors of
//! the three points of a frame share its pose error): read it as a lower bound, and check it against
//! `reproducibility`.

use lusar_geometry::lsq::{
    BlockId, CovarianceOptions, DEFAULT_CHECK_STEP, Loss, Problem, ResidualBlock, SolverOptions,
    Summary, VarianceScale, check_jacobians, covariance, solve, write_row_major,
};
use lusar_geometry::transform::{
    isometry_from_params, params_from_isometry, transform_point_with_jacobians,
};
use nalgebra::{DMatrix, Matrix3, Matrix3x1, Point2, Point3, Vector6};

use super::{UsCalibration, WirePoint};
use crate::error::{Result, UltrasoundError};

/// Which pixel-spacing parameters are estimated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ScaleModel {
    /// The spacing is known and held fixed (the paper's rigid calibration).
    Known,
    /// One spacing for x and y.
    Isotropic,
    /// Separate spacings for x (columns) and y (rows), as PLUS estimates.
    Anisotropic,
}

/// A refined calibration with its uncertainty.
#[derive(Debug, Clone)]
pub struct RefinedCalibration {
    /// The calibration.
    pub calibration: UsCalibration,
    /// Covariance of `[rx, ry, rz, tx, ty, tz, sx, sy]` (rad², mm², (mm/px)²); rows and columns of fixed
    /// parameters are zero (both spacings for [`ScaleModel::Known`]; for [`ScaleModel::Isotropic`] the `sx`, `sy`
    /// entries are the variance of the common spacing).
    pub covariance: DMatrix<f64>,
    /// The solver's summary.
    pub summary: Summary,
}

impl RefinedCalibration {
    /// Standard deviations of `[rx, ry, rz, tx, ty, tz, sx, sy]`.
    pub fn std_devs(&self) -> [f64; 8] {
        std::array::from_fn(|i| self.covariance[(i, i)].max(0.0).sqrt())
    }

    /// The 3x3 covariance (mm²) of the probe-frame position of a pixel, propagated from the parameter covariance.
    pub fn pixel_covariance(&self, pixel: &Point2<f64>) -> Matrix3<f64> {
        let c = &self.calibration;
        let params = params_from_isometry(&c.probe_from_image);
        let p = Point3::new(pixel.x * c.spacing_mm[0], pixel.y * c.spacing_mm[1], 0.0);
        let (_, j_pose, j_point) = transform_point_with_jacobians(&params, &p);
        let mut j = DMatrix::zeros(3, 8);
        j.view_mut((0, 0), (3, 6)).copy_from(&j_pose);
        j.view_mut((0, 6), (3, 1))
            .copy_from(&(j_point.column(0) * pixel.x));
        j.view_mut((0, 7), (3, 1))
            .copy_from(&(j_point.column(1) * pixel.y));
        let cov = &j * &self.covariance * j.transpose();
        Matrix3::from_fn(|r, k| cov[(r, k)])
    }
}

/// `(sx, sy)` from a spacing parameter block of 1 (isotropic) or 2 (anisotropic) values.
pub(crate) fn spacing_of(block: &[f64]) -> Option<(f64, f64)> {
    match block {
        [s] => Some((*s, *s)),
        [sx, sy] => Some((*sx, *sy)),
        _ => None,
    }
}

/// One wire point's 3D residual.
struct WireResidual {
    pixel: Point2<f64>,
    probe: Point3<f64>,
    sizes: [usize; 2],
}

impl ResidualBlock for WireResidual {
    fn num_residuals(&self) -> usize {
        3
    }

    fn parameter_block_sizes(&self) -> &[usize] {
        &self.sizes
    }

    fn evaluate(
        &self,
        params: &[&[f64]],
        residuals: &mut [f64],
        jacobians: Option<&mut [&mut [f64]]>,
    ) -> bool {
        let pose = Vector6::from_column_slice(params[0]);
        let Some((sx, sy)) = spacing_of(params[1]) else {
            return false;
        };
        let p = Point3::new(self.pixel.x * sx, self.pixel.y * sy, 0.0);
        let (q, j_pose, rot) = transform_point_with_jacobians(&pose, &p);
        let r = q - self.probe;
        residuals.copy_from_slice(r.as_slice());
        if let Some(j) = jacobians {
            write_row_major(&j_pose, j[0]);
            let dx: Matrix3x1<f64> = rot.column(0) * self.pixel.x;
            let dy: Matrix3x1<f64> = rot.column(1) * self.pixel.y;
            if self.sizes[1] == 1 {
                write_row_major(&(dx + dy), j[1]);
            } else {
                let m = nalgebra::Matrix3x2::from_columns(&[dx, dy]);
                write_row_major(&m, j[1]);
            }
        }
        r.iter().all(|v| v.is_finite())
    }
}

/// Refines a calibration (e.g. from `solve_closed_form`) by minimising the PRE3D of every point.
pub fn refine(
    points: &[WirePoint],
    initial: &UsCalibration,
    model: ScaleModel,
    loss: Loss,
) -> Result<RefinedCalibration> {
    pre3d_problem(points, initial, model, loss, true)
}

/// The covariance of a given calibration (e.g. the closed form, PLUS's linear method) under the PRE3D model, without
/// moving it: the Jacobian is evaluated at `calibration` and the residual variance estimated from its own errors.
/// The summary reports zero iterations (`MaxIterations`).
pub fn assess(
    points: &[WirePoint],
    calibration: &UsCalibration,
    model: ScaleModel,
) -> Result<RefinedCalibration> {
    pre3d_problem(points, calibration, model, Loss::Squared, false)
}

fn pre3d_problem(
    points: &[WirePoint],
    initial: &UsCalibration,
    model: ScaleModel,
    loss: Loss,
    iterate: bool,
) -> Result<RefinedCalibration> {
    solve_calibration(
        initial,
        model,
        iterate,
        3 * points.len(),
        "wire points",
        |problem, pose, scales, scale_len| {
            for p in points {
                problem.add_residual_block(
                    WireResidual {
                        pixel: p.image_px,
                        probe: p.probe_mm,
                        sizes: [6, scale_len],
                    },
                    &[pose, scales],
                    loss,
                )?;
            }
            Ok(())
        },
    )
}

/// The calibration problem shared by the objectives: a pose block `[rvec, tvec]` and a spacing block (1 or 2 values,
/// fixed for [`ScaleModel::Known`]), residuals added by `add_residuals(problem, pose, scales, scale_len)`, solved,
/// with the covariance of the result (without iterations when `iterate` is false). `residual_count` scalar residuals (`what` names them in errors) must
/// outnumber the free parameters.
pub(crate) fn solve_calibration<F>(
    initial: &UsCalibration,
    model: ScaleModel,
    iterate: bool,
    residual_count: usize,
    what: &str,
    add_residuals: F,
) -> Result<RefinedCalibration>
where
    F: FnOnce(&mut Problem, BlockId, BlockId, usize) -> Result<()>,
{
    let scale_len = if model == ScaleModel::Isotropic { 1 } else { 2 };
    let free = 6 + if model == ScaleModel::Known {
        0
    } else {
        scale_len
    };
    if residual_count <= free {
        return Err(UltrasoundError::Calibration(format!(
            "{residual_count} residuals from the {what} cannot determine {free} parameters"
        )));
    }
    let mut problem = Problem::new();
    let pose =
        problem.add_parameter_block(params_from_isometry(&initial.probe_from_image).as_slice());
    let [sx, sy] = initial.spacing_mm;
    let scales = if scale_len == 1 {
        problem.add_parameter_block(&[0.5 * (sx + sy)])
    } else {
        problem.add_parameter_block(&[sx, sy])
    };
    if model == ScaleModel::Known {
        problem.set_block_fixed(scales)?;
    }
    add_residuals(&mut problem, pose, scales, scale_len)?;
    let options = SolverOptions {
        max_iterations: if iterate {
            SolverOptions::default().max_iterations
        } else {
            0
        },
        ..SolverOptions::default()
    };
    let summary = solve(&mut problem, &options)?;
    if iterate && !summary.is_converged() {
        return Err(UltrasoundError::Calibration(format!(
            "refinement on the {what} did not converge: {summary}"
        )));
    }
    let pose_values = Vector6::from_column_slice(problem.values(pose)?);
    let s = problem.values(scales)?.to_vec();
    let spacing_mm = if scale_len == 1 {
        [s[0], s[0]]
    } else {
        [s[0], s[1]]
    };
    let cov = covariance(
        &problem,
        &[pose, scales],
        &CovarianceOptions {
            variance: VarianceScale::Estimated,
            ..CovarianceOptions::default()
        },
    )?;
    Ok(RefinedCalibration {
        calibration: UsCalibration {
            probe_from_image: isometry_from_params(&pose_values),
            spacing_mm,
        },
        covariance: expand_covariance(cov.matrix(), scale_len),
        summary,
    })
}

/// Maps the solver's covariance of `[pose(6), scales(1 or 2)]` onto `[pose(6), sx, sy]` (an isotropic spacing's
/// variance appears in both `sx` and `sy` rows and columns, fully correlated).
pub(crate) fn expand_covariance(m: &DMatrix<f64>, scale_len: usize) -> DMatrix<f64> {
    let mut full = DMatrix::zeros(8, 8);
    let index = |i: usize| -> Vec<usize> {
        match i {
            0..=5 => vec![i],
            6 if scale_len == 1 => vec![6, 7],
            _ => vec![i],
        }
    };
    for i in 0..m.nrows() {
        for j in 0..m.ncols() {
            for a in index(i) {
                for b in index(j) {
                    full[(a, b)] = m[(i, j)];
                }
            }
        }
    }
    full
}

/// The largest relative error between the refinement's analytic Jacobians and central differences, over every point
/// and both scale parameterisations, evaluated at `at` (for tests and for users adding residual types).
pub fn check_refinement_jacobians(points: &[WirePoint], at: &UsCalibration) -> Result<f64> {
    let pose = params_from_isometry(&at.probe_from_image);
    let [sx, sy] = at.spacing_mm;
    let mut worst: f64 = 0.0;
    for p in points {
        for scales in [vec![sx, sy], vec![0.5 * (sx + sy)]] {
            let block = WireResidual {
                pixel: p.image_px,
                probe: p.probe_mm,
                sizes: [6, scales.len()],
            };
            let check = check_jacobians(&block, &[pose.as_slice(), &scales], DEFAULT_CHECK_STEP)?;
            worst = worst.max(check.max_rel_error());
        }
    }
    Ok(worst)
}
