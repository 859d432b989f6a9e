//! Reading [`CalibratedCamera`] and [`CalibratedRig`] from OpenCV FileStorage YAML: the model as
//! [`crate::formats::opencv_yaml`] reads it, plus the optional statistics, uncertainty and rectification keys that
//! [`crate::formats::opencv_writer`] writes (the table in [`crate::formats::opencv_yaml`]).

use std::path::Path;

use nalgebra::{SMatrix, SVector};

use super::atomic::read_text;
use super::matrix::{RectificationParts, rectification_from_parts};
use super::opencv_yaml::{Node, Parsed, RawMatrix, parse};
use super::record::{CalibratedCamera, CalibratedRig};
use crate::error::Result;
use crate::intrinsics::CameraModel;
use crate::stereo::StereoRig;

impl Parsed {
    fn fixed<const R: usize, const C: usize>(
        &self,
        key: &'static str,
        node: &Node<RawMatrix>,
    ) -> Result<Option<SMatrix<f64, R, C>>> {
        let Some(m) = self.matrix(&[(key, node)])? else {
            return Ok(None);
        };
        // A vector may be written as a row or a column.
        let vector_ok =
            (R == 1 || C == 1) && m.rows * m.cols == R * C && (m.rows == 1 || m.cols == 1);
        if !(vector_ok || (m.rows == R && m.cols == C)) {
            return Err(self.bad(
                key,
                m.line,
                format!("expected {R}x{C}, got {}x{}", m.rows, m.cols),
            ));
        }
        Ok(Some(SMatrix::from_row_slice(m.data)))
    }

    fn sigmas<const N: usize>(
        &self,
        key: &'static str,
        node: &Node<RawMatrix>,
    ) -> Result<Option<SVector<f64, N>>> {
        let v: Option<SMatrix<f64, 1, N>> = self.fixed(key, node)?;
        Ok(v.map(|v| v.transpose()))
    }

    fn count(&self, key: &'static str, node: &Node<i64>) -> Result<Option<usize>> {
        node.as_ref()
            .map(|n| {
                usize::try_from(n.value).map_err(|_| {
                    self.bad(
                        key,
                        n.referenced.line(),
                        format!("{} is not a count", n.value),
                    )
                })
            })
            .transpose()
    }

    fn real(&self, key: &'static str, node: &Node<f64>) -> Result<Option<f64>> {
        node.as_ref()
            .map(|n| {
                if n.value.is_finite() {
                    Ok(n.value)
                } else {
                    Err(self.bad(key, n.referenced.line(), "not finite"))
                }
            })
            .transpose()
    }

