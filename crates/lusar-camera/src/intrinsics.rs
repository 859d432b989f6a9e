//! The camera model: image size, pinhole intrinsics with skew, and Brown-Conrady distortion.
//!
//! # Parameters
//! The model has ten parameters, in the Bouguet / OpenCV order used by calibration:
//!
//! ```text
//! [fx, fy, cx, cy, skew, k1, k2, p1, p2, k3]
//! ```
//!
//! and maps distorted normalised coordinates `(xd, yd)` (see [`crate::distortion`]) to pixels by
//!
//! ```text
//! u = fx · xd + skew · yd + cx          K = | fx  skew  cx |
//! v =           fy · yd + cy                |  0   fy   cy |
//!                                           |  0    0    1 |
//! ```
//!
//! **Skew convention.** `skew` is the element `K[0][1]` in pixels, as in OpenCV's camera matrix. Bouguet's toolbox
//! stores the dimensionless `alpha_c = skew / fx` instead ([`CameraModel::alpha_c`]). Pixel `(0, 0)` is the centre of
//! the top-left pixel, x to the right, y down; the camera looks along +z.
//!
//! # Validity
//! A [`CameraModel`] is valid by construction: every parameter finite, `fx > 0`, `fy > 0`, width and height > 0. Its
//! fields are private so that this cannot be broken afterwards; build a changed model with
//! [`CameraModel::from_params`].

use nalgebra::{Matrix3, SVector};

use crate::distortion::Distortion;
use crate::error::{CameraError, Result};

/// Number of intrinsic parameters of the model.
pub const NUM_INTRINSICS: usize = 10;

/// The intrinsic parameter vector `[fx, fy, cx, cy, skew, k1, k2, p1, p2, k3]`.
pub type IntrinsicParams = SVector<f64, NUM_INTRINSICS>;

/// Names of the intrinsic parameters, in vector order (for error messages and reports).
pub const INTRINSIC_NAMES: [&str; NUM_INTRINSICS] =
    ["fx", "fy", "cx", "cy", "skew", "k1", "k2", "p1", "p2", "k3"];

/// A camera: image size, pinhole intrinsics (with skew) and 5-term Brown-Conrady distortion.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraModel {
    width: u32,
    height: u32,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    skew: f64,
    distortion: Distortion,
    /// Cached [`Distortion::radial_limit_sq`].
    radial_limit_sq: f64,
}

