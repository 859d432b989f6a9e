//! Point-target reconstruction: find a point target (the paper's 2.5 mm pinhead) in each ultrasound frame, map it
//! through the tracked pose and the ultrasound calibration into the camera frame, and report each estimate with its
//! propagated covariance and the statistics of the estimates.
//!
//! - [`segment`]: the target in one B-mode frame (smoothing, threshold relative to the frame's range, the strongest
//!   blob, its echo position, the optional front-surface correction), with a reason when nothing is found.
//! - [`map`]: `camera_from_probe · probe_from_image · p_image` with its 3x3 covariance to first order, from the
//!   tracking's 6x6, the calibration's 8x8 and the image point's covariances.
//! - [`stats`]: accuracy and precision as the paper defines them, the mean and RMS distances, per-axis errors.
//! - [`reconstruct_points`]: the three together over a sequence, one [`PointEstimate`] per frame.
//! - [`record`]: the file `lusar reconstruct` writes (per-frame estimates with covariances, statistics).
//!
//! # Conventions
//! Transforms `a_from_b`; mm and radians; pixels `(x, y)` = (column, row) with (0, 0) the centre of the top-left
//! pixel; the image frame has x along the array, y in depth, z = x × y, and pixel `(x, y)` at `(sx x, sy y, 0)` mm
//! with the calibration's spacing. Covariances of poses are of `[rvec, tvec]` ([`map`] says which perturbation).

mod blobs;
pub mod map;
pub mod record;
pub mod segment;
pub mod stats;

pub use map::{CalibrationWithCovariance, ImagePoint, MappedPoint, TrackedPose, map_point};
pub use record::{
    ReconstructionRecord, ReconstructionSources, read_reconstruction, write_reconstruction,
};
pub use segment::{
    BlobCandidate, PointTarget, PointTargetConfig, PointTargetFailure, PointTargetSegmentation,
    PositionEstimator, segment_point_target,
};
pub use stats::{PointStatistics, point_statistics};

use crate::error::{Location, Result, UltrasoundError};
use crate::sequence::{ImageStatus, PixelType, Sequence};

/// Settings of [`reconstruct_points`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ReconstructionConfig {
    /// The segmentation's settings. Default [`PointTargetConfig::default`].
    pub segmentation: PointTargetConfig,
    /// Standard deviation (mm) of the target's offset from the image plane, entered into each estimate's covariance
    /// along the image normal. One frame cannot observe it; it comes from the protocol (an operator centring the
    /// target in the beam's slab; the virtual lab leaves up to `poses.pinhead_elevation_jitter_mm`, uniform, so
    /// `jitter / √3`). Default 0: not modelled.
    pub elevation_sd_mm: f64,
}

/// What became of one frame.
#[derive(Debug, Clone, PartialEq)]
pub enum PointStatus {
    /// The target was found and mapped into the camera frame.
    Reconstructed,
    /// The frame's image is marked `INVALID` (PLUS writes a blank image for such frames).
    ImageInvalid,
    /// No target in the frame.
    NoTarget(PointTargetFailure),
    /// The target was found, but the frame has no tracked pose.
    NotTracked,
}

impl std::fmt::Display for PointStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Reconstructed => write!(f, "reconstructed"),
            Self::ImageInvalid => write!(f, "the image is marked INVALID"),
            Self::NoTarget(why) => write!(f, "no target: {why}"),
            Self::NotTracked => write!(f, "the probe was not tracked in this frame"),
        }
    }
}

/// One frame's result.
#[derive(Debug, Clone, PartialEq)]
pub struct PointEstimate {
    /// 0-based frame index in the sequence.
    pub frame: usize,
    /// What happened.
    pub status: PointStatus,
    /// The target in the image, when found (also for frames without a pose).
    pub target: Option<PointTarget>,
    /// The point in the camera frame with its covariance, when reconstructed.
    pub point: Option<MappedPoint>,
}

/// Segments the target in one 8-bit frame and maps it (see [`reconstruct_points`]); the frame index is only
/// copied into the result. The calibration's spacing converts the segmentation's mm settings to pixels.
pub fn reconstruct_point(
    frame: usize,
    image: &[u8],
    width: usize,
    height: usize,
    pose: Option<&TrackedPose>,
    calibration: &CalibrationWithCovariance,
    config: &ReconstructionConfig,
) -> Result<PointEstimate> {
    let seg = segment_point_target(
        image,
        width,
        height,
        calibration.calibration.spacing_mm,
        &config.segmentation,
    )?;
    let target = match seg.outcome {
        Ok(t) => t,
        Err(why) => {
            return Ok(PointEstimate {
                frame,
                status: PointStatus::NoTarget(why),
                target: None,
                point: None,
            });
        }
    };
    let Some(pose) = pose else {
        return Ok(PointEstimate {
            frame,
            status: PointStatus::NotTracked,
            target: Some(target),
            point: None,
        });
    };
    let image_point = ImagePoint {
        px: target.px,
        covariance_px: target.covariance_px,
        elevation_sd_mm: config.elevation_sd_mm,
    };
    let point = map_point(&image_point, calibration, pose)?;
    Ok(PointEstimate {
        frame,
        status: PointStatus::Reconstructed,
        target: Some(target),
        point: Some(point),
    })
}

/// Reconstructs the point target in every frame of an 8-bit sequence: `poses[i]` is frame `i`'s tracked
/// `camera_from_probe` (`None`: not tracked), `calibration` the ultrasound calibration with its covariance. One
/// estimate per frame, in order, each with its status; frames marked `INVALID` are reported, never dropped.
///
/// The segmentation's mm settings are converted with the calibration's spacing, not the file's `ElementSpacing`
/// (PLUS usually writes `1 1 1` there and keeps the real spacing in the calibration). Errors: a 16-bit sequence, a
/// pose list whose length differs from the frame count, an invalid configuration or covariance.
pub fn reconstruct_points(
    sequence: &Sequence,
    poses: &[Option<TrackedPose>],
    calibration: &CalibrationWithCovariance,
    config: &ReconstructionConfig,
) -> Result<Vec<PointEstimate>> {
    if sequence.pixel_type() != PixelType::U8 {
        return Err(UltrasoundError::Unsupported {
            at: Location::file(sequence.source()),
            what: "point-target segmentation reads 8-bit B-mode frames, the sequence has 16-bit pixels"
                .to_string(),
        });
    }
    if poses.len() != sequence.frame_count() {
        return Err(UltrasoundError::PointTarget(format!(
            "{}: {} poses for {} frames (one pose, or None, per frame)",
            sequence.source().display(),
            poses.len(),
            sequence.frame_count()
        )));
    }
    config.segmentation.validate()?;
    let (w, h) = (sequence.width(), sequence.height());
    sequence
        .frames()
        .zip(poses)
        .map(|(frame, pose)| {
            if frame.fields.image_status == Some(ImageStatus::Invalid) {
                return Ok(PointEstimate {
                    frame: frame.index,
                    status: PointStatus::ImageInvalid,
                    target: None,
                    point: None,
                });
            }
            reconstruct_point(
                frame.index,
                frame.image,
                w,
                h,
                pose.as_ref(),
                calibration,
                config,
            )
        })
        .collect()
}
