//! Stereo calibration of a rig from the lab's rendered board views, through the same library path as
//! `lusar calibrate stereo`: the checkerboard detector on every image, detections to views
//! (`lusar_vision::calibration_views::stereo_views`), Zhang's start and the joint bundle adjustment with the
//! parameters' covariance (`lusar_camera::calibrate_stereo`), default options (skew fixed, k3 free, 3-sigma
//! outlier rejection).

use std::path::PathBuf;

use lusar_camera::calibration::{MonoOptions, StereoCalibration, StereoOptions, calibrate_stereo};
use lusar_sim::{Job, Kind, Lab};
use lusar_vision::calibration_views::{ImageDetection, calibration_view, stereo_views};
use lusar_vision::{BoardDetector, BoardSpec, CheckerboardDetector};

use crate::error::{ExperimentError, Result};
use crate::study::capture::render_view;

/// A rig's calibration and what it was made from.
#[derive(Clone, Debug)]
pub struct RigCalibration {
    /// The rig's name.
    pub rig: String,
    /// The calibration with its covariance.
    pub calibration: StereoCalibration,
    /// Board views rendered.
    pub views_given: usize,
    /// Views the solver used.
    pub views_used: usize,
}

/// Renders the rig's board part (seeded by `seed`) and calibrates the rig from it, taking the squares to be
/// `square_mm` (what the user believes the board is; the lab renders `lab.apparatus.board.square_mm`).
pub fn calibrate_rig(lab: &Lab, rig: &str, seed: u64, square_mm: f64) -> Result<RigCalibration> {
    let stage = format!("calibrating rig {rig}");
    let job = Job {
        rig: rig.into(),
        kind: Kind::Board,
    };
    let plan = lab.plan(&job, seed)?;
    let (view, _) = render_view(lab, &plan, None)?;
    let b = &lab.apparatus.board;
    let board = BoardSpec::new(b.squares[0] - 1, b.squares[1] - 1)
        .map_err(|e| ExperimentError::stage(&stage, e))?;
    let detector = CheckerboardDetector::default();
    let detect = |image: &lusar_vision::GreyImage, name: String| -> Result<ImageDetection> {
        let d = detector
            .detect(image, &board)
            .map_err(|e| ExperimentError::stage(&stage, e))?;
        Ok(ImageDetection {
            view: d.map(|d| calibration_view(name.clone(), &d, square_mm)),
            path: PathBuf::from(name),
            size: (image.width(), image.height()),
        })
    };
    let (mut left, mut right) = (Vec::new(), Vec::new());
    for (i, s) in view.images.iter().enumerate() {
        left.push(detect(&s.left, format!("left_{i:02}"))?);
        right.push(detect(&s.right, format!("right_{i:02}"))?);
    }
    let views = stereo_views(left, right).map_err(|e| ExperimentError::stage(&stage, e))?;
    let (w, h) = views.image_size;
    let calibration = calibrate_stereo(
        &views.left,
        &views.right,
        w,
        h,
        &MonoOptions::default(),
        &StereoOptions::default(),
    )
    .map_err(|e| ExperimentError::stage(&stage, e))?;
    let views_used = calibration.views.iter().filter(|v| v.used).count();
    Ok(RigCalibration {
        rig: rig.into(),
        calibration,
        views_given: views.pairs_given,
        views_used,
    })
}
