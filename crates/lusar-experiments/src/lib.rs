//! # lusar-experiments
//!
//! The paper's study as code, built up in pieces (issue 13): today the protocol's pose groups ([`groups`]), the
//! paper's published figures ([`paper_figures`]) and the report tables that set our figures beside them
//! ([`table`]). The end-to-end run (`lusar experiment paper`: rig calibrations, phantom registration, tracking with
//! both rigs, per-group ultrasound calibrations, pinhead reconstruction) will stand on these.
//!
//! ## Conventions
//! - Distances in mm; a table cell is the mean ± sample SD over its groups (the paper's "±"). That SD is
//!   conditional on every error the groups share (rig calibration, phantom registration, reference), so it says
//!   nothing about study-to-study spread: only repeated trials do.
//! - Randomness: every draw from a seeded `ChaCha8Rng`; the same seed gives the same groups.
#![deny(missing_docs)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod error;
pub mod groups;
pub mod paper_figures;
pub mod study;
pub mod table;

pub use error::{ExperimentError, Result};
pub use groups::{GroupPlan, PoseGroup, paper_groups};
pub use paper_figures::{Cell, PAPER_TABLE_1_2, PAPER_TABLE_3, PaperRow, Rigs, Table3Row};
pub use study::config::{ErrorModel, Protocol, StudyConfig};
pub use study::{StudyResult, run_study};
pub use table::{CellSummary, TableRow, markdown_table};
