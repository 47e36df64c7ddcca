//! Materials: magnetic laws (linear mu_r or a nonlinear B-H curve) and mechanical constants.
//!
//! CONTRACT (shared by all stages; extend, do not rename): the FEM asks a region's
//! [`MagneticLaw`] for the reluctivity nu = H/B and the differential reluctivity dH/dB at |B|;
//! the Newton tangent of the reluctivity tensor is nu I + (nu_d - nu) b b^T with b = B/|B|,
//! which stays bounded as |B| -> 0 (unlike d nu / d(B^2)).

pub mod bh;
pub mod library;

use std::collections::BTreeMap;
use thiserror::Error;

pub use bh::BhCurve;
pub use library::{
    reference_steel_table, steel_1010_curve, steel_1010_table, steel_1018_curve, steel_1018_table,
    steel_1020_curve, steel_1020_table,
};

/// Typed errors of the materials stage.
#[derive(Debug, Error)]
pub enum MaterialError {
    /// A material value out of range (or a malformed B-H table).
    #[error("material {material}: {problem}")]
    Invalid {
        /// The material's name.
        material: String,
        /// What is wrong, with the value.
        problem: String,
    },
    /// A material name that is not in the library.
    #[error("unknown material {name:?}; known: {known}")]
    Unknown {
        /// The name asked for.
        name: String,
        /// The names the library has, comma-separated.
        known: String,
    },
}

/// Vacuum permeability, H/m (CODATA 2018 value of the SI mu_0).
pub const MU0: f64 = 1.256_637_062_12e-6;

/// How a material responds magnetically.
#[derive(Debug, Clone)]
pub enum MagneticLaw {
    /// B = mu0 mu_r H.
    Linear {
        /// Relative permeability.
        mu_r: f64,
    },
    /// B-H curve, monotone interpolation, slope mu0 beyond the table.
    Nonlinear(BhCurve),
}

impl MagneticLaw {
    /// Reluctivity nu = H/B and differential reluctivity nu_d = dH/dB (both m/H) at |B| = `b` (T).
    pub fn reluctivity(&self, b: f64) -> (f64, f64) {
        match self {
            MagneticLaw::Linear { mu_r } => {
                let nu = 1.0 / (MU0 * mu_r);
                (nu, nu)
            }
            MagneticLaw::Nonlinear(c) => c.reluctivity(b),
        }
    }

    /// Magnetic energy density w(B) = integral of H dB from 0 to |B| (J/m^3); the co-energy
    /// density is B H - w.
    pub fn energy_density(&self, b: f64) -> f64 {
        match self {
            MagneticLaw::Linear { mu_r } => 0.5 * b * b / (MU0 * mu_r),
            MagneticLaw::Nonlinear(c) => c.energy_density(b),
        }
    }

    /// (nu, nu_d, w) at |B| = `b`: [`MagneticLaw::reluctivity`] and
    /// [`MagneticLaw::energy_density`] from one evaluation (bitwise the same values).
    pub fn reluctivity_and_energy(&self, b: f64) -> (f64, f64, f64) {
        match self {
            MagneticLaw::Linear { .. } => {
                let (nu, nu_d) = self.reluctivity(b);
                (nu, nu_d, self.energy_density(b))
            }
            MagneticLaw::Nonlinear(c) => c.reluctivity_and_energy(b),
        }
    }

    /// d^2 H / d|B|^2 at |B| = `b` (m/(H T)): 0 for a linear law (see [`BhCurve::d2h_db2`]);
    /// the third derivative of the energy density, for design sensitivities of the tangent.
    pub fn d2h_db2(&self, b: f64) -> f64 {
        match self {
            MagneticLaw::Linear { .. } => 0.0,
            MagneticLaw::Nonlinear(c) => c.d2h_db2(b),
        }
    }

    /// True for a linear law.
    pub fn is_linear(&self) -> bool {
        matches!(self, MagneticLaw::Linear { .. })
    }
}

/// A material: magnetic law plus mechanical and electrical constants (SI).
#[derive(Debug, Clone)]
pub struct Material {
    /// Name, as the geometry file refers to it.
    pub name: String,
    /// The B-H law.
    pub magnetic: MagneticLaw,
    /// kg/m^3
    pub density: f64,
    /// Young's modulus, Pa (0 when not applicable, e.g. air).
    pub youngs_modulus: f64,
    /// Poisson's ratio.
    pub poisson: f64,
    /// Yield (0.2 % proof) strength, Pa (0 when not applicable).
    pub yield_strength: f64,
    /// Fatigue strength, Pa (0 when not known).
    pub fatigue_strength: f64,
    /// Electrical resistivity, ohm m (0 when not applicable).
    pub resistivity: f64,
    /// Where the numbers come from.
    pub source: String,
}

/// Materials by name.
#[derive(Debug, Clone, Default)]
pub struct MaterialLibrary {
    /// Materials by name.
    pub materials: BTreeMap<String, Material>,
}

impl MaterialLibrary {
    /// The built-in library (see [`library`] for values and sources): `air`, `copper`,
    /// `aluminium`, `C5191P-H`, `steel_reference`, `steel_1010`, `steel_1018`, `steel_1020`,
    /// `S15C`.
    pub fn builtin() -> Self {
        library::builtin()
    }

    /// Adds (or replaces) a material under its name.
    pub fn insert(&mut self, m: Material) {
        self.materials.insert(m.name.clone(), m);
    }

    /// The material called `name`, or [`MaterialError::Unknown`] listing the known names.
    pub fn get(&self, name: &str) -> Result<&Material, MaterialError> {
        self.materials
            .get(name)
            .ok_or_else(|| MaterialError::Unknown {
                name: name.to_string(),
                known: self
                    .materials
                    .keys()
                    .cloned()
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }
}
