//! `stiffact transient`: the eddy-current transient of a geometry under a current or voltage
//! step, with the plate moving (default) or held (`--fixed`).

use std::path::{Path, PathBuf};

use clap::{ArgGroup, Args, ValueEnum};

use crate::fem::transient::{
    run_geometry_with, Excitation, GeometryTransient, GeometryTransientSettings, Scheme,
    TransientSettings, Waveform,
};
use crate::fem::FemSettings;
use crate::geometry::Geometry;
use crate::mesh::Order;
use crate::report;

macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
}

/// Time-integration scheme (`--scheme`).
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum SchemeArg {
    /// Variable-step BDF2, order 2 (its first step after a start or a breakpoint is backward
    /// Euler).
    Bdf2,
    /// Backward Euler, order 1.
    Be,
}

#[derive(Debug, Args)]
#[command(group(ArgGroup::new("drive").required(true).args(["current_a", "voltage_v"])))]
#[command(mut_arg("out", |a| a.help(
    "Directory for transient.json and transient.csv (and the --snapshots-ms files)"
)))]
/// Arguments of `stiffact transient`.
pub struct TransientArgs {
    /// Geometry file (TOML).
    pub geometry: PathBuf,
    /// Current step from 0 at t = 0, A.
    #[arg(long)]
    pub current_a: Option<f64>,
    /// Voltage step at t = 0 through the circuit resistance (the coil plus the series
    /// resistance of the file's `[drive]` section, as the static-map dynamics use), V.
    #[arg(long)]
    pub voltage_v: Option<f64>,
    /// Circuit resistance for --voltage-v, ohm (default: from the file, see --voltage-v).
    #[arg(long)]
    pub resistance_ohm: Option<f64>,
    /// Start gap, um (default: the file's nominal gap).
    #[arg(long)]
    pub gap_um: Option<f64>,
    /// Hold the plate at the start gap (no motion).
    #[arg(long)]
    pub fixed: bool,
    /// End time, ms.
    #[arg(long, default_value_t = 2.0)]
    pub t_end_ms: f64,
    /// Switch the drive off (to 0) at this time, ms (release event).
    #[arg(long)]
    pub off_ms: Option<f64>,
    /// Set every conductivity 0 (the static model driven through the circuit).
    #[arg(long)]
    pub no_eddy: bool,
    /// A new Cholesky factorization every Newton iteration (plain Newton) instead of keeping
    /// it across iterations and steps (for comparison; same results to the Newton tolerance).
    #[arg(long)]
    pub no_factor_reuse: bool,
    /// Time integration scheme.
    #[arg(long, value_enum, default_value = "bdf2")]
    pub scheme: SchemeArg,
    /// Relative local-error tolerance of the adaptive steps.
    #[arg(long, default_value_t = 1e-4)]
    pub rtol: f64,
    /// Factor on all mesh sizes of the geometry file (< 1 refines).
    #[arg(long, default_value_t = crate::geometry::MeshScale::ONE)]
    pub mesh_scale: crate::geometry::MeshScale,
    /// Element order.
    #[arg(long, value_enum, default_value = "quadratic")]
    pub order: super::solve::OrderArg,
    /// Times (ms, comma-separated) at which to keep the eddy-current density field
    /// J_phi = -sigma dA/dt: written into --out as `snapshots/j_<t>ms.png`, .svg and .vtk (t with
    /// p for the decimal point, e.g. j_0p35ms; the step control lands a step on each time).
    /// Needs --out.
    #[arg(long, value_delimiter = ',')]
    pub snapshots_ms: Vec<f64>,
    /// `--out` and `--force`.
    #[command(flatten)]
    pub output: super::OutArgs,
    /// Print the JSON record instead of the summary.
    #[arg(long)]
    pub json: bool,
}

fn arg_err(arg: &str, problem: String) -> crate::Error {
    crate::Error::Argument {
        arg: arg.into(),
        problem,
    }
}

fn positive(arg: &str, v: f64) -> crate::error::Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(arg_err(arg, format!("{v} must be positive and finite")))
    }
}

