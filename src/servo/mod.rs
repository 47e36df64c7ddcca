//! (servo: to be written)

use thiserror::Error;

/// Typed errors of the `servo` stage.
#[derive(Debug, Error)]
pub enum ServoError {
    #[error("{0}")]
    Invalid(String),
}
