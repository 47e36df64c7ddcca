//! `stiffact design`, and the reading of a design file every command shares.

use clap::Args;

use std::path::PathBuf;

use crate::report::outdir::OutDir;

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

/// Reads the input file's bytes, naming the file on failure.
pub(super) fn read_input(path: &std::path::Path) -> crate::error::Result<Vec<u8>> {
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

pub(super) fn default_out(geometry: &std::path::Path, prefix: &str) -> PathBuf {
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
    use crate::format::readable;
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
    use crate::format::readable;
    use crate::report::design_report::{f1_note, opt_with_bound, with_bound};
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
            "coil fill factor".into(),
            format!(
                "{} (bare copper over the window)",
                crate::format::readable_opt(s.coil_fill_factor)
            ),
        ),
    ]);
    rows.extend(servo_rows(&eval.summary));
    rows
}

/// The servo rows of the summary: what the SAS gains over the DSA, the 120 Hz current and
/// both loops' margins.
fn servo_rows(s: &crate::design::evaluate::Summary) -> Vec<(String, String)> {
    use crate::format::{readable, readable_opt};
    let margins = |gm: Option<f64>, pm: Option<f64>| {
        format!("{} dB, {} deg", readable_opt(gm), readable_opt(pm))
    };
    vec![
        (
            "stroke reduction (3 sigma)".to_string(),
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
    ]
}

/// The requirement table of the summary and, per failed requirement, the file values that
/// move it most.
fn requirements_text(reqs: &[crate::design::requirements::Requirement]) -> String {
    use crate::format::{readable, spelling, text_table, Align};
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
/// ([`crate::format`]), text left-aligned and numbers right-aligned.
pub fn summary_text(eval: &crate::design::evaluate::Evaluation, out: &std::path::Path) -> String {
    use crate::format::{text_table, Align};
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
