//! Contact force versus current against measured points (the paper's Fig. 13 form), and the
//! least-squares fit of named uncertain geometry-file values (e.g. the effective gap) to them.
//!
//! The model force at a current is the mechanics stage's contact force (magnetic force at the
//! contact by the file's Eq. 10 reading, minus the spring force) on the design's one magnetic
//! model ([`super::model`]; a current outside its domain is a direct solve on its mesh).
//! Fitting builds the model again for every parameter trial, so its cost is (parameters + 1)
//! models per Levenberg-Marquardt iteration.

use super::fit::{levenberg_marquardt, FitResult, FitSettings};
use super::input::DesignInput;
use super::measured::Measured;
use super::{params, DesignError};
use crate::geometry::Geometry;
use serde::Serialize;
use toml::Table;

/// One compared point.
#[derive(Debug, Clone, Serialize)]
pub struct ForcePoint {
    /// Current of the measured point, A.
    pub current_a: f64,
    /// Measured contact force, N.
    pub measured_n: f64,
    /// Contact force computed by the model at that current, N.
    pub computed_n: f64,
    /// Bound on `computed_n` from the magnetic model (discretisation and interpolation), N.
    pub computed_bound_n: f64,
    /// computed - measured, N.
    pub error_n: f64,
    /// (computed - measured) / measured (None when the measured force is 0).
    pub relative_error: Option<f64>,
}

/// The comparison (and, when asked, the fit).
#[derive(Debug, Clone, Serialize)]
pub struct ForceCheck {
    /// The measured points with the model's force beside each.
    pub points: Vec<ForcePoint>,
    /// Root mean square of `error_n` over the points, N.
    pub rms_error_n: f64,
    /// Largest |`error_n`| over the points, N.
    pub max_abs_error_n: f64,
    /// Fitted parameters, in the order asked, with the fit's result; the points above are then
    /// at the fitted values.
    pub fitted: Option<FittedParams>,
    /// The computed curve (at the fitted values when fitted): 13 currents from 0 to the largest
    /// measured current, A, and the contact force there, N (for the plot, with the points).
    pub curve_currents_a: Vec<f64>,
    /// Contact force at each of `curve_currents_a`, N.
    pub curve_force_n: Vec<f64>,
}

/// The result of fitting named geometry-file values to the measured points (`--fit`).
#[derive(Debug, Clone, Serialize)]
pub struct FittedParams {
    /// Dotted paths of the fitted values ([`super::params`]), in the order asked.
    pub paths: Vec<String>,
    /// The file's value of each path before the fit (file units, e.g. um for `gap.nominal_um`).
    pub initial: Vec<f64>,
    /// The Levenberg-Marquardt result: fitted values (file units), standard errors, residual.
    pub fit: FitResult,
    /// Per parameter: "hit lower bound" or "hit upper bound" (with the file validator's
    /// reason) when the fitted value sits on the edge of the values the file accepts, so the
    /// fit could not go further; None inside.
    pub bound_hit: Vec<Option<String>>,
}

/// Whether `path` at its fitted value `v` (in the fitted document `raw`) sits on the edge of
/// the file's valid range: a step of 1e-3 of max(|v|, |initial|) down or up is refused by the
/// file validator. Returns "hit lower bound (reason)" or "hit upper bound (reason)".
pub fn validity_bound(raw: &Table, file: &str, path: &str, v: f64, initial: f64) -> Option<String> {
    let d = 1e-3 * v.abs().max(initial.abs()).max(1e-12);
    for (side, x) in [("lower", v - d), ("upper", v + d)] {
        let mut t = raw.clone();
        let refused = match params::set(&mut t, path, x, file) {
            Err(e) => Some(e.to_string()),
            Ok(()) => DesignInput::from_table(t, file)
                .err()
                .map(|e| e.to_string()),
        };
        if let Some(why) = refused {
            return Some(format!("hit {side} bound: {path} = {x} is refused ({why})"));
        }
    }
    None
}

/// Contact force (N) and its bound (N) at each current of `currents_a` for the design in
/// `raw`, its start mesh scaled by `mesh_scale` on top of the file's `[design] mesh_scale`.
pub fn contact_forces(
    raw: &Table,
    file: &str,
    mesh_scale: crate::geometry::MeshScale,
    currents_a: &[f64],
) -> Result<Vec<(f64, f64)>, crate::Error> {
    let mut input = DesignInput::from_table(raw.clone(), file)?;
    if mesh_scale != crate::geometry::MeshScale::ONE {
        let f = input.design.mesh_scale.get() * mesh_scale.get();
        input.design.mesh_scale =
            crate::geometry::MeshScale::new(f).map_err(|problem| DesignError::Argument {
                arg: "--mesh-scale".into(),
                problem,
            })?;
    }
    let (model, _) = super::model::build(&input, None, &|| {})?;
    let mech = &input.mechanics;
    currents_a
        .iter()
        .map(|&i| {
            if i == 0.0 {
                // No current, no magnetic force: the spring alone (the mechanics stage needs I > 0).
                let k = mech
                    .axial_stiffness_override_n_per_m
                    .map_or_else(|| mech.spring.stiffness().map(|s| s.axial_n_per_m), Ok)?;
                Ok((-k * mech.contact.clearance_m, 0.0))
            } else {
                Ok(crate::mechanics::evaluate::contact_force(
                    mech,
                    model.as_ref(),
                    i,
                )?)
            }
        })
        .collect()
}

