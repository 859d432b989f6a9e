//! `lusar track` and `lusar track phantom` end to end: rendered frames, exit codes, one-line errors, no clobbering.

use std::path::{Path, PathBuf};
use std::process::Output;

use lusar_camera::{CameraModel, Distortion, StereoRig};
use lusar_models::marker_toml::{phantom_fiducials_to_toml, probe_marker_to_toml};
use lusar_models::{PhantomFiducials, ProbeMarker};
use nalgebra::{Isometry3, Matrix3, Point3, Translation3, UnitQuaternion, Vector3};

use lusar_sim::{Lab, PairRenderer, RigSpec};

mod common;
use common::{lusar, s, stderr};

const RIG_YAML: &str = "%YAML:1.0
---
image_width: 720
image_height: 486
M1: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 430., 0., 359.5, 0., 430., 242.5, 0., 0., 1. ]
D1: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -0.30, 0.12, 0., 0., 0. ]
M2: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 429., 0., 361., 0., 430., 241., 0., 0., 1. ]
D2: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -0.29, 0.11, 0., 0., 0. ]
R: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]
T: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -5., 0.02, 0.05 ]
";

/// Pose error allowed on the three rendered frames (probe 108 mm away). Measured (2026-12-17): translation at most
/// 0.065 mm (optimal) and 0.104 mm (paper); rotation at most 0.160° (optimal) and 0.474° (paper). The bounds leave
/// about 3x (2x for the paper's rotation) and catch a transposed or mis-ordered rotation (the true rotations are
/// 13-17°, so R instead of Rᵀ is off by 26-32°) or a pose in the wrong frame.
const TRANSLATION_TOLERANCE_MM: f64 = 0.5;
const OPTIMAL_ROTATION_TOLERANCE_DEG: f64 = 0.5;
const PAPER_ROTATION_TOLERANCE_DEG: f64 = 1.0;

fn tmpdir(name: &str) -> PathBuf {
    lusar_testdata::scratch(name)
}

fn assert_one_line_error(o: &Output, code: i32, needle: &str) {
    assert_eq!(o.status.code(), Some(code), "stderr: {}", stderr(o));
    let e = stderr(o);
    assert_eq!(
        e.trim_end().lines().count(),
        1,
        "error must be one line: {e:?}"
    );
    assert!(e.contains(needle), "{e:?} should mention {needle:?}");
}

/// Translation (mm) and rotation (degrees) between a written 4x4 `camera_from_probe` (row-major) and the truth.
fn pose_error(m: &serde_json::Value, truth: &Isometry3<f64>) -> (f64, f64) {
    let at = |i: usize, j: usize| m[i][j].as_f64().unwrap();
    let t = Point3::new(at(0, 3), at(1, 3), at(2, 3));
    let r = Matrix3::from_fn(at);
    // The written rotation is orthonormal to rounding; the angle of R_truthᵀ R, from its trace.
    assert!(
        (r.transpose() * r - Matrix3::identity()).amax() < 1e-9,
        "{r}"
    );
    let rel = truth.rotation.to_rotation_matrix().matrix().transpose() * r;
    let cos = ((rel.trace() - 1.0) / 2.0).clamp(-1.0, 1.0);
    (
        (t - Point3::from(truth.translation.vector)).norm(),
        cos.acos().to_degrees(),
    )
}

fn rig() -> StereoRig {
    let cam = |fx: f64, cx: f64, cy: f64, k1: f64, k2: f64| {
        CameraModel::new(
            720,
            486,
            fx,
            430.0,
            cx,
            cy,
            0.0,
            Distortion::from_array([k1, k2, 0.0, 0.0, 0.0]),
        )
        .unwrap()
    };
    StereoRig::new(
        cam(430.0, 359.5, 242.5, -0.30, 0.12),
        cam(429.0, 361.0, 241.0, -0.29, 0.11),
        Isometry3::from_parts(
            Translation3::new(-5.0, 0.02, 0.05),
            UnitQuaternion::identity(),
        ),
    )
    .unwrap()
}

