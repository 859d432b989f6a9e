//! Repeated trials of the whole study: everything the groups share is re-drawn in each trial (the rig
//! calibrations' board views and noise, the phantom registration's clicks and images, the reference, every probe
//! pose), so the spread over trials is the study-to-study spread that a table's "±" (over groups, conditional on
//! all of that) does not show.
//!
//! # Statistics
//! - A trial's value of a cell is what the table shows: the figure's mean over the cell's groups.
//! - Over `n` trials: mean, sample SD, the 10 %, 50 % and 90 % quantiles (the central 80 %: where the paper's
//!   figure should fall for the figures the error model was fitted to; `lusar_geometry::stats::quantile`), and
//!   the 95 % confidence interval of the mean, `mean ± t(0.975, n−1) · sd / √n`.
//! - A paired difference (lusar's best − the paper's method, same trial) has the same statistics; it excludes 0
//!   at 95 % when its interval does not contain 0.
//! - `t(0.975, ν)` by the Cornish-Fisher expansion `z + (z³ + z)/(4ν) + (5z⁵ + 16z³ + 3z)/(96ν²) +
//!   (3z⁷ + 19z⁵ + 17z³ − 15z)/(384ν³)` with `z = 1.959964` (Abramowitz & Stegun 26.7.5) for ν > 10, within
//!   0.001 of the exact quantile there; the tabulated values (4 decimals) for ν ≤ 10.

use lusar_geometry::stats::{mean_sd, quantile};
use rayon::prelude::*;
use serde::Serialize;

use crate::error::{ExperimentError, Result};
use crate::study::config::StudyConfig;
use crate::study::report::{Figure, summary};
use crate::study::variant::{BEST, PAPER_METHOD};
use crate::study::{RigRole, StudyResult, run_study};

/// The standard normal's 97.5 % quantile.
const Z_975: f64 = 1.959_963_984_540_054;

/// `t(0.975, ν)` (see the module doc).
pub fn t_975(dof: usize) -> f64 {
    /// `t(0.975, ν)` for ν = 1..10 (standard tables).
    const TABLE: [f64; 10] = [
        12.7062, 4.3027, 3.1824, 2.7764, 2.5706, 2.4469, 2.3646, 2.3060, 2.2622, 2.2281,
    ];
    match dof {
        0 => f64::INFINITY,
        1..=10 => TABLE[dof - 1],
        _ => {
            let (z, v) = (Z_975, dof as f64);
            let (z3, z5, z7) = (z.powi(3), z.powi(5), z.powi(7));
            z + (z3 + z) / (4.0 * v)
                + (5.0 * z5 + 16.0 * z3 + 3.0 * z) / (96.0 * v * v)
                + (3.0 * z7 + 19.0 * z5 + 17.0 * z3 - 15.0 * z) / (384.0 * v * v * v)
        }
    }
}

/// The distribution of one value over trials.
#[derive(Clone, Debug, Serialize)]
pub struct Spread {
    /// Trials.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Sample SD.
    pub sd: f64,
    /// 10 %, 50 % and 90 % quantiles.
    pub quantiles: [f64; 3],
    /// 95 % confidence interval of the mean.
    pub ci95: [f64; 2],
    /// The values, in trial order.
    pub values: Vec<f64>,
}

impl Spread {
    /// The statistics of `values` (see the module doc).
    pub fn of(values: Vec<f64>) -> Result<Self> {
        let m = mean_sd(&values)?;
        let sd = if m.n > 1 { m.sd } else { 0.0 };
        let half = if m.n > 1 {
            t_975(m.n - 1) * sd / (m.n as f64).sqrt()
        } else {
            f64::INFINITY
        };
        Ok(Self {
            n: m.n,
            mean: m.mean,
            sd,
            quantiles: [
                quantile(&values, 0.1)?,
                quantile(&values, 0.5)?,
                quantile(&values, 0.9)?,
            ],
            ci95: [m.mean - half, m.mean + half],
            values,
        })
    }

    /// Whether `x` lies within the central 80 % (between the 10 % and 90 % quantiles).
    pub fn central_80_contains(&self, x: f64) -> bool {
        self.quantiles[0] <= x && x <= self.quantiles[2]
    }

