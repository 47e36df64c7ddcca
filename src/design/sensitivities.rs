//! The sensitivity table of a design: the derivative of every headline quantity
//! ([`super::chain::Quantity`]) with respect to every numeric file value that moves it, absolute
//! and normalised (% of the quantity per % of the parameter, (p / Q) dQ/dp), by the chain rule of
//! [`super::chain`].
//!
//! # Parameters
//! - the values that shape the magnetic problem ([`super::shape::ParameterSet`]: region
//!   coordinates and fillets, tied values grouped, the gap, the turns, the permeabilities);
//! - the numeric values of `[spring]`, `[moving]`, `[contact]`, `[carriage]`, `[drive]` and the
//!   coils' `resistance_ohm` and `wire_diameter_mm`: they move the headlines at a fixed magnetic
//!   force, except `drive.contact_current_a` (dF/dI) and, for the readings of Eq. 10 at the
//!   contact gap, `contact.clearance_um` (-dF/dg), which move the force too.
//!
//! The operating time is the transient's: its column is filled only when asked for
//! ([`Options::operating_time`]: two transient runs per parameter).

use serde::Serialize;

use super::chain::{self, MagneticPoint, Quantity, Values, N_QUANTITIES, QUANTITIES};
use super::input::DesignInput;
use super::shape::{FixedValue, ParamKind, ParameterSet};
use super::size::{self, Size};
pub use super::what_moves::{Driver, Headline, WhatMoves};
use crate::fem::response::MagneticResponse;

/// A parameter of the table: the file values moved together.
#[derive(Debug, Clone, Serialize)]
pub struct Parameter {
    /// The file paths (tied values joined by " = " in [`Parameter::name`]).
    pub paths: Vec<String>,
    /// Its value, in `unit`.
    pub value: f64,
    /// Unit of the value.
    pub unit: String,
    /// "coordinate", "fillet radius", "gap", "turns", "mu_r", "permeability factor" or
    /// "mechanics".
    pub kind: String,
    /// Index into the [`ParameterSet`] (None: a mechanics value).
    #[serde(skip)]
    pub shape: Option<usize>,
}

impl Parameter {
    /// The name shown: the paths joined by " = ".
    pub fn name(&self) -> String {
        self.paths.join(" = ")
    }
}

/// One parameter and the derivative of every quantity.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// The parameter.
    pub parameter: Parameter,
    /// dQ/dp per quantity ([`QUANTITIES`] order), the quantity's unit per the parameter's
    /// (None: not computed).
    pub derivative: Vec<Option<f64>>,
    /// (p / Q) dQ/dp (None where p or Q is 0 or the derivative is missing).
    pub normalised: Vec<Option<f64>>,
    /// What could not be computed and why.
    pub notes: Vec<String>,
}

/// A quantity and its value at the design point.
#[derive(Debug, Clone, Serialize)]
pub struct QuantityValue {
    /// report.json key.
    pub key: &'static str,
    /// Unit.
    pub unit: &'static str,
    /// Value (None: not computed).
    pub value: Option<f64>,
}

/// The table.
#[derive(Debug, Clone, Serialize)]
pub struct Sensitivities {
    /// The input file.
    pub source: String,
    /// Every quantity's value at the design point.
    pub quantities: Vec<QuantityValue>,
    /// The magnetic input and its derivatives.
    pub magnetic: MagneticPoint,
    /// One row per parameter.
    pub rows: Vec<Row>,
    /// File values that shape the magnetic problem but cannot move on its mesh, and why.
    pub fixed: Vec<FixedValue>,
    /// How each part was differentiated.
    pub method: Vec<String>,
    /// Transient runs made (0 without the operating time).
    pub transient_runs: usize,
    /// Wall time, s.
    pub elapsed_s: f64,
}

impl Sensitivities {
    /// The rows with the largest |normalised| sensitivity of `q` first (rows without a
    /// normalised value last, by |derivative|), at most `n`, zero derivatives left out.
    pub fn largest(&self, q: Quantity, n: usize) -> Vec<&Row> {
        let i = q.index();
        let mut rows: Vec<&Row> = self
            .rows
            .iter()
            .filter(|r| r.derivative[i].is_some_and(|d| d != 0.0))
            .collect();
        let key = |r: &Row| match r.normalised[i] {
            Some(v) => (1, v.abs()),
            None => (0, r.derivative[i].unwrap_or(0.0).abs()),
        };
        rows.sort_by(|a, b| {
            let (ka, kb) = (key(a), key(b));
            kb.0.cmp(&ka.0).then(kb.1.total_cmp(&ka.1))
        });
        rows.truncate(n);
        rows
    }

    /// The value of `q` at the design point.
    pub fn value(&self, q: Quantity) -> Option<f64> {
        self.quantities[q.index()].value
    }
}

