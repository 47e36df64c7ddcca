//! Design studies, in parallel: the whole loop over a grid of file values ([`run_grid`]) and a
//! Monte Carlo tolerance study ([`monte_carlo`], the `[tolerances]` section). Each point is
//! evaluated from its own edited copy of the file, validated again by
//! [`super::input::DesignInput::from_table`]; a point whose evaluation fails is kept with a
//! typed [`PointFailure`] (one infeasible corner must not hide the rest).

pub use super::point::{PointFailure, StudyPoint, StudyRow};
use super::{params, DesignError};
use rayon::prelude::*;
use serde::Serialize;
use toml::Table;

/// Evaluates `eval` at every point of the grid over `varies` that `shard` takes; results in
/// grid order whatever the thread count.
pub fn run_grid<S, F>(
    raw: &Table,
    file: &str,
    varies: &[params::Vary],
    shard: super::shard::Shard,
    eval: F,
) -> Result<Vec<StudyPoint<S>>, DesignError>
where
    S: Send,
    F: Fn(Table) -> Result<S, crate::Error> + Sync,
{
    for v in varies {
        params::get(raw, &v.path, file)?;
    }
    let grid = params::grid(varies)?;
    // Each point's copy of the file is made where it is evaluated, so a study holds only the
    // copies in flight (one per thread), not one per point: a 1 MiB file and 10,000 points
    // would otherwise hold 10,000 tables before the first evaluation.
    let mine: Vec<(usize, Vec<f64>)> = grid
        .into_iter()
        .enumerate()
        .filter(|(k, _)| shard.takes(*k))
        .collect();
    Ok(mine
        .into_par_iter()
        .map(|(index, values)| {
            let table = || -> Result<Table, crate::Error> {
                let mut t = raw.clone();
                for (v, x) in varies.iter().zip(&values) {
                    params::set(&mut t, &v.path, *x, file)?;
                }
                Ok(t)
            };
            let outcome = table().and_then(&eval).map_err(|e| PointFailure::of(&e));
            StudyPoint {
                index,
                values,
                outcome,
            }
        })
        .collect())
}

/// Largest Monte Carlo sample.
pub const MAX_MONTE_CARLO: usize = crate::limits::flags::MONTE_CARLO.max_count();

/// A Monte Carlo tolerance study: every sample's toleranced values (file units, in the order of
/// `paths`) with its outcome, and the distributions of the headline numbers.
#[derive(Debug, Clone, Serialize)]
pub struct MonteCarlo {
    /// The toleranced paths.
    pub paths: Vec<String>,
    /// One point per sample, in sample order.
    pub samples: Vec<StudyPoint<StudyRow>>,
    /// Contact force, f1 and (when at least two samples reach contact) operating time.
    pub distributions: Vec<super::tolerance::Distribution1>,
}

/// Draws `n` samples of the `[tolerances]` of `input` (seeded; sample k from the seed and k
/// alone) and evaluates those `shard` takes through the whole loop (study settings), in
/// parallel.
pub fn monte_carlo(
    input: &super::input::DesignInput,
    n: usize,
    seed: u64,
    shard: super::shard::Shard,
) -> Result<MonteCarlo, crate::Error> {
    use super::tolerance;
    crate::limits::Source::FLAGS.count(&crate::limits::flags::MONTE_CARLO, "--monte-carlo", n)?;
    let geom = &input.geometry;
    let file = geom.source.clone();
    let tols = &input.tolerances;
    if tols.is_empty() {
        return Err(DesignError::Parameter {
            file,
            path: "tolerances".into(),
            problem: "no [tolerances] section: nothing to vary".into(),
        }
        .into());
    }
    let paths: Vec<String> = tols.iter().map(|t| t.path().to_string()).collect();
    let cache = super::model::ModelCache::new();
    // Sample k is drawn from seed + k where it is evaluated (one table per thread in flight).
    let samples: Vec<StudyPoint<StudyRow>> = (0..n)
        .filter(|k| shard.takes(*k))
        .collect::<Vec<_>>()
        .into_par_iter()
        .map(
            |index| match tolerance::sample(&geom.raw, tols, index, seed, &file) {
                Ok(t) => StudyPoint {
                    index,
                    values: paths
                        .iter()
                        .map(|p| params::get(&t, p, &file).unwrap_or(f64::NAN))
                        .collect(),
                    outcome: evaluate_table(t, &file, &cache).map_err(|e| PointFailure::of(&e)),
                },
                Err(e) => StudyPoint {
                    index,
                    values: vec![f64::NAN; paths.len()],
                    outcome: Err(PointFailure::of(&e.into())),
                },
            },
        )
        .collect();
    let distributions = distributions(&samples)?;
    Ok(MonteCarlo {
        paths,
        samples,
        distributions,
    })
}