    /// Whether the 95 % interval of the mean excludes 0.
    pub fn excludes_zero(&self) -> bool {
        self.ci95[0] > 0.0 || self.ci95[1] < 0.0
    }
}

/// Where a cell is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct CellKey {
    /// 1 (Tables 1 and 2), 3 or 0 (discussion).
    pub table: u8,
    /// Calibration rig.
    pub calibration_rig: RigRole,
    /// Tracking rig.
    pub tracking_rig: RigRole,
    /// Group size.
    pub size: usize,
    /// Table 3's camera-calibration focus.
    pub focus: Option<u32>,
}

/// One cell's figure over trials, for the paper's method and lusar's best, and their paired difference.
#[derive(Clone, Debug, Serialize)]
pub struct TrialCell {
    /// The cell.
    pub key: CellKey,
    /// The figure.
    pub figure: Figure,
    /// The paper's method.
    pub paper_method: Spread,
    /// lusar's best.
    pub best: Spread,
    /// best − paper's method, per trial.
    pub best_minus_paper_method: Spread,
    /// The trials left out of this cell because a column had no group (see [`cell_value`]).
    pub missing_seeds: Vec<u64>,
    /// Accuracy against the truth only: the uncertainty check of each column (paper's method, best).
    pub uncertainty: Option<[UncertaintyCheck; 2]>,
}

/// Whether the uncertainty the stages report covers the error: over every group of every trial, the RMS of the
/// mean estimate's error against the truth, beside the RMS the propagated covariances predict
/// (`GroupFigures::predicted_rms_mm`). A ratio `actual / predicted` well above 1 means errors the stages do not
/// report (shared biases: the phantom registration, the rig calibration; unmodelled noise: the field jitter).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct UncertaintyCheck {
    /// RMS of `|x̄ − x*|` over all groups and trials (mm).
    pub actual_rms_mm: f64,
    /// RMS of the predicted `sqrt(trace Σ̄)` over the same groups (mm).
    pub predicted_rms_mm: f64,
    /// RMS of the first-order bound with the nuisances (`GroupFigures::bound_rms_mm`) over the groups that have
    /// it (mm); `None` when none has (the paper's tracking).
    pub bound_rms_mm: Option<f64>,
}

fn uncertainty_check(trials: &[StudyResult], key: &CellKey, variant: &str) -> UncertaintyCheck {
    let (mut actual, mut predicted, mut n) = (0.0, 0.0, 0usize);
    let (mut bound, mut nb) = (0.0, 0usize);
    for r in trials {
        let Some(c) = r.cell(
            key.table,
            (key.calibration_rig, key.tracking_rig),
            key.size,
            key.focus,
            variant,
        ) else {
            continue;
        };
        for g in &c.groups {
            if let Some(p) = g.predicted_rms_mm {
                actual += g.accuracy_truth_mm * g.accuracy_truth_mm;
                predicted += p * p;
                n += 1;
            }
            if let Some(b) = g.bound_rms_mm {
                bound += b * b;
                nb += 1;
            }
        }
    }
    let n = n.max(1) as f64;
    UncertaintyCheck {
        actual_rms_mm: (actual / n).sqrt(),
        predicted_rms_mm: (predicted / n).sqrt(),
        bound_rms_mm: (nb > 0).then(|| (bound / nb as f64).sqrt()),
    }
}

/// All trials.
#[derive(Clone, Debug, Serialize)]
pub struct TrialsResult {
    /// Seeds of the trials (`seed`, `seed + 1`, ...).
    pub seeds: Vec<u64>,
    /// Every trial's result.
    pub trials: Vec<StudyResult>,
    /// The cells' figures over trials.
    pub cells: Vec<TrialCell>,
}

