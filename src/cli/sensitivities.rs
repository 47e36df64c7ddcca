//! `stiffact sensitivities GEOMETRY [--of QUANTITY ...] [--top N] [--json] [--out DIR]`: the
//! derivative of every headline with respect to every file value that moves it
//! ([`crate::design::sensitivities`]), absolute and normalised (% of the quantity per % of the
//! parameter), printed per quantity with the largest first; `--out` writes
//! `sensitivities.json` and `sensitivities.csv`.

use std::path::PathBuf;

use clap::Args;

use crate::design::chain::{Quantity, QUANTITIES};
use crate::design::sensitivities::{self, Options, Sensitivities};
use crate::report::data::{Cell, Table};
use crate::report::section::{write_files, OutFile};

/// Arguments of `stiffact sensitivities`.
#[derive(Debug, Args)]
#[command(mut_arg("out", |a| a.help(
    "Output directory for sensitivities.json and sensitivities.csv"
)))]
pub struct SensitivitiesArgs {
    /// Geometry file (TOML, mm).
    pub geometry: PathBuf,
    /// A quantity to print (repeatable; default: all), by its report.json key, e.g.
    /// contact_force_n, operating_time_s, f1_hz, stick_margin, actuator_height_mm. The
    /// operating time (two eddy-current transients per parameter) is computed only when named
    /// here or when no --of is given.
    #[arg(long = "of")]
    pub of: Vec<String>,
    /// Rows printed per quantity (largest normalised sensitivity first; all are in --json and
    /// --out).
    #[arg(long, default_value_t = crate::limits::flags::SENSITIVITY_TOP.default_count())]
    pub top: usize,
    /// `--out` and `--force`.
    #[command(flatten)]
    pub output: super::OutArgs,
    /// Print the whole table as JSON.
    #[arg(long)]
    pub json: bool,
}

/// The quantities of `--of` (all when none).
fn quantities(of: &[String]) -> crate::error::Result<Vec<Quantity>> {
    if of.is_empty() {
        return Ok(QUANTITIES.to_vec());
    }
    let mut qs: Vec<Quantity> = Vec::new();
    for k in of.iter().flat_map(|s| s.split(',')) {
        let bad = |problem: String| crate::Error::Argument {
            arg: format!("--of {k}"),
            problem,
        };
        let q = Quantity::parse(k)
            .ok_or_else(|| bad(format!("not a quantity; one of {}", Quantity::keys())))?;
        if qs.contains(&q) {
            return Err(bad("given twice: each quantity is one table".into()));
        }
        qs.push(q);
    }
    Ok(qs)
}

/// Runs `stiffact sensitivities` (see the module docs). Errors: a bad flag or file (exit 2), a
/// failed solve (1), `--out` not writable (3).
pub fn run(args: SensitivitiesArgs) -> crate::error::Result<()> {
    let qs = quantities(&args.of)?;
    crate::limits::Source::FLAGS.count(
        &crate::limits::flags::SENSITIVITY_TOP,
        "--top",
        args.top,
    )?;
    let (input, _) = super::design::load_input(&args.geometry)?;
    let dir = crate::report::outdir::open_optional(
        args.output.out.as_deref(),
        args.output.force,
        &[&args.geometry],
    )?;
    let pb = super::design::stage_progress();
    pb.set_message("sensitivities: magnetic model");
    let (model, _) = crate::design::model::build(&input, None, &|| {})?;
    let opts = Options {
        operating_time: qs.contains(&Quantity::OperatingTime),
    };
    let s = sensitivities::compute(&input, &model, opts, &|m| {
        pb.set_message(format!("sensitivities: {m}"))
    })?;
    pb.finish_and_clear();
    if let Some(d) = &dir {
        write_outputs(&s, d.path())?;
    }
    crate::report::outdir::commit_optional(dir)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&s).unwrap_or_default());
    } else {
        print!("{}", text(&s, &qs, args.top));
    }
    Ok(())
}

