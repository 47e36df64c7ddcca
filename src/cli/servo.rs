//! `stiffact servo`: the dual-stage servo evaluator of the paper's Sections 2 and 4.2.
//!
//! Raw arguments are validated once into a [`ServoConfig`]; bad input (f1 <= 0, NaN, an
//! unreadable spectrum file) is an [`crate::Error::Argument`] (exit code 2).

use crate::report::servo_files::write_outputs;
use crate::servo::evaluate::{CurrentReference, DampingScaling, FirstMode};
use crate::servo::models::Eq11Form;
use crate::servo::spectrum::{PsdTable, VibrationSpectra};
use crate::servo::{evaluate, summary, ServoConfig, ServoError, ServoEvaluation};
use clap::{Args, ValueEnum};
use std::path::PathBuf;

/// Which loops to print (`--loop`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LoopChoice {
    /// Conventional dual-stage loop (Eq. 1) and the SAS (Fig. 16).
    All,
    /// Conventional dual-stage loop only.
    Dsa,
    /// Secondary-actuator servo only.
    Sas,
}

#[derive(Debug, Args)]
#[command(mut_arg("out", |a| a.help(
    "Directory for plots (PNG, SVG), CSV and JSON data"
).value_name("DIR")))]
/// Arguments of `stiffact servo`.
pub struct ServoArgs {
    /// First-mode frequencies f1 of the dual-stage sweep, Hz (repeat or comma-separate);
    /// default 90 to 1000 Hz in 10 Hz steps.
    #[arg(
        long = "f1",
        value_name = "HZ",
        value_delimiter = ',',
        allow_negative_numbers = true
    )]
    pub f1: Vec<f64>,
    /// `--out` and `--force`.
    #[command(flatten)]
    pub output: super::OutArgs,
    /// Print the summary as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// Loops to print in the text summary.
    #[arg(long = "loop", value_enum, default_value_t = LoopChoice::All)]
    pub loop_choice: LoopChoice,
    /// Gain K of Eq. 1 (not printed in the paper; 1 = B_m reproduces its margins).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub k_estimator: f64,
    /// Use Eq. 11 as printed ((4000 pi)^2 in the notch numerator) instead of the corrected form.
    #[arg(long)]
    pub eq11_printed: bool,
    /// First-mode damping when f1 is swept: constant ratio (default) or constant coefficient.
    #[arg(long)]
    pub constant_damping_coefficient: bool,
    /// Reference of the 120 Hz current ratio: the benchmark plant (f1 = 90 Hz) instead of a
    /// freely rotating carriage.
    #[arg(long)]
    pub current_vs_dsa_plant: bool,
    /// Damping ratio of the engaged carriage mode (930 Hz), SAS plant and spectrum model.
    #[arg(long, value_name = "ZETA", allow_negative_numbers = true)]
    pub zeta_engaged: Option<f64>,
    /// Damping ratio of the free carriage mode (60 Hz) of the spectrum model.
    #[arg(long, value_name = "ZETA", allow_negative_numbers = true)]
    pub zeta_free: Option<f64>,
    /// Measured carriage-vibration PSD, actuator suspended: CSV `frequency_hz, psd_m2_per_hz`.
    #[arg(long, value_name = "CSV", requires = "spectrum_engaged")]
    pub spectrum_free: Option<PathBuf>,
    /// Measured carriage-vibration PSD, actuator engaged: CSV `frequency_hz, psd_m2_per_hz`.
    #[arg(long, value_name = "CSV", requires = "spectrum_free")]
    pub spectrum_engaged: Option<PathBuf>,
}

fn argument(arg: &str, problem: impl Into<String>) -> crate::Error {
    crate::Error::Argument {
        arg: arg.into(),
        problem: problem.into(),
    }
}

fn positive(arg: &str, v: f64) -> crate::error::Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(argument(
            arg,
            format!("must be a finite number > 0, got {v}"),
        ))
    }
}

