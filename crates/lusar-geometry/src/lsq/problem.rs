//! The least-squares problem: parameter blocks, residual blocks with their losses, and what is held fixed.

use std::fmt;

use nalgebra::{Dim, Matrix, RawStorage};

use super::evaluate::Evaluator;
use super::loss::Loss;
use crate::error::{GeometryError, Result};

/// A parameter block of one [`Problem`], returned by [`Problem::add_parameter_block`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct BlockId(pub(crate) usize);

impl BlockId {
    /// The position of the block in the order the blocks were added (0-based).
    pub fn index(self) -> usize {
        self.0
    }
}

/// A residual block of one [`Problem`], returned by [`Problem::add_residual_block`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ResidualId(pub(crate) usize);

impl ResidualId {
    /// The position of the residual block in the order the blocks were added (0-based).
    pub fn index(self) -> usize {
        self.0
    }
}

/// A small residual vector `r(x₁, …, x_p)` depending on a few parameter blocks, with analytic Jacobians.
///
/// Implementations must be deterministic: the solver evaluates a block several times at the same parameters.
pub trait ResidualBlock: Send + Sync {
    /// The length `m` of the residual vector (at least 1).
    fn num_residuals(&self) -> usize;

    /// The length of each parameter block this residual depends on, in the order of
    /// [`ResidualBlock::evaluate`]'s `params`. Checked against the problem's blocks when the residual is added.
    /// A constant list can be returned directly: `&[6, 9]`.
    fn parameter_block_sizes(&self) -> &[usize];

    /// Evaluates the residual at `params` (`params[i]` is the current value of the i-th parameter block).
    ///
    /// Fills `residuals` (length `m`). When `jacobians` is `Some`, `jacobians[i]` is a zeroed row-major
    /// `m × dᵢ` slice (`dᵢ = params[i].len()`) to be filled with `∂r / ∂xᵢ`; entry `(row, col)` is at
    /// `row * dᵢ + col` (see [`write_row_major`]). Return `false` when the residual cannot be evaluated at these
    /// parameters (a point behind a camera, say): the solver then rejects the step that led there.
    fn evaluate(
        &self,
        params: &[&[f64]],
        residuals: &mut [f64],
        jacobians: Option<&mut [&mut [f64]]>,
    ) -> bool;
}

/// Copies a nalgebra matrix (column-major) into a row-major Jacobian slice as [`ResidualBlock::evaluate`] expects.
/// Copies `min(out.len(), rows·cols)` entries; `out` should have exactly `rows · cols`.
pub fn write_row_major<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    m: &Matrix<f64, R, C, S>,
    out: &mut [f64],
) {
    let cols = m.ncols();
    for (k, v) in out.iter_mut().enumerate().take(m.nrows() * cols) {
        *v = m[(k / cols, k % cols)];
    }
}

/// What the problem stores about a parameter block.
#[derive(Debug, Clone)]
pub(crate) struct ParameterBlock {
    /// Offset of the block's values in [`Problem::values`].
    pub offset: usize,
    /// Length of the block.
    pub dim: usize,
    /// The whole block is held constant.
    pub fixed: bool,
    /// Components held constant (sorted, unique), when the block itself is not fixed.
    pub fixed_components: Vec<usize>,
    /// The block is eliminated by the Schur complement.
    pub eliminated: bool,
}

impl ParameterBlock {
    /// Whether no component of the block can move.
    pub fn is_constant(&self) -> bool {
        self.fixed || self.fixed_components.len() == self.dim
    }
}

/// What the problem stores about a residual block.
pub(crate) struct ResidualEntry {
    /// The caller's residual.
    pub block: Box<dyn ResidualBlock>,
    /// Indices of the parameter blocks it depends on, in its order.
    pub params: Vec<usize>,
    /// Its loss.
    pub loss: Loss,
    /// Its number of residuals (cached from the block).
    pub num_residuals: usize,
}

