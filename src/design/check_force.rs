//! Contact force versus current against measured points (the paper's Fig. 13 form), and the
//! least-squares fit of named uncertain geometry-file values (e.g. the effective gap) to them.
//!
//! The model force at a current is Eq. 10, F = K(z) (N I)^2 / (2 mu0) - k z, read one way for
//! the whole curve: the file's `contact.eq10_reading` fixes which gap the magnetic term is
//! taken at and which deflection the spring term uses, at every current including I = 0
//! (where the magnetic term vanishes and only the spring term is left). The load cell reads a
//! contact force only while the plate presses on it: where Eq. 10 gives a force <= 0 there is
//! **no contact** and the contact force is 0, never negative ([`ForcePoint::contact`]).
//!
//! The values come from the design's one magnetic model ([`super::model`]; a current outside
//! its domain is a direct solve on its mesh), each with the model's bound. Fitting builds the
//! model again for every parameter trial, so its cost is (parameters + 1) models per
//! Levenberg-Marquardt iteration; `progress` is told each model build and each accepted
//! iteration.

use super::fit::{levenberg_marquardt_observed, FitResult, FitSettings, LmIteration};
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
    /// Contact force computed by the model at that current, N: Eq. 10 where it is positive,
    /// 0 where there is no contact (never negative).
    pub computed_n: f64,
    /// Bound on `computed_n` from the magnetic model (discretisation and interpolation), N.
    pub computed_bound_n: f64,
    /// True when Eq. 10 gives a positive force, i.e. the plate presses on the carriage.
    pub contact: bool,
    /// Eq. 10's magnetic minus spring force by the file's reading, N: the contact force where
    /// positive; <= 0 means the spring holds the plate off the carriage (no contact).
    pub eq10_balance_n: f64,
    /// computed - measured, N.
    pub error_n: f64,
    /// (computed - measured) / measured (None when the measured force is 0).
    pub relative_error: Option<f64>,
}

/// The comparison (and, when asked, the fit).
#[derive(Debug, Clone, Serialize)]
pub struct ForceCheck {
    /// The file's reading of Eq. 10, used for every point and the whole curve.
    pub eq10_reading: crate::mechanics::input::Eq10Reading,
    /// The measured points with the model's force beside each.
    pub points: Vec<ForcePoint>,
    /// Root mean square of `error_n` over the points, N.
    pub rms_error_n: f64,
    /// Largest |`error_n`| over the points, N.
    pub max_abs_error_n: f64,
    /// Fitted parameters, in the order asked, with the fit's result; the points above are then
    /// at the fitted values.
    pub fitted: Option<FittedParams>,
    /// The computed curve (at the fitted values when fitted): 25 currents from 0 to the largest
    /// measured current, A (for the plot, with the points).
    pub curve_currents_a: Vec<f64>,
    /// Contact force at each of `curve_currents_a`, N (0 where there is no contact).
    pub curve_force_n: Vec<f64>,
    /// Smallest current of the curve with contact, A (None: no contact up to the largest
    /// measured current).
    pub first_contact_current_a: Option<f64>,
}

/// Points of the computed curve.
pub const CURVE_POINTS: usize = 25;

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
    /// The starting point and every accepted iteration (as printed while fitting).
    pub history: Vec<LmIteration>,
}