/// The JSON record of `stiffact transient` (issue 10's field list plus the accounts).
#[derive(serde::Serialize)]
struct Record<'a> {
    t_s: &'a [f64],
    current_a: &'a [f64],
    flux_linkage_wb: &'a [f64],
    force_n: &'a [f64],
    gap_um: &'a [f64],
    eddy_loss_w: &'a [f64],
    voltage_v: &'a [f64],
    operating_time_s: Option<f64>,
    release_time_s: Option<f64>,
    energy_residual: f64,
    energy: crate::fem::transient::EnergyAccount,
    eddy_loss_by_region_j: Vec<(&'a str, f64)>,
    eddy_loss_by_region_w: Vec<(&'a str, &'a [f64])>,
    conductivity_s_per_m: &'a [(String, f64)],
    scheme: Scheme,
    accepted_steps: usize,
    rejected_steps: usize,
    newton_iterations: usize,
    field_solves: usize,
    factorizations: usize,
    nodes: usize,
    unknowns: usize,
    elapsed_s: f64,
    snapshots: Vec<SnapshotRecord<'a>>,
}

/// One kept eddy-current density field in the JSON record.
#[derive(serde::Serialize)]
struct SnapshotRecord<'a> {
    #[serde(flatten)]
    snapshot: &'a crate::fem::transient::CurrentSnapshot,
    /// Files under --out (stem; .png, .svg, .vtk).
    file_stem: String,
}

fn snapshot_stem(s: &crate::fem::transient::CurrentSnapshot) -> String {
    let t = format!("{:.6}", s.requested_t_s.unwrap_or(s.t_s) * 1e3);
    let t = t
        .trim_end_matches('0')
        .trim_end_matches('.')
        .replace('.', "p");
    format!("snapshots/j_{t}ms")
}

fn record(g: &GeometryTransient) -> Record<'_> {
    let r = &g.result;
    Record {
        t_s: &r.t_s,
        current_a: &r.current_a,
        flux_linkage_wb: &r.flux_linkage_wb,
        force_n: &r.force_n,
        gap_um: &r.gap_um,
        eddy_loss_w: &r.eddy_loss_w,
        voltage_v: &r.voltage_v,
        operating_time_s: r.operating_time_s,
        release_time_s: r.release_time_s,
        energy_residual: r.energy_residual,
        energy: r.energy,
        eddy_loss_by_region_j: r
            .eddy_loss_by_region
            .iter()
            .map(|l| (l.region.as_str(), l.energy_j))
            .collect(),
        eddy_loss_by_region_w: r
            .eddy_loss_by_region
            .iter()
            .map(|l| (l.region.as_str(), l.loss_w.as_slice()))
            .collect(),
        conductivity_s_per_m: &g.conductivity_s_per_m,
        scheme: r.scheme,
        accepted_steps: r.accepted_steps,
        rejected_steps: r.rejected_steps,
        newton_iterations: r.newton_iterations,
        field_solves: r.field_solves,
        factorizations: r.factorizations,
        nodes: g.nodes,
        unknowns: g.unknowns,
        elapsed_s: g.elapsed_s,
        snapshots: r
            .snapshots
            .iter()
            .map(|s| SnapshotRecord {
                snapshot: s,
                file_stem: snapshot_stem(s),
            })
            .collect(),
    }
}

fn csv(g: &GeometryTransient) -> String {
    let r = &g.result;
    let mut s =
        String::from("t_s,current_a,flux_linkage_wb,force_n,gap_um,eddy_loss_w,voltage_v\n");
    for k in 0..r.t_s.len() {
        s.push_str(&format!(
            "{:e},{:e},{:e},{:e},{:e},{:e},{:e}\n",
            r.t_s[k],
            r.current_a[k],
            r.flux_linkage_wb[k],
            r.force_n[k],
            r.gap_um[k],
            r.eddy_loss_w[k],
            r.voltage_v[k]
        ));
    }
    s
}

/// Every file of `--out` (one place, to route through a transactional output directory).
fn write_outputs(dir: &Path, g: &GeometryTransient) -> crate::error::Result<()> {
    report::write_json(&dir.join("transient.json"), &record(g))?;
    report::write_atomic(&dir.join("transient.csv"), csv(g).as_bytes())?;
    // one colour scale for every snapshot of the run
    let all: Vec<&crate::fem::transient::CurrentSnapshot> = g.result.snapshots.iter().collect();
    let scale = report::transient_section::j_scale_a_per_mm2(&all);
    for s in &g.result.snapshots {
        let stem = snapshot_stem(s);
        let (svg, png) = report::transient_section::snapshot_picture(s, scale)?;
        report::write_atomic(&dir.join(format!("{stem}.svg")), svg.as_bytes())?;
        report::write_atomic(&dir.join(format!("{stem}.png")), &png)?;
        let vtk = report::transient_section::snapshot_vtk(s);
        report::write_atomic(&dir.join(format!("{stem}.vtk")), vtk.as_bytes())?;
        let vtu = report::transient_section::snapshot_vtu(s);
        report::write_atomic(&dir.join(format!("{stem}.vtu")), vtu.as_bytes())?;
    }
    if !g.result.snapshots.is_empty() {
        // one time series for ParaView: the snapshots in time order with their times
        let mut series: Vec<(f64, String)> = g
            .result
            .snapshots
            .iter()
            .map(|s| {
                let stem = snapshot_stem(s);
                let file = stem.trim_start_matches("snapshots/").to_string();
                (s.t_s, format!("{file}.vtu"))
            })
            .collect();
        series.sort_by(|a, b| a.0.total_cmp(&b.0));
        series.dedup_by(|a, b| a.1 == b.1);
        report::write_atomic(
            &dir.join("snapshots/snapshots.pvd"),
            report::export::pvd_text(&series).as_bytes(),
        )?;
    }
    Ok(())
}

