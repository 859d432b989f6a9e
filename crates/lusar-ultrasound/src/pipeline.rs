//! End to end: a PLUS device set and tracked N-wire sequences to a calibration with its metrics.
//!
//! # Steps
//! 0. The sequences must be in MF orientation (declared `MF…` or nothing): the segmentation's wire labels assume
//!    it. Others are refused; [`crate::sequence::read_sequence_mf`] brings them to MF on read.
//! 1. Frames whose probe or reference transform is missing, not rigid or not OK (PLUS's `INVALID`: the tracker
//!    did not see the tool) are skipped with the reason; the others are segmented
//!    ([`crate::segmentation::Segmenter`]), and frames whose segmentation fails are skipped with the reason.
//! 2. `probe_from_phantom = (tracker_from_probe)⁻¹ · tracker_from_reference · reference_from_phantom`
//!    (PLUS: `inv(ProbeToTracker) · ReferenceToTracker · PhantomToReference`), and each N gives a middle-wire point
//!    ([`crate::calibration::wire_points`]).
//! 3. The closed form starts the Levenberg-Marquardt refinement, optionally inside k-sigma outlier rejection.
//! 4. Metrics: PRE3D on the calibration and validation points (mean, PLUS's 95 % trimmed mean, sd), the in-plane
//!    error of every wire on the validation frames, the reproducibility over disjoint thirds of the calibration
//!    frames, and the parameter covariance.

use std::path::Path;

use lusar_geometry::lsq::Loss;
use lusar_geometry::stats::{MeanSd, mean_sd};
use nalgebra::{Isometry3, Point2, Vector2};

use crate::calibration::{
    FrameEchoes, InPlaneError, RefinedCalibration, Reproducibility, ScaleModel, UsCalibration,
    WirePoint, assess, in_plane_errors, refine, refine_in_plane, reproducibility,
    reprojection_errors_3d, solve_closed_form, solve_known_spacing, solve_with_rejection,
    trimmed_mean, wire_points,
};
use crate::config::DeviceSet;
use crate::config::phantom::PhantomDefinition;
use crate::error::{Location, Result, UltrasoundError};
use crate::nwire::NWireGeometry;
use crate::segmentation::diagnosis::{RejectionSummary, closest_miss};
use crate::segmentation::tuning::{SegmentationTuning, tune_segmentation};
use crate::segmentation::{SegmentationConfig, Segmenter};
use crate::sequence::orientation::is_mf;
use crate::sequence::{PixelType, Sequence};

/// The PRE3D fraction PLUS averages over (the lowest 95 %).
pub const PLUS_TRIM_FRACTION: f64 = 0.95;

/// Disjoint subsets for the reproducibility measure: thirds of the recording.
pub const REPRODUCIBILITY_GROUPS: usize = 3;

/// What the final refinement minimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Objective {
    /// The 3D error of the middle-wire points (PLUS's PRE3D), in mm.
    Pre3d,
    /// The in-plane error of every wire echo, in pixels.
    InPlane,
    /// No refinement: the closed form (PLUS's linear least squares, or the rigid solve for a known spacing), with
    /// its covariance under the PRE3D model ([`crate::calibration::assess`]).
    Linear,
}

/// Options of [`calibrate`].
#[derive(Debug, Clone, PartialEq)]
pub struct PipelineOptions {
    /// Which spacing parameters to estimate. Default [`ScaleModel::Anisotropic`], as PLUS.
    pub scale_model: ScaleModel,
    /// What the refinement minimises. Default [`Objective::Pre3d`], the quantity PLUS reports.
    pub objective: Objective,
    /// The spacing `[sx, sy]` (mm/pixel) for [`ScaleModel::Known`]; ignored by the other models. Default `None`.
    pub known_spacing_mm: Option<[f64; 2]>,
    /// k of the k-sigma outlier rejection, or `None` for none. Default `Some(3.0)`
    /// ([`crate::calibration::DEFAULT_REJECTION_K`]).
    pub rejection_k: Option<f64>,
    /// The frame transform of the probe marker (PLUS name). Default `ProbeToTracker`, as PLUS's fCal.
    pub probe_transform: String,
    /// The frame transform of the phantom's reference marker (PLUS name). Default `ReferenceToTracker`.
    pub reference_transform: String,
    /// Tune the segmentation parameters on the calibration sequence before segmenting
    /// ([`crate::segmentation::tuning`]); the device set's values are the hints. Default `true`; `false` uses
    /// the device set's values as PLUS does.
    pub tune_segmentation: bool,
}

