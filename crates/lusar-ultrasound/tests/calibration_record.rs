//! The ultrasound calibration record: bit-exact round trips with awkward numbers, and the reader's refusals.

use std::path::Path;

use lusar_geometry::transform::to_row_major;
use lusar_ultrasound::calibration::{
    ErrorRecord, FramesRecord, ScaleModel, UsCalibrationRecord, WireErrorRecord,
};
use lusar_ultrasound::pipeline::Objective;
use lusar_ultrasound::{UltrasoundError, read_us_calibration, write_us_calibration};
use nalgebra::{Isometry3, Vector3};

/// Numbers whose text is easy to get wrong: a sum that is not 0.3, a tiny value, a negative zero, 17 significant
/// digits, the next double after 1.
const AWKWARD: [f64; 6] = [
    0.1 + 0.2,
    1e-300,
    -0.0,
    0.123_456_789_012_345_67,
    1.000_000_000_000_000_2,
    123.456_789_012_345_68,
];

fn record() -> UsCalibrationRecord {
    let mut p = to_row_major(&Isometry3::new(
        Vector3::zeros(),
        Vector3::new(1.2, -0.3, 0.1 + 0.2),
    ));
    p[0][3] = AWKWARD[0];
    p[1][3] = AWKWARD[2];
    p[2][3] = AWKWARD[5];
    let spacing = [0.1 + 0.2 - 0.2, 0.099_999_999_999_999_99];
    let scale = [spacing[0], spacing[1], 0.5 * (spacing[0] + spacing[1]), 1.0];
    let image_to_probe = std::array::from_fn(|r| {
        std::array::from_fn(|c| if r < 3 { p[r][c] * scale[c] } else { p[r][c] })
    });
    let mut covariance = [[0.0; 8]; 8];
    for (r, row) in covariance.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = if r == c {
                AWKWARD[r % 6].abs() + 1e-7
            } else {
                AWKWARD[(r + c) % 6] * 1e-4
            };
        }
    }
    let frames = |file: &str, n: usize| {
        FramesRecord {
        file: file.into(),
        frames: n,
        used: n - 2,
        used_frames: (2..n).collect(),
        skipped: vec![
            (0, "transforms: us.mha: frame 0: transform `ProbeToTracker`: status is INVALID, not OK".into()),
            (1, "segmentation: 2 patterns found, need 3".into()),
        ],
    }
    };
    let errors = |k: usize| ErrorRecord {
        mean_mm: AWKWARD[k],
        sd_mm: AWKWARD[k + 1].abs(),
        trimmed_mean_95_mm: 0.1 + 0.2,
        max_mm: AWKWARD[5],
        points: 87,
    };
    UsCalibrationRecord {
        probe_from_image: p,
        spacing_mm_per_px: spacing,
        image_to_probe,
        sd_rotation_deg: [AWKWARD[0], AWKWARD[1], -0.0],
        sd_translation_mm: [AWKWARD[3], AWKWARD[4], AWKWARD[5]],
        sd_spacing_mm_per_px: [1e-300, 0.0],
        covariance,
        scale_model: ScaleModel::Anisotropic,
        objective: Objective::InPlane,
        plus_config: "plus-config.xml".into(),
        phantom: Some("phantom \"triple\" é.toml".into()),
        calibration_frames: frames("merged.mha", 30),
        validation_frames: Some(frames("validation.mha", 15)),
        outliers_rejected: 2,
        outlier_points: vec![[4, 0], [17, 2]],
        calibration_error: errors(0),
        validation_error: Some(errors(3)),
        closed_form_validation_error: None,
        in_plane_error: vec![WireErrorRecord {
            pattern: 1,
            wire: 2,
            mean_px: [-0.0, AWKWARD[3]],
            sd_px: [AWKWARD[4], 1e-300],
            n: 28,
        }],
        reproducibility_mm: Some([AWKWARD[0], 1e-300, 0.0, AWKWARD[3], AWKWARD[4]]),
        solver: "LM: Converged after 7 iterations".into(),
        segmentation: None,
        quality_warnings: Vec::new(),
    }
}

fn err_text(e: &UltrasoundError) -> String {
    let mut s = e.to_string();
    let mut cause = std::error::Error::source(e);
    while let Some(c) = cause {
        s += &format!(": {c}");
        cause = c.source();
    }
    s
}

