//! # lusar-tracking
//!
//! Stereo tracking: finds the probe's strip checkerboards in a stereo pair, estimates `camera_from_probe` (with its
//! covariance) by two methods, tracks it over frames with a predicted region of interest, and registers the
//! phantom's fiducials (`camera_from_phantom`). The models it registers to, the probe's marker ([`ProbeMarker`]) and
//! the phantom's fiducials ([`PhantomFiducials`]), live in `lusar_models` (re-exported here at their old paths:
//! [`marker`], [`fiducials`], [`marker_toml`]), so the virtual lab renders them without compiling the tracker.
//!
//! ## Conventions
//! - **Frames:** `probe` is the transducer's marker frame (the paper's T): origin at the centre of the array's
//!   surface, x along the array (the ultrasound image's lateral axis), z along the beam (depth, into tissue),
//!   y = z × x (elevation). `face` is one marker board's frame, as OpenCV's board frame: origin at strip vertex
//!   (0, 0), x along the long side, y across, z *into* the probe (the outward normal is −z), so a camera sees the
//!   face's front when the face's z axis points away from it. `phantom` is the phantom frame (the paper's Ph).
//! - **Transforms** are `a_from_b`: [`MarkerFace::probe_from_face`] maps face coordinates to probe coordinates.
//! - **Units:** millimetres and radians.
//! - **Point ids:** a face's strip vertices have the local ids of `lusar_vision::strip` (row-major over the
//!   `(squares_long + 1) x 3` vertex grid, as `lusar_models::MarkerFace::local_id_of`; `tests/strip_ids.rs` checks
//!   that the two agree); the marker's id of a point is `face.id_offset + local id`, unique over the marker.
//! - **Cameras:** [`Side`] is `lusar_camera::Side` (left or right camera of the rig).
//! - **Poses:** `camera_from_probe` and `camera_from_phantom`, `camera` = the rig's left camera; covariances are
//!   6x6 in `[rvec, tvec]` (rad, mm) of that transform, for the stated pixel noise σ.
//! - **Never a wrong id:** ids come from the detector's own identification; a predicted region of interest can
//!   only veto a detection ([`detect`]).
//!
//! ## Modules
//! [`marker`], [`fiducials`], [`marker_toml`] (`lusar_models`' modules, re-exported), [`observation`] (what a frame
//! shows), [`detect`] (strip search in a stereo pair, ROI), [`pose`] (methods, results, "not tracked"),
//! [`triangulate_register`] (the paper's method: triangulate, then register), [`stereo_reprojection`] (minimise the
//! reprojection error in both images; Cramér-Rao bound), `planar_pose` (single-camera start), [`tracker`]
//! (video), [`phantom_registration`] (fiducials, `camera_from_phantom`), [`rig`] (rig files), [`tracked_sequence`]
//! and [`phantom_record`] (the record files the next stages read: the tracked pose sequence, the phantom
//! registration), [`calibration_library`], [`focus_score`] and [`focus_select`], [`focus_refine`], [`focus_record`] (pre-calibrated focus settings:
//! the library, each setting's score from the marker, the choice over frames and the stale flag, the
//! online refinement of the channels' offset), [`chi_square`],
//! [`error`].
#![deny(missing_docs)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod calibration_library;
pub mod chi_square;
pub mod detect;
pub mod error;
pub mod focus_record;
pub mod focus_refine;
pub mod focus_score;
pub mod focus_select;
pub mod observation;
pub mod phantom_record;
pub mod phantom_registration;
mod pixel_aspect;
pub(crate) mod planar_pose;
pub mod pose;
mod record_file;
pub mod rig;
pub mod stereo_reprojection;
mod symmetry;
pub mod tracked_sequence;
pub mod tracker;
pub mod triangulate_register;

/// The probe marker model (`lusar_models::marker`, re-exported at its old path).
pub mod marker {
    pub use lusar_models::marker::*;
}
/// The phantom's fiducials (`lusar_models::fiducials`, re-exported at its old path).
pub mod fiducials {
    pub use lusar_models::fiducials::*;
}
/// The models' TOML files (`lusar_models::marker_toml`, re-exported at its old path).
pub mod marker_toml {
    pub use lusar_models::marker_toml::*;
}

pub use calibration_library::{CalibrationLibrary, CalibrationSetting, read_calibration_library};
pub use error::{Result, TrackingError};
pub use focus_record::{FocusRecord, SettingBrief};
pub use focus_refine::{ChannelOffsetEstimate, ChannelOffsetRefiner};
pub use focus_score::{FocusConfig, FocusOutcome, FrameFocusScores, SettingScore, score_settings};
pub use focus_select::{FocusDecision, FocusSelector};
pub use lusar_models::{
    FaceColour, Fiducial, MarkerFace, MarkerPoint, ModelsError, PhantomFiducials, ProbeMarker,
};
pub use observation::{MarkerObservations, PointObservation, Side};
pub use phantom_record::{
    FiducialRecord, PhantomRegistration, RegistrationMethod, RegistrationStatus,
    read_phantom_registration, write_phantom_registration,
};
pub use pose::{
    NotTracked, PoseConfig, PoseEstimate, PoseMethod, PoseOutcome, SigmaSource, estimate_pose,
};
pub use rig::read_rig;
pub use tracked_sequence::{
    FrameStatus, TrackedFrame, TrackedSequence, read_tracked_sequence, write_tracked_sequence,
};
pub use tracker::{FrameResult, Prediction, Tracker, TrackerConfig, track_frame};
