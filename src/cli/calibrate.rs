//! `stiffact calibrate GEOMETRY --target NAME=VALUE[+-SIGMA][@CONDITION] ... --fit PATH[=LO:HI]
//! ... [--measured FILE.csv] [--out DIR] [--json]`: bounded least squares of file values against
//! targets (`src/design/calibrate.rs`). Progress per iteration goes to stderr when it is a
//! terminal; `--out` writes `calibration.json` and `calibrated.toml` (the input file with every
//! fitted value replaced and marked `# CALIBRATED`).

use std::path::PathBuf;

use clap::Args;

use super::check_force::MAX_FIT_PARAMS;
use crate::design::calibrate::{self, FitParam, Request, Target};

/// Arguments of `stiffact calibrate`.
#[derive(Debug, Args)]
#[command(mut_arg("out", |a| a.help("Output directory for calibration.json and calibrated.toml")))]
pub struct CalibrateArgs {
    /// Geometry file (TOML, mm).
    pub geometry: PathBuf,
    /// `NAME=VALUE[+-SIGMA][@CONDITION]` (repeatable), NAME one of contact_force_n,
    /// magnetic_force_n, inductance_h, f1_hz, spring_k_n_per_m, operating_time_s; CONDITION
    /// e.g. 0.15A or 62.4um,0.15A. SIGMA defaults to half a unit of VALUE's last digit.
    #[arg(long = "target")]
    pub target: Vec<String>,
    /// Measured contact force versus current (CSV current_a,force_n): one target per row.
    #[arg(long)]
    pub measured: Option<PathBuf>,
    /// PATH[=LO:HI]: a numeric value of the file to fit (repeatable), gap coordinates included,
    /// e.g. region.bobbin.rect.2=0.70:0.76.
    #[arg(long = "fit")]
    pub fit: Vec<String>,
    /// Factor on the start mesh of the fit's FEM solves (> 1 coarsens the start; the tolerance,
    /// not this factor, sets the accuracy of each solve; with `mesh.adapt = false` it scales
    /// the mesh the solves run on).
    #[arg(long, default_value_t = 2.0)]
    pub mesh_scale: f64,
    /// Factor on the start mesh of the final check of every target (default 1: the design's).
    #[arg(long, default_value_t = 1.0)]
    pub verify_mesh_scale: f64,
    /// Largest number of Levenberg-Marquardt iterations.
    #[arg(long, default_value_t = 30)]
    pub max_iterations: usize,
    /// `--out` and `--force`.
    #[command(flatten)]
    pub output: super::OutArgs,
    /// Print the calibration as JSON.
    #[arg(long)]
    pub json: bool,
    /// `--tolerance`.
    #[command(flatten)]
    pub accuracy: super::ToleranceArgs,
}

fn arg(arg: &str, problem: String) -> crate::Error {
    crate::Error::Argument {
        arg: arg.into(),
        problem,
    }
}

/// Most `--target` flags of `calibrate`.
pub const MAX_TARGETS: usize = crate::limits::flags::TARGETS.max_count();

/// Runs `stiffact calibrate`: bounded Levenberg-Marquardt fit of the `--fit` file values to the
/// `--target` values ([`crate::design::calibrate`]), printed as text or JSON; with `--out`,
/// calibration.json and the calibrated geometry file. Errors: a flag out of range or unparsable
/// (exit code 2), a bad geometry file (2), a failed solve (1), `--out` not writable (3).
pub fn run(args: CalibrateArgs) -> crate::error::Result<()> {
    check_flags(&args)?;
    let targets = targets_of(&args)?;
    let params = args
        .fit
        .iter()
        .map(|f| FitParam::parse(f))
        .collect::<Result<Vec<_>, _>>()?;
    let (geom, bytes) = super::design::load_geometry(&args.geometry)?;
    let geom = args.accuracy.geometry(geom)?;
    let req = Request {
        targets,
        params,
        mesh_scale: args.mesh_scale,
        verify_mesh_scale: Some(args.verify_mesh_scale),
        max_iterations: args.max_iterations,
    };
    use std::io::IsTerminal;
    let tty = std::io::stderr().is_terminal();
    let mut progress = |it: &crate::design::fit::LmIteration| {
        if tty {
            let p: Vec<String> = it.params.iter().map(|&v| num(v)).collect();
            eprintln!(
                "calibrate: iteration {:>2}  cost {:.4e}  max |r| {:.3e}  p = [{}]",
                it.iteration,
                it.cost,
                it.max_abs_residual,
                p.join(", ")
            );
        }
    };
    // The output directory is checked before the fit and appears whole at the end.
    let mut inputs = vec![args.geometry.as_path()];
    inputs.extend(args.measured.as_deref());
    let dir = crate::report::outdir::open_optional(
        args.output.out.as_deref(),
        args.output.force,
        &inputs,
    )?;
    let (cal, _) = calibrate::calibrate(&geom, &req, &mut progress)?;
    if !cal.converged {
        // A fit that fails its own checks writes no file: the result is printed and named.
        drop(dir);
        print_result(&cal, args.json);
        return Err(crate::design::DesignError::Stage {
            stage: "calibrate".into(),
            problem: failure(&cal),
        }
        .into());
    }
    if let Some(out) = dir.as_ref().map(|d| d.path()) {
        write_outputs(out, &args, &bytes, &geom, &cal)?;
    }
    crate::report::outdir::commit_optional(dir)?;
    print_result(&cal, args.json);
    Ok(())
}

