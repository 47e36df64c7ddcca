//! The design loop: a validated geometry through every stage (mesh, magnetics, mechanics,
//! servo) into one serde-serializable [`evaluate::Evaluation`]; parameter and tolerance studies over it.
//! Nothing here draws or writes files: `report` does, from the evaluation only.

pub mod calibrate;
pub mod check_force;
pub mod config;
pub mod evaluate;
pub mod fit;
pub mod input;
pub mod map_cache;
pub mod measured;
pub mod params;
pub mod provenance;
pub mod requirements;
pub mod shard;
pub mod study;
pub mod tolerance;
pub mod validation;

use thiserror::Error;

/// Typed errors of the design stage.
#[derive(Debug, Error)]
pub enum DesignError {
    #[error("invalid argument {arg}: {problem}")]
    Argument { arg: String, problem: String },
    #[error("{file}: parameter {path}: {problem}")]
    Parameter {
        file: String,
        path: String,
        problem: String,
    },
    #[error("stage {stage} failed: {problem}")]
    Stage { stage: String, problem: String },
}

/// Wall-clock time spent in one stage.
#[derive(Debug, Clone, serde::Serialize)]
pub struct StageTiming {
    pub stage: String,
    pub seconds: f64,
}