/// Contact force, f1 and (when at least two samples reach contact) operating time over the
/// evaluated samples, in sample order.
pub fn distributions(
    samples: &[StudyPoint<StudyRow>],
) -> Result<Vec<super::tolerance::Distribution1>, DesignError> {
    use super::tolerance;
    let ok: Vec<&StudyRow> = samples
        .iter()
        .filter_map(|p| p.outcome.as_ref().ok())
        .collect();
    let mut distributions = Vec::new();
    if ok.len() >= 2 {
        distributions.push(tolerance::summarize(
            "contact_force_n",
            &ok.iter().map(|r| r.contact_force_n).collect::<Vec<_>>(),
        )?);
        distributions.push(tolerance::summarize(
            "f1_hz",
            &ok.iter().map(|r| r.f1_hz).collect::<Vec<_>>(),
        )?);
        let t: Vec<f64> = ok.iter().filter_map(|r| r.operating_time_s).collect();
        if t.len() >= 2 {
            distributions.push(tolerance::summarize("operating_time_s", &t)?);
        }
    }
    Ok(distributions)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_points_see_their_own_values_in_order() {
        let raw: Table = "[a]\nx = 1.0\ny = 2.0\n".parse().unwrap();
        let varies = [
            params::Vary::parse("a.x=0:1:3").unwrap(),
            params::Vary::parse("a.y=5:6:2").unwrap(),
        ];
        let pts = run_grid(
            &raw,
            "f",
            &varies,
            crate::design::shard::Shard::WHOLE,
            |t| {
                let x = params::get(&t, "a.x", "f")?;
                let y = params::get(&t, "a.y", "f")?;
                if x > 0.9 && y > 5.5 {
                    return Err(crate::Error::Validation("corner".into()));
                }
                Ok(x * 10.0 + y)
            },
        )
        .unwrap();
        assert_eq!(pts.len(), 6);
        assert_eq!(pts[0].values, vec![0.0, 5.0]);
        assert_eq!(*pts[1].outcome.as_ref().unwrap(), 6.0);
        assert!(pts[5].outcome.is_err());
        let why = pts[5].outcome.as_ref().unwrap_err();
        assert_eq!(why.stage, "other", "{why}");
    }

    #[test]
    fn a_study_of_a_missing_parameter_is_refused() {
        let raw: Table = "[a]\nx = 1.0\n".parse().unwrap();
        let varies = [params::Vary::parse("a.z=0:1:3").unwrap()];
        let whole = crate::design::shard::Shard::WHOLE;
        assert!(run_grid(&raw, "f", &varies, whole, |_| Ok(0.0)).is_err());
    }
}

/// Evaluates one edited copy of a geometry file through the whole loop (study settings), its
/// magnetic model taken from `cache` when an earlier point had the same magnetic inputs.
pub fn evaluate_table(
    table: Table,
    file: &str,
    cache: &super::model::ModelCache,
) -> Result<StudyRow, crate::Error> {
    let text = toml::to_string(&table).map_err(|e| DesignError::Parameter {
        file: file.to_string(),
        path: "(file)".into(),
        problem: e.to_string(),
    })?;
    let input = super::input::DesignInput::from_table(table, file)?;
    let eval = super::evaluate::evaluate(
        &input,
        text.as_bytes(),
        super::evaluate::EvalOptions::STUDY,
        Some(cache),
        &|_| {},
    )?;
    Ok(StudyRow::of(&eval))
}

/// The outcome of a Monte Carlo tolerance study counted honestly: every sample is in the
/// denominator; a sample that cannot be built or evaluated (e.g. clearance >= gap, where the
/// plate would hit the stator before touching the carriage) is a failure with its reason, not
/// "not evaluated".
#[derive(Debug, Clone, Serialize)]
pub struct MonteCarloYield {
    /// Samples drawn (the denominator of the yield).
    pub samples: usize,
    /// Evaluated and meeting every requirement.
    pub pass: usize,
    /// Evaluated, breaking at least one requirement.
    pub fail_requirements: usize,
    /// Not evaluable (infeasible or failed): counted as failures.
    pub fail_infeasible: usize,
    /// pass / samples.
    pub yield_fraction: f64,
    /// Failure reasons and their counts (requirement names, or the evaluation error's kind),
    /// most frequent first.
    pub reasons: Vec<(String, usize)>,
}