fn compare(measured: &[Measured], computed: &[f64]) -> (Vec<ForcePoint>, f64, f64) {
    let points: Vec<ForcePoint> = measured
        .iter()
        .zip(computed)
        .map(|(m, &c)| ForcePoint {
            current_a: m.current_a,
            measured_n: m.force_n,
            computed_n: c,
            computed_bound_n: 0.0,
            error_n: c - m.force_n,
            relative_error: (m.force_n != 0.0).then(|| (c - m.force_n) / m.force_n),
        })
        .collect();
    let rms = (points.iter().map(|p| p.error_n * p.error_n).sum::<f64>()
        / points.len().max(1) as f64)
        .sqrt();
    let max = points.iter().map(|p| p.error_n.abs()).fold(0.0, f64::max);
    (points, rms, max)
}

/// Compares, and fits `fit_paths` when given.
pub fn check_force(
    geom: &Geometry,
    measured: &[Measured],
    fit_paths: &[String],
    mesh_scale: crate::geometry::MeshScale,
) -> Result<ForceCheck, crate::Error> {
    let file = geom.source.clone();
    let currents: Vec<f64> = measured.iter().map(|m| m.current_a).collect();
    let mut raw = geom.raw.clone();
    let mut fitted = None;
    if !fit_paths.is_empty() {
        if fit_paths.len() > measured.len() {
            return Err(DesignError::Argument {
                arg: "--fit".into(),
                problem: format!(
                    "{} parameters cannot be fitted to {} measured points",
                    fit_paths.len(),
                    measured.len()
                ),
            }
            .into());
        }
        let initial = fit_paths
            .iter()
            .map(|p| params::get(&raw, p, &file))
            .collect::<Result<Vec<_>, _>>()?;
        let base = raw.clone();
        let residuals = |p: &[f64]| -> Option<Vec<f64>> {
            let mut t = base.clone();
            for (path, v) in fit_paths.iter().zip(p) {
                params::set(&mut t, path, *v, &file).ok()?;
            }
            let f = contact_forces(&t, &file, mesh_scale, &currents).ok()?;
            Some(
                f.iter()
                    .zip(measured)
                    .map(|(c, m)| c.0 - m.force_n)
                    .collect(),
            )
        };
        let settings = FitSettings {
            max_iterations: 20,
            rel_tolerance: 1e-6,
            fd_step: 1e-3,
        };
        let fit = levenberg_marquardt(residuals, &initial, &settings).ok_or_else(|| {
            DesignError::Stage {
                stage: "check-force fit".into(),
                problem: "the model could not be evaluated at the initial parameter values".into(),
            }
        })?;
        for (path, v) in fit_paths.iter().zip(&fit.params) {
            params::set(&mut raw, path, *v, &file)?;
        }
        let bound_hit = fit_paths
            .iter()
            .zip(&fit.params)
            .zip(&initial)
            .map(|((path, &v), &v0)| validity_bound(&raw, &file, path, v, v0))
            .collect();
        fitted = Some(FittedParams {
            paths: fit_paths.to_vec(),
            initial,
            fit,
            bound_hit,
        });
    }
    let i_max = currents.iter().cloned().fold(0.0, f64::max);
    let curve_currents_a: Vec<f64> = (0..13).map(|k| i_max * k as f64 / 12.0).collect();
    let mut all = currents.clone();
    all.extend(&curve_currents_a);
    let computed_all = contact_forces(&raw, &file, mesh_scale, &all)?;
    let (computed, curve) = computed_all.split_at(currents.len());
    let values: Vec<f64> = computed.iter().map(|c| c.0).collect();
    let (mut points, rms_error_n, max_abs_error_n) = compare(measured, &values);
    for (p, c) in points.iter_mut().zip(computed) {
        p.computed_bound_n = c.1;
    }
    Ok(ForceCheck {
        points,
        rms_error_n,
        max_abs_error_n,
        fitted,
        curve_currents_a,
        curve_force_n: curve.iter().map(|c| c.0).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fitted_value_on_the_edge_of_the_files_range_is_named_as_a_bound() {
        let raw: Table = crate::design::validation::PROTOTYPE_TOML.parse().unwrap();
        let f = "prototype.toml";
        // contact.clearance_um must be positive: a fit that drove 50 um to 1e-9 um sits on the
        // lower edge; 25 um is inside.
        let mut t = raw.clone();
        params::set(&mut t, "contact.clearance_um", 1e-9, f).unwrap();
        let hit = validity_bound(&t, f, "contact.clearance_um", 1e-9, 50.0);
        let hit = hit.expect("on the lower edge");
        assert!(hit.starts_with("hit lower bound"), "{hit}");
        assert!(hit.contains("clearance_um"), "{hit}");
        params::set(&mut t, "contact.clearance_um", 25.0, f).unwrap();
        assert_eq!(
            validity_bound(&t, f, "contact.clearance_um", 25.0, 50.0),
            None
        );
    }

    #[test]
    fn comparison_errors_are_signed_and_relative() {
        let m = [
            Measured {
                current_a: 0.1,
                force_n: 1.0,
            },
            Measured {
                current_a: 0.0,
                force_n: 0.0,
            },
        ];
        let (p, rms, max) = compare(&m, &[1.1, -0.1]);
        assert!((p[0].error_n - 0.1).abs() < 1e-12);
        assert!((p[0].relative_error.unwrap() - 0.1).abs() < 1e-12);
        assert!(p[1].relative_error.is_none());
        assert!((rms - 0.1).abs() < 1e-12 && (max - 0.1).abs() < 1e-12);
    }
}
