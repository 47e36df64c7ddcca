//! `stiffact solve` and `stiffact sweep`: raw arguments -> validated [`FemSettings`] -> solves
//! on the mesh of the file's magnetic model (`design::model::problem_covering`) -> printed
//! results (text or JSON) and files in `--out`.

use std::path::PathBuf;

use clap::{Args, ValueEnum};

use crate::fem::{self, FemSettings, OuterChoice};

/// Prints a line to stdout, ignoring a closed pipe (`stiffact sweep ... | head`).
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
}
use crate::geometry::Geometry;
use crate::mesh::Order;
use crate::report::{self, outdir};

/// Element order (`--order`).
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum OrderArg {
    /// Linear (P1) elements.
    Linear,
    /// Quadratic (P2) elements.
    Quadratic,
}

/// Far-field boundary condition (`--outer`).
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum OuterArg {
    /// As the geometry file says.
    File,
    /// A_phi = 0 on the outer boundary.
    Dirichlet,
    /// Dipole asymptotic (Robin) condition about the middle of the device's z-range.
    Asymptotic,
}

/// Options shared by solve and sweep. With none of them given, the solves run on the mesh of
/// the file's magnetic model (the one `design` and `mechanics` read), so a point of the model's
/// domain gives the model's number.
#[derive(Debug, Args)]
pub struct SolverArgs {
    /// Element order (default: the file's `[design] element_order`, quadratic when absent).
    #[arg(long, value_enum)]
    pub order: Option<OrderArg>,
    /// Factor on the start mesh ([`super::MESH_SCALE_HELP`]).
    #[arg(long, default_value_t = crate::geometry::MeshScale::ONE, help = super::MESH_SCALE_HELP)]
    pub mesh_scale: crate::geometry::MeshScale,
    /// `--tolerance`.
    #[command(flatten)]
    pub accuracy: super::ToleranceArgs,
    /// Far-field boundary condition.
    #[arg(long, value_enum, default_value = "file")]
    pub outer: OuterArg,
}

#[derive(Debug, Args)]
#[command(mut_arg("out", |a| a.help(
    "Directory for solve.json, the field picture (field.svg, field.png) and the field for ParaView, \
     meshio and Gmsh (field.vtu, field.vtk, field.msh)"
)))]
/// Arguments of `stiffact solve`.
pub struct SolveArgs {
    /// Geometry file (TOML).
    pub geometry: PathBuf,
    /// Gap, um.
    #[arg(long)]
    pub gap_um: f64,
    /// Coil current, A.
    #[arg(long)]
    pub current_a: f64,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// `--out` and `--force`.
    #[command(flatten)]
    pub output: super::OutArgs,
    /// Element order, mesh scale and far-field condition.
    #[command(flatten)]
    pub solver: SolverArgs,
}

#[derive(Debug, Args)]
#[command(mut_arg("out", |a| a.help(
    "Directory for sweep.csv, sweep.json, magnetic_map.json and the plots"
)))]
/// Arguments of `stiffact sweep`.
pub struct SweepArgs {
    /// Geometry file (TOML).
    pub geometry: PathBuf,
    /// Gaps, um, comma-separated.
    #[arg(long, value_delimiter = ',', required = true)]
    pub gaps_um: Vec<f64>,
    /// Currents, A, comma-separated.
    #[arg(long, value_delimiter = ',', required = true)]
    pub currents_a: Vec<f64>,
    /// `--out` and `--force`.
    #[command(flatten)]
    pub output: super::OutArgs,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Element order, mesh scale and far-field condition.
    #[command(flatten)]
    pub solver: SolverArgs,
}

/// Most values of `--gaps-um` and of `--currents-a`, and most points of a sweep.
pub const MAX_LIST: usize = crate::limits::flags::LIST_VALUES.max_count();
/// Most points (gaps x currents) of one `stiffact sweep`.
pub const MAX_SWEEP_POINTS: usize = crate::limits::flags::SWEEP_POINTS.max_count();

