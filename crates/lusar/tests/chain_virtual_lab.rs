//! The chain the paper's experiment stands on, run on the virtual lab through the CLI, from tracked (never true)
//! poses: `lusar simulate` (calibration parts) → `lusar track phantom` (the rendered fiducials, detected as blobs)
//! → `lusar track` (the probe's strips in every stereo frame) → `lusar sequence merge` (the lab's ultrasound frames
//! with the tracked poses) → `lusar calibrate ultrasound`, whose record's `probe_from_image` is compared with the
//! lab's truth; then `lusar track` and `lusar reconstruct` on the reconstruction part, through that calibration,
//! put the pinhead where the lab has it. A second rendering of the calibration part (another seed: other probe poses, another phantom
//! placement) goes through the same chain and is the validation sequence. The camera calibration is the lab's true
//! rig (written as a `lusar-rig` file from `truth.json`): the chain under test starts at the tracker.
//!
//! The calibration minimises the in-plane error of every echo (`--objective in-plane`): with the default PRE3D
//! objective (the middle-wire points only, three per frame near the image's centre line) the rotation is poorly
//! determined, and even the lab's true poses give 1.8° on the wide rig's part (seed 1). Run with `--nocapture` for
//! the figures, with the true-pose calibration beside them.

use std::path::{Path, PathBuf};

use lusar_camera::{CalibratedRig, CameraModel, Distortion, StereoRig};
use lusar_geometry::transform::{difference, from_row_major};
use lusar_sim::truth::{CameraTruth, PartTruth};
use lusar_tracking::{
    FrameStatus, PhantomRegistration, PoseMethod, RegistrationMethod, RegistrationStatus,
    TrackedFrame, TrackedSequence, read_phantom_registration, read_tracked_sequence,
    write_phantom_registration, write_tracked_sequence,
};
use lusar_ultrasound::point_target::read_reconstruction;
use lusar_ultrasound::{read_sequence, read_us_calibration};

mod common;
use common::{lusar, s};

/// The seed of the calibration sequences.
const CALIBRATION_SEED: &str = "1";
/// The seed of the validation sequences (other poses, another phantom placement).
const VALIDATION_SEED: &str = "2";
/// Frames of the validation sequences (a subset of the part's 30 keeps the test quick).
const VALIDATION_FRAMES: &str = "15";
/// Elevation standard deviation (mm) given to `lusar reconstruct`: the lab slides each reconstruction pose to within
/// ±0.2 mm of the pinhead (uniform), whose sd is 0.2/√3.
const PINHEAD_ELEVATION_SD_MM: &str = "0.115";
/// Largest accuracy (|mean − truth|, mm) of the pinhead through the chain's tracked calibration. Measured (seed 1):
/// 0.189 mm narrow-100, 0.092 mm wide; the floor from segmentation alone is 0.1 mm (`point_target`'s lab test).
/// Without the front-surface correction the mean sits ~1.1 mm (one radius) shallow, beyond this bound.
const PINHEAD_MAX_ACCURACY_MM: f64 = 0.4;
/// Largest distance (mm) of any one estimate from the truth (measured RMS 0.22 mm narrow, 0.14 mm wide).
const PINHEAD_MAX_DISTANCE_MM: f64 = 0.8;
/// Share of the overlay's views whose pinhead lies inside its 95 % ring around the true projection (issue 16's
/// must-show: at least 95 % of frames).
const RING_MIN_SHARE: f64 = 0.95;
/// The calibration's objective (see the module documentation).
const OBJECTIVE: &str = "in-plane";

/// Largest error of `probe_from_image` on the wide rig: the figure (0.5 mm, 0.5°).
const WIDE_MAX_TRANSLATION_MM: f64 = 0.5;
/// See [`WIDE_MAX_TRANSLATION_MM`].
const WIDE_MAX_ROTATION_DEG: f64 = 0.5;
/// Largest error on the narrow rig (5 mm baseline, so its depth error is ~15x the wide rig's, in the phantom
/// registration and every probe pose alike). Measured with seed 1: see the test's output and the closing note of
/// the branch; the bound keeps a margin above the measurement.
const NARROW_MAX_TRANSLATION_MM: f64 = 0.5;
/// See [`NARROW_MAX_TRANSLATION_MM`].
const NARROW_MAX_ROTATION_DEG: f64 = 0.5;

