//! A synthetic single-camera calibration (pinhole + two radial terms, board poses eliminated by the Schur
//! complement): exact recovery without noise, an honest covariance under noise (Monte Carlo), Schur = dense,
//! fixed parameters, robust losses, and the Jacobian checker on the model.

use lusar_geometry::lsq::{
    BlockId, CovarianceOptions, DEFAULT_CHECK_STEP, LinearSolver, Loss, Problem, ResidualBlock,
    SolverOptions, check_jacobians, check_problem_jacobians, covariance, solve, write_row_major,
};
use lusar_geometry::transform::transform_point_with_jacobians;
use nalgebra::{
    DMatrix, DVector, Matrix2, Matrix2x3, Matrix2x6, Point3, Vector2, Vector3, Vector6,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

const NOISE_PX: f64 = 0.2;
const SQUARE_MM: f64 = 3.0;

/// Pixel of a camera-frame point, with Jacobians wrt the point (2x3) and `[fx, fy, cx, cy, k1, k2]` (2x6).
/// With `wrong`, the `∂u/∂k1` entry has a deliberate error, for the checker test.
fn project(
    k: &[f64],
    p: &Point3<f64>,
    wrong: bool,
) -> Option<(Vector2<f64>, Matrix2x3<f64>, Matrix2x6<f64>)> {
    if p.z <= 0.0 {
        return None;
    }
    let (fx, fy, cx, cy, k1, k2) = (k[0], k[1], k[2], k[3], k[4], k[5]);
    let (x, y) = (p.x / p.z, p.y / p.z);
    let r2 = x * x + y * y;
    let d = 1.0 + k1 * r2 + k2 * r2 * r2;
    let dd = 2.0 * (k1 + 2.0 * k2 * r2);
    let j_xy = Matrix2::new(
        fx * (d + x * x * dd),
        fx * x * y * dd,
        fy * x * y * dd,
        fy * (d + y * y * dd),
    );
    let j_norm = Matrix2x3::new(1.0 / p.z, 0.0, -x / p.z, 0.0, 1.0 / p.z, -y / p.z);
    let du_dk1 = if wrong {
        fx * x * r2 * 1.1
    } else {
        fx * x * r2
    };
    let j_k = Matrix2x6::new(
        x * d,
        0.0,
        1.0,
        0.0,
        du_dk1,
        fx * x * r2 * r2,
        0.0,
        y * d,
        0.0,
        1.0,
        fy * y * r2,
        fy * y * r2 * r2,
    );
    Some((
        Vector2::new(fx * x * d + cx, fy * y * d + cy),
        j_xy * j_norm,
        j_k,
    ))
}

/// The reprojection error of one board corner: blocks `[camera_from_board, intrinsics]`.
struct Corner {
    board: Point3<f64>,
    observed: Vector2<f64>,
    wrong: bool,
}

impl ResidualBlock for Corner {
    fn num_residuals(&self) -> usize {
        2
    }
    fn parameter_block_sizes(&self) -> &[usize] {
        &[6, 6]
    }
    fn evaluate(
        &self,
        params: &[&[f64]],
        residuals: &mut [f64],
        jacobians: Option<&mut [&mut [f64]]>,
    ) -> bool {
        let (p, j_pose, _) =
            transform_point_with_jacobians(&Vector6::from_column_slice(params[0]), &self.board);
        let Some((uv, j_p, j_k)) = project(params[1], &p, self.wrong) else {
            return false;
        };
        residuals.copy_from_slice((uv - self.observed).as_slice());
        if let Some(j) = jacobians {
            write_row_major(&(j_p * j_pose), j[0]);
            write_row_major(&j_k, j[1]);
        }
        true
    }
}

/// The true camera and board poses.
struct Scene {
    intrinsics: [f64; 6],
    poses: Vec<[f64; 6]>,
    board: Vec<Point3<f64>>,
}

fn scene(views: usize, k2: f64) -> Scene {
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    let board: Vec<Point3<f64>> = (0..6)
        .flat_map(|r| {
            (0..9).map(move |c| Point3::new(c as f64 * SQUARE_MM, r as f64 * SQUARE_MM, 0.0))
        })
        .collect();
    let centre = Vector3::new(4.0 * SQUARE_MM, 2.5 * SQUARE_MM, 0.0);
    let poses = (0..views)
        .map(|_| {
            let w = Vector3::new(
                rng.random_range(-0.5..0.5),
                rng.random_range(-0.5..0.5),
                rng.random_range(-0.3..0.3),
            );
            let rot = lusar_geometry::rotation::rotation_from_vector(&w);
            let c = Vector3::new(
                rng.random_range(-4.0..4.0),
                rng.random_range(-3.0..3.0),
                rng.random_range(40.0..70.0),
            );
            let t = c - rot * centre;
            [w.x, w.y, w.z, t.x, t.y, t.z]
        })
        .collect();
    Scene {
        intrinsics: [1020.0, 1015.0, 640.0, 512.0, -0.2, k2],
        poses,
        board,
    }
}

/// Observed corners per view with Gaussian noise of `sigma` px from `seed`.
fn observe(s: &Scene, sigma: f64, seed: u64) -> Vec<Vec<Vector2<f64>>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0, sigma).unwrap();
    s.poses
        .iter()
        .map(|pose| {
            s.board
                .iter()
                .map(|c| {
                    let (p, _, _) =
                        transform_point_with_jacobians(&Vector6::from_column_slice(pose), c);
                    let (uv, _, _) = project(&s.intrinsics, &p, false).unwrap();
                    uv + Vector2::new(noise.sample(&mut rng), noise.sample(&mut rng))
                })
                .collect()
        })
        .collect()
}

