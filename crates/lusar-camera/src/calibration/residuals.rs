//! The residual blocks of mono and stereo calibration, with analytic Jacobians.
//!
//! # Residuals
//! For a board point `b` (board frame) observed at pixel `q`:
//!
//! ```text
//! left / mono:  r = π(θ, T_cb(ξ) b) − q                         blocks [ξ (6), θ (10)]
//! right:        r = π(θ_r, T_rl(η) T_cb(ξ) b) − q               blocks [ξ (6), η (6), θ_r (10)]
//! ```
//!
//! with `ξ = camera_from_board` (of the left camera for stereo) and `η = right_from_left` as `[rvec, tvec]`, `θ` the
//! intrinsics `[fx, fy, cx, cy, skew, k1, k2, p1, p2, k3]` and `π` the projection of [`crate::projection`]. The
//! Jacobians chain `∂π/∂p` (2x3), `∂π/∂θ` (2x10, [`crate::Matrix2x10`]) and the transform Jacobians of
//! `lusar_geometry::transform::transform_point_with_jacobians`.
//!
//! # Fixed aspect ratio
//! With [`IntrinsicsMap::aspect`] `= Some(a)`, the residual reads `fx = a · fy` (component 0 of the block is ignored
//! and held fixed by the caller); `∂r/∂fy` gains `a · ∂r/∂fx` and `∂r/∂fx` is zero.
//!
//! # Where a residual cannot be evaluated
//! It returns `false` (the solver then rejects the step) when the point is on or behind the camera plane or where the
//! radial mapping folds back at that radius (`1 + 3k₁r² + 5k₂r⁴ + 7k₃r⁶ ≤ 0`).

use lusar_geometry::lsq::{ResidualBlock, write_row_major};
use lusar_geometry::transform::transform_point_with_jacobians;
use nalgebra::{Matrix2, Matrix2x3, Point2, Point3, Vector2, Vector6};

use crate::distortion::Distortion;
use crate::projection::Matrix2x10;

/// How an intrinsics parameter block maps to the ten intrinsics (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct IntrinsicsMap {
    /// `Some(a)`: `fx = a · fy` (fixed aspect ratio); `None`: `fx` is component 0 of the block.
    pub aspect: Option<f64>,
}

impl IntrinsicsMap {
    /// The ten intrinsics of a block's values.
    pub fn full(&self, block: &[f64]) -> [f64; 10] {
        let mut p = [0.0; 10];
        p.copy_from_slice(&block[..10]);
        if let Some(a) = self.aspect {
            p[0] = a * p[1];
        }
        p
    }

    /// The Jacobian with respect to the block from the one with respect to the ten intrinsics.
    pub fn chain(&self, mut j: Matrix2x10) -> Matrix2x10 {
        if let Some(a) = self.aspect {
            for r in 0..2 {
                j[(r, 1)] += a * j[(r, 0)];
                j[(r, 0)] = 0.0;
            }
        }
        j
    }
}

/// The pixel of a camera-frame point with `∂pixel/∂p` (2x3) and `∂pixel/∂θ` (2x10), or `None` where the residual
/// cannot be evaluated (module documentation). No validation of `θ` (the solver explores freely).
#[inline]
pub fn project_with_jacobians(
    theta: &[f64; 10],
    p: &Point3<f64>,
) -> Option<(Vector2<f64>, Matrix2x3<f64>, Matrix2x10)> {
    if !(p.z > 0.0) {
        return None;
    }
    let dist = Distortion::from_array([theta[5], theta[6], theta[7], theta[8], theta[9]]);
    let iz = 1.0 / p.z;
    let n = Vector2::new(p.x * iz, p.y * iz);
    if !(dist.radial_mapping_slope(n.norm_squared()) > 0.0) {
        return None;
    }
    let dj = dist.distort_with_jacobians(&n);
    let (fx, fy, cx, cy, s) = (theta[0], theta[1], theta[2], theta[3], theta[4]);
    let a = Matrix2::new(fx, s, 0.0, fy);
    let (xd, yd) = (dj.distorted.x, dj.distorted.y);
    let pixel = Vector2::new(fx * xd + s * yd + cx, fy * yd + cy);
    let d_norm = Matrix2x3::new(iz, 0.0, -n.x * iz, 0.0, iz, -n.y * iz);
    let mut d_theta = Matrix2x10::zeros();
    d_theta[(0, 0)] = xd;
    d_theta[(1, 1)] = yd;
    d_theta[(0, 2)] = 1.0;
    d_theta[(1, 3)] = 1.0;
    d_theta[(0, 4)] = yd;
    d_theta
        .fixed_view_mut::<2, 5>(0, 5)
        .copy_from(&(a * dj.d_coefficients));
    Some((pixel, a * dj.d_point * d_norm, d_theta))
}