impl Default for PipelineOptions {
    fn default() -> Self {
        Self {
            scale_model: ScaleModel::Anisotropic,
            objective: Objective::Pre3d,
            known_spacing_mm: None,
            rejection_k: Some(crate::calibration::DEFAULT_REJECTION_K),
            probe_transform: "ProbeToTracker".into(),
            reference_transform: "ReferenceToTracker".into(),
            tune_segmentation: true,
        }
    }
}

/// What one sequence gave.
#[derive(Debug, Clone, PartialEq)]
pub struct Observations {
    /// Frames in the sequence.
    pub frames: usize,
    /// Frames with every pattern segmented and valid transforms.
    pub used_frames: usize,
    /// Skipped frames with the reason.
    pub skipped: Vec<(usize, String)>,
    /// The middle-wire correspondences.
    pub points: Vec<WirePoint>,
    /// Per used frame: the echoes and pose of the phantom.
    pub echoes: Vec<FrameEchoes>,
    /// The segmentation's rejections by rule ([`crate::segmentation::diagnosis`]).
    pub rejections: RejectionSummary,
    /// Frames skipped because a transform was missing or INVALID (the tracker did not see the probe or the
    /// phantom): not segmented, and not counted against the segmentation.
    pub untracked: usize,
}

/// Segments every frame of a sequence and forms the correspondences.
pub fn observe(
    sequence: &Sequence,
    segmenter: &mut Segmenter,
    geometry: &NWireGeometry,
    reference_from_phantom: &Isometry3<f64>,
    options: &PipelineOptions,
) -> Result<Observations> {
    let (w, h) = (sequence.width(), sequence.height());
    if sequence.pixel_type() != PixelType::U8 {
        return Err(UltrasoundError::Calibration(format!(
            "{}: wire segmentation needs 8-bit frames, the sequence has {:?}",
            sequence.source().display(),
            sequence.pixel_type()
        )));
    }
    let mut out = Observations {
        frames: sequence.frame_count(),
        used_frames: 0,
        skipped: Vec::new(),
        points: Vec::new(),
        echoes: Vec::new(),
        rejections: RejectionSummary::default(),
        untracked: 0,
    };
    for frame in sequence.frames() {
        let i = frame.index;
        // The transforms first: a frame the tracker did not see (status INVALID) is skipped for that reason,
        // whatever its image shows, and is not segmented.
        let poses = frame
            .rigid_transform(&options.probe_transform)
            .and_then(|p| Ok((p, frame.rigid_transform(&options.reference_transform)?)));
        let (tracker_from_probe, tracker_from_reference) = match poses {
            Ok(p) => p,
            Err(e) => {
                out.skipped.push((i, format!("transforms: {e}")));
                out.untracked += 1;
                continue;
            }
        };
        let seg = segmenter.segment(frame.image, w, h)?;
        if let Some(f) = seg.failure() {
            let miss = closest_miss(&seg, segmenter.config(), segmenter.phantom_model());
            out.rejections.add(miss, Some(f));
            out.skipped.push((
                i,
                match miss {
                    Some(m) => format!(
                        "segmentation: {f} ({} dots, {} lines); closest: {m}",
                        seg.candidates.len(),
                        seg.lines.len()
                    ),
                    None => format!(
                        "segmentation: {f} ({} dots, {} lines)",
                        seg.candidates.len(),
                        seg.lines.len()
                    ),
                },
            ));
            continue;
        }
        let probe_from_phantom =
            tracker_from_probe.inverse() * tracker_from_reference * reference_from_phantom;
        let mut echoes = vec![None; geometry.patterns.len()];
        for p in seg.patterns() {
            if let Some(slot) = echoes.get_mut(p.pattern) {
                *slot = Some(p.points_px.map(|q| Point2::new(q[0], q[1])));
            }
        }
        match wire_points(geometry, i, &echoes, &probe_from_phantom) {
            Ok(pts) => {
                out.points.extend(pts);
                out.echoes.push(FrameEchoes {
                    frame: i,
                    echoes,
                    probe_from_phantom,
                });
                out.used_frames += 1;
            }
            Err(e) => out.skipped.push((i, e.to_string())),
        }
    }
    Ok(out)
}

/// PRE3D statistics of a point set.
#[derive(Debug, Clone, PartialEq)]
pub struct ErrorSummary {
    /// Mean ± sd over all points (mm).
    pub all: MeanSd,
    /// Mean of the lowest 95 % (PLUS's figure, mm).
    pub trimmed_mean: f64,
    /// Largest error (mm).
    pub max: f64,
}

fn summarise(errors: &[f64]) -> Result<ErrorSummary> {
    Ok(ErrorSummary {
        all: mean_sd(errors)?,
        trimmed_mean: trimmed_mean(errors, PLUS_TRIM_FRACTION)?,
        max: errors.iter().copied().fold(0.0, f64::max),
    })
}

