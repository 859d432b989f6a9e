//! Sparse Levenberg-Marquardt least squares for calibration and pose refinement.
//!
//! # Problem
//! The state `x` is a list of **parameter blocks**, small dense vectors (a 6-vector pose `[rvec, tvec]`, a camera's
//! intrinsics, ...). The cost is a sum over **residual blocks**, each a small vector `rᵢ` that depends on a few
//! parameter blocks and comes with the caller's analytic Jacobians ([`ResidualBlock`]):
//!
//! ```text
//! F(x) = ½ Σᵢ ρᵢ(|rᵢ(x)|²)
//! ```
//!
//! where `ρᵢ` is the block's [`Loss`] (`ρ(s) = s` for plain least squares). Whole blocks
//! ([`Problem::set_block_fixed`]) or single components ([`Problem::set_components_fixed`]) can be held fixed:
//! fixed blocks are left out of the linear system, and the Jacobian columns of fixed components are zeroed and their
//! diagonal entries of `JᵀJ` set to 1, so their step is exactly zero.
//!
//! # Robust losses
//! With `s = |r|²`, each residual block and its Jacobian are rescaled by `√ρ'(s)` before they enter the normal
//! equations (the first-order, IRLS form of Triggs' correction): `r̃ = √ρ' r`, `J̃ = √ρ' J`. The gradient
//! `J̃ᵀr̃ = ρ' Jᵀr` is then the exact gradient of `F`; the Hessian approximation `J̃ᵀJ̃ = ρ' JᵀJ` drops the
//! `2ρ'' JᵀrrᵀJ` term, which is negative for Huber and Cauchy beyond their thresholds and would make the normal
//! equations indefinite. Without a loss `r̃ = r` and this is ordinary Gauss-Newton.
//!
//! # Normal equations and damping
//! Each iteration solves the damped normal equations
//!
//! ```text
//! (H + λ D) δ = −g,    H = J̃ᵀJ̃,  g = J̃ᵀr̃,  D = diag(clamp(Hⱼⱼ, min_diagonal, max_diagonal))
//! ```
//!
//! (Marquardt's scaling, which makes the step invariant to the units of each parameter; the floor keeps the damping
//! positive for parameters the data do not yet see). The step is accepted if the gain ratio
//! `ρ = (F(x) − F(x + δ)) / (L(0) − L(δ))`, with the model decrease `L(0) − L(δ) = ½ (λ δᵀDδ − gᵀδ)`, exceeds
//! `min_relative_decrease`; then `λ ← λ · max(⅓, 1 − (2ρ − 1)³)`, `ν ← 2` (Nielsen's rule). Otherwise the step is
//! rejected and `λ ← λν`, `ν ← 2ν`. A step whose factorisation fails, or which leads to residuals that cannot be
//! evaluated or are not finite, is rejected in the same way.
//!
//! # Schur complement
//! Blocks marked with [`Problem::mark_eliminated`] (the per-view poses of a calibration, the points of a bundle
//! adjustment) are eliminated; the others are "global". Each residual block may depend on at most one free
//! eliminated block, so that, ordering eliminated blocks first, `H = [V W; Wᵀ U]` has a block-diagonal `V`. With
//! `b = −g = [b_e; b_g]`:
//!
//! ```text
//! Yₖ = Vₖ⁻¹ Wₖ,   S = U − Σₖ Wₖᵀ Yₖ,   S δ_g = b_g − Σₖ Yₖᵀ b_e,ₖ,   δ_e,ₖ = Vₖ⁻¹ b_e,ₖ − Yₖ δ_g
//! ```
//!
//! Every `Vₖ` (damped) and the dense reduced system `S` are factored by Cholesky; `Wₖ` is stored only over the
//! global parameters that share a residual with block `k`. Without eliminated blocks this is one dense Cholesky
//! solve; without global blocks it is independent per-block solves. [`LinearSolver::Dense`] ignores the marks.
//!
//! # Evaluation
//! Each residual block is evaluated with zeroed Jacobian slices; its `J̃ᵀJ̃` blocks and `J̃ᵀr̃` go straight into the
//! block storage (no global Jacobian is formed), with buffers allocated once per solve. The trial point of every
//! step is linearised at once, so an accepted step costs one evaluation pass. `SolverOptions::num_threads` splits
//! the residual blocks into contiguous ranges evaluated in parallel and summed in a fixed order.
//!
//! # Termination
//! The solver stops ([`TerminationReason`]) when `max |g| ≤ gradient_tolerance`; when a step satisfies
//! `|δ| ≤ parameter_tolerance · (|x| + parameter_tolerance)`; when an accepted step lowers the cost by at most
//! `function_tolerance · F`; after `max_iterations` iterations; or, as a failure, when `λ` exceeds `max_lambda`
//! without any step lowering the cost. The problem is left at the best point found, whatever the reason.
//!
//! # Covariance
//! [`covariance`] evaluates `J̃` at the current values (normally the solution) and returns `σ² H⁻¹` for the
//! requested blocks, computed through the same Schur structure: `Cov(g, g) = S⁻¹`, `Cov(eₖ, g) = −Yₖ S⁻¹`,
//! `Cov(eₖ, eₗ) = δₖₗ Vₖ⁻¹ + Yₖ S⁻¹ Yₗᵀ`. The factor `σ²` is the residual variance estimated from the fit,
//! `σ̂² = 2F / (m − n)` (m scalar residuals, n free parameters), or a known measurement variance
//! ([`VarianceScale`]). Fixed parameters have zero rows and columns. A singular `H` is an error naming the
//! parameter at the failing pivot.
//!
//! # Checking Jacobians
//! [`check_jacobians`] and [`check_problem_jacobians`] compare analytic Jacobians with central differences; every
//! residual block in the project should be tested with them.

mod check;
mod covariance;
mod dense;
mod evaluate;
mod loss;
mod problem;
mod schur;
mod solver;
mod structure;
#[cfg(test)]
mod testing;

pub use check::{
    BlockCheck, DEFAULT_CHECK_STEP, JacobianCheck, check_jacobians, check_problem_jacobians,
};
pub use covariance::{Covariance, CovarianceOptions, VarianceScale, covariance};
pub use loss::Loss;
pub use problem::{BlockId, Problem, ResidualBlock, ResidualId, write_row_major};
pub use solver::{LinearSolver, SolverOptions, Summary, TerminationReason, solve};
