//! The record files of lusar-tracking (tracked pose sequence, phantom registration): bit-exact round trips with
//! awkward numbers, and the reader's refusals, each naming the file and (for sequences) the frame.

use std::path::Path;

use lusar_geometry::transform::to_row_major;
use lusar_tracking::{
    FiducialRecord, FrameStatus, PhantomRegistration, PoseMethod, RegistrationMethod,
    RegistrationStatus, SigmaSource, TrackedFrame, TrackedSequence, TrackingError,
    read_phantom_registration, read_tracked_sequence, write_phantom_registration,
    write_tracked_sequence,
};
use nalgebra::{Isometry3, Vector3};

/// Numbers whose text is easy to get wrong: a sum that is not 0.3, a subnormal-adjacent tiny value, a negative
/// zero, 17 significant digits, the next double after 1.
const AWKWARD: [f64; 6] = [
    0.1 + 0.2,
    1e-300,
    -0.0,
    0.123_456_789_012_345_67,
    1.000_000_000_000_000_2,
    123.456_789_012_345_68,
];

/// A rigid matrix whose rotation has full 17-digit elements and whose translation holds awkward numbers.
fn awkward_pose(k: usize) -> [[f64; 4]; 4] {
    let iso = Isometry3::new(
        Vector3::zeros(),
        Vector3::new(0.3 + 0.01 * k as f64, -0.7, 0.1 + 0.2),
    );
    let mut m = to_row_major(&iso);
    m[0][3] = AWKWARD[k % 6];
    m[1][3] = AWKWARD[(k + 1) % 6];
    m[2][3] = AWKWARD[(k + 2) % 6] + 100.0;
    m
}

/// A symmetric covariance built of awkward numbers (positive diagonal).
fn awkward_covariance() -> [[f64; 6]; 6] {
    let mut c = [[0.0; 6]; 6];
    for (r, row) in c.iter_mut().enumerate() {
        for (k, v) in row.iter_mut().enumerate() {
            *v = if r == k {
                AWKWARD[r].abs() + 1e-6
            } else {
                AWKWARD[(r + k) % 6] * 1e-3
            };
        }
    }
    c
}

fn tracked(frame: usize) -> TrackedFrame {
    TrackedFrame {
        frame,
        left: format!("left_{frame:02}.png"),
        right: format!("right \"{frame}\" é.png"),
        status: FrameStatus::Tracked,
        reason: None,
        camera_from_probe: Some(awkward_pose(frame)),
        covariance: Some(awkward_covariance()),
        sigma_px: Some(0.1 + 0.2),
        sigma_source: Some(if frame.is_multiple_of(2) {
            SigmaSource::Known
        } else {
            SigmaSource::Estimated
        }),
        fre_mm: Some(1e-300),
        reprojection_rms_px: Some(0.123_456_789_012_345_67),
        points_used: 24,
        points_detected: 26,
        roi_searches: 4,
        roi_hits: 3,
        roi_vetoes: 1,
        full_searches: 2,
        symmetric_dropped: 0,
        focus: None,
    }
}

fn not_tracked(frame: usize) -> TrackedFrame {
    TrackedFrame {
        frame,
        left: format!("left_{frame:02}.png"),
        right: format!("right_{frame:02}.png"),
        status: FrameStatus::NotTracked,
        reason: Some("3 stereo points, need at least 4".into()),
        camera_from_probe: None,
        covariance: None,
        sigma_px: None,
        sigma_source: None,
        fre_mm: None,
        reprojection_rms_px: None,
        points_used: 0,
        points_detected: 3,
        roi_searches: 0,
        roi_hits: 0,
        roi_vetoes: 0,
        full_searches: 4,
        symmetric_dropped: 1,
        focus: None,
    }
}

fn sequence() -> TrackedSequence {
    TrackedSequence::new(
        "rig.json",
        "probe.toml",
        PoseMethod::TriangulateRegister,
        vec![tracked(0), not_tracked(1), tracked(2), tracked(3)],
    )
}

