//! The study's tables: each of the paper's cells beside ours with the paper's method and with lusar's best
//! ([`crate::table`]), against the reference (as the paper) and against the truth; the discussion's figures; the
//! gain of each improvement alone; and the lab's own checks (rig calibrations, phantom registrations, tracking).

use serde::Serialize;

use crate::error::Result;
use crate::paper_figures::{
    Cell, PAPER_DISCUSSION_NARROW_WIDE_MM, PAPER_DISCUSSION_WIDE_WIDE_MM, PAPER_TABLE_1_2,
    PAPER_TABLE_3, Rigs, TABLE_1_2_GROUP_SIZES,
};
use crate::study::budget::BudgetColumn;
use crate::study::trials::{CellKey, Spread, TrialsResult, signatures};
use crate::study::variant::{BEST, PAPER_METHOD, VARIANTS};
use crate::study::{GroupFigures, RigRole, StudyResult};
use crate::table::{CellSummary, TableRow, markdown_table};

/// Which figure of a group a table shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Figure {
    /// Accuracy against the reference (the paper's).
    AccuracyReference,
    /// Accuracy against the truth.
    AccuracyTruth,
    /// Precision.
    Precision,
    /// Mean per-frame distance from the truth.
    MeanDistanceTruth,
}

impl Figure {
    fn of(self, g: &GroupFigures) -> f64 {
        match self {
            Figure::AccuracyReference => g.accuracy_reference_mm,
            Figure::AccuracyTruth => g.accuracy_truth_mm,
            Figure::Precision => g.precision_mm,
            Figure::MeanDistanceTruth => g.mean_distance_truth_mm,
        }
    }
}

/// One titled table.
#[derive(Clone, Debug, Serialize)]
pub struct Table {
    /// The title.
    pub title: String,
    /// The rows.
    pub rows: Vec<TableRow>,
}

/// The calibration and tracking rigs of one of the paper's rows.
pub(crate) fn roles(r: Rigs) -> (RigRole, RigRole) {
    match r {
        Rigs::NarrowNarrow => (RigRole::Narrow, RigRole::Narrow),
        Rigs::WideNarrow => (RigRole::Wide, RigRole::Narrow),
    }
}

/// The summary over groups of one figure of one cell (`None` when the cell has no group).
pub fn summary(
    result: &StudyResult,
    table: u8,
    rigs: (RigRole, RigRole),
    size: usize,
    focus: Option<u32>,
    variant: &str,
    figure: Figure,
) -> Result<Option<CellSummary>> {
    let Some(c) = result.cell(table, rigs, size, focus, variant) else {
        return Ok(None);
    };
    if c.groups.is_empty() {
        return Ok(None);
    }
    let v: Vec<f64> = c.groups.iter().map(|g| figure.of(g)).collect();
    Ok(Some(CellSummary::over_groups(&v)?))
}

fn row(
    result: &StudyResult,
    label: String,
    paper: Option<Cell>,
    at: (u8, (RigRole, RigRole), usize, Option<u32>),
    figure: Figure,
) -> Result<TableRow> {
    let (table, rigs, size, focus) = at;
    Ok(TableRow {
        label,
        paper,
        paper_method: summary(result, table, rigs, size, focus, PAPER_METHOD.name, figure)?,
        best: summary(result, table, rigs, size, focus, BEST.name, figure)?,
    })
}

