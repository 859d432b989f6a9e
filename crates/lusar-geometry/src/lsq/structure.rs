//! The block structure of the normal equations, worked out once per solve: where every parameter block lives in
//! the step vector, and where every residual block's `JᵀJ` products go.
//!
//! The step vector is ordered `[eliminated blocks | global blocks]`. The normal matrix `H = JᵀJ` is stored as
//! - `V`: one dense `dₖ × dₖ` block per eliminated block `k` (block diagonal; only the lower triangle is read),
//! - `W`: one dense `dₖ × cₖ` block per eliminated block, whose `cₖ` columns are the global parameters that share a
//!   residual with block `k` (the only non-zero part of its row of `H`),
//! - `U`: the dense `n_g × n_g` global block (only the lower triangle is read; off-diagonal block pairs are
//!   accumulated there only, diagonal blocks in full because a full-width kernel is faster than a triangular one),
//!
//! all row-major in flat vectors.

use std::collections::BTreeSet;
use std::ops::Range;

use super::problem::Problem;
use super::solver::LinearSolver;
use crate::error::{GeometryError, Result, check_finite};

/// Where a parameter block lives in the step vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Slot {
    /// Held constant: not in the linear system.
    Fixed,
    /// In the step vector at `offset`; `eliminated` is the index into [`Layout::eliminated`] if it is eliminated.
    Free {
        offset: usize,
        eliminated: Option<usize>,
    },
}

/// An eliminated block and its storage.
#[derive(Debug, Clone)]
pub(crate) struct EliminatedBlock {
    /// Length `dₖ`.
    pub dim: usize,
    /// Offset in the step vector.
    pub offset: usize,
    /// Offset of `Vₖ` in the `V` storage.
    pub v_offset: usize,
    /// Offset of `Wₖ` in the `W` storage.
    pub w_offset: usize,
    /// Global index (0-based within the global part) of each column of `Wₖ`, increasing.
    pub cols: Vec<usize>,
}

/// Which storage a pair product goes to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Target {
    U,
    V,
    W,
}

/// One product `J_aᵀ J_b` of a residual block, added at `offset` (row stride `stride`) of `target`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Pair {
    pub a_jac: usize,
    pub a_dim: usize,
    pub b_jac: usize,
    pub b_dim: usize,
    pub target: Target,
    pub offset: usize,
    pub stride: usize,
}

/// One gradient contribution `J_bᵀ r` of a residual block, added at `offset` of the gradient.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Term {
    pub jac: usize,
    pub dim: usize,
    pub offset: usize,
}

/// A Jacobian column of a fixed component, zeroed after evaluation.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ZeroColumn {
    pub jac: usize,
    pub dim: usize,
    pub column: usize,
}

/// The work for one residual block.
#[derive(Debug, Clone)]
pub(crate) struct ResidualPlan {
    pub terms: Range<usize>,
    pub pairs: Range<usize>,
    pub zeros: Range<usize>,
    /// Length of its Jacobian scratch (`m · Σ dᵢ` over all its blocks, fixed ones included).
    pub jac_len: usize,
}

/// A free block's values and step.
#[derive(Debug, Clone, Copy)]
pub(crate) struct FreeBlock {
    pub block: usize,
    pub value_offset: usize,
    pub dim: usize,
    pub offset: usize,
}

/// The whole structure.
#[derive(Debug, Clone)]
pub(crate) struct Layout {
    pub slots: Vec<Slot>,
    pub free: Vec<FreeBlock>,
    pub n_elim: usize,
    pub n_global: usize,
    pub eliminated: Vec<EliminatedBlock>,
    pub v_len: usize,
    pub w_len: usize,
    /// Step-vector indices of fixed components inside free blocks, with the storage of their diagonal entry.
    pub fixed_components: Vec<(usize, Target, usize)>,
    pub plans: Vec<ResidualPlan>,
    pub terms: Vec<Term>,
    pub pairs: Vec<Pair>,
    pub zeros: Vec<ZeroColumn>,
    pub max_jac_len: usize,
    pub max_residuals: usize,
}

