//! The error type of `lusar-experiments`.

use thiserror::Error;

/// Everything that can go wrong in `lusar-experiments`.
#[derive(Debug, Error)]
pub enum ExperimentError {
    /// A protocol parameter is impossible (a group larger than the poses, no group).
    #[error("invalid protocol: {0}")]
    InvalidProtocol(String),
    /// A statistic could not be computed (no value, a non-finite value).
    #[error("statistics: {0}")]
    Statistics(#[from] lusar_geometry::GeometryError),
}

/// `Result` with [`ExperimentError`].
pub type Result<T> = std::result::Result<T, ExperimentError>;
