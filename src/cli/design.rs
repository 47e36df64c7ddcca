//! `stiffact design`, `check-force`, `study` (grid and Monte Carlo) and `validate`.

use clap::Args;

use std::path::PathBuf;

use crate::report::outdir::{self, OutDir};

#[derive(Debug, Args)]
#[command(mut_arg("out", |a| a.help(
    "Output directory for report.html, report.json, CSV tables and plots (default: \
     `out/<geometry file stem>`)"
)))]
/// Arguments of `stiffact design`.
pub struct DesignArgs {
    /// Geometry file (TOML, mm), e.g. geometries/prototype.toml.
    pub geometry: PathBuf,
    /// `--out` and `--force`.
    #[command(flatten)]
    pub output: super::OutArgs,
    /// Print report.json to stdout instead of the one-screen summary.
    #[arg(long)]
    pub json: bool,
    /// Exit with code 4 when a requirement fails (the report is written whole first): for
    /// scripts and CI. Without it a failed requirement is a verdict in the report, exit 0.
    #[arg(long)]
    pub check: bool,
    /// `--tolerance`.
    #[command(flatten)]
    pub accuracy: super::ToleranceArgs,
}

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
/// Arguments of `stiffact validate`.
#[derive(Debug, Args)]
pub struct ValidateArgs {
    /// Print the table as JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Do not run the (slower) paper comparisons that are recorded but not gated.
    #[arg(long)]
    pub skip_known_differences: bool,
}

/// Reads the input file's bytes, naming the file on failure.
fn read_input(path: &std::path::Path) -> crate::error::Result<Vec<u8>> {
    std::fs::read(path).map_err(|source| {
        crate::geometry::GeometryError::Io {
            file: path.display().to_string(),
            source,
        }
        .into()
    })
}

/// Reads and validates a design file (every section); returns its geometry with the file's
/// bytes (for the hash).
pub fn load_geometry(
    path: &std::path::Path,
) -> crate::error::Result<(crate::geometry::Geometry, Vec<u8>)> {
    let (input, bytes) = load_input(path)?;
    Ok((input.geometry, bytes))
}

/// Reads and validates a design file; returns it with the file's bytes (for the hash).
pub fn load_input(
    path: &std::path::Path,
) -> crate::error::Result<(crate::design::input::DesignInput, Vec<u8>)> {
    crate::geometry::check_file_size(path)?;
    let bytes = read_input(path)?;
    let text =
        String::from_utf8(bytes.clone()).map_err(|_| crate::geometry::GeometryError::Invalid {
            file: path.display().to_string(),
            field: "(file)".into(),
            problem: "is not UTF-8 text".into(),
        })?;
    let input = crate::design::input::DesignInput::from_text(&text, &path.display().to_string())?;
    Ok((input, bytes))
}

/// A spinner naming the running stage, on a terminal only.
pub fn stage_progress() -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if std::io::stderr().is_terminal() {
        let pb = indicatif::ProgressBar::new_spinner();
        pb.enable_steady_tick(std::time::Duration::from_millis(120));
        pb
    } else {
        indicatif::ProgressBar::hidden()
    }
}

fn default_out(geometry: &std::path::Path, prefix: &str) -> PathBuf {
    let stem = geometry
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "design".into());
    PathBuf::from("out").join(format!("{prefix}{stem}"))
}

/// Runs `stiffact design`: the whole design loop ([`crate::design::evaluate`]) on the geometry
/// file, the report written whole into `--out` (default `out/<geometry file stem>`), then the
/// one-screen summary or report.json on stdout. Errors: a bad geometry file (exit code 2), a failed
/// stage (1), the output directory not writable (3).
pub fn run_design(args: DesignArgs) -> crate::error::Result<()> {
    let (input, bytes) = load_input(&args.geometry)?;
    let input = args.accuracy.input(input)?;
    let geom = &input.geometry;
    let out = args
        .output
        .out
        .clone()
        .unwrap_or_else(|| default_out(&args.geometry, ""));
    let dir = OutDir::open(&out, args.output.force, &[&args.geometry])?;
    let pb = stage_progress();
    let eval = crate::design::sensitivities::evaluate_for_report(&input, &bytes, None, &|stage| {
        pb.set_message(format!("design: {stage}"))
    })?;
    pb.set_message("design: report");
    crate::report::design_report::write_report(&eval, geom, eval.mesh.as_ref(), dir.path())?;
    let out = dir.commit()?;
    pb.finish_and_clear();
    if args.json {
        let text = serde_json::to_string_pretty(&eval).map_err(|e| {
            crate::report::ReportError::Serialize {
                what: "report".into(),
                problem: e.to_string(),
            }
        })?;
        println!("{text}");
    } else {
        print!("{}", summary_text(&eval, &out));
    }
    if args.check {
        check_requirements(&eval.requirements)?;
    }
    Ok(())
}

