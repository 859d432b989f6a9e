//! Bad input found by trying the CLI as a new user would (issue 17): each case is a row of docs/robustness.md and
//! is checked here for its exit code, its one-line message and what it leaves on disk.
//!
//! Exit codes: 2 bad usage or bad input (an unwritable output included), 1 a job that ran and failed, 0 done. No case
//! may panic (exit 101, "panicked" on stderr).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;

use lusar_camera::{CameraModel, IntrinsicParams};
use lusar_models::PhantomFiducials;
use lusar_models::marker_toml::{phantom_fiducials_to_toml, probe_marker_to_toml};
use nalgebra::{Isometry3, Point3, Vector3};

mod common;
use common::{assert_refused, lusar, s, stderr};

fn tmpdir(name: &str) -> PathBuf {
    lusar_testdata::scratch(name)
}

/// The names in a folder (recursively), sorted; a missing folder is empty.
fn files_in(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return out;
    };
    for e in entries {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(files_in(&p));
        } else {
            out.push(p.display().to_string());
        }
    }
    out.sort();
    out
}

/// Whether this process can create files in a folder without write permission (root, CAP_DAC_OVERRIDE): then a
/// permission test cannot fail the way it should, and is skipped with a printed note.
fn permissions_ignored(read_only_dir: &Path) -> bool {
    let probe = read_only_dir.join("probe");
    match std::fs::File::create(&probe) {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            println!(
                "NOTE: this process writes into read-only folders (root?): the permission part of this test is \
                 skipped"
            );
            true
        }
        Err(_) => false,
    }
}

fn read_only_dir(name: &str) -> PathBuf {
    use std::os::unix::fs::PermissionsExt;
    let d = tmpdir(name).join("ro");
    std::fs::create_dir_all(&d).unwrap();
    std::fs::set_permissions(&d, std::fs::Permissions::from_mode(0o555)).unwrap();
    d
}