/// Start values: intrinsics off by a few percent with zero distortion, poses off by ~3° and 2 mm.
fn perturbed_start(s: &Scene, seed: u64) -> ([f64; 6], Vec<[f64; 6]>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let k = s.intrinsics;
    let start_k = [k[0] * 1.03, k[1] * 0.97, k[2] + 12.0, k[3] - 9.0, 0.0, 0.0];
    let poses = s
        .poses
        .iter()
        .map(|p| {
            let mut q = *p;
            for v in &mut q[..3] {
                *v += rng.random_range(-0.05..0.05);
            }
            for v in &mut q[3..] {
                *v += rng.random_range(-2.0..2.0);
            }
            q
        })
        .collect();
    (start_k, poses)
}

struct Calibration {
    problem: Problem,
    intrinsics: BlockId,
    poses: Vec<BlockId>,
}

fn build(
    s: &Scene,
    obs: &[Vec<Vector2<f64>>],
    start: &([f64; 6], Vec<[f64; 6]>),
    loss: Loss,
) -> Calibration {
    build_skipping(s, obs, start, loss, &[])
}

/// [`build`] without the corners `(view, corner)` in `skip`.
fn build_skipping(
    s: &Scene,
    obs: &[Vec<Vector2<f64>>],
    start: &([f64; 6], Vec<[f64; 6]>),
    loss: Loss,
    skip: &[(usize, usize)],
) -> Calibration {
    let mut problem = Problem::new();
    let poses: Vec<BlockId> = start
        .1
        .iter()
        .map(|p| problem.add_parameter_block(p))
        .collect();
    for &id in &poses {
        problem.mark_eliminated(id).unwrap();
    }
    let intrinsics = problem.add_parameter_block(&start.0);
    for (v, view) in obs.iter().enumerate() {
        for (i, (corner, uv)) in s.board.iter().zip(view).enumerate() {
            if skip.contains(&(v, i)) {
                continue;
            }
            let r = Corner {
                board: *corner,
                observed: *uv,
                wrong: false,
            };
            problem
                .add_residual_block(r, &[poses[v], intrinsics], loss)
                .unwrap();
        }
    }
    Calibration {
        problem,
        intrinsics,
        poses,
    }
}

fn truth_start(s: &Scene) -> ([f64; 6], Vec<[f64; 6]>) {
    (s.intrinsics, s.poses.clone())
}

fn values(c: &Calibration, id: BlockId) -> Vec<f64> {
    c.problem.values(id).unwrap().to_vec()
}

fn assert_close_to_truth(c: &Calibration, s: &Scene, tol: f64) {
    for (i, (e, t)) in values(c, c.intrinsics)
        .iter()
        .zip(&s.intrinsics)
        .enumerate()
    {
        assert!(
            (e - t).abs() <= tol * t.abs().max(1.0),
            "intrinsic {i}: {e} vs {t}"
        );
    }
    for (v, (id, truth)) in c.poses.iter().zip(&s.poses).enumerate() {
        for (i, (e, t)) in values(c, *id).iter().zip(truth).enumerate() {
            assert!(
                (e - t).abs() <= tol * t.abs().max(1.0),
                "pose {v} component {i}: {e} vs {t}"
            );
        }
    }
}

