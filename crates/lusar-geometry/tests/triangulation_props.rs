//! Property and Monte-Carlo tests of triangulation.

use lusar_geometry::triangulation::{Method, triangulate};
use lusar_geometry::view::{PinholeView, View};
use nalgebra::{Isometry3, Matrix3, Point2, Point3, Vector3};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

const METHODS: [Method; 3] = [Method::Linear, Method::Midpoint, Method::Refined];

fn camera(centre: Vector3<f64>, look_at: Point3<f64>) -> PinholeView {
    // camera_from_world looking from `centre` at `look_at`, y down
    let world_from_camera = Isometry3::face_towards(
        &Point3::from(centre),
        &look_at,
        &Vector3::new(0.0, -1.0, 0.0),
    );
    PinholeView {
        fx: 800.0,
        fy: 790.0,
        cx: 360.0,
        cy: 243.0,
        camera_from_world: world_from_camera.inverse(),
    }
}

fn project(v: &PinholeView, x: &Point3<f64>) -> Point2<f64> {
    v.project(&(v.camera_from_world() * x)).unwrap().0
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn exact_without_noise(
        centres in prop::collection::vec(prop::array::uniform3(-80.0..80.0f64), 2..5),
        point in prop::array::uniform3(-20.0..20.0f64),
    ) {
        let x = Point3::new(point[0], point[1], point[2] + 150.0);
        let views: Vec<PinholeView> = centres
            .iter()
            .map(|c| camera(Vector3::new(c[0], c[1], c[2] * 0.2), Point3::new(0.0, 0.0, 150.0)))
            .collect();
        // need at least some baseline
        let spread = views.iter().map(|v| (v.camera_from_world().inverse().translation.vector - views[0].camera_from_world().inverse().translation.vector).norm()).fold(0.0, f64::max);
        prop_assume!(spread > 5.0);
        let refs: Vec<&dyn View> = views.iter().map(|v| v as &dyn View).collect();
        let pixels: Vec<_> = views.iter().map(|v| project(v, &x)).collect();
        for m in METHODS {
            let t = triangulate(&refs, &pixels, m, 0.0).unwrap();
            prop_assert!((t.point - x).norm() < 1e-9, "{m:?} error {}", (t.point - x).norm());
        }
    }
}

/// Largest deviation from 1 of the eigenvalues of `Σ⁻¹ᐟ² S Σ⁻¹ᐟ²`: 0 when the sample covariance `S` equals the
/// predicted `Σ` in every direction.
fn whitened_deviation(predicted: &Matrix3<f64>, sample: &Matrix3<f64>) -> f64 {
    let eig = predicted.symmetric_eigen();
    let inv_sqrt = eig.eigenvectors
        * Matrix3::from_diagonal(&eig.eigenvalues.map(|l| 1.0 / l.sqrt()))
        * eig.eigenvectors.transpose();
    let w = inv_sqrt * sample * inv_sqrt;
    w.symmetric_eigenvalues()
        .iter()
        .map(|l| (l - 1.0).abs())
        .fold(0.0, f64::max)
}

fn monte_carlo(views: &[PinholeView], x: Point3<f64>, sigma: f64, trials: usize, seed: u64) {
    let refs: Vec<&dyn View> = views.iter().map(|v| v as &dyn View).collect();
    let clean: Vec<_> = views.iter().map(|v| project(v, &x)).collect();
    let noise = Normal::new(0.0, sigma).unwrap();
    for m in METHODS {
        let predicted = triangulate(&refs, &clean, m, sigma).unwrap().covariance;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let samples: Vec<Vector3<f64>> = (0..trials)
            .map(|_| {
                let noisy: Vec<_> = clean
                    .iter()
                    .map(|p| {
                        Point2::new(p.x + noise.sample(&mut rng), p.y + noise.sample(&mut rng))
                    })
                    .collect();
                triangulate(&refs, &noisy, m, 0.0).unwrap().point.coords
            })
            .collect();
        let mean = samples.iter().sum::<Vector3<f64>>() / trials as f64;
        let sample = samples
            .iter()
            .map(|s| (s - mean) * (s - mean).transpose())
            .sum::<Matrix3<f64>>()
            / (trials - 1) as f64;
        let dev = whitened_deviation(&predicted, &sample);
        println!(
            "{m:?}: predicted sd {:?}, Monte-Carlo sd {:?}, worst whitened deviation {dev:.3}",
            predicted.diagonal().map(f64::sqrt).as_slice(),
            sample.diagonal().map(f64::sqrt).as_slice()
        );
        // 8000 trials: sampling error of the extreme whitened eigenvalues is about ±4%.
        assert!(
            dev < 0.10,
            "{m:?}: covariance off by {:.1}% in its worst direction",
            dev * 100.0
        );
    }
}

/// The paper's narrow rig (5 mm baseline, point at ~100 mm): depth is poorly determined, and the covariance says so.
#[test]
fn covariance_matches_monte_carlo_narrow_rig() {
    let left = PinholeView {
        fx: 800.0,
        fy: 800.0,
        cx: 360.0,
        cy: 243.0,
        camera_from_world: Isometry3::identity(),
    };
    let right = PinholeView {
        camera_from_world: Isometry3::new(
            Vector3::new(-5.0, 0.0, 0.0),
            Vector3::new(0.0, 0.0, 0.0),
        ),
        ..left.clone()
    };
    monte_carlo(&[left, right], Point3::new(4.0, -6.0, 100.0), 0.3, 8000, 1);
}

/// The wide rig (75 mm baseline, ~150 mm) and a three-view case.
#[test]
fn covariance_matches_monte_carlo_wide_rig_and_three_views() {
    let target = Point3::new(0.0, 0.0, 150.0);
    let a = camera(Vector3::new(-37.5, 0.0, 0.0), target);
    let b = camera(Vector3::new(37.5, 0.0, 0.0), target);
    let c = camera(Vector3::new(0.0, 40.0, 10.0), target);
    monte_carlo(
        &[a.clone(), b.clone()],
        Point3::new(5.0, 8.0, 145.0),
        0.5,
        8000,
        2,
    );
    monte_carlo(&[a, b, c], Point3::new(-5.0, 3.0, 155.0), 0.5, 8000, 3);
}
