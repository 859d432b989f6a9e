//! Scoring every setting of a three-setting calibration library (60, 100, 160 mm) on one rendered frame of the
//! narrow rig focused at 160 mm (issue 15's target: under 1 ms per frame). The calibrations carry their
//! covariances (`tests/common/focus.rs`), so the scale test's calibration term is computed too.
//!
//! `RAYON_NUM_THREADS=1 cargo bench -p lusar-tracking --bench focus`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use lusar_sim::{Lab, PairRenderer, RigSpec};
use lusar_tracking::detect::{DetectConfig, detect_marker};
use lusar_tracking::{
    CalibrationLibrary, FocusConfig, FocusOutcome, FocusSelector, score_settings,
};

#[path = "../tests/common/mod.rs"]
mod common;

fn bench(c: &mut Criterion) {
    let lab = Lab::paper().unwrap();
    let marker = lab.models.marker.clone();
    let library = CalibrationLibrary::new(
        [60.0, 100.0, 160.0]
            .iter()
            .map(|f| (format!("focus-{f}"), *f, common::focus::calibrate(*f, 1)))
            .collect(),
    )
    .unwrap();
    let spec = RigSpec::narrow(160.0);
    let truth = spec.stereo().unwrap();
    let renderer = PairRenderer::new(&truth, lab.exposure(&spec)).unwrap();
    let rig = &library.settings()[2].rig;
    // The first of the lab test's poses (seed 1) where the marker is well seen (some are not: too oblique).
    let obs = common::focus::poses(&marker, 160.0, 1, 10)
        .iter()
        .enumerate()
        .map(|(i, pose)| {
            let (l, r) = renderer
                .render_probe(&lab, pose, None, 5 + i as u64)
                .unwrap();
            detect_marker(
                rig,
                &marker,
                &common::grey(&l),
                &common::grey(&r),
                None,
                &DetectConfig::default(),
            )
            .unwrap()
            .0
        })
        .find(|o| o.num_stereo() > 20)
        .expect("a well-seen frame among 10");
    println!(
        "frame: {} stereo points, {} observations",
        obs.num_stereo(),
        obs.num_observations()
    );
    let config = FocusConfig::default();
    let FocusOutcome::Scored(s) = score_settings(&library, &marker, &obs, &config).unwrap() else {
        panic!("the frame is not scored");
    };
    assert_eq!(s.best(), Some(2));
    c.bench_function("focus/score 3 settings", |b| {
        b.iter(|| score_settings(black_box(&library), &marker, black_box(&obs), &config).unwrap())
    });
    let mut selector = FocusSelector::new(&library, &config).unwrap();
    c.bench_function("focus/score 3 settings + select", |b| {
        b.iter(|| {
            let out =
                score_settings(black_box(&library), &marker, black_box(&obs), &config).unwrap();
            selector.update(&out)
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
