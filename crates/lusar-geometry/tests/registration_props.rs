//! Property and Monte-Carlo tests of corresponding-point registration.

use lusar_geometry::registration::{
    RegistrationKind, expected_tre, register, register_rigid, register_similarity,
};
use lusar_geometry::rotation::rotation_from_vector;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

fn isometry(w: [f64; 3], t: [f64; 3]) -> Isometry3<f64> {
    let r = rotation_from_vector(&Vector3::from(w));
    Isometry3::from_parts(
        Translation3::new(t[0], t[1], t[2]),
        UnitQuaternion::from_rotation_matrix(&r),
    )
}

fn points_strategy() -> impl Strategy<Value = Vec<[f64; 3]>> {
    prop::collection::vec(prop::array::uniform3(-50.0..50.0f64), 3..30)
}

/// Spread ratio of the second to first principal axis; the generator may make nearly collinear sets.
fn well_spread(points: &[Point3<f64>]) -> bool {
    let c = points.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / points.len() as f64;
    let s = points.iter().fold(nalgebra::Matrix3::zeros(), |a, p| {
        a + (p.coords - c) * (p.coords - c).transpose()
    });
    let mut e: Vec<f64> = s.symmetric_eigenvalues().iter().copied().collect();
    e.sort_by(|a, b| b.total_cmp(a));
    (e[1] / e[0]).sqrt() > 1e-2
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn rigid_recovers_a_random_transform_exactly(
        raw in points_strategy(),
        w in prop::array::uniform3(-1.8..1.8f64),
        t in prop::array::uniform3(-500.0..500.0f64),
        weights in prop::collection::vec(0.1..10.0f64, 30),
    ) {
        let b: Vec<Point3<f64>> = raw.iter().map(|p| Point3::from(*p)).collect();
        prop_assume!(well_spread(&b));
        let truth = isometry(w, t);
        let a: Vec<_> = b.iter().map(|p| truth * p).collect();
        for reg in [
            register_rigid(&b, &a).unwrap(),
            register(&b, &a, Some(&weights[..b.len()]), RegistrationKind::Rigid).unwrap(),
        ] {
            for p in &b {
                let err = (reg.a_from_b * p - truth * p).norm();
                prop_assert!(err < 1e-9, "error {err} mm");
            }
            prop_assert!(reg.fre < 1e-9);
        }
    }

    #[test]
    fn similarity_recovers_scale_exactly(
        raw in points_strategy(),
        w in prop::array::uniform3(-1.8..1.8f64),
        t in prop::array::uniform3(-500.0..500.0f64),
        scale in 0.05..20.0f64,
    ) {
        let b: Vec<Point3<f64>> = raw.iter().map(|p| Point3::from(*p)).collect();
        prop_assume!(well_spread(&b));
        let truth = isometry(w, t);
        let a: Vec<_> = b.iter().map(|p| truth * Point3::from(p.coords * scale)).collect();
        let reg = register_similarity(&b, &a).unwrap();
        prop_assert!((reg.scale - scale).abs() < 1e-12 * scale.max(1.0));
        for (p, q) in b.iter().zip(&a) {
            prop_assert!((reg.apply(p) - q).norm() < 1e-9);
        }
    }
}

/// Under isotropic noise of σ per axis on one point set, first-order theory gives
/// `E[FRE²] = (1 - 2/N) · 3σ²` (3N measurements, 6 parameters) and Fitzpatrick's `E[TRE²(r)]` at a target point.
#[test]
fn noisy_fre_and_tre_agree_with_theory() {
    let fiducials = [
        Point3::new(0.0, 0.0, 0.0),
        Point3::new(60.0, 0.0, 5.0),
        Point3::new(0.0, 40.0, -5.0),
        Point3::new(55.0, 45.0, 10.0),
        Point3::new(20.0, 15.0, 30.0),
        Point3::new(35.0, 25.0, -20.0),
    ];
    let target = Point3::new(30.0, 80.0, 60.0);
    let n = fiducials.len() as f64;
    let sigma = 0.5;
    let truth = isometry([0.3, -0.6, 0.9], [12.0, -40.0, 150.0]);
    let noise = Normal::new(0.0, sigma).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(20261211);
    let trials = 20_000;
    let (mut fre2, mut tre2) = (0.0, 0.0);
    for _ in 0..trials {
        let measured: Vec<_> = fiducials
            .iter()
            .map(|p| truth * p + Vector3::from_fn(|_, _| noise.sample(&mut rng)))
            .collect();
        let reg = register_rigid(&fiducials, &measured).unwrap();
        fre2 += reg.fre * reg.fre;
        tre2 += (reg.a_from_b * target - truth * target).norm_squared();
    }
    fre2 /= trials as f64;
    tre2 /= trials as f64;
    let fle2 = 3.0 * sigma * sigma;
    let fre2_theory = (1.0 - 2.0 / n) * fle2;
    let tre_theory = expected_tre(&fiducials, &target, fle2.sqrt()).unwrap();
    let fre_ratio = fre2 / fre2_theory;
    let tre_ratio = tre2 / (tre_theory * tre_theory);
    println!("E[FRE²] ratio to theory {fre_ratio:.4}, E[TRE²] ratio to Fitzpatrick {tre_ratio:.4}");
    // 20 000 trials: the sampling error of these means is under 1%; first-order theory is exact to O(σ²/size²).
    assert!((fre_ratio - 1.0).abs() < 0.03, "FRE² ratio {fre_ratio}");
    assert!((tre_ratio - 1.0).abs() < 0.05, "TRE² ratio {tre_ratio}");
}
