//! The error type of `lusar-geometry`: one enum for the whole crate.

use thiserror::Error;

/// Everything that can go wrong in `lusar-geometry`.
///
/// Every variant says what was wrong and, where it applies, at which index, so that callers can
/// turn it into a one-line message naming the file, frame or point.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GeometryError {
    /// Fewer inputs than the method needs.
    #[error("need at least {needed} {what}, got {got}")]
    TooFew {
        /// What was counted ("points", "views", "poses", ...).
        what: &'static str,
        /// How many the method needs.
        needed: usize,
        /// How many were given.
        got: usize,
    },
    /// Two inputs that must pair up have different lengths.
    #[error("{what}: lengths differ ({left} vs {right})")]
    LengthMismatch {
        /// What was being paired.
        what: &'static str,
        /// Length of the first input.
        left: usize,
        /// Length of the second input.
        right: usize,
    },
    /// A NaN or infinite value in the input.
    #[error("non-finite value in {what} at index {index}")]
    NonFinite {
        /// Which input held it.
        what: &'static str,
        /// Index of the offending element.
        index: usize,
    },
    /// A weight that is negative, non-finite, or weights that are all zero.
    #[error("invalid weight: {0}")]
    InvalidWeight(String),
    /// The input does not determine the answer (collinear or coincident points, parallel rays, ...).
    #[error("degenerate configuration: {0}")]
    Degenerate(String),
    /// A point lies behind (or on the plane of) a camera that must see it.
    #[error("point is behind camera {view}")]
    BehindCamera {
        /// Index of the view.
        view: usize,
    },
    /// A matrix that should be a rotation is not one (not orthonormal or a reflection).
    #[error("not a rotation matrix: {0}")]
    NotARotation(String),
    /// The least-squares problem is malformed (wrong block sizes, unknown parameter block, ...).
    #[error("invalid least-squares problem: {0}")]
    InvalidProblem(String),
    /// A linear system could not be solved (singular normal equations, non-finite Jacobian, ...).
    #[error("numerical failure: {0}")]
    Numerical(String),
    /// Any other invalid argument.
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    /// A board specification that is impossible (too few or too many corners on an axis, a bad square size).
    #[error("invalid board {cols}x{rows} inner corners: {reason}")]
    InvalidBoard {
        /// Inner corners per row.
        cols: u32,
        /// Inner corners per column.
        rows: u32,
        /// What is required.
        reason: &'static str,
    },
}

/// Shorthand for results of this crate.
pub type Result<T> = std::result::Result<T, GeometryError>;

/// Checks that every value of every slice is finite; the error names the first bad slice.
pub(crate) fn check_finite<'a, I>(what: &'static str, values: I) -> Result<()>
where
    I: IntoIterator<Item = &'a [f64]>,
{
    for (index, v) in values.into_iter().enumerate() {
        if v.iter().any(|x| !x.is_finite()) {
            return Err(GeometryError::NonFinite { what, index });
        }
    }
    Ok(())
}