/// The long-format CSV: one line per parameter and quantity.
pub fn csv_table(s: &Sensitivities) -> Table {
    let mut t = Table::new(
        "derivative of every quantity with respect to every parameter (one line each)",
        crate::report::what_moves_section::sensitivity_columns(),
    );
    let cell = |v: Option<f64>| v.map_or(Cell::Empty, Cell::Num);
    for q in QUANTITIES {
        let i = q.index();
        for r in &s.rows {
            t.row(vec![
                Cell::Text(q.key().into()),
                Cell::Text(q.unit().into()),
                cell(s.value(q)),
                Cell::Text(r.parameter.name()),
                Cell::Text(r.parameter.unit.clone()),
                Cell::Num(r.parameter.value),
                cell(r.derivative[i]),
                cell(r.normalised[i]),
            ]);
        }
    }
    t
}

fn write_outputs(s: &Sensitivities, dir: &std::path::Path) -> crate::error::Result<()> {
    let table = csv_table(s);
    let files = vec![
        OutFile {
            name: "sensitivities.json".into(),
            bytes: crate::report::data::versioned_json(s)?.into_bytes(),
            about: "the whole table: values, derivatives, normalised, notes, method".into(),
            columns: vec![],
        },
        OutFile {
            name: "sensitivities.csv".into(),
            bytes: table.to_csv()?,
            about: table.about.clone(),
            columns: table.columns.clone(),
        },
    ];
    write_files(
        dir,
        &format!("stiffact sensitivities: {}", s.source),
        &files,
    )?;
    Ok(())
}

fn num(v: f64) -> String {
    crate::report::design_report::readable(v)
}

/// The text table: per quantity its value and the `top` largest rows.
pub fn text(s: &Sensitivities, qs: &[Quantity], top: usize) -> String {
    let m = &s.magnetic;
    let mut t = format!(
        "stiffact sensitivities: {} ({} parameters, {} transient runs, {:.1} s)\n  magnetic \
         force {} N at the {} gap {} um and {} A ({} nodes, {} Newton steps)\n",
        s.source,
        s.rows.len(),
        s.transient_runs,
        s.elapsed_s,
        num(m.force_n),
        if m.at_rest_gap { "rest" } else { "contact" },
        num(m.gap_m * 1e6),
        num(m.current_a),
        m.nodes,
        m.newton_iterations
    );
    for &q in qs {
        let v = s.value(q);
        t.push_str(&format!(
            "\n{} = {} {}\n",
            q.key(),
            v.map_or("n/a".into(), num),
            q.unit()
        ));
        let rows = s.largest(q, top);
        if rows.is_empty() {
            t.push_str("  (no parameter moves it)\n");
            continue;
        }
        t.push_str(&format!(
            "  {:<46} {:>12} {:>7} {:>13} {:>10}\n",
            "parameter", "value", "unit", "dQ/dp", "%/%"
        ));
        for r in rows {
            let i = q.index();
            t.push_str(&format!(
                "  {:<46} {:>12} {:>7} {:>13} {:>10}\n",
                r.parameter.name(),
                num(r.parameter.value),
                r.parameter.unit,
                r.derivative[i].map_or("n/a".into(), |d| format!("{d:+.4e}")),
                r.normalised[i].map_or("-".into(), |d| format!("{d:+.4}"))
            ));
        }
    }
    let notes: Vec<String> = s
        .rows
        .iter()
        .flat_map(|r| {
            r.notes
                .iter()
                .map(move |n| format!("{}: {n}", r.parameter.name()))
        })
        .collect();
    if !notes.is_empty() {
        t.push_str("\nnotes:\n");
        for n in notes {
            t.push_str(&format!("  {n}\n"));
        }
    }
    t.push_str("\nmethod:\n");
    for m in &s.method {
        t.push_str(&format!("  - {m}\n"));
    }
    t
}
