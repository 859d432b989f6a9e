//! Finite-difference checks of the analytic Jacobians of residual blocks.
//!
//! Each Jacobian column is compared with a Richardson-extrapolated central difference: with
//! `D(h) = (r(x + h eₖ) − r(x − h eₖ)) / 2h` and `hₖ = step · max(1, |xₖ|)`, the estimate is
//! `(4 D(hₖ/2) − D(hₖ)) / 3`. Its truncation error is `O(h⁴)` and its round-off about `ε |r| / h`, which matters
//! for columns much smaller than the residual (a pixel residual of ~700 px and a `k2` column of ~0.01 give ~1e-8
//! relative at the default step). A correct Jacobian typically agrees to better than 1e-6 relative; a wrong entry
//! is off by its own error, usually O(0.1–1).

use super::problem::{Problem, ResidualBlock};
use crate::error::{GeometryError, Result};

/// A reasonable finite-difference step (relative to `max(1, |x|)`): with Richardson extrapolation the `h⁴`
/// truncation error is ~1e-12 at this step while the `ε|r|/h` round-off stays ~1e-13 |r|.
pub const DEFAULT_CHECK_STEP: f64 = 1e-3;

/// Columns whose entries are all below this fraction of the block's largest entry are compared against that
/// fraction instead of their own size: the finite-difference round-off, ~ε·(size of the values computed inside the
/// residual)/h, is not small relative to a column that is nearly zero at this point (a `k2` column near the image
/// centre), but an error in such a column still shows as `error / (1e-3 · block max)`. For pixel residuals
/// (values ~1e3 px, entries ~1 px per unit) the round-off is then ~ε·1e3/(5e-4 · 1e-3) ≈ 4e-7 at most.
const COLUMN_SCALE_FLOOR: f64 = 1e-3;

/// How one parameter block's analytic Jacobian compares with finite differences.
#[derive(Debug, Clone, PartialEq)]
pub struct BlockCheck {
    /// Position of the parameter block in the residual's argument list.
    pub position: usize,
    /// `max |analytic − numeric|` over the block.
    pub max_abs_error: f64,
    /// The largest column-wise relative error: `max |analytic − numeric|` in a column divided by the column's
    /// largest `|entry|` (analytic or numeric), or by 1e-3 of the block's largest entry if that is larger.
    pub max_rel_error: f64,
    /// `(row, column)` of the entry with the largest relative error.
    pub worst: (usize, usize),
    /// Analytic value at `worst`.
    pub analytic: f64,
    /// Finite-difference value at `worst`.
    pub numeric: f64,
}

/// The check of one residual block.
#[derive(Debug, Clone, PartialEq)]
pub struct JacobianCheck {
    /// Index of the residual block in its problem (`None` when checked on its own).
    pub residual_block: Option<usize>,
    /// One entry per parameter block of the residual.
    pub blocks: Vec<BlockCheck>,
}

impl JacobianCheck {
    /// The largest relative error over all blocks.
    pub fn max_rel_error(&self) -> f64 {
        self.blocks.iter().fold(0.0, |m, b| m.max(b.max_rel_error))
    }

    /// The largest absolute error over all blocks.
    pub fn max_abs_error(&self) -> f64 {
        self.blocks.iter().fold(0.0, |m, b| m.max(b.max_abs_error))
    }
}

