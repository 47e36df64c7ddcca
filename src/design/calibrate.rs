//! `stiffact calibrate`: bounded least squares of named geometry-file values (any number of the
//! file, gap-dependent coordinates included, see [`super::params`]) against several kinds of
//! target at once, with standard errors, correlations and identifiability warnings, and the
//! calibrated geometry file written with every fitted value marked.
//!
//! Targets (`--target NAME=VALUE[+-SIGMA][@CONDITION]`):
//!
//! | NAME | quantity | condition | needs |
//! |---|---|---|---|
//! | `contact_force_n` | contact force by the file's `contact.eq10_reading`, N | `@0.15A` (default: `drive.contact_current_a`) | one FEM solve |
//! | `magnetic_force_n` | magnetic force on the moving part, N | `@62.4um,0.15A` (defaults: rest gap, contact current) | one FEM solve |
//! | `inductance_h` | lambda / I, H | as `magnetic_force_n` | one FEM solve |
//! | `f1_hz` | engaged first resonance of the carriage, Hz | none (at the contact current) | one FEM solve (the contact force sets the contact) |
//! | `spring_k_n_per_m` | out-of-plane spring stiffness used by the mechanics, N/m | none | frame model only |
//! | `operating_time_s` | voltage step to contact with the static magnetic map, s | none | a 6 x 6 FEM map and the transient |
//! | `operating_time_transient_s` | voltage step (`[drive]`) to contact by the eddy-current transient, s | none | one transient with eddy currents (mesh scale max(`mesh_scale`, [`super::transient::transient_mesh_scale`]), ~3 s) |
//!
//! `--measured FILE.csv` (`current_a,force_n`) adds one `contact_force_n` target per row.
//! SIGMA defaults to half a unit of VALUE's last printed digit (`1.24` -> 0.005, `930` -> 0.5):
//! the precision the number was given with. Residuals are (model - target) / SIGMA, and the
//! standard errors are that precision propagated through the Jacobian, (J^T J)^-1.
//!
//! The FEM solves of the fit use `mesh_scale` (default 2: the design mesh coarsened twofold,
//! quadratic elements); the targets are then re-evaluated once at `verify_mesh_scale` (default 1,
//! the design mesh) and both are reported, so the coarse mesh's error is measured, not assumed.
//!
//! This file runs the fit and reports it; `calibrate/request.rs` parses the targets and the
//! fitted values, `calibrate/values.rs` computes the model value of every target for one set
//! of file values, and `calibrate/file.rs` writes the calibrated file. `values.rs` uses
//! `request.rs`; the others use only this file.

mod file;
mod request;
mod values;

pub use file::{calibrated_file, mark_value};
pub use request::{printed_half_unit, FitParam, Request, Target, TargetKind};
pub use values::model_values;

use super::fit::{bounded_levenberg_marquardt, identifiability, BoundedSettings, LmIteration};
use super::{params, DesignError};
use crate::geometry::Geometry;
use serde::Serialize;
use toml::Table;

/// Result for one parameter.
#[derive(Debug, Clone, Serialize)]
pub struct ParamResult {
    /// The parameter's path in the file.
    pub path: String,
    /// The file's value.
    pub initial: f64,
    /// The fitted value.
    pub value: f64,
    /// Standard error from the targets' sigmas (None: not identifiable).
    pub std_error: Option<f64>,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// The fit ended on a bound (within 1e-9 of the range).
    pub at_bound: bool,
    /// "hit lower bound" or "hit upper bound" when the fit ended on one (None inside).
    pub bound_hit: Option<String>,
}

/// Result for one target.
#[derive(Debug, Clone, Serialize)]
pub struct TargetResult {
    /// The target as given.
    pub label: String,
    /// What it measures.
    pub kind: TargetKind,
    /// The target value.
    pub target: f64,
    /// Its uncertainty, same unit.
    pub sigma: f64,
    /// The model value at the file's parameters, fit mesh.
    pub initial: f64,
    /// At the fitted parameters, fit mesh.
    pub fitted: f64,
    /// (fitted - target) / target.
    pub relative_error: f64,
    /// At the fitted parameters on the verification mesh.
    pub verified: Option<f64>,
    /// (verified - target) / target.
    pub verified_relative_error: Option<f64>,
}

