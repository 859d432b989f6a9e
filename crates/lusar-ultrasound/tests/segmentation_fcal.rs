//! Wire-echo segmentation on PLUS's fCal 1.2 test data (3 N patterns, background suppressed), against the segmented
//! points of PLUS's calibration result (`shared/data/plus-fcal-1.2/SOURCE.md`).

use std::path::Path;

use lusar_ultrasound::plus_results::{ResultFrame, read_calibration_result};
use lusar_ultrasound::segmentation::Segmenter;
use lusar_ultrasound::{read_device_set, read_sequence};

/// Median, 95th percentile and maximum.
fn stats(v: &mut [f64]) -> (f64, f64, f64) {
    v.sort_by(f64::total_cmp);
    let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
    (q(0.5), q(0.95), v[v.len() - 1])
}

/// Segments every frame of `sequence`, compares with PLUS's points; returns (successes, distances).
fn run(segmenter: &mut Segmenter, sequence: &Path, plus: &[ResultFrame]) -> (usize, Vec<f64>) {
    let seq = read_sequence(sequence).unwrap();
    assert_eq!(seq.frame_count(), plus.len());
    let mut ok = 0;
    let mut distances = Vec::new();
    for (frame, expected) in seq.frames().zip(plus) {
        assert_eq!(frame.index, expected.index);
        let s = segmenter
            .segment(frame.image, seq.width(), seq.height())
            .unwrap();
        assert!(expected.segmentation_ok);
        let Ok(patterns) = &s.outcome else {
            println!(
                "{} frame {}: {:?}",
                sequence.display(),
                frame.index,
                s.outcome
            );
            continue;
        };
        ok += 1;
        let ours = s.wire_points_px();
        assert_eq!(ours.len(), 9);
        assert_eq!(patterns.len(), 3);
        for (p, q) in ours.iter().zip(&expected.points) {
            distances.push((p[0] - q.position_px[0]).hypot(p[1] - q.position_px[1]));
        }
    }
    (ok, distances)
}

#[test]
fn fcal_sequences_match_plus() {
    let Some([device, result, calibration, validation]) = lusar_testdata::data_files([
        "plus-fcal-1.2/PlusDeviceSet_fCal_Sim_SpatialCalibration_1.2.xml",
        "plus-fcal-1.2/FreehandCalibration3NWires.results.xml",
        "plus-fcal-1.2/fCal_Test_Calibration_3NWires.igs.mha",
        "plus-fcal-1.2/fCal_Test_Validation_3NWires.igs.mha",
    ]) else {
        return;
    };
    let device = read_device_set(&device).unwrap();
    let result = read_calibration_result(&result).unwrap();
    let mut segmenter = Segmenter::new(
        device.segmentation.as_ref().unwrap(),
        device.phantom.as_ref().unwrap(),
    )
    .unwrap();
    for (name, frames) in [
        (&calibration, &result.calibration_frames),
        (&validation, &result.validation_frames),
    ] {
        let (ok, mut d) = run(&mut segmenter, name, frames);
        let name = name.display();
        let n = d.len();
        let (median, p95, max) = stats(&mut d);
        println!(
            "{name}: segmented {ok}/{} frames; distance to PLUS over {n} points: median {median:.5} px, \
             p95 {p95:.5} px, max {max:.5} px",
            frames.len()
        );
        assert_eq!(ok, frames.len(), "{name}: every frame PLUS segmented");
        assert!(median < 0.5, "{name}: median {median}");
    }
}