/// In-plane error statistics of one wire (pixels).
#[derive(Debug, Clone, PartialEq)]
pub struct WireInPlane {
    /// Pattern index.
    pub pattern: usize,
    /// Wire index in the pattern.
    pub wire: usize,
    /// Mean of the error vector (x, y), pixels.
    pub mean_px: Vector2<f64>,
    /// Sample standard deviation of x and y, pixels.
    pub sd_px: Vector2<f64>,
    /// Echoes counted.
    pub n: usize,
}

/// The result of [`calibrate`].
#[derive(Debug, Clone)]
pub struct CalibrationReport {
    /// The calibration with its covariance and the solver summary.
    pub refined: RefinedCalibration,
    /// The closed-form start on the kept points (the affine fit, or the rigid solve for a known spacing).
    pub closed_form: UsCalibration,
    /// Calibration points kept by the outlier rejection (all when there is none).
    pub kept: Vec<bool>,
    /// The calibration sequence's observations.
    pub calibration: Observations,
    /// The validation sequence's observations, if one was given.
    pub validation: Option<Observations>,
    /// PRE3D on the kept calibration points.
    pub calibration_error: ErrorSummary,
    /// PRE3D on the validation points.
    pub validation_error: Option<ErrorSummary>,
    /// PRE3D of the closed-form start (PLUS's own linear method) on the validation points, for comparison.
    pub closed_form_validation_error: Option<ErrorSummary>,
    /// In-plane error per wire on the validation frames (or the calibration frames without validation).
    pub in_plane: Vec<WireInPlane>,
    /// Spread of the image corners over calibrations of disjoint thirds of the calibration frames; `None` when a
    /// third is too small to be calibrated on its own.
    pub reproducibility: Option<Reproducibility>,
    /// The segmentation settings used (the device set's, or the tuned ones).
    pub segmentation: SegmentationConfig,
    /// What the tuning found, when it ran ([`PipelineOptions::tune_segmentation`]).
    pub tuning: Option<SegmentationTuning>,
}

fn in_plane_summary(
    calibration: &UsCalibration,
    phantom: &PhantomDefinition,
    obs: &Observations,
) -> Result<Vec<WireInPlane>> {
    let mut all: Vec<InPlaneError> = Vec::new();
    for f in &obs.echoes {
        all.extend(in_plane_errors(
            calibration,
            phantom,
            f.frame,
            &f.echoes,
            &f.probe_from_phantom,
        )?);
    }
    let mut out = Vec::new();
    for (pattern, n) in phantom.patterns.iter().enumerate() {
        for wire in 0..n.wires.len() {
            let e: Vec<Vector2<f64>> = all
                .iter()
                .filter(|e| e.pattern == pattern && e.wire == wire)
                .map(|e| e.error_px)
                .collect();
            if e.is_empty() {
                continue;
            }
            let xs: Vec<f64> = e.iter().map(|v| v.x).collect();
            let ys: Vec<f64> = e.iter().map(|v| v.y).collect();
            let (mx, my) = (mean_sd(&xs)?, mean_sd(&ys)?);
            out.push(WireInPlane {
                pattern,
                wire,
                mean_px: Vector2::new(mx.mean, my.mean),
                sd_px: Vector2::new(mx.sd, my.sd),
                n: e.len(),
            });
        }
    }
    Ok(out)
}

