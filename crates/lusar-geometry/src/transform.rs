//! Rigid transforms named `a_from_b`, and their parameterisation as rotation vector + translation.
//!
//! # Conventions
//! A transform `camera_from_probe: Isometry3<f64>` maps probe coordinates to camera coordinates:
//! `p_camera = camera_from_probe * p_probe`. Names compose like fractions:
//! `camera_from_image = camera_from_probe * probe_from_image`. Translations are in millimetres.
//!
//! A pose is parameterised for optimisation as `[rx, ry, rz, tx, ty, tz]`: OpenCV's `rvec` (a rotation vector, see
//! [`crate::rotation`]) followed by `tvec`, so that `p_a = R(r) p_b + t` for `a_from_b`.
//!
//! Files store a transform as a row-major 4x4 homogeneous matrix ([`to_row_major`], [`from_row_major`]); nalgebra's
//! own serialisation is column-major and is never used for files.

use nalgebra::{
    Isometry3, Matrix3, Matrix3x6, Matrix4, Point3, Translation3, UnitQuaternion, Vector3, Vector6,
};

use crate::error::{GeometryError, Result};
use crate::rotation::{
    rotation_and_left_jacobian, rotation_from_matrix_checked, rotation_from_vector, skew,
    vector_from_rotation,
};

/// Tolerance on the bottom row `[0 0 0 1]` of a homogeneous matrix read from outside.
const HOMOGENEOUS_ROW_TOLERANCE: f64 = 1e-9;

/// The transform of pose parameters `[rvec, tvec]`.
pub fn isometry_from_params(params: &Vector6<f64>) -> Isometry3<f64> {
    let r = rotation_from_vector(&Vector3::new(params[0], params[1], params[2]));
    Isometry3::from_parts(
        Translation3::new(params[3], params[4], params[5]),
        UnitQuaternion::from_rotation_matrix(&r),
    )
}

/// The pose parameters `[rvec, tvec]` of a transform (rotation angle in `[0, π]`).
pub fn params_from_isometry(iso: &Isometry3<f64>) -> Vector6<f64> {
    let w = vector_from_rotation(&iso.rotation.to_rotation_matrix());
    let t = iso.translation.vector;
    Vector6::new(w.x, w.y, w.z, t.x, t.y, t.z)
}

/// The transform of an OpenCV-style `(rvec, tvec)` pair.
pub fn isometry_from_rvec_tvec(rvec: &Vector3<f64>, tvec: &Vector3<f64>) -> Isometry3<f64> {
    isometry_from_params(&Vector6::new(
        rvec.x, rvec.y, rvec.z, tvec.x, tvec.y, tvec.z,
    ))
}

/// The transform of a rotation matrix and translation, checking that `r` is a rotation
/// (see [`crate::rotation::rotation_from_matrix_checked`]).
pub fn isometry_from_rt(r: &Matrix3<f64>, t: &Vector3<f64>) -> Result<Isometry3<f64>> {
    let rot = rotation_from_matrix_checked(r)?;
    if t.iter().any(|x| !x.is_finite()) {
        return Err(GeometryError::NonFinite {
            what: "translation",
            index: 0,
        });
    }
    Ok(Isometry3::from_parts(
        Translation3::from(*t),
        UnitQuaternion::from_rotation_matrix(&rot),
    ))
}

/// `a_from_b * p` and its Jacobians with respect to the pose parameters `[rvec, tvec]` (3x6) and the point (3x3).
pub fn transform_point_with_jacobians(
    params: &Vector6<f64>,
    p: &Point3<f64>,
) -> (Point3<f64>, Matrix3x6<f64>, Matrix3<f64>) {
    let w = Vector3::new(params[0], params[1], params[2]);
    let (r, jl) = rotation_and_left_jacobian(&w);
    let rp = r * p.coords;
    let j_w = -skew(&rp) * jl;
    let q = rp + Vector3::new(params[3], params[4], params[5]);
    let mut j_pose = Matrix3x6::zeros();
    j_pose.fixed_view_mut::<3, 3>(0, 0).copy_from(&j_w);
    j_pose
        .fixed_view_mut::<3, 3>(0, 3)
        .copy_from(&Matrix3::identity());
    (Point3::from(q), j_pose, *r.matrix())
}

