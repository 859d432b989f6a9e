//! End-to-end tests of the `lusar` binary: exit codes, one-line errors, outputs that never clobber.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn lusar(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lusar"))
        .args(args)
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lusar-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The real datasets: `LUSAR_DATA`, or `../shared/data` seen from the workspace root.
pub fn data_dir() -> Option<PathBuf> {
    let d = std::env::var_os("LUSAR_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"));
    d.is_dir().then_some(d)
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

#[test]
fn help_and_version_for_every_subcommand() {
    let o = lusar(&["--version"]);
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains(env!("CARGO_PKG_VERSION")));
    for sub in [
        vec!["--help"],
        vec!["register", "--help"],
        vec!["triangulate", "--help"],
    ] {
        let o = lusar(&sub);
        assert!(o.status.success(), "{sub:?}");
        assert!(
            String::from_utf8_lossy(&o.stdout).contains("Usage"),
            "{sub:?}"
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
    let args = [
        "register",
        "--from",
        d.join("b.txt").to_str().unwrap(),
        "--to",
        d.join("a.csv").to_str().unwrap(),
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
