//! Command-line front end: raw arguments (clap) are converted once into validated settings,
//! each command runs the library and prints; [`exit_code`] maps errors to exit codes.
//!
//! Each sub-command lives in its own file and owns its argument struct.

use clap::{Parser, Subcommand};

pub mod calibrate;
pub mod check_force;
pub mod compare;
pub mod design;
pub mod mechanics;
pub mod merge;
pub mod mesh;
pub mod optimize;
pub mod pareto;
pub mod probe;
pub mod progress;
pub mod sensitivities;
pub mod servo;
pub mod solve;
pub mod study;
pub mod transient;
pub mod validate;

/// `--out DIR` and `--force`, shared by every command that writes files (flattened into its
/// argument struct with `#[command(flatten)]`).
///
/// The help of `--out` names what the command writes, so each command sets it with
/// `#[command(mut_arg("out", ...))]` on its own argument struct; `stiffact merge` also makes
/// `--out` required there. The directory is opened with [`crate::report::outdir`] (written whole
/// or not at all, see [`crate::report::outdir::OutDir`]).
#[derive(Debug, Clone, clap::Args)]
pub struct OutArgs {
    /// Output directory, created if absent (without --out most commands write no files; `design`
    /// and `study` choose a default directory).
    #[arg(long)]
    pub out: Option<std::path::PathBuf>,
    /// Write into an existing --out that holds other files: stiffact replaces only the files
    /// its manifest (.stiffact-manifest) lists and never deletes the others.
    #[arg(long)]
    pub force: bool,
}

/// `--tolerance REL`, shared by every command that solves (flattened into its argument struct,
/// or through [`solve::SolverArgs`]): the one accuracy knob.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ToleranceArgs {
    /// Relative error bound of force and flux linkage for this run (1e-4 to 0.1): the mesh is
    /// adapted until every solve's bound is within it and the design's gap x current model is
    /// sampled to it. Replaces the file's `mesh.target_error` (default 1e-3) and turns the
    /// adaptation on for a file with `mesh.adapt = false`.
    #[arg(long, value_name = "REL")]
    pub tolerance: Option<f64>,
}

impl ToleranceArgs {
    /// The flag's value, checked against the limit of `mesh.target_error` (refused naming
    /// `--tolerance`, exit 2).
    pub fn checked(&self) -> crate::error::Result<Option<f64>> {
        Ok(self
            .tolerance
            .map(|t| {
                crate::limits::Source::FLAGS.check(
                    &crate::limits::geometry::MESH_TARGET_ERROR,
                    "--tolerance",
                    t,
                )
            })
            .transpose()?)
    }

    /// `input` solved to the flag's tolerance (unchanged without the flag).
    pub fn input(
        &self,
        input: crate::design::input::DesignInput,
    ) -> crate::error::Result<crate::design::input::DesignInput> {
        match self.checked()? {
            Some(t) => input.with_tolerance(t),
            None => Ok(input),
        }
    }

    /// `geom` solved to the flag's tolerance (unchanged without the flag).
    pub fn geometry(
        &self,
        geom: crate::geometry::Geometry,
    ) -> crate::error::Result<crate::geometry::Geometry> {
        match self.checked()? {
            Some(t) => Ok(geom.with_tolerance(t)?),
            None => Ok(geom),
        }
    }
}

/// The help of the start-mesh factors (`--mesh-scale`, `mesh --refine`), one text.
pub const MESH_SCALE_HELP: &str = "Factor on the start mesh of the adaptation (the file's \
    sizes; > 1 coarsens, < 1 refines), on top of `[design] mesh_scale`. The tolerance, not this \
    factor, sets the final accuracy; the final mesh depends on the start only through the \
    refinements it needs (reference geometry, 9-point sweep at 1e-3: --mesh-scale 3 ends on \
    6,243 nodes, 1 on 7,427). With `mesh.adapt = false` it scales the mesh the \
    solves run on.";

/// stiffact: from an actuator geometry file to a verdict on the dual-stage servo.
#[derive(Debug, Parser)]
#[command(name = "stiffact", version, about)]
pub struct Cli {
    /// The sub-command to run.
    #[command(subcommand)]
    pub command: Command,
}

/// The sub-commands of `stiffact`, one per file of this module (the doc comment of each variant is
/// its `--help` summary).
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Dual-stage servo evaluator of the paper's Sections 2 and 4.2 (f1 given as a number).
    Servo(servo::ServoArgs),
    /// Mesh a geometry file and report mesh quality; export Gmsh/VTK and a picture.
    Mesh(mesh::MeshArgs),
    /// One magnetostatic solve at a gap and current: force, flux linkage, inductance, K(z).
    Solve(solve::SolveArgs),
    /// Gap x current sweep of the magnetostatic solve.
    Sweep(solve::SweepArgs),
    /// FEMM's post-processing on one solve: B, H, A, mu at points; block integrals per region.
    Probe(probe::ProbeArgs),
    /// Spring, moving-part dynamics and friction contact: the carriage's new first resonance.
    Mechanics(mechanics::MechanicsArgs),
    /// The whole design loop: geometry file to an end-to-end report.
    Design(design::DesignArgs),
    /// Compare computed contact force versus current with measured points (paper Fig. 13).
    CheckForce(check_force::CheckForceArgs),
    /// Bounded least squares of file values against several targets (force, f1, k, ...).
    Calibrate(calibrate::CalibrateArgs),
    /// Parameter study over geometry-file values, or a Monte Carlo tolerance study.
    Study(study::StudyArgs),
    /// Join the --out directories of `study --shard I/N` runs into the whole study's outputs.
    Merge(merge::MergeArgs),
    /// Eddy-current transient under a current or voltage step, the plate moving or held.
    Transient(transient::TransientArgs),
    /// Run every validation case and print the table; non-zero exit on any failure.
    Validate(validate::ValidateArgs),
    /// What changed between two design reports (report.json), and by how much.
    Compare(compare::CompareArgs),
    /// Constrained optimum of file values (SLSQP with adjoint gradients), checked by the full loop.
    Optimize(optimize::OptimizeArgs),
    /// Derivatives of every headline with respect to every file value (absolute, normalised).
    Sensitivities(sensitivities::SensitivitiesArgs),
}