impl CameraModel {
    /// A camera from its image size, pinhole intrinsics and distortion, validated (see the module documentation).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        width: u32,
        height: u32,
        fx: f64,
        fy: f64,
        cx: f64,
        cy: f64,
        skew: f64,
        distortion: Distortion,
    ) -> Result<Self> {
        if width == 0 || height == 0 {
            return Err(CameraError::InvalidImageSize { width, height });
        }
        let d = distortion.to_array();
        let values = [fx, fy, cx, cy, skew, d[0], d[1], d[2], d[3], d[4]];
        for (name, value) in INTRINSIC_NAMES.iter().zip(values) {
            if !value.is_finite() {
                return Err(CameraError::InvalidParameter {
                    name,
                    value,
                    reason: "must be finite",
                });
            }
        }
        for (name, value) in [("fx", fx), ("fy", fy)] {
            if value <= 0.0 {
                return Err(CameraError::InvalidParameter {
                    name,
                    value,
                    reason: "focal length must be positive",
                });
            }
        }
        Ok(CameraModel {
            width,
            height,
            fx,
            fy,
            cx,
            cy,
            skew,
            distortion,
            radial_limit_sq: distortion.radial_limit_sq(),
        })
    }

    /// A distortion-free camera without skew.
    pub fn pinhole(width: u32, height: u32, fx: f64, fy: f64, cx: f64, cy: f64) -> Result<Self> {
        Self::new(width, height, fx, fy, cx, cy, 0.0, Distortion::NONE)
    }

    /// A camera from the parameter vector `[fx, fy, cx, cy, skew, k1, k2, p1, p2, k3]`.
    pub fn from_params(width: u32, height: u32, params: &IntrinsicParams) -> Result<Self> {
        let p = params;
        Self::new(
            width,
            height,
            p[0],
            p[1],
            p[2],
            p[3],
            p[4],
            Distortion {
                k1: p[5],
                k2: p[6],
                p1: p[7],
                p2: p[8],
                k3: p[9],
            },
        )
    }

    /// A camera from an OpenCV camera matrix `K` (row-major meaning: `K[(0, 1)]` is the skew) and distortion.
    ///
    /// `K` must have the form `[[fx, s, cx], [0, fy, cy], [0, 0, 1]]` exactly in its last row and below-diagonal
    /// elements (files write these as exact zeros and one).
    pub fn from_k(
        width: u32,
        height: u32,
        k: &Matrix3<f64>,
        distortion: Distortion,
    ) -> Result<Self> {
        if k[(1, 0)] != 0.0 || k[(2, 0)] != 0.0 || k[(2, 1)] != 0.0 || k[(2, 2)] != 1.0 {
            return Err(CameraError::InvalidMatrix {
                what: "camera matrix K",
                reason: format!(
                    "must be upper triangular with K[2][2] = 1, got rows 2-3 [{}, {}, {}], [{}, {}, {}]",
                    k[(1, 0)],
                    k[(1, 1)],
                    k[(1, 2)],
                    k[(2, 0)],
                    k[(2, 1)],
                    k[(2, 2)]
                ),
            });
        }
        Self::new(
            width,
            height,
            k[(0, 0)],
            k[(1, 1)],
            k[(0, 2)],
            k[(1, 2)],
            k[(0, 1)],
            distortion,
        )
    }

    /// The parameter vector `[fx, fy, cx, cy, skew, k1, k2, p1, p2, k3]`.
    pub fn to_params(&self) -> IntrinsicParams {
        let d = &self.distortion;
        IntrinsicParams::from_column_slice(&[
            self.fx, self.fy, self.cx, self.cy, self.skew, d.k1, d.k2, d.p1, d.p2, d.k3,
        ])
    }

    /// The camera matrix `K = [[fx, skew, cx], [0, fy, cy], [0, 0, 1]]`.
    pub fn k_matrix(&self) -> Matrix3<f64> {
        Matrix3::new(
            self.fx, self.skew, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0,
        )
    }

    /// `K⁻¹` in closed form (K is upper triangular with positive diagonal, so it always exists).
    pub fn k_inverse(&self) -> Matrix3<f64> {
        let (fx, fy, s, cx, cy) = (self.fx, self.fy, self.skew, self.cx, self.cy);
        Matrix3::new(
            1.0 / fx,
            -s / (fx * fy),
            (s * cy - cx * fy) / (fx * fy),
            0.0,
            1.0 / fy,
            -cy / fy,
            0.0,
            0.0,
            1.0,
        )
    }

    /// The same camera without distortion (the pinhole camera of its undistorted image).
    pub fn without_distortion(&self) -> CameraModel {
        CameraModel {
            distortion: Distortion::NONE,
            radial_limit_sq: f64::INFINITY,
            ..self.clone()
        }
    }

    /// Image width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }
    /// Image height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }
    /// Focal length in x (pixels).
    pub fn fx(&self) -> f64 {
        self.fx
    }
    /// Focal length in y (pixels).
    pub fn fy(&self) -> f64 {
        self.fy
    }
    /// Principal point x (pixels).
    pub fn cx(&self) -> f64 {
        self.cx
    }
    /// Principal point y (pixels).
    pub fn cy(&self) -> f64 {
        self.cy
    }
    /// Skew, the element `K[0][1]` in pixels (OpenCV's convention).
    pub fn skew(&self) -> f64 {
        self.skew
    }
    /// Bouguet's dimensionless skew coefficient `alpha_c = skew / fx`.
    pub fn alpha_c(&self) -> f64 {
        self.skew / self.fx
    }
    /// The distortion coefficients.
    pub fn distortion(&self) -> &Distortion {
        &self.distortion
    }
    /// The squared normalised radius beyond which the radial distortion folds back (`f64::INFINITY` if it never
    /// does); see [`crate::distortion`]. Projection refuses points beyond it and undistortion never returns one.
    pub fn radial_limit_sq(&self) -> f64 {
        self.radial_limit_sq
    }

    /// Whether a pixel lies inside the image, whose pixels' centres run from `0` to `width - 1` (so the image area is
    /// `[-0.5, width - 0.5] x [-0.5, height - 0.5]`).
    pub fn contains_pixel(&self, u: f64, v: f64) -> bool {
        u >= -0.5
            && v >= -0.5
            && u <= f64::from(self.width) - 0.5
            && v <= f64::from(self.height) - 0.5
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn example() -> CameraModel {
        CameraModel::new(
            640,
            480,
            532.8,
            532.9,
            342.5,
            233.9,
            0.7,
            Distortion::from_array([-0.28, 0.03, 1e-3, -1e-4, 0.15]),
        )
        .unwrap()
    }

    #[test]
    fn params_round_trip_and_k() {
        let c = example();
        let p = c.to_params();
        assert_eq!(p[4], 0.7);
        assert_eq!(p[9], 0.15);
        let back = CameraModel::from_params(640, 480, &p).unwrap();
        assert_eq!(back, c);
        let k = c.k_matrix();
        assert_eq!(k[(0, 1)], 0.7);
        assert_relative_eq!(k * c.k_inverse(), Matrix3::identity(), epsilon = 1e-15);
        assert_eq!(
            CameraModel::from_k(640, 480, &k, *c.distortion()).unwrap(),
            c
        );
        assert_relative_eq!(c.alpha_c(), 0.7 / 532.8);
    }

    #[test]
    fn rejects_bad_parameters() {
        let d = Distortion::NONE;
        assert!(matches!(
            CameraModel::new(640, 480, 0.0, 500.0, 320.0, 240.0, 0.0, d),
            Err(CameraError::InvalidParameter { name: "fx", .. })
        ));
        assert!(matches!(
            CameraModel::new(640, 480, 500.0, -1.0, 320.0, 240.0, 0.0, d),
            Err(CameraError::InvalidParameter { name: "fy", .. })
        ));
        assert!(matches!(
            CameraModel::new(640, 480, f64::NAN, 500.0, 320.0, 240.0, 0.0, d),
            Err(CameraError::InvalidParameter { name: "fx", .. })
        ));
        assert!(matches!(
            CameraModel::new(640, 480, 500.0, 500.0, f64::INFINITY, 240.0, 0.0, d),
            Err(CameraError::InvalidParameter { name: "cx", .. })
        ));
        let nan_k2 = Distortion { k2: f64::NAN, ..d };
        assert!(matches!(
            CameraModel::new(640, 480, 500.0, 500.0, 320.0, 240.0, 0.0, nan_k2),
            Err(CameraError::InvalidParameter { name: "k2", .. })
        ));
        assert!(matches!(
            CameraModel::pinhole(0, 480, 500.0, 500.0, 320.0, 240.0),
            Err(CameraError::InvalidImageSize {
                width: 0,
                height: 480
            })
        ));
        assert!(matches!(
            CameraModel::pinhole(640, 0, 500.0, 500.0, 320.0, 240.0),
            Err(CameraError::InvalidImageSize { .. })
        ));
        let mut k = example().k_matrix();
        k[(2, 2)] = 2.0;
        assert!(matches!(
            CameraModel::from_k(640, 480, &k, d),
            Err(CameraError::InvalidMatrix { .. })
        ));
    }
}
