//! The `--vary` and `--require` specs of `stiffact optimize` (and its `--pareto` runs): parsed
//! and checked against the plausibility table ([`crate::limits`]) before any solve.

use super::chain::Quantity;
use super::design_model::{Constraint, Variable};
use super::requirements::Bound;
use super::DesignError;

/// An argument error of `arg` (exit 2).
pub(super) fn arg(arg: &str, problem: String) -> crate::Error {
    DesignError::Argument {
        arg: arg.into(),
        problem,
    }
    .into()
}

/// Parses `--vary PATH[,PATH...]=LO:HI` (the paths moved together by the same amount; the
/// bounds are those of the first path's value).
pub fn parse_vary(spec: &str) -> Result<Variable, crate::Error> {
    let bad = |p: &str| {
        arg(
            &format!("--vary {spec}"),
            format!("{p}; expected PATH[,PATH...]=LO:HI, e.g. region.coil.rect.3=2.0:3.1"),
        )
    };
    let (paths, range) = spec.split_once('=').ok_or_else(|| bad("no '='"))?;
    let paths: Vec<String> = paths
        .split(',')
        .map(|p| p.trim().to_string())
        .filter(|p| !p.is_empty())
        .collect();
    if paths.is_empty() {
        return Err(bad("no path"));
    }
    let (lo, hi) = range
        .split_once(':')
        .ok_or_else(|| bad("no ':' in LO:HI"))?;
    let num = |s: &str| -> Result<f64, crate::Error> {
        s.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| bad(&format!("{s:?} is not a finite number")))
    };
    let (lo, hi) = (num(lo)?, num(hi)?);
    if lo >= hi {
        return Err(bad("LO must be below HI"));
    }
    check_vary_range(spec, &paths[0], lo, hi)?;
    for p in &paths[1..] {
        check_not_whole(spec, p)?;
    }
    Ok(Variable {
        paths,
        lo,
        hi,
        start: f64::NAN,
        shape: Vec::new(),
        current: false,
    })
}

/// LO:HI of `--vary spec` against the plausibility table's entry of its first `path`
/// ([`crate::limits::for_path`]): both ends within the entry's range, and no whole-number value
/// (turns, arms), which a continuous optimum would make fractional.
fn check_vary_range(spec: &str, path: &str, lo: f64, hi: f64) -> Result<(), crate::Error> {
    let Some(entry) = crate::limits::for_path(path) else {
        return Ok(());
    };
    let flag = format!("--vary {spec}");
    check_not_whole(spec, path)?;
    let flags = crate::limits::Source::FLAGS;
    flags.check(entry, &flag, lo)?;
    flags.check(entry, &flag, hi)?;
    Ok(())
}

/// Refuses `path` of `--vary spec` when the plausibility table reads it as a whole number
/// (turns, arms): a continuous optimum, or the step of the path it moves with, would make it
/// fractional.
fn check_not_whole(spec: &str, path: &str) -> Result<(), crate::Error> {
    match crate::limits::for_path(path) {
        Some(entry) if entry.whole => Err(arg(
            &format!("--vary {spec}"),
            format!(
                "{path} is a whole number ({}, {}): an optimum would make it fractional; vary \
                 it with `stiffact study` instead",
                entry.range_text(),
                entry.why
            ),
        )),
        _ => Ok(()),
    }
}

/// The `--vary` variables of `specs`, each file value named once: a path in two variables
/// (or twice in one) would be moved twice by one step, so its bounds would mean nothing.
pub fn parse_varies(specs: &[String]) -> Result<Vec<Variable>, crate::Error> {
    let vars = specs
        .iter()
        .map(|s| parse_vary(s))
        .collect::<Result<Vec<_>, _>>()?;
    let mut seen: Vec<&str> = Vec::new();
    for (spec, v) in specs.iter().zip(&vars) {
        for p in &v.paths {
            if seen.contains(&p.as_str()) {
                return Err(arg(
                    &format!("--vary {spec}"),
                    format!("{p} given twice: each file value is one variable's, once"),
                ));
            }
            seen.push(p);
        }
    }
    Ok(vars)
}

/// Parses `--require NAME<=VALUE` or `NAME>=VALUE`.
pub fn parse_require(spec: &str) -> Result<Constraint, crate::Error> {
    let bad = |p: String| arg(&format!("--require {spec}"), p);
    let (name, bound, value) = if let Some((n, v)) = spec.split_once("<=") {
        (n, Bound::AtMost, v)
    } else if let Some((n, v)) = spec.split_once(">=") {
        (n, Bound::AtLeast, v)
    } else {
        return Err(bad("expected NAME<=VALUE or NAME>=VALUE".into()));
    };
    let quantity = Quantity::parse(name).ok_or_else(|| {
        bad(format!(
            "{name:?} is not a quantity; one of {}",
            Quantity::keys()
        ))
    })?;
    let limit = value
        .trim()
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| bad(format!("{value:?} is not a finite number")))?;
    let flag = format!("--require {spec}");
    crate::limits::Source::FLAGS.check(required_limit(quantity), &flag, limit)?;
    Ok(Constraint {
        quantity,
        bound,
        limit,
        source: flag,
    })
}

/// The plausibility table's entry of a bound on `q` (`--require`).
pub fn required_limit(q: Quantity) -> &'static crate::limits::Limit {
    use crate::limits::flags::*;
    match q {
        Quantity::ContactForce => &REQUIRED_FORCE_N,
        Quantity::OperatingTime => &REQUIRED_TIME_S,
        Quantity::F1 => &F1_HZ,
        Quantity::Zeta1 => &SERVO_ZETA,
        Quantity::StickMargin | Quantity::FatigueSafetyFactor | Quantity::Current120Hz => {
            &REQUIRED_RATIO
        }
        Quantity::StrokeReduction | Quantity::NrpeReduction => &REQUIRED_REDUCTION_PCT,
        Quantity::DsaGainMargin | Quantity::SasGainMargin => &REQUIRED_GAIN_MARGIN_DB,
        Quantity::DsaPhaseMargin | Quantity::SasPhaseMargin => &REQUIRED_PHASE_MARGIN_DEG,
        Quantity::Height | Quantity::OuterDiameter => &REQUIRED_SIZE_MM,
        Quantity::MagnetVolume => &REQUIRED_VOLUME_MM3,
        Quantity::CoilFillFactor => &REQUIRED_FILL_FACTOR,
    }
}

/// The `--require` constraints of `specs`, each quantity bounded at most once from each side
/// (two lower bounds on one quantity leave which one holds to chance).
pub fn parse_requires(specs: &[String]) -> Result<Vec<Constraint>, crate::Error> {
    let cs = specs
        .iter()
        .map(|s| parse_require(s))
        .collect::<Result<Vec<_>, _>>()?;
    for (k, c) in cs.iter().enumerate() {
        if let Some(o) = cs[..k]
            .iter()
            .find(|o| o.quantity == c.quantity && o.bound == c.bound)
        {
            return Err(arg(
                &c.source,
                format!(
                    "{} is bounded from this side twice (also {}): give one bound",
                    c.quantity.key(),
                    o.source
                ),
            ));
        }
    }
    Ok(cs)
}
