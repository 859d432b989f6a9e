//! Mono calibration on synthetic data with known truth: exact recovery, the fix options, outlier rejection with a
//! record of what was dropped, and the projection uncertainty against Monte Carlo.

mod calibration_synthetic;

use calibration_synthetic as syn;
use lusar_camera::calibration::{
    DropReason, InitMethod, MonoOptions, UncertaintyMode, calibrate_mono, projection_uncertainty,
    projection_uncertainty_grid,
};
use nalgebra::{Matrix2, Point2, Point3, Vector2};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn views(seed: u64, n: usize, sigma: f64) -> Vec<lusar_camera::calibration::CalibrationView> {
    let poses = syn::poses(seed, n, 0.6);
    let mut rng = ChaCha8Rng::seed_from_u64(seed + 100);
    syn::views(&syn::left_camera(), &poses, sigma, &mut rng)
}

#[test]
fn exact_corners_give_the_truth() {
    let v = views(11, 12, 0.0);
    let cal = calibrate_mono(&v, 1280, 1024, &MonoOptions::default()).unwrap();
    let (est, truth) = (cal.camera.to_params(), syn::left_camera().to_params());
    println!("{:?}\n{}", (est - truth).as_slice(), cal.summary);
    assert!(cal.rms_px < 1e-6, "rms {}", cal.rms_px);
    for i in 0..4 {
        assert!(
            (est[i] - truth[i]).abs() < 1e-4,
            "param {i}: {} vs {}",
            est[i],
            truth[i]
        );
    }
    for i in 5..10 {
        assert!(
            (est[i] - truth[i]).abs() < 1e-6,
            "param {i}: {} vs {}",
            est[i],
            truth[i]
        );
    }
    assert_eq!(cal.init_method, InitMethod::Zhang);
    assert!(cal.dropped.is_empty());
    assert_eq!(cal.num_points, 12 * 54);
}

#[test]
fn fix_options_hold_their_parameters() {
    let v = views(12, 12, 0.2);
    let centre = (639.5, 511.5);
    let run = |o: MonoOptions| calibrate_mono(&v, 1280, 1024, &o).unwrap();
    let c = run(MonoOptions {
        fix_k3: true,
        ..Default::default()
    });
    assert_eq!(c.camera.distortion().k3, 0.0);
    assert_eq!(c.intrinsics_std[9], 0.0);
    let c = run(MonoOptions {
        fix_tangential: true,
        ..Default::default()
    });
    assert_eq!(
        (c.camera.distortion().p1, c.camera.distortion().p2),
        (0.0, 0.0)
    );
    let c = run(MonoOptions {
        fix_principal_point: true,
        ..Default::default()
    });
    assert_eq!((c.camera.cx(), c.camera.cy()), centre);
    assert_eq!(c.init_method, InitMethod::CentredPrincipalPoint);
    assert_eq!((c.intrinsics_std[2], c.intrinsics_std[3]), (0.0, 0.0));
    let c = run(MonoOptions {
        fix_aspect_ratio: true,
        ..Default::default()
    });
    assert!((c.camera.fx() / c.camera.fy() - 1.0).abs() < 1e-12);
    assert!((c.intrinsics_std[0] - c.intrinsics_std[1]).abs() < 1e-9 * c.intrinsics_std[1]);
    let c = run(MonoOptions {
        fix_distortion: [false, true, false, false, true],
        ..Default::default()
    });
    assert_eq!(
        (c.camera.distortion().k2, c.camera.distortion().k3),
        (0.0, 0.0)
    );
    let c = run(MonoOptions {
        fix_skew: false,
        ..Default::default()
    });
    assert!(c.intrinsics_std[4] > 0.0);
    assert!(
        c.camera.skew().abs() < 4.0 * c.intrinsics_std[4],
        "skew {}",
        c.camera.skew()
    );
    let guess = run(MonoOptions {
        intrinsic_guess: Some(syn::left_camera()),
        ..Default::default()
    });
    let free = run(MonoOptions::default());
    assert_eq!(guess.init_method, InitMethod::Guess);
    assert!(
        (guess.camera.fx() - free.camera.fx()).abs() < 1e-6,
        "same optimum from either start"
    );
    println!(
        "default: {}; iterations {}",
        free.summary, free.summary.iterations
    );
}

