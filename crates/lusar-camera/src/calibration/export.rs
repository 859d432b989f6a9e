//! From a solver's result to what is stored and shown: [`CalibratedCamera`] / [`CalibratedRig`] records for the file
//! formats, [`CalibrationReportData`] for the PNG report, and [`CalibrationView`]s from point files.
//!
//! Sign conventions differ on purpose between the two sides and are converted here: the solver's residuals are
//! `projected − observed` (the least-squares residual), the report's are `observed − predicted` (where the corner
//! was seen relative to where the model puts it).

use nalgebra::{DMatrix, Isometry3, Point2, Point3};

use super::input::CalibrationView;
use super::mono::MonoCalibration;
use super::stereo::StereoCalibration;
use super::uncertainty::{UncertaintyMode, projection_uncertainty};
use crate::error::Result;
use crate::formats::points::PointViews;
use crate::formats::record::{CalibratedCamera, CalibratedRig, PoseCovariance};
use crate::intrinsics::{CameraModel, IntrinsicParams, NUM_INTRINSICS};
use crate::rectify::RectifyScaling;
use crate::report::{CalibrationReportData, ReportView, UncertaintyGrid};

/// Where the uncertainty map of a report is evaluated: a grid of cells over the image, each at its centre, for
/// points at `distance` (board units) along each pixel's ray.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UncertaintyMapSpec {
    /// Distance along each ray (board units), typically the boards' working distance.
    pub distance: f64,
    /// Cells across.
    pub cols: usize,
    /// Cells down.
    pub rows: usize,
}

/// Index of the rotation vector of `right_from_left` in [`StereoCalibration::covariance`] (`[θ_l, θ_r, r, t]`).
const STEREO_POSE_OFFSET: usize = 2 * NUM_INTRINSICS;

fn intrinsic_covariance(c: &DMatrix<f64>, offset: usize) -> nalgebra::SMatrix<f64, 10, 10> {
    c.fixed_view::<NUM_INTRINSICS, NUM_INTRINSICS>(offset, offset)
        .into_owned()
}

impl MonoCalibration {
    /// The record to store: model, σ, covariance, RMS, counts; `provenance` says where it came from.
    pub fn to_record(&self, provenance: impl Into<String>) -> CalibratedCamera {
        CalibratedCamera {
            model: self.camera.clone(),
            intrinsic_sigmas: Some(self.intrinsics_std),
            intrinsic_covariance: Some(self.intrinsics_covariance),
            rms_px: Some(self.rms_px),
            num_views: Some(self.views.iter().filter(|v| v.view_used).count()),
            num_points: Some(self.num_points),
            provenance: provenance.into(),
        }
    }

    /// The report's data: every view's corners and residuals (`observed − predicted`), what was kept, and the
    /// projection-uncertainty map if asked. `views` are the views this calibration was computed from.
    pub fn report_data(
        &self,
        title: impl Into<String>,
        views: &[CalibrationView],
        uncertainty: Option<UncertaintyMapSpec>,
    ) -> Result<CalibrationReportData> {
        let report_views = views
            .iter()
            .zip(&self.views)
            .map(|(input, out)| ReportView {
                name: input.name.clone(),
                corners: input.image_points.iter().map(|p| [p.x, p.y]).collect(),
                residuals: out.residuals.iter().map(|e| [-e.x, -e.y]).collect(),
                kept: out.used.iter().map(|u| *u && out.view_used).collect(),
            })
            .collect();
        let uncertainty = match uncertainty {
            Some(spec) => Some(self.uncertainty_cells(spec)?),
            None => None,
        };
        Ok(CalibrationReportData {
            title: title.into(),
            image_size: (self.camera.width(), self.camera.height()),
            views: report_views,
            uncertainty,
            epipolar_errors_px: None,
        })
    }

    fn uncertainty_cells(&self, spec: UncertaintyMapSpec) -> Result<UncertaintyGrid> {
        let (w, h) = (
            f64::from(self.camera.width()),
            f64::from(self.camera.height()),
        );
        let mut values_px = Vec::with_capacity(spec.cols * spec.rows);
        for r in 0..spec.rows {
            for c in 0..spec.cols {
                // Cell centres over [-0.5, w - 0.5] x [-0.5, h - 0.5] (the report's layout).
                let pixel = Point2::new(
                    -0.5 + (c as f64 + 0.5) * w / spec.cols as f64,
                    -0.5 + (r as f64 + 0.5) * h / spec.rows as f64,
                );
                let value = match projection_uncertainty(
                    self,
                    &pixel,
                    spec.distance,
                    UncertaintyMode::default(),
                ) {
                    Ok(u) => u.worst_sd_px,
                    Err(crate::error::CameraError::InvalidParameter { .. }) => {
                        return Err(crate::error::CameraError::InvalidParameter {
                            name: "distance",
                            value: spec.distance,
                            reason: "must be positive and finite",
                        });
                    }
                    // Beyond the distortion's valid region: no value (drawn as a gap).
                    Err(_) => f64::NAN,
                };
                values_px.push(value);
            }
        }
        Ok(UncertaintyGrid {
            cols: spec.cols,
            rows: spec.rows,
            values_px,
        })
    }
}

