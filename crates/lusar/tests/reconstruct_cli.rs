//! `lusar reconstruct`: exit codes, one-line errors, nothing overwritten. (Its results on the virtual lab are
//! checked in `chain_virtual_lab.rs`, which reconstructs the pinhead from tracked poses.)

use std::process::Output;

mod common;
use common::{lusar, s};

fn assert_one_line_error(o: &Output, code: i32, needles: &[&str]) {
    let e = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(code), "stderr: {e}");
    assert_eq!(e.trim_end().lines().count(), 1, "one line: {e:?}");
    for n in needles {
        assert!(e.contains(n), "{e:?} should mention {n:?}");
    }
}

#[test]
fn bad_arguments_and_files_are_refused_in_one_line() {
    let d = lusar_testdata::scratch("reconstruct-cli");
    let (seq, track, cal) = (d.join("us.mha"), d.join("t.json"), d.join("cal.json"));
    let base = |extra: &[&str]| {
        let mut a = vec![
            "reconstruct",
            "--sequence",
            s(&seq),
            "--track",
            s(&track),
            "--us-calibration",
            s(&cal),
        ];
        a.extend_from_slice(extra);
        lusar(&a)
    };
    // Missing inputs: the tracking record is read first and named.
    assert_one_line_error(&base(&[]), 2, &["t.json"]);
    // Bad numbers are refused before any file is read.
    assert_one_line_error(&base(&["--reference", "1,2"]), 2, &["--reference"]);
    assert_one_line_error(&base(&["--reference", "1,2,nan"]), 2, &["--reference"]);
    assert_one_line_error(&base(&["--sphere-radius=-1"]), 2, &["--sphere-radius"]);
    assert_one_line_error(&base(&["--elevation-sd=-0.1"]), 2, &["--elevation-sd"]);
    // A tracking record that is not one.
    std::fs::write(
        &track,
        "{\"format\": \"lusar-us-calibration\", \"version\": 1}",
    )
    .unwrap();
    assert_one_line_error(&base(&[]), 2, &["t.json", "format"]);
    // An existing output is kept.
    let out = d.join("points.json");
    std::fs::write(&out, "keep").unwrap();
    assert_one_line_error(&base(&["-o", s(&out)]), 2, &["points.json", "--force"]);
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "keep");
}
