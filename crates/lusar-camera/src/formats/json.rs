//! The project's JSON files for a calibrated camera (`"format": "lusar-camera"`) and a calibrated rig
//! (`"format": "lusar-rig"`), version 1. The full description with examples is `docs/formats.md`.
//!
//! # Layout
//! Matrices are nested arrays of rows (row-major whatever nalgebra's layout). A camera object holds `image_size`
//! `[w, h]`, `camera_matrix` (3x3, `K[0][1]` = skew in px), `distortion_model` `"plumb_bob"`,
//! `distortion_coefficients` `[k1, k2, p1, p2, k3]`, `intrinsic_sigmas` (10, or null), `intrinsic_covariance` (10x10,
//! or null), `rms_px`, `num_views`, `num_points` (or null) and `provenance`. A rig holds `left` and `right` camera
//! objects, `right_from_left` {`rotation` 3x3, `quaternion_wxyz`, `translation`}, `pose_sigmas` / `pose_covariance`
//! in `[rx, ry, rz, tx, ty, tz]`, `rms_px`, `num_views`, `provenance` and `rectification` (`R1 R2 P1 P2 Q`,
//! `rectified_tx`, `image_size`, or null). Every file states `units` and `conventions`; readers ignore them and any
//! key they do not know.
//!
//! # Exactness
//! Numbers are written by serde_json with `float_roundtrip` (shortest text that reads back to the same bits), so a
//! record read back equals the one written, bit for bit. The rotation of `right_from_left` is also written as the
//! quaternion nalgebra stores, which the reader takes when present (a matrix converted back to a quaternion would
//! differ in the last bit); the matrix must then agree with it within [`super::matrix::ROTATION_TOLERANCE`].

use std::path::Path;

