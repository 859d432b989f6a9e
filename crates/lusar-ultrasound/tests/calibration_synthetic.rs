//! The calibration solvers on synthetic N-wire data with a known answer.

use lusar_geometry::rotation::angle_between;
use lusar_ultrasound::calibration::{
    UsCalibration, WirePoint, in_plane_errors, reproducibility, reprojection_errors_3d,
    solve_closed_form, solve_known_spacing, solve_with_rejection, wire_points,
};
use lusar_ultrasound::config::phantom::PhantomDefinition;
use lusar_ultrasound::nwire::NWireGeometry;
use nalgebra::{Isometry3, Point2, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

mod common;
use common::{iso, phantom, sweep_pose, wire_crossing};

struct Frame {
    echoes: Vec<Option<[Point2<f64>; 3]>>,
    probe_from_phantom: Isometry3<f64>,
}

/// Frames of a sweep along the wires with small tilts; echoes exact (plus optional pixel noise).
fn frames(
    truth: &UsCalibration,
    phantom: &PhantomDefinition,
    n: usize,
    noise_px: f64,
    seed: u64,
) -> Vec<Frame> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let phantom_from_image = sweep_pose(&mut rng, 0.3);
            let image_from_phantom = phantom_from_image.inverse();
            let echoes = phantom
                .patterns
                .iter()
                .map(|p| {
                    Some(p.wires.clone().map(|w| {
                        let c = wire_crossing(&image_from_phantom, &w);
                        let noise = |rng: &mut ChaCha8Rng| {
                            if noise_px > 0.0 {
                                rng.random_range(-noise_px..noise_px)
                            } else {
                                0.0
                            }
                        };
                        Point2::new(
                            c.x / truth.spacing_mm[0] + noise(&mut rng),
                            c.y / truth.spacing_mm[1] + noise(&mut rng),
                        )
                    }))
                })
                .collect();
            Frame {
                echoes,
                probe_from_phantom: truth.probe_from_image * image_from_phantom,
            }
        })
        .collect()
}

fn points(geometry: &NWireGeometry, frames: &[Frame]) -> Vec<WirePoint> {
    frames
        .iter()
        .enumerate()
        .flat_map(|(i, f)| wire_points(geometry, i, &f.echoes, &f.probe_from_phantom).unwrap())
        .collect()
}

fn truth() -> UsCalibration {
    UsCalibration {
        probe_from_image: iso([0.3, -1.2, 0.4], [11.0, 46.0, -7.0]),
        spacing_mm: [0.078, 0.074],
    }
}

fn assert_close(a: &UsCalibration, b: &UsCalibration, mm: f64, what: &str) {
    let corner = Point2::new(820.0, 616.0);
    let d = (a.map_pixel(&corner) - b.map_pixel(&corner))
        .norm()
        .max((a.map_pixel(&Point2::origin()) - b.map_pixel(&Point2::origin())).norm());
    let angle = angle_between(
        &a.probe_from_image.rotation.to_rotation_matrix(),
        &b.probe_from_image.rotation.to_rotation_matrix(),
    );
    assert!(d < mm && angle < mm, "{what}: {d} mm, {angle} rad");
}

#[test]
fn exact_data_gives_the_exact_calibration() {
    let ph = phantom();
    let geometry = NWireGeometry::new(&ph).unwrap();
    let t = truth();
    let f = frames(&t, &ph, 30, 0.0, 1);
    let pts = points(&geometry, &f);
    assert_eq!(pts.len(), 90);
    assert_close(&solve_closed_form(&pts).unwrap(), &t, 1e-9, "closed form");
    assert_close(
        &solve_known_spacing(&pts, t.spacing_mm).unwrap(),
        &t,
        1e-9,
        "known spacing",
    );
    assert!(reprojection_errors_3d(&t, &pts).iter().all(|e| *e < 1e-9));
    for fr in &f {
        for e in in_plane_errors(&t, &ph, 0, &fr.echoes, &fr.probe_from_phantom).unwrap() {
            assert!(e.error_px.norm() < 1e-9);
        }
    }
}

