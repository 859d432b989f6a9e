//! `lusar calibrate ultrasound` on mirrored copies of PLUS's fCal 1.2 recording: labelled UFA it gives the
//! original's ImageToProbe (for MF frames) with a note; labelled MFA (a lying header) it fails with exit 1 and
//! writes nothing.

use std::path::{Path, PathBuf};

use lusar_ultrasound::sequence::orientation::flip_frames;
use lusar_ultrasound::{WriteOptions, read_sequence, write_sequence};

mod common;
use common::{lusar, s, stderr};

fn mirrored_copy(src: &Path, label: &str, dst: PathBuf) -> PathBuf {
    let mut m = read_sequence(src).unwrap();
    flip_frames(&mut m, true, false);
    m.set_image_orientation(Some(label.to_string()));
    write_sequence(&dst, &m, &WriteOptions::default()).unwrap();
    dst
}

fn image_to_probe(stdout: &[u8]) -> Vec<f64> {
    let v: serde_json::Value = serde_json::from_slice(stdout).unwrap();
    v["image_to_probe"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()))
        .collect()
}

#[test]
fn mirrored_ufa_is_reoriented_and_a_lying_mfa_fails() {
    let Some([config, cal, val]) = lusar_testdata::data_files([
        "plus-fcal-1.2/PlusDeviceSet_fCal_Sim_SpatialCalibration_1.2.xml",
        "plus-fcal-1.2/fCal_Test_Calibration_3NWires.igs.mha",
        "plus-fcal-1.2/fCal_Test_Validation_3NWires.igs.mha",
    ]) else {
        return;
    };
    let d = lusar_testdata::scratch("us-orientation-cli");
    let run = |c: &Path, v: &Path, extra: &[&str]| {
        let mut args = vec![
            "calibrate",
            "ultrasound",
            "--plus-config",
            s(&config),
            "--calibration",
            s(c),
            "--validation",
            s(v),
            "--json",
        ];
        args.extend_from_slice(extra);
        lusar(&args)
    };
    let o = run(&cal, &val, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let original = image_to_probe(&o.stdout);

    let ucal = mirrored_copy(&cal, "UFA", d.join("cal-ufa.mha"));
    let uval = mirrored_copy(&val, "UFA", d.join("val-ufa.mha"));
    let o = run(&ucal, &uval, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("UFA -> MF: columns reversed (x_mf = 819 - x)"),
        "{}",
        stderr(&o)
    );
    let mirrored = image_to_probe(&o.stdout);
    let worst = original
        .iter()
        .zip(&mirrored)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-9, "ImageToProbe differs by {worst}");

    let lcal = mirrored_copy(&cal, "MFA", d.join("cal-lying.mha"));
    let lval = mirrored_copy(&val, "MFA", d.join("val-lying.mha"));
    let out = d.join("lying.json");
    let o = run(&lcal, &lval, &["-o", s(&out)]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert_eq!(e.trim().lines().count(), 1, "{e}");
    assert!(
        e.contains("mirrored left-right") && e.contains("MFA"),
        "{e}"
    );
    assert!(!out.exists() && o.stdout.is_empty());
    // the check can be turned off: the old behaviour, a wrong matrix with exit 0
    let o = run(&lcal, &lval, &["--no-handedness-check"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&d);
}