use nalgebra::{Isometry3, Matrix3, SVector, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use super::atomic::{read_text, write_atomic};
use super::matrix::{
    ROTATION_TOLERANCE, RectificationParts, checked_quaternion, checked_rotation, from_rows,
    quaternion_wxyz, rectification_from_parts, to_rows,
};
use super::record::{CalibratedCamera, CalibratedRig, POSE_PARAM_NAMES};
use crate::distortion::Distortion;
use crate::error::{CameraError, Cause, Result};
use crate::intrinsics::{CameraModel, INTRINSIC_NAMES};

/// `format` of a camera file.
pub(crate) const CAMERA_FORMAT: &str = "lusar-camera";
/// `format` of a rig file.
pub(crate) const RIG_FORMAT: &str = "lusar-rig";
/// The version these readers and writers handle.
pub(crate) const JSON_VERSION: u32 = 1;
/// The only distortion model of this crate, by the name ROS and the Caltech toolbox use.
pub(crate) const DISTORTION_MODEL: &str = "plumb_bob";

/// The conventions written into every file.
const CONVENTIONS: &str = "Matrices are lists of rows. Pixel (0,0) is the centre of the top-left pixel, x right, y down; \
the camera looks along +z. camera_matrix K = [[fx, skew, cx], [0, fy, cy], [0, 0, 1]] (skew = K[0][1] in px; \
Bouguet's alpha_c = skew / fx). Distortion: Brown-Conrady (plumb_bob) [k1, k2, p1, p2, k3], as OpenCV. Intrinsic \
order [fx, fy, cx, cy, skew, k1, k2, p1, p2, k3]. right_from_left: x_right = R x_left + T (OpenCV stereoCalibrate's \
R, T); pose covariance in [rx, ry, rz, tx, ty, tz] (rotation vector, then T). R1/R2 map left/right camera \
coordinates to the rectified frames; P1, P2, Q as OpenCV stereoRectify.";

#[derive(Debug, Serialize)]
struct Units {
    pixels: &'static str,
    distortion: &'static str,
    translation: &'static str,
    rotation: &'static str,
}

const UNITS: Units = Units {
    pixels: "px (focal lengths, principal point, skew, rms, intrinsic sigmas of the first five parameters)",
    distortion: "dimensionless",
    translation: "mm, or the unit of the board's square size used in calibration",
    rotation: "rad (rotation vectors); rotation matrices are dimensionless",
};

#[derive(Debug, Serialize, Deserialize)]
struct CameraBody {
    image_size: [u32; 2],
    camera_matrix: [[f64; 3]; 3],
    #[serde(default = "default_model")]
    distortion_model: String,
    distortion_coefficients: [f64; 5],
    #[serde(default)]
    intrinsic_order: Vec<String>,
    #[serde(default)]
    intrinsic_sigmas: Option<[f64; 10]>,
    #[serde(default)]
    intrinsic_covariance: Option<[[f64; 10]; 10]>,
    #[serde(default)]
    rms_px: Option<f64>,
    #[serde(default)]
    num_views: Option<usize>,
    #[serde(default)]
    num_points: Option<usize>,
    #[serde(default)]
    provenance: String,
}

fn default_model() -> String {
    DISTORTION_MODEL.to_string()
}

#[derive(Debug, Serialize, Deserialize)]
struct Header {
    format: String,
    version: u32,
}

#[derive(Debug, Serialize, Deserialize)]
struct CameraFile {
    format: String,
    version: u32,
    #[serde(skip_deserializing)]
    units: Option<Units>,
    #[serde(default)]
    conventions: String,
    camera: CameraBody,
}

#[derive(Debug, Serialize, Deserialize)]
struct PoseBody {
    rotation: [[f64; 3]; 3],
    #[serde(default)]
    quaternion_wxyz: Option<[f64; 4]>,
    translation: [f64; 3],
}

#[derive(Debug, Serialize, Deserialize)]
#[allow(non_snake_case)]
struct RectificationBody {
    image_size: [u32; 2],
    R1: [[f64; 3]; 3],
    R2: [[f64; 3]; 3],
    P1: [[f64; 4]; 3],
    P2: [[f64; 4]; 3],
    Q: [[f64; 4]; 4],
    #[serde(default)]
    rectified_tx: Option<f64>,
}

#[derive(Debug, Serialize, Deserialize)]
struct RigFile {
    format: String,
    version: u32,
    #[serde(skip_deserializing)]
    units: Option<Units>,
    #[serde(default)]
    conventions: String,
    left: CameraBody,
    right: CameraBody,
    right_from_left: PoseBody,
    #[serde(default)]
    pose_parameter_order: Vec<String>,
    #[serde(default)]
    pose_sigmas: Option<[f64; 6]>,
    #[serde(default)]
    pose_covariance: Option<[[f64; 6]; 6]>,
    #[serde(default)]
    rms_px: Option<f64>,
    #[serde(default)]
    num_views: Option<usize>,
    #[serde(default)]
    rectification: Option<RectificationBody>,
    #[serde(default)]
    provenance: String,
}

fn json_error(source: &Path, e: serde_json::Error) -> CameraError {
    CameraError::Json {
        path: source.to_path_buf(),
        line: e.line(),
        column: e.column(),
        source: Cause::new(e),
    }
}

/// A JSON value the model refused, for the reason `e` (kept as the source).
fn refused(
    source: &Path,
    what: impl Into<String>,
    e: impl std::error::Error + Send + Sync + 'static,
) -> CameraError {
    CameraError::RefusedRecord {
        path: source.to_path_buf(),
        line: 0,
        what: what.into(),
        source: Cause::new(e),
    }
}

fn bad(source: &Path, what: impl Into<String>, reason: impl Into<String>) -> CameraError {
    CameraError::BadRecord {
        path: source.to_path_buf(),
        line: 0,
        what: what.into(),
        reason: reason.into(),
    }
}

fn check_header(text: &str, source: &Path, format: &str) -> Result<()> {
    let h: Header = serde_json::from_str(text).map_err(|e| json_error(source, e))?;
    if h.format != format {
        return Err(bad(
            source,
            "format",
            format!("'{}' is not '{format}'", h.format),
        ));
    }
    if h.version != JSON_VERSION {
        return Err(bad(
            source,
            "version",
            format!(
                "{} is not supported (this reader knows {JSON_VERSION})",
                h.version
            ),
        ));
    }
    Ok(())
}

fn body_from_camera(c: &CalibratedCamera) -> CameraBody {
    let m = &c.model;
    CameraBody {
        image_size: [m.width(), m.height()],
        camera_matrix: to_rows(&m.k_matrix()),
        distortion_model: default_model(),
        distortion_coefficients: m.distortion().to_array(),
        intrinsic_order: INTRINSIC_NAMES.iter().map(|s| s.to_string()).collect(),
        intrinsic_sigmas: c.intrinsic_sigmas.map(|s| s.into()),
        intrinsic_covariance: c.intrinsic_covariance.as_ref().map(to_rows),
        rms_px: c.rms_px,
        num_views: c.num_views,
        num_points: c.num_points,
        provenance: c.provenance.clone(),
    }
}

fn camera_from_body(b: &CameraBody, source: &Path, what: &str) -> Result<CalibratedCamera> {
    if b.distortion_model != DISTORTION_MODEL {
        return Err(bad(
            source,
            format!("{what}.distortion_model"),
            format!("'{}' is not '{DISTORTION_MODEL}'", b.distortion_model),
        ));
    }
    if !b.intrinsic_order.is_empty()
        && b.intrinsic_order
            .iter()
            .map(String::as_str)
            .ne(INTRINSIC_NAMES)
    {
        return Err(bad(
            source,
            format!("{what}.intrinsic_order"),
            format!("{:?} is not {INTRINSIC_NAMES:?}", b.intrinsic_order),
        ));
    }
    let k: Matrix3<f64> = from_rows(&b.camera_matrix);
    let model = CameraModel::from_k(
        b.image_size[0],
        b.image_size[1],
        &k,
        Distortion::from_array(b.distortion_coefficients),
    )
    .map_err(|e| refused(source, format!("{what}.camera_matrix"), e))?;
    let cam = CalibratedCamera {
        model,
        intrinsic_sigmas: b.intrinsic_sigmas.map(SVector::from),
        intrinsic_covariance: b.intrinsic_covariance.as_ref().map(from_rows),
        rms_px: b.rms_px,
        num_views: b.num_views,
        num_points: b.num_points,
        provenance: b.provenance.clone(),
    };
    cam.validate().map_err(|e| refused(source, what, e))?;
    Ok(cam)
}

fn to_pretty<T: Serialize>(value: &T, path: &Path) -> Result<String> {
    let mut s = serde_json::to_string_pretty(value).map_err(|e| CameraError::Write {
        path: path.to_path_buf(),
        source: crate::error::Cause::new(e),
    })?;
    s.push('\n');
    Ok(s)
}

impl CalibratedCamera {
    /// The camera as the project's JSON text (see [`crate::formats::json`]); fails on non-finite values.
    pub fn to_json_string(&self) -> Result<String> {
        self.validate()?;
        let file = CameraFile {
            format: CAMERA_FORMAT.into(),
            version: JSON_VERSION,
            units: Some(UNITS),
            conventions: CONVENTIONS.into(),
            camera: body_from_camera(self),
        };
        to_pretty(&file, Path::new("<camera>"))
    }

    /// Reads a camera from JSON text; `source` names it in errors.
    pub fn from_json_str(text: &str, source: impl AsRef<Path>) -> Result<Self> {
        let source = source.as_ref();
        check_header(text, source, CAMERA_FORMAT)?;
        let f: CameraFile = serde_json::from_str(text).map_err(|e| json_error(source, e))?;
        camera_from_body(&f.camera, source, "camera")
    }

    /// Writes the camera's JSON file atomically; never replaces a file unless `overwrite`.
    pub fn write_json(&self, path: impl AsRef<Path>, overwrite: bool) -> Result<()> {
        write_atomic(path.as_ref(), self.to_json_string()?.as_bytes(), overwrite)
    }

    /// Reads a camera's JSON file.
    pub fn read_json(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        Self::from_json_str(&read_text(path)?, path)
    }
}

impl CalibratedRig {
    /// The rig as the project's JSON text (see [`crate::formats::json`]); fails on non-finite values.
    pub fn to_json_string(&self) -> Result<String> {
        self.validate()?;
        let iso = &self.right_from_left;
        let rectification = self.rectification.as_ref().map(|r| RectificationBody {
            image_size: [r.width, r.height],
            R1: to_rows(r.rectified_from_left.matrix()),
            R2: to_rows(r.rectified_from_right.matrix()),
            P1: to_rows(&r.p1),
            P2: to_rows(&r.p2),
            Q: to_rows(&r.q),
            rectified_tx: Some(r.rectified_tx),
        });
        let file = RigFile {
            format: RIG_FORMAT.into(),
            version: JSON_VERSION,
            units: Some(UNITS),
            conventions: CONVENTIONS.into(),
            left: body_from_camera(&self.left),
            right: body_from_camera(&self.right),
            right_from_left: PoseBody {
                rotation: to_rows(iso.rotation.to_rotation_matrix().matrix()),
                quaternion_wxyz: Some(quaternion_wxyz(&iso.rotation)),
                translation: iso.translation.vector.into(),
            },
            pose_parameter_order: POSE_PARAM_NAMES.iter().map(|s| s.to_string()).collect(),
            pose_sigmas: self.pose_sigmas.map(|s| s.into()),
            pose_covariance: self.pose_covariance.as_ref().map(to_rows),
            rms_px: self.rms_px,
            num_views: self.num_views,
            rectification,
            provenance: self.provenance.clone(),
        };
        to_pretty(&file, Path::new("<rig>"))
    }

    /// Reads a rig from JSON text; `source` names it in errors.
    pub fn from_json_str(text: &str, source: impl AsRef<Path>) -> Result<Self> {
        let source = source.as_ref();
        check_header(text, source, RIG_FORMAT)?;
        let f: RigFile = serde_json::from_str(text).map_err(|e| json_error(source, e))?;
        if !f.pose_parameter_order.is_empty()
            && f.pose_parameter_order
                .iter()
                .map(String::as_str)
                .ne(POSE_PARAM_NAMES)
        {
            return Err(bad(
                source,
                "pose_parameter_order",
                format!("{:?} is not {POSE_PARAM_NAMES:?}", f.pose_parameter_order),
            ));
        }
        let left = camera_from_body(&f.left, source, "left")?;
        let right = camera_from_body(&f.right, source, "right")?;
        let p = &f.right_from_left;
        let r = checked_rotation(&from_rows(&p.rotation))
            .map_err(|e| bad(source, "right_from_left.rotation", e))?;
        let rotation = match &p.quaternion_wxyz {
            Some(q) => {
                let q = checked_quaternion(q)
                    .map_err(|e| bad(source, "right_from_left.quaternion_wxyz", e))?;
                let off = (q.to_rotation_matrix().matrix() - r.matrix()).abs().max();
                if !(off <= ROTATION_TOLERANCE) {
                    return Err(bad(
                        source,
                        "right_from_left",
                        format!("rotation and quaternion_wxyz differ by {off:.3e}"),
                    ));
                }
                q
            }
            None => UnitQuaternion::from_rotation_matrix(&r),
        };
        let t = Vector3::from(p.translation);
        let right_from_left = Isometry3::from_parts(Translation3::from(t), rotation);
        let rectification = match &f.rectification {
            None => None,
            Some(b) => {
                let parts = RectificationParts {
                    r1: from_rows(&b.R1),
                    r2: from_rows(&b.R2),
                    p1: from_rows(&b.P1),
                    p2: from_rows(&b.P2),
                    q: from_rows(&b.Q),
                    rectified_tx: b.rectified_tx,
                    size: (b.image_size[0], b.image_size[1]),
                };
                Some(
                    rectification_from_parts(&left.model, &right.model, &parts)
                        .map_err(|(k, e)| bad(source, format!("rectification.{k}"), e))?,
                )
            }
        };
        let rig = CalibratedRig {
            left,
            right,
            right_from_left,
            pose_sigmas: f.pose_sigmas.map(SVector::from),
            pose_covariance: f.pose_covariance.as_ref().map(from_rows),
            rms_px: f.rms_px,
            num_views: f.num_views,
            rectification,
            provenance: f.provenance,
        };
        rig.validate().map_err(|e| refused(source, "rig", e))?;
        Ok(rig)
    }

    /// Writes the rig's JSON file atomically; never replaces a file unless `overwrite`.
    pub fn write_json(&self, path: impl AsRef<Path>, overwrite: bool) -> Result<()> {
        write_atomic(path.as_ref(), self.to_json_string()?.as_bytes(), overwrite)
    }

    /// Reads a rig's JSON file.
    pub fn read_json(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        Self::from_json_str(&read_text(path)?, path)
    }
}
