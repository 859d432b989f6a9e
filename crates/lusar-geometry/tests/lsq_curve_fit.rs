//! Curve fits with known answers: an exponential decay and Rosenbrock's function as least squares.

use approx::assert_relative_eq;
use lusar_geometry::lsq::{
    DEFAULT_CHECK_STEP, Loss, Problem, ResidualBlock, SolverOptions, TerminationReason,
    check_problem_jacobians, solve,
};
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// `y − (a e^{b x} + c)` for one sample, over the block `[a, b, c]`.
struct ExpSample {
    x: f64,
    y: f64,
}

impl ResidualBlock for ExpSample {
    fn num_residuals(&self) -> usize {
        1
    }
    fn parameter_block_sizes(&self) -> &[usize] {
        &[3]
    }
    fn evaluate(&self, p: &[&[f64]], r: &mut [f64], j: Option<&mut [&mut [f64]]>) -> bool {
        let (a, b, c) = (p[0][0], p[0][1], p[0][2]);
        let e = (b * self.x).exp();
        r[0] = self.y - (a * e + c);
        if let Some(j) = j {
            j[0].copy_from_slice(&[-e, -a * self.x * e, -1.0]);
        }
        true
    }
}

fn exp_problem(ys: &[(f64, f64)], start: [f64; 3]) -> (Problem, lusar_geometry::lsq::BlockId) {
    let mut p = Problem::new();
    let id = p.add_parameter_block(&start);
    for &(x, y) in ys {
        p.add_residual_block(ExpSample { x, y }, &[id], Loss::Squared)
            .unwrap();
    }
    (p, id)
}

fn model(x: f64) -> f64 {
    2.5 * (-1.3 * x).exp() + 0.5
}

#[test]
fn exponential_fit_recovers_the_exact_parameters() {
    let data: Vec<(f64, f64)> = (0..40)
        .map(|i| i as f64 * 0.1)
        .map(|x| (x, model(x)))
        .collect();
    let (mut p, id) = exp_problem(&data, [1.0, -0.3, 0.0]);
    for check in check_problem_jacobians(&p, DEFAULT_CHECK_STEP).unwrap() {
        assert!(check.max_rel_error() < 1e-7, "{check:?}");
    }
    let summary = solve(&mut p, &SolverOptions::default()).unwrap();
    assert!(summary.is_converged(), "{summary}");
    let v = p.values(id).unwrap();
    assert_relative_eq!(v[0], 2.5, epsilon = 1e-10);
    assert_relative_eq!(v[1], -1.3, epsilon = 1e-10);
    assert_relative_eq!(v[2], 0.5, epsilon = 1e-10);
    assert!(summary.final_cost < 1e-20, "{summary}");
}

#[test]
fn noisy_exponential_fit_satisfies_the_normal_equations() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let noise = Normal::new(0.0, 0.05).unwrap();
    let data: Vec<(f64, f64)> = (0..60)
        .map(|i| i as f64 * 0.07)
        .map(|x| (x, model(x) + noise.sample(&mut rng)))
        .collect();
    let (mut p, id) = exp_problem(&data, [1.0, -0.3, 0.0]);
    let options = SolverOptions::default();
    let summary = solve(&mut p, &options).unwrap();
    assert!(summary.is_converged(), "{summary}");
    // At the minimum Jᵀr = 0; build J and r independently of the solver.
    let v = p.values(id).unwrap().to_vec();
    let (a, b) = (v[0], v[1]);
    let j = DMatrix::from_fn(data.len(), 3, |i, c| {
        let (x, e) = (data[i].0, (b * data[i].0).exp());
        [-e, -a * x * e, -1.0][c]
    });
    let r = DVector::from_fn(data.len(), |i, _| {
        data[i].1 - (a * (b * data[i].0).exp() + v[2])
    });
    let g = j.transpose() * &r;
    assert!(g.amax() < 1e-9, "gradient {g}");
    // The Gauss-Newton step still to go is negligible in units of the parameters' standard deviations: the
    // function tolerance promises z = |δ|_(σ²H⁻¹)⁻¹ ≤ √(tol · m) (see `SolverOptions::function_tolerance`).
    let h = j.transpose() * &j;
    let step = h.clone().cholesky().unwrap().solve(&g);
    let sigma2 = r.norm_squared() / (data.len() - 3) as f64;
    let z = ((step.transpose() * &h * &step)[0] / sigma2).sqrt();
    assert!(
        z < (options.function_tolerance * data.len() as f64).sqrt(),
        "z = {z:e}"
    );
    assert_relative_eq!(
        summary.final_cost,
        0.5 * r.norm_squared(),
        max_relative = 1e-12
    );
    // And the fit is close to the truth (sanity: 0.05 noise on 60 samples).
    assert!(
        (a - 2.5).abs() < 0.1 && (b + 1.3).abs() < 0.1 && (v[2] - 0.5).abs() < 0.05,
        "{v:?}"
    );
}

