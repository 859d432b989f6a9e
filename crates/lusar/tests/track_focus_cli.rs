//! `lusar track --calibrations DIR`: the focus setting chosen per frame from the marker, the stale flag, bad input.
//!
//! The library's rigs are the lab's true narrow rigs at 100 and 160 mm (`RigSpec::narrow`, no calibration error:
//! this test checks the command's plumbing; the statistics on calibrated libraries are in
//! `crates/lusar-tracking/tests/focus_lab.rs`).

use std::path::{Path, PathBuf};

use lusar_camera::formats::CalibratedRig;
use lusar_models::ProbeMarker;
use lusar_models::marker_toml::probe_marker_to_toml;
use lusar_sim::{Lab, PairRenderer, RigSpec};
use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion, Vector3};

mod common;
use common::{lusar, s, stderr};

/// Writes the marker and `n` frames rendered by the narrow rig really focused at 160 mm (marker ~160 mm away).
fn frames(d: &Path, n: usize) -> (PathBuf, Vec<PathBuf>, Vec<PathBuf>) {
    let marker = ProbeMarker::paper();
    let marker_path = d.join("probe.toml");
    std::fs::write(&marker_path, probe_marker_to_toml(&marker)).unwrap();
    let lab = Lab::paper().unwrap();
    let spec = RigSpec::narrow(160.0);
    let renderer = PairRenderer::new(&spec.stereo().unwrap(), lab.exposure(&spec)).unwrap();
    let pts = marker.points();
    let centroid = pts
        .iter()
        .fold(Vector3::zeros(), |a, p| a + p.position.coords)
        / pts.len() as f64;
    let (mut ls, mut rs) = (Vec::new(), Vec::new());
    for i in 0..n {
        let t = i as f64;
        // Seen from the lab's view tilt (20° about y, 10° about x), turning a little from frame to frame.
        let r = (Rotation3::from_euler_angles(0.0, 0.0, 0.05 * t)
            * Rotation3::from_axis_angle(&Vector3::y_axis(), 20f64.to_radians())
            * Rotation3::from_axis_angle(&Vector3::x_axis(), 10f64.to_radians()))
        .inverse();
        let pose = Isometry3::from_parts(
            Translation3::from(Vector3::new(0.5 * t, -0.4 * t, 160.0) - r * centroid),
            UnitQuaternion::from_rotation_matrix(&r),
        );
        let (l, rr) = renderer.render_probe(&lab, &pose, None, i as u64).unwrap();
        let (lp, rp) = (d.join(format!("l{i}.png")), d.join(format!("r{i}.png")));
        std::fs::write(&lp, l.to_png().unwrap()).unwrap();
        std::fs::write(&rp, rr.to_png().unwrap()).unwrap();
        ls.push(lp);
        rs.push(rp);
    }
    (marker_path, ls, rs)
}

