//! Correspondences for the calibration: middle-wire echoes and their probe-frame positions.

use nalgebra::{Isometry3, Point2, Point3};

use crate::error::{Result, UltrasoundError};
use crate::nwire::NWireGeometry;

/// One correspondence of the calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct WirePoint {
    /// Index of the frame it came from.
    pub frame: usize,
    /// Index of the N pattern.
    pub pattern: usize,
    /// The diagonal wire's echo (pixels).
    pub image_px: Point2<f64>,
    /// The same point in probe coordinates (mm).
    pub probe_mm: Point3<f64>,
}

/// The correspondences of one frame: `echoes[k]` holds the three echoes (wire order) of pattern `k`, or `None`
/// where that pattern was not segmented; `probe_from_phantom` is the frame's pose of the phantom.
pub fn wire_points(
    geometry: &NWireGeometry,
    frame: usize,
    echoes: &[Option<[Point2<f64>; 3]>],
    probe_from_phantom: &Isometry3<f64>,
) -> Result<Vec<WirePoint>> {
    if echoes.len() != geometry.patterns.len() {
        return Err(UltrasoundError::Calibration(format!(
            "frame {frame}: {} echo triples for a phantom with {} patterns",
            echoes.len(),
            geometry.patterns.len()
        )));
    }
    let mut out = Vec::with_capacity(echoes.len());
    for (pattern, (n, e)) in geometry.patterns.iter().zip(echoes).enumerate() {
        let Some([p1, p2, p3]) = e else { continue };
        let m = n.middle_wire_point(p1, p2, p3).map_err(|err| {
            UltrasoundError::Calibration(format!("frame {frame}, pattern {pattern}: {err}"))
        })?;
        out.push(WirePoint {
            frame,
            pattern,
            image_px: *p2,
            probe_mm: probe_from_phantom * m,
        });
    }
    Ok(out)
}

/// The echoes of one frame, for objectives that use every wire (the in-plane error).
#[derive(Debug, Clone, PartialEq)]
pub struct FrameEchoes {
    /// Frame index.
    pub frame: usize,
    /// Per pattern, the echoes of wires 1-3 (pixels), or `None` where the pattern was not found.
    pub echoes: Vec<Option<[Point2<f64>; 3]>>,
    /// The frame's `probe_from_phantom`.
    pub probe_from_phantom: Isometry3<f64>,
}
