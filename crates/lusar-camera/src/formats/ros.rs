//! ROS `camera_info` YAML, as `camera_calibration_parsers` (`parse_yml.cpp`) reads and writes it:
//!
//! ```text
//! image_width: 640
//! image_height: 480
//! camera_name: left
//! camera_matrix: {rows: 3, cols: 3, data: [fx, 0, cx, 0, fy, cy, 0, 0, 1]}
//! distortion_model: plumb_bob
//! distortion_coefficients: {rows: 1, cols: 5, data: [k1, k2, p1, p2, k3]}
//! rectification_matrix: {rows: 3, cols: 3, data: [...]}      # R: camera to rectified camera coordinates
//! projection_matrix: {rows: 3, cols: 4, data: [...]}         # P: rectified camera coordinates to rectified pixels
//! ```
//!
//! Matrices are row-major. ROS's `P` of the right camera of a rectified pair is `[[f', 0, c'x, Tx], [0, f', c'y, 0],
//! [0, 0, 1, 0]]` with `Tx = -f' B`: the same as OpenCV's `P2` (whose `P2[0][3] = f' T'x`, `T'x = -B` for a right
//! camera on the right), so `R1 P1` and `R2 P2` are written as they are. A mono camera is written with `R = I` and
//! `P = [K | 0]`.

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::{Matrix3, Matrix3x4};
use serde::Deserialize;
use serde_saphyr::Spanned;

use super::atomic::{read_text, write_atomic};
use super::json::DISTORTION_MODEL;
use super::matrix::row_major;
use super::record::CalibratedRig;
use crate::distortion::Distortion;
use crate::error::{CameraError, Cause, Result};
use crate::intrinsics::CameraModel;

/// One camera's `camera_info`.
#[derive(Debug, Clone, PartialEq)]
pub struct RosCameraInfo {
    /// `camera_name`.
    pub camera_name: String,
    /// Image size, `K` and the plumb_bob distortion.
    pub model: CameraModel,
    /// `rectification_matrix` R (camera to rectified camera coordinates).
    pub rectification: Matrix3<f64>,
    /// `projection_matrix` P.
    pub projection: Matrix3x4<f64>,
}

#[derive(Debug, Deserialize)]
struct RawMat {
    rows: usize,
    cols: usize,
    data: Vec<f64>,
}

#[derive(Debug, Deserialize)]
struct RawInfo {
    image_width: Spanned<i64>,
    image_height: Spanned<i64>,
    #[serde(default)]
    camera_name: String,
    camera_matrix: Spanned<RawMat>,
    distortion_model: Spanned<String>,
    distortion_coefficients: Spanned<RawMat>,
    rectification_matrix: Spanned<RawMat>,
    projection_matrix: Spanned<RawMat>,
}

fn real(v: f64) -> String {
    format!("{v:?}")
}

fn matrix_text(rows: usize, cols: usize, data: &[f64]) -> String {
    let d: Vec<String> = data.iter().map(|v| real(*v)).collect();
    format!(
        "\n  rows: {rows}\n  cols: {cols}\n  data: [{}]",
        d.join(", ")
    )
}

impl RosCameraInfo {
    /// A mono camera: `R = I`, `P = [K | 0]`.
    pub fn mono(camera_name: impl Into<String>, model: &CameraModel) -> Self {
        let mut p = Matrix3x4::zeros();
        p.fixed_view_mut::<3, 3>(0, 0).copy_from(&model.k_matrix());
        RosCameraInfo {
            camera_name: camera_name.into(),
            model: model.clone(),
            rectification: Matrix3::identity(),
            projection: p,
        }
    }

    /// The two files of a rectified rig: left with `R1, P1`, right with `R2, P2`. Fails when the rig has no
    /// rectification.
    pub fn stereo_pair(
        rig: &CalibratedRig,
        left_name: impl Into<String>,
        right_name: impl Into<String>,
    ) -> Result<(Self, Self)> {
        let r = rig.rectification.as_ref().ok_or_else(|| CameraError::InvalidMatrix {
            what: "rectification",
            reason: "the rig has none; ROS stereo camera_info needs R1 R2 P1 P2 (rectify the rig first)".into(),
        })?;
        Ok((
            RosCameraInfo {
                camera_name: left_name.into(),
                model: rig.left.model.clone(),
                rectification: *r.rectified_from_left.matrix(),
                projection: r.p1,
            },
            RosCameraInfo {
                camera_name: right_name.into(),
                model: rig.right.model.clone(),
                rectification: *r.rectified_from_right.matrix(),
                projection: r.p2,
            },
        ))
    }

