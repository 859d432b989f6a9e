//! Ultrasound calibration: `probe_from_image` from N-wire observations.
//!
//! # The problem
//! Each segmented frame gives, for each N pattern, the echo `p2` (pixels) of the diagonal wire and, through
//! [`crate::nwire`], the same point `m` in phantom coordinates; the frame's poses carry it into the probe frame:
//! `q = probe_from_phantom · m`. The calibration is the map from image pixels to probe millimetres,
//!
//! ```text
//! q ≈ probe_from_image · S · (x, y, 0)ᵀ,     S = diag(sx, sy, 1)
//! ```
//!
//! with `probe_from_image` rigid and `sx`, `sy` the pixel spacing (mm/pixel). PLUS writes the product as one matrix,
//! `ImageToProbe`, whose first two columns carry the spacing ([`UsCalibration::image_to_probe`]).
//!
//! # Solvers
//! - [`solve_known_spacing`]: the paper's method. With the spacing known, `(sx x, sy y, 0)` and `q` are corresponding
//!   points and `probe_from_image` is their rigid registration (Arun / Umeyama, [`lusar_geometry::registration`]).
//! - [`solve_closed_form`]: spacing unknown. The linear least-squares fit `q ≈ [c1 c2 t] (x, y, 1)ᵀ` (an affine map
//!   of the plane) gives `sx = |c1|`, `sy = |c2|` and the rotation as the orthonormal polar factor of
//!   `[c1/sx, c2/sy]`.
//! - [`refine`]: Levenberg-Marquardt on the PRE3D of every point, with the spacing known, isotropic or
//!   anisotropic ([`ScaleModel`]), an optional robust loss, and the covariance of the result;
//!   [`refine_in_plane`] minimises instead the in-plane error (pixels) of all three echoes of every N.
//!
//! # Metrics
//! [`reprojection_errors_3d`] is PLUS's PRE3D: `|image_to_probe · (x, y, 0, 1) - q|` per point (mm);
//! [`lusar_geometry::stats`] summarises them. PLUS reports the mean of the lowest 95 % ([`trimmed_mean`]).
//! [`in_plane_errors`] gives each echo's offset from where its wire crosses the image (pixels);
//! [`reproducibility`] the spread of the image corners mapped through calibrations of disjoint subsets;
//! [`solve_with_rejection`] removes gross outliers (mislabelled echoes) by iterative k-sigma rejection.
//!
//! # Record
//! [`record`]: the calibration with its covariance, metrics and frames as a file (`write_us_calibration`,
//! `read_us_calibration`), what `lusar calibrate ultrasound -o` writes.

mod closed_form;
mod in_plane;
mod in_plane_refine;
pub mod joint;
mod metrics;
mod outliers;
mod plus_output;
mod points;
pub mod record;
mod refine;
mod reproducibility;
pub mod segmentation_record;

pub use closed_form::{solve_closed_form, solve_known_spacing};
pub use in_plane::{InPlaneError, in_plane_errors};
pub use in_plane_refine::{check_in_plane_jacobians, refine_in_plane};
pub use joint::{
    JointCalibration, JointFrame, JointInput, JointOptions, NoiseClass, RigPrior, StereoPixel,
    calibrate_jointly,
};
pub use metrics::{reprojection_errors_3d, trimmed_mean};
pub use outliers::{DEFAULT_REJECTION_K, RobustCalibration, solve_with_rejection};
pub use plus_output::image_to_probe_xml;
pub use points::{FrameEchoes, WirePoint, wire_points};
pub use record::{
    CalibrationSources, ErrorRecord, FramesRecord, UsCalibrationRecord, WireErrorRecord,
    read_us_calibration, write_us_calibration,
};
pub use refine::{RefinedCalibration, ScaleModel, assess, check_refinement_jacobians, refine};
pub use reproducibility::{Reproducibility, reproducibility};

use nalgebra::{Isometry3, Matrix4, Point2, Point3};

/// An ultrasound calibration: the rigid `probe_from_image` and the pixel spacing.
#[derive(Debug, Clone, PartialEq)]
pub struct UsCalibration {
    /// Maps image-plane millimetres `(sx x, sy y, 0)` to probe coordinates.
    pub probe_from_image: Isometry3<f64>,
    /// Pixel spacing `[sx, sy]` (mm per pixel along x = columns and y = rows).
    pub spacing_mm: [f64; 2],
}

impl UsCalibration {
    /// PLUS's `ImageToProbe`: the 4x4 matrix mapping pixels `(x, y, 0, 1)` to probe millimetres. As PLUS writes it,
    /// the third column carries the mean of the two spacings (a voxel depth for 3D viewers such as 3D Slicer; it
    /// does not move any pixel, whose z is 0). Checked on PLUS's fCal result: its third column's norm, 0.075919, is
    /// the mean of its first two, 0.078236 and 0.073602.
    pub fn image_to_probe(&self) -> Matrix4<f64> {
        let mut m = self.probe_from_image.to_homogeneous();
        let [sx, sy] = self.spacing_mm;
        for r in 0..3 {
            m[(r, 0)] *= sx;
            m[(r, 1)] *= sy;
            m[(r, 2)] *= 0.5 * (sx + sy);
        }
        m
    }

    /// The probe-frame position (mm) of an image pixel.
    pub fn map_pixel(&self, pixel: &Point2<f64>) -> Point3<f64> {
        self.probe_from_image
            * Point3::new(
                pixel.x * self.spacing_mm[0],
                pixel.y * self.spacing_mm[1],
                0.0,
            )
    }
}
