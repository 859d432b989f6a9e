//! The calibration solvers on synthetic N-wire data with a known answer.

use lusar_geometry::rotation::{angle_between, rotation_from_vector};
use lusar_ultrasound::calibration::{
    UsCalibration, WirePoint, in_plane_errors, reproducibility, reprojection_errors_3d,
    solve_closed_form, solve_known_spacing, solve_with_rejection, wire_points,
};
use lusar_ultrasound::config::phantom::{NWirePattern, PhantomDefinition, Wire};
use lusar_ultrasound::nwire::NWireGeometry;
use nalgebra::{Isometry3, Point2, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn wire(f: [f64; 3], b: [f64; 3]) -> Wire {
    Wire {
        id: None,
        name: String::new(),
        front: Point3::from(f),
        back: Point3::from(b),
    }
}

/// The fCal 1.2 phantom's three Ns (mm), as in PLUS's device set.
fn phantom() -> PhantomDefinition {
    let n = |z: f64, d: ([f64; 2], [f64; 2]), x1: f64, x3: f64| NWirePattern {
        wires: [
            wire([x1, 0.0, z], [x1, 40.0, z]),
            wire([d.0[0], d.0[1], z], [d.1[0], d.1[1], z]),
            wire([x3, 0.0, z], [x3, 40.0, z]),
        ],
    };
    PhantomDefinition {
        patterns: vec![
            n(10.0, ([40.0, 0.0], [25.0, 40.0]), 20.0, 45.0),
            n(5.0, ([25.0, 0.0], [45.0, 40.0]), 20.0, 50.0),
            n(0.0, ([45.0, 0.0], [25.0, 40.0]), 20.0, 50.0),
        ],
        ..PhantomDefinition::default()
    }
}

fn iso(w: [f64; 3], t: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(t[0], t[1], t[2]),
        UnitQuaternion::from_rotation_matrix(&rotation_from_vector(&Vector3::from(w))),
    )
}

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
            // image x along phantom x, image y down into the phantom (phantom -z), plane normal along phantom y
            let base = nalgebra::Rotation3::from_basis_unchecked(&[
                Vector3::new(1.0, 0.0, 0.0),
                Vector3::new(0.0, 0.0, -1.0),
                Vector3::new(0.0, 1.0, 0.0),
            ]);
            let tilt = rotation_from_vector(&Vector3::new(
                rng.random_range(-0.3..0.3),
                rng.random_range(-0.3..0.3),
                rng.random_range(-0.3..0.3),
            ));
            let phantom_from_image = Isometry3::from_parts(
                Translation3::new(
                    rng.random_range(5.0..10.0),
                    rng.random_range(12.0..28.0),
                    25.0,
                ),
                UnitQuaternion::from_rotation_matrix(&(tilt * base)),
            );
            let image_from_phantom = phantom_from_image.inverse();
            let echoes = phantom
                .patterns
                .iter()
                .map(|p| {
                    Some(p.wires.clone().map(|w| {
                        let f = image_from_phantom * w.front;
                        let d = image_from_phantom * w.direction();
                        let c = f + d * (-f.z / d.z);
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