#[test]
fn noise_free_calibration_recovers_the_truth() {
    let s = scene(10, 0.05);
    let obs = observe(&s, 0.0, 1);
    let mut c = build(&s, &obs, &perturbed_start(&s, 2), Loss::Squared);
    for check in check_problem_jacobians(&c.problem, DEFAULT_CHECK_STEP).unwrap() {
        assert!(check.max_rel_error() < 1e-6, "{check:?}");
    }
    let summary = solve(&mut c.problem, &SolverOptions::default()).unwrap();
    assert!(summary.is_converged(), "{summary}");
    assert_eq!(summary.num_residuals, 10 * 54 * 2);
    assert_eq!(summary.num_free_parameters, 66);
    assert_eq!(summary.num_eliminated_parameters, 60);
    assert!(summary.final_cost < 1e-18, "{summary}");
    assert_close_to_truth(&c, &s, 1e-9);
}

#[test]
fn the_checker_catches_a_wrong_projection_jacobian() {
    let s = scene(1, 0.05);
    let pose = s.poses[0];
    let corner = s.board[10];
    for wrong in [false, true] {
        let r = Corner {
            board: corner,
            observed: Vector2::zeros(),
            wrong,
        };
        let check = check_jacobians(&r, &[&pose, &s.intrinsics], DEFAULT_CHECK_STEP).unwrap();
        assert!(check.blocks[0].max_rel_error < 1e-6, "{check:?}");
        if wrong {
            // ∂u/∂k1 is 10% too large: the column-wise relative error is 0.1/1.1.
            assert!(check.blocks[1].max_rel_error > 0.05, "{check:?}");
            assert_eq!(check.blocks[1].worst, (0, 4));
        } else {
            assert!(check.blocks[1].max_rel_error < 1e-6, "{check:?}");
        }
    }
}

#[test]
fn schur_and_dense_solves_agree() {
    let s = scene(8, 0.05);
    let obs = observe(&s, NOISE_PX, 3);
    let start = perturbed_start(&s, 4);
    let run = |solver: LinearSolver, max_iterations: usize| {
        let mut c = build(&s, &obs, &start, Loss::Squared);
        let options = SolverOptions {
            linear_solver: solver,
            max_iterations,
            ..Default::default()
        };
        solve(&mut c.problem, &options).unwrap();
        c
    };
    // One step from the same start: the same step, to round-off.
    let (schur, dense) = (
        run(LinearSolver::SchurComplement, 1),
        run(LinearSolver::Dense, 1),
    );
    let flat = |c: &Calibration| -> Vec<f64> {
        let mut v = values(c, c.intrinsics);
        for &p in &c.poses {
            v.extend(values(c, p));
        }
        v
    };
    let start_flat: Vec<f64> = start
        .0
        .iter()
        .chain(start.1.iter().flatten())
        .copied()
        .collect();
    let (a, b) = (flat(&schur), flat(&dense));
    for i in 0..a.len() {
        let step = (a[i] - start_flat[i]).abs();
        assert!(
            (a[i] - b[i]).abs() <= 1e-9 * step.max(1e-3),
            "component {i}: {} vs {}",
            a[i],
            b[i]
        );
    }
    assert!(
        a.iter().zip(&start_flat).any(|(x, y)| (x - y).abs() > 1e-3),
        "the step must not be trivial"
    );
    // Full solves and covariances agree too.
    let (schur, dense) = (
        run(LinearSolver::SchurComplement, 100),
        run(LinearSolver::Dense, 100),
    );
    let mut blocks = vec![schur.intrinsics];
    blocks.extend(&schur.poses[..3]);
    let cs = covariance(&schur.problem, &blocks, &CovarianceOptions::default()).unwrap();
    let dense_options = CovarianceOptions {
        linear_solver: LinearSolver::Dense,
        ..Default::default()
    };
    let cd = covariance(&dense.problem, &blocks, &dense_options).unwrap();
    for (x, y) in flat(&schur).iter().zip(flat(&dense)) {
        assert!((x - y).abs() <= 1e-9 * x.abs().max(1.0), "{x} vs {y}");
    }
    let scale = cs.matrix().amax();
    assert!((cs.matrix() - cd.matrix()).amax() <= 1e-8 * scale);
}