/// A small virtual-lab dataset (one board frame per rig), written once for the tests that need its files
/// (plus-config.xml, probe.toml, fiducials.toml).
fn lab() -> &'static Path {
    static LAB: OnceLock<PathBuf> = OnceLock::new();
    LAB.get_or_init(|| {
        let d = tmpdir("lab").join("sim");
        let o = lusar(&[
            "simulate",
            "paper",
            "--out",
            s(&d),
            "--only",
            "board",
            "--max-frames",
            "1",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        d
    })
}

/// A camera and board poses whose corners are computed exactly, as another tool would give them.
fn camera() -> CameraModel {
    CameraModel::from_params(
        640,
        480,
        &IntrinsicParams::from_column_slice(&[
            500.0, 505.0, 320.0, 240.0, 0.0, -0.1, 0.01, 0.0, 0.0, 0.0,
        ]),
    )
    .unwrap()
}

/// A point file (CSV) of 4 views of a 9x6 board; `right` sees it from 5 units to the left camera's right.
fn points_csv(right: bool) -> String {
    let cam = camera();
    let mut csv = String::from("view,id,board_x,board_y,board_z,u,v\n");
    let tilts = [(0.3, 0.0), (-0.3, 0.1), (0.0, 0.35), (0.2, -0.3)];
    for (v, (ax, ay)) in tilts.iter().enumerate() {
        let pose = Isometry3::new(Vector3::new(-4.0, -3.0, 14.0), Vector3::new(*ax, *ay, 0.05));
        for id in 0..54u32 {
            let b = Point3::new(f64::from(id % 9), f64::from(id / 9), 0.0);
            let mut p = pose * b;
            if right {
                p.x -= 0.5;
            }
            let q = cam.project(&p).unwrap();
            csv.push_str(&format!("v{v},{id},{},{},0,{},{}\n", b.x, b.y, q.x, q.y));
        }
    }
    csv
}

/// An uncompressed MetaImage sequence of `n` frames of `w` x `h` pixels with both tracker transforms.
fn sequence(path: &Path, w: usize, h: usize, n: usize) {
    let mut text = format!(
        "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\nCompressedData = False\n\
         DimSize = {w} {h} {n}\nElementSpacing = 1 1 1\nElementType = MET_UCHAR\n"
    );
    for i in 0..n {
        for t in ["ProbeToTracker", "ReferenceToTracker"] {
            text += &format!(
                "Seq_Frame{i:04}_{t}Transform = 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n\
                 Seq_Frame{i:04}_{t}TransformStatus = OK\n"
            );
        }
        text += &format!("Seq_Frame{i:04}_Timestamp = {i}\nSeq_Frame{i:04}_ImageStatus = OK\n");
    }
    text += "ElementDataFile = LOCAL\n";
    let mut bytes = text.into_bytes();
    bytes.resize(bytes.len() + w * h * n, 0);
    std::fs::write(path, bytes).unwrap();
}

/// The OpenCV stereo sample's first left image, when the data is there.
fn real_jpeg() -> Option<Vec<u8>> {
    let p = lusar_testdata::data_file("opencv-stereo/left01.jpg")?;
    Some(std::fs::read(p).unwrap())
}

/// `jpeg` with its frame header's height and width replaced.
fn with_jpeg_size(jpeg: &[u8], w: u16, h: u16) -> Vec<u8> {
    let at = jpeg
        .windows(2)
        .position(|m| m == [0xFF, 0xC0] || m == [0xFF, 0xC2])
        .unwrap()
        + 5;
    let mut out = jpeg.to_vec();
    out[at..at + 2].copy_from_slice(&h.to_be_bytes());
    out[at + 2..at + 4].copy_from_slice(&w.to_be_bytes());
    out
}

#[test]
fn a_closed_stdout_pipe_ends_quietly_without_a_panic() {
    let d = tmpdir("pipe");
    std::fs::write(d.join("a.txt"), "0 0 0\n1 0 0\n0 1 0\n0 0 1\n").unwrap();
    let png = lusar_vision::GreyImage::filled(64, 48, 128)
        .unwrap()
        .encode_png()
        .unwrap();
    std::fs::write(d.join("grey.png"), png).unwrap();
    let sim = d.join("sim");
    let jobs: Vec<Vec<String>> = vec![
        vec![
            "simulate",
            "paper",
            "--out",
            s(&sim),
            "--only",
            "board",
            "--max-frames",
            "1",
        ],
        vec![
            "register",
            "--from",
            s(&d.join("a.txt")),
            "--to",
            s(&d.join("a.txt")),
        ],
        vec!["detect", "--board", "9x6", s(&d.join("grey.png"))],
    ]
    .into_iter()
    .map(|v| v.into_iter().map(String::from).collect())
    .collect();
    for args in jobs {
        // The reading end is closed before the process starts: its first write to stdout meets EPIPE.
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let o = Command::new(env!("CARGO_BIN_EXE_lusar"))
            .args(&args)
            .stdout(writer)
            .stderr(Stdio::piped())
            .output()
            .unwrap();
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(0), "{args:?}: {e}");
        assert!(!e.contains("panicked") && e.is_empty(), "{args:?}: {e}");
    }
    assert!(
        sim.join("apparatus.toml").is_file(),
        "the files are written before the summary"
    );
}

#[test]
fn board_sizes_that_overflow_are_refused_by_every_command() {
    let d = tmpdir("board");
    std::fs::write(d.join("px.txt"), "1 2\n3 4\n").unwrap();
    let rig = lab().join("missing-rig.json");
    for board in ["9223372036854775835x2", "4294967305x6"] {
        let o = lusar(&[
            "triangulate",
            "--rig",
            s(&rig),
            "--left",
            s(&d.join("px.txt")),
            "--right",
            s(&d.join("px.txt")),
            "--board",
            board,
        ]);
        let number = board.split('x').next().unwrap();
        assert_refused(&o, 2, &["--board", number, "from 2 to 1000"]);
        let o = lusar(&["detect", "--board", board, s(&d.join("px.txt"))]);
        assert_refused(&o, 2, &["--board", number]);
        let o = lusar(&[
            "calibrate",
            "camera",
            "--board",
            board,
            s(&d.join("px.txt")),
        ]);
        assert_refused(&o, 2, &["--board", number]);
    }
    // --image-size shares the parser.
    std::fs::write(d.join("p.csv"), points_csv(false)).unwrap();
    let o = lusar(&[
        "calibrate",
        "camera",
        "--points",
        s(&d.join("p.csv")),
        "--image-size",
        "4294967936x480",
    ]);
    assert_refused(&o, 2, &["--image-size", "width"]);
}