/// A current flag: finite, |I| <= the solver's limit.
pub fn check_current(arg: &str, i: f64) -> crate::error::Result<f64> {
    let max = fem::MAX_CURRENT_A;
    if !(i.is_finite() && i.abs() <= max) {
        return Err(crate::Error::Argument {
            arg: arg.into(),
            problem: format!(
                "{i} A is not a finite current of at most {max} A (the actuator runs at about \
                 0.15 A)"
            ),
        });
    }
    Ok(i)
}

/// A list flag: at most [`MAX_LIST`] values.
fn check_list(arg: &str, v: &[f64]) -> crate::error::Result<()> {
    if v.len() > MAX_LIST {
        return Err(crate::Error::Argument {
            arg: arg.into(),
            problem: format!(
                "{} values; at most {MAX_LIST} (each is a FEM solve)",
                v.len()
            ),
        });
    }
    Ok(())
}

/// The solver settings: the file's model's (`base`, [`crate::design::model::fem_settings`]) with
/// the flags given applied.
pub(crate) fn settings(a: &SolverArgs, base: FemSettings) -> crate::error::Result<FemSettings> {
    let mut s = base;
    if let Some(o) = a.order {
        s.order = match o {
            OrderArg::Linear => Order::Linear,
            OrderArg::Quadratic => Order::Quadratic,
        };
    }
    s.mesh_scale =
        s.mesh_scale
            .then(a.mesh_scale.get())
            .map_err(|problem| crate::Error::Argument {
                arg: "--mesh-scale".into(),
                problem,
            })?;
    s.outer = match a.outer {
        OuterArg::File => OuterChoice::FromGeometry,
        OuterArg::Dirichlet => OuterChoice::Dirichlet,
        OuterArg::Asymptotic => OuterChoice::Asymptotic,
    };
    Ok(s)
}

/// A deferred problem build (so flags and `--out` are checked before the mesh is built).
pub(crate) type LazyProblem = Box<dyn FnOnce() -> crate::error::Result<fem::Problem>>;

/// The geometry of `path` and the problem for solves at `gaps` x `currents`: on the mesh of the
/// file's magnetic model when the file is a whole design file
/// ([`crate::design::model::problem_covering`]); a file whose mechanics sections do not
/// validate is solved on the mesh adapted at those points alone.
pub(crate) fn problem_for(
    path: &std::path::Path,
    flags: &SolverArgs,
    gaps: &[f64],
    currents: &[f64],
) -> crate::error::Result<(Geometry, LazyProblem)> {
    let (g, c) = (gaps.to_vec(), currents.to_vec());
    match crate::design::input::DesignInput::from_file(path) {
        Ok(input) => {
            let input = flags.accuracy.input(input)?;
            let s = settings(flags, crate::design::model::fem_settings(&input))?;
            let geom = input.geometry.clone();
            Ok((
                geom,
                Box::new(move || crate::design::model::problem_covering(&input, &s, &g, &c)),
            ))
        }
        Err(_) => {
            let geom = flags.accuracy.geometry(Geometry::from_file(path)?)?;
            let s = settings(flags, FemSettings::default())?;
            let gm = geom.clone();
            Ok((
                geom,
                Box::new(move || Ok(fem::Problem::for_range(&gm, &s, &g, &c)?)),
            ))
        }
    }
}

pub(crate) fn finite(arg: &str, v: f64) -> crate::error::Result<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(crate::Error::Argument {
            arg: arg.into(),
            problem: format!("{v} is not a finite number"),
        })
    }
}

fn to_json<T: serde::Serialize>(v: &T) -> crate::error::Result<String> {
    serde_json::to_string_pretty(v).map_err(|e| {
        crate::Error::Report(report::ReportError::Serialize {
            what: "result".into(),
            problem: e.to_string(),
        })
    })
}