impl Layout {
    /// Works out the structure; with [`LinearSolver::Dense`] the elimination marks are ignored.
    ///
    /// Errors when a parameter value is not finite, or a residual block depends on two free eliminated blocks.
    pub fn new(problem: &Problem, solver: LinearSolver) -> Result<Layout> {
        check_finite(
            "parameter block values",
            problem
                .blocks
                .iter()
                .map(|b| &problem.values[b.offset..b.offset + b.dim]),
        )?;
        let use_schur = solver == LinearSolver::SchurComplement;
        let is_elim = |b: usize| {
            let blk = &problem.blocks[b];
            use_schur && blk.eliminated && !blk.is_constant()
        };

        // Step-vector offsets: eliminated blocks first, then globals, each in insertion order.
        let mut slots = vec![Slot::Fixed; problem.blocks.len()];
        let mut free = Vec::new();
        let mut eliminated = Vec::new();
        let mut elim_of_block = vec![usize::MAX; problem.blocks.len()];
        let mut n_elim = 0;
        let mut v_len = 0;
        for (b, blk) in problem.blocks.iter().enumerate() {
            if is_elim(b) {
                elim_of_block[b] = eliminated.len();
                slots[b] = Slot::Free {
                    offset: n_elim,
                    eliminated: Some(eliminated.len()),
                };
                eliminated.push(EliminatedBlock {
                    dim: blk.dim,
                    offset: n_elim,
                    v_offset: v_len,
                    w_offset: 0,
                    cols: Vec::new(),
                });
                free.push(FreeBlock {
                    block: b,
                    value_offset: blk.offset,
                    dim: blk.dim,
                    offset: n_elim,
                });
                n_elim += blk.dim;
                v_len += blk.dim * blk.dim;
            }
        }
        let mut n_global = 0;
        let mut global_offset = vec![usize::MAX; problem.blocks.len()];
        for (b, blk) in problem.blocks.iter().enumerate() {
            if !blk.is_constant() && !is_elim(b) {
                global_offset[b] = n_global;
                slots[b] = Slot::Free {
                    offset: n_elim + n_global,
                    eliminated: None,
                };
                free.push(FreeBlock {
                    block: b,
                    value_offset: blk.offset,
                    dim: blk.dim,
                    offset: n_elim + n_global,
                });
                n_global += blk.dim;
            }
        }

        // Which global blocks share a residual with each eliminated block.
        let mut neighbours: Vec<BTreeSet<usize>> = vec![BTreeSet::new(); eliminated.len()];
        for (index, r) in problem.residuals.iter().enumerate() {
            let mut elim_blocks = r.params.iter().copied().filter(|&b| is_elim(b));
            let Some(k_block) = elim_blocks.next() else {
                continue;
            };
            if let Some(other) = elim_blocks.next() {
                return Err(GeometryError::InvalidProblem(format!(
                    "residual block {index} depends on eliminated parameter blocks {k_block} and {other}; \
                     each residual block may depend on at most one (free) eliminated block"
                )));
            }
            let k = elim_of_block[k_block];
            for &b in &r.params {
                if global_offset[b] != usize::MAX {
                    neighbours[k].insert(b);
                }
            }
        }
        // Column starts of each neighbour inside Wₖ, for the pair targets below.
        let mut w_len = 0;
        let mut col_start: Vec<Vec<(usize, usize)>> = Vec::with_capacity(eliminated.len());
        for (e, nb) in eliminated.iter_mut().zip(&neighbours) {
            let mut starts = Vec::with_capacity(nb.len());
            for &b in nb {
                starts.push((b, e.cols.len()));
                e.cols
                    .extend(global_offset[b]..global_offset[b] + problem.blocks[b].dim);
            }
            e.w_offset = w_len;
            w_len += e.dim * e.cols.len();
            col_start.push(starts);
        }

        let mut fixed_components = Vec::new();
        for fb in &free {
            for &c in &problem.blocks[fb.block].fixed_components {
                let (target, at) = match slots[fb.block] {
                    Slot::Free {
                        eliminated: Some(k),
                        ..
                    } => {
                        let e = &eliminated[k];
                        (Target::V, e.v_offset + c * e.dim + c)
                    }
                    _ => {
                        let g = global_offset[fb.block] + c;
                        (Target::U, g * n_global + g)
                    }
                };
                fixed_components.push((fb.offset + c, target, at));
            }
        }

        let mut plans = Vec::with_capacity(problem.residuals.len());
        let mut terms = Vec::new();
        let mut pairs = Vec::new();
        let mut zeros = Vec::new();
        let mut max_jac_len = 0;
        let mut max_residuals = 0;
        for r in &problem.residuals {
            let m = r.num_residuals;
            let (t0, p0, z0) = (terms.len(), pairs.len(), zeros.len());
            // (block, jacobian offset, dim) of the free blocks.
            let mut free_here = Vec::with_capacity(r.params.len());
            let mut jac = 0;
            for &b in &r.params {
                let blk = &problem.blocks[b];
                if let Slot::Free { offset, .. } = slots[b] {
                    free_here.push((b, jac, blk.dim));
                    terms.push(Term {
                        jac,
                        dim: blk.dim,
                        offset,
                    });
                    for &column in &blk.fixed_components {
                        zeros.push(ZeroColumn {
                            jac,
                            dim: blk.dim,
                            column,
                        });
                    }
                }
                jac += m * blk.dim;
            }
            for (i, &(ba, ja, da)) in free_here.iter().enumerate() {
                for &(bb, jb, db) in &free_here[i..] {
                    let pair = match (elim_of_block[ba], elim_of_block[bb]) {
                        (k, _) if k != usize::MAX && ba == bb => {
                            let e = &eliminated[k];
                            Pair {
                                a_jac: ja,
                                a_dim: da,
                                b_jac: jb,
                                b_dim: db,
                                target: Target::V,
                                offset: e.v_offset,
                                stride: e.dim,
                            }
                        }
                        (k, usize::MAX) if k != usize::MAX => {
                            w_pair(&eliminated[k], &col_start[k], (ja, da), (bb, jb, db))
                        }
                        (usize::MAX, k) if k != usize::MAX => {
                            w_pair(&eliminated[k], &col_start[k], (jb, db), (ba, ja, da))
                        }
                        _ => {
                            let (ga, gb) = (global_offset[ba], global_offset[bb]);
                            // Lower triangle: the row block is the one further down.
                            let (row, col, (rj, rd), (cj, cd)) = if ga >= gb {
                                (ga, gb, (ja, da), (jb, db))
                            } else {
                                (gb, ga, (jb, db), (ja, da))
                            };
                            Pair {
                                a_jac: rj,
                                a_dim: rd,
                                b_jac: cj,
                                b_dim: cd,
                                target: Target::U,
                                offset: row * n_global + col,
                                stride: n_global,
                            }
                        }
                    };
                    pairs.push(pair);
                }
            }
            max_jac_len = max_jac_len.max(jac);
            max_residuals = max_residuals.max(m);
            plans.push(ResidualPlan {
                terms: t0..terms.len(),
                pairs: p0..pairs.len(),
                zeros: z0..zeros.len(),
                jac_len: jac,
            });
        }

        Ok(Layout {
            slots,
            free,
            n_elim,
            n_global,
            eliminated,
            v_len,
            w_len,
            fixed_components,
            plans,
            terms,
            pairs,
            zeros,
            max_jac_len,
            max_residuals,
        })
    }

