//! Mechanics: the flat spring, the moving part's dynamics and the friction contact with the
//! carriage, giving the imparted rotational stiffness and the new first resonance f1.
//!
//! CONTRACT: the magnetic solver hands mechanics a [`MagneticMap`]: force on the plate and coil
//! flux linkage tabulated over gap x current.

use thiserror::Error;

/// Typed errors of the mechanics stage.
#[derive(Debug, Error)]
pub enum MechanicsError {
    #[error("{0}")]
    Invalid(String),
}

/// Force and flux linkage tables from the magnetic solver, on a tensor grid.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct MagneticMap {
    /// Gaps, m, strictly increasing.
    pub gaps_m: Vec<f64>,
    /// Currents, A, strictly increasing, starting at 0.
    pub currents_a: Vec<f64>,
    /// Attractive force on the plate, N (full revolution), row-major: `force_n[ig * nc + ic]`.
    pub force_n: Vec<f64>,
    /// Coil flux linkage, Wb, same layout.
    pub flux_linkage_wb: Vec<f64>,
}
