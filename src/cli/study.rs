//! `stiffact study`: the grid study of `--vary` values and the Monte Carlo study of the file's
//! tolerances, whole or one shard.

use clap::Args;

use std::path::PathBuf;

use super::design::{default_out, load_input};
use crate::report::outdir::OutDir;

#[derive(Debug, Args)]
#[command(mut_arg("out", |a| a.help(
    "Output directory (default: `out/study-<geometry file stem>`)"
)))]
/// Arguments of `stiffact study`.
pub struct StudyArgs {
    /// Geometry file (TOML, mm).
    pub geometry: PathBuf,
    /// PARAM=FROM:TO:N, a dotted path to a numeric value of the file (repeatable: grid).
    #[arg(long = "vary")]
    pub vary: Vec<String>,
    /// Monte Carlo tolerance study with N samples over the file's `[tolerances]` section.
    #[arg(long = "monte-carlo")]
    pub monte_carlo: Option<usize>,
    /// Seed of the Monte Carlo sampler.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Evaluate only shard I of N (I from 1): the points whose 0-based index k has
    /// k mod N = I - 1; join the shards' --out directories with `stiffact merge`.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// `--out` and `--force`.
    #[command(flatten)]
    pub output: super::OutArgs,
    /// Print the study table as JSON.
    #[arg(long)]
    pub json: bool,
    /// `--tolerance`.
    #[command(flatten)]
    pub accuracy: super::ToleranceArgs,
}
/// Runs `stiffact study`: the grid study of the `--vary` values or the Monte Carlo study of the
/// file's `[tolerances]`, optionally one `--shard` of it, written into `--out` (default
/// `out/study-<geometry file stem>`). Errors: no `--vary` and no `--monte-carlo`, a bad spec or
/// geometry file (exit code 2), a study whose points all fail (1), the output directory not
/// writable (3).
pub fn run_study(args: StudyArgs) -> crate::error::Result<()> {
    let varies = args
        .vary
        .iter()
        .map(|v| crate::design::params::Vary::parse(v))
        .collect::<Result<Vec<_>, _>>()?;
    if varies.is_empty() && args.monte_carlo.is_none() {
        return Err(crate::Error::Argument {
            arg: "study".into(),
            problem: "give at least one --vary PARAM=FROM:TO:N or --monte-carlo N".into(),
        });
    }
    if let Some(n) = args.monte_carlo {
        check_monte_carlo(n)?;
    }
    let shard = match &args.shard {
        Some(s) => crate::design::shard::Shard::parse(s)?,
        None => crate::design::shard::Shard::WHOLE,
    };
    let total = crate::design::params::grid_size(&varies)?;
    check_shard(
        shard,
        (!varies.is_empty()).then_some(total),
        args.monte_carlo,
    )?;
    let (input, bytes) = load_input(&args.geometry)?;
    let input = args.accuracy.input(input)?;
    let sha = crate::design::provenance::sha256_hex(&bytes);
    let geom = &input.geometry;
    let out = args
        .output
        .out
        .clone()
        .unwrap_or_else(|| default_out(&args.geometry, "study-"));
    let dir = OutDir::open(&out, args.output.force, &[&args.geometry])?;
    let mut failures = Vec::new();
    // The "every point failed" rule is the whole study's: a shard reports it and exits 0 (its
    // points, failed ones included, are written); `merge` applies it to the merged study.
    let mut fail = |what: String| match shard.recorded() {
        None => failures.push(what),
        Some(s) => eprintln!(
            "study: shard {}/{}: {what} (the whole study's verdict is merge's)",
            s.index, s.count
        ),
    };
    if !varies.is_empty() {
        let header = crate::design::shard::StudyHeader {
            input_sha256: sha.clone(),
            total_points: total,
            shard: shard.recorded(),
        };
        if let Some(f) = grid_study(&args, geom, (&varies, shard, &header), dir.path(), &out)? {
            fail(f);
        }
    }
    if let Some(n) = args.monte_carlo {
        let header = crate::design::shard::StudyHeader {
            input_sha256: sha,
            total_points: n,
            shard: shard.recorded(),
        };
        if let Some((k, e)) = monte_carlo(&input, &header, args.seed, dir.path(), args.json)? {
            fail(format!(
                "every one of the {k} Monte Carlo samples failed, e.g. {e}"
            ));
        }
    }
    commit_study(dir, &failures)
}

/// `shard` of the grid of `grid` points and of the Monte Carlo study of `samples`: at most as
/// many shards as points ([`crate::design::shard::Shard::within`], the rule of `--pareto`), so
/// no shard exits 0 having computed nothing.
fn check_shard(
    shard: crate::design::shard::Shard,
    grid: Option<usize>,
    samples: Option<usize>,
) -> crate::error::Result<()> {
    if let Some(n) = grid {
        shard.within(
            n,
            &format!("a study grid of {n} points (--vary)"),
            "evaluate no point",
        )?;
    }
    if let Some(n) = samples {
        shard.within(
            n,
            &format!("a Monte Carlo study of {n} samples (--monte-carlo)"),
            "evaluate no sample",
        )?;
    }
    Ok(())
}