/// Tables 1 and 2 (and Table 1 against the truth), Table 3 and the discussion's figures.
pub fn tables(result: &StudyResult) -> Result<Vec<Table>> {
    let mut out = Vec::new();
    for (title, table, figure) in [
        (
            "Table 1: accuracy against the reference",
            1u8,
            Figure::AccuracyReference,
        ),
        (
            "Table 1: accuracy against the truth",
            1,
            Figure::AccuracyTruth,
        ),
        ("Table 2: precision", 2, Figure::Precision),
    ] {
        let mut rows = Vec::new();
        for p in PAPER_TABLE_1_2.iter().filter(|p| p.table == table) {
            for (k, size) in TABLE_1_2_GROUP_SIZES.iter().enumerate() {
                rows.push(row(
                    result,
                    format!("{}, {size} poses", p.rigs.label()),
                    Some(p.cells[k]),
                    (1, roles(p.rigs), *size, None),
                    figure,
                )?);
            }
        }
        out.push(Table {
            title: title.into(),
            rows,
        });
    }
    for (title, figure, paper_of) in [
        (
            "Table 3: accuracy at 160 mm against the reference (groups of 15)",
            Figure::AccuracyReference,
            (|r: &crate::paper_figures::Table3Row| r.accuracy) as fn(&_) -> Cell,
        ),
        (
            "Table 3: accuracy at 160 mm against the truth (groups of 15)",
            Figure::AccuracyTruth,
            |r| r.accuracy,
        ),
        (
            "Table 3: precision at 160 mm (groups of 15)",
            Figure::Precision,
            |r| r.precision,
        ),
    ] {
        let mut rows = Vec::new();
        for p in &PAPER_TABLE_3 {
            rows.push(row(
                result,
                format!(
                    "{}, camera calibration at {} mm",
                    p.rigs.label(),
                    p.calibration_focus_mm
                ),
                Some(paper_of(p)),
                (3, roles(p.rigs), 15, Some(p.calibration_focus_mm)),
                figure,
            )?);
        }
        for rigs in [Rigs::NarrowNarrow, Rigs::WideNarrow] {
            rows.push(row(
                result,
                format!("{}, setting chosen from the marker", rigs.label()),
                None,
                (crate::study::TABLE_3_AUTOMATIC, roles(rigs), 15, None),
                figure,
            )?);
        }
        out.push(Table {
            title: title.into(),
            rows,
        });
    }
    let single = |mean_mm| {
        Some(Cell {
            mean_mm,
            sd_mm: None,
        })
    };
    let mut rows = Vec::new();
    for (label, rigs, paper) in [
        (
            "wide / wide",
            (RigRole::Wide, RigRole::Wide),
            PAPER_DISCUSSION_WIDE_WIDE_MM,
        ),
        (
            "narrow / wide",
            (RigRole::Narrow, RigRole::Wide),
            PAPER_DISCUSSION_NARROW_WIDE_MM,
        ),
    ] {
        for (size, paper) in [(30, single(paper)), (15, None)] {
            rows.push(row(
                result,
                format!("{label}, {size} poses"),
                paper,
                (0, rigs, size, None),
                Figure::AccuracyReference,
            )?);
        }
    }
    out.push(Table {
        title: "Discussion: accuracy with wide-rig tracking (reference by the wide rig)".into(),
        rows,
    });
    Ok(out)
}