/// Most `--f1` values (each is a closed-loop evaluation).
pub const MAX_F1_VALUES: usize = crate::limits::flags::F1_VALUES.max_count();
/// Highest `--f1`, Hz.
pub const MAX_F1_HZ: f64 = crate::limits::flags::F1_HZ.max;

/// A damping ratio in (0, 1].
fn damping_ratio(arg: &str, z: f64) -> crate::error::Result<f64> {
    let z = positive(arg, z)?;
    if !crate::limits::flags::SERVO_ZETA.accepts(z) {
        return Err(argument(
            arg,
            format!(
                "{z} is above 1: a damping ratio above 1 is an overdamped mode, not the \
                 resonance the model describes (the paper uses 0.5 and 0.05)"
            ),
        ));
    }
    Ok(z)
}

/// Converts the raw arguments into a validated configuration.
pub fn config_from_args(a: &ServoArgs) -> crate::error::Result<ServoConfig> {
    let mut cfg = ServoConfig::default();
    if a.f1.len() > MAX_F1_VALUES {
        return Err(argument(
            "--f1",
            format!("{} values; at most {MAX_F1_VALUES}", a.f1.len()),
        ));
    }
    if !a.f1.is_empty() {
        for &f in &a.f1 {
            if positive("--f1", f)? > MAX_F1_HZ {
                return Err(argument(
                    "--f1",
                    format!(
                        "{f} Hz is above {MAX_F1_HZ} Hz: an HDD carriage's first mode lies \
                         between tens of Hz and a few kHz"
                    ),
                ));
            }
        }
        cfg.f1_sweep_hz = a.f1.clone();
    }
    let k = &crate::limits::flags::K_ESTIMATOR;
    if !k.accepts(a.k_estimator) {
        return Err(argument(
            "--k-estimator",
            format!(
                "{} must be finite, |K| <= {} (1 reproduces the paper)",
                a.k_estimator, k.max
            ),
        ));
    }
    cfg.k_estimator = a.k_estimator;
    if a.eq11_printed {
        cfg.eq11 = Eq11Form::Printed;
    }
    if a.constant_damping_coefficient {
        cfg.damping_scaling = DampingScaling::ConstantCoefficient;
    }
    if a.current_vs_dsa_plant {
        cfg.current_reference = CurrentReference::DsaPlant;
    }
    if let Some(z) = a.zeta_engaged {
        let z = damping_ratio("--zeta-engaged", z)?;
        cfg.sas_mode = FirstMode {
            zeta: z,
            ..cfg.sas_mode
        };
        if let VibrationSpectra::Model { engaged, .. } = &mut cfg.vibration {
            engaged.zeta = z;
        }
    }
    if let Some(z) = a.zeta_free {
        let z = damping_ratio("--zeta-free", z)?;
        if let VibrationSpectra::Model { free, .. } = &mut cfg.vibration {
            free.zeta = z;
        }
    }
    if let (Some(f), Some(e)) = (&a.spectrum_free, &a.spectrum_engaged) {
        let read = |p: &PathBuf, arg: &str| {
            PsdTable::read_csv(p).map_err(|err| argument(arg, err.to_string()))
        };
        cfg.vibration = VibrationSpectra::Tables {
            free: read(f, "--spectrum-free")?,
            engaged: read(e, "--spectrum-engaged")?,
        };
    }
    Ok(cfg)
}

/// Invalid parameters found by the library are argument errors too (exit code 2).
fn map_servo(err: ServoError) -> crate::Error {
    match err {
        ServoError::InvalidParameter {
            name,
            value,
            problem,
        } => argument(&name, format!("{value}: {problem}")),
        ServoError::Csv { .. } | ServoError::EmptySweep | ServoError::Grid { .. } => {
            argument("servo input", err.to_string())
        }
        other => crate::Error::Servo(other),
    }
}

fn fmt(v: Option<f64>, digits: usize) -> String {
    v.map_or("none".into(), |v| format!("{v:.digits$}"))
}