/// Rosenbrock: `r = [10 (y − x²), 1 − x]` over two one-dimensional blocks.
struct Rosenbrock;

impl ResidualBlock for Rosenbrock {
    fn num_residuals(&self) -> usize {
        2
    }
    fn parameter_block_sizes(&self) -> &[usize] {
        &[1, 1]
    }
    fn evaluate(&self, p: &[&[f64]], r: &mut [f64], j: Option<&mut [&mut [f64]]>) -> bool {
        let (x, y) = (p[0][0], p[1][0]);
        r[0] = 10.0 * (y - x * x);
        r[1] = 1.0 - x;
        if let Some(j) = j {
            j[0].copy_from_slice(&[-20.0 * x, -1.0]);
            j[1].copy_from_slice(&[10.0, 0.0]);
        }
        true
    }
}

#[test]
fn rosenbrock_converges_to_the_exact_minimum() {
    let mut p = Problem::new();
    let x = p.add_parameter_block(&[-1.2]);
    let y = p.add_parameter_block(&[1.0]);
    p.add_residual_block(Rosenbrock, &[x, y], Loss::Squared)
        .unwrap();
    for check in check_problem_jacobians(&p, DEFAULT_CHECK_STEP).unwrap() {
        assert!(check.max_rel_error() < 1e-7, "{check:?}");
    }
    let summary = solve(&mut p, &SolverOptions::default()).unwrap();
    assert!(summary.is_converged(), "{summary}");
    assert!(summary.iterations < 50, "{summary}");
    // r(−1.2, 1) = [10 (1 − 1.44), 2.2]
    assert_relative_eq!(
        summary.initial_cost,
        0.5 * (4.4f64.powi(2) + 2.2f64.powi(2)),
        max_relative = 1e-12
    );
    // The default gradient tolerance g = 1e-10 bounds the error by |H⁻¹| g, with H = JᵀJ = [401 −200; −200 100]
    // at the minimum (smallest eigenvalue 0.4): 2.5e-10.
    assert_relative_eq!(p.values(x).unwrap()[0], 1.0, epsilon = 2.5e-10);
    assert_relative_eq!(p.values(y).unwrap()[0], 1.0, epsilon = 2.5e-10);
    // With the gradient and cost criteria off, it goes on to the round-off floor.
    let tight = SolverOptions {
        gradient_tolerance: 0.0,
        function_tolerance: 0.0,
        parameter_tolerance: 1e-15,
        ..Default::default()
    };
    let summary = solve(&mut p, &tight).unwrap();
    assert!(summary.is_converged(), "{summary}");
    assert_relative_eq!(p.values(x).unwrap()[0], 1.0, epsilon = 1e-14);
    assert_relative_eq!(p.values(y).unwrap()[0], 1.0, epsilon = 1e-14);
}

/// `ln x − ln 0.01`: cannot be evaluated for `x ≤ 0`, where the first Gauss-Newton step from `x = 1` lands.
struct Log;

impl ResidualBlock for Log {
    fn num_residuals(&self) -> usize {
        1
    }
    fn parameter_block_sizes(&self) -> &[usize] {
        &[1]
    }
    fn evaluate(&self, p: &[&[f64]], r: &mut [f64], j: Option<&mut [&mut [f64]]>) -> bool {
        let x = p[0][0];
        if x <= 0.0 {
            return false;
        }
        r[0] = x.ln() - 0.01f64.ln();
        if let Some(j) = j {
            j[0][0] = 1.0 / x;
        }
        true
    }
}

#[test]
fn steps_into_regions_that_cannot_be_evaluated_are_rejected() {
    let mut p = Problem::new();
    let x = p.add_parameter_block(&[1.0]);
    p.add_residual_block(Log, &[x], Loss::Squared).unwrap();
    let summary = solve(&mut p, &SolverOptions::default()).unwrap();
    assert!(summary.is_converged(), "{summary}");
    assert!(
        summary.successful_steps < summary.iterations,
        "the first step must have been rejected: {summary}"
    );
    assert_relative_eq!(p.values(x).unwrap()[0], 0.01, max_relative = 1e-10);
}

#[test]
fn a_problem_already_at_its_minimum_stops_on_the_gradient() {
    let data: Vec<(f64, f64)> = (0..10)
        .map(|i| i as f64 * 0.3)
        .map(|x| (x, model(x)))
        .collect();
    let (mut p, id) = exp_problem(&data, [2.5, -1.3, 0.5]);
    let summary = solve(&mut p, &SolverOptions::default()).unwrap();
    assert_eq!(summary.termination, TerminationReason::GradientTolerance);
    assert_eq!(summary.iterations, 0);
    assert_eq!(p.values(id).unwrap(), &[2.5, -1.3, 0.5]);
}
