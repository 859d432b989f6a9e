//! Reading a stereo rig for tracking: the one place that knows rig file formats.
//!
//! Today: OpenCV FileStorage YAML (`lusar_camera::StereoRig::from_opencv_yaml`: camera matrices, distortion, `R`,
//! `T` of `right_from_left`, image size). A JSON rig format is being added to `lusar-camera`; it belongs here, chosen
//! by the file's extension, so every caller (the CLI, the experiments) gains it at once.

use std::path::Path;

use lusar_camera::StereoRig;

use crate::error::Result;

/// Reads a stereo rig from a file (see the module documentation for the formats).
pub fn read_rig(path: impl AsRef<Path>) -> Result<StereoRig> {
    Ok(StereoRig::from_opencv_yaml(path.as_ref())?)
}
