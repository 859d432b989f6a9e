//! Report tables: each cell of the paper beside ours, measured the paper's way and lusar's best way, with the ratio
//! of ours to the paper's.
//!
//! A cell of ours is the mean ± sample SD (divisor n − 1) of one figure over the groups of one size
//! ([`CellSummary::over_groups`]); with one group there is no ±, as in the paper's 30-pose column. Markdown cells are
//! written `mean ± sd` with the paper's one decimal and ours with two; ratios `ours / paper` with two decimals;
//! a missing figure is `—`.

use lusar_geometry::stats::mean_sd;
use serde::Serialize;

use crate::error::Result;
use crate::paper_figures::Cell;

/// One of our cells: a figure's mean and SD over the groups.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CellSummary {
    /// Mean over the groups (mm).
    pub mean_mm: f64,
    /// Sample SD over the groups (mm); `None` for a single group.
    pub sd_mm: Option<f64>,
    /// Number of groups.
    pub groups: usize,
}

impl CellSummary {
    /// The summary of one value per group.
    ///
    /// # Errors
    /// No value, or a non-finite one.
    pub fn over_groups(values: &[f64]) -> Result<Self> {
        let m = mean_sd(values)?;
        Ok(Self {
            mean_mm: m.mean,
            sd_mm: (m.n > 1).then_some(m.sd),
            groups: m.n,
        })
    }
}

/// One row of a report table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TableRow {
    /// What the row is ("Table 1, narrow / narrow, 15 poses").
    pub label: String,
    /// The paper's figure.
    pub paper: Option<Cell>,
    /// Ours, with the paper's method.
    pub paper_method: Option<CellSummary>,
    /// Ours, with lusar's best method.
    pub best: Option<CellSummary>,
}

fn paper_text(c: &Option<Cell>) -> String {
    match c {
        Some(Cell {
            mean_mm,
            sd_mm: Some(sd),
        }) => format!("{mean_mm:.1} ± {sd:.1}"),
        Some(Cell {
            mean_mm,
            sd_mm: None,
        }) => format!("{mean_mm:.1}"),
        None => "—".into(),
    }
}

fn ours_text(c: &Option<CellSummary>) -> String {
    match c {
        Some(CellSummary {
            mean_mm,
            sd_mm: Some(sd),
            ..
        }) => format!("{mean_mm:.2} ± {sd:.2}"),
        Some(CellSummary {
            mean_mm,
            sd_mm: None,
            ..
        }) => format!("{mean_mm:.2}"),
        None => "—".into(),
    }
}

fn ratio_text(ours: &Option<CellSummary>, paper: &Option<Cell>) -> String {
    match (ours, paper) {
        (Some(o), Some(p)) if p.mean_mm > 0.0 => format!("{:.2}", o.mean_mm / p.mean_mm),
        _ => "—".into(),
    }
}

/// The rows as a Markdown table: paper | ours (paper's method) | ratio | ours (lusar's best) | ratio.
pub fn markdown_table(title: &str, rows: &[TableRow]) -> String {
    let mut s = format!(
        "| {title} | paper (mm) | ours, paper's method (mm) | ratio | ours, lusar's best (mm) | ratio |\n\
         | --- | --- | --- | --- | --- | --- |\n"
    );
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} |\n",
            r.label,
            paper_text(&r.paper),
            ours_text(&r.paper_method),
            ratio_text(&r.paper_method, &r.paper),
            ours_text(&r.best),
            ratio_text(&r.best, &r.paper),
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cell_is_the_mean_and_sample_sd_over_groups() {
        let c = CellSummary::over_groups(&[1.0, 2.0, 3.0, 4.0]).unwrap();
        assert_eq!(c.mean_mm, 2.5);
        assert!((c.sd_mm.unwrap() - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert_eq!(c.groups, 4);
        let one = CellSummary::over_groups(&[3.1]).unwrap();
        assert_eq!((one.mean_mm, one.sd_mm), (3.1, None));
        assert!(CellSummary::over_groups(&[]).is_err());
        assert!(CellSummary::over_groups(&[1.0, f64::NAN]).is_err());
    }

    #[test]
    fn markdown_sets_ours_beside_the_paper_with_ratios() {
        let rows = [
            TableRow {
                label: "narrow / narrow, 15".into(),
                paper: Some(Cell {
                    mean_mm: 3.3,
                    sd_mm: Some(0.9),
                }),
                paper_method: Some(CellSummary::over_groups(&[3.0, 3.6]).unwrap()),
                best: None,
            },
            TableRow {
                label: "wide / narrow, 30".into(),
                paper: Some(Cell {
                    mean_mm: 1.3,
                    sd_mm: None,
                }),
                paper_method: Some(CellSummary::over_groups(&[1.3]).unwrap()),
                best: Some(CellSummary::over_groups(&[0.65]).unwrap()),
            },
        ];
        let md = markdown_table("Table 1", &rows);
        let lines: Vec<&str> = md.lines().collect();
        assert_eq!(lines.len(), 4);
        assert_eq!(
            lines[2],
            "| narrow / narrow, 15 | 3.3 ± 0.9 | 3.30 ± 0.42 | 1.00 | — | — |"
        );
        assert_eq!(
            lines[3],
            "| wide / narrow, 30 | 1.3 | 1.30 | 1.00 | 0.65 | 0.50 |"
        );
    }
}
