//! A closed-form reluctance model of the pot-core actuator, used ONLY to build test maps and
//! sanity checks for the mechanics stage. It is not the design answer: the magnetic solver's
//! map (`fem::sweep`) is. Linear steel (constant mu_r), no fringing, no saturation.
//!
//! Magnetic circuit: the flux crosses the working gap twice (centre pole of area A_1, outer
//! pole of area A_2) and returns through a steel path of length l_fe and area A_fe:
//! R(g) = g / (mu0 A_1) + g / (mu0 A_2) + l_fe / (mu0 mu_r A_fe).
//! Flux linkage lambda = N^2 i / R(g) + P_leak N^2 i (leakage permeance P_leak carries no force).
//! Co-energy W' = N^2 i^2 / (2 R); attractive force F = -dW'/dg = (N i)^2 R'(g) / (2 R^2), with
//! R' = 1/(mu0 A_1) + 1/(mu0 A_2). F and lambda are exactly consistent (same co-energy), so a
//! transient driven by this map must conserve energy up to interpolation and integration error.

use serde::{Deserialize, Serialize};

use super::MagneticMap;
use crate::materials::MU0;

/// Parameters of the reluctance model (SI).
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct ReluctanceModel {
    /// Coil turns N.
    pub turns: f64,
    /// Centre-pole area, m^2.
    pub pole_area_inner_m2: f64,
    /// Outer-pole area, m^2.
    pub pole_area_outer_m2: f64,
    /// Mean steel path length, m.
    pub steel_path_length_m: f64,
    /// Steel cross-section, m^2.
    pub steel_area_m2: f64,
    /// Relative permeability of the steel.
    pub steel_mu_r: f64,
    /// Leakage permeance (flux that does not cross the gap), H.
    pub leakage_permeance_h: f64,
}

impl ReluctanceModel {
    /// A model of roughly the prototype's size (15 mm diameter, N = 252 from the paper; all
    /// dimensions here are illustrative test values, not the prototype's).
    pub fn test_actuator() -> Self {
        ReluctanceModel {
            turns: 252.0,
            pole_area_inner_m2: 1.6e-5,
            pole_area_outer_m2: 2.4e-5,
            steel_path_length_m: 25e-3,
            steel_area_m2: 1.6e-5,
            steel_mu_r: 1000.0,
            leakage_permeance_h: 2e-8,
        }
    }

    /// Total reluctance, 1/H.
    pub fn reluctance(&self, g_m: f64) -> f64 {
        g_m / (MU0 * self.pole_area_inner_m2)
            + g_m / (MU0 * self.pole_area_outer_m2)
            + self.steel_path_length_m / (MU0 * self.steel_mu_r * self.steel_area_m2)
    }

    /// Attractive force on the plate, N.
    pub fn force(&self, g_m: f64, i_a: f64) -> f64 {
        let r = self.reluctance(g_m);
        let dr = 1.0 / (MU0 * self.pole_area_inner_m2) + 1.0 / (MU0 * self.pole_area_outer_m2);
        0.5 * (self.turns * i_a).powi(2) * dr / (r * r)
    }

    /// Flux linkage, Wb.
    pub fn flux_linkage(&self, g_m: f64, i_a: f64) -> f64 {
        self.turns * self.turns * i_a * (1.0 / self.reluctance(g_m) + self.leakage_permeance_h)
    }

    /// Inductance, H.
    pub fn inductance(&self, g_m: f64) -> f64 {
        self.flux_linkage(g_m, 1.0)
    }

    /// Tabulates the model on a gap x current grid.
    pub fn map(&self, gaps_m: &[f64], currents_a: &[f64]) -> MagneticMap {
        let mut force_n = Vec::with_capacity(gaps_m.len() * currents_a.len());
        let mut flux_linkage_wb = Vec::with_capacity(force_n.capacity());
        for g in gaps_m {
            for i in currents_a {
                force_n.push(self.force(*g, *i));
                flux_linkage_wb.push(self.flux_linkage(*g, *i));
            }
        }
        MagneticMap {
            gaps_m: gaps_m.to_vec(),
            currents_a: currents_a.to_vec(),
            force_n,
            flux_linkage_wb,
        }
    }
}

/// `n` points from `a` to `b` inclusive.
pub fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| a + (b - a) * k as f64 / (n.max(2) - 1) as f64)
        .collect()
}

/// A test map from [`ReluctanceModel::test_actuator`]: gaps 5-150 um, currents 0-0.4 A.
pub fn reluctance_map(model: &ReluctanceModel) -> MagneticMap {
    model.map(&linspace(5e-6, 150e-6, 59), &linspace(0.0, 0.4, 41))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn force_is_minus_coenergy_gap_derivative() {
        let m = ReluctanceModel::test_actuator();
        let (g, i, h) = (60e-6, 0.15, 1e-9);
        let w = |g: f64| 0.5 * m.turns.powi(2) * i * i / m.reluctance(g);
        let fd = -(w(g + h) - w(g - h)) / (2.0 * h);
        assert!((fd - m.force(g, i)).abs() < 1e-6 * fd);
    }
}
