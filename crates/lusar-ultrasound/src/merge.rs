//! A tracked ultrasound sequence from poses found elsewhere: the per-frame probe and reference transforms of a PLUS
//! sequence replaced by those of a camera tracker (`lusar track`, `lusar track phantom`), so that the calibration
//! runs on camera-tracked data exactly as on a PLUS recording.
//!
//! # What is written
//! The tracker is the rig's left camera, and the phantom is its own reference (the device set's
//! `PhantomToReference` is the identity, as in the virtual lab's `plus-config.xml`). For every frame `i`:
//! - `ProbeToTracker` (PLUS `AToB` = lusar `tracker_from_probe`) = `camera_from_probe[i]` with status `OK`, or, for
//!   a frame that was not tracked, the identity with status `INVALID`, as PLUS writes a frame whose tool was not
//!   seen. The frame is kept (its image and timestamp unchanged), never dropped: frame `i` of the result is frame
//!   `i` of the input.
//! - `ReferenceToTracker` = `camera_from_phantom` with status `OK` (the phantom does not move during a recording).
//!
//! Transforms of these two names already in the sequence (from an external tracker) are replaced; every other field
//! is kept. The names are [`MergeOptions`]' (PLUS's fCal defaults).
//!
//! # Conventions
//! Matrices are PLUS's row-major 4x4 ([`HomogeneousMatrix`]), copied bit for bit: a pose read from a tracking
//! record is written unchanged. They must be rigid ([`HomogeneousMatrix::to_isometry`]). This crate knows nothing
//! of the tracker: the poses come in as plain matrices, whatever produced them. Frames are matched by index: the
//! camera and ultrasound frames of one index must have been taken together.

use crate::error::{Result, UltrasoundError};
use crate::homogeneous::HomogeneousMatrix;
use crate::sequence::{FrameTransform, Sequence, TransformStatus};

/// The status word PLUS writes for a transform the tracker did not see.
pub const INVALID_STATUS: &str = "INVALID";

/// Names of the transforms written by [`merge_tracking`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MergeOptions {
    /// The probe marker's transform (PLUS name). Default `ProbeToTracker`, as PLUS's fCal.
    pub probe_transform: String,
    /// The phantom's reference transform (PLUS name). Default `ReferenceToTracker`, as PLUS's fCal.
    pub reference_transform: String,
}

impl Default for MergeOptions {
    fn default() -> Self {
        Self {
            probe_transform: "ProbeToTracker".into(),
            reference_transform: "ReferenceToTracker".into(),
        }
    }
}

/// What [`merge_tracking`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MergeSummary {
    /// Frames in the sequence.
    pub frames: usize,
    /// Frames written with a tracked probe pose (status `OK`).
    pub tracked: usize,
    /// Frames written `INVALID`.
    pub invalid: usize,
}

fn check_rigid(m: &HomogeneousMatrix, what: String) -> Result<()> {
    m.to_isometry()
        .map(|_| ())
        .map_err(|e| UltrasoundError::Merge {
            message: format!("{what} is not a rigid transform"),
            source: Some(e),
        })
}