/// A sparse nonlinear least-squares problem `min ½ Σᵢ ρᵢ(|rᵢ(x)|²)` over parameter blocks.
///
/// Build it with [`Problem::add_parameter_block`] and [`Problem::add_residual_block`], say what is held fixed and
/// what the Schur complement eliminates, solve it with [`crate::lsq::solve`], read the values back with
/// [`Problem::values`].
#[derive(Default)]
pub struct Problem {
    pub(crate) values: Vec<f64>,
    pub(crate) blocks: Vec<ParameterBlock>,
    pub(crate) residuals: Vec<ResidualEntry>,
    num_residuals: usize,
}

impl fmt::Debug for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Problem")
            .field("parameter_blocks", &self.blocks.len())
            .field("parameters", &self.values.len())
            .field("residual_blocks", &self.residuals.len())
            .field("residuals", &self.num_residuals)
            .finish()
    }
}

impl Problem {
    /// An empty problem.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a parameter block with initial `values` and returns its id. Blocks start free and not eliminated.
    /// Values are checked for finiteness when the problem is solved.
    pub fn add_parameter_block(&mut self, values: &[f64]) -> BlockId {
        let id = BlockId(self.blocks.len());
        self.blocks.push(ParameterBlock {
            offset: self.values.len(),
            dim: values.len(),
            fixed: false,
            fixed_components: Vec::new(),
            eliminated: false,
        });
        self.values.extend_from_slice(values);
        id
    }

