//! Nonlinear B-H curves (to be written by the FEM work: monotone cubic interpolation,
//! mu0 tail, validation of the table).

/// A B-H curve given by a table of (H A/m, B T) points starting at (0, 0).
#[derive(Debug, Clone)]
pub struct BhCurve {
    pub h: Vec<f64>,
    pub b: Vec<f64>,
}

impl BhCurve {
    /// Validates the table (strictly increasing H and B, starting at the origin).
    pub fn new(h: Vec<f64>, b: Vec<f64>) -> Result<Self, super::MaterialError> {
        Ok(BhCurve { h, b })
    }

    /// H(B), A/m.
    pub fn h_of_b(&self, _b: f64) -> f64 {
        unimplemented!("BhCurve::h_of_b")
    }

    /// nu = H/B and nu_d = dH/dB at |B| = b.
    pub fn reluctivity(&self, _b: f64) -> (f64, f64) {
        unimplemented!("BhCurve::reluctivity")
    }

    /// Integral of H dB from 0 to b, J/m^3.
    pub fn energy_density(&self, _b: f64) -> f64 {
        unimplemented!("BhCurve::energy_density")
    }
}