#[test]
fn truncated_lying_and_huge_images_are_errors_not_grey_fill() {
    let d = tmpdir("images");
    // PNG (made here): truncated, and a header claiming 60000x60000.
    let png = lusar_vision::GreyImage::filled(64, 48, 100)
        .unwrap()
        .encode_png()
        .unwrap();
    std::fs::write(d.join("cut.png"), &png[..png.len() / 2]).unwrap();
    let mut huge = png.clone();
    huge[16..24].copy_from_slice(&[0, 0, 0xEA, 0x60, 0, 0, 0xEA, 0x60]);
    std::fs::write(d.join("huge.png"), huge).unwrap();
    assert_refused(
        &lusar(&["detect", "--board", "9x6", s(&d.join("cut.png"))]),
        2,
        &["cut.png"],
    );
    assert_refused(
        &lusar(&["detect", "--board", "9x6", s(&d.join("huge.png"))]),
        2,
        &["huge.png"],
    );

    // JPEG (OpenCV's sample): the first 14000 bytes; its header claiming 8000x8000 or 60000x60000 over 640x480 data.
    let Some(jpeg) = real_jpeg() else { return };
    std::fs::write(d.join("half.jpg"), &jpeg[..14000]).unwrap();
    std::fs::write(d.join("big.jpg"), with_jpeg_size(&jpeg, 8000, 8000)).unwrap();
    std::fs::write(d.join("huge.jpg"), with_jpeg_size(&jpeg, 60000, 60000)).unwrap();
    assert_refused(
        &lusar(&["detect", "--board", "9x6", s(&d.join("half.jpg"))]),
        2,
        &["half.jpg"],
    );
    assert_refused(
        &lusar(&["detect", "--board", "9x6", s(&d.join("big.jpg"))]),
        2,
        &["big.jpg", "claims 8000x8000"],
    );
    assert_refused(
        &lusar(&["detect", "--board", "9x6", s(&d.join("huge.jpg"))]),
        2,
        &["huge.jpg", "60000x60000", "larger than lusar decodes"],
    );
    // The whole file is fine, and calibrate camera refuses the truncated one instead of using it as a view.
    std::fs::write(d.join("whole.jpg"), &jpeg).unwrap();
    let o = lusar(&["detect", "--board", "9x6", s(&d.join("whole.jpg"))]);
    assert!(o.status.success(), "{}", stderr(&o));
    let dir = lusar_testdata::data_file("opencv-stereo/left02.jpg").unwrap();
    let dir = dir.parent().unwrap();
    let mut args: Vec<String> = vec![
        "calibrate".into(),
        "camera".into(),
        "--board".into(),
        "9x6".into(),
    ];
    for i in [1, 2, 3, 4, 5, 6] {
        args.push(dir.join(format!("left{i:02}.jpg")).display().to_string());
    }
    args.push(d.join("half.jpg").display().to_string());
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    assert_refused(&lusar(&args), 2, &["half.jpg"]);
}

#[test]
fn drawings_of_images_with_one_stem_are_refused_up_front() {
    let d = tmpdir("stems");
    let png = lusar_vision::GreyImage::filled(64, 48, 100)
        .unwrap()
        .encode_png()
        .unwrap();
    for sub in ["a", "b"] {
        std::fs::create_dir_all(d.join(sub)).unwrap();
        std::fs::write(d.join(sub).join("x.png"), &png).unwrap();
    }
    let out = d.join("drawn");
    let (a, b) = (d.join("a/x.png"), d.join("b/x.png"));
    for force in [false, true] {
        let mut args = vec!["detect", "--board", "9x6", "--draw", s(&out), s(&a), s(&b)];
        if force {
            args.push("--force");
        }
        assert_refused(&lusar(&args), 2, &["a/x.png", "b/x.png", "x.detected.png"]);
        assert!(!out.exists(), "nothing is created");
    }
}