fn phantom() -> PhantomRegistration {
    let mut cov = awkward_covariance();
    cov[5][5] = 1.000_000_000_000_000_2;
    PhantomRegistration {
        rig: "rig.yaml".into(),
        fiducial_model: "fiducials.toml".into(),
        method: RegistrationMethod::Automatic,
        status: RegistrationStatus::Registered,
        reason: None,
        camera_from_phantom: Some(awkward_pose(4)),
        covariance: Some(cov),
        sigma_px: 0.1 + 0.2,
        fre_mm: Some(0.123_456_789_012_345_67),
        fiducials: (0..4)
            .map(|i| FiducialRecord {
                name: format!("F{}", i + 1),
                model_mm: [AWKWARD[i], -0.0, 80.0],
                triangulated_mm: [AWKWARD[i + 1], 1e-300, 150.000_000_000_000_03],
                left: [0.1 + 0.2, 485.999_999_999_999_94],
                right: [-0.0, AWKWARD[i + 2]],
                residual_mm: AWKWARD[i].abs(),
            })
            .collect(),
    }
}

fn bits(m: &[[f64; 4]; 4]) -> Vec<u64> {
    m.iter().flatten().map(|v| v.to_bits()).collect()
}

fn err_text(e: &TrackingError) -> String {
    // The one-line message a user sees: the error and its causes.
    let mut s = e.to_string();
    let mut cause = std::error::Error::source(e);
    while let Some(c) = cause {
        s += &format!(": {c}");
        cause = c.source();
    }
    s
}

#[test]
fn tracked_sequence_round_trips_bit_for_bit() {
    let d = lusar_testdata::scratch("tracked-seq");
    let rec = sequence();
    let path = d.join("t.json");
    write_tracked_sequence(&path, &rec, false).unwrap();
    let back = read_tracked_sequence(&path).unwrap();
    assert_eq!(back, rec);
    for (a, b) in rec.frames.iter().zip(&back.frames) {
        if let (Some(x), Some(y)) = (&a.camera_from_probe, &b.camera_from_probe) {
            assert_eq!(bits(x), bits(y), "frame {}: matrix bits", a.frame);
        }
    }
    // -0.0 keeps its sign (PartialEq alone would not see it).
    assert!(back.frames[2].camera_from_probe.unwrap()[0][3].is_sign_negative());
    assert_eq!(back.frames[0].fre_mm, Some(1e-300));
    assert_eq!(back.frames[0].sigma_px, Some(0.30000000000000004));
    // write -> read -> write: the same bytes.
    let again = d.join("again.json");
    write_tracked_sequence(&again, &back, false).unwrap();
    assert_eq!(
        std::fs::read(&path).unwrap(),
        std::fs::read(&again).unwrap()
    );
    // What the file says, for other readers.
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    assert_eq!(v["format"], "lusar-tracked-sequence");
    assert_eq!(v["version"], 1);
    assert_eq!(v["frames_tracked"], 3);
    assert_eq!(v["method"], "paper");
    assert_eq!(v["frames"][1]["status"], "not tracked");
    assert_eq!(v["frames"][1]["camera_from_probe"], serde_json::Value::Null);
    assert_eq!(v["frames"][1]["sigma_source"], serde_json::Value::Null);
    assert_eq!(v["frames"][2]["sigma_source"], "known");
    assert_eq!(v["frames"][3]["sigma_source"], "estimated");
    // Row-major: element [0][3] of the file is the x translation.
    assert_eq!(
        v["frames"][0]["camera_from_probe"][0][3].as_f64(),
        Some(AWKWARD[0])
    );
    // The accessors give nalgebra types.
    let iso = back.frames[0]
        .camera_from_probe_isometry()
        .unwrap()
        .unwrap();
    assert_eq!(iso.translation.vector.x, AWKWARD[0]);
    assert!(
        back.frames[1]
            .camera_from_probe_isometry()
            .unwrap()
            .is_none()
    );
    let c = back.frames[0].covariance_matrix().unwrap();
    assert_eq!(c[(2, 3)], awkward_covariance()[2][3]);
    assert_eq!(back.camera_from_probe_rows()[1], None);
    // Never overwritten without asking.
    assert!(matches!(
        write_tracked_sequence(&path, &rec, false),
        Err(TrackingError::Exists { .. })
    ));
    write_tracked_sequence(&path, &rec, true).unwrap();
}

