//! The paper's study end to end on the virtual lab (`lusar_experiments::run_trials`): twenty trials of the whole
//! protocol from rendered pixels, with the paper's error model, and the paper's findings asserted on the means over
//! the trials (a single trial's phantom registration can land anywhere in its wide distribution):
//!
//! - the paper's method reproduces the paper's findings: narrow/narrow is worse than wide/narrow (Table 1), and the
//!   uncorrected focus change gives errors of the order of 20 mm (Table 3);
//! - lusar's best beats the paper's method in every correctly calibrated accuracy cell, against the truth, paired
//!   over the trials with the 95 % interval below 0 (the must-show);
//! - the goal: lusar's best with the laparoscope alone (narrow/narrow) is at or below the paper's method with the
//!   second camera (wide/narrow), against the truth;
//! - Table 3 with the focus setting chosen from the marker (issue 15): the refocused setting chosen, the automatic
//!   rows as accurate as the correctly calibrated ones, the stale setting flagged, correctly calibrated frames not;
//! - the joint bundle adjustment alone (`+bundle`) corrects most of the clicked fiducials' registration error that
//!   the paper's method carries into every narrow/narrow calibration.
//!
//! Run with `--nocapture` for the trials' tables.

use lusar_experiments::StudyConfig;
use lusar_experiments::study::report::{Figure, trials_markdown};
use lusar_experiments::study::trials::{CellKey, TrialsResult, run_trials};
use lusar_experiments::study::{RigRole, STAGES, TABLE_3_AUTOMATIC};

/// Trials run (seeds 1..=20): the issue's own count for the paired comparison of the columns (lusar's best against
/// the paper's method at 160 mm, wide/narrow, is -0.43 mm [-0.85, -0.01]: four trials cannot show it).
const TRIALS: usize = 20;
/// Table 3's stale rows must be at least this far off (mm): the paper has 19-20 mm; a lab without the focus model
/// gives ~2-3 mm (the correctly calibrated rows).
const STALE_MIN_MM: f64 = 10.0;
/// ... and at most this (mm): a focus model twice too strong would give ~40 mm.
const STALE_MAX_MM: f64 = 30.0;
/// The bundle adjustment alone must at least halve the paper's method's narrow/narrow error (20 trials: 3.15 to
/// 1.04 mm; seeds 1-4: 3.27 to 1.37 mm): the registration of the clicked fiducials it corrects is most of that error.
const BUNDLE_GAIN: f64 = 0.5;
/// Issue 15's must-shows in Table 3's scenario: the refocused setting chosen in at least this share of the frames
/// given a setting, ...
const MIN_RIGHT_SETTING_SHARE: f64 = 0.99;
/// ... the automatic rows' accuracy within this fraction of the correctly calibrated rows', ...
const AUTOMATIC_WITHIN: f64 = 0.10;
/// ... the stale setting alone flagged in at least this share of the scored frames, and correctly calibrated frames
/// in under this share.
const MIN_STALE_DETECTION: f64 = 0.99;
const MAX_FALSE_ALARMS: f64 = 0.01;
/// Fewest board views of 20 each rig calibration must use: the solver's 3-MAD view rejection drops up to three
/// good views of the wide rig (seed 3: 17 used, RMS 0.037 px); a detector or solver that loses a quarter of the
/// views is broken.
const MIN_VIEWS_USED: usize = 15;

fn key(table: u8, cal: RigRole, size: usize, focus: Option<u32>) -> CellKey {
    CellKey {
        table,
        calibration_rig: cal,
        tracking_rig: RigRole::Narrow,
        size,
        focus,
    }
}

fn mean(t: &TrialsResult, k: &CellKey, f: Figure, best: bool) -> f64 {
    let c = t
        .cell(k, f)
        .unwrap_or_else(|| panic!("no cell {k:?} {f:?}"));
    if best {
        c.best.mean
    } else {
        c.paper_method.mean
    }
}