#[test]
fn calibration_reports_are_checked_before_computing() {
    let d = tmpdir("report");
    let (l, r) = (d.join("l.csv"), d.join("r.csv"));
    std::fs::write(&l, points_csv(false)).unwrap();
    std::fs::write(&r, points_csv(true)).unwrap();
    let common = ["--image-size", "640x480", "--fix-k3", "--fix-tangential"];

    // Mono: one of the report's charts exists; the refusal says --force, and nothing else is written.
    let report = d.join("mono");
    std::fs::create_dir_all(&report).unwrap();
    std::fs::write(report.join("view_rms.png"), "keep me").unwrap();
    let cal = d.join("cam.json");
    let mut args = vec!["calibrate", "camera", "--points", s(&l)];
    args.extend(common);
    args.extend(["--report", s(&report), "-o", s(&cal)]);
    assert_refused(
        &lusar(&args),
        2,
        &["view_rms.png", "exists", "pass --force"],
    );
    assert_eq!(
        files_in(&report),
        vec![s(&report.join("view_rms.png")).to_string()]
    );
    assert!(!cal.exists());
    args.push("--force");
    let o = lusar(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(files_in(&report).len() >= 4 && cal.is_file());

    // Stereo: a chart exists in right/; left/ must not be written either.
    let report = d.join("stereo");
    std::fs::create_dir_all(report.join("right")).unwrap();
    std::fs::write(report.join("right/coverage.png"), "keep me").unwrap();
    let mut args = vec![
        "calibrate",
        "stereo",
        "--left-points",
        s(&l),
        "--right-points",
        s(&r),
    ];
    args.extend(common);
    args.extend(["--report", s(&report), "--no-rectify"]);
    assert_refused(&lusar(&args), 2, &["right/coverage.png", "pass --force"]);
    assert_eq!(
        files_in(&report),
        vec![s(&report.join("right/coverage.png")).to_string()]
    );
}

#[test]
fn an_earlier_output_does_not_stay_when_a_later_one_fails() {
    let d = tmpdir("earlier");
    std::fs::write(d.join("l.csv"), points_csv(false)).unwrap();
    let cal = d.join("cam.json");
    // The ROS file's folder is missing: refused before computing, the calibration file not written.
    let o = lusar(&[
        "calibrate",
        "camera",
        "--points",
        s(&d.join("l.csv")),
        "--image-size",
        "640x480",
        "-o",
        s(&cal),
        "--ros",
        s(&d.join("missing/cam")),
    ]);
    assert_refused(&o, 2, &["missing/cam.yaml", "does not exist"]);
    // The system's reason once, not twice.
    assert_eq!(
        stderr(&o).matches("cannot write").count(),
        1,
        "{}",
        stderr(&o)
    );
    assert!(!cal.exists());

    // The ROS file's folder is read-only: the write fails after the calibration file was written, which is
    // removed again.
    let ro = read_only_dir("earlier-ro");
    if !permissions_ignored(&ro) {
        let o = lusar(&[
            "calibrate",
            "camera",
            "--points",
            s(&d.join("l.csv")),
            "--image-size",
            "640x480",
            "-o",
            s(&cal),
            "--ros",
            s(&ro.join("cam")),
        ]);
        assert_refused(&o, 2, &["cam.yaml"]);
        assert_eq!(
            stderr(&o).matches("cannot write").count(),
            1,
            "{}",
            stderr(&o)
        );
        assert!(!cal.exists(), "the earlier output was removed");
    }

    // --plus-xml naming -o's file: refused before anything is read.
    let out = d.join("us.json");
    let dotted = format!("{}/./us.json", d.display());
    let o = lusar(&[
        "calibrate",
        "ultrasound",
        "--plus-config",
        s(&d.join("none.xml")),
        "--calibration",
        s(&d.join("none.mha")),
        "-o",
        s(&out),
        "--plus-xml",
        &dotted,
    ]);
    assert_refused(&o, 2, &["--plus-xml", "same file"]);
    assert!(!out.exists());
}

#[test]
fn absurd_view_counts_are_refused_with_the_limit() {
    let d = tmpdir("views");
    std::fs::write(d.join("lab.toml"), "[board]\nviews = 100000000\n").unwrap();
    let out = d.join("out");
    let o = lusar(&[
        "simulate",
        s(&d.join("lab.toml")),
        "--out",
        s(&out),
        "--only",
        "board",
        "--max-frames",
        "1",
    ]);
    assert_refused(&o, 2, &["board.views", "MAX_BOARD_VIEWS"]);
    assert!(files_in(&out).is_empty());
}

#[test]
fn bad_input_is_exit_2_with_the_file_named() {
    let d = tmpdir("named");
    let config = std::fs::read_to_string(lab().join("plus-config.xml")).unwrap();
    sequence(&d.join("ok.mha"), 8, 8, 2);
    let cut = |from: &str, to: &str| {
        let a = config.find(from).unwrap();
        let b = config[a..].find(to).unwrap() + a + to.len();
        format!("{}{}", &config[..a], &config[b..])
    };
    for (name, xml, needle) in [
        (
            "nophantom.xml",
            cut("<PhantomDefinition>", "</PhantomDefinition>"),
            "PhantomDefinition",
        ),
        ("noseg.xml", cut("<Segmentation", "/>"), "Segmentation"),
        (
            "notransform.xml",
            cut("<Transform From=\"Phantom\"", "/>"),
            "PhantomToReference",
        ),
    ] {
        std::fs::write(d.join(name), xml).unwrap();
        let o = lusar(&[
            "calibrate",
            "ultrasound",
            "--plus-config",
            s(&d.join(name)),
            "--calibration",
            s(&d.join("ok.mha")),
        ]);
        assert_refused(&o, 2, &[name, needle]);
    }

    // Frames of no width or no height.
    std::fs::write(d.join("config.xml"), &config).unwrap();
    for (name, w, h) in [("w0.mha", 0, 8), ("h0.mha", 8, 0)] {
        sequence(&d.join(name), w, h, 2);
        let o = lusar(&[
            "calibrate",
            "ultrasound",
            "--plus-config",
            s(&d.join("config.xml")),
            "--calibration",
            s(&d.join(name)),
        ]);
        assert_refused(&o, 2, &[name, "DimSize"]);
    }

    // An empty picked-fiducials file (a header only, and no bytes at all).
    std::fs::write(d.join("rig.yaml"), rig_yaml()).unwrap();
    std::fs::write(
        d.join("fid.toml"),
        phantom_fiducials_to_toml(&PhantomFiducials::paper()),
    )
    .unwrap();
    std::fs::write(d.join("header.csv"), "name,left_u,left_v,right_u,right_v\n").unwrap();
    std::fs::write(d.join("empty.csv"), "").unwrap();
    for name in ["header.csv", "empty.csv"] {
        let o = lusar(&[
            "track",
            "phantom",
            "--rig",
            s(&d.join("rig.yaml")),
            "--fiducials",
            s(&d.join("fid.toml")),
            "--picked",
            s(&d.join(name)),
        ]);
        assert_refused(&o, 2, &[name, "0 picked fiducial"]);
    }

    // simulate --out into a read-only folder.
    let ro = read_only_dir("named-ro");
    if !permissions_ignored(&ro) {
        let o = lusar(&[
            "simulate",
            "paper",
            "--out",
            s(&ro),
            "--only",
            "board",
            "--max-frames",
            "1",
        ]);
        assert_refused(&o, 2, &["cannot write", "apparatus.toml"]);
        assert!(files_in(&ro).is_empty());
    }
}

/// A stereo rig in OpenCV's FileStorage YAML (as `lusar track` reads it).
fn rig_yaml() -> &'static str {
    "%YAML:1.0
---
image_width: 640
image_height: 480
M1: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 500., 0., 319.5, 0., 500., 239.5, 0., 0., 1. ]
D1: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
M2: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 500., 0., 319.5, 0., 500., 239.5, 0., 0., 1. ]
D2: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
R: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]
T: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -5., 0., 0. ]
"
}