/// `stiffact transient`: validates the flags, runs the transient of the geometry file and
/// writes `--out` (whole, at the end) and the summary or the JSON record.
pub fn run(a: TransientArgs) -> crate::error::Result<()> {
    let times = Times::of(&a)?;
    if !times.snapshots_s.is_empty() && a.output.out.is_none() {
        return Err(arg_err(
            "--snapshots-ms",
            "the snapshot pictures and VTK files need --out DIR".into(),
        ));
    }
    let geom = Geometry::from_file(&a.geometry)?;
    let gap_m = start_gap(&a, &geom)?;
    let excitation = excitation(&a, &geom, times.off_s)?;
    let s = settings(&a, &times, excitation, gap_m);
    // The output directory is checked before the computation and appears whole at the end.
    let out = crate::report::outdir::open_optional(a.output.out.as_deref(), a.output.force)?;
    let snapshots = crate::fem::transient::SnapshotRequest {
        times_s: times.snapshots_s.clone(),
        peak_eddy_loss: false,
    };
    let g = run_geometry_with(&geom, &s, &snapshots)?;
    if let Some(dir) = &out {
        write_outputs(dir.path(), &g)?;
    }
    crate::report::outdir::commit_optional(out)?;
    if a.json {
        print_json(&g)
    } else {
        print_summary(&g, a.fixed, times.t_end_s);
        Ok(())
    }
}

/// The validated times of the flags, s.
struct Times {
    t_end_s: f64,
    rtol: f64,
    off_s: Option<f64>,
    /// `--snapshots-ms`, each within the run.
    snapshots_s: Vec<f64>,
}

impl Times {
    fn of(a: &TransientArgs) -> crate::error::Result<Times> {
        let t_end = positive("--t-end-ms", a.t_end_ms)? * 1e-3;
        let rtol = positive("--rtol", a.rtol)?;
        let off_s = match a.off_ms {
            Some(v) => Some(positive("--off-ms", v)? * 1e-3),
            None => None,
        };
        let mut snapshot_times = Vec::with_capacity(a.snapshots_ms.len());
        for &t in &a.snapshots_ms {
            let t = positive("--snapshots-ms", t)?;
            if t * 1e-3 > t_end {
                return Err(arg_err(
                    "--snapshots-ms",
                    format!("{t} ms is after the end time {} ms", t_end * 1e3),
                ));
            }
            snapshot_times.push(t * 1e-3);
        }
        Ok(Times {
            t_end_s: t_end,
            rtol,
            off_s,
            snapshots_s: snapshot_times,
        })
    }
}

/// `--gap-um` in m, within the geometry's gap range (`None`: the file's nominal gap).
fn start_gap(a: &TransientArgs, geom: &Geometry) -> crate::error::Result<Option<f64>> {
    match a.gap_um {
        Some(g) => {
            let g = positive("--gap-um", g)? * 1e-6;
            geom.check_gap(g)?;
            Ok(Some(g))
        }
        None => Ok(None),
    }
}

/// The current or voltage step of the flags (switched off at `off_s`); a voltage step's
/// resistance from `--resistance-ohm` or the file's `[drive]`.
fn excitation(
    a: &TransientArgs,
    geom: &Geometry,
    off_s: Option<f64>,
) -> crate::error::Result<Excitation> {
    match (a.current_a, a.voltage_v) {
        (Some(i), None) => {
            if !i.is_finite() || i.abs() > 1e4 {
                return Err(arg_err(
                    "--current-a",
                    format!("{i} is not a finite current below 1e4 A"),
                ));
            }
            Ok(Excitation::Current(Waveform::Step { value: i, off_s }))
        }
        (None, Some(v)) => {
            if !v.is_finite() || v.abs() > 1e5 {
                return Err(arg_err(
                    "--voltage-v",
                    format!("{v} is not a finite voltage below 1e5 V"),
                ));
            }
            let r = match a.resistance_ohm {
                Some(r) => positive("--resistance-ohm", r)?,
                None => {
                    let input = crate::mechanics::MechanicsInput::from_geometry(geom)?;
                    input.drive.total_resistance_ohm()
                }
            };
            Ok(Excitation::Voltage {
                volts: Waveform::Step { value: v, off_s },
                resistance_ohm: r,
            })
        }
        _ => Err(arg_err(
            "--current-a/--voltage-v",
            "give exactly one of them".into(),
        )),
    }
}

