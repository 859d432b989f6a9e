//! Reading camera and stereo calibrations from OpenCV FileStorage YAML files.
//!
//! # Format
//! OpenCV's `cv::FileStorage` writes YAML 1.0 with a `%YAML:1.0` first line (not a valid YAML directive: the colon),
//! usually followed by `---`, and matrices as mappings tagged `!!opencv-matrix`:
//!
//! ```text
//! %YAML:1.0
//! ---
//! image_width: 640
//! camera_matrix: !!opencv-matrix
//!    rows: 3
//!    cols: 3
//!    dt: d
//!    data: [ 532.8, 0., 342.5, 0., 532.9, 233.9, 0., 0., 1. ]
//! ```
//!
//! `data` is row-major. `serde-saphyr` 2.2 reads such files as is, tags included, when `---` follows the header, but
//! fails on the header without it (`did not find expected <document start>`, measured), and OpenCV versions differ in
//! writing `---`. So the header text is removed (its line break kept, so that line numbers stay those of the file)
//! and the rest is parsed as plain YAML.
//!
//! # Keys
//! | what | accepted keys (first found wins; two present is an error) |
//! | --- | --- |
//! | image size | `image_width`, `image_height` |
//! | mono camera | `camera_matrix` / `cameraMatrix` / `K`, `distortion_coefficients` / `dist_coeffs` / `distCoeffs` / `D` |
//! | left camera | `M1` / `left_camera_matrix` / `cameraMatrix1` / `K1`, `D1` / `left_dist_coeffs` / `distCoeffs1` |
//! | right camera | `M2` / `right_camera_matrix` / `cameraMatrix2` / `K2`, `D2` / `right_dist_coeffs` / `distCoeffs2` |
//! | extrinsics | `R` (3x3 rotation), `T` (3 elements): `x_right = R x_left + T` |
//! | rectification (rig, optional) | `R1 R2` (3x3), `P1 P2` (3x4), `Q` (4x4), `rectified_tx` |
//! | statistics (optional) | `avg_reprojection_error[1,2]`, `nr_of_frames[1,2]`, `nr_of_points[1,2]`, `provenance[1,2]` |
//! | uncertainty (optional) | `intrinsic_sigmas[1,2]` (1x10), `intrinsic_covariance[1,2]` (10x10), `pose_sigmas` (1x6), `pose_covariance` (6x6) |
//!
//! (The suffix `1` or `2` is the left or right camera of a rig; a mono camera has none. `E` and `F`, written for
//! other tools, are not read: they follow from the rest.)
//!
//! (`M1 D1 M2 D2 R T` are what OpenCV's `stereo_calib.cpp` sample writes, `camera_matrix`/`distortion_coefficients`
//! what its `calibration.cpp` sample writes.) Distortion vectors of 4 (`k1 k2 p1 p2`, `k3 = 0`) or 5 terms are read; 8,
//! 12 or 14 terms (OpenCV's rational, thin-prism and tilted models) are refused unless every term past the fifth is
//! exactly zero, since this model does not have them. `dt` must be `d` or `f`.

use std::path::{Path, PathBuf};

use lusar_geometry::transform::isometry_from_rt;
use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;
use serde_saphyr::Spanned;

use super::atomic::read_text;
use crate::distortion::Distortion;
use crate::error::{CameraError, Cause, Result};
use crate::intrinsics::CameraModel;
use crate::stereo::StereoRig;

/// The header line OpenCV writes before the YAML document.
const OPENCV_YAML_HEADER: &str = "%YAML:1.0";

/// Distortion lengths OpenCV can write, with the name of the model each means.
const OPENCV_DISTORTION_MODELS: [(usize, &str); 3] = [
    (8, "rational model"),
    (12, "thin-prism model"),
    (14, "tilted model"),
];

/// An `!!opencv-matrix` node as written.
#[derive(Debug, Deserialize)]
pub(crate) struct RawMatrix {
    rows: usize,
    cols: usize,
    dt: String,
    data: Vec<f64>,
}

pub(crate) type Node<T> = Option<Spanned<T>>;