/// The grid study of `varies` (this shard's points, counted on the progress line) written
/// into `dir` and printed; the failure when every point failed.
fn grid_study(
    args: &StudyArgs,
    geom: &crate::geometry::Geometry,
    (varies, shard, header): (
        &[crate::design::params::Vary],
        crate::design::shard::Shard,
        &crate::design::shard::StudyHeader,
    ),
    dir: &std::path::Path,
    out: &std::path::Path,
) -> crate::error::Result<Option<String>> {
    let file = geom.source.clone();
    let mine = (0..header.total_points).filter(|&k| shard.takes(k)).count();
    let counter = super::progress::Counter::new(mine, "study: point");
    let cache = crate::design::model::ModelCache::new();
    let points = crate::design::study::run_grid(&geom.raw, &file, varies, shard, |t| {
        let r = crate::design::study::evaluate_table(t, &file, &cache);
        counter.inc();
        r
    })?;
    drop(counter);
    let failure = print_study(dir, header, varies, &points, args.json)?.map(|e| {
        format!(
            "every one of the {} study points failed, e.g. {e}",
            points.len()
        )
    });
    if !args.json {
        println!(
            "study: {} points written to {}",
            points.len(),
            out.display()
        );
    }
    Ok(failure)
}

/// Commits a study's (or a merge's) output directory; then an error (exit 1) naming why when
/// every point of a part failed.
pub fn commit_study(dir: OutDir, failures: &[String]) -> crate::error::Result<()> {
    dir.commit()?;
    if !failures.is_empty() {
        return Err(crate::design::DesignError::Stage {
            stage: "study".into(),
            problem: failures.join("; "),
        }
        .into());
    }
    Ok(())
}

/// Writes a grid study's outputs into `out` and prints its table (or JSON); the first error
/// when every point failed.
pub fn print_study(
    out: &std::path::Path,
    header: &crate::design::shard::StudyHeader,
    varies: &[crate::design::params::Vary],
    points: &[crate::design::study::StudyPoint<crate::design::study::StudyRow>],
    json: bool,
) -> crate::error::Result<Option<String>> {
    crate::report::study_report::write_study(out, header, varies, points)?;
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(points).unwrap_or_default()
        );
    } else {
        print!(
            "{}",
            crate::report::study_report::study_text(varies, points)
        );
    }
    Ok(all_failed(points.iter().map(|p| p.outcome.as_ref().err())))
}

/// The first error when every outcome is an error (and there is at least one).
fn all_failed<'a, E: std::fmt::Display + 'a>(
    mut errors: impl Iterator<Item = Option<&'a E>>,
) -> Option<String> {
    let first = errors.next()??.to_string();
    errors.all(|e| e.is_some()).then_some(first)
}

fn check_monte_carlo(n: usize) -> crate::error::Result<()> {
    crate::limits::Source::FLAGS.count(&crate::limits::flags::MONTE_CARLO, "--monte-carlo", n)?;
    Ok(())
}

/// Largest Monte Carlo sample.
pub use crate::design::study::MAX_MONTE_CARLO;

fn monte_carlo(
    input: &crate::design::input::DesignInput,
    header: &crate::design::shard::StudyHeader,
    seed: u64,
    out: &std::path::Path,
    json: bool,
) -> crate::error::Result<Option<(usize, String)>> {
    // checked before the file was read (run_study) and again by design::study::monte_carlo
    let n = header.total_points;
    let shard = header.shard.unwrap_or(crate::design::shard::Shard::WHOLE);
    let mc = crate::design::study::monte_carlo(input, n, seed, shard)?;
    let (paths, samples, dists) = (&mc.paths, &mc.samples, &mc.distributions);
    Ok(
        print_monte_carlo(out, header, seed, paths, samples, dists, json)?
            .map(|e| (samples.len(), e)),
    )
}

/// Writes a Monte Carlo study's outputs into `out` and prints its yield (or JSON); the first
/// error when every sample failed.
pub fn print_monte_carlo(
    out: &std::path::Path,
    header: &crate::design::shard::StudyHeader,
    seed: u64,
    paths: &[String],
    samples: &[crate::design::study::StudyPoint<crate::design::study::StudyRow>],
    dists: &[crate::design::tolerance::Distribution1],
    json: bool,
) -> crate::error::Result<Option<String>> {
    let yield_ = crate::design::study::MonteCarloYield::of(samples);
    crate::report::study_report::write_monte_carlo(
        out, header, seed, samples, paths, dists, &yield_,
    )?;
    let ok: Vec<&crate::design::study::StudyRow> = samples
        .iter()
        .filter_map(|p| p.outcome.as_ref().ok())
        .collect();
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "format_version": crate::report::data::FORMAT_VERSION,
                "yield": yield_,
                "distributions": dists,
            }))
            .unwrap_or_default()
        );
    } else {
        print!("{}", yield_.text(paths));
        println!(
            "distributions over the {} evaluated samples:\n{:>18} {:>12} {:>12} {:>12} {:>12} {:>12}",
            ok.len(),
            "quantity", "mean", "std", "p05", "p50", "p95"
        );
        for d in dists {
            println!(
                "{:>18} {:12.5e} {:12.5e} {:12.5e} {:12.5e} {:12.5e}",
                d.quantity, d.mean, d.std, d.p05, d.p50, d.p95
            );
        }
    }
    Ok(all_failed(samples.iter().map(|p| p.outcome.as_ref().err())))
}