#[test]
fn round_trip_is_bit_exact() {
    let d = lusar_testdata::scratch("us-record");
    let rec = record();
    let path = d.join("uscal.json");
    write_us_calibration(&path, &rec, false).unwrap();
    let back = read_us_calibration(&path).unwrap();
    assert_eq!(back, rec);
    let bits = |m: &[[f64; 4]; 4]| m.iter().flatten().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&back.probe_from_image), bits(&rec.probe_from_image));
    assert_eq!(bits(&back.image_to_probe), bits(&rec.image_to_probe));
    assert!(back.probe_from_image[1][3].is_sign_negative());
    assert!(back.sd_rotation_deg[2].is_sign_negative());
    let again = d.join("again.json");
    write_us_calibration(&again, &back, false).unwrap();
    assert_eq!(
        std::fs::read(&path).unwrap(),
        std::fs::read(&again).unwrap()
    );
    // The names the CLI's readers (and its tests) use.
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    assert_eq!(v["format"], "lusar-us-calibration");
    assert_eq!(v["version"], 1);
    assert_eq!(v["scale_model"], "anisotropic");
    assert_eq!(v["objective"], "in-plane");
    assert_eq!(v["calibration_frames"]["used"], 28);
    assert_eq!(v["validation_frames"]["skipped"][1][0], 1);
    assert_eq!(v["validation_error"]["trimmed_mean_95_mm"], 0.1 + 0.2);
    assert_eq!(v["probe_from_image"][0][3], AWKWARD[0]);
    // Accessors.
    let c = back.calibration().unwrap();
    assert_eq!(c.probe_from_image.translation.vector.z, AWKWARD[5]);
    assert_eq!(c.spacing_mm, rec.spacing_mm_per_px);
    assert_eq!(back.covariance_matrix()[(3, 6)], rec.covariance[3][6]);
    // Never overwritten without asking.
    assert!(matches!(
        write_us_calibration(&path, &rec, false),
        Err(UltrasoundError::Exists { .. })
    ));
}

fn read_edited(edit: impl FnOnce(&mut serde_json::Value)) -> String {
    let mut v: serde_json::Value =
        serde_json::from_str(&record().to_json_string().unwrap()).unwrap();
    edit(&mut v);
    let text = serde_json::to_string(&v).unwrap();
    err_text(&UsCalibrationRecord::from_json_str(&text, Path::new("uscal.json")).unwrap_err())
}

#[test]
fn reader_refuses_bad_records_naming_the_file() {
    let good = record().to_json_string().unwrap();
    assert!(UsCalibrationRecord::from_json_str(&good, "uscal.json").is_ok());
    let e = read_edited(|v| v["version"] = 2.into());
    assert!(e.contains("uscal.json") && e.contains("version 2"), "{e}");
    let e = read_edited(|v| v["format"] = "lusar-tracked-sequence".into());
    assert!(e.contains("lusar-tracked-sequence"), "{e}");
    let e = err_text(
        &UsCalibrationRecord::from_json_str(&good[..good.len() * 2 / 3], "uscal.json").unwrap_err(),
    );
    assert!(e.contains("uscal.json") && e.contains("line"), "{e}");
    let e = read_edited(|v| v["probe_from_image"][0][1] = 0.9.into());
    assert!(
        e.contains("probe_from_image is not a rigid transform"),
        "{e}"
    );
    let e = read_edited(|v| v["probe_from_image"][3][3] = 2.0.into());
    assert!(e.contains("last row"), "{e}");
    let e = read_edited(|v| v["image_to_probe"][1][0] = 0.5.into());
    assert!(e.contains("image_to_probe[1][0]"), "{e}");
    let e = read_edited(|v| v["spacing_mm_per_px"][1] = (-0.1).into());
    assert!(e.contains("spacing"), "{e}");
    let e = read_edited(|v| v["covariance"][2][5] = 7.0.into());
    assert!(e.contains("not symmetric"), "{e}");
    let e = read_edited(|v| v["calibration_frames"]["used"] = 29.into());
    assert!(e.contains("calibration_frames"), "{e}");
    let e = read_edited(|v| v["validation_frames"]["skipped"][0][0] = 5.into());
    assert!(e.contains("frame 5 is listed twice"), "{e}");
    let e = read_edited(|v| v["outliers_rejected"] = 3.into());
    assert!(e.contains("outliers_rejected"), "{e}");
    let e = read_edited(|v| v["scale_model"] = "elastic".into());
    assert!(e.contains("elastic"), "{e}");
    let e = read_edited(|v| v["calibration_error"]["max_mm"] = (-1.0).into());
    assert!(e.contains("calibration_error"), "{e}");
}

#[test]
fn writer_refuses_non_finite_values() {
    let d = lusar_testdata::scratch("us-record-nan");
    let mut rec = record();
    rec.reproducibility_mm = Some([0.0, f64::NAN, 0.0, 0.0, 0.0]);
    let p = d.join("nan.json");
    let e = err_text(&write_us_calibration(&p, &rec, false).unwrap_err());
    assert!(e.contains("reproducibility_mm"), "{e}");
    assert!(!p.exists(), "nothing is written");
    let mut rec = record();
    rec.covariance[7][7] = f64::INFINITY;
    assert!(rec.to_json_string().is_err());
}