/// The headlines of the design report's "What moves each headline": the mechanics and the
/// servo quantities of the table ([`chain::MECHANICS`], [`chain::SERVO`]), so not the
/// operating time (two transient runs per parameter: `stiffact sensitivities` computes it) nor
/// the size (exact, from the regions).
pub fn report_headlines() -> impl Iterator<Item = Quantity> {
    chain::MECHANICS.into_iter().chain(chain::SERVO)
}

impl Sensitivities {
    /// The `n` largest drivers of every report headline.
    pub fn what_moves(&self, n: usize) -> WhatMoves {
        let headlines = report_headlines()
            .map(|q| Headline {
                quantity: q.key(),
                unit: q.unit(),
                value: self.value(q),
                drivers: self
                    .largest(q, n)
                    .into_iter()
                    .map(|r| Driver {
                        parameter: r.parameter.name(),
                        value: r.parameter.value,
                        unit: r.parameter.unit.clone(),
                        derivative: r.derivative[q.index()].unwrap_or(0.0),
                        normalised_pct_per_pct: r.normalised[q.index()],
                    })
                    .collect(),
            })
            .collect();
        WhatMoves {
            headlines,
            parameters: self.rows.len(),
            method: self.method.clone(),
            error: None,
            elapsed_s: self.elapsed_s,
        }
    }
}

/// Drivers shown per headline in the design report.
pub const DRIVERS_PER_HEADLINE: usize = 3;

/// The design report's sensitivities of `input` on its own model (so their values are the
/// design's numbers), without the operating time; an error is kept in [`WhatMoves::error`].
pub fn what_moves_of(input: &DesignInput, model: &MagneticResponse) -> WhatMoves {
    let opts = Options {
        operating_time: false,
    };
    match compute(input, model, opts, &|_| {}) {
        Ok(s) => s.what_moves(DRIVERS_PER_HEADLINE),
        Err(e) => WhatMoves {
            error: Some(e.to_string()),
            ..Default::default()
        },
    }
}

/// The design loop for a report: [`super::evaluate::evaluate`], then "What moves each
/// headline" ([`what_moves_of`]) on the evaluation's model, timed as the stage
/// `sensitivities`.
pub fn evaluate_for_report(
    input: &DesignInput,
    input_bytes: &[u8],
    cache: Option<&super::model::ModelCache>,
    progress: &dyn Fn(&str),
) -> Result<super::evaluate::Evaluation, crate::Error> {
    use super::evaluate::{evaluate, EvalOptions};
    let mut e = evaluate(input, input_bytes, EvalOptions::REPORT, cache, progress)?;
    progress("sensitivities");
    let t0 = std::time::Instant::now();
    e.what_moves = what_moves_of(input, &e.magnetic_model);
    e.timings.push(super::StageTiming {
        stage: "sensitivities".into(),
        seconds: t0.elapsed().as_secs_f64(),
    });
    Ok(e)
}

/// What to compute.
#[derive(Debug, Clone, Copy)]
pub struct Options {
    /// The operating time's column (two transient runs per parameter).
    pub operating_time: bool,
}

/// The unit of the value at a file path: region coordinates in mm, turns, else by the key's
/// suffix ([`unit_of`]).
pub fn path_unit(path: &str) -> String {
    if path.starts_with("region.") && (path.contains(".rect.") || path.contains(".polygon.")) {
        "mm".into()
    } else if path.ends_with(".turns") {
        "turns".into()
    } else {
        unit_of(path)
    }
}

/// Sections whose numeric values are mechanics parameters.
const MECHANICS_SECTIONS: [&str; 5] = ["spring", "moving", "contact", "carriage", "drive"];

/// The unit of a file key (or path) from its suffix.
pub fn unit_of(key: &str) -> String {
    const UNITS: [(&str, &str); 14] = [
        ("_mm", "mm"),
        ("_um", "um"),
        ("_nm", "nm"),
        ("_gpa", "GPa"),
        ("_mpa", "MPa"),
        ("_hz", "Hz"),
        ("_a", "A"),
        ("_v", "V"),
        ("_ohm", "ohm"),
        ("_g", "g"),
        ("_ms", "ms"),
        ("_kg_m2", "kg m^2"),
        ("_n_per_m", "N/m"),
        ("_kg", "kg"),
    ];
    UNITS
        .iter()
        .find(|(s, _)| key.ends_with(s))
        .map_or(String::new(), |(_, u)| u.to_string())
}