/// The calibration.
#[derive(Debug, Clone, Serialize)]
pub struct Calibration {
    /// The calibrated file.
    pub source: String,
    /// Per fitted parameter.
    pub params: Vec<ParamResult>,
    /// Per target.
    pub targets: Vec<TargetResult>,
    /// Correlation of the parameters (None: not identifiable).
    pub correlation: Option<Vec<Vec<f64>>>,
    /// Singular values of the scaled Jacobian.
    pub singular_values: Vec<f64>,
    /// Their ratio, largest over smallest.
    pub condition_number: f64,
    /// Identifiability and bound warnings.
    pub warnings: Vec<String>,
    /// Levenberg-Marquardt iterations done.
    pub iterations: usize,
    /// The fit met its stopping test (not the iteration limit) and every target within
    /// [`crate::limits::flags::TARGET_MISS_SIGMA`] of its sigmas (`stiffact calibrate` exits 1
    /// otherwise, writing no file).
    pub converged: bool,
    /// The largest |fitted - VALUE| / SIGMA over the targets (fit mesh).
    pub worst_miss_sigma: f64,
    /// Why the fit stopped.
    pub stop: String,
    /// Cost and parameters per iteration.
    pub history: Vec<LmIteration>,
    /// Mesh scale of the fit's FEM solves.
    pub mesh_scale: f64,
    /// Mesh scale of the final check (None: none).
    pub verify_mesh_scale: Option<f64>,
    /// Wall time of the calibration, s.
    pub elapsed_s: f64,
}

fn arg_err(arg: &str, problem: String) -> crate::Error {
    DesignError::Argument {
        arg: arg.into(),
        problem,
    }
    .into()
}

/// Runs the calibration; returns it and the calibrated file table.
pub fn calibrate(
    geom: &Geometry,
    req: &Request,
    on_iteration: &mut dyn FnMut(&LmIteration),
) -> Result<(Calibration, Table), crate::Error> {
    let t0 = std::time::Instant::now();
    check_request(req)?;
    let file = geom.source.clone();
    let base = geom.raw.clone();
    let (initial, start_notes) = initial_values(&base, req, &file)?;
    let with = |p: &[f64]| with_params(&base, &req.params, p, &file);
    // The model at the start must evaluate: report its error rather than a generic one.
    let start = model_values(&with(&initial)?, &file, &req.targets, req.mesh_scale)?;
    let residuals = |p: &[f64]| -> Option<Vec<f64>> {
        let t = with(p).ok()?;
        let v = model_values(&t, &file, &req.targets, req.mesh_scale).ok()?;
        Some(weighted_residuals(&req.targets, &v))
    };
    let lo: Vec<f64> = req.params.iter().map(|p| p.lo).collect();
    let hi: Vec<f64> = req.params.iter().map(|p| p.hi).collect();
    let settings = BoundedSettings {
        max_iterations: req.max_iterations,
        ..BoundedSettings::default()
    };
    let fit = bounded_levenberg_marquardt(residuals, &initial, &lo, &hi, &settings, on_iteration)
        .ok_or_else(|| DesignError::Stage {
        stage: "calibrate".into(),
        problem: "the model could not be evaluated at the initial values".into(),
    })?;
    let names: Vec<String> = req.params.iter().map(|p| p.path.clone()).collect();
    let id = identifiability(&fit.jacobian, &param_scales(req, &fit.params), &names);
    let raw = with(&fit.params)?;
    let fitted_vals: Vec<f64> = fit
        .residuals
        .iter()
        .zip(&req.targets)
        .map(|(r, t)| t.value + r * t.sigma)
        .collect();
    let verified = match req.verify_mesh_scale {
        Some(s) if s != req.mesh_scale => Some(model_values(&raw, &file, &req.targets, s)?),
        Some(_) => Some(fitted_vals.clone()),
        None => None,
    };
    let mut warnings = start_notes;
    warnings.extend(id.warnings.iter().cloned());
    let params_out = param_results(req, &fit.params, &initial, &id, &mut warnings);
    let values = TargetValues {
        start: &start,
        fitted: &fitted_vals,
        verified: verified.as_deref(),
    };
    let worst_miss_sigma = fit.residuals.iter().fold(0.0f64, |m, r| m.max(r.abs()));
    let targets_met = crate::limits::flags::TARGET_MISS_SIGMA.accepts(worst_miss_sigma);
    if !targets_met {
        warnings.extend(missed_targets(&req.targets, &fit.residuals));
    }
    Ok((
        Calibration {
            source: file,
            params: params_out,
            targets: target_results(&req.targets, &values),
            correlation: id.correlation,
            singular_values: id.singular_values,
            condition_number: id.condition_number,
            warnings,
            iterations: fit.iterations,
            converged: fit.converged && targets_met,
            worst_miss_sigma,
            stop: fit.stop,
            history: fit.history,
            mesh_scale: req.mesh_scale,
            verify_mesh_scale: req.verify_mesh_scale,
            elapsed_s: t0.elapsed().as_secs_f64(),
        },
        raw,
    ))
}