/// Checks the analytic Jacobians of `block` at `params` against extrapolated central differences with relative
/// `step` (see the module documentation and [`DEFAULT_CHECK_STEP`]).
///
/// Errors when the parameter sizes do not match the block, `step` is not positive, or the block cannot be
/// evaluated (or gives non-finite values) at `params` or a perturbed point.
pub fn check_jacobians(
    block: &dyn ResidualBlock,
    params: &[&[f64]],
    step: f64,
) -> Result<JacobianCheck> {
    if !(step.is_finite() && step > 0.0) {
        return Err(GeometryError::InvalidArgument(format!(
            "finite-difference step must be positive, got {step}"
        )));
    }
    let sizes = block.parameter_block_sizes();
    if sizes.len() != params.len() || sizes.iter().zip(params).any(|(&s, p)| s != p.len()) {
        return Err(GeometryError::InvalidProblem(format!(
            "residual block expects parameter blocks of sizes {sizes:?}, got {:?}",
            params.iter().map(|p| p.len()).collect::<Vec<_>>()
        )));
    }
    let m = block.num_residuals();
    let mut values: Vec<Vec<f64>> = params.iter().map(|p| p.to_vec()).collect();
    let mut analytic: Vec<Vec<f64>> = sizes.iter().map(|&d| vec![0.0; m * d]).collect();
    let mut r0 = vec![0.0; m];
    {
        let mut jacs: Vec<&mut [f64]> = analytic.iter_mut().map(|j| j.as_mut_slice()).collect();
        if !block.evaluate(params, &mut r0, Some(&mut jacs)) {
            return Err(GeometryError::Numerical(
                "residual block could not be evaluated at the check point".into(),
            ));
        }
    }
    if r0
        .iter()
        .chain(analytic.iter().flatten())
        .any(|x| !x.is_finite())
    {
        return Err(GeometryError::NonFinite {
            what: "residuals or Jacobian at the check point",
            index: 0,
        });
    }

    let (mut r_plus, mut r_minus) = (vec![0.0; m], vec![0.0; m]);
    let mut out = Vec::with_capacity(sizes.len());
    for (position, &d) in sizes.iter().enumerate() {
        let mut numeric = vec![0.0; m * d];
        for c in 0..d {
            let x = values[position][c];
            let h = step * x.abs().max(1.0);
            let d_h = central_difference(
                block,
                &mut values,
                (&mut r_plus, &mut r_minus),
                position,
                c,
                h,
            )?;
            let d_half = central_difference(
                block,
                &mut values,
                (&mut r_plus, &mut r_minus),
                position,
                c,
                0.5 * h,
            )?;
            for row in 0..m {
                numeric[row * d + c] = (4.0 * d_half[row] - d_h[row]) / 3.0;
            }
        }
        out.push(compare(position, &analytic[position], &numeric, m, d));
    }
    Ok(JacobianCheck {
        residual_block: None,
        blocks: out,
    })
}

/// [`check_jacobians`] for every residual block of `problem` at its current values.
pub fn check_problem_jacobians(problem: &Problem, step: f64) -> Result<Vec<JacobianCheck>> {
    let mut out = Vec::with_capacity(problem.residuals.len());
    for (i, entry) in problem.residuals.iter().enumerate() {
        let params: Vec<&[f64]> = entry
            .params
            .iter()
            .map(|&b| {
                let blk = &problem.blocks[b];
                &problem.values[blk.offset..blk.offset + blk.dim]
            })
            .collect();
        let mut check =
            check_jacobians(entry.block.as_ref(), &params, step).map_err(|e| match e {
                GeometryError::Numerical(msg) => {
                    GeometryError::Numerical(format!("residual block {i}: {msg}"))
                }
                GeometryError::NonFinite { what, .. } => {
                    GeometryError::NonFinite { what, index: i }
                }
                other => other,
            })?;
        check.residual_block = Some(i);
        out.push(check);
    }
    Ok(out)
}

/// `(r(x + h eₖ) − r(x − h eₖ)) / 2h` for component `c` of block `position`.
fn central_difference(
    block: &dyn ResidualBlock,
    values: &mut [Vec<f64>],
    (r_plus, r_minus): (&mut [f64], &mut [f64]),
    position: usize,
    c: usize,
    h: f64,
) -> Result<Vec<f64>> {
    let x = values[position][c];
    values[position][c] = x + h;
    let plus = evaluate_at(block, values, r_plus, position, c);
    values[position][c] = x - h;
    let minus = evaluate_at(block, values, r_minus, position, c);
    values[position][c] = x;
    plus?;
    minus?;
    Ok(r_plus
        .iter()
        .zip(r_minus.iter())
        .map(|(p, m)| (p - m) / (2.0 * h))
        .collect())
}