/// A cell of the ablation table: its label, table, rigs and camera focus.
type AblationCell = (&'static str, u8, (RigRole, RigRole), Option<u32>);

/// The gain of each improvement alone: accuracy against the truth of every variant, per cell of Table 1 (groups
/// of 15) and of Table 3's correctly calibrated rows, as Markdown.
pub fn ablation_markdown(result: &StudyResult) -> Result<String> {
    let cells: [AblationCell; 4] = [
        (
            "narrow / narrow",
            1,
            (RigRole::Narrow, RigRole::Narrow),
            None,
        ),
        ("wide / narrow", 1, (RigRole::Wide, RigRole::Narrow), None),
        (
            "narrow / narrow, 160 mm",
            3,
            (RigRole::Narrow, RigRole::Narrow),
            Some(160),
        ),
        (
            "wide / narrow, 160 mm",
            3,
            (RigRole::Wide, RigRole::Narrow),
            Some(160),
        ),
    ];
    let mut s = String::from("| variant |");
    for c in &cells {
        s.push_str(&format!(" {} (mm) |", c.0));
    }
    s.push_str("\n| --- |");
    s.push_str(&" --- |".repeat(cells.len()));
    s.push('\n');
    for v in &VARIANTS {
        s.push_str(&format!("| {} |", v.name));
        for (_, table, rigs, focus) in &cells {
            let t = summary(
                result,
                *table,
                *rigs,
                15,
                *focus,
                v.name,
                Figure::AccuracyTruth,
            )?;
            s.push_str(&match t {
                Some(CellSummary {
                    mean_mm,
                    sd_mm: Some(sd),
                    ..
                }) => format!(" {mean_mm:.2} ± {sd:.2} |"),
                Some(c) => format!(" {:.2} |", c.mean_mm),
                None => " — |".into(),
            });
        }
        s.push('\n');
    }
    Ok(s)
}

/// The lab's checks: rig calibrations, phantom registrations and tracking against the truth, as Markdown.
pub fn checks_markdown(result: &StudyResult) -> String {
    let mut s = String::from(
        "| rig | views used | RMS (px) | baseline, calibrated / true (mm) | left fx, calibrated / true (px) |\n\
         | --- | --- | --- | --- | --- |\n",
    );
    for r in &result.rigs {
        s.push_str(&format!(
            "| {} | {}/{} | {:.3} | {:.3} / {:.3} | {:.2} / {:.2} |\n",
            r.rig,
            r.views[1],
            r.views[0],
            r.rms_px,
            r.baseline_mm[0],
            r.baseline_mm[1],
            r.left_fx_px[0],
            r.left_fx_px[1]
        ));
    }
    s.push_str(
        "\n| phantom registration | fiducials | FRE (mm) | error (mm) | error (°) |\n| --- | --- | --- | --- | --- |\n",
    );
    for p in &result.phantom {
        s.push_str(&format!(
            "| {} | {:?} | {:.3} | {:.3} | {:.3} |\n",
            p.rig, p.fiducials, p.fre_mm, p.error[0], p.error[1]
        ));
    }
    s.push_str(
        "\n| part | images of | calibration | method | tracked | RMS position error (mm) |\n| --- | --- | --- | --- | --- | --- |\n",
    );
    for t in &result.tracking {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {}/{} | {:.3} |\n",
            t.part, t.rig, t.calibration, t.method, t.tracked[0], t.tracked[1], t.rms_position_mm
        ));
    }
    let f = &result.focus_selection;
    s.push_str(&format!(
        "\nFocus-setting selection over the {} refocused frames (`study::focus_auto`): {} scored; the refocused \
         setting chosen for {} and the stale one for {}; flagged stale with both settings in the library (false \
         alarms) {} of {}; with the stale setting alone (detections) {} of {}.\n",
        f.frames,
        f.scored,
        f.picked_right,
        f.picked_stale,
        f.false_alarms,
        f.scored,
        f.flagged_stale_only,
        f.scored_stale_only
    ));
    s
}

/// The whole report as Markdown: the tables, the ablation, the checks and the stage times.
pub fn markdown(result: &StudyResult) -> Result<String> {
    let mut s = format!(
        "# The paper's study on the virtual lab (seed {})\n\n",
        result.seed
    );
    for t in tables(result)? {
        s.push_str(&format!(
            "## {}\n\n{}\n",
            t.title,
            markdown_table("cell", &t.rows)
        ));
    }
    s.push_str(&format!(
        "## Each improvement alone (accuracy against the truth, groups of 15)\n\n{}\n",
        ablation_markdown(result)?
    ));
    s.push_str(&format!(
        "## The lab's checks\n\n{}\n",
        checks_markdown(result)
    ));
    s.push_str("## Stage times\n\n| stage | s |\n| --- | --- |\n");
    for (stage, t) in &result.stage_seconds {
        s.push_str(&format!("| {stage} | {t:.2} |\n"));
    }
    Ok(s)
}

/// The paper's figure of a cell (`None` where the paper gives none).
pub fn paper_figure(key: &CellKey, figure: Figure) -> Option<f64> {
    let rigs = match (key.calibration_rig, key.tracking_rig) {
        (RigRole::Narrow, RigRole::Narrow) => Rigs::NarrowNarrow,
        (RigRole::Wide, RigRole::Narrow) => Rigs::WideNarrow,
        (RigRole::Wide, RigRole::Wide) if key.size == 30 && figure == Figure::AccuracyReference => {
            return (key.table == 0).then_some(PAPER_DISCUSSION_WIDE_WIDE_MM);
        }
        (RigRole::Narrow, RigRole::Wide)
            if key.size == 30 && figure == Figure::AccuracyReference =>
        {
            return (key.table == 0).then_some(PAPER_DISCUSSION_NARROW_WIDE_MM);
        }
        _ => return None,
    };
    match key.table {
        1 => {
            let table = if figure == Figure::Precision { 2 } else { 1 };
            let k = TABLE_1_2_GROUP_SIZES.iter().position(|s| *s == key.size)?;
            PAPER_TABLE_1_2
                .iter()
                .find(|r| r.table == table && r.rigs == rigs)
                .map(|r| r.cells[k].mean_mm)
        }
        3 => PAPER_TABLE_3
            .iter()
            .find(|r| r.rigs == rigs && Some(r.calibration_focus_mm) == key.focus)
            .map(|r| {
                if figure == Figure::Precision {
                    r.precision.mean_mm
                } else {
                    r.accuracy.mean_mm
                }
            }),
        _ => None,
    }
}