fn run_ok(args: &[&str]) -> String {
    let o = lusar(args);
    assert!(
        o.status.success(),
        "lusar {}: exit {:?}: {}",
        args.first().unwrap_or(&""),
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).to_string()
}

fn camera(c: &CameraTruth) -> CameraModel {
    let k = c.intrinsics;
    CameraModel::new(
        c.width,
        c.height,
        k[0],
        k[1],
        k[2],
        k[3],
        k[4],
        Distortion::from_array([k[5], k[6], k[7], k[8], k[9]]),
    )
    .unwrap()
}

/// The lab's rig, as a user would have it from a stereo calibration: a `lusar-rig` file.
fn write_rig(truth: &PartTruth, path: &Path) {
    let rig = StereoRig::new(
        camera(&truth.left_camera),
        camera(&truth.right_camera),
        from_row_major(&truth.right_from_left).unwrap(),
    )
    .unwrap();
    CalibratedRig::from_stereo_rig(&rig)
        .write_json(path, false)
        .unwrap();
}

/// The lab's calibration parts (narrow-100 and wide) of `seed`, rendered once per test process and seed.
fn lab(seed: &str) -> &'static Path {
    static LABS: std::sync::OnceLock<[PathBuf; 2]> = std::sync::OnceLock::new();
    let labs = LABS.get_or_init(|| {
        let root = lusar_testdata::scratch("chain-lab");
        [
            (CALIBRATION_SEED, None),
            (VALIDATION_SEED, Some(VALIDATION_FRAMES)),
        ]
        .map(|(seed, frames)| {
            let d = root.join(format!("lab-{seed}"));
            let mut args = vec![
                "simulate",
                "paper",
                "--out",
                s(&d),
                "--seed",
                seed,
                "--only",
                "calibration",
            ];
            match frames {
                Some(n) => args.extend(["--max-frames", n]),
                // The calibration seed's lab also holds the pinhead's reconstruction part.
                None => args.extend(["--only", "reconstruction"]),
            }
            run_ok(&args);
            d
        })
    });
    if seed == CALIBRATION_SEED {
        &labs[0]
    } else {
        &labs[1]
    }
}

/// The images of a part, in frame order.
fn images(part: &Path, truth: &PartTruth) -> (Vec<String>, Vec<String>) {
    truth
        .frames
        .iter()
        .map(|f| {
            (
                s(&part.join(&f.left_image)).to_string(),
                s(&part.join(&f.right_image)).to_string(),
            )
        })
        .unzip()
}

/// What tracking gave on one part.
#[allow(dead_code)] // the figures are read through `Debug`, printed with --nocapture
#[derive(Debug)]
struct Tracking {
    /// The merged sequence.
    merged: PathBuf,
    /// The tracked pose sequence.
    track: PathBuf,
    frames: usize,
    tracked: usize,
    /// Frames not tracked (they must be skipped as INVALID).
    untracked: Vec<usize>,
    phantom_translation_mm: f64,
    phantom_rotation_deg: f64,
    phantom_fre_mm: f64,
}

/// `lusar track phantom`, `lusar track` and `lusar sequence merge` on the calibration part of `rig` in `lab`.
fn track_part(lab: &Path, rig_name: &str, work: &Path) -> Tracking {
    track_kind(lab, rig_name, "calibration", work)
}

