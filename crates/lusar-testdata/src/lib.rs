//! # lusar-testdata
//!
//! The one place where tests and benchmarks find the shared real datasets (OpenCV's stereo sample, PLUS's N-wire
//! recordings) and make scratch folders. A dev-dependency only: nothing in a library depends on it.
//!
//! ## The rule
//! - The data folder is `$LUSAR_DATA`, or `shared/data` beside the repository (`../shared/data` from the workspace
//!   root) when the variable is not set.
//! - **`LUSAR_DATA` set:** every file a test asks for must exist. A missing folder or file is a test failure
//!   (a panic naming the path), never a silent pass: CI sets the variable, so in CI every real-data test runs.
//! - **`LUSAR_DATA` not set:** a test whose data is present beside the repository runs; one whose data is absent
//!   prints `SKIP: <what> (set LUSAR_DATA)` and returns early ([`data_file`] gives `None`).
//!
//! Panicking is this crate's way of failing a test; it is never linked into a library or a binary.
#![deny(missing_docs)]

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// The environment variable naming the data folder.
pub const DATA_VAR: &str = "LUSAR_DATA";

/// The default data folder, relative to the workspace root.
const DEFAULT_FROM_WORKSPACE: &str = "../shared/data";

/// The workspace root (this crate sits at `crates/lusar-testdata`).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Whether `LUSAR_DATA` is set (then missing data fails instead of skipping).
pub fn required() -> bool {
    std::env::var_os(DATA_VAR).is_some()
}

/// The data folder: `Some` when it exists. With `LUSAR_DATA` set and the folder missing, panics; without it and
/// the default folder missing, prints `SKIP: <what> (set LUSAR_DATA)` and gives `None`.
pub fn data_dir(what: &str) -> Option<PathBuf> {
    match std::env::var_os(DATA_VAR) {
        Some(d) => {
            let d = PathBuf::from(d);
            assert!(
                d.is_dir(),
                "{DATA_VAR}={} is not a folder (needed for {what})",
                d.display()
            );
            Some(d)
        }
        None => {
            let d = workspace_root().join(DEFAULT_FROM_WORKSPACE);
            if d.is_dir() {
                Some(d)
            } else {
                println!("SKIP: {what} (set {DATA_VAR})");
                None
            }
        }
    }
}

/// A file (or folder) of the data folder, by its path relative to it (`"plus-fcal-1.2/x.mha"`). `None` (after
/// printing `SKIP`) only when `LUSAR_DATA` is not set and the file is absent; with `LUSAR_DATA` set, a missing
/// file panics.
pub fn data_file(rel: &str) -> Option<PathBuf> {
    let p = data_dir(rel)?.join(rel);
    if p.exists() {
        Some(p)
    } else if required() {
        panic!(
            "{DATA_VAR} is set but {} is missing: the real-data test cannot run",
            p.display()
        );
    } else {
        println!("SKIP: {rel} (set {DATA_VAR})");
        None
    }
}

/// Like [`data_file`] for several files that a test needs together: all of them, or `None` after one `SKIP`.
pub fn data_files<const N: usize>(rels: [&str; N]) -> Option<[PathBuf; N]> {
    let mut out: [PathBuf; N] = std::array::from_fn(|_| PathBuf::new());
    for (o, rel) in out.iter_mut().zip(rels) {
        *o = data_file(rel)?;
    }
    Some(out)
}

/// A fresh, empty folder under the system's temporary folder, unique to this process and call. Tests write here
/// and nowhere else.
pub fn scratch(tag: &str) -> PathBuf {
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("lusar-test-{}-{n}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    if let Err(e) = std::fs::create_dir_all(&dir) {
        panic!("cannot create scratch folder {}: {e}", dir.display());
    }
    dir
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scratch_folders_are_fresh_and_distinct() {
        let a = scratch("a");
        let b = scratch("a");
        assert_ne!(a, b);
        assert!(a.is_dir() && b.is_dir());
        assert_eq!(std::fs::read_dir(&a).unwrap().count(), 0);
    }

    #[test]
    fn a_missing_file_skips_or_fails_by_the_rule() {
        let rel = "no-such-dataset/never-there.bin";
        if required() {
            let r = std::panic::catch_unwind(|| data_file(rel));
            assert!(r.is_err(), "with {DATA_VAR} set, a missing file must fail");
        } else {
            assert_eq!(data_file(rel), None);
        }
    }
}