pub(crate) fn key_label(k: &CellKey) -> String {
    let role = |r: RigRole| match r {
        RigRole::Narrow => "narrow",
        RigRole::Wide => "wide",
    };
    let table = match k.table {
        0 => "discussion".to_string(),
        1 => "Tables 1-2".to_string(),
        crate::study::TABLE_3_AUTOMATIC => "Table 3, setting chosen from the marker".to_string(),
        t => format!("Table {t}"),
    };
    let focus = k
        .focus
        .map(|f| format!(", camera at {f} mm"))
        .unwrap_or_default();
    format!(
        "{table}: {} / {}, {} poses{focus}",
        role(k.calibration_rig),
        role(k.tracking_rig),
        k.size
    )
}

fn spread_text(s: &Spread) -> String {
    format!(
        "{:.2} [{:.2}, {:.2}]",
        s.mean, s.quantiles[0], s.quantiles[2]
    )
}

/// The trials as Markdown: per cell and figure, the paper's value, each column's mean with its central 80 % over
/// trials (10 %-90 % quantiles), whether the paper's value lies inside the paper method's central 80 %, and the
/// paired difference best − paper's method with its 95 % interval.
pub fn trials_markdown(t: &TrialsResult) -> String {
    let mut s = format!(
        "# The paper's study over {} trials (seeds {}..={})\n\n",
        t.seeds.len(),
        t.seeds.first().copied().unwrap_or(0),
        t.seeds.last().copied().unwrap_or(0)
    );
    for figure in [
        Figure::AccuracyReference,
        Figure::AccuracyTruth,
        Figure::Precision,
    ] {
        let name = match figure {
            Figure::AccuracyReference => "accuracy against the reference",
            Figure::AccuracyTruth => "accuracy against the truth",
            Figure::Precision => "precision",
            Figure::MeanDistanceTruth => "mean distance from the truth",
        };
        s.push_str(&format!(
            "## {name} (mm): mean [10 %, 90 %] over trials\n\n\
             | cell | paper | paper's method | paper in its central 80 % | lusar's best | best − paper's method, 95 % CI |\n\
             | --- | --- | --- | --- | --- | --- |\n"
        ));
        for c in t.cells.iter().filter(|c| c.figure == figure) {
            let paper = paper_figure(&c.key, figure);
            let d = &c.best_minus_paper_method;
            let label = if c.missing_seeds.is_empty() {
                key_label(&c.key)
            } else {
                format!(
                    "{} (without seeds {:?}: a column had no group)",
                    key_label(&c.key),
                    c.missing_seeds
                )
            };
            s.push_str(&format!(
                "| {} | {} | {} | {} | {} | {:.2} [{:.2}, {:.2}] |\n",
                label,
                paper
                    .map(|p| format!("{p:.1}"))
                    .unwrap_or_else(|| "—".into()),
                spread_text(&c.paper_method),
                paper
                    .map(|p| if c.paper_method.central_80_contains(p) {
                        "yes"
                    } else {
                        "no"
                    })
                    .unwrap_or("—"),
                spread_text(&c.best),
                d.mean,
                d.ci95[0],
                d.ci95[1],
            ));
        }
        s.push('\n');
    }
    let sum = |f: fn(&crate::study::focus_auto::FocusSelectionSummary) -> usize| -> usize {
        t.trials.iter().map(|r| f(&r.focus_selection)).sum()
    };
    let (scored, right, stale) = (
        sum(|f| f.scored),
        sum(|f| f.picked_right),
        sum(|f| f.picked_stale),
    );
    let pct = |a: usize, b: usize| 100.0 * a as f64 / b.max(1) as f64;
    s.push_str(&format!(
        "## Table 3's focus-setting selection over the trials (`study::focus_auto`)\n\n\
         | frames | scored | given a setting | the refocused setting chosen | false alarms (both settings) | stale \
         flagged (stale setting alone) |\n| --- | --- | --- | --- | --- | --- |\n\
         | {} | {} | {} | {} ({:.1} %) | {} of {} ({:.2} %) | {} of {} ({:.1} %) |\n\n",
        sum(|f| f.frames),
        scored,
        right + stale,
        right,
        pct(right, right + stale),
        sum(|f| f.false_alarms),
        scored,
        pct(sum(|f| f.false_alarms), scored),
        sum(|f| f.flagged_stale_only),
        sum(|f| f.scored_stale_only),
        pct(sum(|f| f.flagged_stale_only), sum(|f| f.scored_stale_only)),
    ));
    s.push_str(
        "## Reported uncertainty against the error (accuracy against the truth, RMS over groups and trials, mm)\n\n\
         | cell | paper's method: actual | predicted | lusar's best: actual | predicted | bound with the nuisances |\n\
         | --- | --- | --- | --- | --- | --- |\n",
    );
    for c in t.cells.iter().filter(|c| c.figure == Figure::AccuracyTruth) {
        if let Some([pm, best]) = c.uncertainty {
            s.push_str(&format!(
                "| {} | {:.2} | {:.2} | {:.2} | {:.2} | {} |\n",
                key_label(&c.key),
                pm.actual_rms_mm,
                pm.predicted_rms_mm,
                best.actual_rms_mm,
                best.predicted_rms_mm,
                best.bound_rms_mm
                    .map_or_else(|| "—".to_string(), |b| format!("{b:.2}"))
            ));
        }
    }
    s.push('\n');
    if let Ok(g) = signatures(t) {
        s.push_str(&format!(
            "## The paper's signatures (paper's method, accuracy against the reference)\n\n\
             | signature | paper | narrow / narrow | wide / narrow |\n| --- | --- | --- | --- |\n\
             | ± of 10 poses / ± of 15 poses | 1.44, 1.33 | {:.2} | {:.2} |\n\
             | mean for 10, 15, 30 poses (mm) | 3.3, 3.3, 3.1 / 1.5, 1.4, 1.3 | {:.2}, {:.2}, {:.2} | {:.2}, {:.2}, {:.2} |\n\
             | precision at 100 mm, 160 mm (mm) | 1.4, 1.8 / 1.1, 1.5 | {:.2}, {:.2} | {:.2}, {:.2} |\n\n",
            g.sd_ratio_10_15[0],
            g.sd_ratio_10_15[1],
            g.means_10_15_30[0][0],
            g.means_10_15_30[0][1],
            g.means_10_15_30[0][2],
            g.means_10_15_30[1][0],
            g.means_10_15_30[1][1],
            g.means_10_15_30[1][2],
            g.precision_100_160[0][0],
            g.precision_100_160[0][1],
            g.precision_100_160[1][0],
            g.precision_100_160[1][1],
        ));
    }
    s
}

/// The error budget as Markdown: per cell (groups of 15 and Table 3), the paper's method's accuracy against the
/// reference and lusar's best's against the truth (means over the trials, mm) with each source off in turn.
pub fn budget_markdown(columns: &[BudgetColumn]) -> String {
    let mut s = String::from("| cell | figure |");
    for c in columns {
        s.push_str(&format!(" {} off |", c.off));
    }
    s.push_str("\n| --- | --- |");
    s.push_str(&" --- |".repeat(columns.len()));
    s.push('\n');
    let Some(first) = columns.first() else {
        return s;
    };
    for (k, (key, _)) in first.cells.iter().enumerate() {
        if key.size != 15 {
            continue;
        }
        for (f, name) in [(0, "paper's method vs reference"), (1, "best vs truth")] {
            s.push_str(&format!("| {} | {name} |", key_label(key)));
            for c in columns {
                match c.cells.get(k) {
                    Some((ck, v)) if ck == key => s.push_str(&format!(" {:.2} |", v[f])),
                    _ => s.push_str(" — |"),
                }
            }
            s.push('\n');
        }
    }
    s
}
