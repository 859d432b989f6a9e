//! Evaluation of the residual blocks: the cost, the raw residuals, and the (robustified, block-sparse) normal
//! equations `H = J̃ᵀJ̃`, `g = J̃ᵀr̃` in the storage of [`Layout`].

use std::ops::Range;

use super::problem::{ParameterBlock, Problem, ResidualEntry};
use super::structure::{Layout, Target};
use crate::error::GeometryError;

/// Residual blocks with at most this many parameter blocks are evaluated without any allocation (the argument
/// slices live in fixed arrays on the stack); larger ones allocate two small vectors per call.
const INLINE_BLOCKS: usize = 8;

/// Why an evaluation failed, with the index of the residual block.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum EvalFailure {
    /// `evaluate` returned `false`.
    CannotEvaluate(usize),
    /// A residual was NaN or infinite.
    NonFiniteResidual(usize),
    /// A Jacobian entry was NaN or infinite.
    NonFiniteJacobian(usize),
}

impl EvalFailure {
    /// The error to report when this happened where it must not (at the start, at the solution).
    pub fn into_error(self, when: &str) -> GeometryError {
        match self {
            EvalFailure::CannotEvaluate(i) => GeometryError::Numerical(format!(
                "residual block {i} could not be evaluated at the {when}"
            )),
            EvalFailure::NonFiniteResidual(index) => GeometryError::NonFinite {
                what: "residuals",
                index,
            },
            EvalFailure::NonFiniteJacobian(index) => GeometryError::NonFinite {
                what: "Jacobian",
                index,
            },
        }
    }
}

/// The normal equations at one point.
#[derive(Debug, Clone)]
pub(crate) struct NormalEquations {
    /// Global block, row-major `n_g × n_g`, lower triangle.
    pub u: Vec<f64>,
    /// Eliminated diagonal blocks, lower triangles.
    pub v: Vec<f64>,
    /// Eliminated-global coupling blocks.
    pub w: Vec<f64>,
    /// Gradient `J̃ᵀr̃` over the step vector.
    pub g: Vec<f64>,
    /// Cost `½ Σ ρ(|r|²)`.
    pub cost: f64,
}

impl NormalEquations {
    /// Zeroed storage for `layout`.
    pub fn new(layout: &Layout) -> Self {
        NormalEquations {
            u: vec![0.0; layout.n_global * layout.n_global],
            v: vec![0.0; layout.v_len],
            w: vec![0.0; layout.w_len],
            g: vec![0.0; layout.n()],
            cost: 0.0,
        }
    }

    /// The diagonal of `H` over the step vector.
    pub fn diagonal(&self, layout: &Layout, out: &mut [f64]) {
        for e in &layout.eliminated {
            for i in 0..e.dim {
                out[e.offset + i] = self.v[e.v_offset + i * e.dim + i];
            }
        }
        let ng = layout.n_global;
        for i in 0..ng {
            out[layout.n_elim + i] = self.u[i * ng + i];
        }
    }

    /// `max |gᵢ|`.
    pub(crate) fn gradient_max_norm(&self) -> f64 {
        self.g.iter().fold(0.0, |m, x| m.max(x.abs()))
    }
}

/// Scratch space for evaluating residual blocks.
#[derive(Debug, Clone)]
pub(crate) struct Evaluator {
    residuals: Vec<f64>,
    jacobian: Vec<f64>,
}

impl Evaluator {
    /// Scratch for `layout`.
    pub fn new(layout: &Layout) -> Self {
        Evaluator {
            residuals: vec![0.0; layout.max_residuals],
            jacobian: vec![0.0; layout.max_jac_len],
        }
    }

    /// Scratch for cost-only evaluation of `problem` (no layout needed).
    pub(crate) fn for_problem(problem: &Problem) -> Self {
        let m = problem
            .residuals
            .iter()
            .map(|r| r.num_residuals)
            .max()
            .unwrap_or(0);
        Evaluator {
            residuals: vec![0.0; m],
            jacobian: Vec::new(),
        }
    }

