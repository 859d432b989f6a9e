//! File writing shared by every lusar crate.
//!
//! ## Atomic writes
//! [`write_atomic`] and [`write_atomic_with`] write into a temporary file beside the target (same folder, so the
//! final step is a rename on one file system), sync it, then move it into place: a reader never sees half a file,
//! and a failure or crash leaves the old file (or none) and no temporary behind. Without `overwrite` the final step
//! is a hard link, which fails if the target exists, so an existing file is never replaced, even when another
//! process creates it between the check and the write (on file systems without hard links a rename after the
//! existence check is the fallback). Temporary names are `.{name}.tmp-{pid}-{n}`, unique per process and call,
//! so concurrent writers (threads of one process, or several processes) never share one.
//!
//! ## Interruption
//! Every temporary file in flight is listed in a process-wide registry from just before it is created until it is
//! moved into place or removed. [`remove_temporaries`] deletes every listed file and refuses writes from then on;
//! a program's SIGINT/SIGTERM handler calls it before exiting, so an interrupted run leaves no `.name.tmp-*` behind
//! (this crate installs no handler itself: that is the program's choice).
//!
//! ## Causes
//! [`Cause`]: another library's error kept as the source of an error enum that must stay `Clone + PartialEq`.
//!
//! ## Record files
//! [`record`]: the `format` / `version` header every lusar record file starts with, its JSON text, and the
//! [`record::Record`] trait through which every record type is written and read the same way.
//!
//! ## Conventions
//! Errors name the target path; callers wrap [`WriteError`] in their own crate's error type.

#![deny(missing_docs)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

mod cause;
pub mod record;

pub use cause::Cause;

use std::fs::{self, File, OpenOptions};
use std::io::{BufWriter, ErrorKind, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Mutex, MutexGuard};

/// Why a file could not be written.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// The target exists and overwriting was not asked for.
    #[error("{} exists (not overwritten)", path.display())]
    Exists {
        /// The target.
        path: PathBuf,
    },
    /// The target is not a file path (no file name).
    #[error("{} is not a file path", path.display())]
    NotAFile {
        /// The target.
        path: PathBuf,
    },
    /// The operating system refused a step.
    #[error("cannot write {}: {source}", path.display())]
    Io {
        /// The target.
        path: PathBuf,
        /// The system's error.
        source: std::io::Error,
    },
}

impl WriteError {
    /// The target the error is about.
    pub fn path(&self) -> &Path {
        match self {
            WriteError::Exists { path }
            | WriteError::NotAFile { path }
            | WriteError::Io { path, .. } => path,
        }
    }
}

static COUNTER: AtomicU64 = AtomicU64::new(0);

/// Temporary files in flight (created and not yet moved into place or removed).
static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());
/// Set by [`remove_temporaries`]: no temporary file is created after it.
static STOPPED: AtomicBool = AtomicBool::new(false);

/// The registry, even if a thread panicked while holding it (a list of paths cannot be left inconsistent).
fn live() -> MutexGuard<'static, Vec<PathBuf>> {
    LIVE.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Creates the temporary file `tmp` and lists it, in one step under the registry's lock, so that
/// [`remove_temporaries`] sees every temporary file that exists. Refused once writes have been stopped.
fn create_listed(tmp: &Path) -> std::io::Result<File> {
    let mut list = live();
    if STOPPED.load(Ordering::SeqCst) {
        return Err(std::io::Error::new(
            ErrorKind::Interrupted,
            "interrupted: no more files are written",
        ));
    }
    let file = OpenOptions::new().write(true).create_new(true).open(tmp)?;
    list.push(tmp.to_path_buf());
    Ok(file)
}

/// Takes `tmp` off the registry (it was moved into place or removed).
fn unlist(tmp: &Path) {
    live().retain(|p| p != tmp);
}

