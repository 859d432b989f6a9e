//! The residual blocks of the joint bundle adjustment ([`super`]), with analytic Jacobians.
//!
//! # Echo residual
//! A wire with front point `P` and direction `D` (phantom frame) is carried to the image frame through
//! `camera_from_phantom = (R_φ, t_φ)`, the frame's `camera_from_probe = (R_i, t_i)` and `probe_from_image =
//! (R_ψ, t_ψ)`:
//!
//! ```text
//! P_c = R_φ P + t_φ            D_c = R_φ D
//! P_p = R_iᵀ (P_c − t_i)       D_p = R_iᵀ D_c
//! f   = R_ψᵀ (P_p − t_ψ)       d   = R_ψᵀ D_p
//! c   = f − d · f_z / d_z      (where the wire crosses the image plane z = 0, image mm)
//! r   = ((c_x / s_x − u), (c_y / s_y − v)) / σ        (pixels over the echo noise: whitened)
//! ```
//!
//! Writing `J(w, q) = ∂(R(w) q)/∂w` (`lusar_geometry::rotation::rotate_with_jacobian`) and using `Rᵀ = R(−w)`:
//! `∂(Rᵀ(q − t))/∂w = −J(−w, q − t)`, `∂/∂t = −Rᵀ`, `∂/∂q = Rᵀ`; `∂(R q + t)/∂w = J(w, q)`, `∂/∂t = I`.
//! `∂c/∂f = [[1, 0, −d_x/d_z], [0, 1, −d_y/d_z]]`, `∂c/∂d = [[−s, 0, d_x s/d_z], [0, −s, d_y s/d_z]]` with
//! `s = f_z/d_z`. The blocks are `[ψ (6), ξ_i (6), φ (6)]`, each `[rvec, tvec]`.
//!
//! # Whitening
//! [`Whitened`] divides any residual block and its Jacobians by a standard deviation, so that every class of
//! observation (corner pixels, fiducial pixels, echo pixels) enters the cost in units of its own noise.
//!
//! # Gaussian prior
//! [`GaussianPrior`] over several blocks: `r = L⁻¹ (x − x₀)` over the free components, where `Σ = L Lᵀ` is the
//! prior covariance (here the rig calibration's): `½|r|²` is the prior's negative log-likelihood.

use lusar_geometry::lsq::{ResidualBlock, write_row_major};
use lusar_geometry::rotation::{rotate_with_jacobian, rotation_from_vector};
use nalgebra::{DMatrix, DVector, Matrix2x3, Matrix3, Matrix3x6, Point2, Vector3};

use crate::calibration::in_plane::MIN_WIRE_PLANE_SINE;

/// `(R(w) q + t, ∂/∂[w, t])` for a point; with `translate = false`, `R(w) q` (a direction) and a zero `t` block.
fn forward(p: &[f64], q: &Vector3<f64>, translate: bool) -> (Vector3<f64>, Matrix3x6<f64>) {
    let w = Vector3::new(p[0], p[1], p[2]);
    let (rq, jw) = rotate_with_jacobian(&w, q);
    let mut j = Matrix3x6::zeros();
    j.fixed_view_mut::<3, 3>(0, 0).copy_from(&jw);
    if translate {
        j.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&Matrix3::identity());
        (rq + Vector3::new(p[3], p[4], p[5]), j)
    } else {
        (rq, j)
    }
}

/// `(Rᵀ (q − t), ∂/∂[w, t], Rᵀ)`; with `translate = false`, `Rᵀ q` and a zero `t` block.
fn inverse(
    p: &[f64],
    q: &Vector3<f64>,
    translate: bool,
) -> (Vector3<f64>, Matrix3x6<f64>, Matrix3<f64>) {
    let w = Vector3::new(p[0], p[1], p[2]);
    let t = Vector3::new(p[3], p[4], p[5]);
    let rt: Matrix3<f64> = *rotation_from_vector(&(-w)).matrix();
    let arg = if translate { q - t } else { *q };
    let (v, jneg) = rotate_with_jacobian(&(-w), &arg);
    let mut j = Matrix3x6::zeros();
    j.fixed_view_mut::<3, 3>(0, 0).copy_from(&(-jneg));
    if translate {
        j.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-rt));
    }
    (v, j, rt)
}

/// One wire echo's in-plane residual, whitened (see the module doc): blocks
/// `[probe_from_image, camera_from_probe, camera_from_phantom]`.
#[derive(Clone, Debug)]
pub(crate) struct EchoResidual {
    /// Wire front point (phantom frame, mm).
    pub point: Vector3<f64>,
    /// Wire direction (phantom frame).
    pub direction: Vector3<f64>,
    /// The echo (pixels).
    pub echo: Point2<f64>,
    /// Pixel spacing `[sx, sy]` (mm/px, held).
    pub spacing_mm: [f64; 2],
    /// The echo noise σ (px per axis).
    pub sigma_px: f64,
}

