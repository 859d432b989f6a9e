//! Levenberg-Marquardt with Marquardt's diagonal scaling and Nielsen's damping update.

use std::fmt;
use std::time::{Duration, Instant};

use super::evaluate::{Linearizer, NormalEquations};
use super::problem::Problem;
use super::schur::SchurSolver;
use super::structure::Layout;
use crate::error::{GeometryError, Result};

/// Below this the damping `λ` is clamped: `λ·Dᵢᵢ` is then under the round-off of `Hᵢᵢ` and has no effect, and
/// Nielsen's multiplicative update could never leave an underflowed `λ = 0`.
const MIN_LAMBDA: f64 = 1e-16;

/// Pivots of the damped normal equations smaller than this fraction of their diagonal entry are treated as a
/// failed factorisation (the step is rejected and `λ` raised): the system has lost all but ~2 significant digits.
const STEP_MIN_RELATIVE_PIVOT: f64 = 1e-14;

/// How the normal equations are solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LinearSolver {
    /// Eliminate the blocks marked with [`Problem::mark_eliminated`] by the Schur complement, then solve the dense
    /// reduced system over the other ("global") blocks. Without eliminated blocks this is a dense solve.
    #[default]
    SchurComplement,
    /// Ignore the elimination marks and solve one dense system over all free parameters (for testing, or for
    /// problems so small that the structure does not matter).
    Dense,
}

/// Options of [`solve`]. The defaults suit calibration problems with pixel residuals started near the solution.
#[derive(Debug, Clone, PartialEq)]
pub struct SolverOptions {
    /// Maximum number of iterations (accepted and rejected steps both count). 100: from a reasonable start LM
    /// converges in 5–20 iterations; needing more means a poor start or an ill-posed problem, worth reporting.
    pub max_iterations: usize,
    /// Stop when an accepted step lowers the cost by at most this fraction of it. 1e-10: the excess cost of a
    /// parameter error of `z` standard deviations is `z²/m` of the cost (m residuals), so stopping leaves
    /// `z ≤ √(1e-10·m)`, about 1e-3 for 10⁴ residuals, even where convergence is only linear.
    pub function_tolerance: f64,
    /// Stop when the step satisfies `|δ| ≤ tol · (|x| + tol)` (Euclidean norms over the free parameters). 1e-10:
    /// ten orders of magnitude below the parameters, far below any standard deviation, still well above round-off.
    pub parameter_tolerance: f64,
    /// Stop when `max |J̃ᵀr̃| ≤ tol` (absolute, in cost units per parameter unit). 1e-10: a zero-residual problem
    /// reaches it at the exact solution; on noisy data the function or parameter tolerance usually stops first.
    pub gradient_tolerance: f64,
    /// Initial damping `λ` (relative to the diagonal of `JᵀJ`). 1e-4: nearly a Gauss-Newton step, which is right
    /// when starting close to the solution; poor steps are rejected and `λ` grows geometrically.
    pub initial_lambda: f64,
    /// The solver gives up (with [`TerminationReason::Failed`]) when `λ` exceeds this. 1e16: the step is then a
    /// gradient step scaled below round-off, and no decrease of the cost was found.
    pub max_lambda: f64,
    /// Floor on the Marquardt scaling `Dᵢᵢ = clamp(Hᵢᵢ, min, max)`. 1e-6: keeps the damping positive for
    /// parameters the residuals do not (yet) see, without affecting any observed parameter.
    pub min_diagonal: f64,
    /// Ceiling on the Marquardt scaling. 1e32: only there to keep `λ·Dᵢᵢ` finite.
    pub max_diagonal: f64,
    /// A step is accepted when the actual cost decrease is at least this fraction of the decrease predicted by the
    /// linear model (gain ratio ρ). 1e-3: accept any step that decreases the cost noticeably relative to the model.
    pub min_relative_decrease: f64,
    /// How the normal equations are solved.
    pub linear_solver: LinearSolver,
    /// Threads evaluating the residual blocks (contiguous ranges, at least 256 blocks each). 1: deterministic
    /// to the last bit on every machine and polite on shared ones; raise it for large problems when cores are free.
    /// Results with different thread counts differ only by round-off (the sums are taken in another order).
    pub num_threads: usize,
}

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions {
            max_iterations: 100,
            function_tolerance: 1e-10,
            parameter_tolerance: 1e-10,
            gradient_tolerance: 1e-10,
            initial_lambda: 1e-4,
            max_lambda: 1e16,
            min_diagonal: 1e-6,
            max_diagonal: 1e32,
            min_relative_decrease: 1e-3,
            linear_solver: LinearSolver::SchurComplement,
            num_threads: 1,
        }
    }
}

