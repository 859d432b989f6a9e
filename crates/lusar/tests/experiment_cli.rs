//! `lusar experiment paper` as a user runs it: the tables on stdout (`--json`), the three files in `--out`, and bad
//! input refused with a one-line message, exit code 2 and nothing written or changed.

mod common;
use common::{lusar, s, stderr};

#[test]
fn the_paper_study_writes_its_tables_and_refuses_to_overwrite_them() {
    let dir = lusar_testdata::scratch("experiment-cli");
    let out = dir.join("study");
    let o = lusar(&["experiment", "paper", "--out", s(&out), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let json: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(json["format"], "lusar-paper-study");
    // Tables 1 (twice), 2, 3 (three times) and the discussion, each with its rows, ours beside the paper's.
    let tables = json["tables"].as_array().unwrap();
    assert_eq!(tables.len(), 7);
    for t in tables {
        for row in t["rows"].as_array().unwrap() {
            assert!(
                row["paper_method"]["mean_mm"].as_f64().unwrap() > 0.0,
                "{row}"
            );
            assert!(row["best"]["mean_mm"].as_f64().unwrap() > 0.0, "{row}");
        }
    }
    let md = std::fs::read_to_string(out.join("tables.md")).unwrap();
    assert!(
        md.contains("## Table 1: accuracy against the reference"),
        "{md}"
    );
    assert!(
        md.contains("| narrow / narrow, 15 poses | 3.3 ± 0.9 |"),
        "{md}"
    );
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(file["tables"], json["tables"]);
    // The figures, as PNG.
    for png in ["accuracy.png", "axes.png", "poses.png"] {
        let bytes = std::fs::read(out.join(png)).unwrap();
        assert!(
            bytes.starts_with(b"\x89PNG\r\n\x1a\n") && bytes.len() > 10_000,
            "{png}"
        );
    }
    // The recorded study reads back as the study that ran.
    let back = lusar_experiments::StudyConfig::read_toml(out.join("study.toml")).unwrap();
    assert_eq!(back, lusar_experiments::StudyConfig::paper());

    // A second run refuses to overwrite, before any work, and leaves the files as they were.
    let before = std::fs::read(out.join("results.json")).unwrap();
    let o = lusar(&["experiment", "paper", "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("tables.md") && e.contains("--force"), "{e}");
    assert_eq!(e.trim().lines().count(), 1, "{e}");
    assert_eq!(std::fs::read(out.join("results.json")).unwrap(), before);
}

#[test]
fn bad_study_input_is_refused_in_one_line() {
    let dir = lusar_testdata::scratch("experiment-cli-bad");
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "seed = 3\n[errors]\nclick_px = \"one\"\n").unwrap();
    let out = dir.join("never");
    let o = lusar(&["experiment", "paper", "--config", s(&bad), "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("bad.toml") && e.contains("line 3"), "{e}");
    assert_eq!(e.trim().lines().count(), 1, "{e}");
    assert!(!out.exists());

    let o = lusar(&["experiment", "paper", "--trials", "0"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = lusar(&["experiment", "paper", "--budget"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let missing = dir.join("missing.toml");
    let o = lusar(&["experiment", "paper", "--apparatus", s(&missing)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("missing.toml"), "{}", stderr(&o));
}

/// A closed stdout (`lusar experiment paper --json | true`) ends the job quietly, after its files are written.
#[test]
fn a_closed_stdout_keeps_the_written_tables_and_does_not_panic() {
    let out = lusar_testdata::scratch("experiment-pipe").join("study");
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_lusar"))
        .args(["experiment", "paper", "--json", "--out", s(&out)])
        .stdout(writer)
        .stderr(std::process::Stdio::piped())
        .output()
        .unwrap();
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    for f in ["tables.md", "results.json", "study.toml"] {
        assert!(out.join(f).is_file(), "{f} missing after a closed stdout");
    }
}
