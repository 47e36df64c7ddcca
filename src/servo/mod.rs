//! Dual-stage servo evaluator (paper Sections 2 and 4.2).

pub mod evaluate;
pub mod loops;
pub mod margins;
pub mod models;
pub mod output;
pub mod spectrum;
pub mod ss;
pub mod tf;

use thiserror::Error;

pub use evaluate::{evaluate, ServoConfig, ServoEvaluation};
pub use output::{summary, write_outputs, ServoSummary};

/// Typed errors of the `servo` stage.
#[derive(Debug, Error)]
pub enum ServoError {
    #[error("{0}")]
    Invalid(String),
    #[error("invalid parameter {name} = {value}: {problem}")]
    InvalidParameter {
        name: String,
        value: f64,
        problem: String,
    },
    #[error("invalid model: {0}")]
    Model(String),
    #[error("carriage-vibration spectrum {path} (line {line}): {problem}")]
    Csv {
        path: String,
        line: usize,
        problem: String,
    },
    #[error("numerical failure: {0}")]
    Numerical(String),
    #[error("{what}: system is unstable (pole at {pole_re} + {pole_im}j rad/s)")]
    Unstable {
        what: String,
        pole_re: f64,
        pole_im: f64,
    },
}