/// The mechanics parameters of the file (see the module docs), in file order.
pub fn mechanics_parameters(raw: &toml::Table) -> Vec<Parameter> {
    let param = |path: String, value: f64, key: &str| Parameter {
        paths: vec![path],
        value,
        unit: unit_of(key),
        kind: "mechanics".into(),
        shape: None,
    };
    let mut out = Vec::new();
    for sec in MECHANICS_SECTIONS {
        let Some(t) = raw.get(sec).and_then(|v| v.as_table()) else {
            continue;
        };
        for (k, v) in t {
            if let Some(x) = v.as_float() {
                out.push(param(format!("{sec}.{k}"), x, k));
            }
        }
    }
    let regions = raw.get("region").and_then(|v| v.as_array());
    for reg in regions.into_iter().flatten() {
        let (Some(name), Some(coil)) = (
            reg.get("name").and_then(|v| v.as_str()),
            reg.get("coil").and_then(|v| v.as_table()),
        ) else {
            continue;
        };
        for k in ["resistance_ohm", "wire_diameter_mm"] {
            if let Some(x) = coil.get(k).and_then(|v| v.as_float()) {
                out.push(param(format!("region.{name}.coil.{k}"), x, k));
            }
        }
    }
    out
}

fn kind_name(k: ParamKind) -> &'static str {
    match k {
        ParamKind::Coordinate => "coordinate",
        ParamKind::FilletRadius => "fillet radius",
        ParamKind::Gap => "gap",
        ParamKind::Turns => "turns",
        ParamKind::MuR => "mu_r",
        ParamKind::PermeabilityFactor => "permeability factor",
    }
}

/// Every parameter of the table: the set's, then the mechanics values.
pub fn parameters(set: &ParameterSet, raw: &toml::Table) -> Vec<Parameter> {
    let mut out: Vec<Parameter> = set
        .params
        .iter()
        .enumerate()
        .map(|(k, p)| Parameter {
            paths: p.paths.clone(),
            value: p.value,
            unit: p.unit.to_string(),
            kind: kind_name(p.kind).into(),
            shape: Some(k),
        })
        .collect();
    out.extend(mechanics_parameters(raw));
    out
}

/// The force derivative of a parameter (N per unit).
fn force_derivative(p: &Parameter, mag: &MagneticPoint) -> f64 {
    if let Some(k) = p.shape {
        return mag.d_force[k];
    }
    match p.paths[0].as_str() {
        "drive.contact_current_a" => mag.d_force_d_current,
        "contact.clearance_um" if !mag.at_rest_gap => -mag.d_force_d_gap_um,
        _ => 0.0,
    }
}

/// The file paths a mechanics partial moves (none for a permeability factor: no file value).
fn file_paths(p: &Parameter, set: &ParameterSet) -> Vec<String> {
    match p.shape.map(|k| set.params[k].kind) {
        Some(ParamKind::PermeabilityFactor) => Vec::new(),
        _ => p.paths.clone(),
    }
}

/// (p / Q) dQ/dp where defined.
fn normalised(p: f64, q: f64, d: Option<f64>) -> Option<f64> {
    let d = d?;
    (p != 0.0 && q.is_finite() && q != 0.0 && d.is_finite()).then(|| d * p / q)
}

/// The row of parameter `p`: every quantity's derivative from the magnetic point `mag`, the
/// sizes' derivatives `sizes` and the mechanics and servo partials at `point` (NaN with a note
/// where the partial cannot be computed).
fn partial_row(
    p: Parameter,
    set: &ParameterSet,
    (mag, point): (&MagneticPoint, &chain::Point),
    sizes: &[Size],
) -> Row {
    // a mechanics value moves no size but the fill factor (a coil's wire diameter)
    let mut zero = Size::ZERO;
    zero.coil_fill_factor = size::coil_fill_rate(set.geometry(), &p.paths);
    let mut notes = Vec::new();
    let dm = match point.mechanics_partial(&file_paths(&p, set), p.value) {
        Ok(d) => d,
        Err(why) => {
            notes.push(format!("mechanics partial not computed: {why}"));
            [f64::NAN; 5]
        }
    };
    let d_size = p.shape.map_or(zero, |k| sizes[k]);
    let d: Values = point.derivative(force_derivative(&p, mag), dm, d_size);
    Row {
        derivative: d.iter().map(|v| v.is_finite().then_some(*v)).collect(),
        normalised: Vec::new(),
        parameter: p,
        notes,
    }
}

