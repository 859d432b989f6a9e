//! Image orientation on PLUS's real fCal 1.2 recording: a mirrored copy labelled UFA calibrates as the original
//! mapped through the mirror; a mirrored copy labelled MFA (a lying header) is caught by the handedness check.

use std::path::Path;

use lusar_ultrasound::handedness::check_handedness;
use lusar_ultrasound::pipeline::{CalibrationReport, PipelineOptions, calibrate};
use lusar_ultrasound::sequence::orientation::flip_frames;
use lusar_ultrasound::{
    ReadOptions, Sequence, UltrasoundError, WriteOptions, read_device_set, read_sequence,
    read_sequence_mf, write_sequence,
};
use nalgebra::Vector4;

mod common;

/// The bounds for "the same calibration": 0.1 mm and 0.1°.
const SAME_MM: f64 = 0.1;
const SAME_DEG: f64 = 0.1;

/// Writes `seq` mirrored left-right (every frame, x' = (W-1) - x) and labelled `label` to `dir/name`.
fn mirrored_copy(seq: &Sequence, label: &str, dir: &Path, name: &str) -> std::path::PathBuf {
    let mut m = seq.clone();
    flip_frames(&mut m, true, false);
    m.set_image_orientation(Some(label.to_string()));
    let path = dir.join(name);
    write_sequence(&path, &m, &WriteOptions::default()).unwrap();
    path
}

fn run(config: &Path, cal: &Sequence, val: &Sequence) -> CalibrationReport {
    let set = read_device_set(config).unwrap();
    calibrate(&set, config, cal, Some(val), &PipelineOptions::default()).unwrap()
}

#[test]
fn mirrored_ufa_calibrates_as_the_original_mapped_through_the_mirror_and_a_lying_mfa_is_caught() {
    let Some([config, cal_path, val_path]) = lusar_testdata::data_files([
        "plus-fcal-1.2/PlusDeviceSet_fCal_Sim_SpatialCalibration_1.2.xml",
        "plus-fcal-1.2/fCal_Test_Calibration_3NWires.igs.mha",
        "plus-fcal-1.2/fCal_Test_Validation_3NWires.igs.mha",
    ]) else {
        return;
    };
    let dir = lusar_testdata::scratch("orientation-fcal");
    let (cal, turn) = read_sequence_mf(&cal_path, &ReadOptions::default()).unwrap();
    assert!(turn.is_identity(), "the recording is MFA");
    let val = read_sequence(&val_path).unwrap();
    let original = run(&config, &cal, &val);
    let a = original.refined.calibration.image_to_probe();

    // Mirrored and honestly labelled UFA: flipped back on read, with the flip reported.
    let ufa_cal = mirrored_copy(&cal, "UFA", &dir, "cal-ufa.mha");
    let ufa_val = mirrored_copy(&val, "UFA", &dir, "val-ufa.mha");
    let (mcal, turn) = read_sequence_mf(&ufa_cal, &ReadOptions::default()).unwrap();
    let (mval, _) = read_sequence_mf(&ufa_val, &ReadOptions::default()).unwrap();
    assert!(turn.flip_x && !turn.flip_y, "{turn:?}");
    assert_eq!(mcal.header().image_orientation.as_deref(), Some("MFA"));
    let mirrored = run(&config, &mcal, &mval);
    assert_eq!(mirrored.calibration.used_frames, 188);
    let b = mirrored.refined.calibration.image_to_probe();
    let (dt, da) = common::image_to_probe_difference(&a, &b);
    println!("UFA copy vs original (MF frames): {dt:.2e} mm, {da:.2e} deg");
    assert!(dt < SAME_MM && da < SAME_DEG, "{dt} mm {da} deg");
    // For the stored (mirrored) pixels, probe_from_stored = probe_from_image * mf_from_stored: a stored pixel
    // lands where the original pixel it came from lands.
    let stored = b * turn.mf_from_stored();
    let (w, h) = ((cal.width() - 1) as f64, (cal.height() - 1) as f64);
    let mut worst: f64 = 0.0;
    for (x, y) in [(0.0, 0.0), (w, 0.0), (0.0, h), (w, h), (w / 2.0, h / 2.0)] {
        let p_orig = a * Vector4::new(x, y, 0.0, 1.0);
        let p_stored = stored * Vector4::new(w - x, y, 0.0, 1.0);
        worst = worst.max((p_orig - p_stored).xyz().norm());
        // the stored-pixel matrix is not the MF one: the corners move by the image's width
        if x != w / 2.0 {
            assert!((b * Vector4::new(w - x, y, 0.0, 1.0) - p_orig).xyz().norm() > 10.0);
        }
    }
    println!("stored-pixel calibration vs original mapped through the mirror: {worst:.2e} mm");
    assert!(worst < SAME_MM, "{worst} mm");
    let ve = |r: &CalibrationReport| r.validation_error.as_ref().unwrap().trimmed_mean;
    assert!((ve(&original) - ve(&mirrored)).abs() < 0.01);

    // The same frames labelled UFA but not reoriented are refused, not calibrated as MF.
    let raw = read_sequence(&ufa_cal).unwrap();
    let set = read_device_set(&config).unwrap();
    let e = calibrate(&set, &config, &raw, None, &PipelineOptions::default()).unwrap_err();
    assert!(matches!(e, UltrasoundError::Unsupported { .. }), "{e}");

    // Mirrored but labelled MFA (a lying header): the calibration is wrong, and the echoes say so.
    let lying = mirrored_copy(&cal, "MFA", &dir, "cal-lying.mha");
    let (lcal, turn) = read_sequence_mf(&lying, &ReadOptions::default()).unwrap();
    assert!(turn.is_identity());
    let options = PipelineOptions::default();
    let bad = calibrate(&set, &config, &lcal, None, &options).unwrap();
    let check = check_handedness(&set, &config, &lcal, &bad, &options);
    println!("lying MFA: {check:?}");
    assert!(check.mirrored(), "{check:?}");
    // and the honest recording is not called mirrored
    let good = calibrate(&set, &config, &cal, None, &options).unwrap();
    let check = check_handedness(&set, &config, &cal, &good, &options);
    println!("original: {check:?}");
    assert!(!check.mirrored(), "{check:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