/// A library folder with the lab's true narrow rigs at `foci`.
fn library(d: &Path, foci: &[f64]) -> PathBuf {
    let dir = d.join(format!("library-{}", foci.len()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut index = String::from("kind = \"calibration-library\"\nversion = 1\n");
    for f in foci {
        let file = format!("narrow-{f}.json");
        CalibratedRig::from_stereo_rig(&RigSpec::narrow(*f).stereo().unwrap())
            .write(dir.join(&file), false)
            .unwrap();
        index.push_str(&format!(
            "\n[[setting]]\nname = \"focus-{f}\"\nfocus_mm = {f:?}\nfile = \"{file}\"\n"
        ));
    }
    std::fs::write(dir.join("library.toml"), index).unwrap();
    dir
}

fn track(
    lib: &Path,
    marker: &Path,
    ls: &[PathBuf],
    rs: &[PathBuf],
    out: &Path,
) -> serde_json::Value {
    let mut args = vec![
        "track",
        "--calibrations",
        s(lib),
        "--marker",
        s(marker),
        "--left",
    ];
    args.extend(ls.iter().map(|p| s(p)));
    args.push("--right");
    args.extend(rs.iter().map(|p| s(p)));
    args.extend(["-o", s(out)]);
    let o = lusar(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_str(&std::fs::read_to_string(out).unwrap()).unwrap()
}

#[test]
fn the_focus_setting_is_chosen_and_a_stale_library_flagged() {
    let d = lusar_testdata::scratch("track-focus");
    let (marker, ls, rs) = frames(&d, 3);
    let v = track(
        &library(&d, &[100.0, 160.0]),
        &marker,
        &ls,
        &rs,
        &d.join("a.json"),
    );
    assert_eq!(v["frames_tracked"], 3);
    for f in v["frames"].as_array().unwrap() {
        let focus = &f["focus"];
        assert_eq!(focus["setting"], "focus-160", "{focus}");
        assert_eq!(focus["focus_mm"], 160.0);
        assert_eq!(focus["stale"], false, "{focus}");
        assert_eq!(focus["scores"].as_array().unwrap().len(), 2);
        let square = focus["square_mm"].as_f64().unwrap();
        assert!((square - 3.175).abs() < 0.1, "{square}");
    }
    // The record reads back (the focus fields are part of the format) and says the same.
    let record = lusar_tracking::read_tracked_sequence(d.join("a.json")).unwrap();
    let focus = record.frames[2].focus.as_ref().unwrap();
    assert_eq!(focus.setting.as_deref(), Some("focus-160"));
    assert_eq!(focus.stale, Some(false));
    // The frame's pose is tracked with the chosen setting: the first frame switches to it.
    assert_eq!(v["frames"][0]["focus"]["switched"], true);
    // With only the 100 mm setting every frame is stale, and still tracked.
    let v = track(&library(&d, &[100.0]), &marker, &ls, &rs, &d.join("b.json"));
    for f in v["frames"].as_array().unwrap() {
        assert_eq!(f["focus"]["stale"], true, "{}", f["focus"]);
        assert_eq!(f["focus"]["setting"], "focus-100");
    }
    // The refinement from the 100 mm setting finds the channels' relative offset of the focus model, +1.75 px
    // between 100 and 160 mm (`lusar_sim::rig::NARROW_FOCUS_CHANNEL_OFFSET_PX`). Measured (2026-12-22) +1.671 ±
    // 0.046 px after the three frames; the bounds check the sign and the size (a wrong sign or a unit slip fails).
    let last = &v["frames"][2]["focus"];
    assert_eq!(last["refined_frames"], 3);
    let offset = last["refined_right_cx_offset_px"].as_f64().unwrap();
    assert!((1.2..2.2).contains(&offset), "{offset}");
    // Without a library there is no focus field.
    let plain = d.join("plain.json");
    let rig = d.join("library-1").join("narrow-100.json");
    let o = lusar(&[
        "track",
        "--rig",
        s(&rig),
        "--marker",
        s(&marker),
        "--left",
        s(&ls[0]),
        "--right",
        s(&rs[0]),
        "-o",
        s(&plain),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&plain).unwrap();
    assert!(!text.contains("\"focus\""));
}

#[test]
fn bad_calibration_libraries_are_refused_in_one_line() {
    let d = lusar_testdata::scratch("track-focus-bad");
    let marker = d.join("probe.toml");
    std::fs::write(&marker, probe_marker_to_toml(&ProbeMarker::paper())).unwrap();
    let img = d.join("x.png");
    std::fs::write(&img, b"not read before the library").unwrap();
    // A folder without an index.
    let empty = d.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let o = lusar(&[
        "track",
        "--calibrations",
        s(&empty),
        "--marker",
        s(&marker),
        "--left",
        s(&img),
        "--right",
        s(&img),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert_eq!(e.trim_end().lines().count(), 1, "{e}");
    assert!(e.contains("library.toml"), "{e}");
    // --rig and --calibrations together, and a bad --stale-alpha.
    let o = lusar(&[
        "track",
        "--rig",
        s(&img),
        "--calibrations",
        s(&empty),
        "--marker",
        s(&marker),
        "--left",
        s(&img),
        "--right",
        s(&img),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = lusar(&[
        "track",
        "--calibrations",
        s(&empty),
        "--stale-alpha",
        "1.5",
        "--marker",
        s(&marker),
        "--left",
        s(&img),
        "--right",
        s(&img),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--stale-alpha"), "{}", stderr(&o));
}