    /// The cost at `values`.
    pub fn cost(&mut self, problem: &Problem, values: &[f64]) -> Result<f64, EvalFailure> {
        let mut cost = 0.0;
        for (i, entry) in problem.residuals.iter().enumerate() {
            let r = &mut self.residuals[..entry.num_residuals];
            evaluate_checked(i, entry, &problem.blocks, values, r, None)?;
            cost += 0.5 * entry.loss.evaluate(squared_norm(r)).0;
        }
        Ok(cost)
    }

    /// All raw residuals at `values`, appended to `out`.
    pub(crate) fn raw_residuals(
        &mut self,
        problem: &Problem,
        values: &[f64],
        out: &mut Vec<f64>,
    ) -> Result<(), EvalFailure> {
        for (i, entry) in problem.residuals.iter().enumerate() {
            let r = &mut self.residuals[..entry.num_residuals];
            evaluate_checked(i, entry, &problem.blocks, values, r, None)?;
            out.extend_from_slice(r);
        }
        Ok(())
    }

    /// The cost and normal equations at `values` into `eqs`.
    ///
    /// Each block's residual and Jacobian are scaled by `√ρ'(|r|²)` (first-order IRLS correction), the columns
    /// of fixed components are zeroed, and `J̃ᵀJ̃`, `J̃ᵀr̃` are accumulated. Finally the diagonal entries of fixed
    /// components are set to 1 so that `H` stays non-singular and their step is exactly zero.
    pub fn linearize(
        &mut self,
        problem: &Problem,
        layout: &Layout,
        values: &[f64],
        eqs: &mut NormalEquations,
    ) -> Result<(), EvalFailure> {
        self.accumulate(problem, layout, values, 0..problem.residuals.len(), eqs)?;
        set_fixed_diagonal(layout, eqs);
        Ok(())
    }

    /// The cost and normal equations of the residual blocks in `range` only, into `eqs` (cleared first), without
    /// the fixed-component diagonal.
    fn accumulate(
        &mut self,
        problem: &Problem,
        layout: &Layout,
        values: &[f64],
        range: Range<usize>,
        eqs: &mut NormalEquations,
    ) -> Result<(), EvalFailure> {
        eqs.u.fill(0.0);
        eqs.v.fill(0.0);
        eqs.w.fill(0.0);
        eqs.g.fill(0.0);
        let mut cost = 0.0;
        let start = range.start;
        let entries = problem.residuals[range.clone()]
            .iter()
            .zip(&layout.plans[range]);
        for (i, (entry, plan)) in entries.enumerate().map(|(k, e)| (start + k, e)) {
            let m = entry.num_residuals;
            let r = &mut self.residuals[..m];
            if plan.terms.is_empty() {
                evaluate_checked(i, entry, &problem.blocks, values, r, None)?;
                cost += 0.5 * entry.loss.evaluate(squared_norm(r)).0;
                continue;
            }
            let jac = &mut self.jacobian[..plan.jac_len];
            jac.fill(0.0);
            evaluate_checked(i, entry, &problem.blocks, values, r, Some(jac))?;
            if !jac.iter().all(|x| x.is_finite()) {
                return Err(EvalFailure::NonFiniteJacobian(i));
            }
            let (rho, rho1) = entry.loss.evaluate(squared_norm(r));
            cost += 0.5 * rho;
            if !entry.loss.is_squared() {
                let w = rho1.sqrt();
                r.iter_mut().for_each(|x| *x *= w);
                jac.iter_mut().for_each(|x| *x *= w);
            }
            for z in &layout.zeros[plan.zeros.clone()] {
                for row in 0..m {
                    jac[z.jac + row * z.dim + z.column] = 0.0;
                }
            }
            for t in &layout.terms[plan.terms.clone()] {
                // gₜ += Jₜᵀ r̃, the same kernel as Aᵀ B with B = r̃ (m × 1) written as a column.
                add_product(
                    &mut eqs.g[t.offset..t.offset + t.dim],
                    1,
                    r,
                    1,
                    &jac[t.jac..t.jac + m * t.dim],
                    t.dim,
                );
            }
            for p in &layout.pairs[plan.pairs.clone()] {
                let dest = match p.target {
                    Target::U => &mut eqs.u,
                    Target::V => &mut eqs.v,
                    Target::W => &mut eqs.w,
                };
                let a = &jac[p.a_jac..p.a_jac + m * p.a_dim];
                let b = &jac[p.b_jac..p.b_jac + m * p.b_dim];
                add_product(&mut dest[p.offset..], p.stride, a, p.a_dim, b, p.b_dim);
            }
        }
        eqs.cost = cost;
        Ok(())
    }
}

