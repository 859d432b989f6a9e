//! A full disk (a 200 KiB tmpfs) and a full stdout (`/dev/full`): a clear error, and no partial output under a
//! final name; and the same inputs giving the same bytes whatever the number of threads.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use common::{lusar, s, stderr};

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lusar-disk-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut v = Vec::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        v.push(p.clone());
        if p.is_dir() {
            v.extend(files_under(&p));
        }
    }
    v.sort();
    v
}

/// A small tmpfs, unmounted when dropped; `None` where mounting is not allowed (not root).
struct SmallDisk(PathBuf);

impl SmallDisk {
    fn mount(name: &str) -> Option<Self> {
        let d = scratch(name);
        let ok = Command::new("mount")
            .args(["-t", "tmpfs", "-o", "size=200k", "tmpfs", s(&d)])
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|st| st.success());
        ok.then_some(Self(d))
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

#[test]
fn a_full_disk_is_a_clear_error_and_leaves_the_folder_as_it_was() {
    let Some(disk) = SmallDisk::mount("full") else {
        println!("SKIP: a full disk needs a 200 KiB tmpfs, and mounting one needs root here");
        return;
    };
    let d = &disk.0;
    std::fs::write(d.join("user.txt"), "a file of the user's\n").unwrap();
    let before = files_under(d);

    // simulate: a multi-file job; the first PNG pair fills the disk.
    let o = lusar(&[
        "simulate",
        "paper",
        "--out",
        s(&d.join("sim")),
        "--only",
        "board",
        "--max-frames",
        "1",
    ]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains("No space left on device") && e.trim_end().lines().count() == 1,
        "{e}"
    );
    assert!(!e.contains("panicked"), "{e}");
    assert_eq!(
        files_under(d),
        before,
        "simulate left files on the full disk: {e}"
    );

    // detect --draw: drawings bigger than the disk.
    let lab = scratch("lab");
    let o = lusar(&[
        "simulate",
        "paper",
        "--out",
        s(&lab),
        "--only",
        "board",
        "--max-frames",
        "4",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let board = lab.join("wide/board");
    let o = lusar(&[
        "detect",
        "--board",
        "7x9",
        "--draw",
        s(&d.join("drawn")),
        s(&board.join("left_00.png")),
        s(&board.join("left_01.png")),
    ]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("No space left on device"), "{e}");
    assert_eq!(
        files_under(d),
        before,
        "detect --draw left files on the full disk: {e}"
    );

    // calibrate camera and stereo with a report: the calibration fits, the report's PNGs do not.
    let lefts: Vec<String> = (0..4)
        .map(|i| s(&board.join(format!("left_0{i}.png"))).to_string())
        .collect();
    let rights: Vec<String> = (0..4)
        .map(|i| s(&board.join(format!("right_0{i}.png"))).to_string())
        .collect();
    let (cal, rep) = (d.join("cal.json"), d.join("report"));
    let mut args = vec!["calibrate", "camera", "--board", "7x9", "--square", "5"];
    args.extend(lefts.iter().map(String::as_str));
    args.extend(["-o", s(&cal), "--report", s(&rep)]);
    let o = lusar(&args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("No space left on device"), "{e}");
    assert_eq!(
        files_under(d),
        before,
        "calibrate camera --report left files on the full disk: {e}"
    );
    let mut args = vec![
        "calibrate",
        "stereo",
        "--board",
        "7x9",
        "--square",
        "5",
        "--left",
    ];
    args.extend(lefts.iter().map(String::as_str));
    args.push("--right");
    args.extend(rights.iter().map(String::as_str));
    let rig = d.join("rig.json");
    args.extend(["-o", s(&rig), "--report", s(&rep)]);
    let o = lusar(&args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("No space left on device"), "{e}");
    assert_eq!(
        files_under(d),
        before,
        "calibrate stereo --report left files on the full disk: {e}"
    );
    assert_eq!(
        std::fs::read_to_string(d.join("user.txt")).unwrap(),
        "a file of the user's\n"
    );
}

#[test]
fn a_full_stdout_is_a_clear_error_not_a_panic() {
    let lab = scratch("stdout-lab");
    let o = lusar(&[
        "simulate",
        "paper",
        "--out",
        s(&lab),
        "--only",
        "board",
        "--max-frames",
        "1",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let Ok(full) = std::fs::OpenOptions::new().write(true).open("/dev/full") else {
        println!("SKIP: no /dev/full here");
        return;
    };
    let o = Command::new(env!("CARGO_BIN_EXE_lusar"))
        .args([
            "detect",
            "--board",
            "7x9",
            s(&lab.join("wide/board/left_00.png")),
        ])
        .stdout(full)
        .output()
        .unwrap();
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert_eq!(
        e.trim_end(),
        "lusar: error: cannot write to stdout: No space left on device (os error 28)"
    );
}

/// Runs `args` with `threads` rayon threads and returns every file under `dir` with its bytes.
fn run_with_threads(args: &[&str], threads: usize) -> Vec<u8> {
    let o = Command::new(env!("CARGO_BIN_EXE_lusar"))
        .args(args)
        .env("RAYON_NUM_THREADS", threads.to_string())
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{args:?} with {threads} threads: {}",
        stderr(&o)
    );
    o.stdout
}

fn tree_bytes(dir: &Path) -> Vec<(String, Vec<u8>)> {
    files_under(dir)
        .into_iter()
        .filter(|p| p.is_file())
        .map(|p| {
            (
                p.strip_prefix(dir).unwrap().display().to_string(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect()
}

#[test]
fn outputs_are_byte_identical_across_thread_counts() {
    // One folder for every run (the records name their input files), emptied between runs.
    let mut trees = Vec::new();
    for threads in [1, 2, 3] {
        let d = scratch("threads");
        run_with_threads(
            &[
                "simulate",
                "paper",
                "--seed",
                "3",
                "--out",
                s(&d.join("sim")),
                "--only",
                "board",
                "--only",
                "calibration",
                "--max-frames",
                "3",
            ],
            threads,
        );
        let board = d.join("sim/wide/board");
        let cal = d.join("sim/wide/calibration");
        let imgs = |dir: &Path, side: &str| -> Vec<String> {
            (0..3)
                .map(|i| s(&dir.join(format!("{side}_0{i}.png"))).to_string())
                .collect()
        };
        let (bl, br) = (imgs(&board, "left"), imgs(&board, "right"));
        let mut args = vec![
            "calibrate",
            "stereo",
            "--board",
            "7x9",
            "--square",
            "5",
            "--left",
        ];
        args.extend(bl.iter().map(String::as_str));
        args.push("--right");
        args.extend(br.iter().map(String::as_str));
        let rig = d.join("out/rig.json");
        std::fs::create_dir_all(rig.parent().unwrap()).unwrap();
        args.extend(["-o", s(&rig)]);
        run_with_threads(&args, threads);
        let (cl, cr) = (imgs(&cal, "left"), imgs(&cal, "right"));
        let marker = d.join("sim/probe.toml");
        let mut args = vec!["track", "--rig", s(&rig), "--marker", s(&marker), "--left"];
        args.extend(cl.iter().map(String::as_str));
        args.push("--right");
        args.extend(cr.iter().map(String::as_str));
        let track = d.join("out/track.json");
        args.extend(["-o", s(&track)]);
        run_with_threads(&args, threads);
        trees.push((threads, tree_bytes(&d)));
    }
    let (_, first) = &trees[0];
    assert!(first.len() > 20, "{} files", first.len());
    for (threads, other) in &trees[1..] {
        assert_eq!(first.len(), other.len());
        for ((name, a), (name_b, b)) in first.iter().zip(other) {
            assert_eq!(name, name_b);
            assert!(a == b, "{name} differs between 1 thread and {threads}");
        }
    }
}
