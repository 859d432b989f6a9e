//! The crate's error type.

use thiserror::Error;

use crate::igtl::CodecError;

/// Errors of lusar-ar.
#[derive(Debug, Error)]
pub enum ArError {
    /// An OpenIGTLink message could not be encoded or decoded.
    #[error(transparent)]
    Codec(#[from] CodecError),
    /// A socket could not be bound, accepted or configured.
    #[error("{context}: {source}")]
    Net {
        /// What was being done.
        context: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The inputs of a stream source do not fit together.
    #[error("stream source: {0}")]
    Source(String),
    /// An overlay's inputs cannot be drawn (sizes that disagree, a point that does not project).
    #[error("overlay: {0}")]
    Overlay(String),
}

/// Result with [`ArError`].
pub type Result<T> = std::result::Result<T, ArError>;