/// As [`track_part`] for any part (`calibration`, `reconstruction`).
fn track_kind(lab: &Path, rig_name: &str, kind: &str, work: &Path) -> Tracking {
    let part = lab.join(rig_name).join(kind);
    let truth = PartTruth::read(&part.join("truth.json")).unwrap();
    let rig = work.join("rig.json");
    write_rig(&truth, &rig);

    // The phantom, from its rendered fiducials in the first stereo frame (it does not move during the part).
    let phantom = work.join("phantom.json");
    run_ok(&[
        "track",
        "phantom",
        "--rig",
        s(&rig),
        "--fiducials",
        s(&lab.join("fiducials.toml")),
        "--left",
        s(&part.join(&truth.frames[0].left_image)),
        "--right",
        s(&part.join(&truth.frames[0].right_image)),
        "-o",
        s(&phantom),
    ]);
    let registration = read_phantom_registration(&phantom).unwrap();
    assert_eq!(registration.method, RegistrationMethod::Automatic);
    let camera_from_phantom = registration
        .camera_from_phantom_isometry()
        .unwrap()
        .unwrap();
    let (pr, pt) = difference(
        &camera_from_phantom,
        &from_row_major(&truth.camera_from_phantom.unwrap()).unwrap(),
    );

    // The probe in every stereo frame.
    let track = work.join("track.json");
    let (lefts, rights) = images(&part, &truth);
    let marker = lab.join("probe.toml");
    let mut args = vec!["track", "--rig", s(&rig), "--marker", s(&marker), "--left"];
    args.extend(lefts.iter().map(String::as_str));
    args.push("--right");
    args.extend(rights.iter().map(String::as_str));
    args.extend(["-o", s(&track)]);
    run_ok(&args);
    let tracked = read_tracked_sequence(&track).unwrap();
    assert_eq!(tracked.frames.len(), truth.frames.len());
    let n_tracked = tracked.frames_tracked();

    // The lab's ultrasound frames with the tracked poses.
    let merged = work.join("merged.mha");
    let us = part.join("us.mha");
    let say = run_ok(&[
        "sequence",
        "merge",
        "--sequence",
        s(&us),
        "--track",
        s(&track),
        "--phantom",
        s(&phantom),
        "-o",
        s(&merged),
    ]);
    assert!(say.contains(&format!("{n_tracked} tracked")), "{say}");
    // The merged file carries the tracked poses, not the lab's true ones, and marks the others INVALID.
    let original = read_sequence(&us).unwrap();
    let merged_seq = read_sequence(&merged).unwrap();
    assert_eq!(merged_seq.frame_count(), original.frame_count());
    for ((f, o), t) in merged_seq
        .frames()
        .zip(original.frames())
        .zip(&tracked.frames)
    {
        assert_eq!(f.image, o.image, "frame {}: the image is kept", f.index);
        let probe = &f.fields.transforms["ProbeToTracker"];
        match t.camera_from_probe {
            Some(rows) => {
                assert_eq!(probe.matrix.rows, rows, "frame {}", f.index);
                assert_ne!(
                    probe.matrix, o.fields.transforms["ProbeToTracker"].matrix,
                    "frame {}: a tracked pose is never exactly the truth",
                    f.index
                );
            }
            None => assert_eq!(probe.status.as_word(), Some("INVALID"), "frame {}", f.index),
        }
    }
    Tracking {
        merged,
        track,
        frames: truth.frames.len(),
        tracked: n_tracked,
        untracked: tracked
            .frames
            .iter()
            .filter(|f| f.status == FrameStatus::NotTracked)
            .map(|f| f.frame)
            .collect(),
        phantom_translation_mm: pt,
        phantom_rotation_deg: pr.to_degrees(),
        phantom_fre_mm: registration.fre_mm.unwrap(),
    }
}

/// What `lusar calibrate ultrasound` gave.
#[allow(dead_code)] // the figures are read through `Debug`, printed with --nocapture
#[derive(Debug)]
struct Calibration {
    translation_mm: f64,
    rotation_deg: f64,
    used: usize,
    validation_used: usize,
    calibration_pre3d_mm: f64,
    validation_pre3d_mm: f64,
    validation_pre3d_trimmed_mm: f64,
}

/// `lusar calibrate ultrasound` on the sequences; the result compared with the truth of `rig`. `invalid` are the
/// frames of each sequence that must be skipped as INVALID.
fn calibrate(
    rig_name: &str,
    calibration: &Path,
    validation: &Path,
    invalid: [&[usize]; 2],
    work: &Path,
) -> Calibration {
    let lab = lab(CALIBRATION_SEED);
    let truth = PartTruth::read(&lab.join(rig_name).join("calibration/truth.json")).unwrap();
    let result = work.join("uscal.json");
    run_ok(&[
        "calibrate",
        "ultrasound",
        "--plus-config",
        s(&lab.join("plus-config.xml")),
        "--calibration",
        s(calibration),
        "--validation",
        s(validation),
        "--objective",
        OBJECTIVE,
        "-o",
        s(&result),
    ]);
    let rec = read_us_calibration(&result).unwrap();
    let validation_frames = rec.validation_frames.as_ref().unwrap();
    // Every untracked frame is skipped as INVALID, with the reason; none is silently dropped.
    for (frames, expected) in [&rec.calibration_frames, validation_frames]
        .iter()
        .zip(invalid)
    {
        let skipped_invalid: Vec<usize> = frames
            .skipped
            .iter()
            .filter(|(_, why)| why.contains("INVALID"))
            .map(|(i, _)| *i)
            .collect();
        assert_eq!(skipped_invalid, expected, "{}", frames.file);
    }
    let (r, t) = difference(
        &rec.probe_from_image_isometry().unwrap(),
        &from_row_major(&truth.probe_from_image.unwrap()).unwrap(),
    );
    let v = rec.validation_error.as_ref().unwrap();
    Calibration {
        translation_mm: t,
        rotation_deg: r.to_degrees(),
        used: rec.calibration_frames.used,
        validation_used: validation_frames.used,
        calibration_pre3d_mm: rec.calibration_error.mean_mm,
        validation_pre3d_mm: v.mean_mm,
        validation_pre3d_trimmed_mm: v.trimmed_mean_95_mm,
    }
}

