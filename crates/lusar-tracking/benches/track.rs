//! Detection + pose for one 720x486 stereo pair of the narrow rig (rendered), split into detection (whole image and
//! predicted ROI) and pose (paper and optimal methods).
//!
//! `cargo bench -p lusar-tracking --bench track`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use lusar_tracking::detect::{DetectConfig, detect_marker};
use lusar_tracking::{PoseConfig, PoseMethod, ProbeMarker, estimate_pose};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

#[path = "../tests/common/mod.rs"]
mod common;

fn bench(c: &mut Criterion) {
    let rig = common::bench_rig();
    let marker = ProbeMarker::paper();
    let truth = Isometry3::from_parts(
        Translation3::new(1.0, -1.5, 108.0),
        UnitQuaternion::from_scaled_axis(Vector3::new(0.15, -0.1, 0.3)),
    );
    let (l, r) = common::render_stereo(&rig, &truth, 3);
    let cfg = DetectConfig::default();
    let (obs, _) = detect_marker(&rig, &marker, &l, &r, None, &cfg).unwrap();
    assert!(
        obs.num_stereo() > 30,
        "only {} stereo points",
        obs.num_stereo()
    );
    // A prediction 0.5 mm / 1 degree off, as a constant-velocity model at video rate gives.
    let predicted = truth
        * Isometry3::from_parts(
            Translation3::new(0.5, 0.0, 0.0),
            UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 0.0, 0.017)),
        );
    let (roi_obs, report) = detect_marker(&rig, &marker, &l, &r, Some(&predicted), &cfg).unwrap();
    assert_eq!(report.roi_hits, 4, "{report:?}");
    // The ROI path must find what the whole-image path finds on this frame (`tests/roi_path.rs`: same ids, same
    // pixels to 1e-3 px).
    assert_eq!(roi_obs.points().len(), obs.points().len());
    for (p, q) in obs.points().iter().zip(roi_obs.points()) {
        assert_eq!(p.id, q.id);
        for (a, b) in [(p.left, q.left), (p.right, q.right)] {
            assert_eq!(a.is_some(), b.is_some());
            assert!(a.zip(b).is_none_or(|(a, b)| (a - b).norm() < 1e-3));
        }
    }
    let paper = PoseConfig {
        method: PoseMethod::TriangulateRegister,
        ..PoseConfig::default()
    };
    let optimal = PoseConfig::default();
    let mut g = c.benchmark_group("stereo pair 720x486");
    g.bench_function("detect (whole images)", |b| {
        b.iter(|| detect_marker(&rig, &marker, black_box(&l), black_box(&r), None, &cfg).unwrap())
    });
    g.bench_function("detect (predicted ROI)", |b| {
        b.iter(|| {
            detect_marker(
                &rig,
                &marker,
                black_box(&l),
                black_box(&r),
                Some(&predicted),
                &cfg,
            )
            .unwrap()
        })
    });
    g.bench_function("pose paper", |b| {
        b.iter(|| estimate_pose(&rig, &marker, black_box(&obs), &paper).unwrap())
    });
    g.bench_function("pose optimal", |b| {
        b.iter(|| estimate_pose(&rig, &marker, black_box(&obs), &optimal).unwrap())
    });
    g.bench_function("detect (ROI) + pose optimal", |b| {
        b.iter(|| {
            let (o, _) = detect_marker(
                &rig,
                &marker,
                black_box(&l),
                black_box(&r),
                Some(&predicted),
                &cfg,
            )
            .unwrap();
            estimate_pose(&rig, &marker, &o, &optimal).unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
