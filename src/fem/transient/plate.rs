//! The moving part the transient carries on the gap morph: mass, axial spring, damping, the
//! gap it starts from and the travel to its stop. Plain data: whoever runs a transient builds it
//! (the mechanics stage from its spring and moving-part sections, a test by hand).

use serde::{Deserialize, Serialize};

use crate::fem::{FemError, Requirement};

/// The moving part on its spring, and the stop.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct Plate {
    /// Moving mass (plate and what moves with it), kg.
    pub mass_kg: f64,
    /// Out-of-plane spring stiffness, N/m.
    pub stiffness_n_per_m: f64,
    /// Viscous damping, N s/m.
    pub damping_n_s_per_m: f64,
    /// Gap at rest, m.
    pub gap0_m: f64,
    /// Travel to the carriage, m.
    pub clearance_m: f64,
}

impl Plate {
    /// Mass, stiffness, rest gap and clearance positive and finite, damping finite and >= 0,
    /// the clearance below the rest gap.
    pub fn check(&self) -> Result<(), FemError> {
        let positive = |quantity: &str, value: f64, unit: &'static str| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(FemError::out_of_range(
                    format!("plate {quantity}"),
                    value,
                    unit,
                    Requirement::Positive,
                ))
            }
        };
        positive("mass", self.mass_kg, "kg")?;
        positive("stiffness", self.stiffness_n_per_m, "N/m")?;
        positive("rest gap", self.gap0_m, "m")?;
        positive("clearance", self.clearance_m, "m")?;
        let c = self.damping_n_s_per_m;
        if !(c.is_finite() && c >= 0.0) {
            return Err(FemError::out_of_range(
                "plate damping",
                c,
                "N s/m",
                Requirement::NonNegative,
            ));
        }
        if self.clearance_m >= self.gap0_m {
            return Err(FemError::out_of_range(
                "plate clearance",
                self.clearance_m,
                "m",
                Requirement::Below {
                    limit: self.gap0_m,
                    what: "the rest gap",
                },
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plate_whose_clearance_reaches_the_rest_gap_is_refused_naming_both() {
        let ok = Plate {
            mass_kg: 1e-3,
            stiffness_n_per_m: 5e3,
            damping_n_s_per_m: 0.1,
            gap0_m: 62.4e-6,
            clearance_m: 50e-6,
        };
        assert!(ok.check().is_ok());
        let e = Plate {
            clearance_m: 70e-6,
            ..ok
        }
        .check()
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "plate clearance 0.00007 m must be below 0.0000624 (the rest gap)"
        );
        let e = Plate {
            damping_n_s_per_m: -1.0,
            ..ok
        }
        .check()
        .unwrap_err();
        assert!(e.to_string().contains("plate damping -1 N s/m"), "{e}");
    }
}