fn check(rig: &str, max_t: f64, max_r: f64) {
    let work = lusar_testdata::scratch(&format!("chain-{rig}"));
    let (cal_dir, val_dir) = (work.join("calibration"), work.join("validation"));
    std::fs::create_dir_all(&cal_dir).unwrap();
    std::fs::create_dir_all(&val_dir).unwrap();
    let cal = track_part(lab(CALIBRATION_SEED), rig, &cal_dir);
    let val = track_part(lab(VALIDATION_SEED), rig, &val_dir);
    println!("{rig} calibration part: {cal:?}");
    println!("{rig} validation part: {val:?}");
    let tracked = calibrate(
        rig,
        &cal.merged,
        &val.merged,
        [&cal.untracked, &val.untracked],
        &work,
    );
    println!("{rig} from tracked poses: {tracked:?}");
    // For comparison, the same calibration on the lab's own files (true poses); not asserted.
    let truth_dir = work.join("true-poses");
    std::fs::create_dir_all(&truth_dir).unwrap();
    let true_poses = calibrate(
        rig,
        &lab(CALIBRATION_SEED).join(rig).join("calibration/us.mha"),
        &lab(VALIDATION_SEED).join(rig).join("calibration/us.mha"),
        [&[], &[]],
        &truth_dir,
    );
    println!("{rig} from the lab's true poses: {true_poses:?}");
    // Most frames must be tracked and used, or the figures say little.
    for part in [&cal, &val] {
        assert!(
            part.tracked * 2 >= part.frames,
            "{rig}: only {} of {} frames tracked",
            part.tracked,
            part.frames
        );
    }
    assert!(
        tracked.used * 2 >= cal.frames,
        "{rig}: only {} frames used",
        tracked.used
    );
    assert!(
        tracked.translation_mm < max_t && tracked.rotation_deg < max_r,
        "{rig}: probe_from_image off by {:.3} mm / {:.3} deg (limits {max_t} mm / {max_r} deg)",
        tracked.translation_mm,
        tracked.rotation_deg
    );
    reconstruct(rig, &work);
}

/// `lusar track` on the reconstruction part of `rig`, then `lusar reconstruct` through the calibration the chain
/// made from tracked poses (`work/uscal.json`): the pinhead's estimates against the lab's true position.
fn reconstruct(rig: &str, work: &Path) {
    let lab = lab(CALIBRATION_SEED);
    let dir = work.join("reconstruction");
    std::fs::create_dir_all(&dir).unwrap();
    let tracking = track_kind(lab, rig, "reconstruction", &dir);
    let part = lab.join(rig).join("reconstruction");
    let truth = PartTruth::read(&part.join("truth.json")).unwrap();
    let pinhead = truth.frames[0].pinhead.as_ref().unwrap();
    let true_camera_mm = pinhead.camera_mm;
    let out = dir.join("points.json");
    let reference = format!(
        "{},{},{}",
        true_camera_mm[0], true_camera_mm[1], true_camera_mm[2]
    );
    let radius = format!("{}", pinhead.radius_mm);
    let say = run_ok(&[
        "reconstruct",
        "--sequence",
        s(&part.join("us.mha")),
        "--track",
        s(&tracking.track),
        "--us-calibration",
        s(&work.join("uscal.json")),
        "--sphere-radius",
        &radius,
        "--elevation-sd",
        PINHEAD_ELEVATION_SD_MM,
        "--reference",
        &reference,
        "-o",
        s(&out),
    ]);
    println!("{rig} reconstruction: {say}");
    let rec = read_reconstruction(&out).unwrap();
    assert_eq!(rec.frames.len(), truth.frames.len());
    // Every tracked frame is reconstructed (the lab always shows the pinhead), every other one says why.
    assert_eq!(rec.reconstructed, tracking.tracked, "{rig}: {say}");
    for f in &rec.frames {
        let untracked = tracking.untracked.contains(&f.frame);
        assert_eq!(
            f.status == "not-tracked",
            untracked,
            "{rig} frame {}",
            f.frame
        );
    }
    // The estimates are near the truth: their mean (the paper's accuracy) and each one.
    let r = rec.reference.as_ref().unwrap();
    assert!(
        r.accuracy_mm < PINHEAD_MAX_ACCURACY_MM && r.max_distance_mm < PINHEAD_MAX_DISTANCE_MM,
        "{rig}: accuracy {:.3} mm, worst {:.3} mm",
        r.accuracy_mm,
        r.max_distance_mm
    );
    let precision = rec.precision_mm.unwrap();
    assert!(
        precision > 0.0 && precision < PINHEAD_MAX_DISTANCE_MM,
        "{rig}: precision {precision}"
    );
    overlay(rig, &part, &truth, &dir, work, tracking.tracked);
}