/// `design --check`: an error (exit code 4) listing every failed requirement with its value
/// and limit.
pub fn check_requirements(
    reqs: &[crate::design::requirements::Requirement],
) -> crate::error::Result<()> {
    use crate::report::format::readable;
    let failed: Vec<String> = reqs
        .iter()
        .filter(|r| !r.pass)
        .map(|r| {
            let (value, limit, unit) = r.for_display();
            let unit = if unit == "-" { "" } else { unit };
            format!(
                "{} {} {unit} (limit {} {} {unit})",
                r.name,
                readable(value),
                r.bound.symbol(),
                readable(limit)
            )
            .replace("  ", " ")
            .replace(" )", ")")
        })
        .collect();
    if failed.is_empty() {
        Ok(())
    } else {
        Err(crate::Error::RequirementsFailed { failed })
    }
}

/// The headline rows of the summary: (label, value with unit).
fn headline_rows(eval: &crate::design::evaluate::Evaluation) -> Vec<(String, String)> {
    use crate::report::design_report::{f1_note, opt_with_bound, with_bound};
    use crate::report::format::{readable, readable_opt};
    let s = &eval.summary;
    let ms_bound = |v: Option<f64>, b: Option<f64>| match v {
        None => "no contact".to_string(),
        Some(_) => format!("{} ms", opt_with_bound(v, b, 1e3)),
    };
    let mut rows = vec![
        (
            "new first resonance f1".to_string(),
            format!(
                "{} Hz (zeta {}{})",
                with_bound(s.f1_hz, s.f1_bound_hz),
                readable(s.zeta1),
                f1_note(s.f1_bound_hz)
            ),
        ),
        (
            "contact force".into(),
            format!(
                "{} N",
                with_bound(s.contact_force_n, s.contact_force_bound_n)
            ),
        ),
        (
            "magnetic force, rest gap".into(),
            format!(
                "{} N",
                with_bound(s.magnetic_force_rest_n, s.magnetic_force_rest_bound_n)
            ),
        ),
        (
            "operating time, static map".into(),
            ms_bound(s.operating_time_s, s.operating_time_bound_s),
        ),
    ];
    if let Some(tr) = &eval.transient {
        rows.push((
            if tr.with_eddy.is_some() {
                "... with eddy currents (transient)".into()
            } else {
                "... transient, nothing conducts".into()
            },
            ms_bound(tr.operating_time_s, tr.operating_time_bound_s),
        ));
    }
    if let Some(e) = &eval.transient_error {
        rows.push((
            "eddy-current transient".into(),
            format!("failed ({e}): operating time from the static map"),
        ));
    }
    let margins = |gm: Option<f64>, pm: Option<f64>| {
        format!("{} dB, {} deg", readable_opt(gm), readable_opt(pm))
    };
    rows.extend([
        (
            "release time".to_string(),
            ms_bound(s.release_time_s, s.release_time_bound_s),
        ),
        (
            "pull-in current".into(),
            format!(
                "{} A",
                opt_with_bound(s.pull_in_current_a, s.pull_in_current_bound_a, 1.0)
            ),
        ),
        (
            "stick margin".into(),
            with_bound(s.stick_margin, s.stick_margin_bound),
        ),
        (
            "stroke reduction (3 sigma)".into(),
            format!("{} %", readable(s.stroke_reduction_pct)),
        ),
        (
            "NRPE reduction (3 sigma)".into(),
            format!("{} %", readable(s.nrpe_reduction_pct)),
        ),
        (
            "120 Hz current ratio".into(),
            format!(
                "{} (the paper's design: {}x, reported as the SAS's drawback)",
                readable(s.current_120hz_ratio),
                crate::design::requirements::PAPER_CURRENT_120HZ_RATIO
            ),
        ),
        (
            "DSA margins".into(),
            margins(s.dsa_gain_margin_db, s.dsa_phase_margin_deg),
        ),
        (
            "SAS margins".into(),
            margins(s.sas_gain_margin_db, s.sas_phase_margin_deg),
        ),
    ]);
    rows
}

/// The requirement table of the summary and, per failed requirement, the file values that
/// move it most.
fn requirements_text(reqs: &[crate::design::requirements::Requirement]) -> String {
    use crate::report::format::{readable, spelling, text_table, Align};
    let rows: Vec<Vec<String>> = reqs
        .iter()
        .map(|r| {
            let (value, limit, unit) = r.for_display();
            let unit = if unit == "-" { "" } else { unit };
            vec![
                r.name.clone(),
                format!("{} {unit}", readable(value)).trim_end().to_string(),
                format!("{} {} {unit}", r.bound.symbol(), readable(limit))
                    .trim_end()
                    .to_string(),
                if r.pass { "pass" } else { "FAIL" }.to_string(),
                spelling(&r.basis),
            ]
        })
        .collect();
    let mut t = String::from("  requirements:\n");
    t.push_str(&text_table(
        4,
        &[
            Align::Left,
            Align::Right,
            Align::Left,
            Align::Left,
            Align::Left,
        ],
        &["requirement", "value", "limit", "verdict", "basis"],
        &rows,
    ));
    for r in reqs.iter().filter(|r| !r.pass) {
        if r.depends_on.is_empty() {
            continue;
        }
        t.push_str(&format!(
            "  FAIL {}: the file values that move it most (by the model's structure): {}\n",
            r.name,
            r.depends_on.join(", ")
        ));
    }
    t
}

