//! The CI run of every fuzz target (short), the seeds' validity, the harness's own ability to find a panic, and
//! the regression inputs (every input a campaign once found, under `regressions/<target>/`).

use std::path::Path;
use std::time::Duration;

use lusar_fuzz::runner::Outcome;
use lusar_fuzz::{CampaignConfig, TARGETS, Target, execute, run_campaign};

/// Time per target in CI: 12 targets in well under a minute of the test run, in the unoptimised test profile.
const CI_SECONDS_PER_TARGET: f64 = 2.0;

#[test]
fn every_seed_is_accepted_by_its_parser() {
    for t in TARGETS {
        let seeds = (t.seeds)();
        assert!(!seeds.is_empty(), "{}: no seeds", t.name);
        for (i, s) in seeds.iter().enumerate() {
            assert_eq!(
                execute(t, s),
                Outcome::Accepted,
                "{}: seed {i} ({} bytes) is not accepted: the campaign would start from broken files",
                t.name,
                s.len()
            );
        }
    }
}

#[test]
fn every_target_runs_briefly_without_a_panic() {
    let mut failures = Vec::new();
    for t in TARGETS {
        let config = CampaignConfig {
            seed: 17,
            duration: Duration::from_secs_f64(CI_SECONDS_PER_TARGET),
            ..CampaignConfig::default()
        };
        let r = run_campaign(t, &config, |_| {}).expect("no careful mode");
        println!(
            "{:<18} {:>7} executions, {:>5.1} % accepted, slowest {:.1} ms",
            t.name,
            r.executions,
            100.0 * r.accepted as f64 / r.executions.max(1) as f64,
            r.slowest.0.as_secs_f64() * 1e3
        );
        assert!(
            r.executions > 100,
            "{}: only {} executions",
            t.name,
            r.executions
        );
        assert!(r.accepted > 0, "{}: no mutated input was accepted", t.name);
        for p in &r.panics {
            // Kept for a look, and to be added to regressions/ once fixed.
            let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
                .join("fuzz-findings")
                .join(t.name);
            let _ = std::fs::create_dir_all(&dir);
            let file = dir.join(format!("panic-{}.bin", p.iteration));
            let _ = std::fs::write(&file, &p.input);
            failures.push(format!(
                "{}: iteration {} panicked at {}: {} (input in {})",
                t.name,
                p.iteration,
                p.location,
                p.message,
                file.display()
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

fn panics_on_nan(data: &[u8]) -> bool {
    if data.windows(3).any(|w| w == b"NaN") {
        panic!("a planted bug");
    }
    false
}

fn no_seeds() -> Vec<Vec<u8>> {
    vec![b"width = 640\nheight = 480\n".to_vec()]
}

static PLANTED: Target = Target {
    name: "planted",
    about: "a parser with a planted bug",
    dictionary: &[],
    fix_up: None,
    seeds: no_seeds,
    run: panics_on_nan,
};

#[test]
fn a_planted_panic_is_found_with_its_input_and_location() {
    let config = CampaignConfig {
        iterations: Some(20_000),
        duration: Duration::from_secs(60),
        ..CampaignConfig::default()
    };
    let r = run_campaign(&PLANTED, &config, |_| {}).expect("no careful mode");
    assert_eq!(r.panics.len(), 1, "{:?}", r.panics);
    let p = &r.panics[0];
    assert!(p.location.contains("short_run.rs"), "{}", p.location);
    assert_eq!(p.message, "a planted bug");
    assert!(p.input.windows(3).any(|w| w == b"NaN"));
    assert!(p.count >= 1);
}

#[test]
fn every_regression_input_is_refused_or_accepted_without_a_panic() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("regressions");
    let mut replayed = 0;
    for t in TARGETS {
        let Ok(entries) = std::fs::read_dir(root.join(t.name)) else {
            continue;
        };
        for e in entries.flatten() {
            let bytes = std::fs::read(e.path()).expect("readable regression file");
            let outcome = execute(t, &bytes);
            assert!(
                !matches!(outcome, Outcome::Panicked(..)),
                "{}: {} {:?}",
                t.name,
                e.path().display(),
                outcome
            );
            replayed += 1;
        }
    }
    println!("{replayed} regression inputs replayed");
}
