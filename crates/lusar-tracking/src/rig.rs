//! Reading a stereo rig for tracking: the one place that knows rig file formats.
//!
//! The format follows the extension (`lusar_camera::formats::read_rig`): `.json` is the project's calibration JSON
//! (`lusar calibrate stereo -o rig.json`), anything else OpenCV FileStorage YAML (camera matrices, distortion, `R`,
//! `T` of `right_from_left`, image size), as `cv2.FileStorage` writes it.

use std::path::Path;

use lusar_camera::StereoRig;

use crate::error::Result;

/// Reads a stereo rig from a file (see the module documentation for the formats).
pub fn read_rig(path: impl AsRef<Path>) -> Result<StereoRig> {
    Ok(lusar_camera::formats::read_rig(path.as_ref())?.stereo_rig()?)
}