/// The warning for each target the fit missed by more than the accepted weighted residual.
fn missed_targets(targets: &[Target], residuals: &[f64]) -> Vec<String> {
    let miss = &crate::limits::flags::TARGET_MISS_SIGMA;
    let mut out = Vec::new();
    for (r, t) in residuals.iter().zip(targets) {
        if !miss.accepts(*r) {
            out.push(format!(
                "target {} missed by {:.3e} sigma ({} +- {}, fitted {}): {}",
                t.label,
                r.abs(),
                t.value,
                t.sigma,
                t.value + r * t.sigma,
                miss.why
            ));
        }
    }
    out
}

/// At least one target and one parameter, valid mesh scales.
fn check_request(req: &Request) -> Result<(), crate::Error> {
    if req.targets.is_empty() {
        return Err(arg_err("--target", "at least one target is needed".into()));
    }
    if req.params.is_empty() {
        return Err(arg_err("--fit", "at least one parameter is needed".into()));
    }
    for (k, p) in req.params.iter().enumerate() {
        if req.params[..k].iter().any(|q| q.path == p.path) {
            return Err(arg_err(
                &format!("--fit {}", p.path),
                "given twice: each file value is fitted once".into(),
            ));
        }
    }
    for s in std::iter::once(req.mesh_scale).chain(req.verify_mesh_scale) {
        crate::geometry::MeshScale::new(s).map_err(|e| arg_err("--mesh-scale", e))?;
    }
    Ok(())
}

/// The starting value of every fitted parameter: the file's value, or the nearest end of its
/// range when the file's value lies outside it (a range written from physics, e.g. a joint gap
/// of 1-50 um, need not hold a reconstruction's round value); each such start is named in
/// the returned notes.
fn initial_values(
    base: &Table,
    req: &Request,
    file: &str,
) -> Result<(Vec<f64>, Vec<String>), crate::Error> {
    let mut initial = Vec::new();
    let mut notes = Vec::new();
    for p in &req.params {
        let v = params::get(base, &p.path, file)?;
        let start = v.clamp(p.lo, p.hi);
        if start != v {
            notes.push(format!(
                "{}: the file's value {v} lies outside the range [{}, {}]; the fit starts at {start}",
                p.path, p.lo, p.hi
            ));
        }
        initial.push(start);
    }
    Ok((initial, notes))
}

/// The file table `base` with the parameters set to `values`.
fn with_params(
    base: &Table,
    params_: &[FitParam],
    values: &[f64],
    file: &str,
) -> Result<Table, crate::Error> {
    let mut t = base.clone();
    for (fp, v) in params_.iter().zip(values) {
        params::set(&mut t, &fp.path, *v, file)?;
    }
    Ok(t)
}

/// (model - target) / sigma per target.
fn weighted_residuals(targets: &[Target], vals: &[f64]) -> Vec<f64> {
    vals.iter()
        .zip(targets)
        .map(|(v, t)| (v - t.value) / t.sigma)
        .collect()
}

