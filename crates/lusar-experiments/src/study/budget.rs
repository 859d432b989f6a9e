//! The error budget: the trials re-run with each of the error model's sources switched off in turn, and once with
//! none (the pipeline's floor: only what the renderer always has, sensor noise and blur, and the exactly centred
//! pinhead's slab). A cell's figure falls by roughly what the source contributed; sources that add in quadrature
//! fall by less than their size when others dominate.
//!
//! The focus model (the narrow rig's channel offset at 160 mm) is part of the apparatus, not of the error model:
//! it is what Table 3's stale rows measure, and the correctly calibrated rows do not see it.

use serde::Serialize;

use crate::error::Result;
use crate::study::config::{ErrorModel, StudyConfig};
use crate::study::report::Figure;
use crate::study::trials::{CellKey, run_trials, table_cells};

/// One column of the budget: the error model with one source off (or all).
#[derive(Clone, Debug, Serialize)]
pub struct BudgetColumn {
    /// What was switched off ("nothing": the full model; "all": every source).
    pub off: String,
    /// Per cell: the paper's method's accuracy against the reference and lusar's best's against the truth, means
    /// over the trials (mm).
    pub cells: Vec<(CellKey, [f64; 2])>,
}

/// The error model's sources, each with the model that has it switched off: first the full model ("nothing" off),
/// then each active source, then every source ("all").
pub fn sources(model: &ErrorModel) -> Vec<(String, ErrorModel)> {
    let mut out = vec![("nothing".to_string(), model.clone())];
    let mut push = |name: &str, active: bool, off: fn(&mut ErrorModel)| {
        if active {
            let mut m = model.clone();
            off(&mut m);
            out.push((name.to_string(), m));
        }
    };
    push("click_px", model.click_px > 0.0, |m| m.click_px = 0.0);
    push("reference_click_px", model.reference_click_px > 0.0, |m| {
        m.reference_click_px = 0.0
    });
    push("channel_drift_px", model.channel_drift_px > 0.0, |m| {
        m.channel_drift_px = 0.0
    });
    push("field_jitter_px", model.field_jitter_px > 0.0, |m| {
        m.field_jitter_px = 0.0
    });
    push("board_scale_sd", model.board_scale_sd > 0.0, |m| {
        m.board_scale_sd = 0.0
    });
    push(
        "pinhead_elevation_mm",
        model.pinhead_elevation_mm > 0.0,
        |m| m.pinhead_elevation_mm = 0.0,
    );
    push("board_bow_mm", model.board_bow_mm > 0.0, |m| {
        m.board_bow_mm = 0.0
    });
    push("marker_scale_sd", model.marker_scale_sd > 0.0, |m| {
        m.marker_scale_sd = 0.0
    });
    push(
        "face_placement",
        model.face_placement_mm > 0.0 || model.face_rotation_deg > 0.0,
        |m| {
            m.face_placement_mm = 0.0;
            m.face_rotation_deg = 0.0
        },
    );
    push("wire_hole_mm", model.wire_hole_mm > 0.0, |m| {
        m.wire_hole_mm = 0.0
    });
    push("focus_setting_mm", model.focus_setting_mm > 0.0, |m| {
        m.focus_setting_mm = 0.0
    });
    out.push(("all".to_string(), ErrorModel::none()));
    out
}

/// Runs `trials` trials for every column of the budget; `progress(column, columns)` between columns.
pub fn error_budget(
    config: &StudyConfig,
    trials: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<BudgetColumn>> {
    let columns = sources(&config.errors);
    let mut out = Vec::with_capacity(columns.len());
    for (k, (name, model)) in columns.iter().enumerate() {
        let c = StudyConfig {
            errors: model.clone(),
            ..config.clone()
        };
        let t = run_trials(&c, trials, &|_, _| {})?;
        let mut cells = Vec::new();
        for key in table_cells(config) {
            let pm = t
                .cell(&key, Figure::AccuracyReference)
                .map(|c| c.paper_method.mean);
            let best = t.cell(&key, Figure::AccuracyTruth).map(|c| c.best.mean);
            if let (Some(pm), Some(best)) = (pm, best) {
                cells.push((key, [pm, best]));
            }
        }
        out.push(BudgetColumn {
            off: name.clone(),
            cells,
        });
        progress(k + 1, columns.len());
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_active_source_is_switched_off_alone_then_all() {
        let m = ErrorModel {
            channel_drift_px: 0.5,
            ..ErrorModel::paper()
        };
        let s = sources(&m);
        let names: Vec<&str> = s.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            [
                "nothing",
                "click_px",
                "reference_click_px",
                "channel_drift_px",
                "field_jitter_px",
                "board_scale_sd",
                "pinhead_elevation_mm",
                "board_bow_mm",
                "marker_scale_sd",
                "face_placement",
                "wire_hole_mm",
                "focus_setting_mm",
                "all"
            ]
        );
        assert_eq!(s[0].1, m);
        assert_eq!(s[1].1.click_px, 0.0);
        assert_eq!(s[1].1.field_jitter_px, m.field_jitter_px);
        assert_eq!(s[3].1.channel_drift_px, 0.0);
        assert_eq!(s[5].1.board_scale_sd, 0.0);
        assert_eq!(s[9].1.face_placement_mm, 0.0);
        assert_eq!(s[9].1.face_rotation_deg, 0.0);
        assert_eq!(s[9].1.wire_hole_mm, m.wire_hole_mm);
        assert_eq!(s[12].1, ErrorModel::none());
        // The paper's model has no drift: that column is not run.
        assert!(
            !sources(&ErrorModel::paper())
                .iter()
                .any(|(n, _)| n == "channel_drift_px")
        );
    }
}
