//! `stiffact optimize GEOMETRY --vary PATH[,PATH...]=LO:HI ... (--minimize | --maximize)
//! QUANTITY [--require NAME<=VALUE | NAME>=VALUE ...] [--max-evaluations N] [--out DIR]
//! [--json]`: the constrained optimum of a design ([`crate::design::optimum`]), re-evaluated by
//! the full design loop. Writes `optimized.toml`, `optimization.json`, `history.csv`,
//! `history.json`, the convergence plot and the design report of the optimum (`design/`).
//! With `--pareto A:DIR,B:DIR --points N [--shard I/S]` instead of `--minimize/--maximize`
//! the command runs [`super::pareto`] instead: the Pareto front of A against B.

use std::path::PathBuf;

use clap::Args;

use crate::design::chain::Quantity;
use crate::design::design_model::Record;
use crate::design::optimum::{self, Optimum, Request};
use crate::report::data::{col, Cell, Table};
use crate::report::plot::{Figure, LinePlot, Series};
use crate::report::section::{write_files, OutFile};

/// Arguments of `stiffact optimize`.
#[derive(Debug, Args)]
#[command(mut_arg("out", |a| a.help(
    "Output directory (default: `out/optimize-<geometry file stem>`)"
)))]
pub struct OptimizeArgs {
    /// Geometry file (TOML, mm).
    pub geometry: PathBuf,
    /// PATH[,PATH...]=LO:HI: file values moved together by the same amount (repeatable), the
    /// bounds those of the first, e.g. region.coil.rect.3=2.0:3.1. Values tied on the mesh
    /// (a shared boundary) move with the one named.
    #[arg(long = "vary", required = true)]
    pub vary: Vec<String>,
    /// Minimise this quantity (report.json key, e.g. actuator_height_mm).
    #[arg(long, conflicts_with = "maximize")]
    pub minimize: Option<String>,
    /// Maximise this quantity.
    #[arg(long)]
    pub maximize: Option<String>,
    /// A:DIR,B:DIR (DIR min or max): the Pareto front of A against B instead of one optimum,
    /// e.g. stroke_reduction_pct:max,current_120hz_ratio:min. The anchors (best A, best B),
    /// then A optimised with B no worse than levels spread evenly between the anchors' B;
    /// --max-evaluations, --max-rounds and --move-limit apply to each point's run.
    #[arg(long, conflicts_with_all = ["minimize", "maximize"], value_name = "A:DIR,B:DIR")]
    pub pareto: Option<String>,
    /// Points of the front with --pareto, the two anchors included (2 to 100; default 5).
    #[arg(long, requires = "pareto")]
    pub points: Option<usize>,
    /// With --pareto: run only shard I of S, the points whose index k has k mod S = I - 1
    /// (each shard also runs the two anchors); join the shards' --out directories with
    /// `stiffact merge`.
    #[arg(long, requires = "pareto", value_name = "I/S")]
    pub shard: Option<String>,
    /// NAME<=VALUE or NAME>=VALUE (repeatable); default: the file's `[requirements]` (with the
    /// defaults where it says nothing).
    #[arg(long = "require")]
    pub require: Vec<String>,
    /// Model evaluations allowed (all rounds).
    #[arg(long, default_value_t = crate::limits::flags::MAX_EVALUATIONS.default_count())]
    pub max_evaluations: usize,
    /// Rounds (a re-adapted mesh each).
    #[arg(long, default_value_t = crate::limits::flags::MAX_ROUNDS.default_count())]
    pub max_rounds: usize,
    /// Largest move of a variable in one round, as a share of its range (0 to 1).
    #[arg(long, default_value_t = crate::limits::flags::MOVE_LIMIT.default_value())]
    pub move_limit: f64,
    /// `--out` and `--force`.
    #[command(flatten)]
    pub output: super::OutArgs,
    /// Print optimization.json to stdout instead of the summary.
    #[arg(long)]
    pub json: bool,
}

fn bad(arg: &str, problem: String) -> crate::Error {
    crate::Error::Argument {
        arg: arg.into(),
        problem,
    }
}

/// The request of the flags (the file's requirements when no --require).
fn request(
    args: &OptimizeArgs,
    input: &crate::design::input::DesignInput,
) -> crate::error::Result<Request> {
    let (objective, maximize) = objective(args)?;
    request_for(args, input, objective, maximize)
}

