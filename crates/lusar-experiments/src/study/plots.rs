//! The study's figures as PNG (`lusar_plot`): what a reader would rather look at than the tables.
//!
//! - `accuracy.png`: one trial's accuracy against the reference for the groups of 15 (Table 1) and Table 3's four
//!   rows, as bars: the paper's figure, ours with the paper's method, ours with lusar's best.
//! - `axes.png`: one trial's mean error against the truth per camera axis (x, y, depth) of Table 1's groups of 15,
//!   paper's method and best: the narrow rig's error lies along depth.
//! - `poses.png`: one trial's per-pose reconstruction errors against the truth (camera x against depth) of Table 1's
//!   first 15-pose group, paper's method and best, narrow/narrow and wide/narrow: the spread is the precision, the
//!   offset of the cloud from the origin the accuracy.
//! - `trials-<cell>.png`: with `--trials`, each trial's value of a key cell (paper's method and best, against the
//!   reference) with the paper's figure as a horizontal line: where the paper falls in the lab's distribution.

use lusar_plot::{Bar, Chart, Marker, RgbImage, Series, bar_chart, palette, scatter};

use crate::error::{ExperimentError, Result};
use crate::paper_figures::{PAPER_TABLE_1_2, PAPER_TABLE_3, Rigs};
use crate::study::report::{Figure, key_label, paper_figure, roles, summary};
use crate::study::trials::{CellKey, TrialsResult};
use crate::study::variant::{BEST, PAPER_METHOD};
use crate::study::{RigRole, StudyResult};

/// Every file name the plots may take (for a caller that must refuse to overwrite before running).
pub const FILE_NAMES: [&str; 7] = [
    "accuracy.png",
    "axes.png",
    "poses.png",
    TRIAL_PLOTS[0].0,
    TRIAL_PLOTS[1].0,
    TRIAL_PLOTS[2].0,
    TRIAL_PLOTS[3].0,
];

fn plot_error(e: lusar_plot::PlotError) -> ExperimentError {
    ExperimentError::stage("plotting", e)
}

fn short(r: Rigs) -> &'static str {
    match r {
        Rigs::NarrowNarrow => "nn",
        Rigs::WideNarrow => "wn",
    }
}

/// One trial's figures: `(file name, image)`.
pub fn study_plots(result: &StudyResult) -> Result<Vec<(String, RgbImage)>> {
    let mut bars = Vec::new();
    let mut push =
        |label: String, paper: f64, at: (u8, (RigRole, RigRole), Option<u32>)| -> Result<()> {
            let (table, rigs, focus) = at;
            let ours = |v: &str| -> Result<f64> {
                Ok(
                    summary(result, table, rigs, 15, focus, v, Figure::AccuracyReference)?
                        .map(|c| c.mean_mm)
                        .unwrap_or(0.0),
                )
            };
            for (k, (what, value)) in [
                ("P", paper),
                ("M", ours(PAPER_METHOD.name)?),
                ("B", ours(BEST.name)?),
            ]
            .into_iter()
            .enumerate()
            {
                bars.push(Bar {
                    label: format!("{label} {what}"),
                    value,
                    colour: Some(palette(k)),
                });
            }
            Ok(())
        };
    for r in PAPER_TABLE_1_2.iter().filter(|r| r.table == 1) {
        push(
            format!("1{}", short(r.rigs)),
            r.cells[1].mean_mm,
            (1, roles(r.rigs), None),
        )?;
    }
    for r in &PAPER_TABLE_3 {
        push(
            format!("3{}{}", short(r.rigs), r.calibration_focus_mm),
            r.accuracy.mean_mm,
            (3, roles(r.rigs), Some(r.calibration_focus_mm)),
        )?;
    }
    let accuracy = bar_chart(
        &Chart::new(
            format!(
                "Accuracy against the reference, groups of 15 (seed {})",
                result.seed
            ),
            "P the paper, M ours with the paper's method, B lusar's best; nn narrow/narrow, wn wide/narrow; T3 at the 100 or 160 mm calibration",
            "accuracy (mm)",
        )
        .with_size(1400, 600),
        &bars,
        None,
    )
    .map_err(plot_error)?;
    let mut axes = Vec::new();
    for (k, (v, tag)) in [(PAPER_METHOD.name, "M"), (BEST.name, "B")]
        .into_iter()
        .enumerate()
    {
        for (rigs, name) in [
            ((RigRole::Narrow, RigRole::Narrow), "nn"),
            ((RigRole::Wide, RigRole::Narrow), "wn"),
        ] {
            let Some(c) = result.cell(1, rigs, 15, None, v) else {
                continue;
            };
            let n = c.groups.len().max(1) as f64;
            for (axis, label) in ["x", "y", "z"].into_iter().enumerate() {
                let m = c
                    .groups
                    .iter()
                    .map(|g| g.mean_error_truth_mm[axis])
                    .sum::<f64>()
                    / n;
                axes.push(Bar {
                    label: format!("{tag} {name} {label}"),
                    value: m,
                    colour: Some(palette(k + 1)),
                });
            }
        }
    }
    let axes = bar_chart(
        &Chart::new(
            format!(
                "Mean error per camera axis against the truth, groups of 15 (seed {})",
                result.seed
            ),
            "M paper's method, B lusar's best; nn narrow/narrow, wn wide/narrow; x, y, z (depth) camera axes",
            "mean error (mm)",
        )
        .with_size(1400, 600),
        &axes,
        None,
    )
    .map_err(plot_error)?;
    let mut series = Vec::new();
    for (k, (v, tag)) in [
        (PAPER_METHOD.name, "paper's method"),
        (BEST.name, "lusar's best"),
    ]
    .into_iter()
    .enumerate()
    {
        for (j, (rigs, name)) in [
            ((RigRole::Narrow, RigRole::Narrow), "narrow/narrow"),
            ((RigRole::Wide, RigRole::Narrow), "wide/narrow"),
        ]
        .into_iter()
        .enumerate()
        {
            let errors = result
                .cell(1, rigs, 15, None, v)
                .and_then(|c| c.groups.iter().find(|g| g.index == 0))
                .and_then(|g| g.frame_errors_truth_mm.clone())
                .unwrap_or_default();
            if errors.is_empty() {
                continue;
            }
            let s = Series::points(
                format!("{tag}, {name}"),
                errors.iter().map(|e| [e[0], e[2]]).collect(),
            )
            .with_colour(palette(2 * k + j + 1));
            series.push(if k == 1 {
                s.with_marker(Marker::Cross)
            } else {
                s
            });
        }
    }
    let poses = scatter(
        &Chart::new(
            format!(
                "Pinhead estimates against the truth, first 15-pose group (seed {})",
                result.seed
            ),
            "camera x error (mm)",
            "depth error (mm)",
        ),
        &series,
        true,
    )
    .map_err(plot_error)?;
    Ok(vec![
        ("accuracy.png".into(), accuracy),
        ("axes.png".into(), axes),
        ("poses.png".into(), poses),
    ])
}