#[test]
fn gross_outliers_are_rejected() {
    let ph = phantom();
    let geometry = NWireGeometry::new(&ph).unwrap();
    let t = truth();
    let mut pts = points(&geometry, &frames(&t, &ph, 30, 0.5, 2));
    let clean = solve_closed_form(&pts).unwrap();
    // a few mislabelled echoes, 15 mm off
    for i in [3, 17, 40, 66] {
        pts[i].probe_mm += Vector3::new(15.0, -5.0, 3.0);
    }
    let naive = solve_closed_form(&pts).unwrap();
    let robust = solve_with_rejection(&pts, 3.0, solve_closed_form).unwrap();
    for i in [3, 17, 40, 66] {
        assert!(!robust.kept[i], "outlier {i} kept");
    }
    assert!(
        robust.kept.iter().filter(|k| !**k).count() <= 8,
        "too many dropped"
    );
    let err = |c: &UsCalibration| {
        (c.map_pixel(&Point2::new(410.0, 300.0)) - clean.map_pixel(&Point2::new(410.0, 300.0)))
            .norm()
    };
    println!(
        "centre offset from the clean solve: naive {:.3} mm, robust {:.3} mm",
        err(&naive),
        err(&robust.calibration)
    );
    assert!(err(&robust.calibration) < 0.1 * err(&naive));
}

#[test]
fn reproducibility_shrinks_with_less_noise() {
    let ph = phantom();
    let geometry = NWireGeometry::new(&ph).unwrap();
    let t = truth();
    let noisy = reproducibility(
        &points(&geometry, &frames(&t, &ph, 60, 1.0, 3)),
        3,
        820.0,
        616.0,
        solve_closed_form,
    )
    .unwrap();
    let quiet = reproducibility(
        &points(&geometry, &frames(&t, &ph, 60, 0.1, 3)),
        3,
        820.0,
        616.0,
        solve_closed_form,
    )
    .unwrap();
    println!(
        "spread (mm) noisy {:?}, quiet {:?}",
        noisy.spread_mm, quiet.spread_mm
    );
    for (n, q) in noisy.spread_mm.iter().zip(&quiet.spread_mm) {
        assert!(*q < *n && *n > 0.0);
    }
    assert!(reproducibility(&[], 1, 820.0, 616.0, solve_closed_form).is_err());
}

mod refinement {
    use super::*;
    use lusar_geometry::lsq::Loss;
    use lusar_ultrasound::calibration::{ScaleModel, refine};
    use rand_distr::{Distribution, Normal};

    fn perturbed(t: &UsCalibration) -> UsCalibration {
        UsCalibration {
            probe_from_image: t.probe_from_image * iso([0.02, -0.03, 0.01], [0.5, -0.4, 0.3]),
            spacing_mm: [t.spacing_mm[0] * 1.02, t.spacing_mm[1] * 0.985],
        }
    }

    #[test]
    fn recovers_the_truth_from_a_perturbed_start() {
        let ph = phantom();
        let geometry = NWireGeometry::new(&ph).unwrap();
        let t = truth();
        let pts = points(&geometry, &frames(&t, &ph, 30, 0.0, 4));
        let r = refine(&pts, &perturbed(&t), ScaleModel::Anisotropic, Loss::Squared).unwrap();
        assert_close(&r.calibration, &t, 1e-9, "anisotropic");
        let mut known_start = perturbed(&t);
        known_start.spacing_mm = t.spacing_mm;
        let r = refine(&pts, &known_start, ScaleModel::Known, Loss::Squared).unwrap();
        assert_close(&r.calibration, &t, 1e-9, "known");
        assert_eq!(r.calibration.spacing_mm, t.spacing_mm);
        assert_eq!(r.std_devs()[6], 0.0);
        let iso_truth = UsCalibration {
            spacing_mm: [0.076, 0.076],
            ..t.clone()
        };
        let pts = points(&geometry, &frames(&iso_truth, &ph, 30, 0.0, 5));
        let r = refine(
            &pts,
            &perturbed(&iso_truth),
            ScaleModel::Isotropic,
            Loss::Squared,
        )
        .unwrap();
        assert_close(&r.calibration, &iso_truth, 1e-9, "isotropic");
        assert!(refine(&pts[..2], &t, ScaleModel::Anisotropic, Loss::Squared).is_err());
    }

