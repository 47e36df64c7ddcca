//! The design loop: a validated geometry through every stage (mesh, magnetics, mechanics,
//! servo) into one serde-serializable [`evaluate::Evaluation`]; parameter and tolerance studies over it.
//! Nothing here draws or writes files: `report` does, from the evaluation only.

pub mod calibrate;
pub mod chain;
pub mod check_force;
pub mod config;
pub mod design_model;
pub mod evaluate;
pub mod fit;
pub mod input;
pub mod measured;
pub mod model;
pub mod optimize;
pub mod optimum;
mod optimum_specs;
mod optimum_transient;
pub mod params;
pub mod pareto;
pub mod pareto_record;
pub mod point;
pub mod provenance;
pub mod requirements;
mod round_end;
pub mod sensitivities;
pub mod shape;
pub mod shard;
pub mod size;
pub mod study;
pub mod tolerance;
pub mod transient;
pub mod validation;
pub mod what_moves;

use thiserror::Error;

/// Typed errors of the design stage.
#[derive(Debug, Error)]
pub enum DesignError {
    /// A command-line value is invalid (bad `--vary`/`--fit`/`--target` spec, empty measured
    /// points, ...): exit code 2.
    #[error("invalid argument {arg}: {problem}")]
    Argument {
        /// The argument, e.g. `--vary`.
        arg: String,
        /// What is wrong with it.
        problem: String,
    },
    /// A value of the design file (or a file given on the command line, such as the measured
    /// points CSV) is missing or invalid: exit code 2.
    #[error("{file}: parameter {path}: {problem}")]
    Parameter {
        /// The file.
        file: String,
        /// Dotted key of the value (`design.mesh_scale`, `gap.nominal_um`) or the line of a CSV.
        path: String,
        /// What is wrong with it.
        problem: String,
    },
    /// A stage of the design loop (mesh, magnetics, mechanics, servo, a study or fit) failed on
    /// valid input: exit code 1.
    #[error("stage {stage} failed: {problem}")]
    Stage {
        /// Name of the stage.
        stage: String,
        /// The stage's error message.
        problem: String,
    },
}

/// Wall-clock time spent in one stage.
#[derive(Debug, Clone, serde::Serialize)]
pub struct StageTiming {
    /// Name of the stage (`mesh`, `magnetics`, `mechanics`, `servo`, ...).
    pub stage: String,
    /// Wall-clock time, s.
    pub seconds: f64,
}