#[test]
fn messages_name_the_option_and_the_cure() {
    let d = tmpdir("messages");
    std::fs::write(d.join("rig.yaml"), rig_yaml()).unwrap();
    std::fs::write(
        d.join("probe.toml"),
        probe_marker_to_toml(&lusar_models::ProbeMarker::paper()),
    )
    .unwrap();
    let png = lusar_vision::GreyImage::filled(64, 48, 100)
        .unwrap()
        .encode_png()
        .unwrap();
    std::fs::write(d.join("f.png"), png).unwrap();
    let (rig, marker, frame) = (d.join("rig.yaml"), d.join("probe.toml"), d.join("f.png"));
    let track = |extra: &[&str]| {
        let mut args = vec![
            "track",
            "--rig",
            s(&rig),
            "--marker",
            s(&marker),
            "--left",
            s(&frame),
            "--right",
            s(&frame),
        ];
        args.extend(extra);
        lusar(&args)
    };
    for (extra, flag) in [
        (vec!["--sigma=-1"], "--sigma"),
        (vec!["--sigma", "0"], "--sigma"),
        (vec!["--huber", "0"], "--huber"),
        (vec!["--huber=-2"], "--huber"),
        (vec!["--huber", "NaN"], "--huber"),
    ] {
        let o = track(&extra);
        assert_refused(&o, 2, &[flag]);
        assert!(!stderr(&o).contains("probe.toml"), "{}", stderr(&o));
    }
    let fiducials = d.join("fid.toml");
    std::fs::write(
        &fiducials,
        phantom_fiducials_to_toml(&PhantomFiducials::paper()),
    )
    .unwrap();
    std::fs::write(d.join("picked.csv"), "F1,1,2,3,4\nF2,5,6,7,8\nF3,9,1,2,3\n").unwrap();
    let o = lusar(&[
        "track",
        "phantom",
        "--rig",
        s(&rig),
        "--fiducials",
        s(&fiducials),
        "--picked",
        s(&d.join("picked.csv")),
        "--sigma=-0.3",
    ]);
    assert_refused(&o, 2, &["--sigma"]);
    assert!(!stderr(&o).contains("picked.csv"), "{}", stderr(&o));

    // Corners at x = 600 with --image-size 10x10: refused, naming the view and the size.
    std::fs::write(d.join("p.csv"), points_csv(false)).unwrap();
    let o = lusar(&[
        "calibrate",
        "camera",
        "--points",
        s(&d.join("p.csv")),
        "--image-size",
        "10x10",
    ]);
    assert_refused(&o, 2, &["outside the 10x10 image", "view v0"]);

    // A refused overwrite says --force, whichever library refused it.
    std::fs::write(d.join("exists.json"), "keep").unwrap();
    let o = lusar(&[
        "track",
        "phantom",
        "--rig",
        s(&d.join("rig.yaml")),
        "--fiducials",
        s(&d.join("none.toml")),
        "--picked",
        s(&d.join("none.csv")),
        "-o",
        s(&d.join("exists.json")),
    ]);
    assert_refused(&o, 2, &["exists.json exists; pass --force"]);
}