fn camera_record(
    model: &CameraModel,
    std: &IntrinsicParams,
    covariance: nalgebra::SMatrix<f64, 10, 10>,
    num_points: usize,
    num_views: usize,
    provenance: &str,
) -> CalibratedCamera {
    CalibratedCamera {
        model: model.clone(),
        intrinsic_sigmas: Some(*std),
        intrinsic_covariance: Some(covariance),
        rms_px: None,
        num_views: Some(num_views),
        num_points: Some(num_points),
        provenance: provenance.to_string(),
    }
}

impl StereoCalibration {
    /// The record to store: both cameras with their σ and covariance (from the joint solve), `right_from_left`
    /// with its 6x6 covariance, the stereo RMS and, with `rectify`, Bouguet's rectification scaled that way (OpenCV's
    /// `alpha`; [`RectifyScaling::ValidOnly`] is its `alpha = 0`). Pixels beyond either camera's distortion fold are
    /// left out of the rectified images ([`crate::rectify`]), never an error.
    pub fn to_record(
        &self,
        provenance: impl Into<String>,
        rectify: Option<RectifyScaling>,
    ) -> Result<CalibratedRig> {
        let provenance = provenance.into();
        let used = self.views.iter().filter(|v| v.used).count();
        let pose_covariance: PoseCovariance = self
            .covariance
            .fixed_view::<6, 6>(STEREO_POSE_OFFSET, STEREO_POSE_OFFSET)
            .into_owned();
        let mut sigmas = nalgebra::SVector::<f64, 6>::zeros();
        for i in 0..3 {
            sigmas[i] = self.rotation_std[i];
            sigmas[3 + i] = self.translation_std[i];
        }
        let rectification = match rectify {
            Some(scaling) => Some(self.rig()?.rectify(scaling)?),
            None => None,
        };
        Ok(CalibratedRig {
            left: camera_record(
                &self.left,
                &self.left_std,
                intrinsic_covariance(&self.covariance, 0),
                self.num_points.0,
                used,
                &provenance,
            ),
            right: camera_record(
                &self.right,
                &self.right_std,
                intrinsic_covariance(&self.covariance, NUM_INTRINSICS),
                self.num_points.1,
                used,
                &provenance,
            ),
            right_from_left: self.right_from_left,
            pose_sigmas: Some(sigmas),
            pose_covariance: Some(pose_covariance),
            rms_px: Some(self.rms_px),
            num_views: Some(used),
            rectification,
            provenance,
        })
    }

    /// Report data for each camera at the stereo solution (left poses `left_from_board`, right poses
    /// `right_from_left · left_from_board`), with the epipolar distances of every corner seen in both images.
    /// Corners of views the solve did not use are marked as not kept. `left` and `right` are the input views.
    pub fn report_data(
        &self,
        title: &str,
        left: &[CalibrationView],
        right: &[CalibrationView],
    ) -> Result<(CalibrationReportData, CalibrationReportData)> {
        let rig = self.rig()?;
        let side = |camera: &CameraModel, views: &[CalibrationView], right_side: bool| {
            let report_views = views
                .iter()
                .zip(&self.views)
                .map(|(input, out)| {
                    let pose: Isometry3<f64> = if right_side {
                        self.right_from_left * out.left_from_board
                    } else {
                        out.left_from_board
                    };
                    let mut residuals = Vec::with_capacity(input.image_points.len());
                    let mut kept = Vec::with_capacity(input.image_points.len());
                    for (b, q) in input.board_points.iter().zip(&input.image_points) {
                        let p: Point3<f64> = pose * b;
                        match camera.project(&p) {
                            Ok(pred) => {
                                residuals.push([q.x - pred.x, q.y - pred.y]);
                                kept.push(out.used);
                            }
                            Err(_) => {
                                residuals.push([f64::NAN, f64::NAN]);
                                kept.push(false);
                            }
                        }
                    }
                    ReportView {
                        name: input.name.clone(),
                        corners: input.image_points.iter().map(|p| [p.x, p.y]).collect(),
                        residuals,
                        kept,
                    }
                })
                .collect();
            CalibrationReportData {
                title: format!("{title} ({})", if right_side { "right" } else { "left" }),
                image_size: (camera.width(), camera.height()),
                views: report_views,
                uncertainty: None,
                epipolar_errors_px: None,
            }
        };
        let mut epipolar = Vec::new();
        for ((l, r), out) in left.iter().zip(right).zip(&self.views) {
            if !out.used {
                continue;
            }
            for (id, ql) in l.point_ids.iter().zip(&l.image_points) {
                if let Some(k) = r.point_ids.iter().position(|x| x == id)
                    && let Ok(d) = rig.epipolar_distance(ql, &r.image_points[k])
                {
                    epipolar.push(d);
                }
            }
        }
        let mut l = side(&self.left, left, false);
        let mut r = side(&self.right, right, true);
        l.epipolar_errors_px = Some(epipolar.clone());
        r.epipolar_errors_px = Some(epipolar);
        Ok((l, r))
    }
}

/// Calibration views from a point file ([`PointViews`]): one view per entry, with the file's point ids.
pub fn views_from_points(points: &PointViews) -> Vec<CalibrationView> {
    points
        .views
        .iter()
        .map(|v| {
            CalibrationView::with_ids(
                v.name.clone(),
                v.points.iter().map(|p| Point3::from(p.board)).collect(),
                v.points.iter().map(|p| Point2::from(p.image)).collect(),
                v.points.iter().map(|p| p.id).collect(),
            )
        })
        .collect()
}
