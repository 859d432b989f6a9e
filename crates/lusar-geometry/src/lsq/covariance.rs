//! Covariance of the solution, `σ² (J̃ᵀJ̃)⁻¹` over the free parameters, through the Schur structure.

use nalgebra::DMatrix;

use super::dense::cholesky_inverse;
use super::evaluate::{Evaluator, NormalEquations};
use super::problem::{BlockId, Problem};
use super::schur::SchurSolver;
use super::solver::LinearSolver;
use super::structure::{Layout, Slot};
use crate::error::{GeometryError, Result};

/// How `(J̃ᵀJ̃)⁻¹` is scaled into a covariance.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum VarianceScale {
    /// By the residual variance estimated from the fit, `σ̂² = 2·cost / (m − n)` (m residuals, n free
    /// parameters). Needs `m > n`.
    #[default]
    Estimated,
    /// By a known measurement variance `σ²` (e.g. `0.2²` px² for corners detected to 0.2 px).
    Known(f64),
    /// Not scaled: `(J̃ᵀJ̃)⁻¹` itself, for residuals already whitened by their standard deviations.
    Unscaled,
}

/// Options of [`covariance`].
#[derive(Debug, Clone, PartialEq)]
pub struct CovarianceOptions {
    /// How the inverse is scaled. Default [`VarianceScale::Estimated`]: honest whenever the model fits the data.
    pub variance: VarianceScale,
    /// How `J̃ᵀJ̃` is inverted. Default [`LinearSolver::SchurComplement`] (the same structure as the solver);
    /// [`LinearSolver::Dense`] inverts the whole matrix, for checking.
    pub linear_solver: LinearSolver,
    /// `J̃ᵀJ̃` is declared singular when a Cholesky pivot falls below this fraction of its diagonal entry, i.e. when
    /// a parameter is a linear combination of the others to within this relative residual. 1e-12: the covariance
    /// then has at most ~4 significant digits left, so reporting it would be misleading.
    pub min_relative_pivot: f64,
}

impl Default for CovarianceOptions {
    fn default() -> Self {
        CovarianceOptions {
            variance: VarianceScale::Estimated,
            linear_solver: LinearSolver::SchurComplement,
            min_relative_pivot: 1e-12,
        }
    }
}

/// The joint covariance of some parameter blocks.
#[derive(Debug, Clone, PartialEq)]
pub struct Covariance {
    blocks: Vec<BlockId>,
    offsets: Vec<usize>,
    dims: Vec<usize>,
    matrix: DMatrix<f64>,
    variance_factor: f64,
    degrees_of_freedom: usize,
}

impl Covariance {
    /// The joint covariance matrix of the requested blocks, in the order requested (each block's components in
    /// order). Rows and columns of fixed parameters are zero.
    pub fn matrix(&self) -> &DMatrix<f64> {
        &self.matrix
    }

    /// The requested blocks, in the order of [`Covariance::matrix`].
    pub fn blocks(&self) -> &[BlockId] {
        &self.blocks
    }

    /// The cross-covariance of two requested blocks (`None` if one was not requested).
    pub fn block(&self, a: BlockId, b: BlockId) -> Option<DMatrix<f64>> {
        let i = self.blocks.iter().position(|&x| x == a)?;
        let j = self.blocks.iter().position(|&x| x == b)?;
        Some(
            self.matrix
                .view(
                    (self.offsets[i], self.offsets[j]),
                    (self.dims[i], self.dims[j]),
                )
                .into_owned(),
        )
    }

    /// The standard deviations of a requested block's components (zero for fixed ones).
    pub fn std_devs(&self, id: BlockId) -> Option<Vec<f64>> {
        let i = self.blocks.iter().position(|&x| x == id)?;
        Some(
            (0..self.dims[i])
                .map(|c| {
                    self.matrix[(self.offsets[i] + c, self.offsets[i] + c)]
                        .max(0.0)
                        .sqrt()
                })
                .collect(),
        )
    }