/// Runs `stiffact servo`: the servo evaluation of the paper's Sections 2 and 4.2
/// ([`crate::servo::evaluate()`]), printed as text or one JSON object; with `--out`, plots, CSV and
/// JSON. Errors: bad flags or an unreadable spectrum file (exit code 2), a failed evaluation (1),
/// `--out` not writable (3).
pub fn run(args: ServoArgs) -> crate::error::Result<()> {
    let cfg = config_from_args(&args)?;
    let out = crate::report::outdir::open_optional(
        args.output.out.as_deref(),
        args.output.force,
        &[
            args.spectrum_free.as_deref(),
            args.spectrum_engaged.as_deref(),
        ]
        .into_iter()
        .flatten()
        .collect::<Vec<_>>(),
    )?;
    let eval = evaluate(&cfg).map_err(map_servo)?;
    if let Some(dir) = out {
        let files = write_outputs(&eval, dir.path())?;
        let target = dir.commit()?;
        eprintln!(
            "stiffact servo: wrote {} files to {}",
            files.len(),
            target.display()
        );
    }
    if args.json {
        let text = serde_json::to_string_pretty(&summary(&eval)).map_err(|e| {
            crate::report::ReportError::Serialize {
                what: "servo summary".into(),
                problem: e.to_string(),
            }
        })?;
        println!("{text}");
        return Ok(());
    }
    if args.loop_choice != LoopChoice::Sas {
        print_dsa(&cfg, &eval);
    }
    if args.loop_choice != LoopChoice::Dsa {
        print_sas(&cfg, &eval);
    }
    Ok(())
}

/// The dual-stage loop's table: per f1 its stability, margins, crossovers and the normalised
/// y_m and stiffness.
fn print_dsa(cfg: &ServoConfig, eval: &ServoEvaluation) {
    println!("Dual-stage loop (Eq. 1, K = {}):", cfg.k_estimator);
    println!("  f1 (Hz)  stable  GM (dB)  PM (deg)  f_gc (Hz)  f_pc (Hz)  y_m RMS (norm.)  stiffness@120Hz (norm.)");
    for p in &eval.dsa {
        println!(
            "  {:7.1}  {:6}  {:>7}  {:>8}  {:>9}  {:>9}  {:15.4}  {:23.3}",
            p.f1_hz,
            p.closed_loop_stable,
            fmt(p.gain_margin_db, 2),
            fmt(p.phase_margin_deg, 2),
            fmt(p.gain_crossover_hz, 0),
            fmt(p.phase_crossover_hz, 0),
            p.ym_rms_normalized,
            p.stiffness_120hz_normalized
        );
    }
}

/// The SAS loop's margins and 120 Hz current ratio, and the NRPE and stroke of both loops.
fn print_sas(cfg: &ServoConfig, eval: &ServoEvaluation) {
    let s = &eval.sas;
    println!(
        "SAS loop (Fig. 16, Eq. 11 {}):",
        crate::format::spelling(&cfg.eq11)
    );
    println!(
        "  stable {}  GM {} dB  PM {} deg  f_gc {} Hz  f_pc {} Hz  120 Hz current ratio {:.1}",
        s.closed_loop_stable,
        fmt(s.gain_margin_db, 2),
        fmt(s.phase_margin_deg, 2),
        fmt(s.gain_crossover_hz, 0),
        fmt(s.phase_crossover_hz, 0),
        s.rro_current_ratio
    );
    let n = &eval.noise;
    println!(
        "  NRPE 3 sigma: DSA {:.2} nm, SAS {:.2} nm, reduction {:.1} %",
        n.nrpe_3sigma_dsa_m * 1e9,
        n.nrpe_3sigma_sas_m * 1e9,
        n.nrpe_reduction_percent
    );
    println!(
        "  stroke 3 sigma: DSA {:.2} nm, SAS {:.2} nm, reduction {:.1} %",
        n.stroke_3sigma_dsa_m * 1e9,
        n.stroke_3sigma_sas_m * 1e9,
        n.stroke_reduction_percent
    );
}
