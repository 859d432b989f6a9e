//! Mapping an image point into the camera frame, with its covariance propagated to first order.
//!
//! # Mathematics
//! An image point `u = (x, y)` (pixels), with an elevation `z` (mm) off the image plane (0 for an estimate from one
//! frame; its variance stands for the elevation slab), is in the image frame at `p = (sx x, sy y, z)` (mm), and
//!
//! ```text
//! q = camera_from_probe · probe_from_image · p = R_c (R_i p + t_i) + t_c
//! ```
//!
//! with `camera_from_probe = (R(w_c), t_c)` from the tracker and `probe_from_image = (R(w_i), t_i)`, `sx`, `sy`
//! from the ultrasound calibration. The Jacobians, with `∂(R(w) v)/∂w = −[R(w) v]× J_l(w)` and
//! `lusar_geometry::transform::transform_point_with_jacobians`:
//!
//! ```text
//! ∂q/∂[w_c, t_c]     = [−[R_c r]× J_l(w_c),  I]              r = R_i p + t_i          (3x6)
//! ∂q/∂[w_i, t_i]     = R_c [−[R_i p]× J_l(w_i),  I]                                    (3x6)
//! ∂q/∂[sx, sy]       = R_c R_i [x e₁, y e₂]                                            (3x2)
//! ∂q/∂[x, y, z]      = R_c R_i [sx e₁, sy e₂, e₃]                                      (3x3)
//! ```
//!
//! and, the three sources being independent (tracking, calibration, segmentation),
//!
//! ```text
//! Σ_q = J_c Σ_c J_cᵀ + J_i Σ_i J_iᵀ + J_u Σ_u J_uᵀ
//! ```
//!
//! with `Σ_c` the 6x6 tracking covariance, `Σ_i` the 8x8 covariance of `[w_i, t_i, sx, sy]` (the layout of
//! [`crate::calibration::RefinedCalibration::covariance`]) and `Σ_u = diag(Σ_px, σ_z²)`. [`MappedPoint`] keeps the
//! three terms apart, so an error budget can name them.
//!
//! # Which perturbation the covariances describe
//! Both covariances are of the parameter vectors themselves, `[rvec, tvec]` as written to files: a sample of the
//! pose is `(R(w + δw), t + δt)`. This is lusar's convention throughout: `lusar_geometry::rotation` takes
//! derivatives "with respect to `w` itself (not a local perturbation)", `lusar_tracking::pose` reports "the 6x6
//! covariance in the pose parameters `[rx, ry, rz, tx, ty, tz]` of `camera_from_probe`" from solvers whose Jacobians
//! are those of `transform_point_with_jacobians`, and the ultrasound calibration's refinement uses the same
//! parameterisation. It is neither a left nor a right perturbation of the rotation, though to first order
//! `R(w + δ) = R(J_l(w) δ) R(w)`: a left perturbation by `J_l(w) δ`. The parameters are taken as
//! `lusar_geometry::transform::params_from_isometry` gives them (rotation angle in `[0, π]`), the chart the solvers
//! report their covariance in; a covariance from another chart of the same rotation (the angle beyond π) would have
//! to be converted first.

use lusar_geometry::transform::{params_from_isometry, transform_point_with_jacobians};
use nalgebra::{Isometry3, Matrix2, Matrix3, Matrix3x6, Matrix6, Point2, Point3, SMatrix, Vector3};

use crate::calibration::{RefinedCalibration, UsCalibration};
use crate::error::{Result, UltrasoundError};

/// Number of parameters of an ultrasound calibration's covariance: `[rvec, tvec, sx, sy]`.
pub const CALIBRATION_PARAMETERS: usize = 8;

/// A 3x8 Jacobian (point by calibration parameters).
pub(crate) type Matrix3x8 = SMatrix<f64, 3, CALIBRATION_PARAMETERS>;
/// An 8x8 covariance of `[rvec, tvec, sx, sy]`.
pub type Matrix8 = SMatrix<f64, CALIBRATION_PARAMETERS, CALIBRATION_PARAMETERS>;

/// A covariance is accepted as symmetric when `|C − Cᵀ|` is within this fraction of its largest diagonal entry
/// (it is then symmetrised): solvers' covariances are symmetric to rounding, a transposed or garbled matrix is not.
const SYMMETRY_TOLERANCE: f64 = 1e-6;

fn bad(message: String) -> UltrasoundError {
    UltrasoundError::PointTarget(message)
}

