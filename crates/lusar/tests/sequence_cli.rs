//! `lusar sequence merge`: tracked poses into a PLUS sequence; exit codes, one-line errors, no clobbering.

use std::path::{Path, PathBuf};
use std::process::Output;

use lusar_geometry::transform::to_row_major;
use lusar_tracking::{
    FiducialRecord, FrameStatus, PhantomRegistration, PoseMethod, RegistrationMethod,
    RegistrationStatus, SigmaSource, TrackedFrame, TrackedSequence, write_phantom_registration,
    write_tracked_sequence,
};
use lusar_ultrasound::{
    FrameFields, FrameTransform, HomogeneousMatrix, PixelType, Sequence, TransformStatus,
    WriteOptions, read_sequence, write_sequence,
};
use nalgebra::{Isometry3, Vector3};

mod common;
use common::{lusar, s, stderr};

fn assert_one_line_error(o: &Output, code: i32, needles: &[&str]) {
    assert_eq!(o.status.code(), Some(code), "stderr: {}", stderr(o));
    let e = stderr(o);
    assert_eq!(e.trim_end().lines().count(), 1, "one line: {e:?}");
    for n in needles {
        assert!(e.contains(n), "{e:?} should mention {n:?}");
    }
}

fn pose(x: f64) -> [[f64; 4]; 4] {
    to_row_major(&Isometry3::new(
        Vector3::new(x, -3.0, 120.0),
        Vector3::new(0.2, -0.1, 0.3),
    ))
}

fn frame(i: usize, tracked: bool) -> TrackedFrame {
    TrackedFrame {
        frame: i,
        left: format!("left_{i:02}.png"),
        right: format!("right_{i:02}.png"),
        status: if tracked {
            FrameStatus::Tracked
        } else {
            FrameStatus::NotTracked
        },
        reason: (!tracked).then(|| "no marker point found".to_string()),
        camera_from_probe: tracked.then(|| pose(i as f64)),
        covariance: tracked.then_some([[0.0; 6]; 6]),
        sigma_px: tracked.then_some(0.1),
        sigma_source: tracked.then_some(SigmaSource::Known),
        fre_mm: None,
        reprojection_rms_px: tracked.then_some(0.05),
        points_used: if tracked { 20 } else { 0 },
        points_detected: 20,
        roi_searches: 0,
        roi_hits: 0,
        roi_vetoes: 0,
        full_searches: 2,
        symmetric_dropped: 0,
        focus: None,
    }
}

fn phantom(registered: bool) -> PhantomRegistration {
    PhantomRegistration {
        rig: "rig.json".into(),
        fiducial_model: "fiducials.toml".into(),
        method: RegistrationMethod::Picked,
        status: if registered {
            RegistrationStatus::Registered
        } else {
            RegistrationStatus::NotRegistered
        },
        reason: (!registered).then(|| "2 triangulated fiducials, need at least 3".to_string()),
        camera_from_phantom: registered.then(|| pose(-40.0)),
        covariance: registered.then_some([[0.0; 6]; 6]),
        sigma_px: 0.3,
        fre_mm: registered.then_some(0.1),
        fiducials: if registered {
            vec![FiducialRecord {
                name: "F1".into(),
                model_mm: [0.0; 3],
                triangulated_mm: [1.0, 2.0, 150.0],
                left: [100.0, 200.0],
                right: [90.0, 200.0],
                residual_mm: 0.1,
            }]
        } else {
            vec![]
        },
    }
}

/// A 3-frame sequence as an external tracker would have written it, plus the tracking records.
fn setup(d: &Path) -> (PathBuf, PathBuf, PathBuf) {
    let mut seq = Sequence::new(4, 3, PixelType::U8);
    for i in 0..3 {
        let mut f = FrameFields {
            timestamp: Some(0.1 * i as f64),
            ..Default::default()
        };
        for name in ["ProbeToTracker", "ReferenceToTracker", "StylusToTracker"] {
            f.transforms.insert(
                name.into(),
                FrameTransform {
                    matrix: HomogeneousMatrix::IDENTITY,
                    status: TransformStatus::Ok,
                },
            );
        }
        seq.push_frame(&[10 * i as u8; 12], f).unwrap();
    }
    let us = d.join("us.mha");
    write_sequence(&us, &seq, &WriteOptions::default()).unwrap();
    let track = d.join("track.json");
    write_tracked_sequence(
        &track,
        &TrackedSequence::new(
            "rig.json",
            "probe.toml",
            PoseMethod::StereoReprojection,
            vec![frame(0, true), frame(1, false), frame(2, true)],
        ),
        false,
    )
    .unwrap();
    let ph = d.join("phantom.json");
    write_phantom_registration(&ph, &phantom(true), false).unwrap();
    (us, track, ph)
}

