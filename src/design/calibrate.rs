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

use super::fit::{bounded_levenberg_marquardt, identifiability, BoundedSettings, LmIteration};
use super::measured::Measured;
use super::{params, DesignError};
use crate::geometry::Geometry;
use crate::mechanics::input::Eq10Reading;
use serde::Serialize;
use toml::Table;

/// What a target measures.
/// Serialised as the `--target` name (`contact_force_n`, `f1_hz`, ...).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TargetKind {
    /// Contact force by the file's `contact.eq10_reading`, N.
    ContactForce,
    /// Magnetic force on the moving part, N.
    MagneticForce,
    /// Inductance lambda / I, H.
    Inductance,
    /// Engaged first resonance of the carriage, Hz.
    F1,
    /// Out-of-plane spring stiffness used by the mechanics, N/m.
    SpringStiffness,
    /// Operating time of the voltage step with the static magnetic map, s.
    OperatingTime,
    /// The operating time of the eddy-current transient ([`super::transient`]).
    OperatingTimeTransient,
}

impl Serialize for TargetKind {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl TargetKind {
    /// The `--target` names and their kinds.
    pub const NAMES: [(&'static str, TargetKind); 7] = [
        ("contact_force_n", TargetKind::ContactForce),
        ("magnetic_force_n", TargetKind::MagneticForce),
        ("inductance_h", TargetKind::Inductance),
        ("f1_hz", TargetKind::F1),
        ("spring_k_n_per_m", TargetKind::SpringStiffness),
        ("operating_time_s", TargetKind::OperatingTime),
        (
            "operating_time_transient_s",
            TargetKind::OperatingTimeTransient,
        ),
    ];

    /// The `--target` name of this kind.
    pub fn name(self) -> &'static str {
        Self::NAMES
            .iter()
            .find(|(_, k)| *k == self)
            .map_or("?", |(n, _)| n)
    }
}

/// One target.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Target {
    /// What the target measures.
    pub kind: TargetKind,
    /// The target value, in the kind's unit.
    pub value: f64,
    /// The target's uncertainty (> 0), same unit as `value`.
    pub sigma: f64,
    /// Current of the condition (`@0.15A`), A.
    pub current_a: Option<f64>,
    /// Gap of the condition (`@62.4um`), um.
    pub gap_um: Option<f64>,
    /// The spec as given (or the CSV row).
    pub label: String,
}

/// Half a unit of the last printed digit of a decimal number written as `text`.
pub fn printed_half_unit(text: &str) -> Option<f64> {
    let t = text.trim();
    let (mant, exp) = match t.find(['e', 'E']) {
        Some(k) => (&t[..k], t[k + 1..].parse::<i32>().ok()?),
        None => (t, 0),
    };
    mant.parse::<f64>().ok()?;
    let decimals = mant.split_once('.').map_or(0, |(_, d)| d.len()) as i32;
    Some(0.5 * 10f64.powi(exp - decimals))
}