/// Runs `stiffact solve`: one magnetostatic solve at `--gap-um` and `--current-a` on the mesh of
/// the file's magnetic model ([`crate::design::model::problem_covering`]), printed as text or
/// JSON; with `--out`, solve.json, the field picture (SVG, PNG) and VTK. Errors: a bad flag,
/// geometry file or a gap outside the file's range (exit code 2), a failed solve (1), `--out`
/// not writable (3).
pub fn run_solve(args: SolveArgs) -> crate::error::Result<()> {
    let gap = finite("--gap-um", args.gap_um)? / 1e6;
    let current = check_current("--current-a", args.current_a)?;
    let (geom, problem) = problem_for(&args.geometry, &args.solver, &[gap], &[current])?;
    super::check_gap_flag(&geom, "--gap-um", gap)?;
    let out = outdir::open_optional(
        args.output.out.as_deref(),
        args.output.force,
        &[&args.geometry],
    )?;
    let solved = problem()?.solve(gap, current)?;
    let r = &solved.solution.report;
    if let Some(dir) = out.as_ref().map(|o| o.path()) {
        report::write_json(&dir.join("solve.json"), r)?;
        let data = fem::field_data(&solved);
        report::field_picture::write_field_svg(&data, &dir.join("field.svg"))?;
        report::field_picture::write_field_png(&data, &dir.join("field.png"))?;
        report::field::write_vtk(&data, &dir.join("field.vtk"))?;
        report::write_atomic(
            &dir.join("field.vtu"),
            report::export::vtu_text(&data, &[]).as_bytes(),
        )?;
        report::write_atomic(
            &dir.join("field.msh"),
            report::export::msh_text(&data).as_bytes(),
        )?;
    }
    outdir::commit_optional(out)?;
    if args.json {
        out!("{}", to_json(r)?);
    } else {
        print!("{}", solve_text(r));
    }
    Ok(())
}

/// The text `stiffact solve` prints: every number by the report's rule
/// ([`crate::format`]: 4 significant digits, SI prefixes), K(z) in (H/m)^2, "n/a" for
/// what is undefined at zero current.
pub fn solve_text(r: &fem::SolveReport) -> String {
    use crate::format::readable;
    use std::fmt::Write as _;
    let mut t = String::new();
    let _ = writeln!(
        t,
        "gap {} um, current {} A, {} nodes, {} Newton steps",
        crate::format::um(r.gap_m),
        readable(r.current_a),
        r.nodes,
        r.newton_iterations
    );
    let rows = solve_rows(r);
    let peaks: Vec<(String, String)> = r
        .region_b_max
        .iter()
        .map(|p| {
            (
                format!("peak |B| {}", p.region),
                format!("{} T", readable(p.b_max_t)),
            )
        })
        .collect();
    let all: Vec<Vec<String>> = rows
        .iter()
        .map(|(k, v)| vec![k.to_string(), v.clone()])
        .chain(peaks.into_iter().map(|(k, v)| vec![k, v]))
        .collect();
    use crate::format::Align;
    t.push_str(&crate::format::text_table(
        0,
        &[Align::Left, Align::Left],
        &["", ""],
        &all,
    ));
    t
}