#[test]
fn merge_writes_tracked_poses_and_invalid_frames() {
    let d = lusar_testdata::scratch("merge-cli");
    let (us, track, ph) = setup(&d);
    let out = d.join("merged.mha");
    let args = [
        "sequence",
        "merge",
        "--sequence",
        s(&us),
        "--track",
        s(&track),
        "--phantom",
        s(&ph),
        "-o",
        s(&out),
    ];
    let o = lusar(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("3 frames: 2 tracked"));
    let m = read_sequence(&out).unwrap();
    assert_eq!(m.frame_count(), 3);
    for f in m.frames() {
        assert_eq!(f.image, &[10 * f.index as u8; 12]);
        let p = &f.fields.transforms["ProbeToTracker"];
        if f.index == 1 {
            assert_eq!(p.status, TransformStatus::NotOk("INVALID".into()));
            assert_eq!(p.matrix, HomogeneousMatrix::IDENTITY);
        } else {
            assert_eq!(p.status, TransformStatus::Ok);
            assert_eq!(p.matrix.rows, pose(f.index as f64), "bit for bit");
        }
        assert_eq!(
            f.fields.transforms["ReferenceToTracker"].matrix.rows,
            pose(-40.0)
        );
        // Other transforms are kept as they were.
        assert_eq!(
            f.fields.transforms["StylusToTracker"].matrix,
            HomogeneousMatrix::IDENTITY
        );
    }
    // Never overwritten without --force.
    assert_one_line_error(&lusar(&args), 2, &["merged.mha", "--force"]);
    let mut forced = args.to_vec();
    forced.push("--force");
    assert_eq!(lusar(&forced).status.code(), Some(0));
}

#[test]
fn merge_bad_input_is_one_line_and_writes_nothing() {
    let d = lusar_testdata::scratch("merge-cli-bad");
    let (us, track, ph) = setup(&d);
    let out = d.join("merged.mha");
    let run = |seq: &Path, track: &Path, ph: &Path, out: &Path| {
        lusar(&[
            "sequence",
            "merge",
            "--sequence",
            s(seq),
            "--track",
            s(track),
            "--phantom",
            s(ph),
            "-o",
            s(out),
        ])
    };
    // Frame counts that differ.
    let short = d.join("short.json");
    write_tracked_sequence(
        &short,
        &TrackedSequence::new(
            "rig.json",
            "probe.toml",
            PoseMethod::StereoReprojection,
            vec![frame(0, true), frame(1, true)],
        ),
        false,
    )
    .unwrap();
    assert_one_line_error(
        &run(&us, &short, &ph, &out),
        2,
        &["short.json", "3 frames", "has 2"],
    );
    // A tracking file of another version, a truncated one, a missing one.
    let text = std::fs::read_to_string(&track).unwrap();
    let v2 = d.join("v2.json");
    std::fs::write(&v2, text.replace("\"version\": 1", "\"version\": 2")).unwrap();
    assert_one_line_error(&run(&us, &v2, &ph, &out), 2, &["v2.json", "version 2"]);
    let cut = d.join("cut.json");
    std::fs::write(&cut, &text[..text.len() / 2]).unwrap();
    assert_one_line_error(&run(&us, &cut, &ph, &out), 2, &["cut.json", "line"]);
    assert_one_line_error(
        &run(&us, &d.join("absent.json"), &ph, &out),
        2,
        &["absent.json"],
    );
    // The phantom record given as the tracking file: another format.
    assert_one_line_error(
        &run(&us, &ph, &ph, &out),
        2,
        &["phantom.json", "lusar-phantom-registration"],
    );
    // A phantom that was not registered: the job cannot be done.
    let failed = d.join("failed.json");
    write_phantom_registration(&failed, &phantom(false), false).unwrap();
    assert_one_line_error(
        &run(&us, &track, &failed, &out),
        1,
        &["failed.json", "not registered"],
    );
    // An output that is not a sequence file.
    assert_one_line_error(
        &run(&us, &track, &ph, &d.join("merged.txt")),
        2,
        &["merged.txt", ".mha"],
    );
    assert!(!out.exists(), "nothing written by a failed merge");
    let o = lusar(&["sequence", "merge", "--help"]);
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("INVALID"));
}
