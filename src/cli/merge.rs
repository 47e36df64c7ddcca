//! `stiffact merge DIR... --out DIR`: joins the `--out` directories of `stiffact study
//! --shard I/N` runs into the outputs of the whole study (`study.json`, `study.csv`, the
//! Pareto plot; `monte_carlo.json`, `monte_carlo.csv`), the same bytes as one run's
//! (`design::shard`); or of `stiffact optimize --pareto --shard I/S` runs into the whole front
//! (`design::pareto`).

use crate::design::shard::{self, ShardRecord, StudyHeader};
use crate::report::outdir::OutDir;
use std::path::PathBuf;

/// Arguments of `stiffact merge`.
#[derive(Debug, clap::Args)]
#[command(mut_arg("out", |a| a.help("Output directory of the merged study").required(true)))]
pub struct MergeArgs {
    /// The shards' output directories (each written by `stiffact study ... --shard I/N`).
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// `--out` and `--force`.
    #[command(flatten)]
    pub output: super::OutArgs,
    /// Print the merged table as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs `stiffact merge`.
pub fn run(args: MergeArgs) -> crate::error::Result<()> {
    // clap refuses a missing --out (`required(true)` above); this names it should that change.
    let out = args
        .output
        .out
        .clone()
        .ok_or_else(|| crate::Error::Argument {
            arg: "--out".into(),
            problem: "required: the directory of the merged study".into(),
        })?;
    if args.dirs.len() > shard::MAX_SHARDS {
        return Err(crate::Error::Argument {
            arg: "merge".into(),
            problem: format!(
                "{} directories; at most {}",
                args.dirs.len(),
                shard::MAX_SHARDS
            ),
        });
    }
    let has = |f: &str| args.dirs.iter().filter(|d| d.join(f).is_file()).count();
    let (grid, mc, front) = (
        has("study.json"),
        has("monte_carlo.json"),
        has("pareto.json"),
    );
    let n = args.dirs.len();
    if front == n && grid + mc == 0 {
        return super::pareto::merge(&args.dirs, &out, args.output.force, args.json);
    }
    if (grid != 0 && grid != n) || (mc != 0 && mc != n) || grid + mc == 0 || front != 0 {
        return Err(crate::Error::Argument {
            arg: "merge".into(),
            problem: format!(
                "of the {n} directories, {grid} hold study.json, {mc} monte_carlo.json and \
                 {front} pareto.json: give the --out directories of every shard of one study \
                 or one Pareto front"
            ),
        });
    }
    let inputs: Vec<&std::path::Path> = args.dirs.iter().map(PathBuf::as_path).collect();
    let dir = OutDir::open(&out, args.output.force, &inputs)?;
    let mut failures = Vec::new();
    if grid == n {
        failures.extend(merge_grid(&args, &dir, &out)?);
    }
    if mc == n {
        failures.extend(merge_monte_carlo(&args, &dir)?);
    }
    super::study::commit_study(dir, &failures)
}

/// Merges the shards of a grid study into `dir` (printing it unless `--json`); the failure
/// when every point failed.
fn merge_grid(
    args: &MergeArgs,
    dir: &OutDir,
    out: &std::path::Path,
) -> crate::error::Result<Option<String>> {
    let n = args.dirs.len();
    let records = read_all(&args.dirs, "study.json", "points")?;
    let rest = records[0].rest.clone();
    let header = whole(&records[0].header);
    let varies: Vec<crate::design::params::Vary> = serde_json::from_value(rest["vary"].clone())
        .map_err(|e| crate::Error::Argument {
            arg: "merge".into(),
            problem: format!("{}: study.json: vary: {e}", records[0].dir),
        })?;
    let grid = varies.iter().try_fold(1usize, |a, v| a.checked_mul(v.n));
    if grid != Some(header.total_points) {
        return Err(crate::Error::Argument {
            arg: "merge".into(),
            problem: format!(
                "{}: study.json: total_points = {} but the grid of \"vary\" has {} points",
                records[0].dir,
                header.total_points,
                grid.map_or("too many".to_string(), |g| g.to_string())
            ),
        });
    }
    let owners: Vec<(shard::Shard, String)> = records
        .iter()
        .map(|r| (r.header.shard.unwrap_or(shard::Shard::WHOLE), r.dir.clone()))
        .collect();
    let points = shard::merge(records)?;
    check_on_grid(&varies, &points, &owners)?;
    let failure =
        super::study::print_study(dir.path(), &header, &varies, &points, args.json)?.map(|e| {
            format!(
                "every one of the {} study points failed, e.g. {e}",
                points.len()
            )
        });
    if !args.json {
        println!(
            "merge: {} study points from {n} shards written to {}",
            points.len(),
            out.display()
        );
    }
    Ok(failure)
}

/// Each merged point's values are the grid's at its index (the grid of `varies`), else the
/// record of the shard in `owners` that holds the point is refused: its row would be printed
/// under values it was not evaluated at.
fn check_on_grid(
    varies: &[crate::design::params::Vary],
    points: &[crate::design::point::StudyPoint<crate::design::study::StudyRow>],
    owners: &[(shard::Shard, String)],
) -> crate::error::Result<()> {
    let grid = crate::design::params::grid(varies)?;
    let Some(p) = points
        .iter()
        .find(|p| grid.get(p.index).is_none_or(|g| *g != p.values))
    else {
        return Ok(());
    };
    let owner = owners.iter().find(|(s, _)| s.takes(p.index));
    let shown = |v: &[f64]| {
        let v: Vec<String> = v.iter().map(|&x| crate::format::num(x)).collect();
        format!("[{}]", v.join(", "))
    };
    Err(crate::Error::Argument {
        arg: "merge".into(),
        problem: format!(
            "{}: study.json: point {} records the values {}, but the grid of \"vary\" has {} \
             there",
            owner.map_or("a shard", |o| o.1.as_str()),
            p.index,
            shown(&p.values),
            grid.get(p.index).map_or("no point".into(), |g| shown(g))
        ),
    })
}

/// Merges the shards of a Monte Carlo study into `dir`; the failure when every sample failed.
fn merge_monte_carlo(args: &MergeArgs, dir: &OutDir) -> crate::error::Result<Option<String>> {
    let records = read_all(&args.dirs, "monte_carlo.json", "samples")?;
    let rest = records[0].rest.clone();
    let header = whole(&records[0].header);
    let bad = |what: &str| crate::Error::Argument {
        arg: "merge".into(),
        problem: format!("{}: monte_carlo.json: no valid \"{what}\"", records[0].dir),
    };
    let seed = rest["seed"].as_u64().ok_or_else(|| bad("seed"))?;
    let paths: Vec<String> =
        serde_json::from_value(rest["paths"].clone()).map_err(|_| bad("paths"))?;
    let samples = shard::merge(records)?;
    let dists = crate::design::study::distributions(&samples)?;
    let failure = super::study::print_monte_carlo(
        dir.path(),
        &header,
        seed,
        &paths,
        &samples,
        &dists,
        args.json,
    )?;
    Ok(failure.map(|e| {
        format!(
            "every one of the {} Monte Carlo samples failed, e.g. {e}",
            samples.len()
        )
    }))
}

fn read_all(
    dirs: &[PathBuf],
    file: &str,
    points_key: &str,
) -> Result<Vec<ShardRecord>, shard::MergeError> {
    dirs.iter()
        .map(|d| ShardRecord::read(d, (file, points_key), crate::report::data::FORMAT_VERSION))
        .collect()
}

/// The header of the whole study the shards belong to.
fn whole(h: &StudyHeader) -> StudyHeader {
    StudyHeader {
        shard: None,
        ..h.clone()
    }
}
