//! Speed of the whole ultrasound calibration on PLUS's fCal 1.2 recording: segmentation of the 188 calibration and
//! 94 validation frames, N-wire points, outlier rejection, LM refinement with covariance, every metric
//! (PRE3D, in-plane, reproducibility over thirds). Target: under 1 s. Files are read once, outside the timing.
//!
//! The segmentation's self-tuning ([`lusar_ultrasound::segmentation::tuning`]) is timed on its own, with the
//! correct config and with `ApproximateSpacingMmPerPixel` 0.06 for 0.078 (the spacing scan and the morphology fit
//! then both run), against the calibration without tuning: issue 18's target is under 20 % of it.
//!
//! `cargo bench -p lusar-ultrasound --bench calibration`; data through `lusar-testdata` (with `LUSAR_DATA` set a
//! missing file fails; unset and absent, the bench prints SKIP).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use lusar_ultrasound::pipeline::{Objective, PipelineOptions, calibrate};
use lusar_ultrasound::segmentation::tuning::tune_segmentation;
use lusar_ultrasound::{read_device_set, read_sequence};

fn bench(c: &mut Criterion) {
    let Some([config, cal, val]) = lusar_testdata::data_files([
        "plus-fcal-1.2/PlusDeviceSet_fCal_Sim_SpatialCalibration_1.2.xml",
        "plus-fcal-1.2/fCal_Test_Calibration_3NWires.igs.mha",
        "plus-fcal-1.2/fCal_Test_Validation_3NWires.igs.mha",
    ]) else {
        return;
    };
    // Files that exist but do not read are a failure, not a skip.
    let set = read_device_set(&config).unwrap_or_else(|e| panic!("{e}"));
    let cal = read_sequence(&cal).unwrap_or_else(|e| panic!("{e}"));
    let val = read_sequence(&val).unwrap_or_else(|e| panic!("{e}"));
    let frames: Vec<&[u8]> = cal.frames().map(|f| f.image).collect();
    let hint = lusar_ultrasound::segmentation::SegmentationConfig::from_parameters(
        set.segmentation
            .as_ref()
            .unwrap_or_else(|| panic!("no Segmentation")),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let phantom = set.phantom.as_ref().unwrap_or_else(|| panic!("no phantom"));
    let mut off = hint.clone();
    off.spacing_mm_per_px = 0.06;
    for (label, config) in [("correct config", &hint), ("spacing 0.06", &off)] {
        c.bench_function(&format!("fCal 1.2 segmentation tuning, {label}"), |b| {
            b.iter(|| {
                black_box(
                    tune_segmentation(&frames, cal.width(), cal.height(), config, phantom)
                        .map(|t| t.labelled_tuned),
                )
            })
        });
    }
    let untuned = PipelineOptions {
        tune_segmentation: false,
        ..PipelineOptions::default()
    };
    c.bench_function(
        "fCal 1.2 calibration + validation, pre3d objective, untuned",
        |b| {
            b.iter(|| {
                black_box(
                    calibrate(&set, &config, &cal, Some(&val), &untuned)
                        .map(|r| r.refined.summary.iterations),
                )
            })
        },
    );
    for (label, objective) in [
        ("pre3d", Objective::Pre3d),
        ("in-plane", Objective::InPlane),
    ] {
        let options = PipelineOptions {
            objective,
            ..PipelineOptions::default()
        };
        c.bench_function(
            &format!("fCal 1.2 calibration + validation, {label} objective"),
            |b| {
                b.iter(|| {
                    black_box(
                        calibrate(&set, &config, &cal, Some(&val), &options)
                            .map(|r| r.refined.summary.iterations),
                    )
                })
            },
        );
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench
}
criterion_main!(benches);
