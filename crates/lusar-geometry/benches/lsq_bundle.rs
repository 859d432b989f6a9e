//! Stereo-calibration-shaped bundle adjustment: 30 views of a 9x6-corner board seen by two cameras.
//!
//! 6480 residuals (30 views × 2 cameras × 54 corners × 2) over 198 parameters: 30 board poses `left_from_board`
//! (eliminated by the Schur complement) and 18 globals, `[fx, fy, cx, cy, k1, k2]` per camera and the 6-dof
//! `right_from_left`. The pinhole + radial model and its Jacobians are written here (geometry cannot depend on the
//! camera crate). The solve starts from intrinsics off by a few percent, zero distortion, poses off by ~3° / 2 mm,
//! with 0.2 px of Gaussian noise on the corners, and runs to convergence.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use lusar_geometry::lsq::{
    BlockId, CovarianceOptions, LinearSolver, Loss, Problem, ResidualBlock, SolverOptions,
    covariance, solve, write_row_major,
};
use lusar_geometry::transform::transform_point_with_jacobians;
use nalgebra::{Matrix2x3, Matrix2x6, Point3, Vector2, Vector3, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

const VIEWS: usize = 30;
const BOARD_COLS: usize = 9;
const BOARD_ROWS: usize = 6;
/// Board square (mm): a laparoscopic calibration target.
const SQUARE_MM: f64 = 3.0;
const NOISE_PX: f64 = 0.2;

/// Pixel of a camera-frame point and its Jacobians with respect to the point (2x3) and the intrinsics
/// `[fx, fy, cx, cy, k1, k2]` (2x6).
fn project(k: &[f64], p: &Point3<f64>) -> Option<(Vector2<f64>, Matrix2x3<f64>, Matrix2x6<f64>)> {
    if p.z <= 0.0 {
        return None;
    }
    let (fx, fy, cx, cy, k1, k2) = (k[0], k[1], k[2], k[3], k[4], k[5]);
    let iz = 1.0 / p.z;
    let (x, y) = (p.x * iz, p.y * iz);
    let r2 = x * x + y * y;
    let d = 1.0 + k1 * r2 + k2 * r2 * r2;
    let uv = Vector2::new(fx * x * d + cx, fy * y * d + cy);
    // ∂d/∂x = 2x (k1 + 2 k2 r²), likewise for y.
    let dd = 2.0 * (k1 + 2.0 * k2 * r2);
    let j_xy = nalgebra::Matrix2::new(
        fx * (d + x * x * dd),
        fx * x * y * dd,
        fy * x * y * dd,
        fy * (d + y * y * dd),
    );
    let j_norm = Matrix2x3::new(iz, 0.0, -x * iz, 0.0, iz, -y * iz);
    let j_k = Matrix2x6::new(
        x * d,
        0.0,
        1.0,
        0.0,
        fx * x * r2,
        fx * x * r2 * r2,
        0.0,
        y * d,
        0.0,
        1.0,
        fy * y * r2,
        fy * y * r2 * r2,
    );
    Some((uv, j_xy * j_norm, j_k))
}

/// A corner seen by the left camera: blocks `[left_from_board, intrinsics_left]`.
struct LeftCorner {
    board: Point3<f64>,
    observed: Vector2<f64>,
}

impl ResidualBlock for LeftCorner {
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
        let pose = Vector6::from_column_slice(params[0]);
        let (p, j_pose, _) = transform_point_with_jacobians(&pose, &self.board);
        let Some((uv, j_p, j_k)) = project(params[1], &p) else {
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

/// A corner seen by the right camera: blocks `[left_from_board, right_from_left, intrinsics_right]`.
struct RightCorner {
    board: Point3<f64>,
    observed: Vector2<f64>,
}

impl ResidualBlock for RightCorner {
    fn num_residuals(&self) -> usize {
        2
    }
    fn parameter_block_sizes(&self) -> &[usize] {
        &[6, 6, 6]
    }
    fn evaluate(
        &self,
        params: &[&[f64]],
        residuals: &mut [f64],
        jacobians: Option<&mut [&mut [f64]]>,
    ) -> bool {
        let pose = Vector6::from_column_slice(params[0]);
        let extrinsic = Vector6::from_column_slice(params[1]);
        let (p_left, j_pose, _) = transform_point_with_jacobians(&pose, &self.board);
        let (p, j_extrinsic, r_extrinsic) = transform_point_with_jacobians(&extrinsic, &p_left);
        let Some((uv, j_p, j_k)) = project(params[2], &p) else {
            return false;
        };
        residuals.copy_from_slice((uv - self.observed).as_slice());
        if let Some(j) = jacobians {
            write_row_major(&(j_p * r_extrinsic * j_pose), j[0]);
            write_row_major(&(j_p * j_extrinsic), j[1]);
            write_row_major(&j_k, j[2]);
        }
        true
    }
}

/// The problem at its perturbed start, the start values of every block, and the true values.
struct Bench {
    problem: Problem,
    blocks: Vec<BlockId>,
    start: Vec<Vec<f64>>,
    truth: Vec<Vec<f64>>,
}

fn build() -> Bench {
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let noise = Normal::new(0.0, NOISE_PX).unwrap_or_else(|_| unreachable!());
    let k_left = [1050.0, 1046.0, 642.0, 508.0, -0.21, 0.06];
    let k_right = [1041.0, 1039.0, 631.0, 515.0, -0.19, 0.05];
    // Right camera 4.5 mm to the right of the left one, slightly converged.
    let right_from_left = [0.002, -0.03, 0.004, -4.5, 0.05, 0.1];
    let board: Vec<Point3<f64>> = (0..BOARD_ROWS)
        .flat_map(|r| {
            (0..BOARD_COLS)
                .map(move |c| Point3::new(c as f64 * SQUARE_MM, r as f64 * SQUARE_MM, 0.0))
        })
        .collect();
    let centre = Vector3::new(4.0 * SQUARE_MM, 2.5 * SQUARE_MM, 0.0);
    let poses: Vec<[f64; 6]> = (0..VIEWS)
        .map(|_| {
            let w = Vector3::new(
                rng.random_range(-0.5..0.5),
                rng.random_range(-0.5..0.5),
                rng.random_range(-0.3..0.3),
            );
            let rot = lusar_geometry::rotation::rotation_from_vector(&w);
            // Board centre 40-70 mm in front of the left camera, near its axis.
            let c = Vector3::new(
                rng.random_range(-4.0..4.0),
                rng.random_range(-3.0..3.0),
                rng.random_range(40.0..70.0),
            );
            let t = c - rot * centre;
            [w.x, w.y, w.z, t.x, t.y, t.z]
        })
        .collect();

    let mut problem = Problem::new();
    let mut truth: Vec<Vec<f64>> = Vec::new();
    let mut start: Vec<Vec<f64>> = Vec::new();
    let mut blocks = Vec::new();
    for pose in &poses {
        let mut s = pose.to_vec();
        for v in &mut s[..3] {
            *v += rng.random_range(-0.05..0.05); // ~3°
        }
        for v in &mut s[3..] {
            *v += rng.random_range(-2.0..2.0);
        }
        let id = problem.add_parameter_block(&s);
        problem
            .mark_eliminated(id)
            .unwrap_or_else(|_| unreachable!());
        blocks.push(id);
        truth.push(pose.to_vec());
        start.push(s);
    }
    let perturb_k = |k: &[f64; 6], rng: &mut ChaCha8Rng| {
        vec![
            k[0] * (1.0 + rng.random_range(-0.03..0.03)),
            k[1] * (1.0 + rng.random_range(-0.03..0.03)),
            k[2] * (1.0 + rng.random_range(-0.02..0.02)),
            k[3] * (1.0 + rng.random_range(-0.02..0.02)),
            0.0,
            0.0,
        ]
    };
    let sk_l = perturb_k(&k_left, &mut rng);
    let sk_r = perturb_k(&k_right, &mut rng);
    let mut s_e = right_from_left.to_vec();
    for v in &mut s_e[..3] {
        *v += rng.random_range(-0.02..0.02);
    }
    for v in &mut s_e[3..] {
        *v += rng.random_range(-0.5..0.5);
    }
    let kl = problem.add_parameter_block(&sk_l);
    let kr = problem.add_parameter_block(&sk_r);
    let ext = problem.add_parameter_block(&s_e);
    blocks.extend([kl, kr, ext]);
    truth.extend([k_left.to_vec(), k_right.to_vec(), right_from_left.to_vec()]);
    start.extend([sk_l, sk_r, s_e]);

    let extrinsic = Vector6::from_column_slice(&right_from_left);
    for (v, pose) in poses.iter().enumerate() {
        let pose = Vector6::from_column_slice(pose);
        for corner in &board {
            let (p_left, _, _) = transform_point_with_jacobians(&pose, corner);
            let (p_right, _, _) = transform_point_with_jacobians(&extrinsic, &p_left);
            let (uv_l, _, _) = project(&k_left, &p_left).unwrap_or_else(|| unreachable!());
            let (uv_r, _, _) = project(&k_right, &p_right).unwrap_or_else(|| unreachable!());
            let obs_l = uv_l + Vector2::new(noise.sample(&mut rng), noise.sample(&mut rng));
            let obs_r = uv_r + Vector2::new(noise.sample(&mut rng), noise.sample(&mut rng));
            problem
                .add_residual_block(
                    LeftCorner {
                        board: *corner,
                        observed: obs_l,
                    },
                    &[blocks[v], kl],
                    Loss::Squared,
                )
                .unwrap_or_else(|e| panic!("{e}"));
            problem
                .add_residual_block(
                    RightCorner {
                        board: *corner,
                        observed: obs_r,
                    },
                    &[blocks[v], ext, kr],
                    Loss::Squared,
                )
                .unwrap_or_else(|e| panic!("{e}"));
        }
    }
    Bench {
        problem,
        blocks,
        start,
        truth,
    }
}

fn reset(b: &mut Bench) {
    for (id, s) in b.blocks.iter().zip(&b.start) {
        b.problem
            .set_values(*id, s)
            .unwrap_or_else(|e| panic!("{e}"));
    }
}

fn bench(c: &mut Criterion) {
    let mut b = build();
    let options = SolverOptions::default();
    assert_eq!(b.problem.num_residuals(), 6480);
    assert_eq!(b.problem.num_parameters(), 198);
    reset(&mut b);
    let summary = solve(&mut b.problem, &options).unwrap_or_else(|e| panic!("{e}"));
    println!("{summary}");
    println!(
        "evaluation {:.3} ms, linear solver {:.3} ms",
        summary.evaluation_time.as_secs_f64() * 1e3,
        summary.linear_solver_time.as_secs_f64() * 1e3
    );
    let n = b.blocks.len();
    let globals = [b.blocks[n - 3], b.blocks[n - 2], b.blocks[n - 1]];
    let t = std::time::Instant::now();
    let cov = covariance(&b.problem, &globals, &CovarianceOptions::default())
        .unwrap_or_else(|e| panic!("{e}"));
    println!(
        "covariance of the 18 globals: {:.3} ms",
        t.elapsed().as_secs_f64() * 1e3
    );
    for (name, i) in [
        ("left", n - 3),
        ("right", n - 2),
        ("right_from_left", n - 1),
    ] {
        let est = b
            .problem
            .values(b.blocks[i])
            .unwrap_or_else(|e| panic!("{e}"));
        let sd = cov.std_devs(b.blocks[i]).unwrap_or_default();
        let err: Vec<String> = est
            .iter()
            .zip(&b.truth[i])
            .zip(&sd)
            .map(|((e, t), s)| format!("{:+.2}", (e - t) / s))
            .collect();
        println!(
            "{name}: (estimate - truth) / predicted sd = [{}]",
            err.join(", ")
        );
    }
    assert!(summary.is_converged(), "{summary}");
    // Own timing of a few solves besides criterion's: the minimum is robust to other load on a shared machine. The
    // peer in the same run is the same LM with the dense normal-equation solve (no Schur complement).
    let configs = [
        ("schur", LinearSolver::SchurComplement),
        ("dense", LinearSolver::Dense),
    ];
    let mut medians = Vec::new();
    for (label, linear_solver) in configs {
        let options = SolverOptions {
            linear_solver,
            ..SolverOptions::default()
        };
        let mut times: Vec<f64> = (0..30)
            .map(|_| {
                reset(&mut b);
                let t = std::time::Instant::now();
                black_box(solve(&mut b.problem, &options).unwrap_or_else(|e| panic!("{e}")));
                t.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        times.sort_by(f64::total_cmp);
        println!(
            "{label}, 30 solves: min {:.2} ms, median {:.2} ms",
            times[0], times[15]
        );
        medians.push(times[15]);
    }
    println!(
        "dense / schur median ratio in this run: {:.2}",
        medians[1] / medians[0]
    );

    for (label, linear_solver) in configs {
        let options = SolverOptions {
            linear_solver,
            ..SolverOptions::default()
        };
        let name = format!(
            "lsq_bundle stereo calibration 30 views (6480 residuals, 198 parameters), {label}"
        );
        c.bench_function(&name, |bencher| {
            bencher.iter(|| {
                reset(&mut b);
                black_box(solve(&mut b.problem, &options).unwrap_or_else(|e| panic!("{e}")))
            })
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(50);
    targets = bench
}
criterion_main!(benches);
