//! # lusar-models
//!
//! The apparatus as data: the probe's marker ([`ProbeMarker`]: flat faces carrying strip checkerboards) and the
//! phantom's registration fiducials ([`PhantomFiducials`]), with the paper's apparatus as presets and their TOML
//! files ([`marker_toml`]). Plain data with validation, no image processing and no estimation: the tracker
//! (`lusar-tracking`) registers detections to these models and the virtual lab (`lusar-sim`) renders them, and
//! neither needs the other to do so.
//!
//! ## Conventions
//! - **Frames:** `probe` is the transducer's marker frame (the paper's T): origin at the centre of the array's
//!   surface, x along the array (the ultrasound image's lateral axis), z along the beam (depth, into tissue),
//!   y = z × x (elevation). `face` is one marker board's frame, as OpenCV's board frame: origin at strip vertex
//!   (0, 0), x along the long side, y across, z *into* the probe (the outward normal is −z), so a camera sees the
//!   face's front when the face's z axis points away from it. `phantom` is the phantom frame (the paper's Ph).
//! - **Transforms** are `a_from_b`: [`MarkerFace::probe_from_face`] maps face coordinates to probe coordinates.
//!   Files hold them as row-major 4x4 matrices.
//! - **Units:** millimetres and radians inside; degrees only in `_deg` names.
//! - **Point ids:** vertex `(c, r)` of a face's `(squares_long + 1) x (squares_short + 1)` vertex grid has the local
//!   id `r * (squares_long + 1) + c` (row-major; [`MarkerFace::local_id_of`]), the ids `lusar_vision::strip`
//!   gives a strip's points (`lusar-tracking`'s `tests/strip_ids.rs` checks that the two agree); the marker's id of
//!   a point is `face.id_offset + local id`, unique over the marker.
//! - **Errors:** one [`ModelsError`]; a model is checked when it is read ([`ProbeMarker::validate`],
//!   [`PhantomFiducials::validate`]), and files are written atomically through `lusar_io`.
//!
//! ## Modules
//! [`marker`] (the probe marker model and the paper's preset), [`fiducials`] (the phantom's fiducials and the
//! preset), [`marker_toml`] (reading and writing both as TOML), [`error`].
#![deny(missing_docs)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod error;
pub mod fiducials;
pub mod marker;
pub mod marker_toml;

pub use error::{ModelsError, Result, message_chain};
pub use fiducials::{Fiducial, PhantomFiducials};
pub use marker::{FaceColour, MarkerFace, MarkerPoint, ProbeMarker};
pub use marker_toml::{
    read_phantom_fiducials, read_probe_marker, write_phantom_fiducials, write_probe_marker,
};