/// Sets the diagonal entries of fixed components to 1 (their rows and columns are otherwise zero).
fn set_fixed_diagonal(layout: &Layout, eqs: &mut NormalEquations) {
    for &(_, target, at) in &layout.fixed_components {
        match target {
            Target::U => eqs.u[at] = 1.0,
            Target::V => eqs.v[at] = 1.0,
            Target::W => {}
        }
    }
}

/// Below this many residual blocks per thread, [`Linearizer`] stays on one thread: starting and joining a thread
/// (~20–50 µs) costs about as much as evaluating a few hundred small residual blocks.
const MIN_RESIDUAL_BLOCKS_PER_THREAD: usize = 256;

/// [`Evaluator::linearize`] spread over several threads: each evaluates a contiguous range of residual blocks into
/// its own normal equations, which are then summed in a fixed order (so the result does not depend on timing, only
/// on the number of threads).
#[derive(Debug, Clone)]
pub(crate) struct Linearizer {
    main: Evaluator,
    workers: Vec<(Evaluator, NormalEquations)>,
}

impl Linearizer {
    /// Scratch for `threads` threads (at least one).
    pub fn new(layout: &Layout, threads: usize) -> Self {
        let workers = (1..threads.max(1))
            .map(|_| (Evaluator::new(layout), NormalEquations::new(layout)))
            .collect();
        Linearizer {
            main: Evaluator::new(layout),
            workers,
        }
    }

    /// The cost and normal equations at `values` into `eqs`.
    pub fn linearize(
        &mut self,
        problem: &Problem,
        layout: &Layout,
        values: &[f64],
        eqs: &mut NormalEquations,
    ) -> Result<(), EvalFailure> {
        let n = problem.residuals.len();
        let parts = (self.workers.len() + 1)
            .min(n / MIN_RESIDUAL_BLOCKS_PER_THREAD)
            .max(1);
        if parts == 1 {
            return self.main.linearize(problem, layout, values, eqs);
        }
        let chunk = n.div_ceil(parts);
        let main = &mut self.main;
        let workers = &mut self.workers[..parts - 1];
        let results: Vec<Result<(), EvalFailure>> = std::thread::scope(|scope| {
            let handles: Vec<_> = workers
                .iter_mut()
                .enumerate()
                .map(|(w, (evaluator, part))| {
                    let range = ((w + 1) * chunk).min(n)..((w + 2) * chunk).min(n);
                    scope.spawn(move || evaluator.accumulate(problem, layout, values, range, part))
                })
                .collect();
            let mut results = vec![main.accumulate(problem, layout, values, 0..chunk.min(n), eqs)];
            for h in handles {
                // A panic inside a caller's residual block is passed on unchanged.
                results.push(
                    h.join()
                        .unwrap_or_else(|payload| std::panic::resume_unwind(payload)),
                );
            }
            results
        });
        // The first failure in residual-block order, as on one thread.
        for r in results {
            r?;
        }
        for (_, part) in workers.iter() {
            for (dst, src) in [
                (&mut eqs.u, &part.u),
                (&mut eqs.v, &part.v),
                (&mut eqs.w, &part.w),
                (&mut eqs.g, &part.g),
            ] {
                dst.iter_mut().zip(src).for_each(|(d, s)| *d += s);
            }
            eqs.cost += part.cost;
        }
        set_fixed_diagonal(layout, eqs);
        Ok(())
    }
}