/// The run's settings: adaptive steps with the flags' scheme, rtol and factor reuse, the mesh
/// of `--mesh-scale` and `--order`.
fn settings(
    a: &TransientArgs,
    times: &Times,
    excitation: Excitation,
    gap_m: Option<f64>,
) -> GeometryTransientSettings {
    let mut transient = TransientSettings::adaptive(times.t_end_s);
    transient.scheme = match a.scheme {
        SchemeArg::Bdf2 => Scheme::Bdf2,
        SchemeArg::Be => Scheme::BackwardEuler,
    };
    transient.reuse_factorization = !a.no_factor_reuse;
    if let crate::fem::transient::StepControl::Adaptive { rtol: r, .. } = &mut transient.control {
        *r = times.rtol;
    }
    GeometryTransientSettings {
        fem: FemSettings {
            order: match a.order {
                super::solve::OrderArg::Linear => Order::Linear,
                super::solve::OrderArg::Quadratic => Order::Quadratic,
            },
            mesh_scale: a.mesh_scale,
            ..FemSettings::default()
        },
        transient,
        excitation,
        gap_m,
        fixed: a.fixed,
        eddy: !a.no_eddy,
    }
}

/// Prints the JSON record.
fn print_json(g: &GeometryTransient) -> crate::error::Result<()> {
    let text = serde_json::to_string_pretty(&record(g)).map_err(|e| {
        crate::Error::Report(report::ReportError::Serialize {
            what: "transient record".into(),
            problem: e.to_string(),
        })
    })?;
    out!("{text}");
    Ok(())
}

/// Prints the summary: the run's cost, the events, the last state, the energy balance, the
/// snapshot files and the eddy loss per conducting region.
fn print_summary(g: &GeometryTransient, fixed: bool, t_end_s: f64) {
    let r = &g.result;
    let last = r.t_s.len() - 1;
    out!(
        "{} nodes, {} unknowns, {}, {} steps accepted, {} rejected, {} field solves, {} Newton steps, {} factorizations, {:.2} s",
        g.nodes,
        g.unknowns,
        crate::report::format::spelling(&r.scheme),
        r.accepted_steps,
        r.rejected_steps,
        r.field_solves,
        r.newton_iterations,
        r.factorizations,
        g.elapsed_s
    );
    match r.operating_time_s {
        Some(t) => out!("operating time (drive on to contact)  {:.4} ms", t * 1e3),
        None if fixed => out!("operating time                        - (plate held)"),
        None => out!(
            "operating time                        - (no contact by {:.3} ms)",
            t_end_s * 1e3
        ),
    }
    if let Some(t) = r.release_time_s {
        out!("release (contact force < 0) at        {:.4} ms", t * 1e3);
    }
    out!(
        "at {:.3} ms: current {:.5} A, flux linkage {:.5e} Wb, force {:.4} N, gap {:.2} um",
        r.t_s[last] * 1e3,
        r.current_a[last],
        r.flux_linkage_wb[last],
        r.force_n[last],
        r.gap_um[last]
    );
    let e = &r.energy;
    out!(
        "energy: supplied {:.4e} J = copper {:.4e} + eddy {:.4e} + field {:.4e} + mechanical {:.4e}; residual {:.2e}",
        e.supplied_j,
        e.copper_loss_j,
        e.eddy_loss_j,
        e.field_energy_j,
        e.mechanical_work_j,
        e.residual
    );
    for sn in &r.snapshots {
        out!(
            "eddy-current density at {:.4} ms (loss {:.4e} W): {}.png/.svg/.vtk",
            sn.t_s * 1e3,
            sn.eddy_loss_w,
            snapshot_stem(sn)
        );
    }
    for l in r.eddy_loss_by_region.iter().filter(|l| l.energy_j > 0.0) {
        let peak = l.loss_w.iter().fold(0.0f64, |m, x| m.max(*x));
        out!(
            "eddy loss {:<12} {:.4e} J (peak {:.4e} W)",
            l.region,
            l.energy_j,
            peak
        );
    }
}
