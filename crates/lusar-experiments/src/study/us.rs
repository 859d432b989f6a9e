//! The ultrasound side of the study: the N-wire echoes segmented once per frame, and `probe_from_image` calibrated
//! per pose group from those echoes and one rig's tracking.
//!
//! A frame's `probe_from_phantom = (camera_from_probe)⁻¹ · camera_from_phantom`, both from the same rig's tracking
//! and phantom registration, so the calibration lands in probe coordinates whatever rig made it. Each N gives its
//! middle-wire point (`lusar_ultrasound::calibration::wire_points`).
//!
//! Two solvers:
//! - **corresponding points** (the paper): with the pixel spacing known, the echoes `(sx·x, sy·y, 0)` and their
//!   probe-frame points are registered by unweighted absolute orientation (`solve_known_spacing`);
//! - **in-plane** (lusar's): started there, Levenberg-Marquardt on the in-plane error of all 9 echoes of every frame
//!   (each echo's distance from where its wire crosses the image, `refine_in_plane`), spacing known, with a Huber
//!   loss so that frames whose tracked pose is far off weigh little (`IN_PLANE_HUBER_PX`). (A k-sigma rejection of
//!   whole frames, as `lusar calibrate ultrasound` does, left as few as 2 of 10 frames on the wide rig: its MAD
//!   threshold shrinks with the errors.)
//!
//! A group whose solve fails (too few frames, a refinement that does not converge) gives its reason instead of a
//! calibration; the study reports it and leaves the group out of its cells.

use lusar_geometry::lsq::Loss;
use lusar_sim::{GreyFrame, Lab};
use lusar_ultrasound::calibration::{
    FrameEchoes, RefinedCalibration, ScaleModel, WirePoint, assess, refine_in_plane,
    solve_known_spacing, wire_points,
};
use lusar_ultrasound::nwire::NWireGeometry;
use lusar_ultrasound::segmentation::Segmenter;
use nalgebra::{Isometry3, Point2};

use crate::error::{ExperimentError, Result};

/// Huber threshold (px) of the in-plane refinement: the echoes' own error is a few tenths of a pixel (0.1 mm
/// pixels, a 0.3 mm axial PSF), a frame whose tracked pose is off by a millimetre puts its echoes ~10 px away;
/// beyond 2 px a residual's influence stops growing, so such frames cannot drag the calibration.
const IN_PLANE_HUBER_PX: f64 = 2.0;

/// One frame's echoes: per N pattern, the three wires' echoes (pixels), `None` where the pattern was not found.
pub type WireEchoes = Vec<Option<[Point2<f64>; 3]>>;

/// The ultrasound calibration method.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UsMethod {
    /// Unweighted corresponding points, spacing known (the paper).
    CorrespondingPoints,
    /// The in-plane error of every echo, refined from the corresponding-point solution.
    InPlane,
}

/// Segments the N-wire echoes of every frame (`None`: the frame's segmentation failed).
pub fn segment_wires(lab: &Lab, frames: &[GreyFrame]) -> Result<Vec<Option<WireEchoes>>> {
    let stage = "segmenting the N-wire echoes";
    let parameters = lusar_sim::plus_xml::segmentation_parameters(&lab.apparatus.ultrasound);
    let mut segmenter =
        Segmenter::new(&parameters, &lab.phantom).map_err(|e| ExperimentError::stage(stage, e))?;
    let patterns = lab.phantom.patterns.len();
    let mut out = Vec::with_capacity(frames.len());
    for f in frames {
        let seg = segmenter
            .segment(f.data(), f.width() as usize, f.height() as usize)
            .map_err(|e| ExperimentError::stage(stage, e))?;
        if seg.failure().is_some() {
            out.push(None);
            continue;
        }
        let mut echoes: WireEchoes = vec![None; patterns];
        for p in seg.patterns() {
            if let Some(slot) = echoes.get_mut(p.pattern) {
                *slot = Some(p.points_px.map(|q| Point2::new(q[0], q[1])));
            }
        }
        out.push(Some(echoes));
    }
    Ok(out)
}

/// What a group's calibration gave: the calibration with its covariance (the in-plane refinement's own, or for the
/// corresponding-point solution its covariance under the PRE3D model, `assess`), or why there is none.
pub type GroupCalibration = std::result::Result<RefinedCalibration, String>;

/// Calibrates `probe_from_image` from the frames `group` (indices into `echoes` and `probe_from_phantom`; frames
/// without echoes or without a pose are left out); the reason instead when fewer than `min_frames` frames remain
/// or a solver fails (see the module doc).
pub fn calibrate_group(
    lab: &Lab,
    geometry: &NWireGeometry,
    echoes: &[Option<WireEchoes>],
    probe_from_phantom: &[Option<Isometry3<f64>>],
    group: &[usize],
    method: UsMethod,
    min_frames: usize,
) -> Result<GroupCalibration> {
    let stage = "calibrating the ultrasound";
    let (mut points, mut frames): (Vec<WirePoint>, Vec<FrameEchoes>) = (vec![], vec![]);
    for &i in group {
        let (Some(Some(e)), Some(Some(pose))) = (echoes.get(i), probe_from_phantom.get(i)) else {
            continue;
        };
        let pts =
            wire_points(geometry, i, e, pose).map_err(|err| ExperimentError::stage(stage, err))?;
        if pts.is_empty() {
            continue;
        }
        points.extend(pts);
        frames.push(FrameEchoes {
            frame: i,
            echoes: e.clone(),
            probe_from_phantom: *pose,
        });
    }
    if frames.len() < min_frames {
        return Ok(Err(format!(
            "{} frames tracked and segmented, fewer than {min_frames}",
            frames.len()
        )));
    }
    let spacing = lab.apparatus.ultrasound.spacing_mm;
    let solve = |pts: &[WirePoint]| solve_known_spacing(pts, spacing);
    Ok(match method {
        UsMethod::CorrespondingPoints => solve(&points)
            .and_then(|c| assess(&points, &c, ScaleModel::Known))
            .map_err(|e| e.to_string()),
        UsMethod::InPlane => {
            let start = match solve(&points) {
                Ok(c) => c,
                Err(e) => return Ok(Err(e.to_string())),
            };
            refine_in_plane(
                &frames,
                &lab.phantom,
                &start,
                ScaleModel::Known,
                Loss::Huber(IN_PLANE_HUBER_PX),
            )
            .map_err(|e| e.to_string())
        }
    })
}