/// The objective of `--minimize`/`--maximize`.
fn objective(args: &OptimizeArgs) -> crate::error::Result<(Quantity, bool)> {
    let (name, maximize) = match (&args.minimize, &args.maximize) {
        (Some(n), None) => (n, false),
        (None, Some(n)) => (n, true),
        _ => {
            return Err(bad(
                "--minimize/--maximize",
                "give one of them with a quantity, or --pareto A:DIR,B:DIR".into(),
            ))
        }
    };
    let objective = Quantity::parse(name).ok_or_else(|| {
        bad(
            if maximize { "--maximize" } else { "--minimize" },
            format!("{name:?} is not a quantity; one of {}", Quantity::keys()),
        )
    })?;
    Ok((objective, maximize))
}

/// The request of the flags with `objective` (the file's requirements when no --require).
pub fn request_for(
    args: &OptimizeArgs,
    input: &crate::design::input::DesignInput,
    objective: Quantity,
    maximize: bool,
) -> crate::error::Result<Request> {
    check_counts(args)?;
    let vars = optimum::parse_varies(&args.vary)?;
    let constraints = if args.require.is_empty() {
        optimum::file_constraints(input)?
    } else {
        optimum::parse_requires(&args.require)?
    };
    Ok(Request {
        vars,
        objective,
        maximize,
        constraints,
        max_evaluations: args.max_evaluations,
        max_rounds: args.max_rounds,
        move_limit: args.move_limit,
    })
}

/// The ranges of the optimiser's settings and of the number of variables
/// ([`crate::limits::flags`]), before anything is read.
fn check_counts(args: &OptimizeArgs) -> crate::error::Result<()> {
    use crate::limits::flags::{MAX_EVALUATIONS, MAX_ROUNDS, MOVE_LIMIT, OPTIMIZE_VARIABLES};
    let flags = crate::limits::Source::FLAGS;
    flags.count(&MAX_EVALUATIONS, "--max-evaluations", args.max_evaluations)?;
    flags.count(&MAX_ROUNDS, "--max-rounds", args.max_rounds)?;
    flags.check(&MOVE_LIMIT, "--move-limit", args.move_limit)?;
    flags.count(&OPTIMIZE_VARIABLES, "--vary (variables)", args.vary.len())?;
    Ok(())
}

/// The command as typed (for the written files' headers).
pub fn command_line(args: &OptimizeArgs) -> String {
    let mut c = format!("stiffact optimize {}", args.geometry.display());
    for v in &args.vary {
        c.push_str(&format!(" --vary {v}"));
    }
    if let Some(m) = &args.minimize {
        c.push_str(&format!(" --minimize {m}"));
    }
    if let Some(m) = &args.maximize {
        c.push_str(&format!(" --maximize {m}"));
    }
    if let Some(p) = &args.pareto {
        c.push_str(&format!(" --pareto {p}"));
    }
    if let Some(n) = args.points {
        c.push_str(&format!(" --points {n}"));
    }
    for r in &args.require {
        c.push_str(&format!(" --require \"{r}\""));
    }
    c
}

/// The run's outcome with the full design loop's values at the optimum.
#[derive(Debug, serde::Serialize)]
pub struct OptimizeOutput {
    /// The optimisation.
    pub optimum: Optimum,
    /// Every quantity by the full design loop on the written file (re-adapted mesh), in
    /// `design::chain::QUANTITIES` order.
    pub full_loop: Vec<Option<f64>>,
    /// Every constraint's value g (>= 0 met) by the full design loop.
    pub constraints_full_loop: Vec<f64>,
    /// The design report's requirement verdicts at the optimum.
    pub requirements: Vec<crate::design::requirements::Requirement>,
}

