//! `lusar calibrate ultrasound` on PLUS's fCal 1.2 recording with a deliberately wrong `AngleToleranceDegrees`
//! (0.5° for 10°): untuned, the quality gate fails the job (exit 1, nothing written) with a one-line diagnosis
//! naming the tolerance; `--accept` writes the result with the warning and the rejection summary in `--json`; the
//! text output carries the summary; tuned, the tolerance is reported as changed and the job passes.

use std::path::Path;

mod common;
use common::{lusar, s, stderr};

#[test]
fn wrong_angle_tolerance_fails_the_gate_with_a_diagnosis() {
    let Some([config, cal, val]) = lusar_testdata::data_files([
        "plus-fcal-1.2/PlusDeviceSet_fCal_Sim_SpatialCalibration_1.2.xml",
        "plus-fcal-1.2/fCal_Test_Calibration_3NWires.igs.mha",
        "plus-fcal-1.2/fCal_Test_Validation_3NWires.igs.mha",
    ]) else {
        return;
    };
    let d = lusar_testdata::scratch("us-quality-cli");
    let xml = std::fs::read_to_string(&config).unwrap();
    assert!(xml.contains("AngleToleranceDegrees=\"10\""));
    let tight = d.join("tight.xml");
    std::fs::write(
        &tight,
        xml.replace(
            "AngleToleranceDegrees=\"10\"",
            "AngleToleranceDegrees=\"0.5\"",
        ),
    )
    .unwrap();
    let run = |extra: &[&str]| {
        let mut args = vec![
            "calibrate",
            "ultrasound",
            "--plus-config",
            s(&tight),
            "--calibration",
            s(&cal),
            "--validation",
            s(&val),
        ];
        args.extend_from_slice(extra);
        lusar(&args)
    };
    let out = d.join("cal.json");
    let _ = std::fs::remove_file(&out);
    let o = run(&["--no-tune", "-o", s(&out)]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert_eq!(e.trim().lines().count(), 1, "one line: {e}");
    assert!(
        e.contains("probably wrong") && e.contains("raise AngleToleranceDegrees"),
        "{e}"
    );
    assert!(!out.exists() && !Path::new(&out.with_extension("plus.xml")).exists());

    let o = run(&["--no-tune", "--accept", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("warning: accepted although only"),
        "{}",
        stderr(&o)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let rej = &v["segmentation"]["calibration_rejections"];
    assert!(rej["rejected"].as_u64().unwrap() > 94);
    assert_eq!(rej["by_rule"][0]["parameter"], "AngleToleranceDegrees");
    assert!(
        rej["suggestion"]
            .as_str()
            .unwrap()
            .contains("AngleToleranceDegrees")
    );
    assert_eq!(v["quality_warnings"].as_array().unwrap().len(), 1);
    let skipped = v["calibration_frames"]["skipped"].as_array().unwrap();
    assert!(
        skipped[0][1]
            .as_str()
            .unwrap()
            .contains("tolerance 0.50° (AngleToleranceDegrees)")
    );

    let o = run(&["--no-tune", "--accept"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("frames rejected by the segmentation") && text.contains("suggestion: "),
        "{text}"
    );

    let o = run(&[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("AngleToleranceDegrees: 0.5 ->"), "{text}");
    assert!(
        text.contains("188 of 188 calibration frames used"),
        "{text}"
    );
}
