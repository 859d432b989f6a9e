//! # lusar-tracking
//!
//! Marker models and stereo tracking: the probe's strip checkerboards ([`ProbeMarker`]) and the phantom's fiducials
//! ([`PhantomFiducials`]), as plain data read from and written to TOML, with the paper's apparatus as presets.
//! The simulator renders these same models; the tracker registers detections to them.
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
//!   `(squares_long + 1) x 3` vertex grid); the marker's id of a point is `face.id_offset + local id`, unique over
//!   the marker.
//!
//! - **Poses:** `camera_from_probe` and `camera_from_phantom`, `camera` = the rig's left camera; covariances are
//!   6x6 in `[rvec, tvec]` (rad, mm) of that transform, for the stated pixel noise σ.
//! - **Never a wrong id:** ids come from the detector's own identification; a predicted region of interest can
//!   only veto a detection ([`detect`]).
//!
//! ## Modules
//! [`marker`] (probe marker model), [`fiducials`] (phantom fiducials), [`marker_toml`] (the TOML files),
//! [`observation`] (what a frame shows), [`detect`] (strip search in a stereo pair, ROI), [`pose`] (methods,
//! results, "not tracked"), [`paper`] (triangulate + register), [`optimal`] (stereo reprojection minimisation,
//! Cramér-Rao bound), [`planar_pose`] (single-camera start), [`tracker`] (video), [`phantom`] (fiducials,
//! `camera_from_phantom`), [`rig`] (rig files), [`tracked_sequence`] and [`phantom_record`] (the record files the
//! next stages read: the tracked pose sequence, the phantom registration), [`error`].
#![deny(missing_docs)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod detect;
pub mod error;
pub mod fiducials;
pub mod marker;
pub mod marker_toml;
pub mod observation;
pub mod optimal;
pub mod paper;
pub mod phantom;
pub mod phantom_record;
pub mod planar_pose;
pub mod pose;
mod record_file;
pub mod rig;
pub mod tracked_sequence;
pub mod tracker;

pub use error::{Result, TrackingError};
pub use fiducials::{Fiducial, PhantomFiducials};
pub use marker::{FaceColour, MarkerFace, MarkerPoint, ProbeMarker};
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
