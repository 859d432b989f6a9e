//! The supervisor (`lusar-fuzz run`) recovers the input that kills a child process: a child made to abort at a
//! chosen iteration (the self-test variable) leaves exactly that iteration's input as a finding, and the campaign
//! goes on after it.

use std::process::Command;

use lusar_fuzz::mutate::Mutator;
use lusar_fuzz::runner::SELFTEST_ABORT_VAR;

#[test]
fn a_child_killed_mid_campaign_leaves_the_killing_input_and_the_campaign_goes_on() {
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz-supervisor");
    let _ = std::fs::remove_dir_all(&out);
    let abort_at = 3000u64;
    let run = Command::new(env!("CARGO_BIN_EXE_lusar-fuzz"))
        .args(["run", "--seconds", "3", "--seed", "5", "--out"])
        .arg(&out)
        .arg("points")
        .env(SELFTEST_ABORT_VAR, abort_at.to_string())
        .output()
        .expect("lusar-fuzz runs");
    let stdout = String::from_utf8_lossy(&run.stdout);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(
        run.status.code(),
        Some(1),
        "a finding is exit 1\n{stdout}\n{stderr}"
    );
    let kept = out.join("points").join(format!("abort-{abort_at}.bin"));
    let bytes = std::fs::read(&kept)
        .unwrap_or_else(|e| panic!("{}: {e}\n{stdout}\n{stderr}", kept.display()));
    let t = lusar_fuzz::find("points").expect("target");
    let seeds = (t.seeds)();
    let expected = Mutator::for_iteration(5, abort_at, &seeds, t.dictionary).input(t.fix_up);
    assert_eq!(bytes, expected, "the kept input is iteration {abort_at}'s");
    let note = std::fs::read_to_string(out.join("points").join(format!("abort-{abort_at}.txt")))
        .expect("the note");
    assert!(note.contains("self-test abort"), "{note}");
    assert!(stdout.contains("| points |"), "{stdout}");
    // The campaign went on after the killing input: more executions than the abort point.
    let row = stdout
        .lines()
        .find(|l| l.starts_with("| points |"))
        .expect("row");
    let executions: u64 = row
        .split('|')
        .nth(3)
        .and_then(|c| c.trim().parse().ok())
        .expect("count");
    assert!(executions > abort_at, "{row}");
}

use std::path::Path;