    /// The factor `σ²` applied to `(J̃ᵀJ̃)⁻¹`.
    pub fn variance_factor(&self) -> f64 {
        self.variance_factor
    }

    /// `m − n`: residuals minus free parameters.
    pub fn degrees_of_freedom(&self) -> usize {
        self.degrees_of_freedom
    }
}

/// The covariance of the requested blocks at the problem's current values (normally the solution of
/// [`crate::lsq::solve`]): `σ² (J̃ᵀJ̃)⁻¹`, with `J̃` the robustified Jacobian of the free parameters.
///
/// With eliminated blocks `k, l` and globals, writing `Yₖ = Vₖ⁻¹Wₖ` and `S` the reduced system:
/// `Cov(g, g) = S⁻¹`, `Cov(eₖ, g) = −Yₖ S⁻¹`, `Cov(eₖ, eₗ) = δₖₗ Vₖ⁻¹ + Yₖ S⁻¹ Yₗᵀ`.
///
/// Errors: unknown or repeated block ids, no degrees of freedom for [`VarianceScale::Estimated`], a residual
/// that cannot be evaluated, and ([`GeometryError::Numerical`]) a singular `J̃ᵀJ̃`, naming the parameter at the
/// failing pivot (one of a set of parameters the data cannot tell apart).
pub fn covariance(
    problem: &Problem,
    blocks: &[BlockId],
    options: &CovarianceOptions,
) -> Result<Covariance> {
    for (i, &id) in blocks.iter().enumerate() {
        problem.block(id)?;
        if blocks[..i].contains(&id) {
            return Err(GeometryError::InvalidArgument(format!(
                "parameter block {} requested twice",
                id.0
            )));
        }
    }
    if !(options.min_relative_pivot >= 0.0 && options.min_relative_pivot < 1.0) {
        return Err(GeometryError::InvalidArgument(format!(
            "min_relative_pivot must be in [0, 1), got {}",
            options.min_relative_pivot
        )));
    }
    let layout = Layout::new(problem, options.linear_solver)?;
    let mut eqs = NormalEquations::new(&layout);
    Evaluator::new(&layout)
        .linearize(problem, &layout, &problem.values, &mut eqs)
        .map_err(|e| e.into_error("parameters of the covariance"))?;

    let m = problem.num_residuals();
    let n = layout.num_free_parameters();
    let degrees_of_freedom = m.saturating_sub(n);
    let variance_factor = match options.variance {
        VarianceScale::Estimated => {
            if m <= n {
                return Err(GeometryError::TooFew {
                    what: "residuals (more than the free parameters)",
                    needed: n + 1,
                    got: m,
                });
            }
            2.0 * eqs.cost / degrees_of_freedom as f64
        }
        VarianceScale::Known(v) => {
            if !(v.is_finite() && v > 0.0) {
                return Err(GeometryError::InvalidArgument(format!(
                    "measurement variance must be positive, got {v}"
                )));
            }
            v
        }
        VarianceScale::Unscaled => 1.0,
    };

    let mut schur = SchurSolver::new(&layout);
    schur.factor(&layout, &eqs, None, options.min_relative_pivot).map_err(|j| {
        GeometryError::Numerical(format!(
            "the normal equations are singular: {} is (nearly) a linear combination of the parameters before it \
             and looks unobservable",
            layout.describe(j)
        ))
    })?;
    let ng = layout.n_global;
    let mut s_inv = vec![0.0; ng * ng];
    cholesky_inverse(&schur.s, ng, &mut s_inv);

    // Layout of the output.
    let mut offsets = Vec::with_capacity(blocks.len());
    let mut dims = Vec::with_capacity(blocks.len());
    let mut total = 0;
    for &id in blocks {
        offsets.push(total);
        let d = problem.blocks[id.0].dim;
        dims.push(d);
        total += d;
    }
    // Per requested eliminated block: Vₖ⁻¹ and Zₖ = Yₖ S⁻¹ restricted to its columns (dₖ × n_g).
    let mut z: Vec<Option<Vec<f64>>> = vec![None; blocks.len()];
    let mut v_inv: Vec<Option<Vec<f64>>> = vec![None; blocks.len()];
    for (bi, &id) in blocks.iter().enumerate() {
        if let Slot::Free {
            eliminated: Some(k),
            ..
        } = layout.slots[id.0]
        {
            let e = &layout.eliminated[k];
            let (dim, c) = (e.dim, e.cols.len());
            let mut vi = vec![0.0; dim * dim];
            cholesky_inverse(
                &schur.v_factor[e.v_offset..e.v_offset + dim * dim],
                dim,
                &mut vi,
            );
            let y = &schur.y[e.w_offset..e.w_offset + dim * c];
            let mut zk = vec![0.0; dim * ng];
            for i in 0..dim {
                for (p, &col) in e.cols.iter().enumerate() {
                    let yv = y[i * c + p];
                    for g in 0..ng {
                        zk[i * ng + g] += yv * s_inv[col * ng + g];
                    }
                }
            }
            v_inv[bi] = Some(vi);
            z[bi] = Some(zk);
        }
    }

    let mut matrix = DMatrix::zeros(total, total);
    for (bi, &a) in blocks.iter().enumerate() {
        for (bj, &b) in blocks.iter().enumerate().skip(bi) {
            let (oa, ob) = (offsets[bi], offsets[bj]);
            let (da, db) = (dims[bi], dims[bj]);
            // Entry (i, j) of Cov(a, b) before scaling; `fa`, `fb` are step-vector offsets.
            let entry = |i: usize, j: usize| -> f64 {
                let (
                    Slot::Free {
                        offset: fa,
                        eliminated: ea,
                    },
                    Slot::Free {
                        offset: fb,
                        eliminated: eb,
                    },
                ) = (layout.slots[a.0], layout.slots[b.0])
                else {
                    return 0.0;
                };
                let global = |offset: usize, c: usize| offset + c - layout.n_elim;
                match (ea, eb, z[bi].as_deref(), z[bj].as_deref()) {
                    (None, None, _, _) => s_inv[global(fa, i) * ng + global(fb, j)],
                    (Some(_), None, Some(za), _) => -za[i * ng + global(fb, j)],
                    (None, Some(_), _, Some(zb)) => -zb[j * ng + global(fa, i)],
                    (Some(ka), Some(kb), Some(za), _) => {
                        // Yₐ S⁻¹ Y_bᵀ = Zₐ Y_bᵀ, with Y_b over its own columns.
                        let e = &layout.eliminated[kb];
                        let c = e.cols.len();
                        let yb = &schur.y[e.w_offset + j * c..e.w_offset + (j + 1) * c];
                        let cross: f64 = yb
                            .iter()
                            .zip(&e.cols)
                            .map(|(yv, &col)| za[i * ng + col] * yv)
                            .sum();
                        let diag = match (ka == kb, v_inv[bi].as_deref()) {
                            (true, Some(vi)) => vi[i * da + j],
                            _ => 0.0,
                        };
                        diag + cross
                    }
                    // Unreachable: z is set for every requested eliminated block.
                    _ => 0.0,
                }
            };
            for i in 0..da {
                for j in 0..db {
                    let v = variance_factor * entry(i, j);
                    matrix[(oa + i, ob + j)] = v;
                    matrix[(ob + j, oa + i)] = v;
                }
            }
        }
    }
    // Fixed components have an identity placeholder in H: report zero for them.
    for (bi, &id) in blocks.iter().enumerate() {
        if matches!(layout.slots[id.0], Slot::Free { .. }) {
            for &c in &problem.blocks[id.0].fixed_components {
                matrix.row_mut(offsets[bi] + c).fill(0.0);
                matrix.column_mut(offsets[bi] + c).fill(0.0);
            }
        }
    }

    Ok(Covariance {
        blocks: blocks.to_vec(),
        offsets,
        dims,
        matrix,
        variance_factor,
        degrees_of_freedom,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lsq::solver::{SolverOptions, solve};
    use crate::lsq::testing::random_linear_problem;
    use approx::assert_relative_eq;

    #[test]
    fn matches_the_dense_inverse_with_and_without_schur() {
        let (mut p, ids, j, b) = random_linear_problem(11, 4);
        solve(&mut p, &SolverOptions::default()).unwrap();
        let inv = (j.transpose() * &j).try_inverse().unwrap();
        let r = &j * DMatrix::from_column_slice(j.ncols(), 1, &p.values) - &b;
        let sigma2 = r.norm_squared() / (j.nrows() - j.ncols()) as f64;
        for solver in [LinearSolver::SchurComplement, LinearSolver::Dense] {
            let options = CovarianceOptions {
                linear_solver: solver,
                ..Default::default()
            };
            let cov = covariance(&p, &ids, &options).unwrap();
            assert_relative_eq!(cov.variance_factor(), sigma2, max_relative = 1e-10);
            assert_relative_eq!(
                *cov.matrix(),
                &inv * sigma2,
                epsilon = 1e-12 * sigma2 * inv.amax()
            );
        }
        // A subset, in another order, and per-block standard deviations.
        let sub = [ids[5], ids[2]];
        let unscaled = CovarianceOptions {
            variance: VarianceScale::Unscaled,
            ..Default::default()
        };
        let cov = covariance(&p, &sub, &unscaled).unwrap();
        let block = cov.block(ids[5], ids[2]).unwrap();
        assert_relative_eq!(
            block,
            inv.view((14, 6), (4, 3)).into_owned(),
            epsilon = 1e-12 * inv.amax()
        );
        let sd = cov.std_devs(ids[2]).unwrap();
        assert_relative_eq!(sd[1], inv[(7, 7)].sqrt(), max_relative = 1e-10);
        assert!(cov.std_devs(ids[0]).is_none());
    }

    #[test]
    fn fixed_parameters_have_zero_covariance() {
        let (mut p, ids, _, _) = random_linear_problem(12, 3);
        p.set_components_fixed(ids[1], &[1]).unwrap();
        p.set_block_fixed(ids[3]).unwrap();
        solve(&mut p, &SolverOptions::default()).unwrap();
        let cov = covariance(&p, &ids, &CovarianceOptions::default()).unwrap();
        let m = cov.matrix();
        for i in 0..m.nrows() {
            assert_eq!(m[(4, i)], 0.0);
            assert_eq!(m[(i, 4)], 0.0);
        }
        assert!(cov.block(ids[3], ids[3]).unwrap().iter().all(|&x| x == 0.0));
        assert!(cov.std_devs(ids[1]).unwrap()[0] > 0.0);
        assert!(cov.block(ids[4], ids[4]).unwrap().iter().any(|&x| x != 0.0));
    }

    #[test]
    fn singular_problems_name_the_parameter() {
        let (mut p, _, _, _) = random_linear_problem(13, 2);
        let lonely = p.add_parameter_block(&[1.0, 2.0]);
        let err = covariance(&p, &[lonely], &CovarianceOptions::default()).unwrap_err();
        assert!(
            matches!(&err, GeometryError::Numerical(m) if m.contains(&format!("parameter block {} component 0", lonely.index()))),
            "{err}"
        );
        p.set_block_fixed(lonely).unwrap();
        assert!(covariance(&p, &[lonely], &CovarianceOptions::default()).is_ok());
        let twice = covariance(&p, &[lonely, lonely], &CovarianceOptions::default());
        assert!(matches!(twice, Err(GeometryError::InvalidArgument(_))));
        let bad = CovarianceOptions {
            variance: VarianceScale::Known(-1.0),
            ..Default::default()
        };
        assert!(matches!(
            covariance(&p, &[lonely], &bad),
            Err(GeometryError::InvalidArgument(_))
        ));
    }
}