/// Starts `lusar simulate` on the whole paper dataset, sends `signal` once it is writing, and checks that it ends
/// as the signal would end it, says so, and leaves no temporary file.
fn interrupted(signal: &str, signal_number: i32) {
    use std::os::unix::process::ExitStatusExt;
    let d = tmpdir(&format!("signal-{signal}"));
    let out = d.join("sim");
    let mut child = Command::new(env!("CARGO_BIN_EXE_lusar"))
        .args(["simulate", "paper", "--out", s(&out)])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait (bounded) until it writes into its part folders: a temporary file seen, or a first frame written.
    let writing = |files: &[String]| {
        files
            .iter()
            .any(|f| f.contains(".tmp-") || f.ends_with(".png"))
    };
    for _ in 0..6000 {
        if writing(&files_in(&out)) || child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let sent = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    let status = child.wait().unwrap();
    let mut e = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut e).unwrap();
    assert_eq!(status.signal(), Some(signal_number), "{status:?}: {e}");
    assert!(e.contains(&format!("interrupted by {signal}")), "{e}");
    let left: Vec<String> = files_in(&out)
        .into_iter()
        .filter(|f| f.contains(".tmp-"))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
    let _ = std::io::stderr().flush();
}

#[test]
fn sigint_and_sigterm_leave_no_temporary_files() {
    interrupted("SIGINT", 2);
    interrupted("SIGTERM", 15);
}
