//! One frame of a sequence: its image bytes and its per-frame fields.
//!
//! PLUS stores per-frame fields in the header as `Seq_FrameNNNN_<Name> = <value>`. This module gives them types:
//! - `<Name>Transform` (16 numbers, row-major 4x4) with `<Name>TransformStatus` (`OK`, `INVALID`, ...) becomes a
//!   [`FrameTransform`] keyed by `<Name>` (`ProbeToTracker`, which lusar calls `tracker_from_probe`);
//! - `Timestamp` (seconds) becomes [`FrameFields::timestamp`];
//! - `ImageStatus` (`Status` in PLUS's NRRD files) becomes [`FrameFields::image_status`];
//! - every other field is kept as a string in [`FrameFields::other`].

use std::collections::BTreeMap;
use std::path::Path;

use nalgebra::Isometry3;

use crate::error::{Location, Result, UltrasoundError};
use crate::homogeneous::HomogeneousMatrix;
use crate::naming::plus_name_from_lusar;

/// The status PLUS records beside each transform.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TransformStatus {
    /// `OK`: the tracker saw the tool.
    Ok,
    /// Any other recorded word (`INVALID`, or older PLUS's `MISSING`, `OUT_OF_VIEW`, ...), kept as written.
    NotOk(String),
    /// The file has no `<Name>TransformStatus` field for this transform (older files, or files from other tools).
    Unrecorded,
}

impl TransformStatus {
    /// Parses a recorded status word (`OK` in any case is [`TransformStatus::Ok`]).
    pub fn parse(word: &str) -> Self {
        if word.eq_ignore_ascii_case("OK") {
            Self::Ok
        } else {
            Self::NotOk(word.to_string())
        }
    }

    /// The word written to a file, `None` for [`TransformStatus::Unrecorded`].
    pub fn as_word(&self) -> Option<&str> {
        match self {
            Self::Ok => Some("OK"),
            Self::NotOk(w) => Some(w),
            Self::Unrecorded => None,
        }
    }
}

/// A transform recorded for one frame, with its status.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameTransform {
    /// The matrix as written (PLUS `AToB`, i.e. lusar's `b_from_a`); not necessarily rigid.
    pub matrix: HomogeneousMatrix,
    /// Whether the tracker reported it valid.
    pub status: TransformStatus,
}

/// Whether a frame's image is valid (`ImageStatus`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageStatus {
    /// `OK`.
    Ok,
    /// `INVALID`: PLUS writes a blank image for such frames.
    Invalid,
}

impl ImageStatus {
    /// Parses `OK` or `INVALID` (any case).
    pub fn parse(word: &str) -> Option<Self> {
        if word.eq_ignore_ascii_case("OK") {
            Some(Self::Ok)
        } else if word.eq_ignore_ascii_case("INVALID") {
            Some(Self::Invalid)
        } else {
            None
        }
    }

    /// The word written to a file.
    pub fn as_word(&self) -> &'static str {
        match self {
            Self::Ok => "OK",
            Self::Invalid => "INVALID",
        }
    }
}

/// The per-frame fields of one frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FrameFields {
    /// `Timestamp` in seconds, when recorded.
    pub timestamp: Option<f64>,
    /// `ImageStatus`, when recorded.
    pub image_status: Option<ImageStatus>,
    /// Transforms by PLUS name without the `Transform` suffix (`ProbeToTracker`).
    pub transforms: BTreeMap<String, FrameTransform>,
    /// Every other per-frame field, by name, as written.
    pub other: BTreeMap<String, String>,
}

impl FrameFields {
    /// The names of the per-frame fields these values are written as (`ProbeToTrackerTransform`,
    /// `ProbeToTrackerTransformStatus`, `Timestamp`, `ImageStatus`, ...), sorted. Used to check that every frame
    /// of a file records the same fields.
    pub fn field_names(&self) -> Vec<String> {
        let mut names: Vec<String> = Vec::new();
        for (name, t) in &self.transforms {
            names.push(format!("{name}Transform"));
            if t.status != TransformStatus::Unrecorded {
                names.push(format!("{name}TransformStatus"));
            }
        }
        if self.timestamp.is_some() {
            names.push(TIMESTAMP_FIELD.to_string());
        }
        if self.image_status.is_some() {
            names.push(IMAGE_STATUS_FIELD.to_string());
        }
        names.extend(self.other.keys().cloned());
        names.sort();
        names
    }
}

/// Per-frame field holding the acquisition time in seconds.
pub(crate) const TIMESTAMP_FIELD: &str = "Timestamp";
/// Per-frame field holding the image status in MetaImage files.
pub(crate) const IMAGE_STATUS_FIELD: &str = "ImageStatus";
/// Per-frame field holding the image status in PLUS's NRRD files.
pub(crate) const NRRD_IMAGE_STATUS_FIELD: &str = "Status";
/// Suffix of per-frame transform fields.
pub(crate) const TRANSFORM_SUFFIX: &str = "Transform";
/// Suffix of per-frame transform status fields.
pub(crate) const TRANSFORM_STATUS_SUFFIX: &str = "TransformStatus";

/// A view of one frame: its index, image bytes and fields. Borrowed from a [`super::Sequence`].
#[derive(Debug, Clone, Copy)]
pub struct Frame<'a> {
    /// 0-based frame index.
    pub index: usize,
    /// The image, row by row from the top-left pixel (`width * height` pixels; 16-bit pixels little-endian).
    pub image: &'a [u8],
    /// The per-frame fields.
    pub fields: &'a FrameFields,
    /// The file the frame came from (for error messages; `<memory>` for sequences built in memory).
    pub source: &'a Path,
}

impl<'a> Frame<'a> {
    /// The transform recorded as `<plus_name>Transform`, e.g. `transform("ProbeToTracker")`, which lusar calls
    /// `tracker_from_probe` (maps probe coordinates to tracker coordinates).
    pub fn transform(&self, plus_name: &str) -> Option<&'a FrameTransform> {
        self.fields.transforms.get(plus_name)
    }

    /// The transform lusar calls `lusar_name` (`"tracker_from_probe"` looks up PLUS's `ProbeToTracker`).
    pub fn transform_by_lusar_name(&self, lusar_name: &str) -> Option<&'a FrameTransform> {
        plus_name_from_lusar(lusar_name).and_then(|plus| self.fields.transforms.get(&plus))
    }

    /// The rigid transform `<plus_name>` (PLUS `AToB` = lusar `b_from_a`): an error naming the file, frame and
    /// transform when it is absent, when its status is not `OK` (a missing status counts as not OK), or when the
    /// matrix is not rigid (see [`HomogeneousMatrix::to_isometry`]).
    pub fn rigid_transform(&self, plus_name: &str) -> Result<Isometry3<f64>> {
        let fail = |message: String| UltrasoundError::Transform {
            at: Location::file(self.source),
            frame: self.index,
            name: plus_name.to_string(),
            message,
        };
        let t = self
            .transform(plus_name)
            .ok_or_else(|| fail("not recorded for this frame".to_string()))?;
        match &t.status {
            TransformStatus::Ok => {}
            TransformStatus::NotOk(w) => return Err(fail(format!("status is {w}, not OK"))),
            TransformStatus::Unrecorded => {
                return Err(fail(
                    "no TransformStatus recorded; cannot tell if it is valid".to_string(),
                ));
            }
        }
        t.matrix
            .to_isometry()
            .map_err(|source| UltrasoundError::TransformNotRigid {
                at: Location::file(self.source),
                frame: self.index,
                name: plus_name.to_string(),
                source,
            })
    }
}