/// Writes the rig, the marker and `n` rendered frames; returns (rig, marker, lefts, rights, truths).
fn scene(
    d: &Path,
    n: usize,
) -> (
    PathBuf,
    PathBuf,
    Vec<PathBuf>,
    Vec<PathBuf>,
    Vec<Isometry3<f64>>,
) {
    let rig_path = d.join("rig.yaml");
    std::fs::write(&rig_path, RIG_YAML).unwrap();
    let marker = ProbeMarker::paper();
    let marker_path = d.join("probe.toml");
    std::fs::write(&marker_path, probe_marker_to_toml(&marker)).unwrap();
    let rig = rig();
    // The virtual lab's probe through this rig, exposed as the lab's narrow rig focused at the poses' distance.
    let lab = Lab::paper().unwrap();
    let renderer = PairRenderer::new(&rig, lab.exposure(&RigSpec::narrow(108.0))).unwrap();
    let (mut ls, mut rs, mut ts) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..n {
        let t = i as f64;
        let truth = Isometry3::from_parts(
            Translation3::new(0.5 * t, -0.3 * t, 108.0),
            UnitQuaternion::from_scaled_axis(Vector3::new(0.1, -0.05, 0.2 + 0.03 * t)),
        );
        let (l, r) = renderer.render_probe(&lab, &truth, None, i as u64).unwrap();
        let (lp, rp) = (d.join(format!("l{i}.png")), d.join(format!("r{i}.png")));
        std::fs::write(&lp, l.to_png().unwrap()).unwrap();
        std::fs::write(&rp, r.to_png().unwrap()).unwrap();
        ls.push(lp);
        rs.push(rp);
        ts.push(truth);
    }
    (rig_path, marker_path, ls, rs, ts)
}

