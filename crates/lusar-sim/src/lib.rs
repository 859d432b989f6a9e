//! # lusar-sim
//!
//! The virtual lab: renders what the paper's apparatus would record (stereo images of the calibration board and of
//! the tracked probe over the N-wire phantom, ultrasound B-mode frames of the wires and the pinhead) in the formats
//! of real recordings (PNG images, PLUS `.mha` sequences, PLUS device-set XML, the project's TOML models), with the
//! ground truth beside them. The pipeline cannot tell the data from real data except that the truth exists.
//!
//! ## Conventions
//! - **Transforms** are `a_from_b` (`camera_from_probe` maps probe coordinates to camera coordinates); files hold
//!   them as row-major 4x4 matrices. `camera` is the rig's left camera; the right one is at `right_from_left`.
//! - **Frames**: `probe` and `face` as `lusar_models` (probe: origin at the array's face, x along the array, z
//!   along the beam); `image` as `docs/conventions.md` (x along the array, y in depth, mm); `phantom` as
//!   `lusar_models::PhantomFiducials::paper` (z down into the phantom); `board` origin at the first inner corner.
//! - **Units:** mm and radians inside; degrees only in `_deg` fields. Pixel (0, 0) is the centre of the top-left
//!   pixel.
//! - **Randomness:** every draw comes from a `ChaCha8Rng` seeded from the dataset's seed and the part's name, so
//!   the same seed gives the same bytes, and one part does not depend on which others are written.
//! - **Errors:** [`SimError`], naming the parameter (its path in the apparatus) or the file.
//!
//! ## Modules
//! [`apparatus`] (every figure, the paper preset, TOML), [`rig`] (cameras and the focus model), [`nwire_phantom`] (the
//! triple N-wire phantom), [`poses`] (samplers), [`scene`] (camera scenes and visibility), [`render`] (camera and
//! ultrasound renderers), [`truth`] (ground-truth records), [`dataset`] (the whole dataset on disk), [`plus_xml`]
//! (the PLUS device set), [`lab`] (planning and rendering parts), [`stereo_pair`] (the probe through any stereo rig,
//! for tests and benchmarks), [`frame`] (8-bit images), [`error`].
#![deny(missing_docs)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod apparatus;
pub mod dataset;
pub mod error;
pub mod frame;
pub mod lab;
pub mod nwire_phantom;
pub mod plus_xml;
pub mod poses;
pub mod render;
pub mod rig;
pub mod scene;
pub mod stereo_pair;
pub mod toml_out;
pub mod truth;

pub use apparatus::{
    Apparatus, Job, Kind, MAX_ATTEMPTS_PER_POSE, MAX_BOARD_VIEWS, MAX_SWEEP_POSES,
};
pub use dataset::{DatasetOptions, DatasetSummary, write_dataset};
pub use error::{Result, SimError};
pub use frame::GreyFrame;
pub use lab::{Lab, Models};
pub use rig::{Intrinsics, RigSpec};
pub use stereo_pair::PairRenderer;