fn evaluate_at(
    block: &dyn ResidualBlock,
    values: &[Vec<f64>],
    r: &mut [f64],
    position: usize,
    c: usize,
) -> Result<()> {
    let params: Vec<&[f64]> = values.iter().map(|v| v.as_slice()).collect();
    if !block.evaluate(&params, r, None) || r.iter().any(|x| !x.is_finite()) {
        return Err(GeometryError::Numerical(format!(
            "residual block could not be evaluated with parameter {c} of block {position} perturbed"
        )));
    }
    Ok(())
}

fn compare(position: usize, analytic: &[f64], numeric: &[f64], m: usize, d: usize) -> BlockCheck {
    let block_scale = analytic
        .iter()
        .chain(numeric)
        .fold(0.0f64, |s, x| s.max(x.abs()));
    let mut check = BlockCheck {
        position,
        max_abs_error: 0.0,
        max_rel_error: 0.0,
        worst: (0, 0),
        analytic: 0.0,
        numeric: 0.0,
    };
    for c in 0..d {
        let column_scale = (0..m)
            .map(|row| analytic[row * d + c].abs().max(numeric[row * d + c].abs()))
            .fold(COLUMN_SCALE_FLOOR * block_scale, f64::max);
        for row in 0..m {
            let (a, n) = (analytic[row * d + c], numeric[row * d + c]);
            let err = (a - n).abs();
            check.max_abs_error = check.max_abs_error.max(err);
            let rel = if err == 0.0 { 0.0 } else { err / column_scale };
            if rel > check.max_rel_error {
                check.max_rel_error = rel;
                check.worst = (row, c);
                check.analytic = a;
                check.numeric = n;
            }
        }
    }
    check
}

#[cfg(test)]
mod tests {
    use super::*;

    /// r = [x0² x1, sin(x0) + y0]; the Jacobian wrt x can be made wrong on purpose.
    struct Curve {
        wrong: bool,
    }

    impl ResidualBlock for Curve {
        fn num_residuals(&self) -> usize {
            2
        }
        fn parameter_block_sizes(&self) -> &[usize] {
            &[2, 1]
        }
        fn evaluate(&self, p: &[&[f64]], r: &mut [f64], j: Option<&mut [&mut [f64]]>) -> bool {
            let (x0, x1, y0) = (p[0][0], p[0][1], p[1][0]);
            r[0] = x0 * x0 * x1;
            r[1] = x0.sin() + y0;
            if let Some(j) = j {
                j[0].copy_from_slice(&[2.0 * x0 * x1, x0 * x0, x0.cos(), 0.0]);
                if self.wrong {
                    j[0][2] = -x0.cos();
                }
                j[1].copy_from_slice(&[0.0, 1.0]);
            }
            true
        }
    }

    #[test]
    fn correct_jacobians_pass_and_wrong_ones_are_caught() {
        let x = [0.7, -1.3];
        let y = [0.2];
        let good = check_jacobians(&Curve { wrong: false }, &[&x, &y], DEFAULT_CHECK_STEP).unwrap();
        assert!(good.max_rel_error() < 1e-8, "{good:?}");
        let bad = check_jacobians(&Curve { wrong: true }, &[&x, &y], DEFAULT_CHECK_STEP).unwrap();
        // The sign error in the cos x0 entry is 2|cos x0| against a column scale of max(|2 x0 x1|, |cos x0|).
        assert!(bad.blocks[0].max_rel_error > 0.5, "{bad:?}");
        assert_eq!(bad.blocks[0].worst, (1, 0));
        assert!(bad.blocks[1].max_rel_error < 1e-8);
        assert!(check_jacobians(&Curve { wrong: false }, &[&x], DEFAULT_CHECK_STEP).is_err());
        assert!(check_jacobians(&Curve { wrong: false }, &[&x, &y], 0.0).is_err());
    }
}
