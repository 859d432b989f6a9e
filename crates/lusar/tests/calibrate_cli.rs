//! `lusar calibrate camera` / `lusar calibrate stereo`: the whole command on OpenCV's stereo sample, point files,
//! outputs that read back, and bad input that names the problem.
//!
//! Data through `lusar-testdata`: with `LUSAR_DATA` set a missing file fails; unset and absent, tests print `SKIP`.

use std::path::{Path, PathBuf};
use std::process::Output;

use lusar_camera::{CalibratedCamera, CalibratedRig};

mod common;
use common::{lusar, stderr};

/// OpenCV's regression RMS on the left images (upstream `test_calibration.py`, SOURCE.md).
const OPENCV_LEFT_RMS: f64 = 0.196334638034;
/// OpenCV's best RMS on the same 13 left images: its corners refined with a 7x7 cornerSubPix window (issue 3: the
/// calibration decides which corners are better).
const OPENCV_BEST_LEFT_RMS: f64 = 0.1837;
/// OpenCV's regression K (fx, fy, cx, cy) and its tolerance: L1 norm < 10.
const OPENCV_LEFT_K: [f64; 4] = [532.80992189, 532.93346422, 342.4952186, 233.8879292];
const OPENCV_K_L1_TOLERANCE: f64 = 10.0;
/// stereoCalibrate's T (squares) on these pairs (SOURCE.md): x within this of it.
const OPENCV_TX: f64 = -3.32812;
const TX_TOLERANCE: f64 = 0.01;
const PAIRS: [u32; 13] = [1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14];

fn tmpdir(name: &str) -> PathBuf {
    lusar_testdata::scratch(name)
}

/// OpenCV's stereo sample folder (`lusar-testdata`: with `LUSAR_DATA` set a missing image fails).
fn stereo_dir() -> Option<PathBuf> {
    let first = lusar_testdata::data_file("opencv-stereo/left01.jpg")?;
    Some(first.parent()?.to_path_buf())
}

/// One side's 13 images; each must exist (a missing one fails when `LUSAR_DATA` is set).
fn images(dir: &Path, side: &str) -> Vec<String> {
    PAIRS
        .iter()
        .map(|i| {
            let p = dir.join(format!("{side}{i:02}.jpg"));
            assert!(p.is_file(), "missing {}", p.display());
            p.display().to_string()
        })
        .collect()
}

fn assert_one_line_error(o: &Output, code: i32, needle: &str) {
    assert_eq!(o.status.code(), Some(code), "stderr: {}", stderr(o));
    let e = stderr(o);
    let lines: Vec<&str> = e.trim_end().lines().collect();
    assert_eq!(lines.len(), 1, "error must be one line: {e:?}");
    assert!(e.contains(needle), "{e:?} should mention {needle:?}");
}

#[test]
fn camera_from_images_matches_opencv_and_writes_every_format() {
    let Some(dir) = stereo_dir() else { return };
    let out = tmpdir("camera");
    let json = out.join("left.json");
    let yml = out.join("left.yml");
    let report = out.join("report");
    let mut args = vec![
        "calibrate",
        "camera",
        "--board",
        "9x6",
        "--reject-k",
        "0",
        "--json",
    ];
    let imgs = images(&dir, "left");
    args.extend(imgs.iter().map(String::as_str));
    let (j, y, r) = (
        json.display().to_string(),
        yml.display().to_string(),
        report.display().to_string(),
    );
    let mut a1 = args.clone();
    a1.extend(["-o", &j, "--report", &r]);
    let o = lusar(&a1);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let rms = summary["rms_px"].as_f64().unwrap();
    println!("calibrate camera (own corners): RMS {rms:.5} px (OpenCV {OPENCV_LEFT_RMS})");
    assert!(rms <= OPENCV_LEFT_RMS, "RMS {rms}");
    assert!(
        rms <= OPENCV_BEST_LEFT_RMS,
        "RMS {rms} above OpenCV's best {OPENCV_BEST_LEFT_RMS}"
    );
    let k = ["fx", "fy", "cx", "cy"].map(|n| summary[n].as_f64().unwrap());
    let l1: f64 = k
        .iter()
        .zip(OPENCV_LEFT_K)
        .map(|(a, b)| (a - b).abs())
        .sum();
    assert!(l1 < OPENCV_K_L1_TOLERANCE, "K L1 {l1}");
    for n in ["fx", "fy", "cx", "cy"] {
        let s = summary["sigma"][n].as_f64().unwrap();
        assert!(s > 0.0 && s < 2.0, "sigma {n} = {s}");
    }
    // The file reads back to the printed values, with its uncertainty.
    let cam = CalibratedCamera::read_json(&json).unwrap();
    assert_eq!(cam.model.to_params()[0], summary["fx"].as_f64().unwrap());
    assert!(cam.intrinsic_covariance.is_some());
    for png in [
        "residuals.png",
        "view_rms.png",
        "coverage.png",
        "uncertainty.png",
    ] {
        assert!(report.join(png).is_file(), "{png}");
    }
    // Never overwrite without --force; with it, the OpenCV YAML form.
    let o = lusar(&a1);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("exists"), "{}", stderr(&o));
    let mut a2 = args.clone();
    a2.extend(["-o", &y]);
    let o = lusar(&a2);
    assert!(o.status.success(), "{}", stderr(&o));
    let back = CalibratedCamera::read_opencv_yaml(&yml).unwrap();
    assert_eq!(back.model, cam.model);
}

