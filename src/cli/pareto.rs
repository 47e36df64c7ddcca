//! `stiffact optimize GEOMETRY --vary ... --pareto A:DIR,B:DIR [--points N] [--shard I/S]
//! [--require ...] [--out DIR] [--json]`: the Pareto front of two quantities
//! ([`crate::design::pareto`]). Writes `pareto.csv`, `pareto.json`, `pareto.svg`/`.png` and,
//! per feasible point, `points/point-K.toml` (the input at that point, changed lines marked);
//! `stiffact merge` joins the `--out` directories of the shards.

use std::path::{Path, PathBuf};

use crate::design::design_model::{values_in, Record};
use crate::design::pareto::{self, DesignRuns, PointDetail, Status};
use crate::design::pareto_record::{self, FrontRecord, FrontRequest};
use crate::design::shard::{Shard, StudyHeader};
use crate::report::outdir::OutDir;
use crate::report::section::OutFile;

use super::optimize::OptimizeArgs;

/// Runs `stiffact optimize --pareto` (see the module docs). Exit: 2 bad flags or file, 1 an
/// anchor failed or ended infeasible (nothing written), 3 output not written; points that fail
/// or end infeasible between the anchors are recorded as such (exit 0).
pub fn run(args: &OptimizeArgs) -> crate::error::Result<()> {
    let spec = args.pareto.as_deref().unwrap_or_default();
    let (a, b) = pareto::parse_pareto(spec)?;
    let n = pareto::check_points(
        args.points
            .unwrap_or(crate::limits::flags::PARETO_POINTS.default_count()),
    )?;
    let shard = match &args.shard {
        Some(s) => pareto::check_shard(Shard::parse(s)?, n)?,
        None => Shard::WHOLE,
    };
    let (input, bytes) = super::design::load_input(&args.geometry)?;
    let req = super::optimize::request_for(args, &input, a.quantity, a.maximize)?;
    let x0 = values_in(&input, &req.vars)?;
    let out = args.output.out.clone().unwrap_or_else(|| {
        let stem = args
            .geometry
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "design".into());
        PathBuf::from("out").join(format!("pareto-{stem}"))
    });
    let dir = OutDir::open(&out, args.output.force, &[&args.geometry])?;
    use std::io::IsTerminal;
    let tty = std::io::stderr().is_terminal();
    let progress = move |r: &Record, _names: &[String]| {
        if !tty {
            return;
        }
        match (&r.refused, r.objective, &r.worst) {
            (Some(why), _, _) => eprintln!("optimize --pareto: round {}: refused: {why}", r.round),
            (None, Some(f), Some((name, g))) => eprintln!(
                "optimize --pareto: round {}, evaluation: objective {f:.6}, worst constraint \
                 {name} at {:+.3e} of its limit",
                r.round, g
            ),
            _ => {}
        }
    };
    let on_point = move |t: &pareto::Task| {
        if tty {
            let what = match t.level {
                None => format!("anchor: {} alone", t.objective.name()),
                Some(l) => format!(
                    "{} with {} {} {l:.6e}",
                    t.objective.name(),
                    t.b.quantity.key(),
                    if t.b.maximize { ">=" } else { "<=" }
                ),
            };
            eprintln!("optimize --pareto: point {} of {n}: {what}", t.k);
        }
    };
    let request = FrontRequest::of(&req, &x0);
    let mut runs = DesignRuns {
        input: &input,
        request: req,
        on_record: &progress,
    };
    let front = pareto::front(&mut runs, (a, b), n, &x0, shard, &on_point)?;
    let record = FrontRecord {
        header: StudyHeader {
            input_sha256: crate::design::provenance::sha256_hex(&bytes),
            total_points: n,
            shard: shard.recorded(),
        },
        request,
        front,
    };
    let text = String::from_utf8_lossy(&bytes).into_owned();
    let command = super::optimize::command_line(args);
    let source = input.geometry.source.clone();
    let files = point_files(&text, &source, &record, &runs.request.vars, &x0, &command)?;
    finish(dir, &record, files, args.json)
}