/// The transform as a row-major 4x4 homogeneous matrix, for files.
pub fn to_row_major(iso: &Isometry3<f64>) -> [[f64; 4]; 4] {
    let m = iso.to_homogeneous();
    let mut out = [[0.0; 4]; 4];
    for (r, row) in out.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = m[(r, c)];
        }
    }
    out
}

/// A transform from a row-major 4x4 homogeneous matrix, checking that it is rigid (rotation block orthonormal with
/// det +1 within [`crate::rotation::ROTATION_TOLERANCE`], bottom row `[0 0 0 1]`).
pub fn from_row_major(rows: &[[f64; 4]; 4]) -> Result<Isometry3<f64>> {
    let m = Matrix4::from_fn(|r, c| rows[r][c]);
    if m.iter().any(|x| !x.is_finite()) {
        return Err(GeometryError::NonFinite {
            what: "homogeneous matrix",
            index: 0,
        });
    }
    let bottom = [m[(3, 0)], m[(3, 1)], m[(3, 2)], m[(3, 3)] - 1.0];
    if bottom.iter().any(|x| x.abs() > HOMOGENEOUS_ROW_TOLERANCE) {
        return Err(GeometryError::InvalidArgument(format!(
            "bottom row of a rigid transform must be [0 0 0 1], got [{} {} {} {}]",
            m[(3, 0)],
            m[(3, 1)],
            m[(3, 2)],
            m[(3, 3)]
        )));
    }
    let r: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
    let t: Vector3<f64> = m.fixed_view::<3, 1>(0, 3).into_owned();
    isometry_from_rt(&r, &t)
}

/// Rotation angle (radians) and translation distance (mm) between two transforms with the same frames:
/// the size of `a⁻¹ b`.
pub fn difference(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    let d = a.inverse() * b;
    (
        d.rotation.angle(),
        (a.translation.vector - b.translation.vector).norm(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn params_round_trip_and_row_major() {
        let p = Vector6::new(0.2, -0.5, 1.4, 10.0, -3.0, 120.0);
        let iso = isometry_from_params(&p);
        assert_relative_eq!(params_from_isometry(&iso), p, epsilon = 1e-12);
        let rows = to_row_major(&iso);
        assert_relative_eq!(rows[0][3], 10.0);
        assert_relative_eq!(rows[2][3], 120.0);
        let back = from_row_major(&rows).unwrap();
        let (a, t) = difference(&iso, &back);
        assert!(a < 1e-12 && t < 1e-12);
    }

    #[test]
    fn rejects_non_rigid_matrices() {
        let mut rows = to_row_major(&Isometry3::identity());
        rows[0][0] = 2.0;
        assert!(from_row_major(&rows).is_err());
        let mut rows = to_row_major(&Isometry3::identity());
        rows[3][0] = 0.5;
        assert!(from_row_major(&rows).is_err());
        let mut rows = to_row_major(&Isometry3::identity());
        rows[1][3] = f64::NAN;
        assert!(from_row_major(&rows).is_err());
    }

    #[test]
    fn point_jacobians_match_finite_differences() {
        let params = Vector6::new(0.3, 0.1, -0.8, 5.0, 6.0, 7.0);
        let p = Point3::new(1.0, -2.0, 3.0);
        let (_, jp, jx) = transform_point_with_jacobians(&params, &p);
        let h = 1e-6;
        for c in 0..6 {
            let mut a = params;
            a[c] += h;
            let mut b = params;
            b[c] -= h;
            let d = (isometry_from_params(&a) * p - isometry_from_params(&b) * p) / (2.0 * h);
            assert_relative_eq!(jp.column(c).into_owned(), d, epsilon = 1e-7);
        }
        let iso = isometry_from_params(&params);
        assert_relative_eq!(
            jx,
            *iso.rotation.to_rotation_matrix().matrix(),
            epsilon = 1e-12
        );
    }
}