/// `dest[i·stride + j] += Σᵣ a[r·da + i] · b[r·db + j]`: the product `Aᵀ B` of two row-major `m × da`, `m × db`
/// Jacobian blocks added into a strided block. Widths up to 10 run a fully unrolled kernel.
#[inline]
fn add_product(dest: &mut [f64], stride: usize, a: &[f64], da: usize, b: &[f64], db: usize) {
    match db {
        1 => add_product_fixed::<1>(dest, stride, a, da, b),
        2 => add_product_fixed::<2>(dest, stride, a, da, b),
        3 => add_product_fixed::<3>(dest, stride, a, da, b),
        4 => add_product_fixed::<4>(dest, stride, a, da, b),
        5 => add_product_fixed::<5>(dest, stride, a, da, b),
        6 => add_product_fixed::<6>(dest, stride, a, da, b),
        7 => add_product_fixed::<7>(dest, stride, a, da, b),
        8 => add_product_fixed::<8>(dest, stride, a, da, b),
        9 => add_product_fixed::<9>(dest, stride, a, da, b),
        10 => add_product_fixed::<10>(dest, stride, a, da, b),
        _ => {
            for i in 0..da {
                let row = &mut dest[i * stride..i * stride + db];
                for (a_row, b_row) in a.chunks_exact(da).zip(b.chunks_exact(db)) {
                    let s = a_row[i];
                    for (d, &bj) in row.iter_mut().zip(b_row) {
                        *d += s * bj;
                    }
                }
            }
        }
    }
}

#[inline]
fn add_product_fixed<const N: usize>(
    dest: &mut [f64],
    stride: usize,
    a: &[f64],
    da: usize,
    b: &[f64],
) {
    let (b_rows, _) = b.as_chunks::<N>();
    let m = b_rows.len();
    for i in 0..da {
        let Some(row) = dest[i * stride..].first_chunk_mut::<N>() else {
            return;
        };
        let mut acc = *row;
        // Index loops rather than zipped chunk iterators: for m = 2 the iterator set-up per row cost more than the
        // arithmetic.
        for r in 0..m {
            let s = a[r * da + i];
            let b_row = &b_rows[r];
            for j in 0..N {
                acc[j] += s * b_row[j];
            }
        }
        *row = acc;
    }
}

fn squared_norm(r: &[f64]) -> f64 {
    r.iter().map(|x| x * x).sum()
}

/// Evaluates one residual block and checks that it succeeded with finite residuals.
fn evaluate_checked(
    index: usize,
    entry: &ResidualEntry,
    blocks: &[ParameterBlock],
    values: &[f64],
    r: &mut [f64],
    jac: Option<&mut [f64]>,
) -> Result<(), EvalFailure> {
    if !call(entry, blocks, values, r, jac) {
        return Err(EvalFailure::CannotEvaluate(index));
    }
    if r.iter().any(|x| !x.is_finite()) {
        return Err(EvalFailure::NonFiniteResidual(index));
    }
    Ok(())
}

/// Calls the residual block with its parameter slices, splitting `jac` into one row-major slice per block.
fn call(
    entry: &ResidualEntry,
    blocks: &[ParameterBlock],
    values: &[f64],
    r: &mut [f64],
    jac: Option<&mut [f64]>,
) -> bool {
    let m = entry.num_residuals;
    let p = entry.params.len();
    let slice = |b: usize| {
        let blk = &blocks[b];
        &values[blk.offset..blk.offset + blk.dim]
    };
    if p <= INLINE_BLOCKS {
        let mut params: [&[f64]; INLINE_BLOCKS] = [&[]; INLINE_BLOCKS];
        for (dst, &b) in params.iter_mut().zip(&entry.params) {
            *dst = slice(b);
        }
        let Some(jac) = jac else {
            return entry.block.evaluate(&params[..p], r, None);
        };
        let mut jacs: [&mut [f64]; INLINE_BLOCKS] = Default::default();
        let mut rest = jac;
        for (dst, &b) in jacs.iter_mut().zip(&entry.params) {
            let Some((head, tail)) = rest.split_at_mut_checked(m * blocks[b].dim) else {
                return false;
            };
            *dst = head;
            rest = tail;
        }
        entry.block.evaluate(&params[..p], r, Some(&mut jacs[..p]))
    } else {
        let params: Vec<&[f64]> = entry.params.iter().map(|&b| slice(b)).collect();
        let Some(jac) = jac else {
            return entry.block.evaluate(&params, r, None);
        };
        let mut jacs: Vec<&mut [f64]> = Vec::with_capacity(p);
        let mut rest = jac;
        for &b in &entry.params {
            let Some((head, tail)) = rest.split_at_mut_checked(m * blocks[b].dim) else {
                return false;
            };
            jacs.push(head);
            rest = tail;
        }
        entry.block.evaluate(&params, r, Some(&mut jacs))
    }
}