/// Runs `stiffact optimize` (see the module docs). Exit: 2 bad flags or file, 1 a failed
/// computation or an optimum that fails a constraint or requirement in the full design loop
/// (its files are written), 3 output not written.
pub fn run(args: OptimizeArgs) -> crate::error::Result<()> {
    refuse_pareto_flags(&args)?;
    let (input, _) = super::design::load_input(&args.geometry)?;
    let req = request(&args, &input)?;
    let out = args
        .output
        .out
        .clone()
        .unwrap_or_else(|| super::design::default_out(&args.geometry, "optimize-"));
    let dir = crate::report::outdir::OutDir::open(&out, args.output.force, &[&args.geometry])?;
    use std::io::IsTerminal;
    let tty = std::io::stderr().is_terminal();
    let progress = progress_printer(tty, req.objective.unit());
    let opt = optimum::run(&input, &req, &progress)?;
    let text = std::fs::read_to_string(&args.geometry).map_err(|source| {
        crate::geometry::GeometryError::Io {
            file: args.geometry.display().to_string(),
            source,
        }
    })?;
    let summary = header_summary(&opt);
    let file = optimum::optimized_file(&text, &opt, &command_line(&args), &summary)?;
    let final_input = crate::design::input::DesignInput::from_text(
        &file,
        &format!("{} (optimized)", args.geometry.display()),
    )?;
    if tty {
        eprintln!("optimize: the full design loop at the optimum");
    }
    let eval = crate::design::sensitivities::evaluate_for_report(
        &final_input,
        file.as_bytes(),
        None,
        &|_| {},
    )?;
    let full_loop = optimum::full_loop_values(&eval, &final_input.geometry);
    let constraints_full_loop: Vec<f64> = opt
        .request
        .constraints
        .iter()
        .map(|c| c.slack(full_loop[c.quantity.index()].unwrap_or(f64::NAN)).0)
        .collect();
    let output = OptimizeOutput {
        optimum: opt,
        full_loop,
        constraints_full_loop,
        requirements: eval.requirements.clone(),
    };
    crate::report::design_report::write_report(
        &eval,
        &final_input.geometry,
        eval.mesh.as_ref(),
        &dir.path().join("design"),
    )?;
    write_outputs(&output, &file, dir.path())?;
    let out = dir.commit()?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&output).unwrap_or_default()
        );
    } else {
        print!("{}", text_summary(&output, &out));
    }
    let failed = full_loop_failures(&output, args.require.is_empty());
    if !failed.is_empty() {
        return Err(crate::Error::Design(crate::design::DesignError::Stage {
            stage: "optimisation".into(),
            problem: format!(
                "the optimum fails in the full design loop (files written to {}): {}",
                out.display(),
                failed.join("; ")
            ),
        }));
    }
    Ok(())
}

/// `--points` and `--shard` belong to `--pareto`: refused without it (clap's `requires` does
/// not fire beside --minimize/--maximize, which conflict with --pareto).
fn refuse_pareto_flags(args: &OptimizeArgs) -> crate::error::Result<()> {
    for (flag, given) in [
        ("--points", args.points.is_some()),
        ("--shard", args.shard.is_some()),
    ] {
        if given {
            return Err(bad(flag, "only with --pareto A:DIR,B:DIR".into()));
        }
    }
    Ok(())
}

/// The progress line of every evaluation (on a terminal only): refused, or the objective in
/// `unit` with the worst constraint.
fn progress_printer(tty: bool, unit: &'static str) -> impl Fn(&Record, &[String]) {
    move |r: &Record, _names: &[String]| {
        if !tty {
            return;
        }
        match (&r.refused, r.objective, &r.worst) {
            (Some(why), _, _) => eprintln!("optimize: round {}: refused: {why}", r.round),
            (None, Some(f), Some((name, g))) => eprintln!(
                "optimize: round {}, evaluation: objective {f:.6} {unit}, worst constraint \
                 {name} at {:+.3e} of its limit",
                r.round, g
            ),
            (None, Some(f), None) => {
                eprintln!(
                    "optimize: round {}, evaluation: objective {f:.6} {unit}",
                    r.round
                )
            }
            _ => {}
        }
    }
}

/// What fails at the optimum in the full design loop: each constraint violated (or not
/// evaluated) and, when `requirements_judged` (no `--require`: the file's requirements are the
/// constraints), each failed requirement.
fn full_loop_failures(output: &OptimizeOutput, requirements_judged: bool) -> Vec<String> {
    output
        .optimum
        .request
        .constraints
        .iter()
        .zip(&output.constraints_full_loop)
        .filter(|(_, g)| g.is_nan() || **g < 0.0)
        .map(|(c, g)| format!("{} (g = {g:.4e})", c.name()))
        .chain(
            output
                .requirements
                .iter()
                .filter(|r| !r.pass && requirements_judged)
                .map(|r| format!("requirement {}", r.name)),
        )
        .collect()
}