    #[allow(clippy::too_many_arguments)]
    fn record(
        &self,
        model: CameraModel,
        sigmas: (&'static str, &Node<RawMatrix>),
        covariance: (&'static str, &Node<RawMatrix>),
        rms: (&'static str, &Node<f64>),
        frames: (&'static str, &Node<i64>),
        points: (&'static str, &Node<i64>),
        provenance: &Node<String>,
    ) -> Result<CalibratedCamera> {
        let cam = CalibratedCamera {
            model,
            intrinsic_sigmas: self.sigmas(sigmas.0, sigmas.1)?,
            intrinsic_covariance: self.fixed(covariance.0, covariance.1)?,
            rms_px: self.real(rms.0, rms.1)?,
            num_views: self.count(frames.0, frames.1)?,
            num_points: self.count(points.0, points.1)?,
            provenance: provenance
                .as_ref()
                .map(|p| p.value.clone())
                .unwrap_or_default(),
        };
        cam.validate().map_err(|e| self.refused(sigmas.0, 0, e))?;
        Ok(cam)
    }
}

impl CalibratedCamera {
    /// Reads a camera with its statistics and uncertainty (when present) from an OpenCV FileStorage YAML file.
    pub fn read_opencv_yaml(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        Self::from_opencv_yaml_str(&read_text(path)?, path)
    }

    /// As [`CalibratedCamera::read_opencv_yaml`], from text; `source` names it in errors.
    pub fn from_opencv_yaml_str(text: &str, source: impl AsRef<Path>) -> Result<Self> {
        let source = source.as_ref();
        let model = CameraModel::from_opencv_yaml_str(text, source)?;
        let p = parse(text, source)?;
        let r = &p.raw;
        p.record(
            model,
            ("intrinsic_sigmas", &r.intrinsic_sigmas),
            ("intrinsic_covariance", &r.intrinsic_covariance),
            ("avg_reprojection_error", &r.avg_reprojection_error),
            ("nr_of_frames", &r.nr_of_frames),
            ("nr_of_points", &r.nr_of_points),
            &r.provenance,
        )
    }
}

impl CalibratedRig {
    /// Reads a rig with its statistics, uncertainty and rectification (when present) from an OpenCV FileStorage YAML
    /// file. The rectification is read when `R1 R2 P1 P2 Q` are all present; some but not all is an error.
    pub fn read_opencv_yaml(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        Self::from_opencv_yaml_str(&read_text(path)?, path)
    }

    /// As [`CalibratedRig::read_opencv_yaml`], from text; `source` names it in errors.
    pub fn from_opencv_yaml_str(text: &str, source: impl AsRef<Path>) -> Result<Self> {
        let source = source.as_ref();
        let rig = StereoRig::from_opencv_yaml_str(text, source)?;
        let p = parse(text, source)?;
        let r = &p.raw;
        let left = p.record(
            rig.left.clone(),
            ("intrinsic_sigmas1", &r.intrinsic_sigmas1),
            ("intrinsic_covariance1", &r.intrinsic_covariance1),
            ("avg_reprojection_error1", &r.avg_reprojection_error1),
            ("nr_of_frames1", &r.nr_of_frames1),
            ("nr_of_points1", &r.nr_of_points1),
            &r.provenance1,
        )?;
        let right = p.record(
            rig.right.clone(),
            ("intrinsic_sigmas2", &r.intrinsic_sigmas2),
            ("intrinsic_covariance2", &r.intrinsic_covariance2),
            ("avg_reprojection_error2", &r.avg_reprojection_error2),
            ("nr_of_frames2", &r.nr_of_frames2),
            ("nr_of_points2", &r.nr_of_points2),
            &r.provenance2,
        )?;
        let r1 = p.fixed::<3, 3>("R1", &r.r1)?;
        let r2 = p.fixed::<3, 3>("R2", &r.r2)?;
        let p1 = p.fixed::<3, 4>("P1", &r.p1)?;
        let p2 = p.fixed::<3, 4>("P2", &r.p2)?;
        let q = p.fixed::<4, 4>("Q", &r.q)?;
        let rectification = match (r1, r2, p1, p2, q) {
            (None, None, None, None, None) => None,
            (Some(r1), Some(r2), Some(p1), Some(p2), Some(q)) => {
                let parts = RectificationParts {
                    r1,
                    r2,
                    p1,
                    p2,
                    q,
                    rectified_tx: p.real("rectified_tx", &r.rectified_tx)?,
                    size: (rig.left.width(), rig.left.height()),
                };
                let line = |key: &str| {
                    let n = match key {
                        "R1" => &r.r1,
                        "R2" => &r.r2,
                        "P1" => &r.p1,
                        "P2" => &r.p2,
                        _ => &r.q,
                    };
                    n.as_ref().map_or(0, |n| n.referenced.line())
                };
                Some(
                    rectification_from_parts(&rig.left, &rig.right, &parts)
                        .map_err(|(key, e)| p.bad(key, line(key), e))?,
                )
            }
            _ => return Err(p.missing(&["all of R1 R2 P1 P2 Q (some are present)"])),
        };
        let out = CalibratedRig {
            left,
            right,
            right_from_left: rig.right_from_left,
            pose_sigmas: p.sigmas("pose_sigmas", &r.pose_sigmas)?,
            pose_covariance: p.fixed("pose_covariance", &r.pose_covariance)?,
            rms_px: p.real("avg_reprojection_error", &r.avg_reprojection_error)?,
            num_views: p.count("nr_of_frames", &r.nr_of_frames)?,
            rectification,
            provenance: r
                .provenance
                .as_ref()
                .map(|p| p.value.clone())
                .unwrap_or_default(),
        };
        out.validate().map_err(|e| p.refused("pose_sigmas", 0, e))?;
        Ok(out)
    }
}
