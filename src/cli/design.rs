//! `stiffact design`, `check-force`, `study` and `validate` (to be written).

use clap::Args;

use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct DesignArgs {
    /// Geometry file (TOML, mm), e.g. geometries/prototype.toml.
    pub geometry: PathBuf,
    /// Output directory for report.html, report.json, CSV tables and plots
    /// (default: out/<geometry file stem>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print report.json to stdout instead of the one-screen summary.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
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
    /// Output directory for the comparison table and plot.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the result as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct StudyArgs {
    /// Geometry file (TOML, mm).
    pub geometry: PathBuf,
    /// PARAM=FROM:TO:N, a dotted path to a numeric value of the file (repeatable: grid).
    #[arg(long = "vary")]
    pub vary: Vec<String>,
    /// Monte Carlo tolerance study with N samples over the file's [tolerances] section.
    #[arg(long = "monte-carlo")]
    pub monte_carlo: Option<usize>,
    /// Seed of the Monte Carlo sampler.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output directory (default: out/study-<geometry file stem>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the study table as JSON.
    #[arg(long)]
    pub json: bool,
}
#[derive(Debug, Args)]
pub struct ValidateArgs {
    /// Print the table as JSON instead of text.
    #[arg(long)]
    pub json: bool,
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

pub fn run_design(args: DesignArgs) -> crate::error::Result<()> {
    let _bytes = read_input(&args.geometry)?;
    Err(crate::Error::NotImplemented("stiffact design"))
}
pub fn run_check_force(_args: CheckForceArgs) -> crate::error::Result<()> {
    Err(crate::Error::NotImplemented("stiffact check-force"))
}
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
    let _bytes = read_input(&args.geometry)?;
    Err(crate::Error::NotImplemented("stiffact study"))
}
pub fn run_validate(args: ValidateArgs) -> crate::error::Result<()> {
    let rows = crate::validation::run_all();
    if args.json {
        let text = serde_json::to_string_pretty(&rows)
            .map_err(|e| crate::Error::Validation(e.to_string()))?;
        println!("{text}");
    } else {
        print!("{}", crate::validation::format_table(&rows));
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