/// Checks that a square covariance is finite, symmetric (within [`SYMMETRY_TOLERANCE`]) and has a non-negative
/// diagonal, and returns it symmetrised.
fn checked_covariance<const N: usize>(
    what: &str,
    c: &SMatrix<f64, N, N>,
) -> Result<SMatrix<f64, N, N>> {
    if let Some(i) = c.iter().position(|v| !v.is_finite()) {
        return Err(bad(format!(
            "{what}: entry ({}, {}) is not finite",
            i % N,
            i / N
        )));
    }
    let scale = (0..N).map(|i| c[(i, i)]).fold(0.0, f64::max);
    if let Some(i) = (0..N).find(|&i| c[(i, i)] < 0.0) {
        return Err(bad(format!(
            "{what}: diagonal entry {i} is negative ({})",
            c[(i, i)]
        )));
    }
    let asym = (c - c.transpose()).abs().max();
    if asym > SYMMETRY_TOLERANCE * scale {
        return Err(bad(format!(
            "{what}: not symmetric (largest |C - Cᵀ| is {asym:e}, diagonal up to {scale:e})"
        )));
    }
    Ok((c + c.transpose()) * 0.5)
}

/// A tracked probe pose with its covariance.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackedPose {
    /// Probe coordinates to camera coordinates.
    pub camera_from_probe: Isometry3<f64>,
    /// 6x6 covariance of `[rvec, tvec]` of `camera_from_probe` (rad², mm²; see the module doc).
    pub covariance: Matrix6<f64>,
}

impl TrackedPose {
    /// A pose taken as exact (zero covariance), e.g. the truth of the virtual lab.
    pub fn exact(camera_from_probe: Isometry3<f64>) -> Self {
        Self {
            camera_from_probe,
            covariance: Matrix6::zeros(),
        }
    }
}

/// An ultrasound calibration with the covariance of `[rvec, tvec, sx, sy]`.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationWithCovariance {
    /// `probe_from_image` and the pixel spacing.
    pub calibration: UsCalibration,
    /// 8x8 covariance of `[rvec, tvec]` of `probe_from_image` and `[sx, sy]` (rad², mm², (mm/px)²).
    pub covariance: Matrix8,
}

impl CalibrationWithCovariance {
    /// A calibration taken as exact (zero covariance), e.g. the truth of the virtual lab.
    pub fn exact(calibration: UsCalibration) -> Self {
        Self {
            calibration,
            covariance: Matrix8::zeros(),
        }
    }

    /// A calibration with the 6x6 covariance of its pose and, optionally, the variances of the spacings (mm/px)²
    /// (uncorrelated with the pose; `None`: the spacing is known exactly, the paper's case).
    pub fn from_pose_covariance(
        calibration: UsCalibration,
        pose_covariance: &Matrix6<f64>,
        spacing_variance: Option<[f64; 2]>,
    ) -> Result<Self> {
        let pose = checked_covariance("calibration pose covariance", pose_covariance)?;
        let mut covariance = Matrix8::zeros();
        covariance.fixed_view_mut::<6, 6>(0, 0).copy_from(&pose);
        if let Some([vx, vy]) = spacing_variance {
            if !(vx.is_finite() && vx >= 0.0 && vy.is_finite() && vy >= 0.0) {
                return Err(bad(format!(
                    "spacing variances must be finite and >= 0, got [{vx}, {vy}]"
                )));
            }
            covariance[(6, 6)] = vx;
            covariance[(7, 7)] = vy;
        }
        Ok(Self {
            calibration,
            covariance,
        })
    }

    /// The calibration and full 8x8 covariance of a refinement ([`crate::calibration::refine`]).
    pub fn from_refined(refined: &RefinedCalibration) -> Result<Self> {
        let c = &refined.covariance;
        if c.nrows() != CALIBRATION_PARAMETERS || c.ncols() != CALIBRATION_PARAMETERS {
            return Err(bad(format!(
                "a refined calibration's covariance must be 8x8, got {}x{}",
                c.nrows(),
                c.ncols()
            )));
        }
        let covariance = Matrix8::from_fn(|r, k| c[(r, k)]);
        Ok(Self {
            calibration: refined.calibration.clone(),
            covariance: checked_covariance("calibration covariance", &covariance)?,
        })
    }
}

/// A point in the ultrasound image with its uncertainty.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImagePoint {
    /// Pixel position (column, row).
    pub px: Point2<f64>,
    /// Its covariance (px²).
    pub covariance_px: Matrix2<f64>,
    /// Standard deviation (mm) of the target's offset from the image plane (the elevation slab); the estimate
    /// itself lies in the plane (`z = 0`).
    pub elevation_sd_mm: f64,
}

/// The Jacobians of the mapped point (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct MapJacobians {
    /// With respect to `[rvec, tvec]` of `camera_from_probe`.
    pub(crate) pose: Matrix3x6<f64>,
    /// With respect to `[rvec, tvec, sx, sy]` of the calibration.
    pub(crate) calibration: Matrix3x8,
    /// With respect to the image point `[x (px), y (px), z (mm)]`.
    pub(crate) image: Matrix3<f64>,
}

