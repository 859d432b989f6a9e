//! Board-to-image homographies by the normalised DLT.
//!
//! # Mathematics
//! For board points `(X, Y)` (on `z = 0`) and pixels `(u, v)`, `H` (3x3, up to scale) satisfies `[u, v, 1]ᵀ ~ H [X,
//! Y, 1]ᵀ`. Both point sets are first normalised (Hartley & Zisserman, *Multiple View Geometry*, 2nd ed., §4.4,
//! Algorithm 4.2): translated to their centroid and scaled so that the mean distance from it is `√2`. Each point gives
//! the two rows
//!
//! ```text
//! [ 0ᵀ   −w'xᵀ   v'xᵀ ]          x = (X, Y, 1) normalised, (u', v', w' = 1) the normalised pixel
//! [ w'xᵀ   0ᵀ   −u'xᵀ ]
//! ```
//!
//! of `A` (2n x 9), and `h` is the eigenvector of `AᵀA` with the smallest eigenvalue; `H = T_img⁻¹ H̃ T_board`,
//! scaled so that `H[2][2] = 1` where it is not tiny.

use nalgebra::{Matrix3, Point2, Point3, SMatrix, SymmetricEigen};

use crate::error::{CameraError, Result};

/// The similarity that moves points to their centroid and scales their mean distance from it to `√2`, as a 3x3
/// homogeneous matrix; `None` if all points coincide.
fn normalising_transform(points: impl Iterator<Item = (f64, f64)> + Clone) -> Option<Matrix3<f64>> {
    let n = points.clone().count() as f64;
    let (sx, sy) = points
        .clone()
        .fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
    let (cx, cy) = (sx / n, sy / n);
    let mean_dist = points.map(|p| (p.0 - cx).hypot(p.1 - cy)).sum::<f64>() / n;
    if !(mean_dist > 0.0) {
        return None;
    }
    let s = std::f64::consts::SQRT_2 / mean_dist;
    Some(Matrix3::new(
        s,
        0.0,
        -s * cx,
        0.0,
        s,
        -s * cy,
        0.0,
        0.0,
        1.0,
    ))
}

/// The homography mapping board `(X, Y, 1)` to pixels for one view (see the module documentation).
///
/// Errors ([`CameraError::IllConditioned`]) when the points are coincident or collinear (the smallest two eigenvalues
/// of `AᵀA` coincide to within round-off), naming the view.
pub(crate) fn board_to_image_homography(
    view_name: &str,
    board: &[Point3<f64>],
    image: &[Point2<f64>],
) -> Result<Matrix3<f64>> {
    let degenerate = || {
        CameraError::IllConditioned(format!(
            "view {view_name}: the board points (or their images) are coincident or collinear; no homography"
        ))
    };
    let tb = normalising_transform(board.iter().map(|p| (p.x, p.y))).ok_or_else(degenerate)?;
    let ti = normalising_transform(image.iter().map(|p| (p.x, p.y))).ok_or_else(degenerate)?;
    let mut ata = SMatrix::<f64, 9, 9>::zeros();
    for (b, q) in board.iter().zip(image) {
        let x = [
            tb[(0, 0)] * b.x + tb[(0, 2)],
            tb[(1, 1)] * b.y + tb[(1, 2)],
            1.0,
        ];
        let (u, v) = (ti[(0, 0)] * q.x + ti[(0, 2)], ti[(1, 1)] * q.y + ti[(1, 2)]);
        let r1 = [
            0.0,
            0.0,
            0.0,
            -x[0],
            -x[1],
            -x[2],
            v * x[0],
            v * x[1],
            v * x[2],
        ];
        let r2 = [
            x[0],
            x[1],
            x[2],
            0.0,
            0.0,
            0.0,
            -u * x[0],
            -u * x[1],
            -u * x[2],
        ];
        for i in 0..9 {
            for j in i..9 {
                ata[(i, j)] += r1[i] * r1[j] + r2[i] * r2[j];
            }
        }
    }
    for i in 0..9 {
        for j in 0..i {
            ata[(i, j)] = ata[(j, i)];
        }
    }
    let eig = SymmetricEigen::new(ata);
    let mut order: Vec<usize> = (0..9).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let (l0, l1, lmax) = (
        eig.eigenvalues[order[0]],
        eig.eigenvalues[order[1]],
        eig.eigenvalues[order[8]],
    );
    // Collinear points leave a two-dimensional null space: the second eigenvalue is then round-off.
    if !(l1 > HOMOGRAPHY_MIN_EIGEN_RATIO * lmax) || !l0.is_finite() {
        return Err(degenerate());
    }
    let h = eig.eigenvectors.column(order[0]);
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    let ti_inv = ti.try_inverse().ok_or_else(degenerate)?;
    let mut hm = ti_inv * hn * tb;
    let scale = if hm[(2, 2)].abs() > f64::EPSILON * hm.norm() {
        hm[(2, 2)]
    } else {
        hm.norm()
    };
    hm /= scale;
    Ok(hm)
}

/// Ratio of the second-smallest to the largest eigenvalue of `AᵀA` below which the DLT's null space is taken to be
/// more than one-dimensional (coincident or collinear points). With normalised coordinates the eigenvalues of a
/// well-spread board are O(n); 1e-12 is far below any real configuration and far above round-off (1e-16).
pub(crate) const HOMOGRAPHY_MIN_EIGEN_RATIO: f64 = 1e-12;