#[test]
fn fixed_blocks_and_components_do_not_move() {
    // The truth has k2 = 0, which is also the start value of the fixed component.
    let s = scene(8, 0.0);
    let obs = observe(&s, 0.0, 5);
    let mut start = perturbed_start(&s, 6);
    start.1[0] = s.poses[0];
    let mut c = build(&s, &obs, &start, Loss::Squared);
    c.problem.set_block_fixed(c.poses[0]).unwrap();
    c.problem.set_components_fixed(c.intrinsics, &[5]).unwrap();
    let summary = solve(&mut c.problem, &SolverOptions::default()).unwrap();
    assert!(summary.is_converged(), "{summary}");
    assert_eq!(summary.num_free_parameters, 7 * 6 + 5);
    assert_eq!(
        values(&c, c.poses[0]),
        s.poses[0].to_vec(),
        "fixed block moved"
    );
    assert_eq!(values(&c, c.intrinsics)[5], 0.0, "fixed component moved");
    assert_close_to_truth(&c, &s, 1e-9);
    let cov = covariance(
        &c.problem,
        &[c.intrinsics, c.poses[0], c.poses[1]],
        &CovarianceOptions::default(),
    )
    .unwrap();
    let m = cov.matrix();
    for i in 0..m.nrows() {
        assert_eq!(m[(5, i)], 0.0);
        assert_eq!(m[(i, 5)], 0.0);
    }
    assert!(
        cov.block(c.poses[0], c.poses[0])
            .unwrap()
            .iter()
            .all(|&x| x == 0.0)
    );
    assert!(cov.std_devs(c.poses[1]).unwrap().iter().all(|&x| x > 0.0));
    // A fixed component at a wrong value stays there too, and the rest still converges.
    let s = scene(8, 0.05);
    let obs = observe(&s, 0.0, 7);
    let mut c = build(&s, &obs, &perturbed_start(&s, 8), Loss::Squared);
    c.problem
        .set_components_fixed(c.intrinsics, &[1, 5])
        .unwrap();
    let before = values(&c, c.intrinsics);
    let summary = solve(&mut c.problem, &SolverOptions::default()).unwrap();
    assert!(summary.is_converged(), "{summary}");
    let after = values(&c, c.intrinsics);
    assert_eq!((after[1], after[5]), (before[1], before[5]));
    assert!(
        (after[0] - before[0]).abs() > 1.0,
        "free components must move"
    );
}

/// Distance between two intrinsics vectors in units of the clean fit's standard deviations (max over components).
fn sigma_distance(a: &[f64], b: &[f64], sd: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .zip(sd)
        .map(|((x, y), s)| (x - y).abs() / s)
        .fold(0.0, f64::max)
}

#[test]
fn robust_losses_down_weight_a_gross_outlier() {
    let s = scene(8, 0.05);
    let clean_obs = observe(&s, NOISE_PX, 9);
    // Two corners mis-detected by ~45 px (a swapped corner, say).
    let outliers = [(2, 20), (5, 33)];
    let mut bad_obs = clean_obs.clone();
    bad_obs[2][20] += Vector2::new(40.0, -25.0);
    bad_obs[5][33] += Vector2::new(-30.0, 35.0);
    let start = perturbed_start(&s, 10);
    let fit = |obs: &[Vec<Vector2<f64>>], loss: Loss, skip: &[(usize, usize)]| {
        let mut c = build_skipping(&s, obs, &start, loss, skip);
        let summary = solve(&mut c.problem, &SolverOptions::default()).unwrap();
        assert!(summary.is_converged(), "{summary}");
        c
    };
    let clean = fit(&clean_obs, Loss::Squared, &[]);
    let clean_k = values(&clean, clean.intrinsics);
    let sd = covariance(
        &clean.problem,
        &[clean.intrinsics],
        &CovarianceOptions::default(),
    )
    .unwrap()
    .std_devs(clean.intrinsics)
    .unwrap();
    // The shift each loss suffers from the outliers: its fit with them against its fit with those two corners
    // deleted (what an ideal outlier rejection would give).
    let shift = |loss: Loss| {
        let with = fit(&bad_obs, loss, &[]);
        let without = fit(&clean_obs, loss, &outliers);
        let k = values(&with, with.intrinsics);
        (
            sigma_distance(&k, &values(&without, without.intrinsics), &sd),
            sigma_distance(&k, &clean_k, &sd),
        )
    };
    let (squared, _) = shift(Loss::Squared);
    // δ = c = 1 px = 5σ: an outlier of |r| ≈ 45 px keeps only δ/|r| ≈ 1/45 (Huber) or c²/|r|² ≈ 1/2000 (Cauchy) of
    // its least-squares influence.
    let (huber, huber_vs_clean) = shift(Loss::Huber(1.0));
    let (cauchy, cauchy_vs_clean) = shift(Loss::Cauchy(1.0));
    assert!(
        squared > 3.0,
        "the outliers must matter for least squares: {squared:.2} sigma"
    );
    assert!(
        huber < squared / 20.0,
        "Huber shift {huber:.3} vs squared {squared:.2} sigma"
    );
    assert!(
        cauchy < squared / 200.0,
        "Cauchy shift {cauchy:.4} vs squared {squared:.2} sigma"
    );
    // Both robust fits are near the clean least-squares fit. Huber is exactly quadratic for the inliers (|r| > 1 px
    // has probability e^-12.5), so only the bounded outlier influence separates them; Cauchy also reweights the
    // inliers by 1/(1 + |r|²/c²) ≈ 0.92, a different (slightly less efficient) estimator, a fraction of σ away.
    assert!(
        huber_vs_clean < 0.5,
        "Huber {huber_vs_clean:.3} sigma from the clean fit"
    );
    assert!(
        cauchy_vs_clean < 0.5,
        "Cauchy {cauchy_vs_clean:.3} sigma from the clean fit"
    );
}

