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
    /// The virtual lab refused the apparatus or failed to render.
    #[error("virtual lab: {0}")]
    Lab(#[from] lusar_sim::SimError),
    /// A stage of the pipeline failed on the lab's data; the cause is the library's error.
    #[error("{stage}")]
    Stage {
        /// The stage (e.g. "calibrating rig narrow-100").
        stage: String,
        /// The library error behind it.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync + 'static>,
    },
    /// A stage of the pipeline could not go on (too few tracked frames, no segmented echo).
    #[error("{stage}: {message}")]
    Failed {
        /// The stage.
        stage: String,
        /// What went wrong.
        message: String,
    },
    /// A study configuration file could not be read or parsed.
    #[error("{path}: {message}")]
    Config {
        /// The file.
        path: std::path::PathBuf,
        /// What is wrong (with the line when known).
        message: String,
    },
}

impl ExperimentError {
    /// A stage failure with a library cause.
    pub(crate) fn stage(
        stage: impl Into<String>,
        source: impl std::error::Error + Send + Sync + 'static,
    ) -> Self {
        Self::Stage {
            stage: stage.into(),
            source: Box::new(source),
        }
    }

    /// A stage failure without a library cause.
    pub(crate) fn failed(stage: impl Into<String>, message: impl Into<String>) -> Self {
        Self::Failed {
            stage: stage.into(),
            message: message.into(),
        }
    }
}

/// `Result` with [`ExperimentError`].
pub type Result<T> = std::result::Result<T, ExperimentError>;
