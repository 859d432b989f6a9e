//! Property tests of rotation vectors, Euler angles, transforms and their Jacobians.

use lusar_geometry::average::{chordal_mean, geodesic_mean, mean_pose};
use lusar_geometry::rotation::{
    EulerOrder, angle_between, euler_from_rotation, left_jacobian, rotate_with_jacobian,
    rotation_from_euler, rotation_from_vector, vector_from_rotation,
};
use lusar_geometry::transform::{
    from_row_major, isometry_from_params, params_from_isometry, to_row_major,
    transform_point_with_jacobians,
};
use nalgebra::{Isometry3, Point3, Rotation3, Vector3, Vector6};
use proptest::prelude::*;

const ORDERS: [EulerOrder; 6] = [
    EulerOrder::Xyz,
    EulerOrder::Xzy,
    EulerOrder::Yxz,
    EulerOrder::Yzx,
    EulerOrder::Zxy,
    EulerOrder::Zyx,
];

/// Rotation vectors with angle below π (the log is unique there).
fn rvec() -> impl Strategy<Value = Vector3<f64>> {
    (prop::array::uniform3(-1.0..1.0f64), 0.0..3.1f64).prop_filter_map(
        "non-zero axis",
        |(a, angle)| {
            let v = Vector3::from(a);
            (v.norm() > 1e-3).then(|| v.normalize() * angle)
        },
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 500, ..ProptestConfig::default() })]

    #[test]
    fn exp_log_round_trip(w in rvec()) {
        let back = vector_from_rotation(&rotation_from_vector(&w));
        prop_assert!((back - w).norm() < 1e-12 * (1.0 + w.norm()) + 1e-13, "{w} -> {back}");
        prop_assert!((rotation_from_vector(&w).matrix() - Rotation3::new(w).matrix()).amax() < 1e-14);
    }

    #[test]
    fn rotation_jacobian_matches_finite_differences(w in rvec(), p in prop::array::uniform3(-100.0..100.0f64)) {
        let p = Vector3::from(p);
        let (_, j) = rotate_with_jacobian(&w, &p);
        let h = 1e-6;
        for c in 0..3 {
            let mut a = w;
            a[c] += h;
            let mut b = w;
            b[c] -= h;
            let fd = (rotation_from_vector(&a) * p - rotation_from_vector(&b) * p) / (2.0 * h);
            let err = (j.column(c) - fd).norm();
            prop_assert!(err <= 1e-6 * (1.0 + fd.norm()), "column {c}: error {err}");
        }
        // the left Jacobian: R(w + δ) ≈ R(J_l δ) R(w)
        let d = Vector3::new(1e-7, -2e-7, 1.5e-7);
        let lhs = rotation_from_vector(&(w + d));
        let rhs = rotation_from_vector(&(left_jacobian(&w) * d)) * rotation_from_vector(&w);
        prop_assert!(angle_between(&lhs, &rhs) < 1e-12);
    }

    #[test]
    fn euler_round_trip(a in -3.1..3.1f64, b in -1.55..1.55f64, c in -3.1..3.1f64) {
        for order in ORDERS {
            let r = rotation_from_euler(order, [a, b, c]);
            let e = euler_from_rotation(order, &r);
            prop_assert!((e[0] - a).abs() < 1e-9 && (e[1] - b).abs() < 1e-9 && (e[2] - c).abs() < 1e-9,
                "{order:?}: {:?} vs {:?}", e, [a, b, c]);
        }
    }

    #[test]
    fn pose_params_round_trip_and_jacobians(
        w in rvec(),
        t in prop::array::uniform3(-500.0..500.0f64),
        p in prop::array::uniform3(-100.0..100.0f64),
    ) {
        let params = Vector6::new(w.x, w.y, w.z, t[0], t[1], t[2]);
        let iso = isometry_from_params(&params);
        prop_assert!((params_from_isometry(&iso) - params).norm() < 1e-9);
        let back = from_row_major(&to_row_major(&iso)).unwrap();
        prop_assert!((back.to_homogeneous() - iso.to_homogeneous()).amax() < 1e-12);
        let p = Point3::from(p);
        let (q, jp, jx) = transform_point_with_jacobians(&params, &p);
        prop_assert!((q - iso * p).norm() < 1e-12 * (1.0 + q.coords.norm()));
        let h = 1e-6;
        for c in 0..6 {
            let mut a = params;
            a[c] += h;
            let mut b = params;
            b[c] -= h;
            let fd = (isometry_from_params(&a) * p - isometry_from_params(&b) * p) / (2.0 * h);
            prop_assert!((jp.column(c) - fd).norm() <= 1e-6 * (1.0 + fd.norm()));
        }
        // the map is affine in the point: a unit step is exact and free of cancellation
        for c in 0..3 {
            let mut a = p;
            a[c] += 1.0;
            let mut b = p;
            b[c] -= 1.0;
            let fd = (iso * a - iso * b) / 2.0;
            prop_assert!((jx.column(c) - fd).norm() <= 1e-8 * (1.0 + fd.norm()));
        }
    }

    #[test]
    fn means_of_a_cluster_agree_and_are_invariant(
        centre in rvec(),
        samples in prop::collection::vec(
            (prop::array::uniform3(-0.2..0.2f64), prop::array::uniform3(-100.0..100.0f64)),
            2..10,
        ),
        g in rvec(),
        g_t in prop::array::uniform3(-100.0..100.0f64),
    ) {
        let c = rotation_from_vector(&centre);
        let rs: Vec<Rotation3<f64>> = samples.iter().map(|(o, _)| c * rotation_from_vector(&Vector3::from(*o))).collect();
        let ts: Vec<Vector3<f64>> = samples.iter().map(|(_, t)| Vector3::from(*t)).collect();
        let geo = geodesic_mean(&rs, None).unwrap();
        let cho = chordal_mean(&rs, None).unwrap();
        // chordal and geodesic means agree to second order in the spread (0.35 rad at most here)
        prop_assert!(angle_between(&geo, &cho) < 0.02);
        // the geodesic mean is bi-invariant: rotating every sample rotates the mean
        let gr = rotation_from_vector(&g);
        let moved: Vec<_> = rs.iter().map(|r| gr * r).collect();
        prop_assert!(angle_between(&geodesic_mean(&moved, None).unwrap(), &(gr * geo)) < 1e-9);
        // zero residual at the mean: Σ log(meanᵀ R_i) = 0
        let s = rs.iter().fold(Vector3::zeros(), |a, r| a + vector_from_rotation(&(geo.inverse() * r)));
        prop_assert!(s.norm() < 1e-10);
        // the mean pose: each sample its own translation; the mean's translation is their arithmetic mean (computed
        // here independently), its rotation the geodesic mean
        let poses: Vec<Isometry3<f64>> = rs.iter().zip(&ts).map(|(r, t)| Isometry3::from_parts((*t).into(), nalgebra::UnitQuaternion::from_rotation_matrix(r))).collect();
        let mp = mean_pose(&poses, None).unwrap();
        let t_mean = ts.iter().sum::<Vector3<f64>>() / ts.len() as f64;
        prop_assert!((mp.translation.vector - t_mean).norm() < 1e-12 * (1.0 + t_mean.norm()) * ts.len() as f64,
            "mean translation {} vs {}", mp.translation.vector, t_mean);
        prop_assert!(angle_between(&mp.rotation.to_rotation_matrix(), &geo) < 1e-9);
        // and it moves with the samples: moving every pose by a rigid g moves the mean by g
        let gp = Isometry3::from_parts(Vector3::from(g_t).into(), nalgebra::UnitQuaternion::from_rotation_matrix(&gr));
        let moved_poses: Vec<Isometry3<f64>> = poses.iter().map(|p| gp * p).collect();
        let mm = mean_pose(&moved_poses, None).unwrap();
        let expected = gp * mp;
        prop_assert!((mm.translation.vector - expected.translation.vector).norm() < 1e-9,
            "moved mean {} vs {}", mm.translation.vector, expected.translation.vector);
        prop_assert!(mm.rotation.angle_to(&expected.rotation) < 1e-9);
    }
}
