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
//! ## Modules
//! [`marker`] (probe marker model), [`fiducials`] (phantom fiducials), [`marker_toml`] (the TOML files),
//! [`error`].
#![deny(missing_docs)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod error;
pub mod fiducials;
pub mod marker;
pub mod marker_toml;

pub use error::{Result, TrackingError};
pub use fiducials::{Fiducial, PhantomFiducials};
pub use marker::{FaceColour, MarkerFace, MarkerPoint, ProbeMarker};