/// One board corner seen by a single camera (mono, or the left camera of a stereo pair): blocks
/// `[camera_from_board (6), intrinsics (10)]`.
#[derive(Debug, Clone)]
pub struct BoardCornerResidual {
    /// The corner in board coordinates.
    pub board: Point3<f64>,
    /// Where it was observed (pixels).
    pub observed: Point2<f64>,
    /// How the intrinsics block is read.
    pub map: IntrinsicsMap,
}

impl ResidualBlock for BoardCornerResidual {
    fn num_residuals(&self) -> usize {
        2
    }
    fn parameter_block_sizes(&self) -> &[usize] {
        &[6, 10]
    }
    fn evaluate(
        &self,
        params: &[&[f64]],
        residuals: &mut [f64],
        jacobians: Option<&mut [&mut [f64]]>,
    ) -> bool {
        let pose = Vector6::from_column_slice(params[0]);
        let (p, j_pose, _) = transform_point_with_jacobians(&pose, &self.board);
        let Some((uv, j_p, j_theta)) = project_with_jacobians(&self.map.full(params[1]), &p) else {
            return false;
        };
        residuals[0] = uv.x - self.observed.x;
        residuals[1] = uv.y - self.observed.y;
        if let Some(j) = jacobians {
            write_row_major(&(j_p * j_pose), j[0]);
            write_row_major(&self.map.chain(j_theta), j[1]);
        }
        true
    }
}

/// One board corner seen by the right camera of a stereo pair: blocks
/// `[left_from_board (6), right_from_left (6), right intrinsics (10)]`.
#[derive(Debug, Clone)]
pub struct RightCornerResidual {
    /// The corner in board coordinates.
    pub board: Point3<f64>,
    /// Where the right camera observed it (pixels).
    pub observed: Point2<f64>,
    /// How the right intrinsics block is read.
    pub map: IntrinsicsMap,
}

impl ResidualBlock for RightCornerResidual {
    fn num_residuals(&self) -> usize {
        2
    }
    fn parameter_block_sizes(&self) -> &[usize] {
        &[6, 6, 10]
    }
    fn evaluate(
        &self,
        params: &[&[f64]],
        residuals: &mut [f64],
        jacobians: Option<&mut [&mut [f64]]>,
    ) -> bool {
        let pose = Vector6::from_column_slice(params[0]);
        let extrinsic = Vector6::from_column_slice(params[1]);
        let (p_left, j_pose, _) = transform_point_with_jacobians(&pose, &self.board);
        let (p, j_extrinsic, r_extrinsic) = transform_point_with_jacobians(&extrinsic, &p_left);
        let Some((uv, j_p, j_theta)) = project_with_jacobians(&self.map.full(params[2]), &p) else {
            return false;
        };
        residuals[0] = uv.x - self.observed.x;
        residuals[1] = uv.y - self.observed.y;
        if let Some(j) = jacobians {
            write_row_major(&(j_p * r_extrinsic * j_pose), j[0]);
            write_row_major(&(j_p * j_extrinsic), j[1]);
            write_row_major(&self.map.chain(j_theta), j[2]);
        }
        true
    }
}