#[test]
fn stereo_from_images_gives_the_baseline_with_sigmas() {
    let Some(dir) = stereo_dir() else { return };
    let out = tmpdir("stereo");
    let rig = out.join("rig.json");
    let ros = out.join("cam");
    let (l, r) = (images(&dir, "left"), images(&dir, "right"));
    let mut args = vec!["calibrate", "stereo", "--board", "9x6", "--json", "--left"];
    args.extend(l.iter().map(String::as_str));
    args.push("--right");
    args.extend(r.iter().map(String::as_str));
    let (rp, rosp) = (rig.display().to_string(), ros.display().to_string());
    args.extend(["-o", &rp, "--ros", &rosp]);
    let o = lusar(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let tx = s["t"][0].as_f64().unwrap();
    println!("calibrate stereo: RMS {} px, T {}", s["rms_px"], s["t"]);
    assert!((tx - OPENCV_TX).abs() < TX_TOLERANCE, "tx {tx}");
    let st = s["sigma_t"][0].as_f64().unwrap();
    assert!(st > 0.0 && st < 0.01, "sigma tx {st}");
    let back = CalibratedRig::read_json(&rig).unwrap();
    assert!(back.rectification.is_some() && back.pose_covariance.is_some());
    assert!(out.join("cam_left.yaml").is_file() && out.join("cam_right.yaml").is_file());
}

#[test]
fn point_files_calibrate_and_bad_ones_name_file_and_line() {
    // A synthetic camera seen from 4 views: corners computed exactly, as another tool would give them.
    let out = tmpdir("points");
    let cam = lusar_camera::CameraModel::from_params(
        640,
        480,
        &lusar_camera::IntrinsicParams::from_column_slice(&[
            500.0, 505.0, 320.0, 240.0, 0.0, -0.1, 0.01, 0.0, 0.0, 0.0,
        ]),
    )
    .unwrap();
    let mut csv = String::from("view,id,board_x,board_y,board_z,u,v\n");
    let tilts = [(0.3, 0.0), (-0.3, 0.1), (0.0, 0.35), (0.2, -0.3)];
    for (v, (ax, ay)) in tilts.iter().enumerate() {
        let pose = nalgebra::Isometry3::new(
            nalgebra::Vector3::new(-4.0, -3.0, 14.0),
            nalgebra::Vector3::new(*ax, *ay, 0.05),
        );
        for id in 0..54u32 {
            let b = nalgebra::Point3::new(f64::from(id % 9), f64::from(id / 9), 0.0);
            let q = cam.project(&(pose * b)).unwrap();
            csv.push_str(&format!("v{v},{id},{},{},0,{},{}\n", b.x, b.y, q.x, q.y));
        }
    }
    let good = out.join("good.csv");
    std::fs::write(&good, &csv).unwrap();
    let g = good.display().to_string();
    let o = lusar(&[
        "calibrate",
        "camera",
        "--points",
        &g,
        "--image-size",
        "640x480",
        "--json",
        "--fix-k3",
        "--fix-tangential",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!((s["fx"].as_f64().unwrap() - 500.0).abs() < 1e-6, "{s}");
    assert!((s["dist"][0].as_f64().unwrap() + 0.1).abs() < 1e-8, "{s}");

    // A NaN on line 5: the error names the file and the line.
    let mut lines: Vec<&str> = csv.lines().collect();
    let nan = "v0,3,3,0,0,NaN,100".to_string();
    lines[4] = &nan;
    let bad = out.join("nan.csv");
    std::fs::write(&bad, lines.join("\n") + "\n").unwrap();
    let o = lusar(&[
        "calibrate",
        "camera",
        "--points",
        &bad.display().to_string(),
        "--image-size",
        "640x480",
    ]);
    assert_one_line_error(&o, 2, "nan.csv:5");

    // Truncated mid-line: refused with the file and line.
    let cut = out.join("cut.csv");
    std::fs::write(&cut, &csv[..csv.len() - 7]).unwrap();
    let o = lusar(&[
        "calibrate",
        "camera",
        "--points",
        &cut.display().to_string(),
        "--image-size",
        "640x480",
    ]);
    assert_one_line_error(&o, 2, "cut.csv");

    // Two views only: too few, said so.
    let two: String = csv
        .lines()
        .filter(|l| !l.starts_with("v2,") && !l.starts_with("v3,"))
        .map(|l| format!("{l}\n"))
        .collect();
    let p2 = out.join("two.csv");
    std::fs::write(&p2, two).unwrap();
    let o = lusar(&[
        "calibrate",
        "camera",
        "--points",
        &p2.display().to_string(),
        "--image-size",
        "640x480",
    ]);
    assert_one_line_error(&o, 2, "view");
}

#[test]
fn stereo_refuses_unpaired_images_and_unknown_formats() {
    let Some(dir) = stereo_dir() else { return };
    let (l, r) = (images(&dir, "left"), images(&dir, "right"));
    let mut args = vec!["calibrate", "stereo", "--board", "9x6", "--left"];
    args.extend(l.iter().map(String::as_str));
    args.push("--right");
    args.extend(r[..12].iter().map(String::as_str));
    assert_one_line_error(&lusar(&args), 2, "pair up");

    let out = tmpdir("formats");
    let bad = out.join("rig.txt").display().to_string();
    let mut args = vec!["calibrate", "camera", "--board", "9x6", "-o", &bad];
    args.extend(l.iter().map(String::as_str));
    assert_one_line_error(&lusar(&args), 2, "extension");
}

/// OpenCV's own corners of its stereo sample, as its tools store them (one `x y` text file per view), renamed the way
/// scope recordings name frames (`left-1001.txt`, `right-1001.txt`); `skip` right views left out.
fn opencv_corner_folders(tag: &str, skip: &[&str]) -> Option<(PathBuf, PathBuf)> {
    let first =
        lusar_testdata::data_file("opencv-stereo/opencv-4.10-reference/corners_left/left01.txt")?;
    let reference = first.parent()?.parent()?.to_path_buf();
    let d = tmpdir(tag);
    let (l, r) = (d.join("L"), d.join("R"));
    std::fs::create_dir_all(&l).unwrap();
    std::fs::create_dir_all(&r).unwrap();
    for (side, out) in [("left", &l), ("right", &r)] {
        for e in std::fs::read_dir(reference.join(format!("corners_{side}"))).unwrap() {
            let p = e.unwrap().path();
            let number = p
                .file_stem()
                .unwrap()
                .to_str()
                .unwrap()
                .trim_start_matches(side)
                .to_string();
            if side == "right" && skip.contains(&number.as_str()) {
                continue;
            }
            std::fs::copy(&p, out.join(format!("{side}-10{number}.txt"))).unwrap();
        }
    }
    Some((l, r))
}

#[test]
fn folders_of_opencv_text_files_calibrate_and_pair_views_by_frame_number() {
    let Some((l, r)) = opencv_corner_folders("txt-all", &[]) else {
        println!("SKIP: OpenCV's reference corners (set LUSAR_DATA)");
        return;
    };
    let run = |l: &Path, r: &Path| {
        lusar(&[
            "calibrate",
            "stereo",
            "--left-points",
            l.to_str().unwrap(),
            "--right-points",
            r.to_str().unwrap(),
            "--board",
            "9x6",
            "--square",
            "1",
            "--image-size",
            "640x480",
        ])
    };
    let all = run(&l, &r);
    let out = String::from_utf8_lossy(&all.stdout).to_string();
    assert!(all.status.success(), "{}", stderr(&all));
    assert!(out.contains("13 of 13 pairs"), "{out}");
    // OpenCV 4.10's stereoCalibrate on the same corners gives T = [-3.32812, 0.03736, 0.01481] squares with the
    // intrinsics fixed; lusar's free joint fit lands within a hundredth of a square in x.
    let t_line = out
        .lines()
        .find(|l| l.starts_with("right_from_left: T"))
        .unwrap();
    let tx: f64 = t_line
        .split('[')
        .nth(1)
        .unwrap()
        .split_whitespace()
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!((tx + 3.328).abs() < 0.01, "{t_line}");
    // One right view missing: its left view is left out, by name, and the rest still pair frame by frame.
    let (l, r) = opencv_corner_folders("txt-missing", &["05"]).unwrap();
    let some = run(&l, &r);
    let e = stderr(&some);
    assert!(some.status.success(), "{e}");
    assert!(String::from_utf8_lossy(&some.stdout).contains("12 of 12 pairs"));
    assert!(e.contains("left out: left-1005"), "{e}");
    // Mono from a folder, and the board it needs.
    let mono = lusar(&[
        "calibrate",
        "camera",
        "--points",
        l.to_str().unwrap(),
        "--board",
        "9x6",
        "--image-size",
        "640x480",
    ]);
    assert!(mono.status.success(), "{}", stderr(&mono));
    assert!(String::from_utf8_lossy(&mono.stdout).contains("13 of 13 views"));
    let no_board = lusar(&[
        "calibrate",
        "camera",
        "--points",
        l.to_str().unwrap(),
        "--image-size",
        "640x480",
    ]);
    assert_eq!(no_board.status.code(), Some(2));
    assert!(
        stderr(&no_board).contains("needs --board"),
        "{}",
        stderr(&no_board)
    );
}