    /// The reported covariance against the scatter of 300 calibrations with fresh Gaussian noise on the points.
    #[test]
    fn covariance_is_honest() {
        let ph = phantom();
        let geometry = NWireGeometry::new(&ph).unwrap();
        let t = truth();
        let clean = points(&geometry, &frames(&t, &ph, 20, 0.0, 6));
        let sigma = 0.4;
        let noise = Normal::new(0.0, sigma).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let trials = 300;
        let mut estimates = Vec::new();
        let mut predicted = Vec::new();
        for _ in 0..trials {
            let noisy: Vec<WirePoint> = clean
                .iter()
                .map(|p| WirePoint {
                    probe_mm: p.probe_mm + Vector3::from_fn(|_, _| noise.sample(&mut rng)),
                    ..p.clone()
                })
                .collect();
            let r = refine(&noisy, &t, ScaleModel::Anisotropic, Loss::Squared).unwrap();
            // track the image centre's mapped position: what a user of the calibration sees
            let centre = Point2::new(410.0, 308.0);
            estimates.push(r.calibration.map_pixel(&centre).coords);
            predicted.push(r.pixel_covariance(&centre));
        }
        let mean = estimates.iter().sum::<Vector3<f64>>() / trials as f64;
        let scatter = estimates
            .iter()
            .map(|e| (e - mean) * (e - mean).transpose())
            .sum::<nalgebra::Matrix3<f64>>()
            / (trials - 1) as f64;
        let avg_pred = predicted.iter().sum::<nalgebra::Matrix3<f64>>() / trials as f64;
        for k in 0..3 {
            let ratio = (scatter[(k, k)] / avg_pred[(k, k)]).sqrt();
            println!("axis {k}: Monte-Carlo sd / predicted sd = {ratio:.3}");
            // 300 trials: the sampling error of an sd is ~4%
            assert!((ratio - 1.0).abs() < 0.15, "axis {k}: ratio {ratio}");
        }
    }

    fn frame_echoes(f: &[Frame]) -> Vec<lusar_ultrasound::calibration::FrameEchoes> {
        f.iter()
            .enumerate()
            .map(|(i, f)| lusar_ultrasound::calibration::FrameEchoes {
                frame: i,
                echoes: f.echoes.clone(),
                probe_from_phantom: f.probe_from_phantom,
            })
            .collect()
    }

    #[test]
    fn in_plane_objective_recovers_the_truth() {
        use lusar_ultrasound::calibration::{check_in_plane_jacobians, refine_in_plane};
        let ph = phantom();
        let t = truth();
        let f = frame_echoes(&frames(&t, &ph, 30, 0.0, 9));
        let r = refine_in_plane(
            &f,
            &ph,
            &perturbed(&t),
            ScaleModel::Anisotropic,
            Loss::Squared,
        )
        .unwrap();
        assert_close(&r.calibration, &t, 1e-9, "in-plane");
        let worst = check_in_plane_jacobians(&f[..5], &ph, &perturbed(&t)).unwrap();
        println!("in-plane Jacobians: worst relative error {worst:.2e}");
        assert!(worst < 1e-7, "{worst}");
        // with noise the covariance is finite and positive
        let noisy = frame_echoes(&frames(&t, &ph, 30, 0.5, 10));
        let r = refine_in_plane(&noisy, &ph, &t, ScaleModel::Isotropic, Loss::Squared).unwrap();
        assert!(r.std_devs().iter().all(|s| s.is_finite() && *s > 0.0));
    }

    #[test]
    fn analytic_jacobians_match_finite_differences() {
        let ph = phantom();
        let geometry = NWireGeometry::new(&ph).unwrap();
        let t = truth();
        let pts = points(&geometry, &frames(&t, &ph, 5, 0.3, 8));
        // the solver's Jacobian checker runs on the problem the refinement builds
        for model in [ScaleModel::Anisotropic, ScaleModel::Isotropic] {
            let r = refine(&pts, &perturbed(&t), model, Loss::Squared).unwrap();
            assert!(r.summary.is_converged());
        }
        let worst = lusar_ultrasound::calibration::check_refinement_jacobians(&pts, &perturbed(&t))
            .unwrap();
        println!("worst relative Jacobian error {worst:.2e}");
        assert!(worst < 1e-7, "{worst}");
    }
}