/// Every cell of the tables, in the tables' order: Tables 1-2, Table 3 (and its automatic rows), the discussion.
pub fn table_cells(config: &StudyConfig) -> Vec<CellKey> {
    let p = &config.protocol;
    let sizes: Vec<usize> = p.groups.iter().map(|g| g.0).collect();
    let cal_rigs = [RigRole::Narrow, RigRole::Wide];
    let mut out = Vec::new();
    for (table, tracking) in [
        (1, RigRole::Narrow),
        (3, RigRole::Narrow),
        (0, RigRole::Wide),
    ] {
        for cal in cal_rigs {
            if table == 3 {
                for focus in [100, 160] {
                    out.push(CellKey {
                        table,
                        calibration_rig: cal,
                        tracking_rig: tracking,
                        size: p.table3_group_size,
                        focus: Some(focus),
                    });
                }
                // Table 3 with the setting chosen from the marker (`study::focus_auto`).
                out.push(CellKey {
                    table: crate::study::TABLE_3_AUTOMATIC,
                    calibration_rig: cal,
                    tracking_rig: tracking,
                    size: p.table3_group_size,
                    focus: None,
                });
                continue;
            }
            for &size in &sizes {
                out.push(CellKey {
                    table,
                    calibration_rig: cal,
                    tracking_rig: tracking,
                    size,
                    focus: None,
                });
            }
        }
    }
    out
}

/// A cell's figure in one trial, for one variant; `None` when the cell has no group in that trial (every group's
/// calibration failed, or no reconstruction frame was tracked).
pub fn cell_value(
    r: &StudyResult,
    key: &CellKey,
    variant: &str,
    figure: Figure,
) -> Result<Option<f64>> {
    Ok(summary(
        r,
        key.table,
        (key.calibration_rig, key.tracking_rig),
        key.size,
        key.focus,
        variant,
        figure,
    )?
    .map(|c| c.mean_mm))
}