/// Each parameter's scale for the identifiability analysis: its range, else its value (else 1).
fn param_scales(req: &Request, values: &[f64]) -> Vec<f64> {
    req.params
        .iter()
        .zip(values)
        .map(|(p, v)| {
            let r = p.hi - p.lo;
            if r.is_finite() {
                r
            } else if *v != 0.0 {
                v.abs()
            } else {
                1.0
            }
        })
        .collect()
}

/// The fitted parameters with their standard errors; a warning for each that ended on a bound.
fn param_results(
    req: &Request,
    values: &[f64],
    initial: &[f64],
    id: &super::fit::Identifiability,
    warnings: &mut Vec<String>,
) -> Vec<ParamResult> {
    req.params
        .iter()
        .enumerate()
        .map(|(j, p)| {
            let v = values[j];
            let tol = 1e-9 * (p.hi - p.lo);
            let at_bound = v <= p.lo + tol || v >= p.hi - tol;
            let side = if v <= p.lo + tol { "lower" } else { "upper" };
            if at_bound {
                warnings.push(format!(
                    "{} hit its {side} bound {} (the targets ask for a value outside [{}, {}])",
                    p.path,
                    if v <= p.lo + tol { p.lo } else { p.hi },
                    p.lo,
                    p.hi
                ));
            }
            ParamResult {
                path: p.path.clone(),
                initial: initial[j],
                value: v,
                std_error: id.covariance.as_ref().map(|c| c[j][j].max(0.0).sqrt()),
                lo: p.lo,
                hi: p.hi,
                at_bound,
                bound_hit: at_bound.then(|| format!("hit {side} bound")),
            }
        })
        .collect()
}

/// The model values of the targets at the start, at the fit and on the verification mesh.
struct TargetValues<'v> {
    start: &'v [f64],
    fitted: &'v [f64],
    verified: Option<&'v [f64]>,
}

fn target_results(targets: &[Target], v: &TargetValues) -> Vec<TargetResult> {
    targets
        .iter()
        .enumerate()
        .map(|(i, t)| TargetResult {
            label: t.label.clone(),
            kind: t.kind,
            target: t.value,
            sigma: t.sigma,
            initial: v.start[i],
            fitted: v.fitted[i],
            relative_error: (v.fitted[i] - t.value) / t.value,
            verified: v.verified.map(|v| v[i]),
            verified_relative_error: v.verified.map(|v| (v[i] - t.value) / t.value),
        })
        .collect()
}