/// The rows of [`solve_text`] before the peaks: forces with their bound and disagreement,
/// flux linkage, slopes, inductances, energies and K(z).
fn solve_rows(r: &fem::SolveReport) -> [(&'static str, String); 8] {
    use crate::format::{readable, si, with_bound};
    let b = r.error_bound();
    [
        (
            "force (virtual work)",
            format!(
                "{} (discretisation bound)",
                with_bound(r.force_virtual_work_n, Some(b.force_n), "N")
            ),
        ),
        (
            "force (weighted stress)",
            format!(
                "{} (disagreement {})",
                si(r.force_stress_tensor_n, "N"),
                r.force_disagreement
                    .map_or_else(|| "n/a: no force".into(), |d| crate::format::sig(d, 2))
            ),
        ),
        (
            "flux linkage",
            with_bound(r.flux_linkage_wb, Some(b.flux_linkage_wb), "Wb"),
        ),
        ("dF/dI (tangent)", si(r.force_di_n_per_a, "N/A")),
        ("inductance lambda/I", si(r.inductance_h, "H")),
        (
            "incremental dlambda/dI",
            si(r.incremental_inductance_h, "H"),
        ),
        (
            "energy / co-energy",
            format!("{} / {}", si(r.energy_j, "J"), si(r.coenergy_j, "J")),
        ),
        (
            "K(z) = 2 mu0 F / (N I)^2",
            r.k_permeance.map_or_else(
                || "n/a (zero current)".into(),
                |k| format!("{} (H/m)^2", readable(k)),
            ),
        ),
    ]
}

/// Runs `stiffact sweep`: the gap x current sweep, printed as a table or JSON; with `--out`,
/// sweep.csv, sweep.json, magnetic_map.json and the plots. Errors: bad lists (non-finite, too many
/// values or points), a bad geometry file or a gap outside its range (exit code 2), a failed solve
/// (1), `--out` not writable (3).
pub fn run_sweep(args: SweepArgs) -> crate::error::Result<()> {
    check_list("--gaps-um", &args.gaps_um)?;
    check_list("--currents-a", &args.currents_a)?;
    let points = args.gaps_um.len() * args.currents_a.len();
    if points > MAX_SWEEP_POINTS {
        return Err(crate::Error::Argument {
            arg: "--gaps-um x --currents-a".into(),
            problem: format!("{points} points; at most {MAX_SWEEP_POINTS}"),
        });
    }
    for &i in &args.currents_a {
        check_current("--currents-a", i)?;
    }
    let geom = Geometry::from_file(&args.geometry)?;
    let mut gaps = Vec::new();
    for &g in &args.gaps_um {
        let g = finite("--gaps-um", g)? / 1e6;
        super::check_gap_flag(&geom, "--gaps-um", g)?;
        gaps.push(g);
    }
    let mut currents = Vec::new();
    for &i in &args.currents_a {
        currents.push(i);
    }
    let out = outdir::open_optional(
        args.output.out.as_deref(),
        args.output.force,
        &[&args.geometry],
    )?;
    let (_, problem) = problem_for(&args.geometry, &args.solver, &gaps, &currents)?;
    let problem = problem()?;
    let bar = super::progress::Counter::new(gaps.len() * currents.len(), "sweep: solve");
    let sw = problem.sweep(&gaps, &currents, &|| bar.inc())?;
    drop(bar);
    if let Some(dir) = out.as_ref().map(|o| o.path()) {
        let mut o = report::section::SectionOutput::new("sweep");
        o.table("sweep.csv", &report::field::sweep_table(&sw))?;
        o.json("sweep.json", "the whole sweep (SI units: gaps in m)", &sw)?;
        o.json(
            "magnetic_map.json",
            "force and flux-linkage tables for `stiffact mechanics --map` (SI units)",
            &sw.magnetic_map(),
        )?;
        // plotters needs a registered font for SVG text metrics as well as PNG
        report::field::register_font();
        for (name, plot) in report::field::sweep_plots(&sw) {
            o.file(
                &format!("{name}.svg"),
                plot.to_svg()?.into_bytes(),
                &plot.title,
            );
            o.file(&format!("{name}.png"), plot.to_png()?, &plot.title);
        }
        report::section::write_files(dir, "stiffact sweep", &o.files)?;
    }
    outdir::commit_optional(out)?;
    if args.json {
        out!("{}", to_json(&sw)?);
    } else {
        print!("{}", sweep_text(&sw));
    }
    Ok(())
}

/// The table `stiffact sweep` prints: one row per point, numbers by the report's rule, gaps
/// without binary round-off, K "n/a" at zero current.
pub fn sweep_text(sw: &fem::SweepResult) -> String {
    use crate::format::{readable, spelling, text_table, um, Align};
    let head = format!(
        "{} nodes, {} elements, {} s\n",
        sw.nodes,
        spelling(&sw.order),
        crate::format::fixed(sw.elapsed_s, 2)
    );
    let rows: Vec<Vec<String>> = sw
        .points
        .iter()
        .map(|p| {
            vec![
                um(p.gap_m),
                readable(p.current_a),
                readable(p.force_n),
                readable(p.force_stress_tensor_n),
                readable(p.flux_linkage_wb),
                p.k_permeance.map_or_else(|| "n/a".into(), readable),
                p.newton_iterations.to_string(),
            ]
        })
        .collect();
    head + &text_table(
        0,
        &[Align::Right; 7],
        &[
            "gap_um",
            "current_a",
            "force_n",
            "force_mst_n",
            "flux_linkage_wb",
            "k_h2_per_m2",
            "newton",
        ],
        &rows,
    )
}
