//! End-to-end tests of the `lusar` binary: exit codes, one-line errors, outputs that never clobber.

use std::path::PathBuf;
use std::process::Output;

mod common;
use common::{lusar, stderr};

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

/// The subcommands `lusar <path> --help` lists under `Commands:` (clap's own `help` left out): the CLI's grammar as
/// the binary itself reports it, so a subcommand added later is covered without editing this test.
fn listed_subcommands(path: &[String]) -> Vec<String> {
    let mut args: Vec<&str> = path.iter().map(String::as_str).collect();
    args.push("--help");
    let o = lusar(&args);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    let mut out = Vec::new();
    let mut in_commands = false;
    for line in text.lines() {
        if line.trim_end() == "Commands:" {
            in_commands = true;
        } else if in_commands {
            // Entries are indented by two spaces; deeper indentation continues a wrapped description.
            match line.strip_prefix("  ") {
                Some(entry) if !entry.starts_with(' ') => {
                    let name = entry.split_whitespace().next().unwrap_or_default();
                    if name != "help" {
                        out.push(name.to_string());
                    }
                }
                Some(_) => {}
                // A blank line or the next heading ends the list.
                None => in_commands = false,
            }
        }
    }
    out
}

#[test]
fn help_and_version_for_every_subcommand() {
    // Walk the command tree from the top: every command path, found from the binary's own help.
    let mut paths: Vec<Vec<String>> = vec![Vec::new()];
    let mut i = 0;
    while i < paths.len() {
        let children = listed_subcommands(&paths[i]);
        for c in children {
            let mut p = paths[i].clone();
            p.push(c);
            assert!(p.len() <= 4, "command tree deeper than expected: {p:?}");
            paths.push(p);
        }
        i += 1;
    }
    let names: Vec<String> = paths.iter().map(|p| p.join(" ")).collect();
    println!("subcommands: {names:?}");
    // The walk found the tree: every command known when this test was written is in it (new ones join by
    // themselves).
    for known in [
        "detect",
        "register",
        "triangulate",
        "track",
        "track phantom",
        "calibrate",
        "calibrate camera",
        "calibrate stereo",
        "calibrate ultrasound",
        "simulate",
        "experiment",
        "experiment paper",
    ] {
        assert!(
            names.iter().any(|n| n == known),
            "{known:?} not in {names:?}"
        );
    }
    for path in &paths {
        let mut help: Vec<&str> = path.iter().map(String::as_str).collect();
        help.push("--help");
        let o = lusar(&help);
        assert!(o.status.success(), "{help:?}: {}", stderr(&o));
        let text = String::from_utf8_lossy(&o.stdout).to_string();
        assert!(text.contains("Usage: lusar"), "{help:?}: {text}");
        if let Some(last) = path.last() {
            assert!(text.contains(last.as_str()), "{help:?}: {text}");
        }
        let mut version: Vec<&str> = path.iter().map(String::as_str).collect();
        version.push("--version");
        let o = lusar(&version);
        assert!(o.status.success(), "{version:?}: {}", stderr(&o));
        assert!(
            String::from_utf8_lossy(&o.stdout).contains(env!("CARGO_PKG_VERSION")),
            "{version:?}"
        );
    }
}

#[test]
fn bad_usage_is_exit_2_with_one_line() {
    assert_one_line_error(&lusar(&["frobnicate"]), 2, "frobnicate");
    assert_one_line_error(&lusar(&["register", "--from", "a.csv"]), 2, "--to");
}