impl SolverOptions {
    fn validate(&self) -> Result<()> {
        let positive = [
            ("function_tolerance", self.function_tolerance),
            ("parameter_tolerance", self.parameter_tolerance),
            ("gradient_tolerance", self.gradient_tolerance),
            ("initial_lambda", self.initial_lambda),
            ("max_lambda", self.max_lambda),
            ("min_diagonal", self.min_diagonal),
            ("max_diagonal", self.max_diagonal),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v >= 0.0) {
                return Err(GeometryError::InvalidArgument(format!(
                    "solver option {name} must be finite and >= 0, got {v}"
                )));
            }
        }
        if !(self.initial_lambda > 0.0
            && self.min_diagonal > 0.0
            && self.min_diagonal <= self.max_diagonal)
        {
            return Err(GeometryError::InvalidArgument(
                "solver options need initial_lambda > 0 and 0 < min_diagonal <= max_diagonal"
                    .into(),
            ));
        }
        if self.num_threads == 0 {
            return Err(GeometryError::InvalidArgument(
                "num_threads must be at least 1".into(),
            ));
        }
        if !(self.min_relative_decrease >= 0.0 && self.min_relative_decrease < 1.0) {
            return Err(GeometryError::InvalidArgument(format!(
                "min_relative_decrease must be in [0, 1), got {}",
                self.min_relative_decrease
            )));
        }
        Ok(())
    }
}

/// Why the solver stopped.
#[derive(Debug, Clone, PartialEq)]
pub enum TerminationReason {
    /// `max |J̃ᵀr̃| ≤ gradient_tolerance`.
    GradientTolerance,
    /// The step became smaller than `parameter_tolerance` relative to the parameters.
    ParameterTolerance,
    /// An accepted step lowered the cost by less than `function_tolerance` of it.
    FunctionTolerance,
    /// `max_iterations` reached before convergence: the values are the best found, not a converged solution.
    MaxIterations,
    /// No step could lower the cost (the damping exceeded `max_lambda`); the values are the best found. The
    /// message says what was seen.
    Failed(String),
}

impl TerminationReason {
    /// Whether this is one of the convergence criteria.
    pub fn is_converged(&self) -> bool {
        matches!(
            self,
            TerminationReason::GradientTolerance
                | TerminationReason::ParameterTolerance
                | TerminationReason::FunctionTolerance
        )
    }
}

/// What [`solve`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Cost `½ Σ ρ(|r|²)` at the initial values.
    pub initial_cost: f64,
    /// Cost at the returned values.
    pub final_cost: f64,
    /// Iterations run (accepted and rejected steps).
    pub iterations: usize,
    /// Accepted steps.
    pub successful_steps: usize,
    /// Why the solver stopped.
    pub termination: TerminationReason,
    /// `max |J̃ᵀr̃|` at the returned values.
    pub final_gradient_max_norm: f64,
    /// The damping `λ` when the solver stopped.
    pub final_lambda: f64,
    /// Number of residual blocks.
    pub num_residual_blocks: usize,
    /// Number of scalar residuals `m`.
    pub num_residuals: usize,
    /// Number of free parameters `n` (fixed blocks and components excluded).
    pub num_free_parameters: usize,
    /// Number of parameters eliminated by the Schur complement.
    pub num_eliminated_parameters: usize,
    /// Wall time of the whole solve.
    pub total_time: Duration,
    /// Time spent evaluating residuals and forming the normal equations.
    pub evaluation_time: Duration,
    /// Time spent in the Schur elimination and linear solves.
    pub linear_solver_time: Duration,
}

impl Summary {
    /// Whether the solver converged (see [`TerminationReason::is_converged`]).
    pub fn is_converged(&self) -> bool {
        self.termination.is_converged()
    }

    /// The RMS of the (robustified) residuals at the solution, `√(2·cost / m)`.
    pub fn final_rms(&self) -> f64 {
        if self.num_residuals == 0 {
            0.0
        } else {
            (2.0 * self.final_cost / self.num_residuals as f64).sqrt()
        }
    }
}

impl Summary {
    /// The summary without its wall-clock time: the same bytes for the same solve on any machine, for files that
    /// must be reproducible (the [`fmt::Display`] form adds the time).
    pub fn text_without_time(&self) -> String {
        format!(
            "LM: {:?} after {} iterations ({} accepted); cost {:.6e} -> {:.6e} (rms {:.4e}); {} residuals, {} free \
             parameters ({} eliminated)",
            self.termination,
            self.iterations,
            self.successful_steps,
            self.initial_cost,
            self.final_cost,
            self.final_rms(),
            self.num_residuals,
            self.num_free_parameters,
            self.num_eliminated_parameters,
        )
    }
}