/// A short reason for a failed evaluation: the infeasibility named where it is recognised,
/// otherwise the error's first clause.
pub fn failure_reason(error: &str) -> String {
    if error.contains("clearance") && error.contains("smaller than the gap") {
        return "infeasible: clearance >= gap (the plate would hit the stator)".into();
    }
    let first = error.split(": ").take(2).collect::<Vec<_>>().join(": ");
    format!("not evaluable: {first}")
}

impl MonteCarloYield {
    /// Counts `samples`: evaluated and passing, evaluated and breaking a requirement (each broken
    /// requirement a reason), or failed (its stage and message shortened by [`failure_reason`]).
    pub fn of(samples: &[StudyPoint<StudyRow>]) -> MonteCarloYield {
        let mut reasons: std::collections::BTreeMap<String, usize> = Default::default();
        let (mut pass, mut fail_req, mut fail_inf) = (0, 0, 0);
        for p in samples {
            match &p.outcome {
                Ok(row) if row.all_requirements_pass => pass += 1,
                Ok(row) => {
                    fail_req += 1;
                    for f in &row.failed_requirements {
                        *reasons.entry(format!("requirement: {f}")).or_default() += 1;
                    }
                }
                Err(e) => {
                    fail_inf += 1;
                    *reasons.entry(failure_reason(&e.to_string())).or_default() += 1;
                }
            }
        }
        let mut reasons: Vec<(String, usize)> = reasons.into_iter().collect();
        reasons.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
        let n = samples.len();
        MonteCarloYield {
            samples: n,
            pass,
            fail_requirements: fail_req,
            fail_infeasible: fail_inf,
            yield_fraction: if n > 0 { pass as f64 / n as f64 } else { 0.0 },
            reasons,
        }
    }

    /// The yield as text for the terminal.
    pub fn text(&self, paths: &[String]) -> String {
        let mut s = format!(
            "Monte Carlo over {}: {} samples\n  meet every requirement: {} of {} (yield {:.1} %)\n  \
             fail a requirement: {}\n  fail as infeasible or not evaluable (counted as failures): {}\n",
            paths.join(", "),
            self.samples,
            self.pass,
            self.samples,
            100.0 * self.yield_fraction,
            self.fail_requirements,
            self.fail_infeasible
        );
        for (r, k) in &self.reasons {
            s.push_str(&format!("    {k:>6} x {r}\n"));
        }
        s
    }
}

#[cfg(test)]
mod yield_tests {
    use super::*;

    fn row(pass: bool) -> StudyRow {
        StudyRow {
            f1_hz: 1.0,
            contact_force_n: 1.0,
            operating_time_s: None,
            stroke_reduction_pct: 0.0,
            nrpe_reduction_pct: 0.0,
            current_120hz_ratio: 1.0,
            stick_margin: 1.0,
            all_requirements_pass: pass,
            failed_requirements: if pass {
                vec![]
            } else {
                vec!["contact force".into()]
            },
        }
    }

    #[test]
    fn infeasible_samples_count_as_failures_with_their_reason() {
        let pt = |outcome| StudyPoint {
            index: 0,
            values: vec![],
            outcome,
        };
        let s = vec![
            pt(Ok(row(true))),
            pt(Ok(row(false))),
            pt(Err(PointFailure {
                stage: "mechanics".into(),
                message: "p.toml: contact.clearance_um: clearance 70 um must be smaller than the gap 60 um".into(),
            })),
            pt(Ok(row(true))),
        ];
        let y = MonteCarloYield::of(&s);
        assert_eq!(
            (y.samples, y.pass, y.fail_requirements, y.fail_infeasible),
            (4, 2, 1, 1)
        );
        assert_eq!(y.yield_fraction, 0.5);
        assert!(y
            .reasons
            .iter()
            .any(|(r, k)| r.starts_with("infeasible: clearance") && *k == 1));
        assert!(y.text(&["gap.nominal_um".into()]).contains("2 of 4"));
    }
}
