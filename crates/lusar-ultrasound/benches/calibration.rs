//! Speed of the whole ultrasound calibration on PLUS's fCal 1.2 recording: segmentation of the 188 calibration and
//! 94 validation frames, N-wire points, outlier rejection, LM refinement with covariance, every metric
//! (PRE3D, in-plane, reproducibility over thirds). Target: under 1 s. Files are read once, outside the timing.
//!
//! `cargo bench -p lusar-ultrasound --bench calibration`; data from `LUSAR_DATA` (default `shared/data` beside the
//! repository).

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use lusar_ultrasound::pipeline::{Objective, PipelineOptions, calibrate};
use lusar_ultrasound::{read_device_set, read_sequence};

fn bench(c: &mut Criterion) {
    let dir = std::env::var_os("LUSAR_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"))
        })
        .join("plus-fcal-1.2");
    if !dir.is_dir() {
        println!("SKIP: calibration bench needs plus-fcal-1.2 (set LUSAR_DATA)");
        return;
    }
    let config = dir.join("PlusDeviceSet_fCal_Sim_SpatialCalibration_1.2.xml");
    let (Ok(set), Ok(cal), Ok(val)) = (
        read_device_set(&config),
        read_sequence(dir.join("fCal_Test_Calibration_3NWires.igs.mha")),
        read_sequence(dir.join("fCal_Test_Validation_3NWires.igs.mha")),
    ) else {
        println!("SKIP: plus-fcal-1.2 could not be read");
        return;
    };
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
