//! A closed-form reluctance model of the pot-core actuator, used ONLY for tests and sanity
//! checks of the mechanics stage. It is not the design answer: the design's magnetic model
//! (`design::model`) is. Linear steel (constant mu_r), no fringing, no saturation.
//!
//! Magnetic circuit: the flux crosses the working gap twice (centre pole of area A_1, outer
//! pole of area A_2) and returns through a steel path of length l_fe and area A_fe:
//! R(g) = g / (mu0 A_1) + g / (mu0 A_2) + l_fe / (mu0 mu_r A_fe).
//! Flux linkage lambda = N^2 i / R(g) + P_leak N^2 i (leakage permeance P_leak carries no force).
//! Co-energy W' = N^2 i^2 / (2 R); attractive force F = -dW'/dg = (N i)^2 R'(g) / (2 R^2), with
//! R' = 1/(mu0 A_1) + 1/(mu0 A_2). F and lambda are exactly consistent (same co-energy), so a
//! transient driven by this map must conserve energy up to interpolation and integration error.

use serde::{Deserialize, Serialize};

use crate::fem::response::{MagneticMap, Response, ResponseError, Value};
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

    /// Force and flux linkage with their exact derivatives at (g, i).
    pub fn values(&self, g: f64, i: f64) -> (Value, Value) {
        let r = self.reluctance(g);
        let dr = 1.0 / (MU0 * self.pole_area_inner_m2) + 1.0 / (MU0 * self.pole_area_outer_m2);
        let n2 = self.turns * self.turns;
        let f = Value {
            value: 0.5 * n2 * i * i * dr / (r * r),
            d_gap_per_m: -n2 * i * i * dr * dr / (r * r * r),
            d_current_per_a: n2 * i * dr / (r * r),
            bound: 0.0,
        };
        let l = Value {
            value: n2 * i * (1.0 / r + self.leakage_permeance_h),
            d_gap_per_m: -n2 * i * dr / (r * r),
            d_current_per_a: n2 * (1.0 / r + self.leakage_permeance_h),
            bound: 0.0,
        };
        (f, l)
    }

    /// The model as a [`Response`] on gaps `gap_range_m` and |I| <= `max_current_a`.
    pub fn response(
        self,
        gap_range_m: (f64, f64),
        max_current_a: f64,
    ) -> ClosedForm<impl Fn(f64, f64) -> (Value, Value) + Sync> {
        ClosedForm {
            eval: move |g, i| self.values(g, i),
            gap_range_m,
            max_current_a,
        }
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

/// A closed-form magnetic response on a domain: `eval(g, i)` gives (force, flux linkage).
pub struct ClosedForm<F> {
    /// (force, flux linkage) with their derivatives at (gap m, current A).
    pub eval: F,
    /// Gap range of the domain, m.
    pub gap_range_m: (f64, f64),
    /// Largest |current| of the domain, A.
    pub max_current_a: f64,
}

impl<F: Fn(f64, f64) -> (Value, Value) + Sync> ClosedForm<F> {
    fn check(&self, g: f64, i: f64, what: &'static str) -> Result<(), ResponseError> {
        let (lo, hi) = self.gap_range_m;
        if !(g.is_finite() && i.is_finite()) {
            return Err(ResponseError::NonFinite { gap_m: g, x: i });
        }
        if g < lo || g > hi || i.abs() > self.max_current_a {
            return Err(ResponseError::OutOfDomain {
                what,
                gap_um: g * 1e6,
                current_a: i,
                gap_lo_um: lo * 1e6,
                gap_hi_um: hi * 1e6,
                current_max_a: self.max_current_a,
            });
        }
        Ok(())
    }
}

impl<F: Fn(f64, f64) -> (Value, Value) + Sync> Response for ClosedForm<F> {
    fn force(&self, gap_m: f64, current_a: f64) -> Result<Value, ResponseError> {
        self.check(gap_m, current_a, "force")?;
        Ok((self.eval)(gap_m, current_a).0)
    }
    fn flux_linkage(&self, gap_m: f64, current_a: f64) -> Result<Value, ResponseError> {
        self.check(gap_m, current_a, "flux linkage")?;
        Ok((self.eval)(gap_m, current_a).1)
    }
    fn gap_range_m(&self) -> (f64, f64) {
        self.gap_range_m
    }
    fn max_current_a(&self) -> f64 {
        self.max_current_a
    }
}

/// Force `force_per_a2 i^2` independent of the gap and flux linkage `l_h i` (a constant
/// inductance), on gaps 1-200 um and |I| <= 1 A.
pub fn constant_circuit(
    force_per_a2: f64,
    l_h: f64,
) -> ClosedForm<impl Fn(f64, f64) -> (Value, Value) + Sync> {
    ClosedForm {
        eval: move |_g: f64, i: f64| {
            (
                Value {
                    value: force_per_a2 * i * i,
                    d_gap_per_m: 0.0,
                    d_current_per_a: 2.0 * force_per_a2 * i,
                    bound: 0.0,
                },
                Value {
                    value: l_h * i,
                    d_gap_per_m: 0.0,
                    d_current_per_a: l_h,
                    bound: 0.0,
                },
            )
        },
        gap_range_m: (1e-6, 200e-6),
        max_current_a: 1.0,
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