impl ResidualBlock for EchoResidual {
    fn num_residuals(&self) -> usize {
        2
    }

    fn parameter_block_sizes(&self) -> &[usize] {
        &[6, 6, 6]
    }

    fn evaluate(
        &self,
        params: &[&[f64]],
        residuals: &mut [f64],
        jacobians: Option<&mut [&mut [f64]]>,
    ) -> bool {
        let (psi, xi, phi) = (params[0], params[1], params[2]);
        let (pc, jpc_phi) = forward(phi, &self.point, true);
        let (dc, jdc_phi) = forward(phi, &self.direction, false);
        let (pp, jpp_xi, ri_t) = inverse(xi, &pc, true);
        let (dp, jdp_xi, _) = inverse(xi, &dc, false);
        let (f, jf_psi, rpsi_t) = inverse(psi, &pp, true);
        let (d, jd_psi, _) = inverse(psi, &dp, false);
        if !(d.z.abs() >= MIN_WIRE_PLANE_SINE * d.norm()) {
            return false;
        }
        let s = f.z / d.z;
        let (sx, sy) = (self.spacing_mm[0], self.spacing_mm[1]);
        let k = 1.0 / self.sigma_px;
        residuals[0] = ((f.x - d.x * s) / sx - self.echo.x) * k;
        residuals[1] = ((f.y - d.y * s) / sy - self.echo.y) * k;
        if let Some(j) = jacobians {
            let mut dc_df = Matrix2x3::new(1.0, 0.0, -d.x / d.z, 0.0, 1.0, -d.y / d.z);
            let mut dc_dd = Matrix2x3::new(-s, 0.0, d.x * s / d.z, 0.0, -s, d.y * s / d.z);
            for (r, scale) in [(0, k / sx), (1, k / sy)] {
                dc_df.row_mut(r).scale_mut(scale);
                dc_dd.row_mut(r).scale_mut(scale);
            }
            let j_psi = dc_df * jf_psi + dc_dd * jd_psi;
            // f depends on ξ through P_p, d through D_p.
            let a = dc_df * rpsi_t;
            let b = dc_dd * rpsi_t;
            let j_xi = a * jpp_xi + b * jdp_xi;
            let j_phi = a * ri_t * jpc_phi + b * ri_t * jdc_phi;
            write_row_major(&j_psi, j[0]);
            write_row_major(&j_xi, j[1]);
            write_row_major(&j_phi, j[2]);
        }
        residuals.iter().all(|v| v.is_finite())
    }
}

/// Any residual block divided by a standard deviation (see the module doc).
#[derive(Clone)]
pub(crate) struct Whitened<R> {
    /// The block in its own units.
    pub inner: R,
    /// Its noise σ (same units).
    pub sigma: f64,
}

impl<R: ResidualBlock> ResidualBlock for Whitened<R> {
    fn num_residuals(&self) -> usize {
        self.inner.num_residuals()
    }

    fn parameter_block_sizes(&self) -> &[usize] {
        self.inner.parameter_block_sizes()
    }

    fn evaluate(
        &self,
        params: &[&[f64]],
        residuals: &mut [f64],
        jacobians: Option<&mut [&mut [f64]]>,
    ) -> bool {
        let k = 1.0 / self.sigma;
        match jacobians {
            Some(j) => {
                if !self.inner.evaluate(params, residuals, Some(&mut *j)) {
                    return false;
                }
                for block in j.iter_mut() {
                    block.iter_mut().for_each(|v| *v *= k);
                }
            }
            None => {
                if !self.inner.evaluate(params, residuals, None) {
                    return false;
                }
            }
        }
        residuals.iter_mut().for_each(|v| *v *= k);
        true
    }
}

/// A Gaussian prior on the free components of several parameter blocks (see the module doc).
pub(crate) struct GaussianPrior {
    /// The blocks' sizes.
    pub sizes: Vec<usize>,
    /// `(block, component)` of each free component, in the prior's order.
    pub free: Vec<(usize, usize)>,
    /// The prior mean of the free components.
    pub mean: DVector<f64>,
    /// `L⁻¹`, with `Σ = L Lᵀ` over the free components.
    pub whitener: DMatrix<f64>,
}

impl ResidualBlock for GaussianPrior {
    fn num_residuals(&self) -> usize {
        self.free.len()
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
        let x = DVector::from_iterator(
            self.free.len(),
            self.free.iter().map(|&(b, c)| params[b][c]),
        );
        let r = &self.whitener * (x - &self.mean);
        residuals.copy_from_slice(r.as_slice());
        if let Some(j) = jacobians {
            for (col, &(b, c)) in self.free.iter().enumerate() {
                let d = self.sizes[b];
                for row in 0..self.free.len() {
                    j[b][row * d + c] = self.whitener[(row, col)];
                }
            }
        }
        r.iter().all(|v| v.is_finite())
    }
}
