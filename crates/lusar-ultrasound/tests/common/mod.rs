//! Helpers shared by the integration tests: the data directory and scratch directories.
#![allow(dead_code)]

use std::path::PathBuf;

/// `$LUSAR_DATA`, or `shared/data` beside the repository. `None` (after printing `SKIP: <what>`) when absent.
pub fn data_dir(what: &str) -> Option<PathBuf> {
    let dir = std::env::var_os("LUSAR_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"))
        });
    if dir.is_dir() {
        Some(dir)
    } else {
        println!("SKIP: {what} (set LUSAR_DATA)");
        None
    }
}

/// A data file, or `None` (after printing `SKIP`) when the data directory or the file is absent.
pub fn data_file(rel: &str) -> Option<PathBuf> {
    let p = data_dir(rel)?.join(rel);
    if p.is_file() {
        Some(p)
    } else {
        println!("SKIP: {rel} (set LUSAR_DATA)");
        None
    }
}

/// A fresh, empty scratch directory for one test.
pub fn scratch(tag: &str) -> PathBuf {
    static COUNTER: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("lusar-us-{}-{n}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The numbers of the header line `key = ...` (MetaImage), read directly from the file's text.
pub fn header_numbers(bytes: &[u8], key: &str) -> Vec<f64> {
    let text = String::from_utf8_lossy(&bytes[..bytes.len().min(4 << 20)]);
    let line = text
        .lines()
        .find(|l| l.split('=').next().map(str::trim) == Some(key))
        .unwrap_or_else(|| panic!("no line {key}"));
    line.split_once('=')
        .unwrap()
        .1
        .split_whitespace()
        .map(|t| t.parse().unwrap())
        .collect()
}
