//! Stream sources: what the server sends per frame, built from recorded files (a tracked pose sequence, an ultrasound
//! calibration and an ultrasound sequence) or, by the CLI, from the virtual lab.
//!
//! Each [`StreamFrame`] becomes, as PlusServer names them (PLUS `PlusServer` device set, `<Transform Name=...>` and
//! `<Image Name="Image" EmbeddedTransformToFrame="Reference">`): TRANSFORM `ProbeToReference` (`reference_from_probe`,
//! the reference being lusar's camera frame), TRANSFORM `ImageToProbe` (pixels to probe mm, spacing included, as
//! PLUS's calibration matrix) and IMAGE `Image` placed by `reference_from_probe * image_to_probe`. Units mm.

use std::sync::Arc;

use lusar_tracking::TrackedSequence;
use lusar_ultrasound::calibration::UsCalibration;
use lusar_ultrasound::{PixelType, Sequence};
use nalgebra::Matrix4;

use crate::error::{ArError, Result};

/// Device name of the probe's pose.
pub const PROBE_TO_REFERENCE: &str = "ProbeToReference";
/// Device name of the ultrasound calibration.
pub const IMAGE_TO_PROBE: &str = "ImageToProbe";
/// Device name of the ultrasound image.
pub const IMAGE: &str = "Image";

/// One ultrasound frame's pixels.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameImage {
    /// Width in pixels.
    pub width: u16,
    /// Height in pixels.
    pub height: u16,
    /// 16-bit pixels (little-endian) rather than 8-bit.
    pub sixteen_bit: bool,
    /// The pixels, row by row from the top-left.
    pub pixels: Arc<[u8]>,
}

/// What is sent for one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct StreamFrame {
    /// 0-based frame index in its source.
    pub index: usize,
    /// `reference_from_probe` (mm), `None` when the probe was not tracked in this frame: then no ProbeToReference
    /// and no IMAGE are sent, only ImageToProbe and a STATUS `ProbeToReference` saying "not tracked".
    pub reference_from_probe: Option<Matrix4<f64>>,
    /// PLUS's `ImageToProbe`: pixels `(x, y, 0, 1)` to probe mm.
    pub image_to_probe: Matrix4<f64>,
    /// The ultrasound image.
    pub image: Option<FrameImage>,
}

impl StreamFrame {
    /// The IMAGE's ijk-to-world matrix: pixels to reference mm, `reference_from_probe * image_to_probe`.
    pub fn image_to_reference(&self) -> Option<Matrix4<f64>> {
        self.reference_from_probe.map(|r| r * self.image_to_probe)
    }
}

/// The frames of a recording: tracked poses (one per ultrasound frame), the ultrasound calibration and the sequence.
pub fn frames_from_records(
    track: &TrackedSequence,
    calibration: &UsCalibration,
    sequence: &Sequence,
) -> Result<Vec<StreamFrame>> {
    if track.frames.len() != sequence.frame_count() {
        return Err(ArError::Source(format!(
            "the tracked sequence has {} frames, the ultrasound sequence {}",
            track.frames.len(),
            sequence.frame_count()
        )));
    }
    let (width, height) = (
        u16::try_from(sequence.width()),
        u16::try_from(sequence.height()),
    );
    let (Ok(width), Ok(height)) = (width, height) else {
        return Err(ArError::Source(format!(
            "frames of {}x{} pixels do not fit OpenIGTLink's 16-bit image size",
            sequence.width(),
            sequence.height()
        )));
    };
    let image_to_probe = calibration.image_to_probe();
    let mut frames = Vec::with_capacity(track.frames.len());
    for (tracked, us) in track.frames.iter().zip(sequence.frames()) {
        let pose = tracked
            .camera_from_probe_isometry()
            .map_err(|e| ArError::Source(format!("frame {}: {e}", tracked.frame)))?;
        let image = (width > 0 && height > 0).then(|| FrameImage {
            width,
            height,
            sixteen_bit: sequence.pixel_type() == PixelType::U16,
            pixels: Arc::from(us.image),
        });
        frames.push(StreamFrame {
            index: us.index,
            reference_from_probe: pose.map(|p| p.to_homogeneous()),
            image_to_probe,
            image,
        });
    }
    Ok(frames)
}
