//! Calibration files: the records ([`CalibratedCamera`], [`CalibratedRig`]), the project's JSON ([`json`]), OpenCV
//! FileStorage YAML ([`opencv_yaml`] reads, [`opencv_writer`] writes), ROS `camera_info` YAML ([`ros`]) and point
//! files of corners per view ([`points`]). `docs/formats.md` describes each format with an example.
//!
//! # Conventions
//! - Matrices in files are row-major (nalgebra's column-major layout is never serialised: [`matrix`]).
//! - Numbers are written so that they read back to the same bits.
//! - Every writer is atomic (through `lusar_io::write_atomic`) and refuses to replace a file unless `overwrite` is true.
//! - Every reader error is a [`crate::CameraError`] naming the file and the line (or, for JSON values that serde does
//!   not locate, the record: view and point).

pub(crate) mod atomic;
pub mod json;
pub mod matrix;
pub mod opencv_records;
pub mod opencv_writer;
pub mod opencv_yaml;
pub mod points;
pub mod record;
pub mod ros;

pub use points::{BoardSpec, PointView, PointViews, ViewPoint};
pub use record::{
    CalibratedCamera, CalibratedRig, IntrinsicCovariance, NUM_POSE_PARAMS, POSE_PARAM_NAMES,
    PoseCovariance,
};
pub use ros::RosCameraInfo;

/// The calibration file formats, chosen by a path's extension: the one place that maps extensions to formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CalibrationFormat {
    /// The project's JSON (`.json`, [`json`]).
    Json,
    /// OpenCV FileStorage YAML (`.yml`, `.yaml`; [`opencv_yaml`] reads, [`opencv_writer`] writes).
    OpenCvYaml,
}

impl CalibrationFormat {
    /// The format an output path's extension names: `.json` or `.yml`/`.yaml` (any case).
    ///
    /// # Errors
    /// [`crate::CameraError::UnknownFormat`] for any other extension (or none): a writer never guesses.
    pub fn from_path(path: impl AsRef<std::path::Path>) -> crate::error::Result<Self> {
        let path = path.as_ref();
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        match ext.as_str() {
            "json" => Ok(CalibrationFormat::Json),
            "yml" | "yaml" => Ok(CalibrationFormat::OpenCvYaml),
            _ => Err(crate::CameraError::UnknownFormat {
                path: path.to_path_buf(),
            }),
        }
    }

    /// The format to read a file in: `.json` is JSON, anything else OpenCV FileStorage YAML (files from OpenCV
    /// carry `.yml`, `.yaml` and other names; the YAML reader gives the clear error when the text is not YAML).
    pub fn for_reading(path: impl AsRef<std::path::Path>) -> Self {
        let is_json = path
            .as_ref()
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"));
        if is_json {
            CalibrationFormat::Json
        } else {
            CalibrationFormat::OpenCvYaml
        }
    }
}

impl CalibratedCamera {
    /// Writes the record in the format its path's extension names ([`CalibrationFormat::from_path`]); atomic, and
    /// an existing file is replaced only when `overwrite` is true.
    pub fn write(
        &self,
        path: impl AsRef<std::path::Path>,
        overwrite: bool,
    ) -> crate::error::Result<()> {
        let path = path.as_ref();
        match CalibrationFormat::from_path(path)? {
            CalibrationFormat::Json => self.write_json(path, overwrite),
            CalibrationFormat::OpenCvYaml => self.write_opencv_yaml(path, overwrite),
        }
    }
}

impl CalibratedRig {
    /// Writes the record in the format its path's extension names ([`CalibrationFormat::from_path`]); atomic, and
    /// an existing file is replaced only when `overwrite` is true.
    pub fn write(
        &self,
        path: impl AsRef<std::path::Path>,
        overwrite: bool,
    ) -> crate::error::Result<()> {
        let path = path.as_ref();
        match CalibrationFormat::from_path(path)? {
            CalibrationFormat::Json => self.write_json(path, overwrite),
            CalibrationFormat::OpenCvYaml => self.write_opencv_yaml(path, overwrite),
        }
    }
}

/// Reads a calibrated stereo rig from a file whose extension says the format ([`CalibrationFormat::for_reading`]):
/// `.json` the project's JSON ([`CalibratedRig::read_json`]), anything else OpenCV FileStorage YAML
/// ([`CalibratedRig::read_opencv_yaml`]: `M1 D1 M2 D2 R T` or the other key names [`opencv_yaml`] knows).
pub fn read_rig(path: impl AsRef<std::path::Path>) -> crate::error::Result<CalibratedRig> {
    let path = path.as_ref();
    match CalibrationFormat::for_reading(path) {
        CalibrationFormat::Json => CalibratedRig::read_json(path),
        CalibrationFormat::OpenCvYaml => CalibratedRig::read_opencv_yaml(path),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extensions_name_the_format_and_nothing_else_is_guessed() {
        assert_eq!(
            CalibrationFormat::from_path("a/b.JSON").unwrap(),
            CalibrationFormat::Json
        );
        assert_eq!(
            CalibrationFormat::from_path("b.yml").unwrap(),
            CalibrationFormat::OpenCvYaml
        );
        assert_eq!(
            CalibrationFormat::from_path("b.Yaml").unwrap(),
            CalibrationFormat::OpenCvYaml
        );
        for bad in ["b.txt", "b", "b.json.bak"] {
            let e = CalibrationFormat::from_path(bad).unwrap_err();
            assert!(e.to_string().contains(bad), "{e}");
        }
        assert_eq!(
            CalibrationFormat::for_reading("r.xml"),
            CalibrationFormat::OpenCvYaml
        );
        assert_eq!(
            CalibrationFormat::for_reading("r.json"),
            CalibrationFormat::Json
        );
    }
}
