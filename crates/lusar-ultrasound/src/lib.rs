//! # lusar-ultrasound
//!
//! Ultrasound side of lusar: PLUS file formats, wire-echo segmentation; N-wire geometry and the ultrasound
//! calibration solver.
//!
//! - [`sequence`]: PLUS tracked sequence files (MetaImage `.mha`/`.mhd`, NRRD `.nrrd`/`.nhdr`), read and written.
//! - [`config`]: PLUS device-set XML (`PlusConfiguration`): the N-wire phantom definition, the segmentation
//!   parameters and the coordinate definitions.
//! - [`plus_results`]: PLUS's calibration results and segmentation baselines, to compare against.
//! - [`segmentation`]: wire-echo segmentation of N-wire phantom frames (PLUS's method): dot candidates, candidate
//!   lines, N-pattern labelling, diagnostic pictures.
//! - [`point_target`]: a point target (the pinhead) found in each frame and mapped through the tracked pose and the
//!   calibration into the camera frame, with its propagated covariance; accuracy and precision statistics.
//! - [`homogeneous`]: the row-major 4x4 matrices PLUS stores; [`naming`]: PLUS `AToB` ↔ lusar `b_from_a`.
//! - [`merge`]: a PLUS sequence whose probe and reference transforms come from a camera tracker (poses given as
//!   plain matrices), with untracked frames marked `INVALID`.
//! - [`handedness`]: whether the echoes say the frames are mirrored relative to their declared orientation.
//! - [`pipeline`]: segmentation to calibration with its metrics; [`calibration::record`]: the calibration record
//!   file (`write_us_calibration`, `read_us_calibration`).
//!
//! ## Conventions
//! - Transforms are named `a_from_b` in lusar; PLUS's `AToB` is lusar's `b_from_a`
//!   (`ProbeToTracker` = `tracker_from_probe`). The data keeps PLUS's names; names are converted only at this
//!   boundary ([`naming`]). A matrix from a file is a [`homogeneous::HomogeneousMatrix`] (it may carry scale, as
//!   `ImageToProbe` does); rigid transforms are converted with a check.
//! - Units: millimetres inside; angles in degrees only where a PLUS file has them, with `_deg` in the name.
//! - Pixels: `(x, y)` = (column, row) from the top-left pixel of the image as stored; (0, 0) is the centre of that
//!   pixel.
//! - No function panics on any input: errors are [`UltrasoundError`], naming the file, the line and the frame.
#![deny(missing_docs)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod calibration;
pub mod config;
pub mod error;
pub mod handedness;
pub mod homogeneous;
pub mod merge;
pub mod naming;
pub mod nwire;
pub mod pipeline;
pub mod plus_results;
pub mod point_target;
pub mod quality;
pub mod segmentation;
pub mod sequence;

pub use calibration::{UsCalibrationRecord, read_us_calibration, write_us_calibration};
pub use config::{DeviceSet, read_device_set};
pub use error::{Location, Result, UltrasoundError};
pub use homogeneous::HomogeneousMatrix;
pub use merge::{MergeOptions, MergeSummary, merge_tracking};
pub use point_target::{
    CalibrationWithCovariance, PointEstimate, PointStatistics, PointStatus, PointTargetConfig,
    ReconstructionConfig, TrackedPose, point_statistics, reconstruct_points,
};
pub use segmentation::{
    FrameSegmentation, LabelledPattern, SegmentationConfig, SegmentationFailure, Segmenter,
    segment_frame,
};
pub use sequence::{
    Frame, FrameFields, FrameTransform, ImageOrientation, ImageStatus, PixelType, ReadOptions,
    Reorientation, Sequence, SequenceFormat, SequenceHeader, SequenceReader, TransformStatus,
    WriteOptions, read_sequence, read_sequence_bytes, read_sequence_mf, read_sequence_with,
    write_sequence,
};