/// The flags' ranges and counts (before anything is read).
fn check_flags(args: &CalibrateArgs) -> crate::error::Result<()> {
    let flags = crate::limits::Source::FLAGS;
    for (name, v) in [
        ("--mesh-scale", args.mesh_scale),
        ("--verify-mesh-scale", args.verify_mesh_scale),
    ] {
        flags.check(&crate::limits::geometry::FIT_MESH_SCALE, name, v)?;
    }
    flags.count(
        &crate::limits::flags::MAX_ITERATIONS,
        "--max-iterations",
        args.max_iterations,
    )?;
    if args.fit.len() > MAX_FIT_PARAMS {
        return Err(arg(
            "--fit",
            format!(
                "{} parameters; at most {MAX_FIT_PARAMS} (each costs one magnetic sweep per \
                 iteration for its Jacobian column)",
                args.fit.len()
            ),
        ));
    }
    if args.target.len() > MAX_TARGETS {
        return Err(arg(
            "--target",
            format!("{} targets; at most {MAX_TARGETS}", args.target.len()),
        ));
    }
    if let Some(m) = &args.measured {
        let max = super::check_force::MAX_MEASURED_BYTES;
        if std::fs::metadata(m).is_ok_and(|md| md.len() > max) {
            return Err(arg(
                "--measured",
                format!(
                    "{} is larger than {max} bytes (at most {} rows are read)",
                    m.display(),
                    crate::design::measured::MAX_MEASURED_ROWS
                ),
            ));
        }
    }
    Ok(())
}

/// The `--target` values and, with `--measured`, one force target per measured point.
fn targets_of(args: &CalibrateArgs) -> crate::error::Result<Vec<Target>> {
    let mut targets = args
        .target
        .iter()
        .map(|t| Target::parse(t))
        .collect::<Result<Vec<_>, _>>()?;
    if let Some(m) = &args.measured {
        let bytes =
            std::fs::read(m).map_err(|e| arg("--measured", format!("{}: {e}", m.display())))?;
        let text = String::from_utf8_lossy(&bytes);
        let pts = crate::design::measured::parse_measured(&text, &m.display().to_string())?;
        targets.extend(Target::from_measured(&pts, &m.display().to_string()));
    }
    Ok(targets)
}

/// calibration.json and the calibrated geometry file (the file's text `bytes` with the fitted
/// values marked, and the command that fitted them) into `out`.
fn write_outputs(
    out: &std::path::Path,
    args: &CalibrateArgs,
    bytes: &[u8],
    geom: &crate::geometry::Geometry,
    cal: &calibrate::Calibration,
) -> crate::error::Result<()> {
    let text = String::from_utf8_lossy(bytes);
    let mut command = format!("stiffact calibrate {}", args.geometry.display());
    for t in &args.target {
        command.push_str(&format!(" --target {t}"));
    }
    for f in &args.fit {
        command.push_str(&format!(" --fit {f}"));
    }
    command.push_str(&format!(" --mesh-scale {}", args.mesh_scale));
    let file = calibrate::calibrated_file(&text, &geom.source, cal, &command)?;
    crate::report::write_json(&out.join("calibration.json"), cal)?;
    crate::report::write_atomic(&out.join("calibrated.toml"), file.as_bytes())?;
    Ok(())
}

