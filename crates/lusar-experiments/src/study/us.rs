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
//! - **bundle** (lusar's best): the joint bundle adjustment of `probe_from_image`, every frame's marker pose and
//!   `camera_from_phantom` with the rig under its calibration's prior, from the marker's corners, the fiducials'
//!   pixels and all 9 echoes per frame (`lusar_ultrasound::calibration::joint`), started from the
//!   corresponding-point solution; its posterior covariance has the poses and the phantom marginalised (and the rig,
//!   when it is adjusted).
//!
//!   The rig is **held** at its calibration in lusar's best. Adjusted under its calibration covariance, it is worse
//!   when the rig changed after its calibration (split B's drift of the narrow rig's right channel, 0.5 px SD): the
//!   calibration covariance does not describe a drift, the prior holds the rig near the stale calibration, and what
//!   the adjustment does move breaks the compensation that tracking the calibration and the reconstruction with the
//!   same calibrated rig gives. Seeds 13-16 of split B (drifts +0.54, -0.06, -0.54, -1.12 px), narrow / narrow against
//!   the truth: held 0.37, 0.38, 0.39, 0.41 mm; under the prior 0.62, 0.34, 0.63, 3.14 mm; under a prior 100 or
//!   10000 times wider, worse again (2.2-2.6 mm on average: the free rig absorbs the echoes' small biases). The
//!   variant `best-rig-prior` keeps the adjusted rig in the study so that this stays measured.
//!
//! A group whose solve fails (too few frames, a refinement that does not converge) gives its reason instead of a
//! calibration; the study reports it and leaves the group out of its cells.

use lusar_camera::StereoRig;
use lusar_geometry::lsq::Loss;
use lusar_models::{PhantomFiducials, ProbeMarker};
use lusar_sim::{GreyFrame, Lab};
use lusar_tracking::PoseMethod;
use lusar_tracking::phantom_registration::PhantomPose;
use lusar_ultrasound::calibration::joint::RIG_PARAMETERS;
use lusar_ultrasound::calibration::{
    FrameEchoes, JointFrame, JointInput, JointOptions, RefinedCalibration, RigPrior, ScaleModel,
    StereoPixel, WirePoint, assess, calibrate_jointly, refine_in_plane, solve_known_spacing,
    wire_points,
};
use lusar_ultrasound::nwire::NWireGeometry;
use lusar_ultrasound::segmentation::Segmenter;
use nalgebra::{DMatrix, Isometry3, Point2};

use crate::study::track::FramePoses;

use crate::error::{ExperimentError, Result};

/// Huber threshold (px) of the in-plane refinement: the echoes' own error is a few tenths of a pixel (0.1 mm
/// pixels, a 0.3 mm axial PSF), a frame whose tracked pose is off by a millimetre puts its echoes ~10 px away;
/// beyond 2 px a residual's influence stops growing, so such frames cannot drag the calibration.
const IN_PLANE_HUBER_PX: f64 = 2.0;

/// Fewest frames a group's ultrasound calibration needs (each gives 3 middle-wire points; two frames already fix
/// the rigid transform, the paper's smallest groups have 10).
pub const MIN_CALIBRATION_FRAMES: usize = 3;

/// One frame's echoes: per N pattern, the three wires' echoes (pixels), `None` where the pattern was not found.
pub type WireEchoes = Vec<Option<[Point2<f64>; 3]>>;

/// The ultrasound calibration method.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UsMethod {
    /// Unweighted corresponding points, spacing known (the paper).
    CorrespondingPoints,
    /// The in-plane error of every echo, refined from the corresponding-point solution.
    InPlane,
    /// The joint bundle adjustment (`lusar_ultrasound::calibration::joint`), started from the corresponding-point
    /// solution; the rig held at its calibration, or (`rig_prior`) adjusted under the calibration's covariance (see
    /// the module doc for why the study's best holds it).
    Bundle {
        /// Adjust the rig under its calibration prior (else hold it).
        rig_prior: bool,
    },
}

/// What the joint bundle adjustment needs beyond the echoes: one rig's calibration, tracking and phantom
/// registration.
#[derive(Clone, Debug)]
pub struct BundleContext<'a> {
    /// The rig's calibration and its covariance (the prior).
    pub rig: &'a RigPrior,
    /// The probe's marker model.
    pub marker: &'a ProbeMarker,
    /// The fiducials' model positions with the pixels the registration used.
    pub fiducials: Vec<StereoPixel>,
    /// Their σ (px per axis): the click error, or the detector's.
    pub fiducial_sigma_px: f64,
    /// The registration: where `camera_from_phantom` starts.
    pub camera_from_phantom: Isometry3<f64>,
    /// Every frame's tracking (the marker's corners and the poses).
    pub frames: &'a [FramePoses],
    /// The pose the adjustment starts each frame from.
    pub start: PoseMethod,
}

impl<'a> BundleContext<'a> {
    /// The context of a registration made from `picked` pixels of the `model`'s fiducials.
    pub fn new(
        rig: &'a RigPrior,
        marker: &'a ProbeMarker,
        model: &PhantomFiducials,
        registration: &PhantomPose,
        fiducial_sigma_px: f64,
        frames: &'a [FramePoses],
        start: PoseMethod,
    ) -> Self {
        let fiducials = registration
            .fiducials
            .iter()
            .filter_map(|p| {
                let f = model.fiducials.iter().find(|f| f.name == p.name)?;
                Some(StereoPixel {
                    model: f.position,
                    left: Some(p.left),
                    right: Some(p.right),
                })
            })
            .collect();
        Self {
            rig,
            marker,
            fiducials,
            fiducial_sigma_px,
            camera_from_phantom: registration.camera_from_phantom,
            frames,
            start,
        }
    }