#[test]
fn covariance_matches_monte_carlo_scatter() {
    const TRIALS: usize = 300;
    let s = scene(10, 0.05);
    let n = 12; // intrinsics and the pose of view 0
    let mut estimates = Vec::with_capacity(TRIALS);
    let mut predicted_var = DVector::zeros(n);
    let mut mahalanobis = 0.0;
    let truth: DVector<f64> =
        DVector::from_iterator(n, s.intrinsics.iter().chain(&s.poses[0]).copied());
    for trial in 0..TRIALS {
        let obs = observe(&s, NOISE_PX, 1000 + trial as u64);
        let mut c = build(&s, &obs, &truth_start(&s), Loss::Squared);
        let summary = solve(&mut c.problem, &SolverOptions::default()).unwrap();
        assert!(summary.is_converged(), "{summary}");
        let cov = covariance(
            &c.problem,
            &[c.intrinsics, c.poses[0]],
            &CovarianceOptions::default(),
        )
        .unwrap();
        let est = DVector::from_iterator(
            n,
            values(&c, c.intrinsics)
                .into_iter()
                .chain(values(&c, c.poses[0])),
        );
        predicted_var += cov.matrix().diagonal();
        let e = &est - &truth;
        let m: DMatrix<f64> = cov.matrix().clone();
        mahalanobis += (e.transpose() * m.cholesky().unwrap().solve(&e))[0];
        estimates.push(est);
    }
    let mean = estimates.iter().fold(DVector::zeros(n), |a, e| a + e) / TRIALS as f64;
    let scatter = estimates
        .iter()
        .fold(DVector::zeros(n), |a, e| a + (e - &mean).map(|x| x * x))
        / (TRIALS - 1) as f64;
    let predicted_var = predicted_var / TRIALS as f64;
    let ratios: Vec<String> = (0..n)
        .map(|i| format!("{:.3}", (scatter[i] / predicted_var[i]).sqrt()))
        .collect();
    eprintln!("Monte-Carlo sd / predicted sd: [{}]", ratios.join(", "));
    for i in 0..n {
        let (emp, pred) = (scatter[i].sqrt(), predicted_var[i].sqrt());
        // Sampling error of a standard deviation from 300 trials is 1/√600 ≈ 4%: 15% is 3.7 of those.
        assert!(
            (emp / pred - 1.0).abs() < 0.15,
            "parameter {i}: Monte-Carlo sd {emp:.4e}, predicted {pred:.4e}"
        );
        // Unbiased to within 4.5 standard errors of the mean.
        assert!(
            (mean[i] - truth[i]).abs() < 4.5 * pred / (TRIALS as f64).sqrt(),
            "parameter {i} biased"
        );
    }
    // The whole 12x12 covariance, correlations included: E[eᵀ Σ⁻¹ e] = 12; the standard error of the mean over 300
    // trials is √(24/300) ≈ 0.28, so 10% (1.2) is over 4 of them.
    let mean_mahalanobis = mahalanobis / TRIALS as f64;
    eprintln!("mean Mahalanobis distance² {mean_mahalanobis:.3} (expected {n})");
    assert!(
        (mean_mahalanobis / n as f64 - 1.0).abs() < 0.10,
        "mean Mahalanobis {mean_mahalanobis:.3} vs {n}"
    );
}
