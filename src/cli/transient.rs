//! `stiffact transient`: the eddy-current transient of a geometry under a current or voltage
//! step, with the plate moving (default) or held (`--fixed`).

use std::path::{Path, PathBuf};

use clap::{ArgGroup, Args, ValueEnum};

use crate::fem::transient::{
    Excitation, GeometryTransient, GeometryTransientSettings, Scheme, TransientSettings, Waveform,
};
use crate::fem::FemSettings;
use crate::geometry::Geometry;
use crate::limits;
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
    /// Factor on all mesh sizes of the geometry file (< 1 refines): the start mesh of the
    /// error control (with --no-adapt: the mesh the run stays on).
    #[arg(long, default_value_t = crate::geometry::MeshScale::ONE)]
    pub mesh_scale: crate::geometry::MeshScale,
    /// Error control of the mesh during the run, on for every file but one with
    /// `mesh.adapt = false` (this flag turns it on there): start from a coarse mesh and refine
    /// it until the two-level bound on the error of current, flux linkage and force, relative
    /// to each one's full scale (its largest magnitude over the run), is within half the
    /// tolerance (--tolerance, else the file's `mesh.target_error`, default 1e-3) at checks
    /// from 0.2 % of the end time on, the steps' rtol within the other half (at most 6.8e-5
    /// at 1e-3; validation/transient.md section 12). A moving run's operating time then
    /// carries its bound (the force's spatial bound and the steps' travel errors carried
    /// through the motion; section 13). On the bundled prototype: 6-23 s.
    #[arg(long, conflicts_with = "no_adapt")]
    pub adapt: bool,
    /// No error control: the run stays on the file's mesh (times --mesh-scale), about 1 s on
    /// the bundled prototype; the record then carries no bound.
    #[arg(long)]
    pub no_adapt: bool,
    /// Times (ms, comma-separated) the step control lands an accepted step on, so that the
    /// record holds them exactly (e.g. to compare with another solver at those times).
    #[arg(long, value_delimiter = ',')]
    pub land_ms: Vec<f64>,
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
    /// `--tolerance` (the run's error control; not with --no-adapt).
    #[command(flatten)]
    pub accuracy: super::ToleranceArgs,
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

/// The JSON record of `stiffact transient`: the transient's time series and results plus the
/// energy and eddy-loss accounts.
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
    /// The operating time's bound (an error-controlled moving run; absent otherwise), s.
    #[serde(skip_serializing_if = "Option::is_none")]
    operating_time_bound: Option<crate::fem::transient::OperatingTimeBound>,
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
    #[serde(skip_serializing_if = "Option::is_none")]
    space: Option<&'a crate::fem::transient::SpaceReport>,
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
        operating_time_bound: operating_time_bound(g),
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
        space: r.space.as_ref(),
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

/// CPU seconds per mesh node and time step of the transient, measured on the bundled prototype's
/// 2 ms voltage step (`--voltage-v 5`): 7,857 nodes and 236 steps in 12.2 s (`--mesh-scale 0.5`),
/// 42,075 nodes and 246 steps in 89.2 s (`--mesh-scale 0.2`), on a shared 2-core machine
/// (validation/hostile.md).
const SECONDS_PER_NODE_STEP: f64 = 9e-6;
/// Steps of a step response (the two runs above: 236 and 246).
const STEPS_PER_RUN: f64 = 250.0;
/// Runs expected to take longer than this (s of CPU) are announced before they start.
const ANNOUNCE_S: f64 = 30.0;

/// Says before a long run starts how long it will take (stderr: `--json` stays clean).
fn announce_cost(nodes: usize) {
    let s = SECONDS_PER_NODE_STEP * nodes as f64 * STEPS_PER_RUN;
    if s > ANNOUNCE_S {
        eprintln!(
            "stiffact: transient on {nodes} mesh nodes: expect about {:.0} s of CPU ({:.0e} s \
             per node and step, about {STEPS_PER_RUN} steps for a step response); a larger \
             --mesh-scale is faster",
            s, SECONDS_PER_NODE_STEP
        );
    }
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
    if a.no_adapt && a.accuracy.tolerance.is_some() {
        return Err(arg_err(
            "--tolerance",
            "sets the error control of the transient's mesh, which --no-adapt turns off: \
             give one of them"
                .into(),
        ));
    }
    let geom = a.accuracy.geometry(Geometry::from_file(&a.geometry)?)?;
    let gap_m = start_gap(&a, &geom)?;
    let excitation = excitation(&a, &geom, times.off_s)?;
    let mut s = settings(&a, &geom, &times, excitation, gap_m)?;
    // The output directory is checked before the computation and appears whole at the end.
    let out = crate::report::outdir::open_optional(
        a.output.out.as_deref(),
        a.output.force,
        &[&a.geometry],
    )?;
    if !a.fixed {
        let input = crate::mechanics::MechanicsInput::from_geometry(&geom)?;
        let g0 = gap_m.unwrap_or(geom.gap.nominal_m);
        s.plate = Some(crate::mechanics::dynamics::plate_at(&input, g0)?);
    }
    let snapshots = crate::fem::transient::SnapshotRequest {
        times_s: times.snapshots_s.clone(),
        peak_eddy_loss: false,
        land_only_s: times.land_s.clone(),
    };
    let mesh = crate::fem::transient::geometry::transient_mesh(&geom, &s)?;
    announce_cost(mesh.morph.base.points.len());
    let g = crate::fem::transient::geometry::run_on(&geom, &mesh, &s, &snapshots)?;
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
    /// `--land-ms`, each within the run.
    land_s: Vec<f64>,
}