    /// Adds a residual block depending on the parameter blocks `params` (in the order its `evaluate` expects) with
    /// the given loss.
    ///
    /// Errors ([`GeometryError::InvalidProblem`]) when a block id is unknown or repeated, when the number or sizes of
    /// the blocks differ from [`ResidualBlock::parameter_block_sizes`], or when the block has no residuals; and
    /// ([`GeometryError::InvalidArgument`]) when the loss scale is not positive.
    pub fn add_residual_block<R: ResidualBlock + 'static>(
        &mut self,
        block: R,
        params: &[BlockId],
        loss: Loss,
    ) -> Result<ResidualId> {
        self.add_boxed_residual_block(Box::new(block), params, loss)
    }

    /// [`Problem::add_residual_block`] for an already boxed residual.
    pub fn add_boxed_residual_block(
        &mut self,
        block: Box<dyn ResidualBlock>,
        params: &[BlockId],
        loss: Loss,
    ) -> Result<ResidualId> {
        loss.validate()?;
        let index = self.residuals.len();
        let m = block.num_residuals();
        if m == 0 {
            return Err(GeometryError::InvalidProblem(format!(
                "residual block {index} has no residuals"
            )));
        }
        let sizes = block.parameter_block_sizes();
        if sizes.len() != params.len() {
            return Err(GeometryError::InvalidProblem(format!(
                "residual block {index} expects {} parameter blocks, got {}",
                sizes.len(),
                params.len()
            )));
        }
        for (i, (&id, &size)) in params.iter().zip(sizes).enumerate() {
            let b = self.block(id)?;
            if b.dim != size {
                return Err(GeometryError::InvalidProblem(format!(
                    "residual block {index}: parameter {i} (block {}) has {} values but the residual's Jacobian expects {size}",
                    id.0, b.dim
                )));
            }
            if params[..i].contains(&id) {
                return Err(GeometryError::InvalidProblem(format!(
                    "residual block {index} lists parameter block {} twice",
                    id.0
                )));
            }
        }
        self.residuals.push(ResidualEntry {
            block,
            params: params.iter().map(|id| id.0).collect(),
            loss,
            num_residuals: m,
        });
        self.num_residuals += m;
        Ok(ResidualId(index))
    }

    /// Holds the whole block constant.
    pub fn set_block_fixed(&mut self, id: BlockId) -> Result<()> {
        self.block_mut(id)?.fixed = true;
        Ok(())
    }

    /// Lets the block vary again (components fixed by [`Problem::set_components_fixed`] stay fixed).
    pub fn set_block_free(&mut self, id: BlockId) -> Result<()> {
        self.block_mut(id)?.fixed = false;
        Ok(())
    }

    /// Holds the listed components of the block constant (replacing any earlier list; `&[]` frees them all),
    /// e.g. the skew or `k3` inside an intrinsics block. Errors when an index is out of range.
    pub fn set_components_fixed(&mut self, id: BlockId, components: &[usize]) -> Result<()> {
        let b = self.block_mut(id)?;
        if let Some(&c) = components.iter().find(|&&c| c >= b.dim) {
            return Err(GeometryError::InvalidArgument(format!(
                "component {c} out of range for parameter block {} of length {}",
                id.0, b.dim
            )));
        }
        let mut list = components.to_vec();
        list.sort_unstable();
        list.dedup();
        b.fixed_components = list;
        Ok(())
    }

    /// Marks the block for elimination by the Schur complement (a per-view pose in calibration, a point in bundle
    /// adjustment). Each residual block may depend on at most one free eliminated block; this is checked when the
    /// problem is solved.
    pub fn mark_eliminated(&mut self, id: BlockId) -> Result<()> {
        self.block_mut(id)?.eliminated = true;
        Ok(())
    }

    /// The current values of a block.
    pub fn values(&self, id: BlockId) -> Result<&[f64]> {
        let b = self.block(id)?;
        Ok(&self.values[b.offset..b.offset + b.dim])
    }

    /// Overwrites the values of a block (the length must match).
    pub fn set_values(&mut self, id: BlockId, values: &[f64]) -> Result<()> {
        let b = self.block(id)?;
        if values.len() != b.dim {
            return Err(GeometryError::LengthMismatch {
                what: "parameter block values",
                left: b.dim,
                right: values.len(),
            });
        }
        let offset = b.offset;
        self.values[offset..offset + values.len()].copy_from_slice(values);
        Ok(())
    }

    /// Whether the whole block is held fixed (by [`Problem::set_block_fixed`] or because all its components are).
    pub fn is_fixed(&self, id: BlockId) -> Result<bool> {
        Ok(self.block(id)?.is_constant())
    }

    /// The components of the block held fixed by [`Problem::set_components_fixed`].
    pub fn fixed_components(&self, id: BlockId) -> Result<&[usize]> {
        Ok(&self.block(id)?.fixed_components)
    }

    /// The length of a block.
    pub fn block_dim(&self, id: BlockId) -> Result<usize> {
        Ok(self.block(id)?.dim)
    }

    /// The number of parameter blocks.
    pub fn num_parameter_blocks(&self) -> usize {
        self.blocks.len()
    }

    /// The total number of parameters, fixed ones included.
    pub fn num_parameters(&self) -> usize {
        self.values.len()
    }

    /// The number of residual blocks.
    pub fn num_residual_blocks(&self) -> usize {
        self.residuals.len()
    }

    /// The total number of scalar residuals.
    pub fn num_residuals(&self) -> usize {
        self.num_residuals
    }

    /// The parameter blocks a residual block depends on.
    pub fn residual_parameters(&self, id: ResidualId) -> Result<Vec<BlockId>> {
        let entry = self
            .residuals
            .get(id.0)
            .ok_or_else(|| unknown_residual(id))?;
        Ok(entry.params.iter().map(|&b| BlockId(b)).collect())
    }

    /// The cost `½ Σ ρ(|rᵢ|²)` at the current values. Errors when a residual cannot be evaluated or is not finite.
    pub fn cost(&self) -> Result<f64> {
        Evaluator::for_problem(self)
            .cost(self, &self.values)
            .map_err(|e| e.into_error("current parameters"))
    }

    /// All residuals at the current values, without the loss (block after block, in the order they were added).
    pub fn residuals(&self) -> Result<Vec<f64>> {
        let mut out = Vec::with_capacity(self.num_residuals);
        Evaluator::for_problem(self)
            .raw_residuals(self, &self.values, &mut out)
            .map_err(|e| e.into_error("current parameters"))?;
        Ok(out)
    }

    pub(crate) fn block(&self, id: BlockId) -> Result<&ParameterBlock> {
        self.blocks
            .get(id.0)
            .ok_or_else(|| unknown_block(id, self.blocks.len()))
    }

    fn block_mut(&mut self, id: BlockId) -> Result<&mut ParameterBlock> {
        let n = self.blocks.len();
        self.blocks
            .get_mut(id.0)
            .ok_or_else(|| unknown_block(id, n))
    }
}