/// `points/point-K.toml` of every feasible point: the input at the point, changed lines marked.
fn point_files(
    text: &str,
    source: &str,
    r: &FrontRecord<PointDetail>,
    vars: &[crate::design::design_model::Variable],
    x0: &[f64],
    command: &str,
) -> crate::error::Result<Vec<OutFile>> {
    let vars: Vec<_> = vars
        .iter()
        .zip(x0)
        .map(|(v, &x)| crate::design::design_model::Variable {
            start: x,
            ..v.clone()
        })
        .collect();
    let mut out = Vec::new();
    for p in &r.front.points {
        let (Status::Feasible, Some(x)) = (p.status, &p.x) else {
            continue;
        };
        let summary = vec![format!(
            "point {} of the Pareto front ({}): {} = {}, {} = {} (the run's last mesh)",
            p.k,
            p.role,
            r.front.a.quantity.key(),
            p.a.map_or("n/a".into(), crate::format::readable),
            r.front.b.quantity.key(),
            p.b.map_or("n/a".into(), crate::format::readable),
        )];
        let file = crate::design::optimum::marked_file(text, source, &vars, x, command, &summary)?;
        out.push(OutFile {
            name: format!("points/point-{}.toml", p.k),
            bytes: file.into_bytes(),
            about: format!(
                "the input file at point {} of the front (changed values marked # OPTIMIZED)",
                p.k
            ),
            columns: vec![],
        });
    }
    Ok(out)
}

/// Writes the front's files into `dir`, commits it and prints the front (or its JSON).
fn finish(
    dir: OutDir,
    record: &FrontRecord<PointDetail>,
    files: Vec<OutFile>,
    json: bool,
) -> crate::error::Result<()> {
    crate::report::pareto_report::write_pareto(dir.path(), record, files)?;
    let out = dir.commit()?;
    if json {
        println!(
            "{}",
            crate::report::data::versioned_json(record).unwrap_or_default()
        );
    } else {
        print!("{}", crate::report::pareto_report::pareto_text(record));
        println!("  written: {}", out.display());
    }
    let bad: Vec<String> = record
        .front
        .points
        .iter()
        .filter(|p| p.status != Status::Feasible || p.dominated_by.is_some())
        .map(|p| match p.dominated_by {
            Some(q) if p.status == Status::Feasible => {
                format!("point {} is dominated by point {q}", p.k)
            }
            _ => format!("point {} is {}", p.k, p.status.word()),
        })
        .collect();
    if !bad.is_empty() {
        eprintln!("optimize --pareto: {}", bad.join("; "));
    }
    Ok(())
}

/// `stiffact merge` of the `--out` directories of `stiffact optimize --pareto --shard I/S` runs:
/// the whole front, its points' files copied from the shards.
pub fn merge(dirs: &[PathBuf], out: &Path, force: bool, json: bool) -> crate::error::Result<()> {
    let records = dirs
        .iter()
        .map(|d| {
            Ok((
                d.display().to_string(),
                pareto_record::read_record(d, crate::report::data::FORMAT_VERSION)?,
            ))
        })
        .collect::<Result<Vec<_>, crate::design::shard::MergeError>>()?;
    let mut files = Vec::new();
    for ((_, r), d) in records.iter().zip(dirs) {
        for p in r
            .front
            .points
            .iter()
            .filter(|p| p.status == Status::Feasible)
        {
            let name = format!("points/point-{}.toml", p.k);
            let bytes = pareto_record::read_point_file(d, &name)?;
            files.push(OutFile {
                name,
                bytes,
                about: format!(
                    "the input file at point {} of the front (changed values marked # OPTIMIZED)",
                    p.k
                ),
                columns: vec![],
            });
        }
    }
    files.sort_by_key(|f| {
        f.name
            .trim_start_matches("points/point-")
            .trim_end_matches(".toml")
            .parse::<usize>()
            .unwrap_or(usize::MAX)
    });
    let merged = pareto_record::merge(records)?;
    let inputs: Vec<&Path> = dirs.iter().map(PathBuf::as_path).collect();
    let dir = OutDir::open(out, force, &inputs)?;
    finish(dir, &merged, files, json)
}