/// Removes every temporary file in flight and stops further writes (each is refused with an `Interrupted` I/O
/// error); returns how many files were removed. For a signal handler: call it, then end the process. A write
/// whose temporary is removed under it fails at its final step (the rename or link finds no file), so no
/// half-written file can reach its final name.
pub fn remove_temporaries() -> usize {
    let mut list = live();
    STOPPED.store(true, Ordering::SeqCst);
    let mut removed = 0;
    for p in list.drain(..) {
        if fs::remove_file(&p).is_ok() {
            removed += 1;
        }
    }
    removed
}

fn temp_path(target: &Path) -> Result<PathBuf, WriteError> {
    let name = target.file_name().ok_or_else(|| WriteError::NotAFile {
        path: target.to_path_buf(),
    })?;
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    Ok(target.with_file_name(format!(
        ".{}.tmp-{}-{n}",
        name.to_string_lossy(),
        std::process::id()
    )))
}

/// Writes `bytes` to `target` atomically (see the crate documentation). Refuses with [`WriteError::Exists`] when
/// `target` exists and `overwrite` is false.
pub fn write_atomic(target: &Path, bytes: &[u8], overwrite: bool) -> Result<(), WriteError> {
    write_atomic_with(target, overwrite, |w| w.write_all(bytes))
}

/// Writes `target` atomically through `write`, which gets a buffered writer on the temporary file (for large
/// outputs produced piece by piece). Refuses with [`WriteError::Exists`] when `target` exists and `overwrite` is
/// false; an error from `write` removes the temporary file and is returned as [`WriteError::Io`].
pub fn write_atomic_with(
    target: &Path,
    overwrite: bool,
    write: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
) -> Result<(), WriteError> {
    if !overwrite && target.exists() {
        return Err(WriteError::Exists {
            path: target.to_path_buf(),
        });
    }
    let tmp = temp_path(target)?;
    let result = place(target, &tmp, overwrite, write);
    unlist(&tmp);
    result
}