#[test]
fn phantom_registration_round_trips_bit_for_bit() {
    let d = lusar_testdata::scratch("phantom-rec");
    let rec = phantom();
    let path = d.join("p.json");
    write_phantom_registration(&path, &rec, false).unwrap();
    let back = read_phantom_registration(&path).unwrap();
    assert_eq!(back, rec);
    assert_eq!(
        bits(&rec.camera_from_phantom.unwrap()),
        bits(&back.camera_from_phantom.unwrap())
    );
    assert!(back.fiducials[0].model_mm[1].is_sign_negative());
    assert!(back.fiducials[1].right[0].is_sign_negative());
    let again = d.join("again.json");
    write_phantom_registration(&again, &back, false).unwrap();
    assert_eq!(
        std::fs::read(&path).unwrap(),
        std::fs::read(&again).unwrap()
    );
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    assert_eq!(v["format"], "lusar-phantom-registration");
    assert_eq!(v["status"], "registered");
    assert_eq!(v["method"], "automatic");
    assert_eq!(v["fiducials"][2]["name"], "F3");
    let iso = back.camera_from_phantom_isometry().unwrap().unwrap();
    assert_eq!(iso.translation.vector.y, AWKWARD[5]);
    // A failed registration is a record too.
    let failed = PhantomRegistration {
        status: RegistrationStatus::NotRegistered,
        reason: Some("ambiguous fiducial match".into()),
        camera_from_phantom: None,
        covariance: None,
        fre_mm: None,
        fiducials: vec![],
        method: RegistrationMethod::Picked,
        ..phantom()
    };
    let text = failed.to_json_string().unwrap();
    assert_eq!(
        PhantomRegistration::from_json_str(&text, "f.json").unwrap(),
        failed
    );
}

/// Reads `text` as a tracked sequence named `t.json` and gives the error's full text.
fn sequence_error(text: &str) -> String {
    err_text(&TrackedSequence::from_json_str(text, Path::new("t.json")).unwrap_err())
}

/// The JSON of the test sequence with `edit` applied to its value.
fn edited(edit: impl FnOnce(&mut serde_json::Value)) -> String {
    let mut v: serde_json::Value =
        serde_json::from_str(&sequence().to_json_string().unwrap()).unwrap();
    edit(&mut v);
    serde_json::to_string(&v).unwrap()
}

#[test]
fn tracked_sequence_reader_refuses_bad_files_naming_file_and_frame() {
    let good = sequence().to_json_string().unwrap();
    assert!(TrackedSequence::from_json_str(&good, "t.json").is_ok());

    let e = sequence_error(&edited(|v| v["version"] = 2.into()));
    assert!(e.contains("t.json") && e.contains("version 2"), "{e}");
    let e = sequence_error(&edited(|v| v["format"] = "lusar-rig".into()));
    assert!(e.contains("lusar-rig"), "{e}");

    // Truncated: serde_json's line and column behind the file name.
    let e = sequence_error(&good[..good.len() / 2]);
    assert!(e.contains("t.json") && e.contains("line"), "{e}");

    // A scaled rotation: frame 2, not rigid, with the geometric cause.
    let e = sequence_error(&edited(|v| {
        let x = v["frames"][2]["camera_from_probe"][0][0].as_f64().unwrap();
        v["frames"][2]["camera_from_probe"][0][0] = (x * 1.01).into();
    }));
    assert!(
        e.contains("t.json: frame 2") && e.contains("not a rigid transform"),
        "{e}"
    );
    // A last row that is not 0 0 0 1.
    let e = sequence_error(&edited(|v| {
        v["frames"][3]["camera_from_probe"][3][0] = 1e-12.into()
    }));
    assert!(e.contains("frame 3") && e.contains("last row"), "{e}");
    // An asymmetric covariance.
    let e = sequence_error(&edited(|v| v["frames"][0]["covariance"][1][4] = 0.5.into()));
    assert!(e.contains("frame 0") && e.contains("not symmetric"), "{e}");
    // A tracked frame without its pose, a not-tracked one without a reason.
    let e = sequence_error(&edited(|v| {
        v["frames"][2]["camera_from_probe"] = serde_json::Value::Null
    }));
    assert!(
        e.contains("frame 2") && e.contains("camera_from_probe is null"),
        "{e}"
    );
    let e = sequence_error(&edited(|v| {
        v["frames"][1]["reason"] = serde_json::Value::Null
    }));
    assert!(e.contains("frame 1") && e.contains("no reason"), "{e}");
    // Frames out of order, a wrong count, an unknown method or sigma source.
    let e = sequence_error(&edited(|v| v["frames"][1]["frame"] = 7.into()));
    assert!(e.contains("frame 1") && e.contains("in order"), "{e}");
    let e = sequence_error(&edited(|v| v["frames_tracked"] = 4.into()));
    assert!(e.contains("frames_tracked"), "{e}");
    let e = sequence_error(&edited(|v| v["method"] = "magic".into()));
    assert!(e.contains("magic"), "{e}");
    let e = sequence_error(&edited(|v| {
        v["frames"][0]["sigma_source"] = "guessed".into()
    }));
    assert!(e.contains("guessed"), "{e}");

    // The reader of a file names it; a missing file is an I/O error naming it.
    let d = lusar_testdata::scratch("tracked-bad");
    let p = d.join("broken.json");
    std::fs::write(&p, &good[..10]).unwrap();
    let e = err_text(&read_tracked_sequence(&p).unwrap_err());
    assert!(e.contains("broken.json"), "{e}");
    let e = err_text(&read_tracked_sequence(d.join("absent.json")).unwrap_err());
    assert!(e.contains("absent.json"), "{e}");
}

