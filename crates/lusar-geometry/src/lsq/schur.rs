//! The Schur complement: elimination of the block-diagonal part of the (damped) normal equations, the dense
//! reduced solve over the global parameters, and back-substitution.
//!
//! With `H = [V W; Wᵀ U]` (eliminated first) and right-hand side `b = −g = [b_e; b_g]`:
//!
//! ```text
//! Yₖ = Vₖ⁻¹ Wₖ                       (per eliminated block, dₖ × cₖ)
//! S  = U − Σₖ Wₖᵀ Yₖ                 (reduced system, n_g × n_g)
//! S δ_g = b_g − Σₖ Yₖᵀ b_e,ₖ
//! δ_e,ₖ = Vₖ⁻¹ b_e,ₖ − Yₖ δ_g
//! ```

use super::dense::{cholesky_in_place, cholesky_solve, cholesky_solve_matrix};
use super::evaluate::NormalEquations;
use super::structure::Layout;

/// Factors and scratch for solving the normal equations of one [`Layout`].
#[derive(Debug, Clone)]
pub(crate) struct SchurSolver {
    /// Cholesky factors of the (damped) `Vₖ`.
    pub v_factor: Vec<f64>,
    /// `Yₖ = Vₖ⁻¹ Wₖ`.
    pub y: Vec<f64>,
    /// The reduced system and, after [`SchurSolver::factor`], its Cholesky factor.
    pub s: Vec<f64>,
    rhs: Vec<f64>,
    tmp: Vec<f64>,
}

impl SchurSolver {
    /// Scratch for `layout`.
    pub fn new(layout: &Layout) -> Self {
        let max_dim = layout.eliminated.iter().map(|e| e.dim).max().unwrap_or(0);
        SchurSolver {
            v_factor: vec![0.0; layout.v_len],
            y: vec![0.0; layout.w_len],
            s: vec![0.0; layout.n_global * layout.n_global],
            rhs: vec![0.0; layout.n_global],
            tmp: vec![0.0; max_dim],
        }
    }

    /// Eliminates and factors `H + λ diag(d)` (no damping when `damping` is `None`).
    ///
    /// Fails with the step-vector index of the first pivot that [`cholesky_in_place`] rejects.
    pub fn factor(
        &mut self,
        layout: &Layout,
        eqs: &NormalEquations,
        damping: Option<(f64, &[f64])>,
        min_relative_pivot: f64,
    ) -> Result<(), usize> {
        let ng = layout.n_global;
        self.s.copy_from_slice(&eqs.u);
        self.v_factor.copy_from_slice(&eqs.v);
        if let Some((lambda, d)) = damping {
            for i in 0..ng {
                self.s[i * ng + i] += lambda * d[layout.n_elim + i];
            }
            for e in &layout.eliminated {
                for i in 0..e.dim {
                    self.v_factor[e.v_offset + i * e.dim + i] += lambda * d[e.offset + i];
                }
            }
        }
        for e in &layout.eliminated {
            let (dim, c) = (e.dim, e.cols.len());
            let vf = &mut self.v_factor[e.v_offset..e.v_offset + dim * dim];
            cholesky_in_place(vf, dim, min_relative_pivot).map_err(|j| e.offset + j)?;
            let w = &eqs.w[e.w_offset..e.w_offset + dim * c];
            let y = &mut self.y[e.w_offset..e.w_offset + dim * c];
            y.copy_from_slice(w);
            cholesky_solve_matrix(vf, dim, y, c);
            // S −= Wₖᵀ Yₖ, lower triangle only (cols are increasing, so q ≤ p means cols[q] ≤ cols[p]).
            for p in 0..c {
                let row = e.cols[p] * ng;
                for q in 0..=p {
                    let mut sum = 0.0;
                    for i in 0..dim {
                        sum += w[i * c + p] * y[i * c + q];
                    }
                    self.s[row + e.cols[q]] -= sum;
                }
            }
        }
        cholesky_in_place(&mut self.s, ng, min_relative_pivot).map_err(|j| layout.n_elim + j)
    }

    /// Solves `(H + λD) δ = −g` with the factors of the last successful [`SchurSolver::factor`].
    pub fn solve(&mut self, layout: &Layout, g: &[f64], step: &mut [f64]) {
        let ng = layout.n_global;
        for i in 0..ng {
            self.rhs[i] = -g[layout.n_elim + i];
        }
        for e in &layout.eliminated {
            let c = e.cols.len();
            let y = &self.y[e.w_offset..e.w_offset + e.dim * c];
            for i in 0..e.dim {
                let be = -g[e.offset + i];
                for (p, &col) in e.cols.iter().enumerate() {
                    self.rhs[col] -= y[i * c + p] * be;
                }
            }
        }
        cholesky_solve(&self.s, ng, &mut self.rhs);
        step[layout.n_elim..].copy_from_slice(&self.rhs);
        for e in &layout.eliminated {
            let (dim, c) = (e.dim, e.cols.len());
            let tmp = &mut self.tmp[..dim];
            for (i, t) in tmp.iter_mut().enumerate() {
                *t = -g[e.offset + i];
            }
            cholesky_solve(&self.v_factor[e.v_offset..e.v_offset + dim * dim], dim, tmp);
            let y = &self.y[e.w_offset..e.w_offset + dim * c];
            for (i, t) in tmp.iter().enumerate() {
                let row = &y[i * c..(i + 1) * c];
                let coupling: f64 = row
                    .iter()
                    .zip(&e.cols)
                    .map(|(yv, &col)| yv * self.rhs[col])
                    .sum();
                step[e.offset + i] = t - coupling;
            }
        }
    }

