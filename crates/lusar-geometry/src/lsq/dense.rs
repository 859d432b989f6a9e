//! Small dense kernels on row-major `n × n` slices: Cholesky factorisation, solves and inverses.
//!
//! The solver's blocks are small (6x6 poses, 18x18 reduced systems), so these are plain loops over contiguous rows:
//! no allocation, and the failing pivot is reported so that the caller can name the parameter.

/// Factorises the symmetric matrix `a` (row-major `n × n`, only the lower triangle is read) as `L Lᵀ` in place:
/// on success the lower triangle holds `L`; the strict upper triangle is left untouched.
///
/// Fails with the index `j` of the first pivot that is not positive, not finite, or smaller than
/// `min_relative_pivot` times the original diagonal entry `a[j][j]`: column `j` is then (numerically) a linear
/// combination of the columns before it.
pub(crate) fn cholesky_in_place(
    a: &mut [f64],
    n: usize,
    min_relative_pivot: f64,
) -> Result<(), usize> {
    debug_assert!(a.len() >= n * n);
    for j in 0..n {
        let row_j = j * n;
        let original = a[row_j + j];
        let d = original - dot(&a[row_j..row_j + j], &a[row_j..row_j + j]);
        if !(original > 0.0 && original.is_finite() && d > min_relative_pivot * original) {
            return Err(j);
        }
        let l = d.sqrt();
        a[row_j + j] = l;
        for i in j + 1..n {
            let (head, tail) = a.split_at_mut(i * n);
            let s = dot(&tail[..j], &head[row_j..row_j + j]);
            tail[j] = (tail[j] - s) / l;
        }
    }
    Ok(())
}

/// Solves `L Lᵀ x = b` in place for one right-hand side, with `l` from [`cholesky_in_place`].
pub(crate) fn cholesky_solve(l: &[f64], n: usize, b: &mut [f64]) {
    for i in 0..n {
        let s = dot(&l[i * n..i * n + i], &b[..i]);
        b[i] = (b[i] - s) / l[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[k * n + i] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
}

/// Solves `L Lᵀ X = B` in place for the row-major `n × cols` matrix `b`.
pub(crate) fn cholesky_solve_matrix(l: &[f64], n: usize, b: &mut [f64], cols: usize) {
    for i in 0..n {
        let (head, tail) = b.split_at_mut(i * cols);
        let row = &mut tail[..cols];
        for k in 0..i {
            axpy(-l[i * n + k], &head[k * cols..(k + 1) * cols], row);
        }
        let inv = 1.0 / l[i * n + i];
        row.iter_mut().for_each(|x| *x *= inv);
    }
    for i in (0..n).rev() {
        let (head, tail) = b.split_at_mut((i + 1) * cols);
        let row = &mut head[i * cols..];
        for k in i + 1..n {
            let off = (k - i - 1) * cols;
            axpy(-l[k * n + i], &tail[off..off + cols], row);
        }
        let inv = 1.0 / l[i * n + i];
        row.iter_mut().for_each(|x| *x *= inv);
    }
}

/// The full symmetric inverse `(L Lᵀ)⁻¹` into `out` (row-major `n × n`).
pub(crate) fn cholesky_inverse(l: &[f64], n: usize, out: &mut [f64]) {
    out[..n * n].fill(0.0);
    for i in 0..n {
        out[i * n + i] = 1.0;
    }
    cholesky_solve_matrix(l, n, out, n);
    // Round-off leaves the two triangles unequal in the last bits; make the result exactly symmetric.
    for i in 0..n {
        for j in 0..i {
            let m = 0.5 * (out[i * n + j] + out[j * n + i]);
            out[i * n + j] = m;
            out[j * n + i] = m;
        }
    }
}

/// `Σ aᵢ bᵢ` over the common length.
#[inline]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `y += alpha · x` over the common length.
#[inline]
pub(crate) fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::DMatrix;

    fn spd(n: usize) -> DMatrix<f64> {
        let b = DMatrix::from_fn(n, n, |i, j| {
            ((i * 7 + j * 3) % 5) as f64 - 1.5 + if i == j { 3.0 } else { 0.0 }
        });
        &b * b.transpose() + DMatrix::identity(n, n)
    }

    fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
        m.transpose().as_slice().to_vec()
    }

    #[test]
    fn solve_and_inverse_match_nalgebra() {
        let n = 7;
        let a = spd(n);
        let mut l = row_major(&a);
        // Garbage in the upper triangle must be ignored.
        for i in 0..n {
            for j in i + 1..n {
                l[i * n + j] = f64::NAN;
            }
        }
        cholesky_in_place(&mut l, n, 1e-12).unwrap();
        let inv = a.clone().try_inverse().unwrap();
        let mut b: Vec<f64> = (0..n).map(|i| i as f64 - 2.0).collect();
        let expected = &inv * nalgebra::DVector::from_column_slice(&b);
        cholesky_solve(&l, n, &mut b);
        assert_relative_eq!(
            nalgebra::DVector::from_column_slice(&b),
            expected,
            epsilon = 1e-12
        );
        let mut out = vec![0.0; n * n];
        cholesky_inverse(&l, n, &mut out);
        assert_relative_eq!(DMatrix::from_row_slice(n, n, &out), inv, epsilon = 1e-12);
        let cols = 3;
        let rhs = DMatrix::from_fn(n, cols, |i, j| (i + 2 * j) as f64);
        let mut x = row_major(&rhs);
        cholesky_solve_matrix(&l, n, &mut x, cols);
        assert_relative_eq!(
            DMatrix::from_row_slice(n, cols, &x),
            &inv * rhs,
            epsilon = 1e-12
        );
    }

    #[test]
    fn reports_the_dependent_column() {
        // Column 2 = column 0 + column 1 in the factor J, so JᵀJ is singular at pivot 2.
        let j = DMatrix::from_row_slice(
            4,
            3,
            &[1.0, 0.0, 1.0, 0.0, 1.0, 1.0, 1.0, 1.0, 2.0, 2.0, -1.0, 1.0],
        );
        let mut a = row_major(&(j.transpose() * &j));
        assert_eq!(cholesky_in_place(&mut a, 3, 1e-12), Err(2));
        let mut neg = vec![-1.0];
        assert_eq!(cholesky_in_place(&mut neg, 1, 0.0), Err(0));
        let mut nan = vec![f64::NAN];
        assert_eq!(cholesky_in_place(&mut nan, 1, 0.0), Err(0));
        let mut empty: Vec<f64> = vec![];
        assert_eq!(cholesky_in_place(&mut empty, 0, 0.0), Ok(()));
    }
}
