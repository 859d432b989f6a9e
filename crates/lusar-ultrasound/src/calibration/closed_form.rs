//! Closed-form calibration solves (see the module documentation of [`super`]).

use lusar_geometry::registration::register_rigid;
use lusar_geometry::rotation::nearest_rotation;
use nalgebra::{Isometry3, Matrix3, Matrix3x2, Point3, Translation3, UnitQuaternion};

use super::{UsCalibration, WirePoint};
use crate::error::{Result, UltrasoundError};

/// Fewest correspondences for any solve: three non-collinear image points fix a plane's pose; the affine fit has
/// 9 unknowns from 3 equations per point.
pub(crate) const MIN_POINTS: usize = 3;

fn check_points(points: &[WirePoint]) -> Result<()> {
    if points.len() < MIN_POINTS {
        return Err(UltrasoundError::Calibration(format!(
            "{} wire points; at least {MIN_POINTS} are needed",
            points.len()
        )));
    }
    Ok(())
}

/// The paper's calibration: rigid registration of `(sx x, sy y, 0)` onto the probe-frame points, spacing given.
pub fn solve_known_spacing(points: &[WirePoint], spacing_mm: [f64; 2]) -> Result<UsCalibration> {
    check_points(points)?;
    if !spacing_mm.iter().all(|s| s.is_finite() && *s > 0.0) {
        return Err(UltrasoundError::Calibration(format!(
            "pixel spacing must be positive, got {spacing_mm:?}"
        )));
    }
    let image: Vec<Point3<f64>> = points
        .iter()
        .map(|p| {
            Point3::new(
                p.image_px.x * spacing_mm[0],
                p.image_px.y * spacing_mm[1],
                0.0,
            )
        })
        .collect();
    let probe: Vec<Point3<f64>> = points.iter().map(|p| p.probe_mm).collect();
    let reg = register_rigid(&image, &probe)?;
    Ok(UsCalibration {
        probe_from_image: reg.a_from_b,
        spacing_mm,
    })
}

/// Spacing unknown: affine least squares, then the nearest rigid transform and spacing (a starting point for
/// `refine`).
pub fn solve_closed_form(points: &[WirePoint]) -> Result<UsCalibration> {
    check_points(points)?;
    // Normal equations of q = M (x, y, 1) with centred, scaled coordinates for conditioning.
    let n = points.len() as f64;
    let (mut mx, mut my) = (0.0, 0.0);
    for p in points {
        mx += p.image_px.x;
        my += p.image_px.y;
    }
    mx /= n;
    my /= n;
    let mut ata = Matrix3::zeros();
    let mut atq = Matrix3::zeros(); // columns: x, y, z of q
    for p in points {
        let a = nalgebra::Vector3::new(p.image_px.x - mx, p.image_px.y - my, 1.0);
        ata += a * a.transpose();
        atq += a * p.probe_mm.coords.transpose();
    }
    let chol = ata.cholesky().ok_or_else(|| {
        UltrasoundError::Calibration(
            "the wire echoes are collinear in the image: the image plane is not determined".into(),
        )
    })?;
    let coef = chol.solve(&atq); // rows: coefficient of (x - mx), (y - my), 1; columns: q components
    let c1 = coef.row(0).transpose();
    let c2 = coef.row(1).transpose();
    let c0 = coef.row(2).transpose();
    let (sx, sy) = (c1.norm(), c2.norm());
    if !(sx > 0.0 && sy > 0.0 && sx.is_finite() && sy.is_finite()) {
        return Err(UltrasoundError::Calibration(format!(
            "degenerate affine fit (scales {sx}, {sy})"
        )));
    }
    // Orthonormal polar factor of [c1/sx, c2/sy], completed to a rotation by the cross product.
    let m32 = Matrix3x2::from_columns(&[c1 / sx, c2 / sy]);
    let svd = m32.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Err(UltrasoundError::Calibration(
            "SVD of the affine fit failed".into(),
        ));
    };
    let q2 = u * v_t;
    let (e1, e2) = (q2.column(0).into_owned(), q2.column(1).into_owned());
    let r = nearest_rotation(&Matrix3::from_columns(&[e1, e2, e1.cross(&e2)]));
    // t: the image origin maps to c0 - (c1 mx + c2 my)
    let t = c0 - c1 * mx - c2 * my;
    Ok(UsCalibration {
        probe_from_image: Isometry3::from_parts(
            Translation3::from(t),
            UnitQuaternion::from_rotation_matrix(&r),
        ),
        spacing_mm: [sx, sy],
    })
}