fn header_summary(opt: &Optimum) -> Vec<String> {
    let q = opt.request.objective;
    let first = opt.rounds.first().map_or(f64::NAN, |r| r.objective[0]);
    let last = opt.fixed_mesh[q.index()].unwrap_or(f64::NAN);
    let mut s = vec![format!(
        "{} {}: {} -> {} {} (fixed mesh of the last round; the full design loop on this file \
         is in the run's optimization.json)",
        if opt.request.maximize {
            "maximise"
        } else {
            "minimise"
        },
        q.key(),
        num(first),
        num(last),
        q.unit()
    )];
    s.push(format!(
        "{} model evaluations in {} rounds, {} transient runs",
        opt.evaluations,
        opt.rounds.len(),
        opt.transient_runs
    ));
    for a in opt.active() {
        s.push(format!(
            "active: {} (multiplier {:.4e} {} per unit)",
            a.what,
            a.multiplier,
            q.unit()
        ));
    }
    s
}

fn num(v: f64) -> String {
    crate::report::design_report::readable(v)
}

/// history.csv: one line per evaluation.
fn history_table(opt: &Optimum) -> Table {
    let mut cols = vec![
        col("evaluation", "", "evaluation number, from 1"),
        col("round", "", "round (mesh) of the run"),
    ];
    for v in &opt.request.vars {
        cols.push(col(&v.paths[0], "", "variable value (the file's unit)"));
    }
    cols.push(col(
        "objective",
        "",
        "objective value (the quantity's unit)",
    ));
    for c in &opt.request.constraints {
        cols.push(col(
            &format!("g: {}", c.name()),
            "",
            "constraint value g (>= 0 met), the quantity's unit",
        ));
    }
    cols.push(col(
        "worst_share",
        "",
        "smallest g / |limit| (negative: violated)",
    ));
    cols.push(col(
        "refused",
        "",
        "why the point was refused (empty: evaluated)",
    ));
    let mut t = Table::new("every evaluation of the run", cols);
    let nc = opt.request.constraints.len();
    for (k, r) in opt.history.iter().enumerate() {
        let mut row = vec![Cell::Int(k as i64 + 1), Cell::Int(r.round as i64)];
        row.extend(r.values.iter().map(|&v| Cell::Num(v)));
        row.push(r.objective.map_or(Cell::Empty, Cell::Num));
        for j in 0..nc {
            row.push(r.constraints.get(j).map_or(Cell::Empty, |&g| Cell::Num(g)));
        }
        row.push(r.worst.as_ref().map_or(Cell::Empty, |w| Cell::Num(w.1)));
        row.push(Cell::Text(r.refused.clone().unwrap_or_default()));
        t.row(row);
    }
    t
}

fn convergence_plot(opt: &Optimum) -> Figure {
    let q = opt.request.objective;
    let (mut k, mut f, mut w) = (Vec::new(), Vec::new(), Vec::new());
    for (i, r) in opt.history.iter().enumerate() {
        if let (Some(obj), Some(worst)) = (r.objective, &r.worst) {
            k.push(i as f64 + 1.0);
            f.push(obj);
            w.push(worst.1);
        }
    }
    let mut top = LinePlot::new(
        "Objective",
        "Evaluation",
        format!("{} ({})", q.key(), q.unit()),
    );
    top.series.push(Series::new(q.key(), k.clone(), f));
    let mut bottom = LinePlot::new("Worst constraint", "Evaluation", "g / |limit| (>= 0 met)");
    bottom
        .series
        .push(Series::new("worst constraint", k.clone(), w));
    bottom.series.push(Series::new(
        "limit",
        vec![1.0, k.len().max(1) as f64],
        vec![0.0, 0.0],
    ));
    Figure::stacked(
        format!("stiffact optimize: {}", opt.source),
        vec![top, bottom],
    )
}