#[test]
fn register_recovers_a_transform_and_writes_atomically() {
    let d = tmpdir("register");
    let b = "x y z\n0 0 0\n10 0 0\n0 20 0\n3 4 15 # a comment\n\n";
    // a = b rotated 90 degrees about z, then shifted by (1, 2, 3)
    let a = "1,2,3\n1,12,3\n-19,2,3\n-3,5,18\n";
    std::fs::write(d.join("b.txt"), b).unwrap();
    std::fs::write(d.join("a.csv"), a).unwrap();
    let out = d.join("reg.json");
    let (bp, ap) = (d.join("b.txt"), d.join("a.csv"));
    let args = [
        "register",
        "--from",
        bp.to_str().unwrap(),
        "--to",
        ap.to_str().unwrap(),
    ];
    let mut with_out: Vec<&str> = args.to_vec();
    with_out.extend(["-o", out.to_str().unwrap(), "--json"]);
    let o = lusar(&with_out);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["fre_mm"].as_f64().unwrap() < 1e-9);
    let m = &v["a_from_b"];
    assert!((m[0][1].as_f64().unwrap() + 1.0).abs() < 1e-12);
    assert!((m[2][3].as_f64().unwrap() - 3.0).abs() < 1e-12);
    assert!(out.exists());
    // no overwrite without --force, and the existing file is untouched
    std::fs::write(&out, "precious").unwrap();
    assert_one_line_error(&lusar(&with_out), 2, "--force");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "precious");
    with_out.push("--force");
    assert!(lusar(&with_out).status.success());
    assert!(std::fs::read_to_string(&out).unwrap().contains("fre_mm"));
    // no temporary files left behind
    let leftovers: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty());
}

#[test]
fn register_bad_input_names_file_and_line() {
    let d = tmpdir("register-bad");
    std::fs::write(d.join("b.txt"), "0 0 0\n1 0 0\n0 1 0\n").unwrap();
    std::fs::write(d.join("nan.txt"), "0 0 0\n1 0 nan\n0 1 0\n").unwrap();
    std::fs::write(d.join("short.txt"), "0 0 0\n1 0\n0 1 0\n").unwrap();
    std::fs::write(d.join("line.txt"), "0 0 0\n1 1 1\n2 2 2\n").unwrap();
    let b = d.join("b.txt");
    let run = |a: &str| {
        lusar(&[
            "register",
            "--from",
            b.to_str().unwrap(),
            "--to",
            d.join(a).to_str().unwrap(),
        ])
    };
    assert_one_line_error(&run("nan.txt"), 2, "nan.txt:2");
    assert_one_line_error(&run("short.txt"), 2, "short.txt:2");
    assert_one_line_error(&run("missing.txt"), 2, "missing.txt");
    let o = lusar(&[
        "register",
        "--from",
        d.join("line.txt").to_str().unwrap(),
        "--to",
        b.to_str().unwrap(),
    ]);
    assert_one_line_error(&o, 2, "collinear");
}

