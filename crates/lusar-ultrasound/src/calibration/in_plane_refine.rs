//! Levenberg-Marquardt refinement on the in-plane error of every wire echo (PLUS's "distance to wires" idea).
//!
//! # Model
//! For a frame with `probe_from_phantom`, a wire with front point and direction `(P, D)` in probe coordinates is
//! seen in image millimetres as `f = Rᵀ (P - t)`, `d = Rᵀ D` (`probe_from_image = (R, t)`). It crosses the image
//! plane at `c = f - d · f_z / d_z`; the predicted pixel is `(c_x / sx, c_y / sy)` and the residual is the
//! prediction minus the echo (pixels, 2 per echo). Unlike the 3D error of the middle wire, this uses all three
//! echoes of each N and measures the error where it arises, in the image.
//!
//! # Jacobians
//! `∂c/∂f` and `∂c/∂d` follow from the quotient rule; `∂f/∂t = -Rᵀ`; with `Rᵀ = R(-w)`,
//! `∂(Rᵀ q)/∂w = -J_rot(-w, q)` where `J_rot(v, q) = ∂(R(v) q)/∂v` (`lusar_geometry::rotation::rotate_with_jacobian`).
//! `∂u/∂sx = -c_x / sx²`, `∂v/∂sy = -c_y / sy²`.
//!
//! # Uncertainty
//! As in [`super::refine`], `σ̂² (JᵀJ)⁻¹` with the residual variance per pixel coordinate estimated from the fit.

use lusar_geometry::lsq::{
    DEFAULT_CHECK_STEP, Loss, ResidualBlock, check_jacobians, write_row_major,
};
use lusar_geometry::rotation::rotate_with_jacobian;
use lusar_geometry::transform::params_from_isometry;
use nalgebra::{Matrix2x3, Matrix2x6, Matrix3, Point2, Vector3, Vector6};

use super::in_plane::MIN_WIRE_PLANE_SINE;
use super::refine::{RefinedCalibration, ScaleModel, solve_calibration, spacing_of};
use super::{FrameEchoes, UsCalibration};
use crate::config::phantom::PhantomDefinition;
use crate::error::{Result, UltrasoundError};

/// One echo's in-plane residual.
struct EchoResidual {
    /// Wire front point in probe coordinates (mm).
    point: Vector3<f64>,
    /// Wire direction in probe coordinates.
    direction: Vector3<f64>,
    echo: Point2<f64>,
    sizes: [usize; 2],
}

impl EchoResidual {
    /// Residual, `∂r/∂[w, t]` (2x6) and `∂r/∂[sx, sy]` (2x2 diagonal as [d/dsx of u, d/dsy of v]).
    fn eval(
        &self,
        pose: &Vector6<f64>,
        sx: f64,
        sy: f64,
    ) -> Option<([f64; 2], Matrix2x6<f64>, [f64; 2])> {
        let w = Vector3::new(pose[0], pose[1], pose[2]);
        let t = Vector3::new(pose[3], pose[4], pose[5]);
        let q = self.point - t;
        let (f, jf_neg) = rotate_with_jacobian(&(-w), &q); // f = R(-w) q, jf_neg = ∂/∂v at v = -w
        let (d, jd_neg) = rotate_with_jacobian(&(-w), &self.direction);
        if !(d.z.abs() >= MIN_WIRE_PLANE_SINE * d.norm()) {
            return None;
        }
        let s = f.z / d.z;
        let c = Vector3::new(f.x - d.x * s, f.y - d.y * s, 0.0);
        let r = [c.x / sx - self.echo.x, c.y / sy - self.echo.y];
        // ∂c/∂f and ∂c/∂d (rows: c_x, c_y)
        let dc_df = Matrix2x3::new(1.0, 0.0, -d.x / d.z, 0.0, 1.0, -d.y / d.z);
        let dc_dd = Matrix2x3::new(-s, 0.0, d.x * s / d.z, 0.0, -s, d.y * s / d.z);
        // ∂f/∂w = -jf_neg, ∂d/∂w = -jd_neg, ∂f/∂t = -Rᵀ
        let rt: Matrix3<f64> = *lusar_geometry::rotation::rotation_from_vector(&(-w)).matrix();
        let dc_dw = -(dc_df * jf_neg + dc_dd * jd_neg);
        let dc_dt = -(dc_df * rt);
        let mut j = Matrix2x6::zeros();
        j.fixed_view_mut::<2, 3>(0, 0).copy_from(&dc_dw);
        j.fixed_view_mut::<2, 3>(0, 3).copy_from(&dc_dt);
        j.row_mut(0).scale_mut(1.0 / sx);
        j.row_mut(1).scale_mut(1.0 / sy);
        Some((r, j, [-c.x / (sx * sx), -c.y / (sy * sy)]))
    }
}

