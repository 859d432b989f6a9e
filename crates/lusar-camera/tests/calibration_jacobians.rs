//! The analytic Jacobians of every calibration residual block agree with finite differences
//! (`lusar_geometry::lsq::check_jacobians`), with and without a fixed aspect ratio, at realistic parameters.

use lusar_camera::calibration::{BoardCornerResidual, IntrinsicsMap, RightCornerResidual};
use lusar_geometry::lsq::{DEFAULT_CHECK_STEP, ResidualBlock, check_jacobians};
use nalgebra::{Point2, Point3};

/// Largest relative error accepted: a correct Jacobian agrees to ~1e-7 here (see the checker's documentation); a
/// wrong term is off by O(0.1-1).
const MAX_REL_ERROR: f64 = 1e-6;

const THETA: [f64; 10] = [
    1050.0, 1046.0, 642.0, 508.0, 0.7, -0.21, 0.06, 1.0e-3, -5.0e-4, 0.02,
];
const POSES: [[f64; 6]; 3] = [
    [0.3, -0.2, 0.1, -10.0, -6.0, 55.0],
    [-0.5, 0.4, -0.3, -12.0, -7.0, 45.0],
    [0.05, 0.6, 1.2, 4.0, -9.0, 65.0],
];
const EXTRINSIC: [f64; 6] = [0.002, -0.03, 0.004, -4.5, 0.05, 0.1];

fn check(block: &dyn ResidualBlock, params: &[&[f64]]) {
    let c = check_jacobians(block, params, DEFAULT_CHECK_STEP).unwrap();
    assert!(c.max_rel_error() < MAX_REL_ERROR, "{c:?}");
}

#[test]
fn board_corner_residual() {
    for aspect in [None, Some(1.004)] {
        for pose in &POSES {
            for b in [
                Point3::new(0.0, 0.0, 0.0),
                Point3::new(24.0, 15.0, 0.0),
                Point3::new(9.0, 3.0, 0.0),
            ] {
                let block = BoardCornerResidual {
                    board: b,
                    observed: Point2::new(600.0, 500.0),
                    map: IntrinsicsMap { aspect },
                };
                check(&block, &[pose, &THETA]);
            }
        }
    }
}

#[test]
fn right_corner_residual() {
    for aspect in [None, Some(0.998)] {
        for pose in &POSES {
            for b in [
                Point3::new(0.0, 0.0, 0.0),
                Point3::new(24.0, 15.0, 0.0),
                Point3::new(12.0, 9.0, 0.0),
            ] {
                let block = RightCornerResidual {
                    board: b,
                    observed: Point2::new(610.0, 490.0),
                    map: IntrinsicsMap { aspect },
                };
                check(&block, &[pose, &EXTRINSIC, &THETA]);
            }
        }
    }
}

#[test]
fn a_wrong_jacobian_would_be_caught() {
    // The checker on a residual whose Jacobian is deliberately wrong: the same test must fail it.
    struct Wrong(BoardCornerResidual);
    impl ResidualBlock for Wrong {
        fn num_residuals(&self) -> usize {
            2
        }
        fn parameter_block_sizes(&self) -> &[usize] {
            &[6, 10]
        }
        fn evaluate(
            &self,
            params: &[&[f64]],
            residuals: &mut [f64],
            jacobians: Option<&mut [&mut [f64]]>,
        ) -> bool {
            let ok = self.0.evaluate(params, residuals, jacobians);
            // A term in k1 that the Jacobian does not know about.
            residuals[0] += 100.0 * params[1][5];
            ok
        }
    }
    let block = Wrong(BoardCornerResidual {
        board: Point3::new(24.0, 15.0, 0.0),
        observed: Point2::new(600.0, 500.0),
        map: IntrinsicsMap::default(),
    });
    let c = check_jacobians(&block, &[&POSES[0], &THETA], DEFAULT_CHECK_STEP).unwrap();
    assert!(c.max_rel_error() > 1e-3, "{c:?}");
}