    /// Frame `i`'s marker corners (those its stereo-reprojection pose kept, else all) and starting pose.
    fn frame(&self, i: usize, echoes: &WireEchoes) -> Option<JointFrame> {
        let f = self.frames.get(i)?;
        let pose = f.pose(self.start)?;
        let kept = f.pose(PoseMethod::StereoReprojection).map(|p| &p.ids);
        let marker = f
            .observations
            .points()
            .iter()
            .filter(|o| kept.is_none_or(|ids| ids.contains(&o.id)))
            .filter_map(|o| {
                Some(StereoPixel {
                    model: self.marker.point(o.id)?.position,
                    left: o.left,
                    right: o.right,
                })
            })
            .collect();
        Some(JointFrame {
            frame: i,
            camera_from_probe: pose.camera_from_probe,
            marker,
            echoes: echoes.clone(),
        })
    }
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
pub type GroupCalibration = std::result::Result<GroupResult, String>;

/// A group's calibration, and for the bundle adjustment the rig it adjusted (which the calibration is consistent
/// with: tracking with that rig's calibration as it was would undo part of what the adjustment corrected).
#[derive(Clone, Debug)]
pub struct GroupResult {
    /// `probe_from_image` with its covariance.
    pub refined: RefinedCalibration,
    /// The bundle adjustment's rig.
    pub rig: Option<StereoRig>,
    /// The bundle adjustment's joint covariance of `[ψ (6), rig (26)]` (the rig in its calibration covariance's
    /// layout), for `bound`.
    pub joint_covariance: Option<DMatrix<f64>>,
}

impl From<RefinedCalibration> for GroupResult {
    fn from(refined: RefinedCalibration) -> Self {
        Self {
            refined,
            rig: None,
            joint_covariance: None,
        }
    }
}

/// Calibrates `probe_from_image` from the frames `group` (indices into `echoes` and `probe_from_phantom`; frames
/// without echoes or without a pose are left out); the reason instead when fewer than [`MIN_CALIBRATION_FRAMES`]
/// frames remain
/// or a solver fails (see the module doc).
pub fn calibrate_group(
    lab: &Lab,
    geometry: &NWireGeometry,
    echoes: &[Option<WireEchoes>],
    probe_from_phantom: &[Option<Isometry3<f64>>],
    group: &[usize],
    method: UsMethod,
    bundle: Option<&BundleContext>,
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
    if frames.len() < MIN_CALIBRATION_FRAMES {
        return Ok(Err(format!(
            "{} frames tracked and segmented, fewer than {MIN_CALIBRATION_FRAMES}",
            frames.len()
        )));
    }
    let spacing = lab.apparatus.ultrasound.spacing_mm;
    let solve = |pts: &[WirePoint]| solve_known_spacing(pts, spacing);
    Ok(match method {
        UsMethod::CorrespondingPoints => solve(&points)
            .and_then(|c| assess(&points, &c, ScaleModel::Known))
            .map(GroupResult::from)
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
            .map(GroupResult::from)
            .map_err(|e| e.to_string())
        }
        UsMethod::Bundle { rig_prior } => {
            let Some(context) = bundle else {
                return Err(ExperimentError::failed(
                    stage,
                    "the bundle adjustment needs the rig, the marker and the fiducials",
                ));
            };
            let start = match solve(&points) {
                Ok(c) => c,
                Err(e) => return Ok(Err(e.to_string())),
            };
            let joint_frames: Vec<JointFrame> = frames
                .iter()
                .filter_map(|f| context.frame(f.frame, &f.echoes))
                .collect();
            let corner_sigma_px = context
                .frames
                .iter()
                .find_map(|f| f.pose(PoseMethod::StereoReprojection).map(|p| p.sigma_px))
                .unwrap_or(JointOptions::default().corner_sigma_px);
            let held = RigPrior {
                covariance: None,
                ..context.rig.clone()
            };
            let input = JointInput {
                rig: if rig_prior { context.rig } else { &held },
                phantom: &lab.phantom,
                camera_from_phantom: context.camera_from_phantom,
                fiducials: context.fiducials.clone(),
                start,
                frames: joint_frames,
            };
            let options = JointOptions {
                corner_sigma_px,
                fiducial_sigma_px: context.fiducial_sigma_px,
                ..JointOptions::default()
            };
            match calibrate_jointly(&input, &options) {
                Ok(j) if !rig_prior => Ok(GroupResult::from(j.calibration)),
                Ok(j) => {
                    let rig = StereoRig::new(j.rig.left, j.rig.right, j.rig.right_from_left)
                        .map_err(|e| ExperimentError::stage(stage, e))?;
                    let keep: Vec<usize> = (0..6).chain(12..12 + RIG_PARAMETERS).collect();
                    let joint = DMatrix::from_fn(keep.len(), keep.len(), |r, c| {
                        j.covariance[(keep[r], keep[c])]
                    });
                    Ok(GroupResult {
                        refined: j.calibration,
                        rig: Some(rig),
                        joint_covariance: Some(joint),
                    })
                }
                Err(e) => Err(e.to_string()),
            }
        }
    })
}