impl Times {
    fn of(a: &TransientArgs) -> crate::error::Result<Times> {
        let flags = crate::limits::Source::FLAGS;
        let t_end = flags.check(&limits::flags::T_END_MS, "--t-end-ms", a.t_end_ms)? * 1e-3;
        let rtol = flags.check(&limits::flags::RTOL, "--rtol", a.rtol)?;
        let off_s = match a.off_ms {
            Some(v) => Some(flags.check(&limits::flags::T_END_MS, "--off-ms", v)? * 1e-3),
            None => None,
        };
        if let Some(off_ms) = a.off_ms.filter(|&off| off > a.t_end_ms) {
            return Err(arg_err(
                "--off-ms",
                format!(
                    "{off_ms} ms is after the end time {} ms (--t-end-ms): the drive would \
                     never switch off within the run",
                    a.t_end_ms
                ),
            ));
        }
        let within = |flag: &str, list: &[f64]| -> crate::error::Result<Vec<f64>> {
            let mut out = Vec::with_capacity(list.len());
            for &t in list {
                let t = positive(flag, t)?;
                if t * 1e-3 > t_end {
                    return Err(arg_err(
                        flag,
                        format!("{t} ms is after the end time {} ms", t_end * 1e3),
                    ));
                }
                out.push(t * 1e-3);
            }
            Ok(out)
        };
        Ok(Times {
            t_end_s: t_end,
            rtol,
            off_s,
            snapshots_s: snapshot_times(&a.snapshots_ms, t_end, off_s)?,
            land_s: within("--land-ms", &a.land_ms)?,
        })
    }
}

/// `--snapshots-ms` in s: at most [`limits::flags::SNAPSHOTS`] times, each within the run and at
/// least [`limits::flags::SNAPSHOT_SPACING_MS`] from the others, from t = 0 and from `--off-ms` (or
/// on it), so that every step the control lands on them resolves something and every
/// snapshot has its own file name.
fn snapshot_times(ms: &[f64], t_end_s: f64, off_s: Option<f64>) -> crate::error::Result<Vec<f64>> {
    let flags = crate::limits::Source::FLAGS;
    let key = "--snapshots-ms";
    flags.count(&limits::flags::SNAPSHOTS, key, ms.len())?;
    let spacing = limits::flags::SNAPSHOT_SPACING_MS.min;
    let mut sorted: Vec<f64> = Vec::with_capacity(ms.len());
    for &t in ms {
        let t = positive(key, t)?;
        if t * 1e-3 > t_end_s {
            return Err(arg_err(
                key,
                format!("{t} ms is after the end time {} ms", t_end_s * 1e3),
            ));
        }
        sorted.push(t);
    }
    sorted.sort_by(f64::total_cmp);
    // The times the steps land on besides the snapshots: the start and the switch-off.
    let events: Vec<f64> = std::iter::once(0.0).chain(off_s.map(|o| o * 1e3)).collect();
    for (k, &t) in sorted.iter().enumerate() {
        let near = |u: f64| u != t && (u - t).abs() < spacing;
        let clash = sorted[..k].iter().copied().find(|&u| near(u) || u == t);
        if let Some(u) = clash.or_else(|| events.iter().copied().find(|&u| near(u))) {
            return Err(arg_err(
                key,
                format!(
                    "{t} ms is within {spacing} ms of {u} ms: {}",
                    limits::flags::SNAPSHOT_SPACING_MS.why
                ),
            ));
        }
    }
    Ok(ms.iter().map(|t| t * 1e-3).collect())
}

