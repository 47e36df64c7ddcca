//! `stiffact check-force`: the contact force against measured points, and the fit.

use clap::Args;

use std::path::PathBuf;

use super::design::{load_geometry, read_input, stage_progress};
use crate::report::outdir;

/// Arguments of `stiffact check-force`.
#[derive(Debug, Args)]
#[command(mut_arg("out", |a| a.help("Output directory for the comparison table and plot")))]
pub struct CheckForceArgs {
    /// Geometry file (TOML, mm).
    pub geometry: PathBuf,
    /// Measured points: CSV with columns current_a, force_n.
    #[arg(long)]
    pub measured: PathBuf,
    /// Fit a numeric geometry-file value by least squares (dotted path, repeatable),
    /// e.g. --fit gap.nominal_um.
    #[arg(long = "fit")]
    pub fit: Vec<String>,
    /// Factor on the start mesh ([`super::MESH_SCALE_HELP`]).
    #[arg(long, default_value_t = crate::geometry::MeshScale::ONE, help = super::MESH_SCALE_HELP)]
    pub mesh_scale: crate::geometry::MeshScale,
    /// `--tolerance`.
    #[command(flatten)]
    pub accuracy: super::ToleranceArgs,
    /// `--out` and `--force`.
    #[command(flatten)]
    pub output: super::OutArgs,
    /// Print the result as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Largest `--measured` file read, bytes.
pub const MAX_MEASURED_BYTES: u64 = crate::limits::files::MEASURED_BYTES.max as u64;
/// Most `--fit` parameters of `calibrate` and `check-force`.
pub const MAX_FIT_PARAMS: usize = crate::limits::flags::FIT_PARAMS.max_count();

/// Runs `stiffact check-force`: the contact force versus current against the measured CSV, and the
/// fit of the `--fit` values when given ([`crate::design::check_force`]). Errors: too many `--fit`
/// values, a measured file too large or malformed, a bad geometry file (exit code 2), a failed
/// solve or fit (1), `--out` not writable (3).
pub fn run_check_force(args: CheckForceArgs) -> crate::error::Result<()> {
    check_flags(&args)?;
    let text = read_input(&args.measured)?;
    let text = String::from_utf8_lossy(&text);
    let measured =
        crate::design::measured::parse_measured(&text, &args.measured.display().to_string())?;
    let (geom, _) = load_geometry(&args.geometry)?;
    let geom = args.accuracy.geometry(geom)?;
    let dir = outdir::open_optional(
        args.output.out.as_deref(),
        args.output.force,
        &[&args.geometry, &args.measured],
    )?;
    let pb = stage_progress();
    use std::io::IsTerminal;
    let tty = std::io::stderr().is_terminal();
    let mut progress = |p: crate::design::check_force::Progress| match p {
        crate::design::check_force::Progress::Sweep(k) => {
            pb.set_message(format!("check-force: magnetic sweep {k}"))
        }
        crate::design::check_force::Progress::Iteration(it) => {
            if tty {
                let p: Vec<String> = it
                    .params
                    .iter()
                    .map(|&v| crate::report::data::num(v))
                    .collect();
                pb.suspend(|| {
                    eprintln!(
                        "check-force: iteration {:>2}  cost {:.4e}  max |r| {:.3e}  p = [{}]",
                        it.iteration,
                        it.cost,
                        it.max_abs_residual,
                        p.join(", ")
                    )
                });
            }
        }
    };
    let check = crate::design::check_force::check_force(
        &geom,
        &measured,
        &args.fit,
        args.mesh_scale,
        &mut progress,
    )?;
    pb.finish_and_clear();
    if let Some(dir) = &dir {
        crate::report::study_report::write_check_force(dir.path(), &check)?;
    }
    outdir::commit_optional(dir)?;
    if args.json {
        println!(
            "{}",
            crate::report::data::versioned_json(&check).unwrap_or_default()
        );
        return Ok(());
    }
    print!("{}", check_force_text(&check));
    Ok(())
}

/// The flags' limits: the `--fit` count and the `--measured` file's size.
fn check_flags(args: &CheckForceArgs) -> crate::error::Result<()> {
    if args.fit.len() > MAX_FIT_PARAMS {
        return Err(crate::Error::Argument {
            arg: "--fit".into(),
            problem: format!(
                "{} parameters; at most {} (each costs one magnetic sweep per iteration)",
                args.fit.len(),
                MAX_FIT_PARAMS
            ),
        });
    }
    if std::fs::metadata(&args.measured).is_ok_and(|m| m.len() > MAX_MEASURED_BYTES) {
        return Err(crate::Error::Argument {
            arg: "--measured".into(),
            problem: format!(
                "{} is larger than {MAX_MEASURED_BYTES} bytes (at most {} rows are read)",
                args.measured.display(),
                crate::design::measured::MAX_MEASURED_ROWS
            ),
        });
    }
    Ok(())
}

/// The text `stiffact check-force` prints: the points (a computed force <= 0 is "no contact"),
/// the errors, the fit and its iterations.
pub fn check_force_text(check: &crate::design::check_force::ForceCheck) -> String {
    use crate::format::{readable, spelling, text_table, Align};
    let mut t = format!(
        "Eq. 10 read as {} for every point (contact.eq10_reading)\n",
        spelling(&check.eq10_reading)
    );
    let rows: Vec<Vec<String>> = check
        .points
        .iter()
        .map(|p| {
            vec![
                readable(p.current_a),
                readable(p.measured_n),
                if p.contact {
                    readable(p.computed_n)
                } else {
                    "no contact".into()
                },
                crate::format::sig(p.computed_bound_n, 1),
                readable(p.error_n),
                p.relative_error
                    .map(|r| crate::format::fixed(100.0 * r, 1))
                    .unwrap_or_else(|| "n/a".into()),
            ]
        })
        .collect();
    t.push_str(&text_table(
        0,
        &[Align::Right; 6],
        &[
            "current A",
            "measured N",
            "computed N",
            "+/- N",
            "error N",
            "error %",
        ],
        &rows,
    ));
    t.push_str(&format!(
        "rms error {} N, max |error| {} N; first contact on the curve at {}\n",
        readable(check.rms_error_n),
        readable(check.max_abs_error_n),
        check.first_contact_current_a.map_or(
            "no current up to the largest measured one".into(),
            |i| format!("{} A", readable(i))
        )
    ));
    if let Some(f) = &check.fitted {
        t.push_str(&fit_text(f));
    }
    t
}

/// The fit's lines: its iterations and each fitted value with its standard error and the
/// bound that held it.
fn fit_text(f: &crate::design::check_force::FittedParams) -> String {
    use crate::format::readable;
    let mut t = String::new();
    t.push_str(&format!(
        "fit ({} iterations, {}):\n",
        f.fit.iterations,
        if f.fit.converged {
            "converged".to_string()
        } else {
            format!("did not converge within {} iterations", f.fit.iterations)
        }
    ));
    for it in &f.history {
        let p: Vec<String> = it.params.iter().map(|&v| readable(v)).collect();
        t.push_str(&format!(
            "  iteration {:>2}  cost {}  max |r| {} N  p = [{}]\n",
            it.iteration,
            crate::format::sig(it.cost, 3),
            crate::format::sig(it.max_abs_residual, 3),
            p.join(", ")
        ));
    }
    for (k, path) in f.paths.iter().enumerate() {
        t.push_str(&format!(
            "  {path}: {} -> {}{}\n",
            readable(f.initial[k]),
            crate::format::with_bound(f.fit.params[k], f.fit.std_errors[k], "")
                + if f.fit.std_errors[k].is_none() {
                    " (no standard error: no residual degrees of freedom)"
                } else {
                    " (standard error)"
                },
            f.bound_hit
                .get(k)
                .and_then(|b| b.as_ref())
                .map(|b| format!("; {b}"))
                .unwrap_or_default()
        ));
    }
    t
}
