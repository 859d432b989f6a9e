//! Bad input gives typed errors, never a silently wrong answer.

use lusar_geometry::GeometryError;
use lusar_geometry::lsq::{
    BlockId, CovarianceOptions, DEFAULT_CHECK_STEP, Loss, Problem, ResidualBlock, SolverOptions,
    check_jacobians, check_problem_jacobians, covariance, solve,
};

/// `r = a + b − target` over two 2-blocks, or one.
struct Sum {
    target: [f64; 2],
    sizes: Vec<usize>,
    nan: bool,
    fail: bool,
    wrong_jacobian: bool,
}

impl Sum {
    fn new(blocks: usize) -> Self {
        Sum {
            target: [1.0, 2.0],
            sizes: vec![2; blocks],
            nan: false,
            fail: false,
            wrong_jacobian: false,
        }
    }
}

impl ResidualBlock for Sum {
    fn num_residuals(&self) -> usize {
        2
    }
    fn parameter_block_sizes(&self) -> &[usize] {
        &self.sizes
    }
    fn evaluate(&self, p: &[&[f64]], r: &mut [f64], j: Option<&mut [&mut [f64]]>) -> bool {
        if self.fail {
            return false;
        }
        for i in 0..2 {
            r[i] = p.iter().map(|b| b[i]).sum::<f64>() - self.target[i];
        }
        if self.nan {
            r[1] = f64::NAN;
        }
        if let Some(j) = j {
            for jb in j.iter_mut() {
                jb.copy_from_slice(&[1.0, 0.0, 0.0, 1.0]);
            }
            if self.wrong_jacobian {
                j[0][1] = 0.5;
            }
        }
        true
    }
}

fn two_blocks() -> (Problem, BlockId, BlockId) {
    let mut p = Problem::new();
    let a = p.add_parameter_block(&[0.0, 0.0]);
    let b = p.add_parameter_block(&[0.5, 0.5]);
    (p, a, b)
}

#[test]
fn a_residual_touching_two_eliminated_blocks_is_rejected() {
    let (mut p, a, b) = two_blocks();
    p.mark_eliminated(a).unwrap();
    p.mark_eliminated(b).unwrap();
    p.add_residual_block(Sum::new(2), &[a, b], Loss::Squared)
        .unwrap();
    let err = solve(&mut p, &SolverOptions::default()).unwrap_err();
    assert!(
        matches!(&err, GeometryError::InvalidProblem(m) if m.contains("at most one")),
        "{err}"
    );
    assert_eq!(
        p.values(a).unwrap(),
        &[0.0, 0.0],
        "nothing may change on error"
    );
    assert!(covariance(&p, &[a], &CovarianceOptions::default()).is_err());
}

#[test]
fn unknown_block_ids_are_rejected() {
    let (mut p, a, _) = two_blocks();
    let (mut other, _, _) = two_blocks();
    let foreign = other.add_parameter_block(&[1.0, 1.0]);
    let err = p
        .add_residual_block(Sum::new(2), &[a, foreign], Loss::Squared)
        .unwrap_err();
    assert!(
        matches!(&err, GeometryError::InvalidProblem(m) if m.contains("unknown parameter block 2")),
        "{err}"
    );
    assert!(matches!(
        p.set_block_fixed(foreign),
        Err(GeometryError::InvalidProblem(_))
    ));
    assert!(matches!(
        p.mark_eliminated(foreign),
        Err(GeometryError::InvalidProblem(_))
    ));
    assert!(matches!(
        p.values(foreign),
        Err(GeometryError::InvalidProblem(_))
    ));
    assert!(matches!(
        covariance(&p, &[foreign], &CovarianceOptions::default()),
        Err(GeometryError::InvalidProblem(_))
    ));
    assert_eq!(p.num_residual_blocks(), 0);
}

