//! (fem: to be written)

use thiserror::Error;

/// Typed errors of the `fem` stage.
#[derive(Debug, Error)]
pub enum FemError {
    #[error("{0}")]
    Invalid(String),
}