#[test]
fn outliers_are_dropped_and_recorded() {
    let mut v = views(13, 14, 0.2);
    v[3].image_points[10].x += 4.0;
    v[7].image_points[20].y -= 3.0;
    // A whole view much noisier than the rest (a blurred image).
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    let noisy = syn::views(
        &syn::left_camera(),
        &syn::poses(13, 14, 0.6)[5..6],
        2.0,
        &mut rng,
    );
    v[5].image_points = noisy[0].image_points.clone();
    let cal = calibrate_mono(&v, 1280, 1024, &MonoOptions::default()).unwrap();
    for d in &cal.dropped {
        println!("{d:?}");
    }
    assert!(cal.dropped.iter().any(|d| d.view == "view05"
        && d.point_id.is_none()
        && matches!(d.reason, DropReason::ViewOutlier { .. })));
    assert!(
        cal.dropped
            .iter()
            .any(|d| d.view == "view03" && d.point_id == Some(10))
    );
    assert!(
        cal.dropped
            .iter()
            .any(|d| d.view == "view07" && d.point_id == Some(20))
    );
    assert!(cal.dropped.len() <= 4, "{:?}", cal.dropped);
    assert!(!cal.views[5].view_used && !cal.views[3].used[10]);
    // The RMS of 2D residuals of σ = 0.2 px per axis is √2 · 0.2 = 0.283 px (less the fitted degrees of freedom).
    assert!(
        cal.rms_px > 0.26 && cal.rms_px < 0.29,
        "rms {} after dropping",
        cal.rms_px
    );
    let truth = syn::left_camera();
    assert!((cal.camera.fx() - truth.fx()).abs() < 4.0 * cal.intrinsics_std[0]);
}

#[test]
fn projection_uncertainty_matches_monte_carlo() {
    let poses = syn::poses(14, 15, 0.6);
    let truth = syn::left_camera();
    let trials = 100;
    let pixels = [Point2::new(640.0, 512.0), Point2::new(100.0, 80.0)];
    let distance = 55.0;
    let mut errors = vec![Vec::new(); pixels.len()];
    let mut predicted = vec![0.0; pixels.len()];
    for t in 0..trials {
        let mut rng = ChaCha8Rng::seed_from_u64(500 + t);
        let v = syn::views(&truth, &poses, 0.2, &mut rng);
        let cal = calibrate_mono(&v, 1280, 1024, &MonoOptions::default()).unwrap();
        for (k, q) in pixels.iter().enumerate() {
            // The true point on the true ray, carried through the boards as the formulation says.
            let ray = truth.undistort_ray(q).unwrap();
            let p = Point3::from(ray * (distance / ray.norm()));
            let mut mean = nalgebra::Vector3::zeros();
            for (v, pose) in cal.views.iter().zip(&poses) {
                mean += (v.camera_from_board * (pose.inverse() * p)).coords;
            }
            let moved = Point3::from(mean / poses.len() as f64);
            errors[k].push(cal.camera.project(&moved).unwrap() - q);
            if t == 0 {
                predicted[k] =
                    projection_uncertainty(&cal, q, distance, UncertaintyMode::MeanFrames)
                        .unwrap()
                        .worst_sd_px;
                let only =
                    projection_uncertainty(&cal, q, distance, UncertaintyMode::IntrinsicsOnly)
                        .unwrap();
                println!(
                    "pixel {q:?}: mean-frames {:.4} px, intrinsics-only {:.4} px",
                    predicted[k], only.worst_sd_px
                );
                let grid =
                    projection_uncertainty_grid(&cal, distance, 9, 7, UncertaintyMode::MeanFrames)
                        .unwrap();
                assert!(grid.values.iter().all(|x| x.is_finite() && *x > 0.0));
            }
        }
    }
    for (k, e) in errors.iter().enumerate() {
        let mut c = Matrix2::zeros();
        for x in e {
            c += x * x.transpose();
        }
        c /= e.len() as f64;
        let empirical = c.symmetric_eigen().eigenvalues.max().sqrt();
        let mean: Vector2<f64> = e.iter().sum::<Vector2<f64>>() / e.len() as f64;
        println!(
            "pixel {:?}: predicted {:.4} px, Monte Carlo {empirical:.4} px (mean error {mean:?})",
            pixels[k], predicted[k]
        );
        // 100 trials estimate a σ to ~7 %; 0.75-1.33 allows that and nothing like a factor of two.
        let ratio = predicted[k] / empirical;
        assert!(ratio > 0.75 && ratio < 1.33, "pixel {k}: ratio {ratio}");
    }
}