/// The keys of a calibration file that this reader knows; everything else is ignored.
#[derive(Debug, Default, Deserialize)]
#[serde(default)]
pub(crate) struct RawFile {
    pub(crate) image_width: Node<i64>,
    pub(crate) image_height: Node<i64>,
    pub(crate) camera_matrix: Node<RawMatrix>,
    #[serde(rename = "cameraMatrix")]
    pub(crate) camera_matrix_camel: Node<RawMatrix>,
    #[serde(rename = "K")]
    pub(crate) k: Node<RawMatrix>,
    pub(crate) distortion_coefficients: Node<RawMatrix>,
    pub(crate) dist_coeffs: Node<RawMatrix>,
    #[serde(rename = "distCoeffs")]
    pub(crate) dist_coeffs_camel: Node<RawMatrix>,
    #[serde(rename = "D")]
    pub(crate) d: Node<RawMatrix>,
    #[serde(rename = "M1")]
    pub(crate) m1: Node<RawMatrix>,
    pub(crate) left_camera_matrix: Node<RawMatrix>,
    #[serde(rename = "cameraMatrix1")]
    pub(crate) camera_matrix1: Node<RawMatrix>,
    #[serde(rename = "K1")]
    pub(crate) k1: Node<RawMatrix>,
    #[serde(rename = "D1")]
    pub(crate) d1: Node<RawMatrix>,
    pub(crate) left_dist_coeffs: Node<RawMatrix>,
    #[serde(rename = "distCoeffs1")]
    pub(crate) dist_coeffs1: Node<RawMatrix>,
    #[serde(rename = "M2")]
    pub(crate) m2: Node<RawMatrix>,
    pub(crate) right_camera_matrix: Node<RawMatrix>,
    #[serde(rename = "cameraMatrix2")]
    pub(crate) camera_matrix2: Node<RawMatrix>,
    #[serde(rename = "K2")]
    pub(crate) k2: Node<RawMatrix>,
    #[serde(rename = "D2")]
    pub(crate) d2: Node<RawMatrix>,
    pub(crate) right_dist_coeffs: Node<RawMatrix>,
    #[serde(rename = "distCoeffs2")]
    pub(crate) dist_coeffs2: Node<RawMatrix>,
    #[serde(rename = "R")]
    pub(crate) r: Node<RawMatrix>,
    #[serde(rename = "T")]
    pub(crate) t: Node<RawMatrix>,
    // What the project's writer adds (crate::formats::opencv_writer); other tools' files may lack all of it.
    #[serde(rename = "R1")]
    pub(crate) r1: Node<RawMatrix>,
    #[serde(rename = "R2")]
    pub(crate) r2: Node<RawMatrix>,
    #[serde(rename = "P1")]
    pub(crate) p1: Node<RawMatrix>,
    #[serde(rename = "P2")]
    pub(crate) p2: Node<RawMatrix>,
    #[serde(rename = "Q")]
    pub(crate) q: Node<RawMatrix>,
    pub(crate) rectified_tx: Node<f64>,
    pub(crate) avg_reprojection_error: Node<f64>,
    pub(crate) avg_reprojection_error1: Node<f64>,
    pub(crate) avg_reprojection_error2: Node<f64>,
    pub(crate) nr_of_frames: Node<i64>,
    pub(crate) nr_of_frames1: Node<i64>,
    pub(crate) nr_of_frames2: Node<i64>,
    pub(crate) nr_of_points: Node<i64>,
    pub(crate) nr_of_points1: Node<i64>,
    pub(crate) nr_of_points2: Node<i64>,
    pub(crate) intrinsic_sigmas: Node<RawMatrix>,
    pub(crate) intrinsic_sigmas1: Node<RawMatrix>,
    pub(crate) intrinsic_sigmas2: Node<RawMatrix>,
    pub(crate) intrinsic_covariance: Node<RawMatrix>,
    pub(crate) intrinsic_covariance1: Node<RawMatrix>,
    pub(crate) intrinsic_covariance2: Node<RawMatrix>,
    pub(crate) pose_sigmas: Node<RawMatrix>,
    pub(crate) pose_covariance: Node<RawMatrix>,
    pub(crate) provenance: Node<String>,
    pub(crate) provenance1: Node<String>,
    pub(crate) provenance2: Node<String>,
}

/// A parsed file with its name, for error messages.
pub(crate) struct Parsed {
    pub(crate) path: PathBuf,
    pub(crate) raw: RawFile,
}

/// A checked matrix: its key, line, shape and row-major data.
pub(crate) struct Matrix<'a> {
    pub(crate) key: &'static str,
    pub(crate) line: u64,
    pub(crate) rows: usize,
    pub(crate) cols: usize,
    pub(crate) data: &'a [f64],
}

pub(crate) fn parse(text: &str, source: &Path) -> Result<Parsed> {
    // Keep the header's line break so that the parser's line numbers match the file's.
    let body = text.strip_prefix(OPENCV_YAML_HEADER).unwrap_or(text);
    let raw: RawFile = serde_saphyr::from_str(body).map_err(|e| CameraError::Yaml {
        path: source.to_path_buf(),
        source: Cause::new(e),
    })?;
    Ok(Parsed {
        path: source.to_path_buf(),
        raw,
    })
}