/// What `check-force` reports while it runs.
pub enum Progress<'a> {
    /// A magnetic sweep (one model evaluation) starts; its count from 1.
    Sweep(usize),
    /// The fit accepted an iteration (0: the starting point).
    Iteration(&'a LmIteration),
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

/// Eq. 10 (the file's reading: magnetic minus spring force, N, may be <= 0) at each current of
/// `currents_a` for the design in `raw`, with the reading used.
pub fn eq10_forces(
    raw: &Table,
    file: &str,
    mesh_scale: crate::geometry::MeshScale,
    currents_a: &[f64],
) -> Result<(Vec<(f64, f64)>, crate::mechanics::input::Eq10Reading), crate::Error> {
    let mut input = DesignInput::from_table(raw.clone(), file)?;
    input.design.mesh_scale =
        input
            .design
            .mesh_scale
            .then(mesh_scale.get())
            .map_err(|problem| DesignError::Argument {
                arg: "--mesh-scale".into(),
                problem,
            })?;
    let (model, _) = super::model::build(&input, None, &|| {})?;
    let mech = &input.mechanics;
    // At I = 0 the model's force is exactly 0 (F = I^2 k), so Eq. 10 is its spring term in the
    // file's reading, the same formula as at every other current.
    let forces = currents_a
        .iter()
        .map(|&i| crate::mechanics::evaluate::contact_force(mech, model.as_ref(), i))
        .collect::<Result<Vec<_>, _>>()?;
    Ok((forces, mech.contact.eq10_reading))
}

/// The contact force of an Eq. 10 value: itself where positive, 0 (no contact) elsewhere.
pub fn contact_force(eq10_n: f64) -> f64 {
    eq10_n.max(0.0)
}

fn compare(measured: &[Measured], eq10: &[(f64, f64)]) -> (Vec<ForcePoint>, f64, f64) {
    let points: Vec<ForcePoint> = measured
        .iter()
        .zip(eq10)
        .map(|(m, &(e, bound))| {
            let c = contact_force(e);
            ForcePoint {
                current_a: m.current_a,
                measured_n: m.force_n,
                computed_n: c,
                computed_bound_n: bound,
                contact: e > 0.0,
                eq10_balance_n: e,
                error_n: c - m.force_n,
                relative_error: (m.force_n != 0.0).then(|| (c - m.force_n) / m.force_n),
            }
        })
        .collect();
    let rms = (points.iter().map(|p| p.error_n * p.error_n).sum::<f64>()
        / points.len().max(1) as f64)
        .sqrt();
    let max = points.iter().map(|p| p.error_n.abs()).fold(0.0, f64::max);
    (points, rms, max)
}

/// Fits `fit_paths` of `raw` to the measured points; `raw` is left at the fitted values.
fn fit(
    raw: &mut Table,
    file: &str,
    measured: &[Measured],
    fit_paths: &[String],
    mesh_scale: crate::geometry::MeshScale,
    progress: &mut dyn FnMut(Progress),
) -> Result<FittedParams, crate::Error> {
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
    let currents: Vec<f64> = measured.iter().map(|m| m.current_a).collect();
    let initial = fit_paths
        .iter()
        .map(|p| params::get(raw, p, file))
        .collect::<Result<Vec<_>, _>>()?;
    let base = raw.clone();
    let sweeps = std::cell::Cell::new(0usize);
    let progress = std::cell::RefCell::new(progress);
    let residuals = |p: &[f64]| -> Option<Vec<f64>> {
        let mut t = base.clone();
        for (path, v) in fit_paths.iter().zip(p) {
            params::set(&mut t, path, *v, file).ok()?;
        }
        sweeps.set(sweeps.get() + 1);
        (progress.borrow_mut())(Progress::Sweep(sweeps.get()));
        let (f, _) = eq10_forces(&t, file, mesh_scale, &currents).ok()?;
        Some(
            f.iter()
                .zip(measured)
                .map(|(e, m)| contact_force(e.0) - m.force_n)
                .collect(),
        )
    };
    let settings = FitSettings {
        max_iterations: 20,
        rel_tolerance: 1e-6,
        fd_step: 1e-3,
    };
    let mut history = Vec::new();
    let mut on_iteration = |it: &LmIteration| {
        history.push(it.clone());
        (progress.borrow_mut())(Progress::Iteration(it));
    };
    let fit = levenberg_marquardt_observed(residuals, &initial, &settings, &mut on_iteration)
        .ok_or_else(|| DesignError::Stage {
            stage: "check-force fit".into(),
            problem: "the model could not be evaluated at the initial parameter values".into(),
        })?;
    for (path, v) in fit_paths.iter().zip(&fit.params) {
        params::set(raw, path, *v, file)?;
    }
    let bound_hit = fit_paths
        .iter()
        .zip(&fit.params)
        .zip(&initial)
        .map(|((path, &v), &v0)| validity_bound(raw, file, path, v, v0))
        .collect();
    Ok(FittedParams {
        paths: fit_paths.to_vec(),
        initial,
        fit,
        bound_hit,
        history,
    })
}

/// Compares, and fits `fit_paths` when given; `progress` is told every magnetic sweep and
/// every accepted fit iteration.
pub fn check_force(
    geom: &Geometry,
    measured: &[Measured],
    fit_paths: &[String],
    mesh_scale: crate::geometry::MeshScale,
    progress: &mut dyn FnMut(Progress),
) -> Result<ForceCheck, crate::Error> {
    let file = geom.source.clone();
    let currents: Vec<f64> = measured.iter().map(|m| m.current_a).collect();
    let mut raw = geom.raw.clone();
    let mut sweeps = 0;
    let fitted = if fit_paths.is_empty() {
        None
    } else {
        let mut count = |p: Progress| {
            if let Progress::Sweep(k) = p {
                sweeps = k;
            }
            progress(p)
        };
        Some(fit(
            &mut raw, &file, measured, fit_paths, mesh_scale, &mut count,
        )?)
    };
    let i_max = currents.iter().cloned().fold(0.0, f64::max);
    let n = CURVE_POINTS - 1;
    let curve_currents_a: Vec<f64> = (0..=n).map(|k| i_max * k as f64 / n as f64).collect();
    let mut all = currents.clone();
    all.extend(&curve_currents_a);
    progress(Progress::Sweep(sweeps + 1));
    let (eq10_all, eq10_reading) = eq10_forces(&raw, &file, mesh_scale, &all)?;
    let (eq10, curve) = eq10_all.split_at(currents.len());
    let (points, rms_error_n, max_abs_error_n) = compare(measured, eq10);
    let first_contact_current_a = curve_currents_a
        .iter()
        .zip(curve)
        .find(|(_, &(e, _))| e > 0.0)
        .map(|(i, _)| *i);
    Ok(ForceCheck {
        eq10_reading,
        points,
        rms_error_n,
        max_abs_error_n,
        fitted,
        curve_currents_a,
        curve_force_n: curve.iter().map(|&(e, _)| contact_force(e)).collect(),
        first_contact_current_a,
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
        let (p, rms, max) = compare(&m, &[(1.1, 0.0), (-0.1, 0.0)]);
        assert!((p[0].error_n - 0.1).abs() < 1e-12);
        assert!((p[0].relative_error.unwrap() - 0.1).abs() < 1e-12);
        assert!(p[1].relative_error.is_none());
        // Eq. 10 below zero is no contact: a contact force of 0, never negative
        assert!(!p[1].contact && p[1].computed_n == 0.0 && p[1].eq10_balance_n == -0.1);
        assert!(p[0].contact && p[0].computed_n == 1.1);
        assert!((rms - 0.1 / 2f64.sqrt()).abs() < 1e-12 && (max - 0.1).abs() < 1e-12);
    }
}
