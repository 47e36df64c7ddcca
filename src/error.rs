//! The crate-level error: one variant per stage, each wrapping that stage's typed error.
//! The binary maps these to exit codes in one place (`cli::exit_code`).

use thiserror::Error;

#[derive(Debug, Error)]
pub enum Error {
    #[error("geometry: {0}")]
    Geometry(#[from] crate::geometry::GeometryError),
    #[error("materials: {0}")]
    Material(#[from] crate::materials::MaterialError),
    #[error("mesh: {0}")]
    Mesh(#[from] crate::mesh::MeshError),
    #[error("magnetic solver: {0}")]
    Fem(#[from] crate::fem::FemError),
    #[error("mechanics: {0}")]
    Mechanics(#[from] crate::mechanics::MechanicsError),
    #[error("servo: {0}")]
    Servo(#[from] crate::servo::ServoError),
    #[error("design: {0}")]
    Design(#[from] crate::design::DesignError),
    #[error("report: {0}")]
    Report(#[from] crate::report::ReportError),
    #[error("validation failed: {0}")]
    Validation(String),
    #[error("invalid argument {arg}: {problem}")]
    Argument { arg: String, problem: String },
    #[error("{0} is not implemented yet")]
    NotImplemented(&'static str),
}

pub type Result<T> = std::result::Result<T, Error>;