/// `camera_from_probe · probe_from_image · (sx x, sy y, z)` and its Jacobians.
pub(crate) fn map_with_jacobians(
    px: &Point2<f64>,
    elevation_mm: f64,
    calibration: &UsCalibration,
    camera_from_probe: &Isometry3<f64>,
) -> (Point3<f64>, MapJacobians) {
    let [sx, sy] = calibration.spacing_mm;
    let p = Point3::new(sx * px.x, sy * px.y, elevation_mm);
    let params_i = params_from_isometry(&calibration.probe_from_image);
    let params_c = params_from_isometry(camera_from_probe);
    let (r, j_i, rot_i) = transform_point_with_jacobians(&params_i, &p);
    let (q, j_c, rot_c) = transform_point_with_jacobians(&params_c, &r);
    let rr = rot_c * rot_i;
    let mut j_cal = Matrix3x8::zeros();
    j_cal.fixed_view_mut::<3, 6>(0, 0).copy_from(&(rot_c * j_i));
    j_cal.set_column(6, &(rr.column(0) * px.x));
    j_cal.set_column(7, &(rr.column(1) * px.y));
    let j_image = Matrix3::from_columns(&[
        rr.column(0) * sx,
        rr.column(1) * sy,
        rr.column(2).into_owned(),
    ]);
    (
        q,
        MapJacobians {
            pose: j_c,
            calibration: j_cal,
            image: j_image,
        },
    )
}

/// An image point mapped into the camera frame, with its covariance and the share of each source.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MappedPoint {
    /// The point in the image frame (mm; z = 0).
    pub image_mm: Point3<f64>,
    /// The point in the probe frame (mm).
    pub probe_mm: Point3<f64>,
    /// The point in the camera frame (mm).
    pub camera_mm: Point3<f64>,
    /// Its 3x3 covariance (mm²): the sum of the three below.
    pub covariance: Matrix3<f64>,
    /// The tracking's share.
    pub covariance_from_pose: Matrix3<f64>,
    /// The ultrasound calibration's share.
    pub covariance_from_calibration: Matrix3<f64>,
    /// The image point's share (segmentation and elevation).
    pub covariance_from_image: Matrix3<f64>,
}

impl MappedPoint {
    /// Standard deviations (mm) of the camera-frame point along the camera's x, y and z.
    pub fn std_devs(&self) -> Vector3<f64> {
        Vector3::from_fn(|i, _| self.covariance[(i, i)].max(0.0).sqrt())
    }
}