/// The one-screen summary printed by `stiffact design`: numbers by the report's rule
/// ([`crate::report::format`]), text left-aligned and numbers right-aligned.
pub fn summary_text(eval: &crate::design::evaluate::Evaluation, out: &std::path::Path) -> String {
    use crate::report::format::{text_table, Align};
    let mut t = format!("stiffact design: {}\n", eval.provenance.input_file);
    let rows: Vec<Vec<String>> = headline_rows(eval)
        .into_iter()
        .map(|(k, v)| vec![k, v])
        .collect();
    t.push_str(&text_table(
        2,
        &[Align::Left, Align::Left],
        &["", ""],
        &rows,
    ));
    t.push_str(&requirements_text(&eval.requirements));
    let total: f64 = eval.timings.iter().map(|x| x.seconds).sum();
    let profile: Vec<String> = eval
        .timings
        .iter()
        .map(|x| format!("{} {:.2} s", x.stage, x.seconds))
        .collect();
    t.push_str(&format!("  time {:.2} s: {}\n", total, profile.join(", ")));
    let html = out.join("report.html");
    let size = std::fs::metadata(&html)
        .map(|m| format!(" ({:.2} MB)", m.len() as f64 / 1e6))
        .unwrap_or_default();
    t.push_str(&format!("  report: {}{size}\n", html.display()));
    t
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

/// The text `stiffact check-force` prints: the points (a computed force <= 0 is "no contact"),
/// the errors, the fit and its iterations.
pub fn check_force_text(check: &crate::design::check_force::ForceCheck) -> String {
    use crate::report::format::{readable, spelling, text_table, Align};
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
                crate::report::format::sig(p.computed_bound_n, 1),
                readable(p.error_n),
                p.relative_error
                    .map(|r| crate::report::format::fixed(100.0 * r, 1))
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
                crate::report::format::sig(it.cost, 3),
                crate::report::format::sig(it.max_abs_residual, 3),
                p.join(", ")
            ));
        }
        for (k, path) in f.paths.iter().enumerate() {
            t.push_str(&format!(
                "  {path}: {} -> {}{}\n",
                readable(f.initial[k]),
                crate::report::format::with_bound(f.fit.params[k], f.fit.std_errors[k], "")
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
    }
    t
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
    let (input, bytes) = load_input(&args.geometry)?;
    let input = args.accuracy.input(input)?;
    let sha = crate::design::provenance::sha256_hex(&bytes);
    let geom = &input.geometry;
    let file = geom.source.clone();
    let out = args
        .output
        .out
        .clone()
        .unwrap_or_else(|| default_out(&args.geometry, "study-"));
    let total = crate::design::params::grid_size(&varies)?;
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
        let mine = (0..total).filter(|&k| shard.takes(k)).count();
        let counter = super::progress::Counter::new(mine, "study: point");
        let cache = crate::design::model::ModelCache::new();
        let points = crate::design::study::run_grid(&geom.raw, &file, &varies, shard, |t| {
            let r = crate::design::study::evaluate_table(t, &file, &cache);
            counter.inc();
            r
        })?;
        drop(counter);
        let header = crate::design::shard::StudyHeader {
            input_sha256: sha.clone(),
            total_points: total,
            shard: shard.recorded(),
        };
        if let Some(e) = print_study(dir.path(), &header, &varies, &points, args.json)? {
            fail(format!(
                "every one of the {} study points failed, e.g. {e}",
                points.len()
            ));
        }
        if !args.json {
            println!(
                "study: {} points written to {}",
                points.len(),
                out.display()
            );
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
    if !(2..=MAX_MONTE_CARLO).contains(&n) {
        return Err(crate::Error::Argument {
            arg: "--monte-carlo".into(),
            problem: format!("{n} samples; give 2 to {MAX_MONTE_CARLO}"),
        });
    }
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
    let n = header.total_points;
    check_monte_carlo(n)?;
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
/// Runs `stiffact validate`: every validation case ([`crate::validation::run_all`]), printed as a
/// table or JSON, then (text only, unless `--skip-known-differences`) the recorded, ungated paper
/// comparisons. Errors: [`crate::Error::Validation`] (exit code 1) when any case fails.
pub fn run_validate(args: ValidateArgs) -> crate::error::Result<()> {
    let rows = crate::validation::run_all();
    if args.json {
        let text = serde_json::to_string_pretty(&rows)
            .map_err(|e| crate::Error::Validation(e.to_string()))?;
        println!("{text}");
    } else {
        print!("{}", crate::validation::format_table(&rows));
    }
    if !args.skip_known_differences && !args.json {
        let known = crate::validation::known_differences();
        println!();
        println!("For the record (not gated; each difference is explained in validation/*.md):");
        print!(
            "{}",
            crate::validation::format_table(&known).replace("validation:", "record:")
        );
    }
    let failed = rows.iter().filter(|r| !r.pass).count();
    if failed > 0 {
        return Err(crate::Error::Validation(format!(
            "{failed} of {} cases failed",
            rows.len()
        )));
    }
    Ok(())
}