impl fmt::Display for Summary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}; {:.3} ms",
            self.text_without_time(),
            self.total_time.as_secs_f64() * 1e3
        )
    }
}

/// Minimises `½ Σᵢ ρᵢ(|rᵢ(x)|²)` over the free parameters of `problem` by Levenberg-Marquardt, leaving the best
/// values found in the problem.
///
/// Errors when the problem is malformed (a residual depending on two eliminated blocks, non-finite parameters) or
/// cannot be evaluated at the initial values (a residual block returns `false`, non-finite residuals or
/// Jacobians). Problems met later (a step into a region where the residuals cannot be evaluated, a failed
/// factorisation) reject the step; if no step can be found the summary says [`TerminationReason::Failed`].
pub fn solve(problem: &mut Problem, options: &SolverOptions) -> Result<Summary> {
    let start = Instant::now();
    options.validate()?;
    let layout = Layout::new(problem, options.linear_solver)?;
    let n = layout.n();
    let mut evaluator = Linearizer::new(&layout, options.num_threads);
    let mut eqs = NormalEquations::new(&layout);
    let mut trial = NormalEquations::new(&layout);
    let mut schur = SchurSolver::new(&layout);
    let mut x = problem.values.clone();
    let mut x_trial = x.clone();
    let mut step = vec![0.0; n];
    let mut scaling = vec![0.0; n];

    let mut evaluation_time = Duration::ZERO;
    let mut linear_solver_time = Duration::ZERO;
    let t = Instant::now();
    evaluator
        .linearize(problem, &layout, &x, &mut eqs)
        .map_err(|e| e.into_error("initial parameters"))?;
    evaluation_time += t.elapsed();
    let initial_cost = eqs.cost;

    let mut lambda = options.initial_lambda;
    let mut nu = 2.0;
    let mut iterations = 0;
    let mut successful_steps = 0;
    let termination = if eqs.gradient_max_norm() <= options.gradient_tolerance {
        TerminationReason::GradientTolerance
    } else {
        loop {
            if iterations >= options.max_iterations {
                break TerminationReason::MaxIterations;
            }
            iterations += 1;
            eqs.diagonal(&layout, &mut scaling);
            for d in &mut scaling {
                *d = d.clamp(options.min_diagonal, options.max_diagonal);
            }
            let t = Instant::now();
            let factored = schur.factor(
                &layout,
                &eqs,
                Some((lambda, &scaling)),
                STEP_MIN_RELATIVE_PIVOT,
            );
            if factored.is_ok() {
                schur.solve(&layout, &eqs.g, &mut step);
            }
            linear_solver_time += t.elapsed();

            let mut accepted = None;
            if factored.is_ok() && step.iter().all(|s| s.is_finite()) {
                let (mut x_norm2, mut step_norm2) = (0.0, 0.0);
                for fb in &layout.free {
                    for c in 0..fb.dim {
                        let (xv, dv) = (x[fb.value_offset + c], step[fb.offset + c]);
                        x_norm2 += xv * xv;
                        step_norm2 += dv * dv;
                        x_trial[fb.value_offset + c] = xv + dv;
                    }
                }
                let tol = options.parameter_tolerance;
                if step_norm2.sqrt() <= tol * (x_norm2.sqrt() + tol) {
                    break TerminationReason::ParameterTolerance;
                }
                // Decrease predicted by the model: L(0) − L(δ) = ½ (λ δᵀDδ − gᵀδ), with (H + λD)δ = −g.
                let predicted: f64 = 0.5
                    * step
                        .iter()
                        .zip(&scaling)
                        .zip(&eqs.g)
                        .map(|((s, d), g)| lambda * d * s * s - g * s)
                        .sum::<f64>();
                let t = Instant::now();
                let evaluated = evaluator.linearize(problem, &layout, &x_trial, &mut trial);
                evaluation_time += t.elapsed();
                if evaluated.is_ok() && predicted > 0.0 {
                    let actual = eqs.cost - trial.cost;
                    let rho = actual / predicted;
                    if rho > options.min_relative_decrease {
                        accepted = Some((rho, actual));
                    }
                }
            }

            match accepted {
                Some((rho, actual)) => {
                    let previous_cost = eqs.cost;
                    std::mem::swap(&mut x, &mut x_trial);
                    std::mem::swap(&mut eqs, &mut trial);
                    // x_trial now holds the previous point: its free components are overwritten by the next trial
                    // and its fixed ones never differ from x.
                    successful_steps += 1;
                    lambda = (lambda * (1.0 / 3.0f64).max(1.0 - (2.0 * rho - 1.0).powi(3)))
                        .max(MIN_LAMBDA);
                    nu = 2.0;
                    if actual <= options.function_tolerance * previous_cost {
                        break TerminationReason::FunctionTolerance;
                    }
                    if eqs.gradient_max_norm() <= options.gradient_tolerance {
                        break TerminationReason::GradientTolerance;
                    }
                }
                None => {
                    lambda *= nu;
                    nu *= 2.0;
                    if lambda > options.max_lambda {
                        break TerminationReason::Failed(format!(
                            "no step lowered the cost (damping exceeded {:e}; cost {:.6e}, max gradient {:.3e})",
                            options.max_lambda,
                            eqs.cost,
                            eqs.gradient_max_norm()
                        ));
                    }
                }
            }
        }
    };

    problem.values.copy_from_slice(&x);
    Ok(Summary {
        initial_cost,
        final_cost: eqs.cost,
        iterations,
        successful_steps,
        termination,
        final_gradient_max_norm: eqs.gradient_max_norm(),
        final_lambda: lambda,
        num_residual_blocks: problem.num_residual_blocks(),
        num_residuals: problem.num_residuals(),
        num_free_parameters: layout.num_free_parameters(),
        num_eliminated_parameters: layout.n_elim
            - layout
                .fixed_components
                .iter()
                .filter(|(i, _, _)| *i < layout.n_elim)
                .count(),
        total_time: start.elapsed(),
        evaluation_time,
        linear_solver_time,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lsq::testing::random_linear_problem;
    use approx::assert_relative_eq;
    use nalgebra::DVector;

    #[test]
    fn linear_problem_reaches_the_normal_equation_solution() {
        for solver in [LinearSolver::SchurComplement, LinearSolver::Dense] {
            let (mut p, _, j, b) = random_linear_problem(7, 4);
            let expected = (j.transpose() * &j)
                .cholesky()
                .unwrap()
                .solve(&(j.transpose() * &b));
            let summary = solve(
                &mut p,
                &SolverOptions {
                    linear_solver: solver,
                    ..Default::default()
                },
            )
            .unwrap();
            assert!(summary.is_converged(), "{summary}");
            assert!(summary.iterations <= 4, "{summary}");
            assert_relative_eq!(
                DVector::from_column_slice(&p.values),
                expected,
                epsilon = 1e-10
            );
            let r = &j * &expected - &b;
            assert_relative_eq!(
                summary.final_cost,
                0.5 * r.norm_squared(),
                max_relative = 1e-12
            );
            assert_eq!(summary.num_residuals, j.nrows());
            assert_eq!(summary.num_free_parameters, j.ncols());
        }
    }

    #[test]
    fn threads_change_only_round_off() {
        // 200 eliminated blocks give 602 residual blocks: two threads of 301 each.
        let (p0, _, j, b) = random_linear_problem(9, 200);
        let expected = (j.transpose() * &j)
            .cholesky()
            .unwrap()
            .solve(&(j.transpose() * &b));
        let mut costs = Vec::new();
        for threads in [1, 2, 3] {
            let (mut p, _, _, _) = random_linear_problem(9, 200);
            assert_eq!(p.values, p0.values);
            let options = SolverOptions {
                num_threads: threads,
                ..Default::default()
            };
            let summary = solve(&mut p, &options).unwrap();
            assert!(summary.is_converged(), "{summary}");
            assert_relative_eq!(
                DVector::from_column_slice(&p.values),
                expected,
                epsilon = 1e-10
            );
            costs.push(summary.initial_cost);
        }
        assert_relative_eq!(costs[0], costs[1], max_relative = 1e-13);
        assert_relative_eq!(costs[0], costs[2], max_relative = 1e-13);
        assert!(
            solve(
                &mut random_linear_problem(9, 2).0,
                &SolverOptions {
                    num_threads: 0,
                    ..Default::default()
                }
            )
            .is_err()
        );
    }

    #[test]
    fn max_iterations_is_reported_and_options_are_checked() {
        let (mut p, _, _, _) = random_linear_problem(8, 2);
        let options = SolverOptions {
            max_iterations: 0,
            ..Default::default()
        };
        let summary = solve(&mut p, &options).unwrap();
        assert_eq!(summary.termination, TerminationReason::MaxIterations);
        assert!(!summary.is_converged());
        let bad = SolverOptions {
            initial_lambda: -1.0,
            ..Default::default()
        };
        assert!(matches!(
            solve(&mut p, &bad),
            Err(GeometryError::InvalidArgument(_))
        ));
    }
}
