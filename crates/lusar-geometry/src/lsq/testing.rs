//! Test helpers: a linear residual block with a given Jacobian, and a random block-structured problem.

use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::loss::Loss;
use super::problem::{BlockId, Problem, ResidualBlock};

/// `r = Σᵢ Aᵢ xᵢ − b`.
pub(crate) struct Linear {
    pub a: Vec<DMatrix<f64>>,
    pub b: DVector<f64>,
    pub sizes: Vec<usize>,
}

impl ResidualBlock for Linear {
    fn num_residuals(&self) -> usize {
        self.b.len()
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
        let mut r = -self.b.clone();
        for (a, x) in self.a.iter().zip(params) {
            r += a * DVector::from_column_slice(x);
        }
        residuals.copy_from_slice(r.as_slice());
        if let Some(j) = jacobians {
            for (a, out) in self.a.iter().zip(j.iter_mut()) {
                super::problem::write_row_major(a, out);
            }
        }
        true
    }
}

/// A random linear problem: `n_elim` eliminated blocks of length 3, global blocks of lengths 2 and 4; each
/// eliminated block is seen by 3 residual blocks of 4 residuals that also touch random globals, plus 2 residual
/// blocks on the globals only. Returns the problem, its blocks (eliminated first) and the dense Jacobian and
/// right-hand side over all parameters in block order.
pub(crate) fn random_linear_problem(
    seed: u64,
    n_elim: usize,
) -> (Problem, Vec<BlockId>, DMatrix<f64>, DVector<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut p = Problem::new();
    let mut ids = Vec::new();
    let mut dims = Vec::new();
    for _ in 0..n_elim {
        let id = p.add_parameter_block(&[rng.random_range(-1.0..1.0), 0.5, -0.25]);
        p.mark_eliminated(id).ok();
        ids.push(id);
        dims.push(3);
    }
    for d in [2usize, 4] {
        let v: Vec<f64> = (0..d).map(|_| rng.random_range(-1.0..1.0)).collect();
        ids.push(p.add_parameter_block(&v));
        dims.push(d);
    }
    let offsets: Vec<usize> = dims
        .iter()
        .scan(0, |acc, &d| {
            let o = *acc;
            *acc += d;
            Some(o)
        })
        .collect();
    let n: usize = dims.iter().sum();
    let mut rows: Vec<(Vec<f64>, f64)> = Vec::new();
    let mut add = |p: &mut Problem, blocks: Vec<usize>, rng: &mut ChaCha8Rng| {
        let m = 4;
        let a: Vec<DMatrix<f64>> = blocks
            .iter()
            .map(|&b| DMatrix::from_fn(m, dims[b], |_, _| rng.random_range(-1.0..1.0)))
            .collect();
        let bvec = DVector::from_fn(m, |_, _| rng.random_range(-1.0..1.0));
        for r in 0..m {
            let mut row = vec![0.0; n];
            for (ai, &b) in a.iter().zip(&blocks) {
                for c in 0..dims[b] {
                    row[offsets[b] + c] = ai[(r, c)];
                }
            }
            rows.push((row, bvec[r]));
        }
        let sizes = blocks.iter().map(|&b| dims[b]).collect();
        let params: Vec<BlockId> = blocks.iter().map(|&b| ids[b]).collect();
        p.add_residual_block(Linear { a, b: bvec, sizes }, &params, Loss::Squared)
            .ok();
    };
    for k in 0..n_elim {
        for t in 0..3 {
            let mut blocks = vec![k];
            if (k + t) % 2 == 0 {
                blocks.push(n_elim);
            }
            if (k + t) % 3 != 1 {
                blocks.insert(0, n_elim + 1);
            }
            add(&mut p, blocks, &mut rng);
        }
    }
    add(&mut p, vec![n_elim, n_elim + 1], &mut rng);
    add(&mut p, vec![n_elim + 1], &mut rng);
    let j = DMatrix::from_fn(rows.len(), n, |r, c| rows[r].0[c]);
    let b = DVector::from_fn(rows.len(), |r, _| rows[r].1);
    (p, ids, j, b)
}