impl Target {
    /// Parses `NAME=VALUE[+-SIGMA][@CONDITION]`, CONDITION a comma list of `<number>A` and
    /// `<number>um`.
    pub fn parse(spec: &str) -> Result<Target, DesignError> {
        let names: Vec<&str> = TargetKind::NAMES.iter().map(|(n, _)| *n).collect();
        let bad = |problem: String| DesignError::Argument {
            arg: format!("--target {spec}"),
            problem: format!(
                "{problem}; expected NAME=VALUE[+-SIGMA][@CONDITION], NAME one of {}, e.g. \
                 contact_force_n=1.24@0.15A or magnetic_force_n=1.55@62.4um,0.15A",
                names.join(", ")
            ),
        };
        let (name, rest) = spec.split_once('=').ok_or_else(|| bad("no '='".into()))?;
        let kind = TargetKind::NAMES
            .iter()
            .find(|(n, _)| *n == name.trim())
            .map(|(_, k)| *k)
            .ok_or_else(|| bad(format!("unknown target {:?}", name.trim())))?;
        let (val, cond) = match rest.split_once('@') {
            Some((v, c)) => (v, Some(c)),
            None => (rest, None),
        };
        let (vtext, stext) = match val.split_once("+-").or_else(|| val.split_once('±')) {
            Some((v, s)) => (v, Some(s)),
            None => (val, None),
        };
        let value: f64 = vtext
            .trim()
            .parse()
            .map_err(|_| bad(format!("VALUE {:?} is not a number", vtext.trim())))?;
        if !value.is_finite() || value == 0.0 {
            return Err(bad("VALUE must be finite and non-zero".into()));
        }
        let sigma = match stext {
            Some(s) => s
                .trim()
                .parse::<f64>()
                .map_err(|_| bad(format!("SIGMA {s:?} is not a number")))?,
            None => printed_half_unit(vtext).unwrap_or(0.0),
        };
        if !(sigma.is_finite() && sigma > 0.0) {
            return Err(bad("SIGMA must be finite and > 0".into()));
        }
        let rel = &crate::limits::flags::TARGET_SIGMA;
        if let Some(p) = rel.problem(sigma / value.abs()) {
            return Err(bad(format!("SIGMA {sigma} / |VALUE|: {p}")));
        }
        let (mut current_a, mut gap_um) = (None, None);
        if let Some(c) = cond {
            for part in c.split(',') {
                let p = part.trim();
                let (num, slot, unit) = if let Some(n) = p.strip_suffix("um") {
                    (n, &mut gap_um, "um")
                } else if let Some(n) = p.strip_suffix('A') {
                    (n, &mut current_a, "A")
                } else {
                    return Err(bad(format!(
                        "condition {p:?} must end in A (current) or um (gap)"
                    )));
                };
                let v: f64 = num
                    .trim()
                    .parse()
                    .map_err(|_| bad(format!("condition {p:?} is not a number with {unit}")))?;
                if !(v.is_finite() && v > 0.0) || slot.is_some() {
                    return Err(bad(format!("condition {p:?} must be > 0 and given once")));
                }
                *slot = Some(v);
            }
        }
        let allowed = match kind {
            TargetKind::ContactForce => current_a.is_some() || gap_um.is_none(),
            TargetKind::MagneticForce | TargetKind::Inductance => true,
            _ => current_a.is_none() && gap_um.is_none(),
        };
        if !allowed || (kind == TargetKind::ContactForce && gap_um.is_some()) {
            return Err(bad(format!(
                "{} takes {}",
                kind.name(),
                match kind {
                    TargetKind::ContactForce => "only a current condition (@0.15A)",
                    _ => "no condition",
                }
            )));
        }
        Ok(Target {
            kind,
            value,
            sigma,
            current_a,
            gap_um,
            label: spec.to_string(),
        })
    }

    /// One contact-force target per measured row (sigma from each force's printed digits
    /// when `texts` gives them, else 1 % of the value).
    pub fn from_measured(points: &[Measured], file: &str) -> Vec<Target> {
        points
            .iter()
            .map(|m| Target {
                kind: TargetKind::ContactForce,
                value: m.force_n,
                sigma: (0.01 * m.force_n.abs()).max(1e-6),
                current_a: Some(m.current_a),
                gap_um: None,
                label: format!("contact_force_n={}@{}A ({file})", m.force_n, m.current_a),
            })
            .collect()
    }
}

/// One fitted parameter: `PATH[=LO:HI]`, LO:HI by default the range of PATH's entry in the
/// plausibility table ([`crate::limits::for_path`]) and never outside it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitParam {
    /// The file value's path (see [`super::params`]).
    pub path: String,
    /// Lower bound (the plausibility table's when no range is given).
    pub lo: f64,
    /// Upper bound (the plausibility table's when no range is given).
    pub hi: f64,
}