fn write_outputs(
    o: &OptimizeOutput,
    file: &str,
    dir: &std::path::Path,
) -> crate::error::Result<()> {
    let history = history_table(&o.optimum);
    let fig = convergence_plot(&o.optimum);
    let files = vec![
        OutFile {
            name: "optimized.toml".into(),
            bytes: file.as_bytes().to_vec(),
            about: "the input file at the optimum: changed values marked # OPTIMIZED".into(),
            columns: vec![],
        },
        OutFile {
            name: "optimization.json".into(),
            bytes: json(o)?,
            about: "the run: request, rounds, active constraints and multipliers, every \
                    quantity at the optimum on the fixed mesh and by the full design loop"
                .into(),
            columns: vec![],
        },
        OutFile {
            name: "history.json".into(),
            bytes: json(&o.optimum.history)?,
            about: "every evaluation: variables, every quantity, constraints, refusals".into(),
            columns: vec![],
        },
        OutFile {
            name: "history.csv".into(),
            bytes: history.to_csv()?,
            about: history.about.clone(),
            columns: history.columns.clone(),
        },
        OutFile {
            name: "plots/convergence.svg".into(),
            bytes: fig.to_svg()?.into_bytes(),
            about: "objective and worst constraint per evaluation (SVG)".into(),
            columns: vec![],
        },
        OutFile {
            name: "plots/convergence.png".into(),
            bytes: fig.to_png()?,
            about: "objective and worst constraint per evaluation (PNG)".into(),
            columns: vec![],
        },
    ];
    write_files(
        dir,
        &format!("stiffact optimize: {}", o.optimum.source),
        &files,
    )?;
    Ok(())
}

/// A value as versioned JSON bytes.
fn json<T: serde::Serialize>(v: &T) -> crate::error::Result<Vec<u8>> {
    Ok(crate::report::data::versioned_json(v)?.into_bytes())
}

/// The text summary: the objective, each constraint on the fixed mesh and in the full loop,
/// the active ones with their multipliers, the variables.
pub fn text_summary(o: &OptimizeOutput, out: &std::path::Path) -> String {
    let opt = &o.optimum;
    let q = opt.request.objective;
    let mut t = format!(
        "stiffact optimize: {} ({} evaluations, {} rounds, {} transient runs, {:.1} s)\n",
        opt.source,
        opt.evaluations,
        opt.rounds.len(),
        opt.transient_runs,
        opt.elapsed_s
    );
    let first = opt.rounds.first().map_or(f64::NAN, |r| r.objective[0]);
    let opt_v = |v: Option<f64>| v.map_or("n/a".to_string(), num);
    t.push_str(&format!(
        "  {} {}: start {} -> optimum {} (fixed mesh), {} (full design loop) {}\n",
        if opt.request.maximize {
            "maximise"
        } else {
            "minimise"
        },
        q.key(),
        num(first),
        opt_v(opt.fixed_mesh[q.index()]),
        opt_v(o.full_loop[q.index()]),
        q.unit()
    ));
    t.push_str("  variables:\n");
    for (v, x) in opt.request.vars.iter().zip(&opt.values) {
        t.push_str(&format!(
            "    {:<44} {:>10} -> {:>10}   [{}, {}]\n",
            v.paths.join(" = "),
            num(v.start),
            num(*x),
            v.lo,
            v.hi
        ));
    }
    t.push_str("  constraints (values):          fixed mesh   full loop\n");
    for (j, c) in opt.request.constraints.iter().enumerate() {
        let i = c.quantity.index();
        t.push_str(&format!(
            "    {:<34} {:>10} {:>10}  {}\n",
            c.name(),
            opt_v(opt.fixed_mesh[i]),
            opt_v(o.full_loop[i]),
            if o.constraints_full_loop[j] >= 0.0 {
                "met"
            } else {
                "VIOLATED"
            }
        ));
    }
    t.push_str("  active at the optimum (multiplier: objective gained per unit relaxed):\n");
    for a in opt.active() {
        t.push_str(&format!("    {:<60} {:+.4e}\n", a.what, a.multiplier));
    }
    t.push_str("  requirements of the full design loop:\n");
    for r in &o.requirements {
        let (v, l, u) = r.for_display();
        t.push_str(&format!(
            "    {:<42} {:>10} {:<3} {} {:>8} {}\n",
            r.name,
            num(v),
            u,
            r.bound.symbol(),
            num(l),
            if r.pass { "pass" } else { "FAIL" }
        ));
    }
    t.push_str(&format!("  written: {}\n", out.display()));
    t
}