#[test]
fn the_paper_study_reproduces_the_papers_findings_and_lusar_does_better() {
    let config = StudyConfig::paper();
    let t = run_trials(&config, TRIALS, &|_, _| {}).unwrap();
    println!("{}", trials_markdown(&t));
    assert_eq!(t.trials.len(), TRIALS);
    for r in &t.trials {
        assert_eq!(r.stage_seconds.len(), STAGES.len());
        for rig in &r.rigs {
            assert!(rig.views[1] >= MIN_VIEWS_USED, "seed {}: {rig:?}", r.seed);
        }
        // Every group of every cell is there (10, 10 and 1), or reported as a failed calibration; the paper's
        // method never fails.
        for c in &r.cells {
            let want = if c.size == 30 { 1 } else { 10 };
            let failed = r
                .failures
                .iter()
                .filter(|f| {
                    f.variant == c.variant
                        && f.calibration_rig == c.calibration_rig
                        && f.size == c.size
                })
                .count();
            // Every group carries the uncertainty its stages predict.
            for g in &c.groups {
                assert!(
                    g.predicted_rms_mm.is_some_and(|p| p > 0.0 && p.is_finite()),
                    "seed {}: {g:?}",
                    r.seed
                );
            }
            let indices: Vec<usize> = c.groups.iter().map(|g| g.index).collect();
            assert_eq!(
                c.groups.len() + failed,
                want,
                "seed {}: table {} {:?}/{:?} {} poses {}: groups {indices:?}, {failed} failed",
                r.seed,
                c.table,
                c.calibration_rig,
                c.tracking_rig,
                c.size,
                c.variant
            );
        }
        assert!(
            r.failures.iter().all(|f| f.variant != "paper-method"),
            "seed {}: {:?}",
            r.seed,
            r.failures
        );
    }
    let (n, w) = (RigRole::Narrow, RigRole::Wide);
    let truth = Figure::AccuracyTruth;
    for size in [10, 15, 30] {
        let nn = mean(&t, &key(1, n, size, None), truth, false);
        let wn = mean(&t, &key(1, w, size, None), truth, false);
        assert!(
            nn > wn,
            "{size} poses: narrow/narrow {nn:.2} mm is not worse than wide/narrow {wn:.2} mm"
        );
        // The goal: the laparoscope alone with lusar's best at or below the paper's method with the second camera.
        let best_nn = mean(&t, &key(1, n, size, None), truth, true);
        assert!(
            best_nn <= wn,
            "{size} poses: best narrow/narrow {best_nn:.2} mm > paper-method wide/narrow {wn:.2} mm"
        );
    }
    for cal in [n, w] {
        let stale = mean(
            &t,
            &key(3, cal, 15, Some(100)),
            Figure::AccuracyReference,
            false,
        );
        assert!(
            (STALE_MIN_MM..STALE_MAX_MM).contains(&stale),
            "{cal:?}/narrow at 160 mm through the 100 mm calibration: {stale:.1} mm"
        );
        let right = mean(
            &t,
            &key(3, cal, 15, Some(160)),
            Figure::AccuracyReference,
            false,
        );
        assert!(
            right < STALE_MIN_MM / 2.0,
            "{cal:?}: {right:.1} mm with the 160 mm calibration"
        );
    }
    // Table 3 with the setting chosen from the marker (issue 15).
    let sum =
        |f: fn(&lusar_experiments::study::focus_auto::FocusSelectionSummary) -> usize| -> f64 {
            t.trials
                .iter()
                .map(|r| f(&r.focus_selection))
                .sum::<usize>() as f64
        };
    let right = sum(|f| f.picked_right) / (sum(|f| f.picked_right) + sum(|f| f.picked_stale));
    assert!(
        right >= MIN_RIGHT_SETTING_SHARE,
        "the refocused setting chosen in {right:.3} of frames"
    );
    let detected = sum(|f| f.flagged_stale_only) / sum(|f| f.scored_stale_only);
    assert!(
        detected >= MIN_STALE_DETECTION,
        "stale setting flagged in {detected:.3} of frames"
    );
    let alarms = sum(|f| f.false_alarms) / sum(|f| f.scored);
    assert!(
        alarms < MAX_FALSE_ALARMS,
        "correctly calibrated frames flagged stale: {alarms:.3}"
    );
    for cal in [n, w] {
        for best in [false, true] {
            let right = mean(&t, &key(3, cal, 15, Some(160)), truth, best);
            let auto = mean(&t, &key(TABLE_3_AUTOMATIC, cal, 15, None), truth, best);
            assert!(
                (auto - right).abs() <= AUTOMATIC_WITHIN * right,
                "{cal:?}/narrow (best: {best}): automatic {auto:.2} mm against {right:.2} mm at the right setting"
            );
        }
    }
    // The bundle adjustment alone: narrow/narrow against the truth, mean over trials and groups of 15.
    let variant_mean = |variant: &str| -> f64 {
        let v: Vec<f64> = t
            .trials
            .iter()
            .filter_map(|r| r.cell(1, (RigRole::Narrow, RigRole::Narrow), 15, None, variant))
            .flat_map(|c| c.groups.iter().map(|g| g.accuracy_truth_mm))
            .collect();
        assert!(!v.is_empty(), "no {variant} groups");
        v.iter().sum::<f64>() / v.len() as f64
    };
    let (paper, bundle) = (variant_mean("paper-method"), variant_mean("+bundle"));
    assert!(
        bundle < BUNDLE_GAIN * paper,
        "+bundle narrow/narrow {bundle:.2} mm, paper's method {paper:.2} mm"
    );
    // lusar's best beats the paper's method in every correctly calibrated accuracy cell (against the truth): the
    // paired difference's 95 % interval over the trials lies below 0.
    for c in t
        .cells
        .iter()
        .filter(|c| c.figure == truth && c.key.focus != Some(100))
    {
        let d = &c.best_minus_paper_method;
        assert!(
            d.ci95[1] < 0.0,
            "{:?}: best {:.2} mm, paper's method {:.2} mm, best - paper's method {:.2} [{:.2}, {:.2}]",
            c.key,
            c.best.mean,
            c.paper_method.mean,
            d.mean,
            d.ci95[0],
            d.ci95[1]
        );
    }
}