#[test]
fn writers_refuse_records_that_would_not_read_back() {
    let d = lusar_testdata::scratch("tracked-nan");
    // NaN has no JSON text (serde_json would write null): refused, and nothing is written.
    let mut rec = sequence();
    rec.frames[2].reprojection_rms_px = Some(f64::NAN);
    let p = d.join("nan.json");
    let e = err_text(&write_tracked_sequence(&p, &rec, false).unwrap_err());
    assert!(
        e.contains("frame 2") && e.contains("reprojection_rms_px"),
        "{e}"
    );
    assert!(!p.exists());
    let mut rec = sequence();
    rec.frames[0].covariance.as_mut().unwrap()[0][0] = f64::INFINITY;
    assert!(rec.to_json_string().is_err());
    let mut ph = phantom();
    ph.fiducials[1].triangulated_mm[2] = f64::NAN;
    let e = err_text(&write_phantom_registration(d.join("p.json"), &ph, false).unwrap_err());
    assert!(e.contains("F2") && e.contains("triangulated_mm"), "{e}");
}

#[test]
fn phantom_reader_refuses_bad_files() {
    let good = phantom().to_json_string().unwrap();
    let edit = |f: &dyn Fn(&mut serde_json::Value)| {
        let mut v: serde_json::Value = serde_json::from_str(&good).unwrap();
        f(&mut v);
        let text = serde_json::to_string(&v).unwrap();
        err_text(&PhantomRegistration::from_json_str(&text, "p.json").unwrap_err())
    };
    let e = edit(&|v| v["version"] = 9.into());
    assert!(e.contains("p.json") && e.contains("version 9"), "{e}");
    let e = edit(&|v| v["camera_from_phantom"][1][1] = 2.0.into());
    assert!(e.contains("camera_from_phantom is not a rigid"), "{e}");
    let e = edit(&|v| v["status"] = "not registered".into());
    assert!(e.contains("not registered but camera_from_phantom"), "{e}");
    let e = edit(&|v| v["fiducials"][3]["name"] = "F1".into());
    assert!(e.contains("listed twice"), "{e}");
    let e = edit(&|v| v["method"] = "guessed".into());
    assert!(e.contains("p.json") && e.contains("guessed"), "{e}");
    let e = err_text(
        &PhantomRegistration::from_json_str(&good[..good.len() - 9], "p.json").unwrap_err(),
    );
    assert!(e.contains("p.json") && e.contains("EOF"), "{e}");
}