#[test]
fn triangulate_real_opencv_stereo_sample() {
    let Some(rig) =
        lusar_testdata::data_file("opencv-stereo/opencv-4.10-reference/results_opencv-4.10.0.yml")
    else {
        return;
    };
    let reference = rig.parent().unwrap().to_path_buf();
    let mut args = vec![
        "triangulate".to_string(),
        "--rig".into(),
        rig.display().to_string(),
        "--json".into(),
    ];
    let names: Vec<String> = [
        "01", "02", "03", "04", "05", "06", "07", "08", "09", "11", "12", "13", "14",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    args.push("--left".into());
    args.extend(names.iter().map(|n| {
        reference
            .join(format!("corners_left/left{n}.txt"))
            .display()
            .to_string()
    }));
    args.push("--right".into());
    args.extend(names.iter().map(|n| {
        reference
            .join(format!("corners_right/right{n}.txt"))
            .display()
            .to_string()
    }));
    args.extend(["--board".into(), "9x6".into()]);
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = lusar(&refs);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let spacing = v["neighbour_spacing"].as_array().unwrap();
    let (mean, sd) = (spacing[0].as_f64().unwrap(), spacing[1].as_f64().unwrap());
    println!("neighbour spacing {mean:.5} ± {sd:.5} squares");
    // One square, to the accuracy of OpenCV's calibration (stereo RMS 0.2175 px).
    assert!((mean - 1.0).abs() < 0.01, "mean spacing {mean}");
    assert!(sd < 0.02, "spacing sd {sd}");
    assert!(v["median_reprojection_px"].as_f64().unwrap() < 0.3);
    assert_eq!(v["frames"].as_array().unwrap().len(), 13);

    // left and right files that do not pair up
    let o = lusar(&[
        "triangulate",
        "--rig",
        rig.to_str().unwrap(),
        "--left",
        reference.join("corners_left/left01.txt").to_str().unwrap(),
        "--right",
        reference
            .join("corners_right/right01.txt")
            .to_str()
            .unwrap(),
        reference
            .join("corners_right/right02.txt")
            .to_str()
            .unwrap(),
    ]);
    assert_one_line_error(&o, 2, "pair up");
    // a board size that does not match the files
    let o = lusar(&[
        "triangulate",
        "--rig",
        rig.to_str().unwrap(),
        "--left",
        reference.join("corners_left/left01.txt").to_str().unwrap(),
        "--right",
        reference
            .join("corners_right/right01.txt")
            .to_str()
            .unwrap(),
        "--board",
        "7x5",
    ]);
    assert_one_line_error(&o, 2, "7x5");
    // a rig file that is not a rig
    let o = lusar(&[
        "triangulate",
        "--rig",
        reference.join("corners_left/left01.txt").to_str().unwrap(),
        "--left",
        reference.join("corners_left/left01.txt").to_str().unwrap(),
        "--right",
        reference
            .join("corners_right/right01.txt")
            .to_str()
            .unwrap(),
    ]);
    assert_one_line_error(&o, 2, "left01.txt");
}

#[test]
fn calibrate_ultrasound_on_plus_fcal() {
    let Some([config, cal, val, plus_result]) = lusar_testdata::data_files([
        "plus-fcal-1.2/PlusDeviceSet_fCal_Sim_SpatialCalibration_1.2.xml",
        "plus-fcal-1.2/fCal_Test_Calibration_3NWires.igs.mha",
        "plus-fcal-1.2/fCal_Test_Validation_3NWires.igs.mha",
        "plus-fcal-1.2/FreehandCalibration3NWires.results.xml",
    ]) else {
        return;
    };
    let d = tmpdir("uscal");
    let out = d.join("result.json");
    let base = [
        "calibrate",
        "ultrasound",
        "--plus-config",
        config.to_str().unwrap(),
        "--calibration",
        cal.to_str().unwrap(),
    ];
    let mut args = base.to_vec();
    args.extend([
        "--validation",
        val.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--json",
    ]);
    let o = lusar(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["calibration_frames"]["used"], 188);
    // PLUS's own validation figure on this recording (its results file: 1.2468 mm), plus two standard errors of our
    // mean (sd / sqrt(points), ~0.03 mm over ~280 PRE3Ds): the CLI's result is at least as good as PLUS's, within
    // the noise of the figure itself.
    let plus_val = lusar_ultrasound::plus_results::read_calibration_result(&plus_result)
        .unwrap()
        .validation_error_mm
        .unwrap()
        .0;
    let ve = &v["validation_error"];
    let e = ve["trimmed_mean_95_mm"].as_f64().unwrap();
    let se = ve["sd_mm"].as_f64().unwrap() / ve["points"].as_f64().unwrap().sqrt();
    println!("validation PRE3D 95% trimmed {e:.4} mm (PLUS {plus_val}, standard error {se:.4})");
    assert!(
        e > 0.0 && e <= plus_val + 2.0 * se,
        "validation {e} mm vs PLUS {plus_val} + 2 × {se}"
    );
    let xml = std::fs::read_to_string(d.join("result.plus.xml")).unwrap();
    assert!(xml.contains("From=\"Image\" To=\"Probe\""));
    // outputs are not overwritten without --force
    assert_one_line_error(&lusar(&args), 2, "--force");

    // bad input: a truncated sequence names the file; a missing config; known scale without spacing
    let truncated = d.join("truncated.mha");
    let bytes = std::fs::read(&cal).unwrap();
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
    let mut bad = base.to_vec();
    bad[5] = truncated.to_str().unwrap();
    assert_one_line_error(&lusar(&bad), 2, "truncated.mha");
    let mut bad = base.to_vec();
    bad[3] = "/nonexistent/config.xml";
    assert_one_line_error(&lusar(&bad), 2, "config.xml");
    let mut bad = base.to_vec();
    bad.extend(["--scale", "known"]);
    assert_one_line_error(&lusar(&bad), 2, "--spacing");
}

#[test]
fn calibrate_ultrasound_writes_diagnostics_of_failed_frames() {
    use lusar_ultrasound::{Sequence, WriteOptions, read_sequence, write_sequence};
    let Some([config, cal, val]) = lusar_testdata::data_files([
        "plus-fcal-1.2/PlusDeviceSet_fCal_Sim_SpatialCalibration_1.2.xml",
        "plus-fcal-1.2/fCal_Test_Calibration_3NWires.igs.mha",
        "plus-fcal-1.2/fCal_Test_Validation_3NWires.igs.mha",
    ]) else {
        return;
    };
    let d = tmpdir("usdiag");
    // the validation sequence with frame 3 blanked: its segmentation must fail and be drawn
    let val = read_sequence(&val).unwrap();
    let mut edited = Sequence::new(val.width(), val.height(), val.pixel_type());
    for f in val.frames() {
        let blank = vec![0u8; f.image.len()];
        edited
            .push_frame(
                if f.index == 3 { &blank } else { f.image },
                f.fields.clone(),
            )
            .unwrap();
    }
    let edited_path = d.join("validation-edited.mha");
    write_sequence(&edited_path, &edited, &WriteOptions::default()).unwrap();
    let diag = d.join("diag");
    let o = lusar(&[
        "calibrate",
        "ultrasound",
        "--plus-config",
        config.to_str().unwrap(),
        "--calibration",
        cal.to_str().unwrap(),
        "--validation",
        edited_path.to_str().unwrap(),
        "--diagnostics",
        diag.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["validation_frames"]["used"], 93);
    assert_eq!(v["validation_frames"]["skipped"][0][0], 3);
    let png = std::fs::read(diag.join("validation_frame0003.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    assert_eq!(std::fs::read_dir(&diag).unwrap().count(), 1);
}

#[test]
fn detect_real_images_and_bad_input() {
    let Some([img, reference]) = lusar_testdata::data_files([
        "opencv-stereo/left01.jpg",
        "opencv-stereo/opencv-4.10-reference/corners_left/left01.txt",
    ]) else {
        return;
    };
    let d = tmpdir("detect");
    let draw = d.join("drawn");
    let o = lusar(&[
        "detect",
        "--board",
        "9x6",
        img.to_str().unwrap(),
        "--json",
        "--draw",
        draw.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["found"], true);
    assert_eq!(v["corners"].as_array().unwrap().len(), 54);
    assert_eq!(v["ids"][53], 53);
    // the corners agree with OpenCV's to well under a pixel
    let reference = std::fs::read_to_string(&reference).unwrap();
    let first: Vec<f64> = reference
        .lines()
        .next()
        .unwrap()
        .split_whitespace()
        .map(|x| x.parse().unwrap())
        .collect();
    let ours = [
        v["corners"][0][0].as_f64().unwrap(),
        v["corners"][0][1].as_f64().unwrap(),
    ];
    assert!(((ours[0] - first[0]).powi(2) + (ours[1] - first[1]).powi(2)).sqrt() < 0.5);
    assert!(draw.join("left01.detected.png").exists());
    // drawn images are not overwritten without --force
    let again = lusar(&[
        "detect",
        "--board",
        "9x6",
        img.to_str().unwrap(),
        "--draw",
        draw.to_str().unwrap(),
    ]);
    assert_one_line_error(&again, 2, "--force");
    // bad input
    assert_one_line_error(
        &lusar(&["detect", "--board", "9", img.to_str().unwrap()]),
        2,
        "--board",
    );
    assert_one_line_error(
        &lusar(&["detect", "--board", "1x6", img.to_str().unwrap()]),
        2,
        "1x6",
    );
    std::fs::write(d.join("not-an-image.png"), "hello").unwrap();
    assert_one_line_error(
        &lusar(&[
            "detect",
            "--board",
            "9x6",
            d.join("not-an-image.png").to_str().unwrap(),
        ]),
        2,
        "not-an-image.png",
    );
    assert_one_line_error(
        &lusar(&[
            "detect",
            "--board",
            "9x6",
            d.join("missing.png").to_str().unwrap(),
        ]),
        2,
        "missing.png",
    );
    // a wrong board size is "not found", exit 0
    let o = lusar(&["detect", "--board", "7x4", img.to_str().unwrap(), "--json"]);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["found"], false);
}
