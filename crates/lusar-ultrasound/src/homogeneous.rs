//! A 4x4 homogeneous matrix exactly as PLUS files store it: 16 numbers, row-major.
//!
//! PLUS matrices are not always rigid: `ImageToProbe` maps pixels to millimetres, so its columns carry the pixel
//! spacing (about 0.078 mm/pixel in the fCal data). [`HomogeneousMatrix`] therefore keeps the numbers as read and
//! offers a checked conversion to a rigid `Isometry3` ([`HomogeneousMatrix::to_isometry`]) for tracker transforms.
//!
//! PLUS writes 6 significant digits, so the rotation block of a tracker transform is orthonormal only to about
//! 1.5e-6 (measured on the fCal sequences), which is looser than `lusar-geometry`'s
//! [`ROTATION_TOLERANCE`](lusar_geometry::rotation::ROTATION_TOLERANCE) of 1e-6 for files written by lusar.
//! The conversion accepts up to [`PLUS_ROTATION_TOLERANCE`] and then projects onto the nearest rotation.

use std::fmt;

use lusar_geometry::GeometryError;
use lusar_geometry::transform::{from_row_major, to_row_major};
use nalgebra::{Isometry3, Matrix3, Matrix4};

/// Tolerance on `|RᵀR - I|` (largest element) and `|det R - 1|` when a PLUS matrix is accepted as a rotation.
/// Six significant digits round each element by up to 5e-7 relative, which leaves orthonormality errors of a few
/// 1e-6 (1.45e-6 worst in the fCal sequences); 1e-4 keeps a wide margin while still rejecting any scaled matrix
/// (`ImageToProbe` at 0.078 mm/pixel is off by ~0.99).
pub const PLUS_ROTATION_TOLERANCE: f64 = 1e-4;

/// Tolerance on the bottom row `[0 0 0 1]` of a matrix read from a PLUS file (PLUS writes exact 0 and 1).
pub const BOTTOM_ROW_TOLERANCE: f64 = 1e-9;

/// A 4x4 homogeneous matrix, row-major (`rows[r][c]`), as read from or written to a PLUS file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HomogeneousMatrix {
    /// The rows; `rows[0][3]`, `rows[1][3]`, `rows[2][3]` are the translation (mm).
    pub rows: [[f64; 4]; 4],
}

impl HomogeneousMatrix {
    /// The identity.
    pub const IDENTITY: Self = Self {
        rows: [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ],
    };

    /// Parses 16 whitespace-separated finite numbers, row-major. The error says what is wrong (count, which
    /// number is not a number or not finite), for the caller to wrap with file, line and frame.
    pub fn parse(text: &str) -> std::result::Result<Self, String> {
        let mut rows = [[0.0; 4]; 4];
        let mut count = 0usize;
        for token in text.split_whitespace() {
            if count >= 16 {
                return Err(format!(
                    "expected 16 numbers, got {}",
                    text.split_whitespace().count()
                ));
            }
            let value: f64 = token
                .parse()
                .map_err(|_| format!("number {} (`{token}`) is not a number", count + 1))?;
            if !value.is_finite() {
                return Err(format!("number {} (`{token}`) is not finite", count + 1));
            }
            rows[count / 4][count % 4] = value;
            count += 1;
        }
        if count != 16 {
            return Err(format!("expected 16 numbers, got {count}"));
        }
        Ok(Self { rows })
    }

    /// The matrix as nalgebra's `Matrix4`.
    pub fn to_matrix4(&self) -> Matrix4<f64> {
        Matrix4::from_fn(|r, c| self.rows[r][c])
    }

    /// The matrix of a rigid transform.
    pub fn from_isometry(iso: &Isometry3<f64>) -> Self {
        Self {
            rows: to_row_major(iso),
        }
    }

    /// Whether every element is finite.
    pub fn is_finite(&self) -> bool {
        self.rows.iter().flatten().all(|v| v.is_finite())
    }

