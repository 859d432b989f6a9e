//! In-plane error per wire: where each wire should cross the image, against where its echo was found.
//!
//! # Mathematics
//! With the calibration, a frame's pose gives `image_from_phantom = (probe_from_image)⁻¹ · probe_from_phantom`
//! (in image millimetres). A wire `f + s d` (phantom) becomes the line `f' + s d'` in image-mm coordinates; it crosses
//! the image plane `z = 0` at `s = -f'_z / d'_z`. Dividing by the pixel spacing gives the predicted pixel; the error is
//! the echo minus the prediction, in pixels (PLUS's `ReprojectionError2D`). A wire nearly parallel to the image plane
//! (`|d'_z| / |d'|` below [`MIN_WIRE_PLANE_SINE`]) has no well-defined crossing and is skipped.

use nalgebra::{Isometry3, Point2, Vector2};

use super::UsCalibration;
use crate::config::phantom::PhantomDefinition;
use crate::error::{Result, UltrasoundError};

/// Wires crossing the image plane at less than ~0.6 degrees have no well-defined crossing point.
pub(crate) const MIN_WIRE_PLANE_SINE: f64 = 0.01;

/// The in-plane error of one wire's echo in one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct InPlaneError {
    /// Frame index.
    pub frame: usize,
    /// Pattern index.
    pub pattern: usize,
    /// Wire index within the pattern (0, 1, 2).
    pub wire: usize,
    /// Echo minus predicted crossing (pixels).
    pub error_px: Vector2<f64>,
}

/// In-plane errors of every echo of one frame (`echoes[k]` = the three echoes of pattern `k`, or `None`).
pub fn in_plane_errors(
    calibration: &UsCalibration,
    phantom: &PhantomDefinition,
    frame: usize,
    echoes: &[Option<[Point2<f64>; 3]>],
    probe_from_phantom: &Isometry3<f64>,
) -> Result<Vec<InPlaneError>> {
    if echoes.len() != phantom.patterns.len() {
        return Err(UltrasoundError::Calibration(format!(
            "frame {frame}: {} echo triples for a phantom with {} patterns",
            echoes.len(),
            phantom.patterns.len()
        )));
    }
    let image_from_phantom = calibration.probe_from_image.inverse() * probe_from_phantom;
    let [sx, sy] = calibration.spacing_mm;
    let mut out = Vec::new();
    for (pattern, (n, e)) in phantom.patterns.iter().zip(echoes).enumerate() {
        let Some(e) = e else { continue };
        for (wire, (w, echo)) in n.wires.iter().zip(e).enumerate() {
            let f = image_from_phantom * w.front;
            let d = image_from_phantom * w.direction();
            if d.z.abs() < MIN_WIRE_PLANE_SINE * d.norm() {
                continue;
            }
            let s = -f.z / d.z;
            let c = f + d * s;
            let predicted = Vector2::new(c.x / sx, c.y / sy);
            out.push(InPlaneError {
                frame,
                pattern,
                wire,
                error_px: echo.coords - predicted,
            });
        }
    }
    Ok(out)
}