/// Replaces the probe and reference transforms of every frame of `sequence` (see the module documentation):
/// `camera_from_probe[i]` is frame `i`'s probe pose, `None` where it was not tracked. Errors when the counts differ
/// or a matrix is not rigid, before any frame is changed.
pub fn merge_tracking(
    mut sequence: Sequence,
    camera_from_probe: &[Option<HomogeneousMatrix>],
    camera_from_phantom: &HomogeneousMatrix,
    options: &MergeOptions,
) -> Result<(Sequence, MergeSummary)> {
    let frames = sequence.frame_count();
    if camera_from_probe.len() != frames {
        return Err(UltrasoundError::Merge {
            message: format!(
                "the sequence has {frames} frames but the tracking result has {}: they must be the same frames",
                camera_from_probe.len()
            ),
            source: None,
        });
    }
    if options.probe_transform == options.reference_transform || options.probe_transform.is_empty()
    {
        return Err(UltrasoundError::Merge {
            message: format!(
                "the probe and reference transforms need two different names, got {:?} and {:?}",
                options.probe_transform, options.reference_transform
            ),
            source: None,
        });
    }
    check_rigid(camera_from_phantom, "camera_from_phantom".into())?;
    for (i, m) in camera_from_probe.iter().enumerate() {
        if let Some(m) = m {
            check_rigid(m, format!("frame {i}: camera_from_probe"))?;
        }
    }
    let mut summary = MergeSummary {
        frames,
        tracked: 0,
        invalid: 0,
    };
    for (i, pose) in camera_from_probe.iter().enumerate() {
        let Some(fields) = sequence.frame_fields_mut(i) else {
            return Err(UltrasoundError::Merge {
                message: format!("frame {i} is missing from the sequence"),
                source: None,
            });
        };
        let probe = match pose {
            Some(m) => {
                summary.tracked += 1;
                FrameTransform {
                    matrix: *m,
                    status: TransformStatus::Ok,
                }
            }
            None => {
                summary.invalid += 1;
                FrameTransform {
                    matrix: HomogeneousMatrix::IDENTITY,
                    status: TransformStatus::NotOk(INVALID_STATUS.into()),
                }
            }
        };
        fields
            .transforms
            .insert(options.probe_transform.clone(), probe);
        fields.transforms.insert(
            options.reference_transform.clone(),
            FrameTransform {
                matrix: *camera_from_phantom,
                status: TransformStatus::Ok,
            },
        );
    }
    Ok((sequence, summary))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sequence::{FrameFields, PixelType};
    use nalgebra::{Isometry3, Vector3};

    fn sequence(n: usize) -> Sequence {
        let mut s = Sequence::new(2, 2, PixelType::U8);
        for i in 0..n {
            let mut f = FrameFields {
                timestamp: Some(i as f64),
                ..Default::default()
            };
            f.transforms.insert(
                "ProbeToTracker".into(),
                FrameTransform {
                    matrix: HomogeneousMatrix::IDENTITY,
                    status: TransformStatus::Ok,
                },
            );
            f.other.insert("Kept".into(), format!("{i}"));
            s.push_frame(&[i as u8; 4], f).unwrap();
        }
        s
    }

    fn pose(x: f64) -> HomogeneousMatrix {
        HomogeneousMatrix::from_isometry(&Isometry3::new(
            Vector3::new(x, 0.1 + 0.2, -0.0),
            Vector3::new(0.3, -0.2, 0.1),
        ))
    }

    #[test]
    fn tracked_frames_are_ok_untracked_invalid_and_kept() {
        let phantom = pose(50.0);
        let poses = [Some(pose(1.0)), None, Some(pose(3.0))];
        let (out, summary) =
            merge_tracking(sequence(3), &poses, &phantom, &MergeOptions::default()).unwrap();
        assert_eq!(
            summary,
            MergeSummary {
                frames: 3,
                tracked: 2,
                invalid: 1
            }
        );
        assert_eq!(out.frame_count(), 3);
        for (i, f) in out.frames().enumerate() {
            assert_eq!(f.image, &[i as u8; 4], "the image is kept");
            assert_eq!(f.fields.other["Kept"], format!("{i}"));
            let p = &f.fields.transforms["ProbeToTracker"];
            let r = &f.fields.transforms["ReferenceToTracker"];
            assert_eq!(r.matrix, phantom);
            assert_eq!(r.status, TransformStatus::Ok);
            match poses[i] {
                Some(m) => {
                    assert_eq!(p.matrix, m, "bit for bit");
                    assert_eq!(p.status, TransformStatus::Ok);
                }
                None => {
                    assert_eq!(p.matrix, HomogeneousMatrix::IDENTITY);
                    assert_eq!(p.status, TransformStatus::NotOk("INVALID".into()));
                    assert!(f.rigid_transform("ProbeToTracker").is_err());
                }
            }
        }
    }

    #[test]
    fn counts_and_non_rigid_matrices_are_refused() {
        let phantom = pose(50.0);
        let e = merge_tracking(
            sequence(3),
            &[Some(pose(1.0)), None],
            &phantom,
            &MergeOptions::default(),
        )
        .unwrap_err();
        assert!(e.to_string().contains("3 frames"), "{e}");
        assert!(e.to_string().contains("has 2"), "{e}");
        let mut scaled = pose(1.0);
        scaled.rows[0][0] *= 1.1;
        let e = merge_tracking(
            sequence(2),
            &[None, Some(scaled)],
            &phantom,
            &MergeOptions::default(),
        )
        .unwrap_err();
        assert!(e.to_string().contains("frame 1"), "{e}");
        let e =
            merge_tracking(sequence(1), &[None], &scaled, &MergeOptions::default()).unwrap_err();
        assert!(e.to_string().contains("camera_from_phantom"), "{e}");
    }
}