impl FitParam {
    /// Parses `PATH[=LO:HI]` (LO < HI, both finite and within the plausibility table's range
    /// of PATH; without LO:HI, that range). A whole-number value (turns, arms) cannot be
    /// fitted, nor a path without an entry in the table unless LO:HI is given.
    pub fn parse(spec: &str) -> Result<FitParam, DesignError> {
        let bad = |problem: String| DesignError::Argument {
            arg: format!("--fit {spec}"),
            problem: format!(
                "{problem}; expected PATH or PATH=LO:HI, e.g. region.bobbin.rect.2=0.7:0.76"
            ),
        };
        let (path, range) = match spec.split_once('=') {
            Some((p, r)) => (p.trim(), Some(r)),
            None => (spec.trim(), None),
        };
        if path.is_empty() {
            return Err(bad("empty path".into()));
        }
        let entry = crate::limits::for_path(path);
        if let Some(l) = entry.filter(|l| l.whole) {
            return Err(bad(format!(
                "{path} is a whole number ({}, {}): a fit would make it fractional",
                l.range_text(),
                l.why
            )));
        }
        let (lo, hi) = match range {
            None => match entry {
                Some(l) => (l.min, l.max),
                None => {
                    return Err(bad(format!(
                        "{path} has no entry in the plausibility table (README, Limits): give \
                         its physical range as PATH=LO:HI"
                    )))
                }
            },
            Some(r) => {
                let (a, b) = r
                    .split_once(':')
                    .ok_or_else(|| bad("the range needs LO:HI".into()))?;
                let num = |s: &str| {
                    s.trim()
                        .parse::<f64>()
                        .ok()
                        .filter(|v| v.is_finite())
                        .ok_or_else(|| bad(format!("{s:?} is not a finite number")))
                };
                let (lo, hi) = (num(a)?, num(b)?);
                if lo >= hi {
                    return Err(bad(format!("LO {lo} must be below HI {hi}")));
                }
                if let Some(l) = entry.filter(|l| lo < l.min || hi > l.max) {
                    return Err(bad(format!(
                        "{lo}:{hi} leaves the plausible range {} {} of {}: {}",
                        l.range_text(),
                        l.unit,
                        l.name(),
                        l.why
                    )));
                }
                (lo, hi)
            }
        };
        Ok(FitParam {
            path: path.to_string(),
            lo,
            hi,
        })
    }
}

/// A calibration request.
#[derive(Debug, Clone, Serialize)]
pub struct Request {
    /// The targets, in order.
    pub targets: Vec<Target>,
    /// The fitted file values.
    pub params: Vec<FitParam>,
    /// Mesh scale of the fit's FEM solves.
    pub mesh_scale: f64,
    /// Mesh scale of the final check (None: no check).
    pub verify_mesh_scale: Option<f64>,
    /// Largest number of Levenberg-Marquardt iterations.
    pub max_iterations: usize,
}

/// Model values of every target for the design in `raw` (in target order), its start mesh
/// scaled by `mesh_scale` on top of the file's `[design] mesh_scale`. Force, inductance and f1
/// targets are direct solves at their exact points on the mesh of the design's magnetic model
/// ([`super::model::problem`]: at a node of the model, the model's value); the static-map
/// operating time needs the whole model ([`super::model::build`]), which then answers every
/// target.
pub fn model_values(
    raw: &Table,
    file: &str,
    targets: &[Target],
    mesh_scale: f64,
) -> Result<Vec<f64>, crate::Error> {
    let mut design = super::input::DesignInput::from_table(raw.clone(), file)?;
    design.design.mesh_scale = design
        .design
        .mesh_scale
        .then(mesh_scale)
        .map_err(|e| arg_err("--mesh-scale", e))?;
    let input = &design.mechanics;
    let spring = input.spring.stiffness()?;
    let k = input
        .axial_stiffness_override_n_per_m
        .unwrap_or(spring.axial_n_per_m);
    let (g0, cl) = (input.contact.gap_m, input.contact.clearance_m);
    let (g_read, defl) = match input.contact.eq10_reading {
        Eq10Reading::RemainingGap => (g0 - cl, cl),
        Eq10Reading::LiteralRemainingGap => (g0 - cl, g0 - cl),
        Eq10Reading::LiteralRestGap => (g0, g0),
    };
    let i_c = input.drive.contact_current_a;
    // The FEM points each target needs: (gap m, current A).
    let point = |t: &Target| -> Option<(f64, f64)> {
        match t.kind {
            TargetKind::ContactForce => Some((g_read, t.current_a.unwrap_or(i_c))),
            TargetKind::F1 => Some((g_read, i_c)),
            TargetKind::MagneticForce | TargetKind::Inductance => Some((
                t.gap_um.map_or(g0, |g| g * 1e-6),
                t.current_a.unwrap_or(i_c),
            )),
            _ => None,
        }
    };
    let pts: Vec<Option<(f64, f64)>> = targets.iter().map(point).collect();
    let whole = targets.iter().any(|t| t.kind == TargetKind::OperatingTime);
    let magnetic = if whole {
        Some(Magnetic::Model(
            super::model::build(&design, None, &|| {})?.0,
        ))
    } else if pts.iter().any(Option::is_some) {
        Some(Magnetic::Solves(solve_points(
            &super::model::problem(&design)?,
            &pts,
        )?))
    } else {
        None
    };
    let model = Model {
        geom: &design.geometry,
        input,
        spring: &spring,
        k,
        defl,
        mesh_scale,
        magnetic: magnetic.as_ref(),
    };
    let mut out = Vec::with_capacity(targets.len());
    for (t, p) in targets.iter().zip(&pts) {
        out.push(model.value(t, *p)?);
    }
    Ok(out)
}

