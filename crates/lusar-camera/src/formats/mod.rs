//! Calibration files: the records ([`CalibratedCamera`], [`CalibratedRig`]), the project's JSON ([`json`]), OpenCV
//! FileStorage YAML ([`opencv_yaml`] reads, [`opencv_writer`] writes), ROS `camera_info` YAML ([`ros`]) and point
//! files of corners per view ([`points`]). `docs/formats.md` describes each format with an example.
//!
//! # Conventions
//! - Matrices in files are row-major (nalgebra's column-major layout is never serialised: [`matrix`]).
//! - Numbers are written so that they read back to the same bits.
//! - Every writer is atomic ([`atomic::write_atomic`]) and refuses to replace a file unless `overwrite` is true.
//! - Every reader error is a [`crate::CameraError`] naming the file and the line (or, for JSON values that serde does
//!   not locate, the record: view and point).

pub mod atomic;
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

/// Reads a calibrated stereo rig from a file whose extension says the format: `.json` the project's JSON
/// ([`CalibratedRig::read_json`]), anything else OpenCV FileStorage YAML ([`CalibratedRig::read_opencv_yaml`]:
/// `M1 D1 M2 D2 R T` or the other key names [`opencv_yaml`] knows).
pub fn read_rig(path: impl AsRef<std::path::Path>) -> crate::error::Result<CalibratedRig> {
    let path = path.as_ref();
    let is_json = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"));
    if is_json {
        CalibratedRig::read_json(path)
    } else {
        CalibratedRig::read_opencv_yaml(path)
    }
}