/// Prints the calibration as JSON or as the text table.
fn print_result(cal: &calibrate::Calibration, json: bool) {
    if json {
        println!("{}", serde_json::to_string_pretty(cal).unwrap_or_default());
    } else {
        print!("{}", summary(cal));
    }
}

/// Why a calibration failed its checks: the missed targets (with the bounds that held the
/// parameters) or the stopping test it did not meet.
fn failure(cal: &calibrate::Calibration) -> String {
    let misses: Vec<&str> = cal
        .warnings
        .iter()
        .filter(|w| w.starts_with("target "))
        .map(String::as_str)
        .collect();
    let bounds: Vec<String> = cal
        .params
        .iter()
        .filter(|p| p.at_bound)
        .map(|p| format!("{} = {} on its bound [{}, {}]", p.path, p.value, p.lo, p.hi))
        .collect();
    let mut s = if misses.is_empty() {
        format!(
            "the fit did not meet its stopping test after {} iterations ({})",
            cal.iterations, cal.stop
        )
    } else {
        format!(
            "the fit does not reproduce its targets: {}",
            misses.join("; ")
        )
    };
    if !bounds.is_empty() {
        s.push_str(&format!("; held by: {}", bounds.join(", ")));
    }
    s.push_str("; no file written");
    s
}

/// A parameter or target value for the text table: 6 decimals from 1e-3 to 1e6, else 7
/// significant digits in scientific notation (a resistivity of 1.7e-7 ohm m must not read
/// 0.000000).
fn num(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || (1e-3..1e6).contains(&a) || !v.is_finite() {
        format!("{v:.6}")
    } else {
        format!("{v:.6e}")
    }
}

/// The text table `stiffact calibrate` prints.
pub fn summary(cal: &calibrate::Calibration) -> String {
    let mut s = format!(
        "calibration of {} ({} iterations, {}; {:.1} s; fit mesh x{}, check mesh x{})\n",
        cal.source,
        cal.iterations,
        cal.stop,
        cal.elapsed_s,
        cal.mesh_scale,
        cal.verify_mesh_scale.map_or("-".into(), |v| v.to_string())
    );
    s.push_str(&format!(
        "{:<34} {:>12} {:>12} {:>11} {:>21} {:>15}\n",
        "parameter", "initial", "fitted", "std error", "range", "bound"
    ));
    for p in &cal.params {
        s.push_str(&format!(
            "{:<34} {:>12} {:>12} {:>11} {:>21} {:>15}\n",
            p.path,
            num(p.initial),
            num(p.value),
            p.std_error.map_or("n/a".into(), |e| format!("{e:.2e}")),
            format!("{}..{}", p.lo, p.hi),
            p.bound_hit.as_deref().unwrap_or("-")
        ));
    }
    s.push_str(&format!(
        "{:<40} {:>12} {:>12} {:>12} {:>9} {:>12} {:>9}\n",
        "target", "value", "initial", "fitted", "rel.err", "check mesh", "rel.err"
    ));
    for t in &cal.targets {
        s.push_str(&format!(
            "{:<40} {:>12} {:>12} {:>12} {:>+9.2e} {:>12} {:>9}\n",
            t.label,
            num(t.target),
            num(t.initial),
            num(t.fitted),
            t.relative_error,
            t.verified.map_or("-".into(), num),
            t.verified_relative_error
                .map_or("-".into(), |v| format!("{v:+.2e}"))
        ));
    }
    if let Some(c) = &cal.correlation {
        s.push_str("correlation:\n");
        for row in c {
            let r: Vec<String> = row.iter().map(|v| format!("{v:+.3}")).collect();
            s.push_str(&format!("  [{}]\n", r.join(", ")));
        }
    }
    s.push_str(&format!(
        "scaled singular values: {:?}; condition number {:.3e}\n",
        cal.singular_values
            .iter()
            .map(|v| format!("{v:.3e}"))
            .collect::<Vec<_>>(),
        cal.condition_number
    ));
    for w in &cal.warnings {
        s.push_str(&format!("WARNING: {w}\n"));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::num;

    #[test]
    fn small_and_large_values_keep_their_digits_in_the_text_table() {
        assert_eq!(num(1.7e-7), "1.700000e-7");
        assert_eq!(num(0.0), "0.000000");
        assert_eq!(num(1.45), "1.450000");
        assert_eq!(num(5273.1), "5273.100000");
        assert_eq!(num(2.5e7), "2.500000e7");
    }
}