/// Where the magnetic targets come from: the whole model, or direct solves at their points on
/// its mesh.
enum Magnetic {
    Model(std::sync::Arc<crate::fem::response::MagneticResponse>),
    Solves(crate::fem::SweepResult),
}

/// One sweep on `problem` over every gap and every current of `pts`.
fn solve_points(
    problem: &crate::fem::Problem,
    pts: &[Option<(f64, f64)>],
) -> Result<crate::fem::SweepResult, crate::Error> {
    let gaps: Vec<f64> = pts.iter().flatten().map(|p| p.0).collect();
    let currents: Vec<f64> = pts.iter().flatten().map(|p| p.1).collect();
    Ok(problem.sweep(&gaps, &currents, &|| {})?)
}

/// The design of one parameter set, as the targets read it.
struct Model<'m> {
    geom: &'m Geometry,
    input: &'m crate::mechanics::MechanicsInput,
    spring: &'m crate::mechanics::spring::SpringStiffness,
    /// Out-of-plane stiffness used, N/m.
    k: f64,
    /// Spring deflection of the chosen Eq. 10 reading, m.
    defl: f64,
    mesh_scale: f64,
    magnetic: Option<&'m Magnetic>,
}

impl Model<'_> {
    /// (force N, inductance lambda / I H) at the point `p` (gap m, current A).
    fn solved(&self, p: Option<(f64, f64)>) -> Result<(f64, f64), crate::Error> {
        let lost = || DesignError::Stage {
            stage: "calibrate".into(),
            problem: "a solve point went missing".into(),
        };
        let (g, i) = p.ok_or_else(lost)?;
        match self.magnetic.ok_or_else(lost)? {
            Magnetic::Solves(s) => {
                let ig = s.gaps_m.iter().position(|&x| x == g).ok_or_else(lost)?;
                let ic = s.currents_a.iter().position(|&x| x == i).ok_or_else(lost)?;
                let r = s.at(ig, ic);
                Ok((r.force_n, r.inductance_h))
            }
            Magnetic::Model(m) => {
                use crate::fem::response::Response;
                let f = m
                    .force_at_point(g, i)
                    .map_err(crate::mechanics::MechanicsError::from)?;
                let l = m
                    .flux_linkage(g, i)
                    .map_err(crate::mechanics::MechanicsError::from)?;
                Ok((f.value, l.value / i))
            }
        }
    }

    /// The model value of target `t` at its FEM point `p`.
    fn value(&self, t: &Target, p: Option<(f64, f64)>) -> Result<f64, crate::Error> {
        Ok(match t.kind {
            TargetKind::SpringStiffness => self.k,
            TargetKind::ContactForce => self.solved(p)?.0 - self.k * self.defl,
            TargetKind::MagneticForce => self.solved(p)?.0,
            TargetKind::Inductance => self.solved(p)?.1,
            TargetKind::F1 => {
                let f_n = self.solved(p)?.0 - self.k * self.defl;
                crate::mechanics::evaluate::resonance(self.input, self.spring, f_n)?
                    .carriage
                    .f1_hz
            }
            TargetKind::OperatingTimeTransient => {
                operating_time_transient(self.geom, self.input, self.mesh_scale)?
            }
            TargetKind::OperatingTime => self.static_operating_time()?,
        })
    }

    /// The operating time of the voltage step with the static magnetic model, s.
    fn static_operating_time(&self) -> Result<f64, crate::Error> {
        let Some(Magnetic::Model(m)) = self.magnetic else {
            return Err(DesignError::Stage {
                stage: "calibrate".into(),
                problem: "the operating time needs the magnetic model".into(),
            }
            .into());
        };
        let r = crate::mechanics::evaluate(self.input, m.as_ref(), None)?;
        Ok(r.transient
            .operating_time_s
            .ok_or_else(|| DesignError::Stage {
                stage: "calibrate".into(),
                problem: "the voltage step does not reach contact".into(),
            })?)
    }
}

