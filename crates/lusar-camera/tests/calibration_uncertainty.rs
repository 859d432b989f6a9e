//! Honest uncertainty: on synthetic data with known truth (18 views at varied tilts, exact corners plus Gaussian
//! noise of known σ, seeded), each estimated parameter lies within its own reported 3σ in at least 99 % of trials
//! (3σ covers 99.73 % of a Gaussian). Trials: `LUSAR_CALIB_TRIALS` (default [`DEFAULT_TRIALS`]); the 1000-trial
//! figure is measured by the ignored test `thousand_trials` (command in its doc).

mod calibration_synthetic;

use calibration_synthetic as syn;
use lusar_camera::calibration::{MonoOptions, StereoOptions, calibrate_mono, refine_stereo};
use lusar_geometry::rotation::vector_from_rotation;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Always-run trial count: keeps the test within tens of seconds in the dev profile.
const DEFAULT_TRIALS: usize = 200;
const NOISE_PX: f64 = 0.2;
const VIEWS: usize = 18;
const MAX_TILT_RAD: f64 = 0.6;
/// Fraction of trials that must fall within 3σ, from the task.
const MIN_COVERAGE: f64 = 0.99;

/// Runs `trials` stereo calibrations; returns per parameter the fraction of trials within 3σ, and the mean
/// |error|/σ (should be ≈ 0.8 for an honest σ).
fn coverage(trials: usize) -> Vec<(String, f64, f64)> {
    let poses = syn::poses(7, VIEWS, MAX_TILT_RAD);
    let right_poses: Vec<_> = poses.iter().map(|p| syn::right_from_left() * p).collect();
    let (lt, rt) = (
        syn::left_camera().to_params(),
        syn::right_camera().to_params(),
    );
    let rl = syn::right_from_left();
    // 9 intrinsics per camera (skew fixed), from the mono and from the joint stereo solve, + 3 rotation + 3
    // translation components.
    let mut inside = vec![0usize; 42];
    let mut ratio = vec![0.0f64; 42];
    let mut names = Vec::new();
    for side in ["mono L", "mono R", "stereo L", "stereo R"] {
        for n in ["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"] {
            names.push(format!("{side} {n}"));
        }
    }
    for n in ["R rx", "R ry", "R rz", "T tx", "T ty", "T tz"] {
        names.push(format!("stereo {n}"));
    }
    for trial in 0..trials {
        let mut rng = ChaCha8Rng::seed_from_u64(1000 + trial as u64);
        let left = syn::views(&syn::left_camera(), &poses, NOISE_PX, &mut rng);
        let right = syn::views(&syn::right_camera(), &right_poses, NOISE_PX, &mut rng);
        let ml = calibrate_mono(&left, 1280, 1024, &MonoOptions::default()).unwrap();
        let mr = calibrate_mono(&right, 1280, 1024, &MonoOptions::default()).unwrap();
        let st = refine_stereo(&left, &right, &ml, &mr, &StereoOptions::default()).unwrap();
        let mut k = 0;
        for (est, sd, truth) in [
            (&ml.camera, &ml.intrinsics_std, &lt),
            (&mr.camera, &mr.intrinsics_std, &rt),
            (&st.left, &st.left_std, &lt),
            (&st.right, &st.right_std, &rt),
        ] {
            let p = est.to_params();
            for i in [0, 1, 2, 3, 5, 6, 7, 8, 9] {
                let z = (p[i] - truth[i]).abs() / sd[i];
                inside[k] += usize::from(z <= 3.0);
                ratio[k] += z;
                k += 1;
            }
        }
        let dr = vector_from_rotation(
            &(rl.rotation.inverse() * st.right_from_left.rotation).to_rotation_matrix(),
        );
        let dt = st.right_from_left.translation.vector - rl.translation.vector;
        for i in 0..3 {
            // Small rotation differences: the rotation-vector error is the difference of rotation vectors to first
            // order (the rotation is 0.03 rad, so the left Jacobian is I to 1e-4).
            let z = dr[i].abs() / st.rotation_std[i];
            inside[k] += usize::from(z <= 3.0);
            ratio[k] += z;
            k += 1;
        }
        for i in 0..3 {
            let z = dt[i].abs() / st.translation_std[i];
            inside[k] += usize::from(z <= 3.0);
            ratio[k] += z;
            k += 1;
        }
    }
    names
        .into_iter()
        .zip(inside.iter().zip(&ratio))
        .map(|(n, (&i, &r))| (n, i as f64 / trials as f64, r / trials as f64))
        .collect()
}

fn check(trials: usize) {
    let start = std::time::Instant::now();
    let cov = coverage(trials);
    println!("{trials} trials in {:.1} s", start.elapsed().as_secs_f64());
    for (name, frac, mean_z) in &cov {
        println!(
            "{name:>12}: within 3σ in {:.1} % of trials, mean |error|/σ = {mean_z:.3}",
            100.0 * frac
        );
    }
    for (name, frac, mean_z) in &cov {
        assert!(
            *frac >= MIN_COVERAGE,
            "{name}: only {:.1} % within 3σ",
            100.0 * frac
        );
        // An honest σ gives mean |z| = √(2/π) ≈ 0.80; a σ twice too large would give 0.4.
        assert!(
            *mean_z > 0.6 && *mean_z < 1.0,
            "{name}: mean |error|/σ = {mean_z}"
        );
    }
}

#[test]
fn reported_sigma_covers_the_error() {
    let trials = std::env::var("LUSAR_CALIB_TRIALS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(DEFAULT_TRIALS);
    check(trials);
}

/// The 1000-trial figure: `cargo test -p lusar-camera --release --test calibration_uncertainty -- --ignored
/// --nocapture` (or `LUSAR_CALIB_TRIALS=1000` on the always-run test).
#[test]
#[ignore]
fn thousand_trials() {
    check(1000);
}