/// The table for `input` read from its magnetic model `model` ([`super::model::build`] of the
/// same input; see the module docs); `progress` is told what runs.
pub fn compute(
    input: &DesignInput,
    model: &MagneticResponse,
    opts: Options,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<Sensitivities, crate::Error> {
    let t0 = std::time::Instant::now();
    progress("parameters");
    let problem = model.problem().ok_or_else(|| {
        crate::Error::Design(super::DesignError::Stage {
            stage: "sensitivities".into(),
            problem: "the magnetic model's mesh is not at hand".into(),
        })
    })?;
    let set = ParameterSet::enumerate(&input.geometry, &problem.morph.base)?;
    let params = parameters(&set, &input.geometry.raw);
    progress("magnetic adjoint");
    let (mag, point) = chain::solve_point(input, model, &set)?;
    let sizes = size::size_derivatives(&set);
    progress("mechanics and servo partials");
    use rayon::prelude::*;
    let mut rows: Vec<Row> = params
        .into_par_iter()
        .map(|p| partial_row(p, &set, (&mag, &point), &sizes))
        .collect();
    let mut values = point.values;
    let mut transient_runs = 0;
    if opts.operating_time {
        // the design runs its transient to an end set by the static-map operating time: the
        // same end here, so the base value is the design's
        let static_op_s = crate::mechanics::evaluate(&input.mechanics, model, None)?
            .transient
            .operating_time_s;
        transient_runs =
            operating_time_column(input, &set, (&mut rows, &mut values), static_op_s, progress)?;
    }
    for r in &mut rows {
        r.normalised = (0..N_QUANTITIES)
            .map(|i| normalised(r.parameter.value, values[i], r.derivative[i]))
            .collect();
    }
    Ok(Sensitivities {
        source: input.geometry.source.clone(),
        quantities: QUANTITIES
            .iter()
            .map(|&q| QuantityValue {
                key: q.key(),
                unit: q.unit(),
                value: values[q.index()].is_finite().then_some(values[q.index()]),
            })
            .collect(),
        magnetic: mag,
        rows,
        fixed: set.fixed.clone(),
        method: method_notes(opts),
        transient_runs,
        elapsed_s: t0.elapsed().as_secs_f64(),
    })
}

/// Fills the operating time's column: the base run and the central differences of every row
/// that moves a file value; returns the number of transient runs.
fn operating_time_column(
    input: &DesignInput,
    set: &ParameterSet,
    (rows, values): (&mut [Row], &mut Values),
    static_op_s: Option<f64>,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<usize, crate::Error> {
    use rayon::prelude::*;
    let limit = input.requirements.limits.operating_time_max_s;
    progress("operating time (transient)");
    let t = chain::operating_time(input, static_op_s, limit)?;
    let iq = Quantity::OperatingTime.index();
    values[iq] = t.unwrap_or(f64::NAN);
    let runs = std::sync::atomic::AtomicUsize::new(1);
    let total = rows.len();
    let done = std::sync::atomic::AtomicUsize::new(0);
    rows.par_iter_mut().for_each(|r| {
        let paths = file_paths(&r.parameter, set);
        if paths.is_empty() {
            r.notes
                .push("operating time: not a file value (the transient reads the file)".into());
            return;
        }
        let mut h = chain::transient_step(r.parameter.value, &r.parameter.unit);
        if r.parameter.kind == "turns" {
            // a winding has a whole number of turns: the file refuses 254.52
            h = h.round().max(1.0);
        }
        match chain::transient_derivative(input, &paths, h, static_op_s, limit) {
            Ok(d) => r.derivative[iq] = Some(d),
            Err(why) => r.notes.push(format!("operating time not computed: {why}")),
        }
        runs.fetch_add(2, std::sync::atomic::Ordering::Relaxed);
        let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        progress(&format!(
            "operating time (transient): {k} of {total} parameters"
        ));
    });
    Ok(runs.into_inner())
}

fn method_notes(opts: Options) -> Vec<String> {
    let mut m = vec![
        "magnetic force: the design's magnetic model at the exact point (contact current, the \
         gap of the file's Eq. 10 reading: a node of the model, the number the design reads); \
         its derivatives by the adjoint on the model's converged field there, through each \
         parameter's mesh velocity field (fixed topology)"
            .to_string(),
        format!(
            "mechanics (contact force, f1, zeta1, stick margin, spring fatigue): central \
             differences of the file value moved by {:e} of itself at the fixed magnetic \
             force, plus dM/dF (central difference) times dF/dp",
            chain::FD_STEP
        ),
        "servo (stroke and NRPE reductions, 120 Hz current ratio, margins): through the \
         engaged mode, dS/df1 df1/dp + dS/dzeta1 dzeta1/dp (central differences in f1, zeta1)"
            .to_string(),
        "size: exact, from the regions' vertex velocities".to_string(),
    ];
    m.push(if opts.operating_time {
        format!(
            "operating time: central differences of the design's eddy-current transient, the \
             file value moved by {:e} of itself (of 1 mm, 10 um, 0.1 g where larger; turns by \
             a whole number, at least 1; its mesh rebuilt from the moved file)",
            chain::TRANSIENT_STEP
        )
    } else {
        "operating time: not computed (ask for it: stiffact sensitivities --of operating_time_s)"
            .to_string()
    });
    m
}