impl Parsed {
    pub(crate) fn bad(&self, key: &str, line: u64, reason: impl Into<String>) -> CameraError {
        CameraError::BadKey {
            path: self.path.clone(),
            key: key.to_string(),
            line,
            reason: reason.into(),
        }
    }

    /// A key whose value the model refused, for the reason `e` (kept as the source).
    pub(crate) fn refused(
        &self,
        key: &str,
        line: u64,
        e: impl std::error::Error + Send + Sync + 'static,
    ) -> CameraError {
        CameraError::RefusedKey {
            path: self.path.clone(),
            key: key.to_string(),
            line,
            source: Cause::new(e),
        }
    }

    pub(crate) fn missing(&self, keys: &[&str]) -> CameraError {
        CameraError::MissingKey {
            path: self.path.clone(),
            key: keys.join(" or "),
        }
    }

    /// The one present matrix among alternative keys (checked: `dt`, `rows x cols == data.len()`, finite).
    pub(crate) fn matrix<'a>(
        &self,
        candidates: &[(&'static str, &'a Node<RawMatrix>)],
    ) -> Result<Option<Matrix<'a>>> {
        let present: Vec<(&'static str, &'a Spanned<RawMatrix>)> = candidates
            .iter()
            .filter_map(|(k, n)| n.as_ref().map(|n| (*k, n)))
            .collect();
        let (key, node) = match present.as_slice() {
            [] => return Ok(None),
            [one] => *one,
            [a, b, ..] => {
                return Err(self.bad(
                    b.0,
                    b.1.referenced.line(),
                    format!("both {} and {} are present; keep one", a.0, b.0),
                ));
            }
        };
        let line = node.referenced.line();
        let m = &node.value;
        if m.dt != "d" && m.dt != "f" {
            return Err(self.bad(
                key,
                line,
                format!("unsupported dt '{}' (expected d or f)", m.dt),
            ));
        }
        if m.rows.checked_mul(m.cols) != Some(m.data.len()) {
            return Err(self.bad(
                key,
                line,
                format!(
                    "rows x cols = {} x {} does not match data length {}",
                    m.rows,
                    m.cols,
                    m.data.len()
                ),
            ));
        }
        if let Some(i) = m.data.iter().position(|x| !x.is_finite()) {
            return Err(self.bad(key, line, format!("non-finite element at index {i}")));
        }
        Ok(Some(Matrix {
            key,
            line,
            rows: m.rows,
            cols: m.cols,
            data: &m.data,
        }))
    }

    pub(crate) fn required<'a>(
        &self,
        candidates: &[(&'static str, &'a Node<RawMatrix>)],
    ) -> Result<Matrix<'a>> {
        self.matrix(candidates)?
            .ok_or_else(|| self.missing(&candidates.iter().map(|c| c.0).collect::<Vec<_>>()))
    }

    pub(crate) fn mat3(&self, m: &Matrix<'_>) -> Result<Matrix3<f64>> {
        if m.rows != 3 || m.cols != 3 {
            return Err(self.bad(
                m.key,
                m.line,
                format!("expected a 3x3 matrix, got {}x{}", m.rows, m.cols),
            ));
        }
        Ok(Matrix3::from_row_slice(m.data))
    }

    pub(crate) fn vector(&self, m: &Matrix<'_>) -> Result<()> {
        if m.rows != 1 && m.cols != 1 {
            return Err(self.bad(
                m.key,
                m.line,
                format!("expected a row or column vector, got {}x{}", m.rows, m.cols),
            ));
        }
        Ok(())
    }

    pub(crate) fn distortion(&self, m: &Matrix<'_>) -> Result<Distortion> {
        self.vector(m)?;
        let c = m.data;
        match c.len() {
            4 => Ok(Distortion::from_array([c[0], c[1], c[2], c[3], 0.0])),
            5 => Ok(Distortion::from_array([c[0], c[1], c[2], c[3], c[4]])),
            n => {
                let known = OPENCV_DISTORTION_MODELS.iter().find(|(len, _)| *len == n);
                match known {
                    Some(_) if c[5..].iter().all(|x| *x == 0.0) => {
                        Ok(Distortion::from_array([c[0], c[1], c[2], c[3], c[4]]))
                    }
                    Some((_, name)) => Err(self.bad(
                        m.key,
                        m.line,
                        format!("{n} distortion terms: OpenCV's {name} is not supported (only k1 k2 p1 p2 [k3])"),
                    )),
                    None => Err(self.bad(m.key, m.line, format!("{n} distortion terms (expected 4 or 5)"))),
                }
            }
        }
    }

    pub(crate) fn size(&self) -> Result<(u32, u32)> {
        let get = |key: &'static str, node: &Node<i64>| -> Result<u32> {
            let n = node.as_ref().ok_or_else(|| self.missing(&[key]))?;
            u32::try_from(n.value)
                .ok()
                .filter(|v| *v > 0)
                .ok_or_else(|| {
                    self.bad(
                        key,
                        n.referenced.line(),
                        format!("{} is not a positive pixel count", n.value),
                    )
                })
        };
        Ok((
            get("image_width", &self.raw.image_width)?,
            get("image_height", &self.raw.image_height)?,
        ))
    }

    pub(crate) fn camera(
        &self,
        size: (u32, u32),
        k_keys: &[(&'static str, &Node<RawMatrix>)],
        d_keys: &[(&'static str, &Node<RawMatrix>)],
    ) -> Result<CameraModel> {
        let km = self.required(k_keys)?;
        let k = self.mat3(&km)?;
        let dm = self.required(d_keys)?;
        let d = self.distortion(&dm)?;
        CameraModel::from_k(size.0, size.1, &k, d).map_err(|e| self.refused(km.key, km.line, e))
    }
}

impl CameraModel {
    /// Reads a mono camera (`image_width`, `image_height`, `camera_matrix`, `distortion_coefficients` or an
    /// alternative key, see [`crate::opencv_yaml`]) from an OpenCV FileStorage YAML file.
    pub fn from_opencv_yaml(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        Self::from_opencv_yaml_str(&read_text(path)?, path)
    }

    /// As [`CameraModel::from_opencv_yaml`], from text; `source` names it in errors.
    pub fn from_opencv_yaml_str(text: &str, source: impl AsRef<Path>) -> Result<Self> {
        let p = parse(text, source.as_ref())?;
        let raw = &p.raw;
        p.camera(
            p.size()?,
            &[
                ("camera_matrix", &raw.camera_matrix),
                ("cameraMatrix", &raw.camera_matrix_camel),
                ("K", &raw.k),
            ],
            &[
                ("distortion_coefficients", &raw.distortion_coefficients),
                ("dist_coeffs", &raw.dist_coeffs),
                ("distCoeffs", &raw.dist_coeffs_camel),
                ("D", &raw.d),
            ],
        )
    }
}

impl StereoRig {
    /// Reads a stereo rig (image size, both cameras, `R`, `T`; keys in [`crate::opencv_yaml`]) from an OpenCV
    /// FileStorage YAML file. Both cameras get the same image size.
    pub fn from_opencv_yaml(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        Self::from_opencv_yaml_str(&read_text(path)?, path)
    }

    /// As [`StereoRig::from_opencv_yaml`], from text; `source` names it in errors.
    pub fn from_opencv_yaml_str(text: &str, source: impl AsRef<Path>) -> Result<Self> {
        let p = parse(text, source.as_ref())?;
        let raw = &p.raw;
        let size = p.size()?;
        let left = p.camera(
            size,
            &[
                ("M1", &raw.m1),
                ("left_camera_matrix", &raw.left_camera_matrix),
                ("cameraMatrix1", &raw.camera_matrix1),
                ("K1", &raw.k1),
            ],
            &[
                ("D1", &raw.d1),
                ("left_dist_coeffs", &raw.left_dist_coeffs),
                ("distCoeffs1", &raw.dist_coeffs1),
            ],
        )?;
        let right = p.camera(
            size,
            &[
                ("M2", &raw.m2),
                ("right_camera_matrix", &raw.right_camera_matrix),
                ("cameraMatrix2", &raw.camera_matrix2),
                ("K2", &raw.k2),
            ],
            &[
                ("D2", &raw.d2),
                ("right_dist_coeffs", &raw.right_dist_coeffs),
                ("distCoeffs2", &raw.dist_coeffs2),
            ],
        )?;
        let rm = p.required(&[("R", &raw.r)])?;
        let r = p.mat3(&rm)?;
        let tm = p.required(&[("T", &raw.t)])?;
        p.vector(&tm)?;
        if tm.data.len() != 3 {
            return Err(p.bad(
                tm.key,
                tm.line,
                format!("expected 3 elements, got {}", tm.data.len()),
            ));
        }
        let t = Vector3::from_column_slice(tm.data);
        let right_from_left =
            isometry_from_rt(&r, &t).map_err(|e| p.refused(rm.key, rm.line, e))?;
        StereoRig::new(left, right, right_from_left).map_err(|e| p.refused(tm.key, tm.line, e))
    }
}
