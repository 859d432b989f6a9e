//! Writing a calibration as PLUS writes it: an `ImageToProbe` transform in a device set's `CoordinateDefinitions`.
//!
//! The result is a small but complete `PlusConfiguration` document:
//!
//! ```text
//! <PlusConfiguration version="2.1">
//!   <CoordinateDefinitions>
//!     <Transform From="Image" To="Probe" Matrix="m00 m01 m02 m03 m10 ... m33" Error="1.24" Date="..."/>
//!   </CoordinateDefinitions>
//! </PlusConfiguration>
//! ```
//!
//! `Matrix` is row-major and maps image pixels `(x, y, 0, 1)` to probe millimetres (the spacing is in its first two
//! columns), exactly as PLUS's fCal stores its result; PLUS and SlicerIGT users copy the element into their device
//! set. `Error` is the PRE3D mean (mm) PLUS reports. Numbers are written with Rust's shortest round-trip formatting,
//! so they read back to the same bits.

use super::UsCalibration;
use crate::homogeneous::HomogeneousMatrix;

/// The XML text of a `PlusConfiguration` holding the calibration as `ImageToProbe`.
pub fn image_to_probe_xml(
    calibration: &UsCalibration,
    error_mm: Option<f64>,
    date: Option<&str>,
) -> String {
    let m = calibration.image_to_probe();
    let rows: [[f64; 4]; 4] = std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]));
    let matrix = HomogeneousMatrix { rows };
    let mut attrs = format!("From=\"Image\" To=\"Probe\" Matrix=\"{matrix}\"");
    if let Some(e) = error_mm {
        attrs.push_str(&format!(" Error=\"{e}\""));
    }
    if let Some(d) = date {
        let escaped = d
            .replace('&', "&amp;")
            .replace('"', "&quot;")
            .replace('<', "&lt;");
        attrs.push_str(&format!(" Date=\"{escaped}\""));
    }
    format!(
        "<PlusConfiguration version=\"2.1\">\n  <CoordinateDefinitions>\n    <Transform {attrs} />\n  </CoordinateDefinitions>\n</PlusConfiguration>\n"
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::parse_device_set;
    use nalgebra::{Isometry3, Vector3};

    #[test]
    fn reads_back_through_the_device_set_parser() {
        let cal = UsCalibration {
            probe_from_image: Isometry3::new(
                Vector3::new(11.1551, 45.97, -7.36),
                Vector3::new(0.1, -1.5, 0.3),
            ),
            spacing_mm: [0.0782, 0.0736],
        };
        let xml = image_to_probe_xml(&cal, Some(1.24), Some("2026-12-12 \"x\""));
        let set = parse_device_set(&xml, std::path::Path::new("out.xml")).unwrap();
        let t = set.coordinates.get("Image", "Probe").unwrap();
        let m = cal.image_to_probe();
        for r in 0..4 {
            for c in 0..4 {
                assert_eq!(t.matrix.rows[r][c], m[(r, c)], "bit-exact round trip");
            }
        }
        assert_eq!(t.error, Some(1.24));
    }
}