#[test]
fn track_rendered_frames_writes_poses() {
    let d = tmpdir("frames");
    let (rig, marker, ls, rs, truths) = scene(&d, 3);
    let out = d.join("poses.json");
    let mut args = vec!["track", "--rig", s(&rig), "--marker", s(&marker), "--left"];
    args.extend(ls.iter().map(|p| s(p)));
    args.push("--right");
    args.extend(rs.iter().map(|p| s(p)));
    args.extend(["-o", s(&out), "--method", "optimal"]);
    let o = lusar(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(v["frames_tracked"], 3);
    let frames = v["frames"].as_array().unwrap();
    assert_eq!(frames.len(), truths.len());
    for (f, truth) in frames.iter().zip(&truths) {
        assert_eq!(f["status"], "tracked");
        let (dt, da) = pose_error(&f["camera_from_probe"], truth);
        println!("optimal: {dt:.4} mm, {da:.4} deg from the truth");
        assert!(dt < TRANSLATION_TOLERANCE_MM, "translation off by {dt} mm");
        assert!(
            da < OPTIMAL_ROTATION_TOLERANCE_DEG,
            "rotation off by {da} deg"
        );
        assert_eq!(f["covariance"].as_array().unwrap().len(), 6);
        assert!(f["points_used"].as_u64().unwrap() >= 20);
    }
    // Never overwritten without --force; with it, the paper's method.
    let o = lusar(&args);
    assert_one_line_error(&o, 2, "exists");
    let n = args.len();
    args[n - 1] = "paper";
    args.extend(["--force", "--json"]);
    let o = lusar(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["method"], "paper");
    // The paper's method may refuse a frame as too uncertain (a reason is given); its tracked frames have an FRE.
    assert!(v["frames_tracked"].as_u64().unwrap() >= 1);
    for (f, truth) in v["frames"].as_array().unwrap().iter().zip(&truths) {
        match f["status"].as_str().unwrap() {
            "tracked" => {
                assert!(f["fre_mm"].as_f64().unwrap() > 0.0);
                let (dt, da) = pose_error(&f["camera_from_probe"], truth);
                println!("paper: {dt:.4} mm, {da:.4} deg from the truth");
                assert!(dt < TRANSLATION_TOLERANCE_MM, "translation off by {dt} mm");
                assert!(
                    da < PAPER_ROTATION_TOLERANCE_DEG,
                    "rotation off by {da} deg"
                );
            }
            _ => assert!(f["reason"].as_str().unwrap().len() > 5),
        }
    }
}

#[test]
fn track_bad_input() {
    let d = tmpdir("bad");
    let (rig, marker, ls, rs, _) = scene(&d, 1);
    // Images of the wrong size for the rig.
    let small = d.join("small.png");
    lusar_vision::GreyImage::filled(640, 480, 100)
        .unwrap()
        .save_png(&small)
        .unwrap();
    let o = lusar(&[
        "track",
        "--rig",
        s(&rig),
        "--marker",
        s(&marker),
        "--left",
        s(&small),
        "--right",
        s(&rs[0]),
    ]);
    assert_one_line_error(&o, 2, "640x480");
    // No marker visible: a status, exit 1 (no frame tracked), output still written.
    let blank = d.join("blank.png");
    lusar_vision::GreyImage::filled(720, 486, 120)
        .unwrap()
        .save_png(&blank)
        .unwrap();
    let out = d.join("blank.json");
    let o = lusar(&[
        "track",
        "--rig",
        s(&rig),
        "--marker",
        s(&marker),
        "--left",
        s(&blank),
        "--right",
        s(&blank),
        "-o",
        s(&out),
    ]);
    assert_one_line_error(&o, 1, "no marker point found");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(v["frames"][0]["status"], "not tracked");
    // A marker whose faces overlap: inconsistent geometry.
    let mut m = ProbeMarker::paper();
    m.faces[1].probe_from_face = m.faces[0].probe_from_face;
    let bad_marker = d.join("bad.toml");
    std::fs::write(&bad_marker, probe_marker_to_toml(&m)).unwrap();
    let o = lusar(&[
        "track",
        "--rig",
        s(&rig),
        "--marker",
        s(&bad_marker),
        "--left",
        s(&ls[0]),
        "--right",
        s(&rs[0]),
    ]);
    assert_one_line_error(&o, 2, "overlap");
    // Unpaired images, a missing rig.
    let o = lusar(&[
        "track",
        "--rig",
        s(&rig),
        "--marker",
        s(&marker),
        "--left",
        s(&ls[0]),
        s(&ls[0]),
        "--right",
        s(&rs[0]),
    ]);
    assert_one_line_error(&o, 2, "pair up");
    let o = lusar(&[
        "track",
        "--rig",
        "/nonexistent/rig.yaml",
        "--marker",
        s(&marker),
        "--left",
        s(&ls[0]),
        "--right",
        s(&rs[0]),
    ]);
    assert_one_line_error(&o, 2, "rig.yaml");
}

#[test]
fn track_phantom_from_picked_pixels() {
    let d = tmpdir("phantom");
    std::fs::write(d.join("rig.yaml"), RIG_YAML).unwrap();
    let model = PhantomFiducials::paper();
    std::fs::write(d.join("fid.toml"), phantom_fiducials_to_toml(&model)).unwrap();
    let rig = rig();
    // The phantom 150 mm away, tilted; exact projections of its centres.
    let truth = Isometry3::from_parts(
        Translation3::new(-40.0, -30.0, 150.0),
        UnitQuaternion::from_scaled_axis(Vector3::new(0.2, 0.1, -0.1)),
    );
    let mut csv = String::from("name,left_u,left_v,right_u,right_v\n# picked by hand\n");
    for f in &model.fiducials {
        let p = truth * f.position;
        let l = rig.left.project(&p).unwrap();
        let r = rig.right.project(&(rig.right_from_left * p)).unwrap();
        csv += &format!("{},{},{},{},{}\n", f.name, l.x, l.y, r.x, r.y);
    }
    std::fs::write(d.join("picked.csv"), &csv).unwrap();
    let out = d.join("phantom.json");
    let o = lusar(&[
        "track",
        "phantom",
        "--rig",
        s(&d.join("rig.yaml")),
        "--fiducials",
        s(&d.join("fid.toml")),
        "--picked",
        s(&d.join("picked.csv")),
        "-o",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(v["status"], "registered");
    assert!(v["fre_mm"].as_f64().unwrap() < 1e-6);
    let m = &v["camera_from_phantom"];
    assert!((m[2][3].as_f64().unwrap() - 150.0).abs() < 1e-6);
    // A bad line names the file and the line.
    std::fs::write(d.join("bad.csv"), "F1,1,2,3\n").unwrap();
    let o = lusar(&[
        "track",
        "phantom",
        "--rig",
        s(&d.join("rig.yaml")),
        "--fiducials",
        s(&d.join("fid.toml")),
        "--picked",
        s(&d.join("bad.csv")),
    ]);
    assert_one_line_error(&o, 2, "bad.csv:1");
}
