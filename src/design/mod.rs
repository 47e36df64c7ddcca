//! (design: to be written)

use thiserror::Error;

/// Typed errors of the `design` stage.
#[derive(Debug, Error)]
pub enum DesignError {
    #[error("{0}")]
    Invalid(String),
}
