//! Bad input to `lusar overlay` and `lusar serve` (the rows of `docs/robustness.md` for them): one line on stderr,
//! exit 2, no panic, nothing written, an existing output kept.

use std::net::TcpListener;

mod common;
use common::{assert_refused, lusar, s, stderr};

#[test]
fn overlay_refuses_bad_input_before_any_work() {
    let d = lusar_testdata::scratch("ar-bad-overlay");
    let out = d.join("out");
    let base = |extra: &[&str], left: &[&str], right: &[&str]| {
        let mut a = vec![
            "overlay",
            "--rig",
            "rig.json",
            "--marker",
            "probe.toml",
            "--us-calibration",
            "cal.json",
            "--ultrasound",
            "us.mha",
            "--out",
        ];
        a.push(s(&out));
        a.extend_from_slice(extra);
        a.push("--left");
        a.extend_from_slice(left);
        a.push("--right");
        a.extend_from_slice(right);
        lusar(&a)
    };
    let o = base(&[], &["l0.png", "l1.png"], &["r0.png"]);
    assert_refused(&o, 2, &["2 left images but 1 right images"]);
    let o = base(&["--alpha", "0"], &["l0.png"], &["r0.png"]);
    assert_refused(&o, 2, &["--alpha must be in (0, 1]"]);
    let o = base(&["--sphere-radius", "0"], &["l0.png"], &["r0.png"]);
    assert_refused(&o, 2, &["--sphere-radius must be a positive length"]);
    // An existing output is kept: refused before any input is read (the inputs do not even exist).
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("left_0000.png"), b"mine").unwrap();
    let o = base(&[], &["l0.png"], &["r0.png"]);
    assert_refused(&o, 2, &["left_0000.png", "--force"]);
    assert_eq!(std::fs::read(out.join("left_0000.png")).unwrap(), b"mine");
    std::fs::remove_file(out.join("left_0000.png")).unwrap();
    // A missing input is named.
    let o = base(&[], &["l0.png"], &["r0.png"]);
    assert_refused(&o, 2, &["rig.json"]);
    assert!(
        std::fs::read_dir(&out).unwrap().next().is_none(),
        "nothing written"
    );
}

#[test]
fn serve_refuses_bad_options_and_a_port_in_use() {
    for (args, needle) in [
        (
            vec!["serve", "--sim", "--fps", "0"],
            "--fps must be above 0",
        ),
        (
            vec!["serve", "--sim", "--queue", "0"],
            "--queue must be from 1",
        ),
        (
            vec!["serve", "--sim", "--max-clients", "0"],
            "--max-clients must be from 1",
        ),
        (
            vec!["serve", "--sim", "--duration=-3"],
            "--duration must be a positive number",
        ),
    ] {
        assert_refused(&lusar(&args), 2, &[needle]);
    }
    // --track without the calibration and the sequence is a usage error (clap's, several lines, exit 2).
    let o = lusar(&["serve", "--track", "t.json"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!stderr(&o).contains("panicked"));
    // A port another program holds: refused, naming the option.
    let holder = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = holder.local_addr().unwrap().port().to_string();
    let o = lusar(&["serve", "--sim", "--port", &port, "--frames", "1"]);
    assert_refused(&o, 2, &["--listen/--port"]);
}