/// `lusar overlay` on the reconstruction part through the chain's calibration: every tracked frame overlaid, and
/// the overlaid pinhead (found in the ultrasound frame, mapped through the tracked pose and the calibration,
/// projected through the distorted cameras) inside its reported 95 % ring around the pinhead's true projection in
/// at least [`RING_MIN_SHARE`] of the frames, in both cameras; run twice, the same bytes.
fn overlay(rig: &str, part: &Path, truth: &PartTruth, dir: &Path, work: &Path, tracked: usize) {
    let lab = lab(CALIBRATION_SEED);
    let out = dir.join("overlay");
    let (lefts, rights) = images(part, truth);
    let pinhead = truth.frames[0].pinhead.as_ref().unwrap();
    let radius = format!("{}", pinhead.radius_mm);
    let (rig_file, marker, calibration, us) = (
        dir.join("rig.json"),
        lab.join("probe.toml"),
        work.join("uscal.json"),
        part.join("us.mha"),
    );
    let mut args = vec![
        "overlay",
        "--rig",
        s(&rig_file),
        "--marker",
        s(&marker),
        "--us-calibration",
        s(&calibration),
        "--ultrasound",
        s(&us),
        "--out",
        s(&out),
        "--sphere-radius",
        &radius,
        "--elevation-sd",
        PINHEAD_ELEVATION_SD_MM,
        "--left",
    ];
    args.extend(lefts.iter().map(String::as_str));
    args.push("--right");
    args.extend(rights.iter().map(String::as_str));
    let say = run_ok(&args);
    println!("{rig} overlay: {say}");
    assert!(out.join("latency.csv").is_file() && out.join("latency.png").is_file());
    // The same inputs give the same bytes (the measured latency lives in latency.csv only).
    let again = dir.join("overlay-again");
    let mut args_again = args.clone();
    let at = args_again.iter().position(|a| *a == "--out").unwrap() + 1;
    args_again[at] = s(&again);
    run_ok(&args_again);
    for f in ["overlay.json", "left_0000.png", "right_0005.png"] {
        assert_eq!(
            std::fs::read(out.join(f)).unwrap(),
            std::fs::read(again.join(f)).unwrap(),
            "{rig}: {f}"
        );
    }
    let record: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("overlay.json")).unwrap()).unwrap();
    assert_eq!(record["frames_tracked"].as_u64().unwrap() as usize, tracked);
    let cameras = [camera(&truth.left_camera), camera(&truth.right_camera)];
    let right_from_left = from_row_major(&truth.right_from_left).unwrap();
    let p_left = nalgebra::Point3::from(nalgebra::Vector3::from(pinhead.camera_mm));
    let truths = [
        cameras[0].project(&p_left).unwrap(),
        cameras[1].project(&(right_from_left * p_left)).unwrap(),
    ];
    let (mut inside, mut counted) = (0, 0);
    for f in record["frames"].as_array().unwrap() {
        let i = f["frame"].as_u64().unwrap() as usize;
        assert!(out.join(format!("left_{i:04}.png")).is_file());
        assert!(out.join(format!("right_{i:04}.png")).is_file());
        for (k, side) in ["left", "right"].iter().enumerate() {
            let t = &f[*side]["target"];
            if t.is_null() {
                continue;
            }
            let px: Vec<f64> = serde_json::from_value(t["px"].clone()).unwrap();
            let c: Vec<Vec<f64>> = serde_json::from_value(t["covariance_px2"].clone()).unwrap();
            let d = nalgebra::Vector2::new(truths[k].x - px[0], truths[k].y - px[1]);
            let cov = nalgebra::Matrix2::new(c[0][0], c[0][1], c[1][0], c[1][1]);
            let m2 = (d.transpose() * cov.try_inverse().unwrap() * d)[(0, 0)];
            counted += 1;
            if m2 <= lusar_ar::overlay::CHI2_2DOF_95 {
                inside += 1;
            }
            println!(
                "{rig} frame {i} {side}: pinhead {:.2} px from its true projection, 95% radius {:.2} px, d² {m2:.2}",
                d.norm(),
                t["radius_95_px"].as_f64().unwrap()
            );
        }
    }
    assert!(
        counted >= tracked,
        "{rig}: {counted} rings for {tracked} tracked frames"
    );
    let share = inside as f64 / counted as f64;
    println!(
        "{rig} overlay: pinhead inside its 95% ring in {inside} of {counted} views ({:.0} %)",
        100.0 * share
    );
    assert!(
        share >= RING_MIN_SHARE,
        "{rig}: pinhead inside its ring in {inside} of {counted} views"
    );
}

