//! The paper's published figures, as data: Tables 1 (accuracy) and 2 (precision) by calibration rig and group
//! size, and Table 3 (the narrow rig refocused from 100 to 160 mm). Every figure is in mm, as printed: "a ± b" is
//! the mean and SD over the ten groups of that size; the 30-pose column has one group and no ±.
//!
//! Accuracy is the distance of the mean of the 22 pinhead estimates from the reference; precision the mean distance
//! of the estimates from their centroid. The tracking rig is the narrow (da Vinci) rig in every row.

use serde::Serialize;

/// Which rig calibrated the ultrasound and which tracked the probe during reconstruction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Rigs {
    /// The narrow rig (5 mm baseline) both calibrated and tracked.
    NarrowNarrow,
    /// The wide rig (75 mm baseline) calibrated, the narrow rig tracked.
    WideNarrow,
}

impl Rigs {
    /// "calibration rig / tracking rig", as the tables label rows.
    pub fn label(self) -> &'static str {
        match self {
            Rigs::NarrowNarrow => "narrow / narrow",
            Rigs::WideNarrow => "wide / narrow",
        }
    }
}

/// One published figure: mean, and the SD over groups when there were several.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Cell {
    /// The mean (mm).
    pub mean_mm: f64,
    /// The SD over the groups (mm); `None` for a single group.
    pub sd_mm: Option<f64>,
}

const fn cell(mean_mm: f64, sd_mm: f64) -> Cell {
    Cell {
        mean_mm,
        sd_mm: Some(sd_mm),
    }
}

const fn single(mean_mm: f64) -> Cell {
    Cell {
        mean_mm,
        sd_mm: None,
    }
}

/// A row of Tables 1 and 2: one rig pairing, the figure for groups of 10, 15 and 30 poses.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PaperRow {
    /// The table (1: accuracy, 2: precision).
    pub table: u8,
    /// The rigs.
    pub rigs: Rigs,
    /// Groups of 10, 15 and 30 poses.
    pub cells: [Cell; 3],
}

/// The group sizes of Tables 1 and 2's columns.
pub const TABLE_1_2_GROUP_SIZES: [usize; 3] = [10, 15, 30];

/// Tables 1 (accuracy) and 2 (precision), as published.
pub const PAPER_TABLE_1_2: [PaperRow; 4] = [
    PaperRow {
        table: 1,
        rigs: Rigs::NarrowNarrow,
        cells: [cell(3.3, 1.3), cell(3.3, 0.9), single(3.1)],
    },
    PaperRow {
        table: 1,
        rigs: Rigs::WideNarrow,
        cells: [cell(1.5, 0.4), cell(1.4, 0.3), single(1.3)],
    },
    PaperRow {
        table: 2,
        rigs: Rigs::NarrowNarrow,
        cells: [cell(1.3, 0.2), cell(1.4, 0.1), single(1.3)],
    },
    PaperRow {
        table: 2,
        rigs: Rigs::WideNarrow,
        cells: [cell(1.2, 0.1), cell(1.1, 0.1), single(1.2)],
    },
];

/// A row of Table 3 (probe at ~160 mm, groups of 15, no ultrasound recalibration).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Table3Row {
    /// The rigs.
    pub rigs: Rigs,
    /// The focus (mm) of the camera calibration used for tracking: 100 (stale) or 160 (correct).
    pub calibration_focus_mm: u32,
    /// Accuracy.
    pub accuracy: Cell,
    /// Precision.
    pub precision: Cell,
}

/// Table 3, as published.
pub const PAPER_TABLE_3: [Table3Row; 4] = [
    Table3Row {
        rigs: Rigs::NarrowNarrow,
        calibration_focus_mm: 100,
        accuracy: cell(19.2, 0.7),
        precision: cell(1.8, 0.2),
    },
    Table3Row {
        rigs: Rigs::WideNarrow,
        calibration_focus_mm: 100,
        accuracy: cell(20.2, 0.2),
        precision: cell(1.5, 0.1),
    },
    Table3Row {
        rigs: Rigs::NarrowNarrow,
        calibration_focus_mm: 160,
        accuracy: cell(2.6, 1.0),
        precision: cell(1.8, 0.2),
    },
    Table3Row {
        rigs: Rigs::WideNarrow,
        calibration_focus_mm: 160,
        accuracy: cell(0.8, 0.4),
        precision: cell(1.5, 0.1),
    },
];

/// The discussion's extra accuracies (mm, 30-pose calibrations): wide calibration with wide tracking, and narrow
/// calibration with wide tracking.
pub const PAPER_DISCUSSION_WIDE_WIDE_MM: f64 = 0.6;
/// See [`PAPER_DISCUSSION_WIDE_WIDE_MM`].
pub const PAPER_DISCUSSION_NARROW_WIDE_MM: f64 = 2.45;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_signatures_hold_in_its_own_figures() {
        // Issue 13 checks the lab against these signatures; they must hold in the published data itself.
        let acc = |rigs| {
            PAPER_TABLE_1_2
                .iter()
                .find(|r| r.table == 1 && r.rigs == rigs)
                .unwrap()
        };
        let (nn, wn) = (acc(Rigs::NarrowNarrow), acc(Rigs::WideNarrow));
        for k in 0..3 {
            assert!(
                nn.cells[k].mean_mm > wn.cells[k].mean_mm,
                "narrow/narrow is worse"
            );
        }
        // The 10-pose ± over the 15-pose ± is near 1.4 (overlapping groups).
        let ratio = nn.cells[0].sd_mm.unwrap() / nn.cells[1].sd_mm.unwrap();
        assert!((ratio - 1.44).abs() < 0.05, "{ratio}");
        // ~20 mm after the uncorrected focus change, and 19.2 < 20.2.
        assert!(PAPER_TABLE_3[0].accuracy.mean_mm < PAPER_TABLE_3[1].accuracy.mean_mm);
        assert!(
            PAPER_TABLE_3
                .iter()
                .take(2)
                .all(|r| r.accuracy.mean_mm > 19.0)
        );
    }
}