/// Runs the parsed command line. SIGINT, SIGTERM and SIGHUP end every command with exit code
/// [`crate::report::outdir::EXIT_INTERRUPTED`], removing any staging directory first.
pub fn run(cli: Cli) -> crate::error::Result<()> {
    crate::report::outdir::install_handler();
    match cli.command {
        Command::Servo(a) => servo::run(a),
        Command::Mesh(a) => mesh::run(a),
        Command::Solve(a) => solve::run_solve(a),
        Command::Sweep(a) => solve::run_sweep(a),
        Command::Probe(a) => probe::run(a),
        Command::Mechanics(a) => mechanics::run(a),
        Command::Design(a) => design::run_design(a),
        Command::CheckForce(a) => check_force::run_check_force(a),
        Command::Calibrate(a) => calibrate::run(a),
        Command::Study(a) => study::run_study(a),
        Command::Merge(a) => merge::run(a),
        Command::Validate(a) => validate::run_validate(a),
        Command::Transient(a) => transient::run(a),
        Command::Compare(a) => compare::run(a),
        Command::Sensitivities(a) => sensitivities::run(a),
        Command::Optimize(a) if a.pareto.is_some() => pareto::run(&a),
        Command::Optimize(a) => optimize::run(a),
    }
}

fn mesh_refused(m: &crate::mesh::MeshError) -> bool {
    use crate::mesh::MeshError as M;
    matches!(
        m,
        M::TooLarge { .. }
            | M::Memory { .. }
            | M::Degenerate(_)
            | M::Limit(_)
            | M::GapOutOfRange { .. }
    )
}

/// Exit codes: 0 success, 1 a computation failed (solver, validation), 2 bad input
/// (arguments, geometry file), 3 output could not be written, 4 a requirement failed
/// (`design --check`, [`crate::error::REQUIREMENT_FAILED_EXIT_CODE`]).
pub fn exit_code(err: &crate::Error) -> i32 {
    use crate::Error as E;
    match err {
        E::RequirementsFailed { .. } => crate::error::REQUIREMENT_FAILED_EXIT_CODE,
        E::Geometry(_) | E::Material(_) | E::Argument { .. } => 2,
        E::Design(
            crate::design::DesignError::Argument { .. }
            | crate::design::DesignError::Parameter { .. },
        ) => 2,
        E::Servo(
            crate::servo::ServoError::InvalidParameter { .. }
            | crate::servo::ServoError::Csv { .. },
        ) => 2,
        E::Mechanics(crate::mechanics::MechanicsError::Input { .. }) => 2,
        E::Fem(crate::fem::FemError::Material(_) | crate::fem::FemError::Region { .. }) => 2,
        // Refused before any allocation: the file's mesh settings or the limits.
        E::Mesh(m) | E::Fem(crate::fem::FemError::MeshBuild(m)) if mesh_refused(m) => 2,
        E::Report(_) | E::Mesh(crate::mesh::MeshError::Io { .. }) => 3,
        _ => 1,
    }
}

/// Checks that `gap_m`, given by the flag `arg`, lies in the geometry file's declared gap range:
/// a refusal names the flag (the value is the user's, the range the file's).
fn check_gap_flag(
    geom: &crate::geometry::Geometry,
    arg: &str,
    gap_m: f64,
) -> crate::error::Result<()> {
    geom.check_gap(gap_m).map_err(|e| match e {
        crate::geometry::GeometryError::Invalid { file, problem, .. } => crate::Error::Argument {
            arg: arg.into(),
            problem: format!("{problem} (gap.min_um .. gap.max_um of {file})"),
        },
        other => other.into(),
    })
}

#[cfg(test)]
mod tests {
    const README: &str = include_str!("../../README.md");

    /// Every code [`super::exit_code`] and the interrupt handler return is in the README's
    /// exit-code paragraph, with its number taken from the code, not from the text.
    #[test]
    fn the_readme_names_every_exit_code_the_binary_returns() {
        let text = README.split_whitespace().collect::<Vec<_>>().join(" ");
        let codes = [
            "Exit codes: 0 success;".to_string(),
            "; 1 a computation failed".into(),
            "; 2 bad input".into(),
            "; 3 output could not be written;".into(),
            format!(
                "; {} `design --check` found a failed requirement",
                crate::error::REQUIREMENT_FAILED_EXIT_CODE
            ),
            format!(
                "; {} interrupted by SIGINT, SIGTERM or SIGHUP",
                crate::report::outdir::EXIT_INTERRUPTED
            ),
        ];
        for c in codes {
            assert!(text.contains(&c), "README lacks {c:?}");
        }
    }

    /// The README's install line and minimum Rust version are Cargo.toml's.
    #[test]
    fn the_readme_states_the_install_command_and_the_manifests_rust_version() {
        let manifest = include_str!("../../Cargo.toml");
        let version = manifest
            .lines()
            .find_map(|l| l.strip_prefix("rust-version = "))
            .expect("Cargo.toml sets rust-version")
            .trim_matches('"');
        assert!(
            README.contains(&format!("Rust {version} or newer")),
            "README does not state Rust {version}"
        );
        assert!(README.contains("`cargo install --path .`"));
    }
}
