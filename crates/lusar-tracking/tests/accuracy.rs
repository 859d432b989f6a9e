//! Accuracy of the two pose methods on the narrow rig against the ground truth and the Cramér-Rao bound.
//!
//! Synthetic: the paper marker ~100 mm from the narrow rig (5 mm baseline, 720x486, f = 430 px, barrel distortion)
//! in 22 reconstruction-like poses; exact projections plus Gaussian corner noise σ = 0.1 px, many seeds per pose.
//! Run with `--nocapture` for the figures.

mod common;

use common::*;
use lusar_geometry::transform::params_from_isometry;
use lusar_tracking::stereo_reprojection::cramer_rao_bound;
use lusar_tracking::{PoseConfig, PoseMethod, ProbeMarker, estimate_pose};
use nalgebra::{Matrix3, Matrix6, Vector6};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const SIGMA_PX: f64 = 0.1;
const SEEDS: u64 = 150;

#[derive(Default)]
struct Acc {
    sq_pos: f64,
    sq_rot: f64,
    n: usize,
    /// Σ over poses of the mean δδᵀ (6x6, params).
    mse_sum: Matrix6<f64>,
    /// Σ over poses of the mean predicted covariance.
    cov_sum: Matrix6<f64>,
}

fn trace3(m: &Matrix6<f64>, at: usize) -> f64 {
    let b: Matrix3<f64> = m.fixed_view::<3, 3>(at, at).into_owned();
    b.trace()
}

#[test]
fn optimal_beats_paper_and_reaches_the_crb() {
    let rig = narrow_rig();
    let marker = ProbeMarker::paper();
    let poses = reconstruction_poses(7);
    let methods = [
        (PoseMethod::TriangulateRegister, false),
        (PoseMethod::TriangulateRegister, true),
        (PoseMethod::StereoReprojection, false),
    ];
    let mut acc: Vec<Acc> = methods.iter().map(|_| Acc::default()).collect();
    let mut crb_sum = Matrix6::zeros();
    let mut visible_points = Vec::new();
    for (k, truth) in poses.iter().enumerate() {
        let exact = exact_observations(&rig, &marker, truth);
        visible_points.push(exact.num_stereo());
        let crb = cramer_rao_bound(&rig, &marker, &exact, truth, SIGMA_PX).unwrap();
        crb_sum += crb;
        let x_true = params_from_isometry(truth);
        let mut per: Vec<(Matrix6<f64>, Matrix6<f64>)> = methods
            .iter()
            .map(|_| (Matrix6::zeros(), Matrix6::zeros()))
            .collect();
        for seed in 0..SEEDS {
            let mut rng = ChaCha8Rng::seed_from_u64(1000 * k as u64 + seed);
            let obs = noisy(&exact, SIGMA_PX, &mut rng);
            for (m, &(method, weighted)) in methods.iter().enumerate() {
                let cfg = PoseConfig {
                    method,
                    weighted_registration: weighted,
                    corner_sigma_px: SIGMA_PX,
                    ..PoseConfig::default()
                };
                let out = estimate_pose(&rig, &marker, &obs, &cfg).unwrap();
                let p = out
                    .pose()
                    .unwrap_or_else(|| panic!("pose {k} seed {seed}: {out:?}"));
                let d: Vector6<f64> = params_from_isometry(&p.camera_from_probe) - x_true;
                let (rerr, terr) =
                    lusar_geometry::transform::difference(&p.camera_from_probe, truth);
                acc[m].sq_pos += terr * terr;
                acc[m].sq_rot += rerr * rerr;
                acc[m].n += 1;
                per[m].0 += d * d.transpose() / SEEDS as f64;
                per[m].1 += p.covariance / SEEDS as f64;
            }
        }
        for m in 0..methods.len() {
            acc[m].mse_sum += per[m].0;
            acc[m].cov_sum += per[m].1;
        }
    }
    println!(
        "narrow rig, 22 poses x {SEEDS} seeds, sigma {SIGMA_PX} px, stereo points per pose {}..{}",
        visible_points.iter().min().unwrap(),
        visible_points.iter().max().unwrap()
    );
    let names = ["paper (unweighted)", "paper (weighted)", "optimal"];
    let mut rms = Vec::new();
    for (m, a) in acc.iter().enumerate() {
        let pos = (a.sq_pos / a.n as f64).sqrt();
        let rot = (a.sq_rot / a.n as f64).sqrt();
        rms.push((pos, rot));
        let pos_vs_crb = (trace3(&a.mse_sum, 3) / trace3(&crb_sum, 3)).sqrt();
        let rot_vs_crb = (trace3(&a.mse_sum, 0) / trace3(&crb_sum, 0)).sqrt();
        let pos_vs_own = (trace3(&a.mse_sum, 3) / trace3(&a.cov_sum, 3)).sqrt();
        let rot_vs_own = (trace3(&a.mse_sum, 0) / trace3(&a.cov_sum, 0)).sqrt();
        println!(
            "{:<20} RMS position {:.4} mm, rotation {:.4} deg; RMS/CRB: position {:.3}, rotation {:.3}; \
             RMS/own predicted sd: position {:.3}, rotation {:.3}",
            names[m],
            pos,
            rot.to_degrees(),
            pos_vs_crb,
            rot_vs_crb,
            pos_vs_own,
            rot_vs_own
        );
        if m == 2 {
            assert!(
                pos_vs_crb < 1.2 && rot_vs_crb < 1.2,
                "optimal method is not within 20% of the CRB: {pos_vs_crb:.3}, {rot_vs_crb:.3}"
            );
            // Below the bound by more than the sampling error (~2% here) would mean a wrong bound.
            assert!(pos_vs_crb > 0.9 && rot_vs_crb > 0.9);
            // The reported covariance is the CRB at the estimate: it must describe the errors.
            assert!((0.85..1.15).contains(&pos_vs_own) && (0.85..1.15).contains(&rot_vs_own));
        }
        if m == 0 {
            // The paper's propagated covariance must describe its errors too.
            assert!((0.85..1.15).contains(&pos_vs_own) && (0.85..1.15).contains(&rot_vs_own));
        }
    }
    let (pp, pr) = rms[0];
    let (op, or) = rms[2];
    println!(
        "paper / optimal RMS: position {:.2}x, rotation {:.2}x",
        pp / op,
        pr / or
    );
    assert!(pp / op >= 1.5, "position: paper {pp:.4} vs optimal {op:.4}");
    assert!(pr / or >= 1.5, "rotation: paper {pr:.5} vs optimal {or:.5}");
}