/// The steps of [`write_atomic_with`] after the temporary file's name is chosen.
fn place(
    target: &Path,
    tmp: &Path,
    overwrite: bool,
    write: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
) -> Result<(), WriteError> {
    let exists = || WriteError::Exists {
        path: target.to_path_buf(),
    };
    let io = |source| WriteError::Io {
        path: target.to_path_buf(),
        source,
    };
    let result = (|| {
        let file = create_listed(tmp)?;
        let mut w = BufWriter::new(file);
        write(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()
    })();
    if let Err(e) = result {
        // Best effort: the temporary file is ours; the error reported is the write's.
        let _ = fs::remove_file(tmp);
        return Err(io(e));
    }
    let placed = if overwrite {
        fs::rename(tmp, target)
    } else {
        match fs::hard_link(tmp, target) {
            Ok(()) => fs::remove_file(tmp),
            Err(e) if e.kind() == ErrorKind::AlreadyExists => {
                let _ = fs::remove_file(tmp);
                return Err(exists());
            }
            // File systems without hard links: the existence check above is the best there is.
            Err(_) => fs::rename(tmp, target),
        }
    };
    placed.map_err(|e| {
        let _ = fs::remove_file(tmp);
        io(e)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("lusar-io-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    fn leftovers(d: &Path) -> Vec<String> {
        fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains(".tmp-"))
            .collect()
    }

    #[test]
    fn writes_and_refuses_to_overwrite() {
        let d = dir("overwrite");
        let p = d.join("a.txt");
        write_atomic(&p, b"one", false).unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"one");
        let e = write_atomic(&p, b"two", false).unwrap_err();
        assert!(matches!(e, WriteError::Exists { .. }), "{e}");
        assert_eq!(e.path(), p);
        assert_eq!(fs::read(&p).unwrap(), b"one", "the old file is kept");
        write_atomic(&p, b"three", true).unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"three");
        assert!(leftovers(&d).is_empty());
    }

    #[test]
    fn a_failed_write_leaves_the_old_file_and_no_temporary() {
        let d = dir("failed");
        let p = d.join("b.bin");
        write_atomic(&p, b"old", false).unwrap();
        let e = write_atomic_with(&p, true, |w| {
            w.write_all(b"half")?;
            Err(std::io::Error::other("disk full"))
        })
        .unwrap_err();
        assert!(
            e.to_string().contains("disk full") && e.to_string().contains("b.bin"),
            "{e}"
        );
        assert_eq!(fs::read(&p).unwrap(), b"old");
        assert!(leftovers(&d).is_empty());
    }

    #[test]
    fn bad_targets_are_named() {
        let d = dir("bad");
        let missing = d.join("no/such/dir/c.txt");
        let e = write_atomic(&missing, b"x", false).unwrap_err();
        assert!(
            matches!(e, WriteError::Io { .. }) && e.to_string().contains("c.txt"),
            "{e}"
        );
        let e = write_atomic(Path::new("/"), b"x", true).unwrap_err();
        assert!(matches!(e, WriteError::NotAFile { .. }), "{e}");
    }

    #[test]
    fn stopping_removes_temporaries_in_flight_and_refuses_later_writes() {
        // Runs in its own process state: the stop is process-wide, so this test is the only one that stops, and
        // it runs in a child process of the test binary (the other tests keep writing).
        if std::env::var_os("LUSAR_IO_STOP_CHILD").is_none() {
            let exe = std::env::current_exe().unwrap();
            let o = std::process::Command::new(exe)
                .args([
                    "--exact",
                    "tests::stopping_removes_temporaries_in_flight_and_refuses_later_writes",
                    "--nocapture",
                ])
                .env("LUSAR_IO_STOP_CHILD", "1")
                .output()
                .unwrap();
            assert!(
                o.status.success(),
                "child: {}",
                String::from_utf8_lossy(&o.stdout)
            );
            assert!(
                String::from_utf8_lossy(&o.stdout).contains("1 passed"),
                "the child ran no test"
            );
            return;
        }
        let d = dir("stop");
        let p = d.join("big.bin");
        let (seen_tx, seen_rx) = std::sync::mpsc::channel();
        let (go_tx, go_rx) = std::sync::mpsc::channel::<()>();
        let writer = std::thread::spawn({
            let p = p.clone();
            move || {
                write_atomic_with(&p, false, |w| {
                    w.write_all(b"first half")?;
                    w.flush()?;
                    seen_tx.send(()).unwrap();
                    go_rx.recv().unwrap();
                    w.write_all(b"second half")
                })
            }
        });
        seen_rx.recv().unwrap();
        assert_eq!(leftovers(&d).len(), 1, "the temporary exists mid-write");
        assert_eq!(remove_temporaries(), 1);
        assert!(leftovers(&d).is_empty(), "the temporary was removed");
        go_tx.send(()).unwrap();
        let e = writer.join().unwrap().unwrap_err();
        assert!(matches!(e, WriteError::Io { .. }), "{e}");
        assert!(!p.exists(), "nothing reached the final name");
        let e = write_atomic(&d.join("later.txt"), b"x", false).unwrap_err();
        assert!(e.to_string().contains("interrupted"), "{e}");
        assert!(leftovers(&d).is_empty() && !d.join("later.txt").exists());
    }

    #[test]
    fn concurrent_writers_never_share_a_temporary() {
        let d = dir("threads");
        std::thread::scope(|s| {
            for t in 0..8 {
                let d = &d;
                s.spawn(move || {
                    for k in 0..20 {
                        let bytes = vec![t as u8; 1000 + k];
                        write_atomic(&d.join("same.bin"), &bytes, true).unwrap();
                    }
                });
            }
        });
        let got = fs::read(d.join("same.bin")).unwrap();
        assert!(
            got.iter().all(|&b| b == got[0]),
            "a file mixed from two writers"
        );
        assert!(leftovers(&d).is_empty());
    }
}
