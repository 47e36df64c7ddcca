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

    /// nu(B^2) = H/B and d nu / d(B^2).
    pub fn nu_dnu(&self, _b2: f64) -> (f64, f64) {
        unimplemented!("BhCurve::nu_dnu")
    }
}
