//! The `[design]` section of a design file: what the design loop sweeps and evaluates (its
//! serde mirror is [`crate::schema::DesignSectionFile`]).
//!
//! ```toml
//! [design]
//! sweep_gaps_um = [12.4, 25, 40, 62.4, 80, 100]   # magnetic sweep gaps, um (default: 6 gaps over the gap range)
//! sweep_currents_a = [0.0, 0.05, 0.1, 0.15, 0.2]  # magnetic sweep currents, A (default: 0 to 1.5 x operating current)
//! element_order = "quadratic"                       # "linear" or "quadratic" (default quadratic)
//! mesh_scale = 1.0                                  # factor on every mesh size of [mesh] (default 1; > 1 coarsens; 0.01 to 100)
//! ```

use super::DesignError;
use crate::mesh::Order;
use crate::schema::{DesignSectionFile, ElementOrder};

/// Validated design-loop settings (SI).
#[derive(Debug, Clone, serde::Serialize)]
pub struct DesignConfig {
    /// None: derived from the geometry's gap range.
    pub sweep_gaps_m: Option<Vec<f64>>,
    /// None: derived from the operating current.
    pub sweep_currents_a: Option<Vec<f64>>,
    /// Element order of the magnetostatic solves (`element_order`; default quadratic).
    pub order: Order,
    /// Factor on all mesh sizes (1 = as the `[mesh]` section says), applied on top of
    /// `mesh.refine`.
    pub mesh_scale: crate::geometry::MeshScale,
}

impl DesignConfig {
    /// Validates the `[design]` section (defaults when absent); errors name `file` and the key.
    pub fn from_section(
        section: Option<&DesignSectionFile>,
        file: &str,
    ) -> Result<DesignConfig, DesignError> {
        let bad = |field: &str, problem: String| DesignError::Parameter {
            file: file.to_string(),
            path: format!("design.{field}"),
            problem,
        };
        let Some(d) = section else {
            return Ok(DesignConfig {
                sweep_gaps_m: None,
                sweep_currents_a: None,
                order: Order::Quadratic,
                mesh_scale: crate::geometry::MeshScale::ONE,
            });
        };
        let sweep = |key: &str, xs: &Option<Vec<f64>>, positive_needed: bool| {
            let Some(xs) = xs else {
                return Ok(None);
            };
            if xs.len() < 2 {
                return Err(bad(key, "needs at least 2 values".into()));
            }
            for w in xs.windows(2) {
                if w[1] <= w[0] || w[1].is_nan() {
                    return Err(bad(
                        key,
                        format!("must be strictly increasing ({} then {})", w[0], w[1]),
                    ));
                }
            }
            if xs
                .iter()
                .any(|x| !x.is_finite() || (positive_needed && *x <= 0.0) || *x < 0.0)
            {
                return Err(bad(
                    key,
                    "values must be finite and positive (currents >= 0)".into(),
                ));
            }
            if xs.len() > 64 {
                return Err(bad(key, format!("{} values; at most 64", xs.len())));
            }
            Ok(Some(xs.clone()))
        };
        let gaps_um = sweep("sweep_gaps_um", &d.sweep_gaps_um, true)?;
        let currents = sweep("sweep_currents_a", &d.sweep_currents_a, false)?;
        let mesh_scale = match d.mesh_scale {
            None => crate::geometry::MeshScale::ONE,
            Some(x) => crate::geometry::MeshScale::new(x).map_err(|e| bad("mesh_scale", e))?,
        };
        Ok(DesignConfig {
            sweep_gaps_m: gaps_um.map(|g| g.iter().map(|g| g * 1e-6).collect()),
            sweep_currents_a: currents,
            order: match d.element_order {
                Some(ElementOrder::Linear) => Order::Linear,
                Some(ElementOrder::Quadratic) | None => Order::Quadratic,
            },
            mesh_scale,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::schema::DesignFile;

    fn config(text: &str, file: &str) -> Result<DesignConfig, crate::Error> {
        let doc =
            DesignFile::from_text(text, file).map_err(crate::geometry::GeometryError::from)?;
        Ok(DesignConfig::from_section(doc.design.as_ref(), file)?)
    }

    #[test]
    fn defaults_without_section_and_values_with_it() {
        let c = config("", "f").unwrap();
        assert!(c.sweep_gaps_m.is_none() && c.order == Order::Quadratic);
        let c = config(
            "[design]\nsweep_gaps_um = [10, 62.4]\nelement_order = \"linear\"\n",
            "f",
        )
        .unwrap();
        let g = c.sweep_gaps_m.unwrap();
        assert!(
            g.len() == 2 && (g[0] - 10e-6).abs() < 1e-18 && (g[1] - 62.4e-6).abs() < 1e-18,
            "{g:?}"
        );
        assert_eq!(c.order, Order::Linear);
    }

    #[test]
    fn bad_design_sections_name_the_field() {
        for (text, field) in [
            (
                "[design]\nsweep_gaps_um = [10, 5]\n",
                "design.sweep_gaps_um",
            ),
            ("[design]\nsweep_gaps_um = [0, 5]\n", "design.sweep_gaps_um"),
            (
                "[design]\nsweep_currents_a = [0.1]\n",
                "design.sweep_currents_a",
            ),
            ("[design]\nelement_order = \"cubic\"\n", "cubic"),
            ("[design]\nfoo = 1\n", "foo"),
            ("[design]\nmesh_scale = 0.0\n", "design.mesh_scale"),
        ] {
            let e = config(text, "g.toml").unwrap_err().to_string();
            assert!(e.contains(field) && e.contains("g.toml"), "{e}");
        }
    }
}