/// `--gap-um` in m, within the geometry's gap range (`None`: the file's nominal gap).
fn start_gap(a: &TransientArgs, geom: &Geometry) -> crate::error::Result<Option<f64>> {
    match a.gap_um {
        Some(g) => {
            let g = crate::limits::Source::FLAGS.check(&limits::geometry::GAP_UM, "--gap-um", g)?
                * 1e-6;
            super::check_gap_flag(geom, "--gap-um", g)?;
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
            let flags = crate::limits::Source::FLAGS;
            let i = flags.check(&limits::flags::CURRENT_A, "--current-a", i)?;
            Ok(Excitation::Current(Waveform::Step { value: i, off_s }))
        }
        (None, Some(v)) => {
            let flags = crate::limits::Source::FLAGS;
            let v = flags.check(&limits::mechanics::SUPPLY_VOLTAGE_V, "--voltage-v", v)?;
            let r = match a.resistance_ohm {
                Some(r) => flags.check(
                    &limits::geometry::COIL_RESISTANCE_OHM,
                    "--resistance-ohm",
                    r,
                )?,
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
/// of `--mesh-scale` and `--order` (error-controlled to the file's tolerance from the start
/// mesh unless `--no-adapt` or the file's `mesh.adapt = false`), the plate held (the caller
/// sets the moving one).
fn settings(
    a: &TransientArgs,
    geom: &Geometry,
    times: &Times,
    excitation: Excitation,
    gap_m: Option<f64>,
) -> crate::error::Result<GeometryTransientSettings> {
    use crate::fem::transient::adapt;
    let controlled = a.adapt || (!a.no_adapt && geom.mesh.target_error.is_some());
    let (mesh_scale, tolerance) = if !controlled {
        (a.mesh_scale, None)
    } else {
        let start = adapt::start_mesh_scale(geom, a.mesh_scale.get());
        let scale =
            crate::geometry::MeshScale::new(start).map_err(|e| arg_err("--mesh-scale", e))?;
        (scale, Some(adapt::tolerance_of(geom)))
    };
    let mut transient = TransientSettings::adaptive(times.t_end_s);
    transient.scheme = match a.scheme {
        SchemeArg::Bdf2 => Scheme::Bdf2,
        SchemeArg::Be => Scheme::BackwardEuler,
    };
    transient.reuse_factorization = !a.no_factor_reuse;
    if let crate::fem::transient::StepControl::Adaptive { rtol: r, .. } = &mut transient.control {
        *r = times.rtol;
    }
    Ok(GeometryTransientSettings {
        fem: FemSettings {
            order: match a.order {
                super::solve::OrderArg::Linear => Order::Linear,
                super::solve::OrderArg::Quadratic => Order::Quadratic,
            },
            mesh_scale,
            ..FemSettings::default()
        },
        transient,
        excitation,
        gap_m,
        plate: None,
        eddy: !a.no_eddy,
        tolerance,
    })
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

/// The summary's lines on the mesh error control.
fn print_space(sp: &crate::fem::transient::SpaceReport) {
    let w = sp.worst();
    out!(
        "mesh error control: tolerance {:.1e}; {} -> {} nodes in {} refinements ({} steps computed again); bound on the spatial error at the checks, relative to each full scale (two levels, validation/transient.md section 12): current {:.1e}, flux linkage {:.1e}, force {:.1e}",
        sp.tolerance,
        sp.start_nodes,
        sp.final_nodes,
        sp.refinements,
        sp.recomputed_steps,
        w[0],
        w[1],
        w[2]
    );
    out!(
        "full scales (the start mesh's run): current {:.5} A, flux linkage {:.5e} Wb, force {:.4} N",
        sp.scales.current_a,
        sp.scales.flux_wb,
        sp.scales.force_n
    );
}

/// The operating time's bound of an error-controlled moving run (the spatial bound of the
/// force and the steps' travel errors carried through the motion,
/// [`crate::fem::transient::operating_time_bound`]); None for a run without error control.
fn operating_time_bound(
    g: &GeometryTransient,
) -> Option<crate::fem::transient::OperatingTimeBound> {
    crate::fem::transient::operating_time_bound(&g.result, g.plate.as_ref()?)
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
        crate::format::spelling(&r.scheme),
        r.accepted_steps,
        r.rejected_steps,
        r.field_solves,
        r.newton_iterations,
        r.factorizations,
        g.elapsed_s
    );
    if let Some(sp) = &r.space {
        print_space(sp);
    }
    match (r.operating_time_s, operating_time_bound(g)) {
        (Some(t), Some(b)) => out!(
            "operating time (drive on to contact)  {} (bound: mesh {:.2e} ms, time steps {:.2e} ms)",
            crate::format::with_bound(t * 1e3, Some(b.total_s() * 1e3), "ms"),
            b.mesh_s * 1e3,
            b.time_s * 1e3
        ),
        (Some(t), None) => out!("operating time (drive on to contact)  {:.4} ms", t * 1e3),
        (None, _) if fixed => out!("operating time                        - (plate held)"),
        (None, _) => out!(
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