    /// The YAML text. The camera name must be a plain word (letters, digits, `_ - . /`), as ROS expects.
    pub fn to_yaml_string(&self) -> Result<String> {
        let name_ok = self
            .camera_name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "_-./".contains(c));
        if !name_ok || self.camera_name.is_empty() {
            return Err(CameraError::InvalidMatrix {
                what: "camera_name",
                reason: format!(
                    "'{}' must be a non-empty word of letters, digits, _ - . /",
                    self.camera_name
                ),
            });
        }
        if self
            .rectification
            .iter()
            .chain(self.projection.iter())
            .any(|v| !v.is_finite())
        {
            return Err(CameraError::NonFiniteInput {
                what: "camera_info R or P",
            });
        }
        let m = &self.model;
        let mut s = String::new();
        let _ = writeln!(s, "image_width: {}", m.width());
        let _ = writeln!(s, "image_height: {}", m.height());
        let _ = writeln!(s, "camera_name: {}", self.camera_name);
        let _ = writeln!(
            s,
            "camera_matrix:{}",
            matrix_text(3, 3, &row_major(&m.k_matrix()))
        );
        let _ = writeln!(s, "distortion_model: {DISTORTION_MODEL}");
        let _ = writeln!(
            s,
            "distortion_coefficients:{}",
            matrix_text(1, 5, &m.distortion().to_array())
        );
        let _ = writeln!(
            s,
            "rectification_matrix:{}",
            matrix_text(3, 3, &row_major(&self.rectification))
        );
        let _ = writeln!(
            s,
            "projection_matrix:{}",
            matrix_text(3, 4, &row_major(&self.projection))
        );
        Ok(s)
    }

    /// Writes the file atomically; never replaces a file unless `overwrite`.
    pub fn write_yaml(&self, path: impl AsRef<Path>, overwrite: bool) -> Result<()> {
        write_atomic(path.as_ref(), self.to_yaml_string()?.as_bytes(), overwrite)
    }

    /// Reads a `camera_info` YAML file.
    pub fn read_yaml(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        Self::from_yaml_str(&read_text(path)?, path)
    }

    /// Reads `camera_info` YAML text; `source` names it in errors.
    pub fn from_yaml_str(text: &str, source: impl AsRef<Path>) -> Result<Self> {
        let source = source.as_ref();
        let bad = |key: &str, line: u64, reason: String| CameraError::BadKey {
            path: source.to_path_buf(),
            key: key.to_string(),
            line,
            reason,
        };
        let raw: RawInfo = serde_saphyr::from_str(text).map_err(|e| CameraError::Yaml {
            path: source.to_path_buf(),
            source: Cause::new(e),
        })?;
        let mat = |key: &str, m: &Spanned<RawMat>, rows: usize, cols: usize| -> Result<Vec<f64>> {
            let line = m.referenced.line();
            let v = &m.value;
            if v.rows != rows || v.cols != cols || v.data.len() != rows * cols {
                return Err(bad(
                    key,
                    line,
                    format!(
                        "expected {rows}x{cols} with {} values, got {}x{} with {}",
                        rows * cols,
                        v.rows,
                        v.cols,
                        v.data.len()
                    ),
                ));
            }
            if let Some(i) = v.data.iter().position(|x| !x.is_finite()) {
                return Err(bad(key, line, format!("non-finite element at index {i}")));
            }
            Ok(v.data.clone())
        };
        if raw.distortion_model.value != DISTORTION_MODEL {
            return Err(bad(
                "distortion_model",
                raw.distortion_model.referenced.line(),
                format!(
                    "'{}' is not supported (only {DISTORTION_MODEL})",
                    raw.distortion_model.value
                ),
            ));
        }
        let size = |key: &str, n: &Spanned<i64>| {
            u32::try_from(n.value)
                .ok()
                .filter(|v| *v > 0)
                .ok_or_else(|| {
                    bad(
                        key,
                        n.referenced.line(),
                        format!("{} is not a positive pixel count", n.value),
                    )
                })
        };
        let (w, h) = (
            size("image_width", &raw.image_width)?,
            size("image_height", &raw.image_height)?,
        );
        let k = Matrix3::from_row_slice(&mat("camera_matrix", &raw.camera_matrix, 3, 3)?);
        let dm = &raw.distortion_coefficients;
        let d = &dm.value.data;
        let line = dm.referenced.line();
        let dist = match d.len() {
            5 if dm.value.rows.checked_mul(dm.value.cols) == Some(5)
                && d.iter().all(|x| x.is_finite()) =>
            {
                Distortion::from_array([d[0], d[1], d[2], d[3], d[4]])
            }
            n => {
                return Err(bad(
                    "distortion_coefficients",
                    line,
                    format!("expected 5 finite plumb_bob terms, got {n}"),
                ));
            }
        };
        let model = CameraModel::from_k(w, h, &k, dist).map_err(|e| CameraError::RefusedKey {
            path: source.to_path_buf(),
            key: "camera_matrix".into(),
            line: raw.camera_matrix.referenced.line(),
            source: Cause::new(e),
        })?;
        Ok(RosCameraInfo {
            camera_name: raw.camera_name,
            model,
            rectification: Matrix3::from_row_slice(&mat(
                "rectification_matrix",
                &raw.rectification_matrix,
                3,
                3,
            )?),
            projection: Matrix3x4::from_row_slice(&mat(
                "projection_matrix",
                &raw.projection_matrix,
                3,
                4,
            )?),
        })
    }
}