/// The key cells plotted over trials.
const TRIAL_PLOTS: [(&str, CellKey); 4] = [
    (
        "trials-t1-narrow-narrow.png",
        CellKey {
            table: 1,
            calibration_rig: RigRole::Narrow,
            tracking_rig: RigRole::Narrow,
            size: 15,
            focus: None,
        },
    ),
    (
        "trials-t1-wide-narrow.png",
        CellKey {
            table: 1,
            calibration_rig: RigRole::Wide,
            tracking_rig: RigRole::Narrow,
            size: 15,
            focus: None,
        },
    ),
    (
        "trials-t3-narrow-narrow-100.png",
        CellKey {
            table: 3,
            calibration_rig: RigRole::Narrow,
            tracking_rig: RigRole::Narrow,
            size: 15,
            focus: Some(100),
        },
    ),
    (
        "trials-t3-wide-narrow-160.png",
        CellKey {
            table: 3,
            calibration_rig: RigRole::Wide,
            tracking_rig: RigRole::Narrow,
            size: 15,
            focus: Some(160),
        },
    ),
];

/// The trials' figures: `(file name, image)`.
pub fn trial_plots(t: &TrialsResult) -> Result<Vec<(String, RgbImage)>> {
    let mut out = Vec::new();
    for (name, key) in TRIAL_PLOTS {
        let Some(c) = t.cell(&key, Figure::AccuracyReference) else {
            continue;
        };
        let pts = |v: &[f64]| -> Vec<[f64; 2]> {
            v.iter().enumerate().map(|(i, y)| [i as f64, *y]).collect()
        };
        let mut series = vec![
            Series::points("paper's method", pts(&c.paper_method.values)).with_colour(palette(1)),
            Series::points("lusar's best", pts(&c.best.values))
                .with_colour(palette(2))
                .with_marker(Marker::Cross),
        ];
        if let Some(p) = paper_figure(&key, Figure::AccuracyReference) {
            let last = c.paper_method.values.len().saturating_sub(1) as f64;
            series
                .push(Series::line("the paper", vec![[0.0, p], [last, p]]).with_colour(palette(0)));
        }
        let img = scatter(
            &Chart::new(
                format!(
                    "{}: accuracy against the reference per trial",
                    key_label(&key)
                ),
                "trial",
                "accuracy (mm)",
            ),
            &series,
            false,
        )
        .map_err(plot_error)?;
        out.push((name.to_string(), img));
    }
    Ok(out)
}