#[test]
fn tracked_chain_calibrates_the_wide_rig() {
    check("wide", WIDE_MAX_TRANSLATION_MM, WIDE_MAX_ROTATION_DEG);
}

#[test]
fn tracked_chain_calibrates_the_narrow_rig() {
    check(
        "narrow-100",
        NARROW_MAX_TRANSLATION_MM,
        NARROW_MAX_ROTATION_DEG,
    );
}

/// Merging the lab's own true poses (as tracking records) into its ultrasound sequence gives the lab's file back
/// byte for byte: a merged sequence is exactly what the lab writes.
#[test]
fn merging_the_true_poses_gives_the_labs_own_file() {
    let lab = lab(CALIBRATION_SEED);
    let part = lab.join("wide").join("calibration");
    let truth = PartTruth::read(&part.join("truth.json")).unwrap();
    let work = lusar_testdata::scratch("chain-identity");
    let frames = truth
        .frames
        .iter()
        .map(|f| TrackedFrame {
            frame: f.index,
            left: f.left_image.clone(),
            right: f.right_image.clone(),
            status: FrameStatus::Tracked,
            reason: None,
            camera_from_probe: f.camera_from_probe,
            covariance: Some([[0.0; 6]; 6]),
            sigma_px: Some(0.1),
            sigma_source: Some(lusar_tracking::SigmaSource::Known),
            fre_mm: None,
            reprojection_rms_px: Some(0.0),
            points_used: 0,
            points_detected: 0,
            roi_searches: 0,
            roi_hits: 0,
            roi_vetoes: 0,
            full_searches: 0,
            symmetric_dropped: 0,
            focus: None,
        })
        .collect();
    let track = work.join("true-track.json");
    write_tracked_sequence(
        &track,
        &TrackedSequence::new("truth", "truth", PoseMethod::StereoReprojection, frames),
        false,
    )
    .unwrap();
    let phantom = work.join("true-phantom.json");
    write_phantom_registration(
        &phantom,
        &PhantomRegistration {
            rig: "truth".into(),
            fiducial_model: "truth".into(),
            method: RegistrationMethod::Picked,
            status: RegistrationStatus::Registered,
            reason: None,
            camera_from_phantom: truth.camera_from_phantom,
            covariance: Some([[0.0; 6]; 6]),
            sigma_px: 0.3,
            fre_mm: Some(0.0),
            fiducials: vec![lusar_tracking::FiducialRecord {
                name: "F1".into(),
                model_mm: [0.0; 3],
                triangulated_mm: [0.0; 3],
                left: [0.0; 2],
                right: [0.0; 2],
                residual_mm: 0.0,
            }],
        },
        false,
    )
    .unwrap();
    let merged = work.join("merged.mha");
    let us = part.join("us.mha");
    run_ok(&[
        "sequence",
        "merge",
        "--sequence",
        s(&us),
        "--track",
        s(&track),
        "--phantom",
        s(&phantom),
        "-o",
        s(&merged),
    ]);
    assert!(
        std::fs::read(&merged).unwrap() == std::fs::read(&us).unwrap(),
        "the merged sequence differs from the lab's own"
    );
}
