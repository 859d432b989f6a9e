//! What every CLI test does: run the `lusar` binary, read its stderr, pass paths as arguments. Each test file uses
//! what it needs (so the rest is dead code in that file's test binary).
#![allow(dead_code)]

use std::path::Path;
use std::process::{Command, Output};

/// Runs `lusar` with `args` and waits for it.
pub fn lusar(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lusar"))
        .args(args)
        .output()
        .unwrap()
}

/// The run's stderr as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

/// A path as an argument.
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// One line on stderr, the exit code, every needle in the line, and no panic.
pub fn assert_refused(o: &Output, code: i32, needles: &[&str]) {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(code), "stderr: {e}");
    assert!(!e.contains("panicked"), "{e}");
    assert_eq!(
        e.trim_end().lines().count(),
        1,
        "error must be one line: {e:?}"
    );
    for n in needles {
        assert!(e.contains(n), "{e:?} should mention {n:?}");
    }
}

/// Starts `lusar serve` with `args` (its stdout piped), reads its stderr up to the "listening on" line and returns
/// the process and the address it listens on.
pub fn spawn_serve(args: &[&str]) -> (std::process::Child, String) {
    use std::io::{BufRead, BufReader};
    let mut child = Command::new(env!("CARGO_BIN_EXE_lusar"))
        .arg("serve")
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    let addr = loop {
        line.clear();
        assert!(
            err.read_line(&mut line).unwrap() > 0,
            "serve ended before listening"
        );
        if let Some(rest) = line.strip_prefix("lusar serve: listening on ") {
            break rest.split_whitespace().next().unwrap().to_string();
        }
    };
    // Keep draining stderr so that the server never blocks on a full pipe.
    std::thread::spawn(move || {
        let mut sink = String::new();
        while err.read_line(&mut sink).is_ok_and(|n| n > 0) {
            sink.clear();
        }
    });
    (child, addr)
}
