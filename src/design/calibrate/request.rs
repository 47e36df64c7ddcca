//! What `stiffact calibrate` is asked: the targets (`--target`, `--measured`), the fitted file
//! values (`--param`) with their ranges, and the request that holds them.

use crate::design::measured::Measured;
use crate::design::DesignError;
use serde::Serialize;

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
    /// The operating time of the eddy-current transient ([`crate::design::transient`]).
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

/// The condition of a target, a comma list of `<number>A` and `<number>um`: (current A,
/// gap um), each at most once and > 0; `bad` words a refusal.
fn parse_condition(
    c: &str,
    bad: &impl Fn(String) -> DesignError,
) -> Result<(Option<f64>, Option<f64>), DesignError> {
    let (mut current_a, mut gap_um) = (None, None);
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
    Ok((current_a, gap_um))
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
        let (current_a, gap_um) = match cond {
            Some(c) => parse_condition(c, &bad)?,
            None => (None, None),
        };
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
    /// The file value's path (see [`crate::design::params`]).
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