/// Rounds to `digits` significant digits (for writing fitted values).
pub fn round_sig(v: f64, digits: i32) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let e = v.abs().log10().floor() as i32;
    let f = 10f64.powi(digits - 1 - e);
    (v * f).round() / f
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn printed_precision_is_half_a_unit_of_the_last_digit() {
        assert_eq!(printed_half_unit("1.24"), Some(0.005));
        assert_eq!(printed_half_unit("930"), Some(0.5));
        assert!((printed_half_unit("0.9e-3").unwrap() - 0.05e-3).abs() < 1e-18);
        assert_eq!(printed_half_unit("x"), None);
    }

    #[test]
    fn targets_parse_with_conditions_and_sigmas() {
        let t = Target::parse("contact_force_n=1.24@0.15A").unwrap();
        assert_eq!(t.kind, TargetKind::ContactForce);
        assert_eq!((t.value, t.sigma, t.current_a), (1.24, 0.005, Some(0.15)));
        let t = Target::parse("magnetic_force_n=1.55+-0.02@62.4um,0.15A").unwrap();
        assert_eq!(
            (t.sigma, t.gap_um, t.current_a),
            (0.02, Some(62.4), Some(0.15))
        );
        let t = Target::parse("f1_hz=930").unwrap();
        assert_eq!((t.kind, t.sigma), (TargetKind::F1, 0.5));
        for bad in [
            "f1=930",
            "f1_hz",
            "f1_hz=abc",
            "f1_hz=930@0.1A",
            "contact_force_n=1.24@62um",
            "contact_force_n=1.24@0.15",
            "contact_force_n=1.24+-0@0.15A",
            "magnetic_force_n=1@1A,2A",
        ] {
            assert!(Target::parse(bad).is_err(), "{bad} accepted");
        }
    }

    #[test]
    fn a_range_that_excludes_the_files_value_starts_the_fit_at_its_nearest_end() {
        // geometries/README.md's joint-gap range 0.701:0.750 (t = 1-50 um) against
        // prototype.toml's bobbin bottom 0.7 (no joint gap)
        let raw: Table = crate::design::validation::PROTOTYPE_TOML.parse().unwrap();
        let req = Request {
            targets: vec![Target::parse("contact_force_n=1.24@0.15A").unwrap()],
            params: vec![
                FitParam::parse("region.bobbin.rect.2=0.701:0.750").unwrap(),
                FitParam::parse("spring.arm_width_mm=1.0:2.0").unwrap(),
            ],
            mesh_scale: 2.0,
            verify_mesh_scale: None,
            max_iterations: 1,
        };
        let (start, notes) = initial_values(&raw, &req, "prototype.toml").unwrap();
        assert_eq!(start, vec![0.701, 1.5]);
        assert_eq!(notes.len(), 1);
        assert!(
            notes[0].contains("0.7") && notes[0].contains("starts at 0.701"),
            "{notes:?}"
        );
    }

    #[test]
    fn fit_params_parse_bounds() {
        let p = FitParam::parse("region.bobbin.rect.2=0.7:0.76").unwrap();
        assert_eq!((p.lo, p.hi), (0.7, 0.76));
        assert!(FitParam::parse("a=1:1").is_err());
        assert!(FitParam::parse("a=1").is_err());
        assert!(FitParam::parse("=1:2").is_err());
        // Without a range: the plausibility table's; a path it does not know needs one.
        assert!(FitParam::parse("a").is_err());
        let w = FitParam::parse("spring.arm_width_mm").unwrap();
        assert_eq!((w.lo, w.hi), (0.01, 100.0));
        assert!(FitParam::parse("spring.arm_width_mm=0:2").is_err());
        assert!(FitParam::parse("spring.arms").is_err());
    }

    #[test]
    fn calibrated_file_marks_and_replaces_values_keeping_gap_terms() {
        let text = "title = \"x\"\n[spring]\narm_width_mm = 1.5   # assumed\n\n[[region]]\nname = \"plate\"\nrect = [1.0, 7.5, \"3.2 + g\", \"3.9 + g\"] # plate\n";
        let cal = Calibration {
            source: "f".into(),
            params: vec![
                ParamResult {
                    path: "spring.arm_width_mm".into(),
                    initial: 1.5,
                    value: 1.4221234567,
                    std_error: Some(1e-4),
                    lo: 1.0,
                    hi: 2.0,
                    at_bound: false,
                    bound_hit: None,
                },
                ParamResult {
                    path: "region.plate.rect.2".into(),
                    initial: 3.2,
                    value: 3.25,
                    std_error: None,
                    lo: 3.0,
                    hi: 3.4,
                    at_bound: false,
                    bound_hit: None,
                },
            ],
            targets: vec![],
            correlation: None,
            singular_values: vec![],
            condition_number: 1.0,
            warnings: vec![],
            iterations: 1,
            converged: true,
            worst_miss_sigma: 0.0,
            stop: String::new(),
            history: vec![],
            mesh_scale: 2.0,
            verify_mesh_scale: None,
            elapsed_s: 0.0,
        };
        let out = calibrated_file(text, "f", &cal, "stiffact calibrate f").unwrap();
        let t: Table = out.parse().unwrap();
        assert_eq!(t["spring"]["arm_width_mm"].as_float(), Some(1.42212));
        assert_eq!(t["region"][0]["rect"][2].as_str(), Some("3.25 + g"));
        assert_eq!(out.matches("# CALIBRATED: ").count(), 2, "{out}");
        assert!(out.contains("assumed") && out.contains("plate"), "{out}");
    }
}
