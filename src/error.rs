//! The crate-level error: one variant per stage, each wrapping that stage's typed error.
//! The binary maps these to exit codes in one place (`cli::exit_code`).

use thiserror::Error;

/// Any failure of the pipeline, by stage.
#[derive(Debug, Error)]
pub enum Error {
    /// The geometry file or its values.
    #[error("geometry: {0}")]
    Geometry(#[from] crate::geometry::GeometryError),
    /// A material definition.
    #[error("materials: {0}")]
    Material(#[from] crate::materials::MaterialError),
    /// Meshing.
    #[error("mesh: {0}")]
    Mesh(#[from] crate::mesh::MeshError),
    /// The magnetostatic (or transient) solver.
    #[error("magnetic solver: {0}")]
    Fem(#[from] crate::fem::FemError),
    /// Spring, contact and dynamics.
    #[error("mechanics: {0}")]
    Mechanics(#[source] crate::mechanics::MechanicsError),
    /// The servo evaluation.
    #[error("servo: {0}")]
    Servo(#[from] crate::servo::ServoError),
    /// The design loop, studies and fits.
    #[error("design: {0}")]
    Design(#[from] crate::design::DesignError),
    /// Writing outputs.
    #[error("report: {0}")]
    Report(#[from] crate::report::ReportError),
    /// A validation case or bundled reference could not be run or failed.
    #[error("validation failed: {0}")]
    Validation(String),
    /// A command-line argument that is refused.
    #[error("invalid argument {arg}: {problem}")]
    Argument {
        /// The flag or argument, as typed.
        arg: String,
        /// What is wrong and what is accepted.
        problem: String,
    },
    /// `design --check`: the design (whose report was written) fails requirements: exit code
    /// [`REQUIREMENT_FAILED_EXIT_CODE`].
    #[error("{} failed (design --check): {}", plural(failed.len()), failed.join("; "))]
    RequirementsFailed {
        /// Each failed requirement with its value and limit, e.g. "contact force 0.01 N < 0.03 N".
        failed: Vec<String>,
    },
    /// A feature that does not exist yet.
    #[error("{0} is not implemented yet")]
    NotImplemented(&'static str),
}

/// The one mapping of the output directory's errors: a refused `--out` is a refused argument
/// (exit 2), a write failure a report error (exit 3).
impl From<crate::report::outdir::OutDirError> for Error {
    fn from(e: crate::report::outdir::OutDirError) -> Self {
        use crate::report::outdir::OutDirError as O;
        match e {
            O::Refused { problem } => Error::Argument {
                arg: "--out".into(),
                problem,
            },
            O::Write(r) => Error::Report(r),
        }
    }
}

/// A mechanics error; a document that does not fit the schema is the geometry file's error
/// (the message and exit code of every other reader of the file).
impl From<crate::mechanics::MechanicsError> for Error {
    fn from(e: crate::mechanics::MechanicsError) -> Self {
        match e {
            crate::mechanics::MechanicsError::Document(s) => Error::Geometry(s.into()),
            e => Error::Mechanics(e),
        }
    }
}

impl From<crate::limits::Refusal> for Error {
    /// A refused flag is an [`Error::Argument`] naming it; a refused file value the geometry
    /// stage's error naming the file and the field (both exit code 2).
    fn from(r: crate::limits::Refusal) -> Error {
        match r.file {
            None => Error::Argument {
                arg: r.field(),
                problem: r.problem,
            },
            Some(_) => Error::Geometry(r.into()),
        }
    }
}

/// Exit code of `design --check` when a requirement fails (the report is written whole first).
pub const REQUIREMENT_FAILED_EXIT_CODE: i32 = 4;

fn plural(n: usize) -> String {
    if n == 1 {
        "1 requirement".into()
    } else {
        format!("{n} requirements")
    }
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, Error>;