#[test]
fn jacobian_sizes_that_do_not_match_the_blocks_are_rejected() {
    let mut p = Problem::new();
    let a = p.add_parameter_block(&[0.0, 0.0]);
    let c = p.add_parameter_block(&[0.0, 0.0, 0.0]);
    let err = p
        .add_residual_block(Sum::new(2), &[a, c], Loss::Squared)
        .unwrap_err();
    assert!(
        matches!(&err, GeometryError::InvalidProblem(m) if m.contains("expects 2")),
        "{err}"
    );
    let err = p
        .add_residual_block(Sum::new(2), &[a], Loss::Squared)
        .unwrap_err();
    assert!(
        matches!(&err, GeometryError::InvalidProblem(m) if m.contains("expects 2 parameter blocks, got 1")),
        "{err}"
    );
    assert!(check_jacobians(&Sum::new(1), &[&[0.0, 0.0, 0.0]], DEFAULT_CHECK_STEP).is_err());
}

#[test]
fn non_finite_or_failed_residuals_at_the_start_are_errors() {
    let (mut p, a, _) = two_blocks();
    p.add_residual_block(Sum::new(1), &[a], Loss::Squared)
        .unwrap();
    p.add_residual_block(
        Sum {
            nan: true,
            ..Sum::new(1)
        },
        &[a],
        Loss::Squared,
    )
    .unwrap();
    let err = solve(&mut p, &SolverOptions::default()).unwrap_err();
    assert_eq!(
        err,
        GeometryError::NonFinite {
            what: "residuals",
            index: 1
        }
    );
    assert!(p.cost().is_err());

    let (mut p, a, _) = two_blocks();
    p.add_residual_block(
        Sum {
            fail: true,
            ..Sum::new(1)
        },
        &[a],
        Loss::Squared,
    )
    .unwrap();
    let err = solve(&mut p, &SolverOptions::default()).unwrap_err();
    assert!(
        matches!(&err, GeometryError::Numerical(m) if m.contains("residual block 0")),
        "{err}"
    );

    let (mut p, a, _) = two_blocks();
    p.add_residual_block(Sum::new(1), &[a], Loss::Squared)
        .unwrap();
    p.set_values(a, &[f64::INFINITY, 0.0]).unwrap();
    let err = solve(&mut p, &SolverOptions::default()).unwrap_err();
    assert_eq!(
        err,
        GeometryError::NonFinite {
            what: "parameter block values",
            index: 0
        }
    );
}

#[test]
fn covariance_needs_more_residuals_than_parameters() {
    let (mut p, a, b) = two_blocks();
    p.add_residual_block(Sum::new(2), &[a, b], Loss::Squared)
        .unwrap();
    p.set_block_fixed(b).unwrap();
    solve(&mut p, &SolverOptions::default()).unwrap();
    // 2 residuals, 2 free parameters: no degrees of freedom to estimate the variance from.
    let err = covariance(&p, &[a], &CovarianceOptions::default()).unwrap_err();
    assert!(
        matches!(
            err,
            GeometryError::TooFew {
                needed: 3,
                got: 2,
                ..
            }
        ),
        "{err}"
    );
    // With both free, a + b is all that is observed: singular, and the message names a parameter.
    p.set_block_free(b).unwrap();
    p.add_residual_block(Sum::new(2), &[a, b], Loss::Squared)
        .unwrap();
    p.add_residual_block(Sum::new(2), &[a, b], Loss::Squared)
        .unwrap();
    let err = covariance(&p, &[a, b], &CovarianceOptions::default()).unwrap_err();
    assert!(
        matches!(&err, GeometryError::Numerical(m) if m.contains("parameter block 1 component 0")),
        "{err}"
    );
}

#[test]
fn the_checker_catches_a_deliberately_wrong_jacobian() {
    let (mut p, a, b) = two_blocks();
    p.add_residual_block(Sum::new(2), &[a, b], Loss::Squared)
        .unwrap();
    p.add_residual_block(
        Sum {
            wrong_jacobian: true,
            ..Sum::new(2)
        },
        &[a, b],
        Loss::Squared,
    )
    .unwrap();
    let checks = check_problem_jacobians(&p, DEFAULT_CHECK_STEP).unwrap();
    assert!(checks[0].max_rel_error() < 1e-10, "{:?}", checks[0]);
    let bad = &checks[1];
    assert_eq!(bad.residual_block, Some(1));
    assert!(bad.blocks[0].max_rel_error > 0.4, "{bad:?}");
    assert_eq!(bad.blocks[0].worst, (0, 1));
    assert_eq!((bad.blocks[0].analytic, bad.blocks[0].numeric), (0.5, 0.0));
    assert!(bad.blocks[1].max_rel_error < 1e-10);
}