/// Runs `n` trials with seeds `config.seed + k` (in parallel); `progress(done, n)` as trials finish; a cell leaves
/// out (and names) the trials in which one of its columns has no group.
pub fn run_trials(
    config: &StudyConfig,
    n: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<TrialsResult> {
    if n == 0 {
        return Err(ExperimentError::InvalidProtocol("no trial to run".into()));
    }
    let seeds: Vec<u64> = (0..n as u64).map(|k| config.seed.wrapping_add(k)).collect();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let trials: Vec<StudyResult> = seeds
        .par_iter()
        .map(|&seed| {
            let c = StudyConfig {
                seed,
                ..config.clone()
            };
            let r = run_study(&c, &|_, _, _| {})?;
            let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(k, n);
            Ok(r)
        })
        .collect::<Result<_>>()?;
    let mut cells = Vec::new();
    for key in table_cells(config) {
        for figure in [
            Figure::AccuracyReference,
            Figure::AccuracyTruth,
            Figure::Precision,
        ] {
            let (mut pm, mut best, mut diff, mut missing) = (vec![], vec![], vec![], vec![]);
            for t in &trials {
                let a = cell_value(t, &key, PAPER_METHOD.name, figure)?;
                let b = cell_value(t, &key, BEST.name, figure)?;
                // The pairing needs both columns: a trial missing either is left out of the cell, and named.
                match (a, b) {
                    (Some(a), Some(b)) => {
                        pm.push(a);
                        best.push(b);
                        diff.push(b - a);
                    }
                    _ => missing.push(t.seed),
                }
            }
            if pm.is_empty() {
                return Err(ExperimentError::failed(
                    "trials",
                    format!("cell {key:?} has no group in any of the {n} trials"),
                ));
            }
            cells.push(TrialCell {
                key,
                figure,
                paper_method: Spread::of(pm)?,
                best: Spread::of(best)?,
                best_minus_paper_method: Spread::of(diff)?,
                missing_seeds: missing,
                uncertainty: (figure == Figure::AccuracyTruth).then(|| {
                    [
                        uncertainty_check(&trials, &key, PAPER_METHOD.name),
                        uncertainty_check(&trials, &key, BEST.name),
                    ]
                }),
            });
        }
    }
    Ok(TrialsResult {
        seeds,
        trials,
        cells,
    })
}

impl TrialsResult {
    /// The trials' figure of a cell.
    pub fn cell(&self, key: &CellKey, figure: Figure) -> Option<&TrialCell> {
        self.cells
            .iter()
            .find(|c| c.key == *key && c.figure == figure)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn t_quantiles_match_the_tables() {
        // Student's t 97.5 % quantiles (any statistics table).
        for (dof, t) in [
            (3, 3.182),
            (5, 2.571),
            (10, 2.228),
            (19, 2.093),
            (30, 2.042),
            (1000, 1.962),
        ] {
            assert!(
                (t_975(dof) - t).abs() < 2e-3,
                "{dof}: {} vs {t}",
                t_975(dof)
            );
        }
    }

    #[test]
    fn a_spread_has_its_interval_and_quantiles() {
        let s = Spread::of(vec![1.0, 2.0, 3.0, 4.0, 5.0]).unwrap();
        assert_eq!(s.mean, 3.0);
        assert!((s.sd - 2.5f64.sqrt()).abs() < 1e-12);
        let half = t_975(4) * s.sd / 5f64.sqrt();
        assert!((s.ci95[1] - 3.0 - half).abs() < 1e-12);
        assert!(s.excludes_zero());
        assert!(s.central_80_contains(3.0) && !s.central_80_contains(0.5));
        let z = Spread::of(vec![-1.0, 1.0, -0.5, 0.5]).unwrap();
        assert!(!z.excludes_zero());
    }
}

/// The paper's internal signatures, measured over the trials (paper's method, accuracy against the reference):
/// the ratio of the ± (SD over groups) of the 10-pose cells to the 15-pose cells (the paper: 1.3/0.9 = 1.44 and
/// 0.4/0.3 = 1.33; overlapping groups), the cell means for 10, 15 and 30 poses (nearly flat in the paper), and the
/// precision at 100 mm (Table 2, 15 poses) and 160 mm (Table 3, right calibration) (the paper: rising).
#[derive(Clone, Debug, Serialize)]
pub struct Signatures {
    /// Per calibration rig (narrow, wide): mean over trials of SD(10 poses) / mean of SD(15 poses).
    pub sd_ratio_10_15: [f64; 2],
    /// Per calibration rig: mean accuracy for 10, 15 and 30 poses.
    pub means_10_15_30: [[f64; 3]; 2],
    /// Per calibration rig: mean precision at 100 mm and at 160 mm.
    pub precision_100_160: [[f64; 2]; 2],
}

/// The signatures of `t` (see [`Signatures`]); needs the paper's group sizes 10, 15 and 30.
pub fn signatures(t: &TrialsResult) -> Result<Signatures> {
    let mut out = Signatures {
        sd_ratio_10_15: [0.0; 2],
        means_10_15_30: [[0.0; 3]; 2],
        precision_100_160: [[0.0; 2]; 2],
    };
    let pm = PAPER_METHOD.name;
    for (k, cal) in [RigRole::Narrow, RigRole::Wide].into_iter().enumerate() {
        let rigs = (cal, RigRole::Narrow);
        let mut sd = [0.0; 2];
        for r in &t.trials {
            for (j, size) in [10, 15].into_iter().enumerate() {
                let c = summary(r, 1, rigs, size, None, pm, Figure::AccuracyReference)?;
                sd[j] += c.and_then(|c| c.sd_mm).unwrap_or(f64::NAN);
            }
        }
        out.sd_ratio_10_15[k] = sd[0] / sd[1];
        for (j, size) in [10, 15, 30].into_iter().enumerate() {
            let key = CellKey {
                table: 1,
                calibration_rig: cal,
                tracking_rig: RigRole::Narrow,
                size,
                focus: None,
            };
            out.means_10_15_30[k][j] = t
                .cell(&key, Figure::AccuracyReference)
                .map(|c| c.paper_method.mean)
                .unwrap_or(f64::NAN);
        }
        for (j, (table, focus)) in [(1u8, None), (3, Some(160))].into_iter().enumerate() {
            let key = CellKey {
                table,
                calibration_rig: cal,
                tracking_rig: RigRole::Narrow,
                size: 15,
                focus,
            };
            out.precision_100_160[k][j] = t
                .cell(&key, Figure::Precision)
                .map(|c| c.paper_method.mean)
                .unwrap_or(f64::NAN);
        }
    }
    Ok(out)
}