/// The operating time of the design's eddy-current transient (the `[drive]` voltage step,
/// plate moving, eddy currents on), on the design transient's mesh at `mesh_scale` or coarser.
fn operating_time_transient(
    geom: &Geometry,
    input: &crate::mechanics::MechanicsInput,
    mesh_scale: f64,
) -> Result<f64, crate::Error> {
    use crate::fem::transient::{
        run_geometry, Excitation, GeometryTransientSettings, TransientSettings,
    };
    let scale = super::transient::transient_mesh_scale(geom, mesh_scale);
    let s = GeometryTransientSettings {
        fem: crate::fem::FemSettings {
            mesh_scale: crate::geometry::MeshScale::new(scale)
                .map_err(|e| arg_err("--mesh-scale", e))?,
            ..crate::fem::FemSettings::default()
        },
        transient: TransientSettings::adaptive(4e-3),
        excitation: Excitation::voltage_step(
            input.drive.supply_voltage_v,
            input.drive.total_resistance_ohm(),
        ),
        gap_m: None,
        plate: Some(crate::mechanics::dynamics::plate_at(
            input,
            geom.gap.nominal_m,
        )?),
        eddy: true,
        tolerance: None,
    };
    let g = run_geometry(geom, &s)?;
    g.result.operating_time_s.ok_or_else(|| {
        DesignError::Stage {
            stage: "calibrate".into(),
            problem: "the eddy-current transient does not reach contact within 4 ms".into(),
        }
        .into()
    })
}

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
    let miss = &crate::limits::flags::TARGET_MISS_SIGMA;
    let targets_met = miss.accepts(worst_miss_sigma);
    if !targets_met {
        for (r, t) in fit.residuals.iter().zip(&req.targets) {
            if !miss.accepts(*r) {
                warnings.push(format!(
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

/// The original file `text` with each fitted value replaced (gap coordinates keep their g-term)
/// and its line marked `# CALIBRATED ...`; a header lists the targets and the command.
pub fn calibrated_file(
    text: &str,
    file: &str,
    cal: &Calibration,
    command: &str,
) -> Result<String, crate::Error> {
    let perr = |path: &str, problem: String| -> crate::Error {
        DesignError::Parameter {
            file: file.to_string(),
            path: path.to_string(),
            problem,
        }
        .into()
    };
    let mut doc: DocumentMut = text
        .parse()
        .map_err(|e: toml_edit::TomlError| perr("(file)", e.to_string()))?;
    for p in &cal.params {
        let missing = || {
            perr(
                &p.path,
                "not found while writing the calibrated file".into(),
            )
        };
        mark_calibrated(&mut doc, p, &missing)?;
    }
    Ok(format!("{}{doc}", calibrated_header(cal, command)))
}

use toml_edit::{DocumentMut, Item, Value};

/// Replaces the parameter's value in `doc` and appends the `# CALIBRATED` note to its line
/// (keeping the line's old comment after it).
fn mark_calibrated(
    doc: &mut DocumentMut,
    p: &ParamResult,
    missing: &dyn Fn() -> crate::Error,
) -> Result<(), crate::Error> {
    let v = round_sig(p.value, 6);
    let note = format!(
        " # CALIBRATED: {} = {v} (was {}; std error {}; range {}..{}) |",
        p.path,
        p.initial,
        p.std_error.map_or("n/a".into(), |s| format!("{:.2e}", s)),
        p.lo,
        p.hi
    );
    mark_value(doc, &p.path, v, &note, missing)
}

/// Replaces the number at `path` in `doc` by `v` (a gap coordinate keeps its g-term) and puts
/// `note` (a comment, `" # ..."`) after it, before the line's old comment: the writer of
/// `calibrated.toml` and `optimized.toml`.
pub fn mark_value(
    doc: &mut DocumentMut,
    path: &str,
    v: f64,
    note: &str,
    missing: &dyn Fn() -> crate::Error,
) -> Result<(), crate::Error> {
    let keys: Vec<&str> = path.split('.').collect();
    let (item, k) = value_item(doc, &keys, missing)?;
    let Item::Value(val) = item else {
        return Err(missing());
    };
    let old_suffix = val
        .decor()
        .suffix()
        .and_then(|s| s.as_str())
        .unwrap_or("")
        .trim()
        .trim_start_matches('#')
        .to_string();
    set_number(val, &keys[k..], v, missing)?;
    val.decor_mut().set_suffix(format!(
        "{note}{}",
        if old_suffix.is_empty() {
            String::new()
        } else {
            format!(" {old_suffix}")
        }
    ));
    Ok(())
}

/// Walks `keys` to the item holding the value (a table entry; arrays of tables are indexed by
/// their `name` or position); returns it and the index of the first key left (into arrays or
/// inline tables inside the value).
fn value_item<'d>(
    doc: &'d mut DocumentMut,
    keys: &[&str],
    missing: &dyn Fn() -> crate::Error,
) -> Result<(&'d mut Item, usize), crate::Error> {
    let mut item: &mut Item = doc.as_item_mut();
    let mut k = 0;
    while k < keys.len() {
        let key = keys[k];
        let next: &mut Item = match item {
            Item::Table(t) => t.get_mut(key).ok_or_else(missing)?,
            Item::ArrayOfTables(a) => {
                let idx = a
                    .iter()
                    .position(|t| t.get("name").and_then(|n| n.as_str()) == Some(key))
                    .or_else(|| key.parse::<usize>().ok())
                    .ok_or_else(missing)?;
                let t = a.get_mut(idx).ok_or_else(missing)?;
                k += 1;
                let key2 = *keys.get(k).ok_or_else(missing)?;
                t.get_mut(key2).ok_or_else(missing)?
            }
            Item::Value(Value::InlineTable(t)) => {
                t.get_mut(key).map(|_| ()).ok_or_else(missing)?;
                break;
            }
            _ => break,
        };
        item = next;
        k += 1;
        if matches!(item, Item::Value(_)) {
            break;
        }
    }
    Ok((item, k))
}

/// Sets the number at `rest` (array indices, inline-table keys) inside `val` to `v`, keeping
/// its decor; a gap coordinate `"x + g"` keeps its g-term.
fn set_number(
    val: &mut Value,
    rest: &[&str],
    v: f64,
    missing: &dyn Fn() -> crate::Error,
) -> Result<(), crate::Error> {
    let mut target: &mut Value = val;
    for key in rest {
        target = match target {
            Value::Array(a) => {
                let i: usize = key.parse().map_err(|_| missing())?;
                a.get_mut(i).ok_or_else(missing)?
            }
            Value::InlineTable(t) => t.get_mut(key).ok_or_else(missing)?,
            _ => return Err(missing()),
        };
    }
    let decor = target.decor().clone();
    let mut new: Value = match target {
        Value::Float(_) | Value::Integer(_) => Value::from(v),
        Value::String(s) => {
            let (_, g) = params::split_coordinate(s.value()).ok_or_else(missing)?;
            Value::from(params::join_coordinate(v, &g))
        }
        _ => return Err(missing()),
    };
    *new.decor_mut() = decor;
    *target = new;
    Ok(())
}

/// The header of the calibrated file: the command and every target with its fit.
fn calibrated_header(cal: &Calibration, command: &str) -> String {
    let mut head =
        String::from("# CALIBRATED by `stiffact calibrate` (src/design/calibrate.rs):\n");
    head.push_str(&format!("#   {command}\n"));
    for t in &cal.targets {
        head.push_str(&format!(
            "#   target {}: {} (+-{}), model {:.6} (fit mesh x{}), rel. error {:+.2e}\n",
            t.label, t.target, t.sigma, t.fitted, cal.mesh_scale, t.relative_error
        ));
    }
    head.push_str("# Fitted values are marked \"# CALIBRATED\" on their lines.\n#\n");
    head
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