impl ResidualBlock for EchoResidual {
    fn num_residuals(&self) -> usize {
        2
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
        let Some((r, j_pose, j_s)) = self.eval(&pose, sx, sy) else {
            return false;
        };
        residuals.copy_from_slice(&r);
        if let Some(j) = jacobians {
            write_row_major(&j_pose, j[0]);
            if self.sizes[1] == 1 {
                j[1][0] = j_s[0];
                j[1][1] = j_s[1];
            } else {
                j[1][0] = j_s[0];
                j[1][1] = 0.0;
                j[1][2] = 0.0;
                j[1][3] = j_s[1];
            }
        }
        r.iter().all(|v| v.is_finite())
    }
}

fn residuals_of(
    frames: &[FrameEchoes],
    phantom: &PhantomDefinition,
    scale_len: usize,
) -> Result<Vec<EchoResidual>> {
    let mut out = Vec::new();
    for f in frames {
        if f.echoes.len() != phantom.patterns.len() {
            return Err(UltrasoundError::Calibration(format!(
                "frame {}: {} echo triples for a phantom with {} patterns",
                f.frame,
                f.echoes.len(),
                phantom.patterns.len()
            )));
        }
        for (n, e) in phantom.patterns.iter().zip(&f.echoes) {
            let Some(e) = e else { continue };
            for (w, echo) in n.wires.iter().zip(e) {
                out.push(EchoResidual {
                    point: (f.probe_from_phantom * w.front).coords,
                    direction: f.probe_from_phantom * w.direction(),
                    echo: *echo,
                    sizes: [6, scale_len],
                });
            }
        }
    }
    Ok(out)
}

/// Refines a calibration by minimising the in-plane error (pixels) of every wire echo of every frame.
pub fn refine_in_plane(
    frames: &[FrameEchoes],
    phantom: &PhantomDefinition,
    initial: &UsCalibration,
    model: ScaleModel,
    loss: Loss,
) -> Result<RefinedCalibration> {
    let scale_len = if model == ScaleModel::Isotropic { 1 } else { 2 };
    let blocks = residuals_of(frames, phantom, scale_len)?;
    solve_calibration(
        initial,
        model,
        true,
        2 * blocks.len(),
        "wire echoes",
        |problem, pose, scales, _| {
            for b in blocks {
                problem.add_residual_block(b, &[pose, scales], loss)?;
            }
            Ok(())
        },
    )
}

/// The largest relative error of the in-plane residual's analytic Jacobians against central differences.
pub fn check_in_plane_jacobians(
    frames: &[FrameEchoes],
    phantom: &PhantomDefinition,
    at: &UsCalibration,
) -> Result<f64> {
    let pose = params_from_isometry(&at.probe_from_image);
    let [sx, sy] = at.spacing_mm;
    let mut worst: f64 = 0.0;
    for scales in [vec![sx, sy], vec![0.5 * (sx + sy)]] {
        for b in residuals_of(frames, phantom, scales.len())? {
            let check = check_jacobians(&b, &[pose.as_slice(), &scales], DEFAULT_CHECK_STEP)?;
            worst = worst.max(check.max_rel_error());
        }
    }
    Ok(worst)
}