/// Calibrates from a device set (phantom, segmentation parameters, `PhantomToReference`), a calibration sequence
/// and an optional validation sequence. `source` names the device-set file in errors.
pub fn calibrate(
    device_set: &DeviceSet,
    source: &Path,
    calibration: &Sequence,
    validation: Option<&Sequence>,
    options: &PipelineOptions,
) -> Result<CalibrationReport> {
    let missing = |what: &str| {
        UltrasoundError::Calibration(format!(
            "{}: the device set has no {what}",
            source.display()
        ))
    };
    let phantom = device_set
        .phantom
        .as_ref()
        .ok_or_else(|| missing("PhantomDefinition"))?;
    let parameters = device_set
        .segmentation
        .as_ref()
        .ok_or_else(|| missing("Segmentation element"))?;
    let reference_from_phantom = device_set
        .coordinates
        .rigid("reference_from_phantom", source)?;
    for seq in std::iter::once(calibration).chain(validation) {
        let orientation = seq.header().image_orientation.as_deref();
        if !is_mf(orientation) {
            return Err(UltrasoundError::Unsupported {
                at: Location::file(seq.source()),
                what: format!(
                    "frames in UltrasoundImageOrientation {} (the segmentation needs MF: read the sequence with \
                     read_sequence_mf, or reorient it with reorient_to_mf)",
                    orientation.unwrap_or("")
                ),
            });
        }
    }
    let geometry = NWireGeometry::new(phantom)?;
    let hint = SegmentationConfig::from_parameters(parameters)?;
    let tuning = if options.tune_segmentation && calibration.pixel_type() == PixelType::U8 {
        let frames: Vec<&[u8]> = calibration.frames().map(|f| f.image).collect();
        Some(tune_segmentation(
            &frames,
            calibration.width(),
            calibration.height(),
            &hint,
            phantom,
        )?)
    } else {
        None
    };
    let segmentation = tuning.as_ref().map_or(hint, |t| t.tuned.clone());
    let mut segmenter = Segmenter::with_config(segmentation.clone(), phantom)?;
    let cal_obs = observe(
        calibration,
        &mut segmenter,
        &geometry,
        &reference_from_phantom,
        options,
    )?;
    let val_obs = validation
        .map(|v| {
            observe(
                v,
                &mut segmenter,
                &geometry,
                &reference_from_phantom,
                options,
            )
        })
        .transpose()?;
    if cal_obs.points.is_empty() {
        return Err(UltrasoundError::Calibration(format!(
            "{}: no frame of {} frames could be used (first reason: {})",
            calibration.source().display(),
            cal_obs.frames,
            cal_obs
                .skipped
                .first()
                .map(|s| s.1.as_str())
                .unwrap_or("none")
        )));
    }
    let model = options.scale_model;
    let known = match (model, options.known_spacing_mm) {
        (ScaleModel::Known, Some(s)) => Some(s),
        (ScaleModel::Known, None) => {
            return Err(UltrasoundError::Calibration(
                "the known-spacing model needs the spacing".into(),
            ));
        }
        _ => None,
    };
    let start_of = |pts: &[WirePoint]| -> Result<UsCalibration> {
        match known {
            Some(s) => solve_known_spacing(pts, s),
            None => solve_closed_form(pts),
        }
    };
    let solve_one = |pts: &[WirePoint]| -> Result<UsCalibration> {
        Ok(refine(pts, &start_of(pts)?, model, Loss::Squared)?.calibration)
    };
    let kept = match options.rejection_k {
        Some(k) => solve_with_rejection(&cal_obs.points, k, solve_one)?.kept,
        None => vec![true; cal_obs.points.len()],
    };
    let kept_points: Vec<WirePoint> = cal_obs
        .points
        .iter()
        .zip(&kept)
        .filter(|(_, k)| **k)
        .map(|(p, _)| p.clone())
        .collect();
    let closed_form = start_of(&kept_points)?;
    let refined = match options.objective {
        Objective::Pre3d => refine(&kept_points, &closed_form, model, Loss::Squared)?,
        Objective::InPlane => {
            // frames all of whose middle-wire points survived the rejection
            let rejected: std::collections::BTreeSet<usize> = cal_obs
                .points
                .iter()
                .zip(&kept)
                .filter(|(_, k)| !**k)
                .map(|(p, _)| p.frame)
                .collect();
            let frames: Vec<FrameEchoes> = cal_obs
                .echoes
                .iter()
                .filter(|f| !rejected.contains(&f.frame))
                .cloned()
                .collect();
            refine_in_plane(&frames, phantom, &closed_form, model, Loss::Squared)?
        }
        Objective::Linear => assess(&kept_points, &closed_form, model)?,
    };
    let calibration_error = summarise(&reprojection_errors_3d(&refined.calibration, &kept_points))?;
    let validation_error = match &val_obs {
        Some(v) if !v.points.is_empty() => Some(summarise(&reprojection_errors_3d(
            &refined.calibration,
            &v.points,
        ))?),
        _ => None,
    };
    let closed_form_validation_error = match &val_obs {
        Some(v) if !v.points.is_empty() => {
            Some(summarise(&reprojection_errors_3d(&closed_form, &v.points))?)
        }
        _ => None,
    };
    let in_plane = in_plane_summary(
        &refined.calibration,
        phantom,
        val_obs.as_ref().unwrap_or(&cal_obs),
    )?;
    let reproducibility = reproducibility(
        &kept_points,
        REPRODUCIBILITY_GROUPS,
        calibration.width() as f64,
        calibration.height() as f64,
        solve_one,
    )
    .ok();
    Ok(CalibrationReport {
        refined,
        closed_form,
        kept,
        calibration: cal_obs,
        validation: val_obs,
        calibration_error,
        validation_error,
        closed_form_validation_error,
        in_plane,
        reproducibility,
        segmentation,
        tuning,
    })
}