    /// `out = H x` for the undamped equations (lower triangles expanded), to check solves in tests.
    #[cfg(test)]
    pub fn multiply(layout: &Layout, eqs: &NormalEquations, x: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        let ng = layout.n_global;
        for i in 0..ng {
            for j in 0..ng {
                let h = if j <= i {
                    eqs.u[i * ng + j]
                } else {
                    eqs.u[j * ng + i]
                };
                out[layout.n_elim + i] += h * x[layout.n_elim + j];
            }
        }
        for e in &layout.eliminated {
            let (dim, c) = (e.dim, e.cols.len());
            for i in 0..dim {
                for j in 0..dim {
                    let h = if j <= i {
                        eqs.v[e.v_offset + i * dim + j]
                    } else {
                        eqs.v[e.v_offset + j * dim + i]
                    };
                    out[e.offset + i] += h * x[e.offset + j];
                }
                let w = &eqs.w[e.w_offset + i * c..e.w_offset + (i + 1) * c];
                for (p, &col) in e.cols.iter().enumerate() {
                    out[e.offset + i] += w[p] * x[layout.n_elim + col];
                    out[layout.n_elim + col] += w[p] * x[e.offset + i];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lsq::evaluate::Evaluator;
    use crate::lsq::solver::LinearSolver;
    use crate::lsq::testing::random_linear_problem;

    /// Checks `(H + λD) δ = −g` for the step of the given layout.
    fn check_step(problem: &crate::lsq::Problem, solver: LinearSolver, lambda: f64) {
        let layout = Layout::new(problem, solver).unwrap();
        let mut eqs = NormalEquations::new(&layout);
        Evaluator::new(&layout)
            .linearize(problem, &layout, &problem.values, &mut eqs)
            .unwrap();
        let n = layout.n();
        let mut d = vec![0.0; n];
        eqs.diagonal(&layout, &mut d);
        let mut schur = SchurSolver::new(&layout);
        schur
            .factor(&layout, &eqs, Some((lambda, &d)), 1e-14)
            .unwrap();
        let mut step = vec![0.0; n];
        schur.solve(&layout, &eqs.g, &mut step);
        let mut hx = vec![0.0; n];
        SchurSolver::multiply(&layout, &eqs, &step, &mut hx);
        let scale = eqs.g.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for i in 0..n {
            let lhs = hx[i] + lambda * d[i] * step[i];
            assert!(
                (lhs + eqs.g[i]).abs() < 1e-12 * scale,
                "row {i}: {lhs} vs {}",
                -eqs.g[i]
            );
        }
        for &(i, _, _) in &layout.fixed_components {
            assert_eq!(step[i], 0.0);
        }
    }

    #[test]
    fn schur_step_solves_the_damped_normal_equations() {
        let (mut p, ids, _, _) = random_linear_problem(1, 5);
        for lambda in [0.0, 1e-3, 10.0] {
            check_step(&p, LinearSolver::SchurComplement, lambda);
            check_step(&p, LinearSolver::Dense, lambda);
        }
        p.set_components_fixed(ids[1], &[2]).unwrap();
        p.set_components_fixed(ids[6], &[0, 3]).unwrap();
        p.set_block_fixed(ids[5]).unwrap();
        check_step(&p, LinearSolver::SchurComplement, 1e-2);
    }

    #[test]
    fn only_eliminated_blocks_or_only_globals() {
        let (mut p, ids, _, _) = random_linear_problem(2, 3);
        p.set_block_fixed(ids[3]).unwrap();
        p.set_block_fixed(ids[4]).unwrap();
        let layout = Layout::new(&p, LinearSolver::SchurComplement).unwrap();
        assert_eq!(layout.n_global, 0);
        check_step(&p, LinearSolver::SchurComplement, 1e-3);
        let (p, _, _, _) = random_linear_problem(3, 0);
        let layout = Layout::new(&p, LinearSolver::SchurComplement).unwrap();
        assert_eq!(layout.n_elim, 0);
        check_step(&p, LinearSolver::SchurComplement, 1e-3);
    }
}