    /// The rigid transform this matrix holds, checking the bottom row (within [`BOTTOM_ROW_TOLERANCE`]) and that
    /// the rotation block is orthonormal with determinant +1 within [`PLUS_ROTATION_TOLERANCE`]; the rotation is
    /// then replaced by the nearest exact rotation (SVD), and the result built with `lusar-geometry`'s
    /// [`from_row_major`]. A PLUS `AToB` matrix gives lusar's `b_from_a`.
    pub fn to_isometry(&self) -> std::result::Result<Isometry3<f64>, GeometryError> {
        if !self.is_finite() {
            return Err(GeometryError::NonFinite {
                what: "homogeneous matrix",
                index: 0,
            });
        }
        let m = self.to_matrix4();
        let r: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
        let orth = (r.transpose() * r - Matrix3::identity()).amax();
        let det = r.determinant();
        if orth > PLUS_ROTATION_TOLERANCE || (det - 1.0).abs() > PLUS_ROTATION_TOLERANCE {
            return Err(GeometryError::NotARotation(format!(
                "|RᵀR - I| = {orth:.3e}, det R = {det:.6} (tolerance {PLUS_ROTATION_TOLERANCE:e}); \
                 a scaled matrix such as ImageToProbe is not rigid"
            )));
        }
        let svd = r.svd(true, true);
        let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
            return Err(GeometryError::Numerical(
                "SVD of the rotation block failed".to_string(),
            ));
        };
        let exact = u * v_t;
        let mut rows = self.rows;
        for (i, row) in rows.iter_mut().take(3).enumerate() {
            for (j, v) in row.iter_mut().take(3).enumerate() {
                *v = exact[(i, j)];
            }
        }
        let bottom = rows[3];
        if (bottom[0].abs().max(bottom[1].abs()).max(bottom[2].abs())) > BOTTOM_ROW_TOLERANCE
            || (bottom[3] - 1.0).abs() > BOTTOM_ROW_TOLERANCE
        {
            return Err(GeometryError::InvalidArgument(format!(
                "bottom row must be [0 0 0 1], got {bottom:?}"
            )));
        }
        rows[3] = [0.0, 0.0, 0.0, 1.0];
        from_row_major(&rows)
    }
}

impl Default for HomogeneousMatrix {
    fn default() -> Self {
        Self::IDENTITY
    }
}

/// Writes the 16 numbers row-major, separated by single spaces, each in Rust's shortest form that reads back to
/// the same `f64` (so write → read is exact).
impl fmt::Display for HomogeneousMatrix {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, v) in self.rows.iter().flatten().enumerate() {
            if i > 0 {
                f.write_str(" ")?;
            }
            write!(f, "{v}")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_display_round_trip_is_exact() {
        let text = "-0.0215859 0.20331 0.978876 264.765 -0.156876 0.966287 -0.204155 16.5199 \
                    -0.987382 -0.157969 0.0110363 -8.81807 0 0 0 1";
        let m = HomogeneousMatrix::parse(text).unwrap();
        assert_eq!(m.rows[0][3], 264.765);
        assert_eq!(m.rows[2][0], -0.987382);
        let again = HomogeneousMatrix::parse(&m.to_string()).unwrap();
        assert_eq!(m, again);
        let iso = m.to_isometry().unwrap();
        assert!((iso.translation.vector.x - 264.765).abs() < 1e-12);
    }

    #[test]
    fn parse_rejects_bad_counts_and_values() {
        assert!(
            HomogeneousMatrix::parse("1 0 0")
                .unwrap_err()
                .contains("16")
        );
        let seventeen = "1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1 5";
        assert!(
            HomogeneousMatrix::parse(seventeen)
                .unwrap_err()
                .contains("17")
        );
        let nan = "1 0 0 0 0 1 0 0 0 0 1 0 0 0 nan 1";
        assert!(
            HomogeneousMatrix::parse(nan)
                .unwrap_err()
                .contains("not finite")
        );
        let word = "1 0 0 0 0 1 0 0 0 0 1 x 0 0 0 1";
        assert!(HomogeneousMatrix::parse(word).unwrap_err().contains("`x`"));
    }

    #[test]
    fn scaled_matrix_is_not_rigid() {
        let m = HomogeneousMatrix {
            rows: [
                [0.00183186, 0.0729281, -0.0100928, 11.1551],
                [-0.0777188, 0.00280788, 0.00822424, 45.9713],
                [0.008793, 0.00953226, 0.0747944, -7.35909],
                [0.0, 0.0, 0.0, 1.0],
            ],
        };
        assert!(matches!(
            m.to_isometry(),
            Err(GeometryError::NotARotation(_))
        ));
        let mut bad_bottom = HomogeneousMatrix::IDENTITY;
        bad_bottom.rows[3][0] = 0.5;
        assert!(bad_bottom.to_isometry().is_err());
    }
}
