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