/// Maps an image point through `probe_from_image` and `camera_from_probe`, propagating the three covariances (see
/// the module doc). An error when an input is not finite or a covariance is not a covariance.
pub fn map_point(
    point: &ImagePoint,
    calibration: &CalibrationWithCovariance,
    pose: &TrackedPose,
) -> Result<MappedPoint> {
    if !point.px.coords.iter().all(|v| v.is_finite()) {
        return Err(bad(format!("image point {:?} is not finite", point.px)));
    }
    let e = point.elevation_sd_mm;
    if !(e.is_finite() && e >= 0.0) {
        return Err(bad(format!(
            "elevation_sd_mm must be finite and >= 0, got {e}"
        )));
    }
    let cal = &calibration.calibration;
    if !cal.spacing_mm.iter().all(|s| s.is_finite() && *s > 0.0) {
        return Err(bad(format!(
            "calibration spacing must be finite and positive, got {:?}",
            cal.spacing_mm
        )));
    }
    let cov_px = checked_covariance("pixel covariance", &point.covariance_px)?;
    let cov_pose = checked_covariance("pose covariance", &pose.covariance)?;
    let cov_cal = checked_covariance("calibration covariance", &calibration.covariance)?;
    let (camera_mm, j) = map_with_jacobians(&point.px, 0.0, cal, &pose.camera_from_probe);
    let mut cov_u = Matrix3::zeros();
    cov_u.fixed_view_mut::<2, 2>(0, 0).copy_from(&cov_px);
    cov_u[(2, 2)] = e * e;
    let covariance_from_pose = j.pose * cov_pose * j.pose.transpose();
    let covariance_from_calibration = j.calibration * cov_cal * j.calibration.transpose();
    let covariance_from_image = j.image * cov_u * j.image.transpose();
    let covariance = covariance_from_pose + covariance_from_calibration + covariance_from_image;
    let image_mm = Point3::new(
        cal.spacing_mm[0] * point.px.x,
        cal.spacing_mm[1] * point.px.y,
        0.0,
    );
    Ok(MappedPoint {
        image_mm,
        probe_mm: cal.probe_from_image * image_mm,
        camera_mm,
        covariance: (covariance + covariance.transpose()) * 0.5,
        covariance_from_pose,
        covariance_from_calibration,
        covariance_from_image,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use lusar_geometry::transform::isometry_from_params;
    use nalgebra::Vector6;

    fn calibration() -> UsCalibration {
        UsCalibration {
            probe_from_image: isometry_from_params(&Vector6::new(
                1.62, -0.03, 0.05, -13.7, 0.4, 0.45,
            )),
            spacing_mm: [0.1, 0.098],
        }
    }

    fn pose() -> Isometry3<f64> {
        isometry_from_params(&Vector6::new(0.4, 2.6, -0.3, 12.0, -8.0, 104.0))
    }

    /// The analytic Jacobians agree with central differences of the same map.
    #[test]
    fn jacobians_match_central_differences() {
        let (cal, cp) = (calibration(), pose());
        let (px, z) = (Point2::new(143.2, 96.7), 0.3);
        let (q, j) = map_with_jacobians(&px, z, &cal, &cp);
        // The map agrees with the composed transforms.
        let direct = cp * cal.probe_from_image * Point3::new(0.1 * px.x, 0.098 * px.y, z);
        assert!((q - direct).norm() < 1e-10, "{q} vs {direct}");
        let map = |pc: &Vector6<f64>, pi: &Vector6<f64>, s: [f64; 2], u: [f64; 3]| {
            let c = UsCalibration {
                probe_from_image: isometry_from_params(pi),
                spacing_mm: s,
            };
            map_with_jacobians(
                &Point2::new(u[0], u[1]),
                u[2],
                &c,
                &isometry_from_params(pc),
            )
            .0
        };
        let (pc, pi) = (
            params_from_isometry(&cp),
            params_from_isometry(&cal.probe_from_image),
        );
        let (s, u) = (cal.spacing_mm, [px.x, px.y, z]);
        let h = 1e-6;
        let mut worst: f64 = 0.0;
        let mut compare =
            |analytic: Vector3<f64>, plus: Point3<f64>, minus: Point3<f64>, step: f64| {
                let numeric = (plus - minus) / (2.0 * step);
                let err = (analytic - numeric).norm() / analytic.norm().max(1.0);
                worst = worst.max(err);
            };
        for k in 0..6 {
            let (mut a, mut b) = (pc, pc);
            a[k] += h;
            b[k] -= h;
            compare(
                j.pose.column(k).into(),
                map(&a, &pi, s, u),
                map(&b, &pi, s, u),
                h,
            );
            let (mut a, mut b) = (pi, pi);
            a[k] += h;
            b[k] -= h;
            compare(
                j.calibration.column(k).into(),
                map(&pc, &a, s, u),
                map(&pc, &b, s, u),
                h,
            );
        }
        for k in 0..2 {
            let (mut a, mut b) = (s, s);
            a[k] += h;
            b[k] -= h;
            compare(
                j.calibration.column(6 + k).into(),
                map(&pc, &pi, a, u),
                map(&pc, &pi, b, u),
                h,
            );
        }
        for k in 0..3 {
            let (mut a, mut b) = (u, u);
            a[k] += h;
            b[k] -= h;
            compare(
                j.image.column(k).into(),
                map(&pc, &pi, s, a),
                map(&pc, &pi, s, b),
                h,
            );
        }
        assert!(worst < 1e-6, "largest relative Jacobian error {worst:e}");
    }

    #[test]
    fn bad_covariances_are_refused() {
        let cal = CalibrationWithCovariance::exact(calibration());
        let pose = TrackedPose::exact(pose());
        let point = ImagePoint {
            px: Point2::new(10.0, 20.0),
            covariance_px: Matrix2::identity(),
            elevation_sd_mm: 0.0,
        };
        assert!(map_point(&point, &cal, &pose).is_ok());
        let mut p = point;
        p.covariance_px[(0, 1)] = 0.5; // not symmetric
        let e = map_point(&p, &cal, &pose).unwrap_err();
        assert!(e.to_string().contains("pixel covariance"), "{e}");
        let mut q = pose.clone();
        q.covariance[(2, 2)] = -1.0;
        let e = map_point(&point, &cal, &q).unwrap_err();
        assert!(e.to_string().contains("negative"), "{e}");
        let mut p = point;
        p.px.x = f64::NAN;
        assert!(map_point(&p, &cal, &pose).is_err());
        let mut c = cal.clone();
        c.calibration.spacing_mm[1] = 0.0;
        assert!(map_point(&point, &c, &pose).is_err());
    }
}