fn unknown_block(id: BlockId, n: usize) -> GeometryError {
    GeometryError::InvalidProblem(format!(
        "unknown parameter block {} (the problem has {n})",
        id.0
    ))
}

fn unknown_residual(id: ResidualId) -> GeometryError {
    GeometryError::InvalidProblem(format!("unknown residual block {}", id.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// r = x - target, for a block of any length.
    struct Offset {
        target: Vec<f64>,
        sizes: [usize; 1],
    }

    impl ResidualBlock for Offset {
        fn num_residuals(&self) -> usize {
            self.target.len()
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
            let n = self.target.len();
            for i in 0..n {
                residuals[i] = params[0][i] - self.target[i];
            }
            if let Some(j) = jacobians {
                for i in 0..n {
                    j[0][i * n + i] = 1.0;
                }
            }
            true
        }
    }

    fn offset(target: &[f64]) -> Offset {
        Offset {
            target: target.to_vec(),
            sizes: [target.len()],
        }
    }

    #[test]
    fn builder_checks_ids_sizes_and_duplicates() {
        let mut p = Problem::new();
        let a = p.add_parameter_block(&[1.0, 2.0]);
        let b = p.add_parameter_block(&[3.0]);
        assert!(
            p.add_residual_block(offset(&[0.0, 0.0]), &[a], Loss::Squared)
                .is_ok()
        );
        let wrong_size = p.add_residual_block(offset(&[0.0, 0.0]), &[b], Loss::Squared);
        assert!(
            matches!(wrong_size, Err(GeometryError::InvalidProblem(m)) if m.contains("expects 2"))
        );
        let unknown = p.add_residual_block(offset(&[0.0]), &[BlockId(7)], Loss::Squared);
        assert!(
            matches!(unknown, Err(GeometryError::InvalidProblem(m)) if m.contains("unknown parameter block 7"))
        );
        let count = p.add_residual_block(offset(&[0.0]), &[b, b], Loss::Squared);
        assert!(matches!(count, Err(GeometryError::InvalidProblem(_))));
        let bad_loss = p.add_residual_block(offset(&[0.0]), &[b], Loss::Huber(-1.0));
        assert!(matches!(bad_loss, Err(GeometryError::InvalidArgument(_))));
        assert_eq!(p.num_residual_blocks(), 1);
        assert_eq!(p.num_residuals(), 2);
        assert!(p.set_components_fixed(a, &[2]).is_err());
        p.set_components_fixed(a, &[1, 0, 1]).unwrap();
        assert_eq!(p.fixed_components(a).unwrap(), &[0, 1]);
        assert!(p.is_fixed(a).unwrap());
        assert!(p.set_block_fixed(BlockId(9)).is_err());
        assert!(p.set_values(b, &[1.0, 2.0]).is_err());
        p.set_values(b, &[5.0]).unwrap();
        assert_eq!(p.values(b).unwrap(), &[5.0]);
    }

    #[test]
    fn cost_and_residuals_at_current_values() {
        let mut p = Problem::new();
        let a = p.add_parameter_block(&[1.0, 2.0]);
        p.add_residual_block(offset(&[0.0, 0.0]), &[a], Loss::Squared)
            .unwrap();
        p.add_residual_block(offset(&[4.0, 2.0]), &[a], Loss::Huber(1.0))
            .unwrap();
        assert_eq!(p.residuals().unwrap(), vec![1.0, 2.0, -3.0, 0.0]);
        // ½ (1 + 4) + ½ (2·1·3 − 1)
        assert!((p.cost().unwrap() - 5.0).abs() < 1e-15);
    }

    #[test]
    fn row_major_copy() {
        let m = nalgebra::Matrix2x3::new(1.0, 2.0, 3.0, 4.0, 5.0, 6.0);
        let mut out = [0.0; 6];
        write_row_major(&m, &mut out);
        assert_eq!(out, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    }
}