    /// The length of the step vector (fixed components of free blocks included).
    pub fn n(&self) -> usize {
        self.n_elim + self.n_global
    }

    /// The number of parameters that can move.
    pub fn num_free_parameters(&self) -> usize {
        self.n() - self.fixed_components.len()
    }

    /// "parameter block B, component C" for a step-vector index, for error messages.
    pub fn describe(&self, index: usize) -> String {
        match self
            .free
            .iter()
            .find(|f| index >= f.offset && index < f.offset + f.dim)
        {
            Some(f) => format!("parameter block {} component {}", f.block, index - f.offset),
            None => format!("step index {index}"),
        }
    }
}

/// The pair `J_kᵀ J_g` of an eliminated block `k` and a global block `g`, stored in `W_k`.
fn w_pair(
    e: &EliminatedBlock,
    starts: &[(usize, usize)],
    (kj, kd): (usize, usize),
    (g, gj, gd): (usize, usize, usize),
) -> Pair {
    let start = starts.iter().find(|s| s.0 == g).map_or(0, |s| s.1);
    Pair {
        a_jac: kj,
        a_dim: kd,
        b_jac: gj,
        b_dim: gd,
        target: Target::W,
        offset: e.w_offset + start,
        stride: e.cols.len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lsq::loss::Loss;
    use crate::lsq::testing::{Linear, random_linear_problem};
    use nalgebra::{DMatrix, DVector};

    #[test]
    fn a_residual_may_touch_only_one_free_eliminated_block() {
        let (mut p, ids, _, _) = random_linear_problem(21, 3);
        let a = vec![DMatrix::identity(2, 3), DMatrix::identity(2, 3)];
        p.add_residual_block(
            Linear {
                a,
                b: DVector::zeros(2),
                sizes: vec![3, 3],
            },
            &[ids[0], ids[2]],
            Loss::Squared,
        )
        .unwrap();
        let err = Layout::new(&p, LinearSolver::SchurComplement).unwrap_err();
        assert!(
            matches!(&err, GeometryError::InvalidProblem(m) if m.contains("blocks 0 and 2")),
            "{err}"
        );
        assert!(Layout::new(&p, LinearSolver::Dense).is_ok());
        p.set_block_fixed(ids[2]).unwrap();
        assert!(Layout::new(&p, LinearSolver::SchurComplement).is_ok());
    }

    #[test]
    fn non_finite_parameters_are_rejected() {
        let (mut p, ids, _, _) = random_linear_problem(22, 2);
        p.set_values(ids[3], &[0.0, 1.0, f64::NAN, 0.0]).unwrap();
        let err = Layout::new(&p, LinearSolver::SchurComplement).unwrap_err();
        assert_eq!(
            err,
            GeometryError::NonFinite {
                what: "parameter block values",
                index: 3
            }
        );
    }
}
