//! The design's eddy-current transient: the voltage step of `[drive]` (supply voltage through
//! the coil plus series resistance, as the static-map dynamics use) with the plate moving, once
//! with the eddy currents of every conducting region and once without (every conductivity 0:
//! the magnetostatic model through the same circuit). The operating time of the transient with
//! eddy currents is the one the `operating_time_max_s` requirement is judged on when the
//! geometry has conducting parts; the static-map value stays beside it.
//!
//! Mesh: both runs are on one coarse mesh of the design ([`transient_fem_settings`]: the
//! file's sizes when it adapts, `mesh.target_error`, else the sizes times
//! [`TRANSIENT_MESH_SCALE`]; the design's element order and mesh scale on top). The
//! error-controlled mesh of [`crate::fem::transient::adapt`] (`stiffact transient`'s default,
//! two-level bound on full scales, validation/transient.md sections 11 and 12) is not used
//! here: on the bundled prototype's 2 ms moving step it ends on 15k nodes in about 18 s, and
//! the operating time is bounded by the two-level check below at a fraction of that.
//!
//! Bound: the judged run is made again twice ([`TwoLevelCheck`]: once with every mesh size
//! halved, once with a tenth of the time-step tolerance, each to 1.5 times the static-map
//! operating time and beside the judged runs) and the operating time's bound is twice the sum
//! of the two differences, the two-level rule of the magnetostatic bound split by source.
//!
//! Nothing here draws: [`crate::report::transient_section`] plots from [`DesignTransient`].

use serde::Serialize;

use super::config::DesignConfig;
use crate::fem::transient::{
    geometry::{run_on, transient_mesh, TransientMesh},
    operating_time_bound, CurrentSnapshot, Excitation, GeometryTransientSettings,
    OperatingTimeBound, SnapshotRequest, TransientResult, TransientSettings,
};
use crate::fem::FemSettings;
use crate::geometry::{Geometry, MeshScale};
use crate::mechanics::MechanicsInput;

/// Mesh scale (factor on the file's `[mesh]` sizes) of the design transient: the coarsest that
/// gives the prototype's operating time to 0.1 % with P2 elements (validation/transient.md).
pub const TRANSIENT_MESH_SCALE: f64 = 6.0;

/// Mesh scale of the design transient for a design (or fit) at mesh scale `scale`: `scale`
/// itself when the geometry adapts (`mesh.target_error`: its sizes are the coarse start mesh),
/// else max(`scale`, [`TRANSIENT_MESH_SCALE`]).
pub fn transient_mesh_scale(geom: &Geometry, scale: f64) -> f64 {
    if geom.mesh.target_error.is_some() {
        scale
    } else {
        scale.max(TRANSIENT_MESH_SCALE)
    }
}

/// The FEM settings of the design transient's start mesh: the design's order, mesh scale
/// [`transient_mesh_scale`].
pub fn transient_fem_settings(
    geom: &Geometry,
    config: &DesignConfig,
) -> Result<FemSettings, crate::Error> {
    let scale = transient_mesh_scale(geom, config.mesh_scale.get());
    Ok(FemSettings {
        order: config.order,
        mesh_scale: MeshScale::new(scale).map_err(|e| {
            crate::Error::Design(super::DesignError::Stage {
                stage: "transient".into(),
                problem: e.to_string(),
            })
        })?,
        ..FemSettings::default()
    })
}

/// One transient run of the design.
#[derive(Debug, Clone, Serialize)]
pub struct DesignRun {
    /// Eddy currents on (false: every conductivity 0).
    pub eddy: bool,
    /// The transient's time series, events and energy account.
    pub result: TransientResult,
    /// Eddy-current loss integrated from the drive's start to the contact, J (0 without
    /// contact or without eddy currents).
    pub eddy_energy_to_contact_j: f64,
    /// Supplied energy to the contact, J.
    pub supplied_to_contact_j: f64,
    /// Current at the contact, A.
    pub current_at_contact_a: Option<f64>,
    /// Nodes of the run's final (error-controlled) mesh.
    pub nodes: usize,
    /// The operating time's error bound (None without contact).
    pub operating_time_bound: Option<OperatingTimeBound>,
    /// Wall time of the run, s.
    pub elapsed_s: f64,
}

fn serialize_conducting<S: serde::Serializer>(
    regions: &[(String, f64)],
    s: S,
) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeSeq;
    #[derive(Serialize)]
    struct Conducting<'a> {
        region: &'a str,
        conductivity_s_per_m: f64,
    }
    let mut seq = s.serialize_seq(Some(regions.len()))?;
    for (region, sigma) in regions {
        seq.serialize_element(&Conducting {
            region,
            conductivity_s_per_m: *sigma,
        })?;
    }
    seq.end()
}

/// Factor on the mesh sizes of the space check: every size halved.
pub const CHECK_SIZE_FACTOR: f64 = 0.5;
/// Factor on the time-step tolerance of the time check.
pub const CHECK_RTOL_FACTOR: f64 = 0.1;
/// The check runs last this many times the static-map operating time (they need only the
/// transient's; a check that reaches no contact by then is made again, after the judged run,
/// to this many times the judged operating time).
pub const CHECK_DURATION_FACTOR: f64 = 1.5;

/// The two-level bound of the operating time, as the magnetostatic one
/// ([`crate::fem::twolevel`]), split by source: the judged run again on the mesh with every
/// size halved (same time-step tolerance: the space check) and again on its own mesh with a
/// tenth of the time-step tolerance (the time check); bound = 2 (|t_op - t_op,space| + |t_op -
/// t_op,time|). With the error e = e_space + e_time and each check much closer to the truth in
/// its own variable, each difference is most of that share (1 - 2^-p of e_space for order p,
/// about 0.9 of e_time for a global error proportional to the tolerance), and the factor 2
/// covers the rest; the two checks are independent and run beside the judged runs. Measured
/// on geometries/prototype.toml: validation/transient.md, the design transient's bound.
#[derive(Debug, Clone, Serialize)]
pub struct TwoLevelCheck {
    /// The space check: every mesh size halved, the judged run's time-step tolerance.
    pub space: CheckRun,
    /// The time check: the judged run's mesh, a tenth of its time-step tolerance.
    pub time: CheckRun,
}

impl TwoLevelCheck {
    /// The bound of the judged operating time `t_op`, s.
    pub fn bound_s(&self, t_op: f64) -> f64 {
        2.0 * ((t_op - self.space.operating_time_s).abs()
            + (t_op - self.time.operating_time_s).abs())
    }
}

/// One check run of [`TwoLevelCheck`].
#[derive(Debug, Clone, Serialize)]
pub struct CheckRun {
    /// Its operating time, s.
    pub operating_time_s: f64,
    /// Its mesh scale (on the file's sizes).
    pub mesh_scale: f64,
    /// Its nodes.
    pub nodes: usize,
    /// Its time-step tolerance (relative).
    pub rtol: f64,
    /// Simulated time, s.
    pub t_end_s: f64,
    /// Wall time, s.
    pub elapsed_s: f64,
}

/// The design's transient with and without eddy currents.
#[derive(Debug, Clone, Serialize)]
pub struct DesignTransient {
    /// Regions with eddy currents and their conductivity, S/m (empty: nothing conducts, and
    /// only the run without eddy currents is made). Serialised as objects
    /// `{"region": "shaft", "conductivity_s_per_m": 1.69e7}`.
    #[serde(serialize_with = "serialize_conducting")]
    pub conducting_regions: Vec<(String, f64)>,
    /// Voltage step of the `[drive]` section, V.
    pub supply_voltage_v: f64,
    /// Total circuit resistance (coil plus the `[drive]` series resistance), ohm.
    pub resistance_ohm: f64,
    /// Simulated time: max(2 ms, 2 x the operating-time limit, 2 x the static-map operating time),
    /// s.
    pub t_end_s: f64,
    /// Mesh scale of the runs' start mesh (on the file's sizes).
    pub mesh_scale: f64,
    /// Element order of the transient's mesh (see `mesh_scale`).
    pub order: crate::mesh::Order,
    /// Nodes of the start mesh (each run's final mesh: its `nodes`).
    pub nodes: usize,
    /// The tolerance the runs' meshes are controlled to (relative, on current, flux linkage
    /// and force); None: the runs stay on their start mesh (the default, see the module docs).
    pub tolerance: Option<f64>,
    /// The run with eddy currents (None when nothing conducts).
    pub with_eddy: Option<DesignRun>,
    /// The run without eddy currents (every conductivity 0).
    pub without_eddy: DesignRun,
    /// The operating time the requirement is judged on: with eddy currents when the geometry
    /// conducts, else the transient without them, s.
    pub operating_time_s: Option<f64>,
    /// Its error bound, s: twice the difference to the check run ([`TwoLevelCheck`]).
    pub operating_time_bound_s: Option<f64>,
    /// The check run the bound comes from (None without contact or when it failed).
    pub check: Option<TwoLevelCheck>,
    /// Why the check run failed (the operating time then has no bound).
    pub check_error: Option<String>,
    /// The static-map operating time (`mechanics`), s.
    pub static_map_operating_time_s: Option<f64>,
    /// With minus without eddy currents, s.
    pub eddy_delay_s: Option<f64>,
    /// The eddy-current density at the step of peak eddy loss (with eddy currents).
    pub peak_eddy: Option<CurrentSnapshot>,
    /// The sentence explaining the difference (also in the report).
    pub explanation: String,
    /// CPU time of the two runs (each on its own thread, summed), s; None where not measurable.
    pub cpu_s: Option<f64>,
}

#[cfg(unix)]
fn thread_cpu_s() -> Option<f64> {
    // SAFETY: getrusage writes into the zeroed struct we pass.
    unsafe {
        let mut u: libc::rusage = std::mem::zeroed();
        if libc::getrusage(libc::RUSAGE_THREAD, &mut u) != 0 {
            return None;
        }
        Some(
            u.ru_utime.tv_sec as f64
                + u.ru_utime.tv_usec as f64 * 1e-6
                + u.ru_stime.tv_sec as f64
                + u.ru_stime.tv_usec as f64 * 1e-6,
        )
    }
}

#[cfg(not(unix))]
fn thread_cpu_s() -> Option<f64> {
    None
}

/// Trapezoidal integral of `y` over `t` up to `t_stop`.
fn integral_to(t: &[f64], y: &[f64], t_stop: f64) -> f64 {
    let mut s = 0.0;
    for k in 1..t.len() {
        if t[k] > t_stop * (1.0 + 1e-12) {
            break;
        }
        s += 0.5 * (t[k] - t[k - 1]) * (y[k] + y[k - 1]);
    }
    s
}

/// One transient run on `tm` and what the report needs of it.
fn design_run(
    geom: &Geometry,
    tm: &TransientMesh,
    s: &GeometryTransientSettings,
    snapshots: &SnapshotRequest,
) -> Result<DesignRun, crate::Error> {
    let g = run_on(geom, tm, s, snapshots)?;
    let r = &g.result;
    let (eddy_e, supplied, i_c) = match r.operating_time_s {
        Some(t_op) => {
            let power: Vec<f64> = r
                .current_a
                .iter()
                .zip(&r.voltage_v)
                .map(|(i, v)| i * v)
                .collect();
            let k = r.t_s.iter().position(|&t| t >= t_op * (1.0 - 1e-12));
            (
                integral_to(&r.t_s, &r.eddy_loss_w, t_op),
                integral_to(&r.t_s, &power, t_op),
                k.map(|k| r.current_a[k]),
            )
        }
        None => (0.0, 0.0, None),
    };
    let bound = g.plate.as_ref().and_then(|p| operating_time_bound(r, p));
    Ok(DesignRun {
        eddy: s.eddy,
        eddy_energy_to_contact_j: eddy_e,
        supplied_to_contact_j: supplied,
        current_at_contact_a: i_c,
        nodes: g.nodes,
        operating_time_bound: bound,
        elapsed_s: g.elapsed_s,
        result: g.result,
    })
}

/// The run with eddy currents (when anything conducts, keeping the current density at peak
/// eddy loss) and the one without, side by side (rayon::join; the solver is serial), and the
/// CPU time of both (each measured on its own thread).
fn run_pair(
    geom: &Geometry,
    tm: &TransientMesh,
    s: &GeometryTransientSettings,
    conducts: bool,
) -> Result<(Option<DesignRun>, DesignRun, Option<f64>), crate::Error> {
    let snap = judged_snapshots();
    let timed = |eddy: bool, snap: &SnapshotRequest| {
        let c0 = thread_cpu_s();
        let s = GeometryTransientSettings { eddy, ..s.clone() };
        let r = design_run(geom, tm, &s, snap);
        let cpu = match (c0, thread_cpu_s()) {
            (Some(a), Some(b)) => Some(b - a),
            _ => None,
        };
        r.map(|r| (r, cpu))
    };
    if conducts {
        let (a, b) = rayon::join(
            || timed(true, &snap),
            || timed(false, &SnapshotRequest::default()),
        );
        let ((w, cpu_w), (wo, cpu_wo)) = (a?, b?);
        Ok((Some(w), wo, cpu_w.zip(cpu_wo).map(|(a, b)| a + b)))
    } else {
        let (wo, cpu) = timed(false, &snap)?;
        Ok((None, wo, cpu))
    }
}

/// Which check of [`TwoLevelCheck`].
#[derive(Debug, Clone, Copy)]
enum Check {
    Space,
    Time,
}

/// A check run of [`TwoLevelCheck`]: the judged run (with eddy currents when anything
/// conducts), for [`Check::Space`] on the mesh with every size times [`CHECK_SIZE_FACTOR`],
/// for [`Check::Time`] with the time-step tolerance times [`CHECK_RTOL_FACTOR`], to `t_end`.
/// `Ok(None)`: no contact within `t_end`.
fn check_run(
    geom: &Geometry,
    s: &GeometryTransientSettings,
    conducts: bool,
    which: Check,
    t_end: f64,
) -> CheckOutcome {
    let t0 = std::time::Instant::now();
    let stage = |e: String| {
        crate::Error::Design(super::DesignError::Stage {
            stage: "transient check".into(),
            problem: e,
        })
    };
    let factor = match which {
        Check::Space => CHECK_SIZE_FACTOR,
        Check::Time => 1.0,
    };
    let scale =
        MeshScale::new(s.fem.mesh_scale.get() * factor).map_err(|e| stage(e.to_string()))?;
    use crate::fem::transient::StepControl::Adaptive;
    let Adaptive { rtol: r0, .. } = s.transient.control else {
        return Err(stage("the design transient is not adaptive in time".into()));
    };
    let rtol = match which {
        Check::Space => r0,
        Check::Time => r0 * CHECK_RTOL_FACTOR,
    };
    let t_end = t_end.min(s.transient.t_end_s);
    let mut transient = TransientSettings::adaptive(t_end);
    if let Adaptive { rtol: r, .. } = &mut transient.control {
        *r = rtol;
    }
    let fine = GeometryTransientSettings {
        fem: FemSettings {
            mesh_scale: scale,
            ..s.fem.clone()
        },
        transient,
        eddy: conducts,
        ..s.clone()
    };
    let tm = transient_mesh(geom, &fine)?;
    let r = run_on(geom, &tm, &fine, &SnapshotRequest::default())?;
    Ok(r.result.operating_time_s.map(|t| CheckRun {
        operating_time_s: t,
        mesh_scale: scale.get(),
        nodes: tm.engine.topo.n_nodes,
        rtol,
        t_end_s: t_end,
        elapsed_s: t0.elapsed().as_secs_f64(),
    }))
}

/// A check run's outcome (`Ok(None)`: no contact within its length).
type CheckOutcome = Result<Option<CheckRun>, crate::Error>;

/// The two checks of [`TwoLevelCheck`] side by side, to [`CHECK_DURATION_FACTOR`] x `t_guess`
/// (the static-map operating time, when known, so that they run beside the judged runs).
fn check_pair(
    geom: &Geometry,
    s: &GeometryTransientSettings,
    conducts: bool,
    t_guess: f64,
) -> (CheckOutcome, CheckOutcome) {
    let t_end = CHECK_DURATION_FACTOR * t_guess;
    rayon::join(
        || check_run(geom, s, conducts, Check::Space, t_end),
        || check_run(geom, s, conducts, Check::Time, t_end),
    )
}

/// The checks once the judged operating time `t_op` is known: those made beside the judged
/// runs (`early`, to a guessed length) where they reached contact, the others made again to
/// [`CHECK_DURATION_FACTOR`] x `t_op`.
fn finish_checks(
    geom: &Geometry,
    s: &GeometryTransientSettings,
    conducts: bool,
    t_op: f64,
    early: Option<(CheckOutcome, CheckOutcome)>,
) -> Result<TwoLevelCheck, crate::Error> {
    let (a, b) = match early {
        Some((a, b)) => (a?, b?),
        None => (None, None),
    };
    // only a check that reached no contact is made again (the two side by side when both)
    let t_end = CHECK_DURATION_FACTOR * t_op;
    let again = |c: Option<CheckRun>, which: Check| match c {
        Some(c) => Ok(Some(c)),
        None => check_run(geom, s, conducts, which, t_end),
    };
    let (a, b) = rayon::join(|| again(a, Check::Space), || again(b, Check::Time));
    let (a, b) = (a?, b?);
    let missing = |what: &str| {
        crate::Error::Design(super::DesignError::Stage {
            stage: "transient check".into(),
            problem: format!(
                "the {what} check reaches no contact within {:.4} ms, where the design run \
                 reached it at {:.4} ms",
                CHECK_DURATION_FACTOR * t_op * 1e3,
                t_op * 1e3
            ),
        })
    };
    Ok(TwoLevelCheck {
        space: a.ok_or_else(|| missing("space"))?,
        time: b.ok_or_else(|| missing("time"))?,
    })
}

/// The settings of the design transient's runs: the `[drive]` voltage step through the coil
/// and series resistance for `t_end`, the plate moving from the rest gap, on the mesh of `fem`.
fn run_settings(
    geom: &Geometry,
    mech: &MechanicsInput,
    fem: &crate::fem::FemSettings,
    t_end: f64,
) -> Result<GeometryTransientSettings, crate::Error> {
    // The error-controlled mesh (fem::transient::adapt) is not used here (its cost, module
    // docs): the runs stay on the coarse mesh of [`transient_fem_settings`], bounded by the
    // two-level check.
    let tolerance: Option<f64> = None;
    Ok(GeometryTransientSettings {
        fem: fem.clone(),
        transient: TransientSettings::adaptive(t_end),
        excitation: Excitation::voltage_step(
            mech.drive.supply_voltage_v,
            mech.drive.total_resistance_ohm(),
        ),
        gap_m: None,
        plate: Some(crate::mechanics::dynamics::plate_at(
            mech,
            geom.gap.nominal_m,
        )?),
        eddy: false,
        tolerance,
    })
}

/// The judged runs, their CPU time, the bound's checks and why they failed.
type RunsAndChecks = (
    Option<DesignRun>,
    DesignRun,
    Option<f64>,
    Option<TwoLevelCheck>,
    Option<String>,
);

/// The judged runs (with and without eddy currents) and the check runs of their bound beside
/// them (when the static map gives their length; after them otherwise).
fn runs_and_checks(
    geom: &Geometry,
    tm: &TransientMesh,
    s: &GeometryTransientSettings,
    conducts: bool,
    static_op_s: Option<f64>,
) -> Result<RunsAndChecks, crate::Error> {
    let (pair, early) = match static_op_s.filter(|t| t.is_finite() && *t > 0.0) {
        Some(t) => {
            let (p, c) = rayon::join(
                || run_pair(geom, tm, s, conducts),
                || check_pair(geom, s, conducts, t),
            );
            (p, Some(c))
        }
        None => (run_pair(geom, tm, s, conducts), None),
    };
    let (with, without, cpu_s) = pair?;
    let judged_op = with.as_ref().unwrap_or(&without).result.operating_time_s;
    let (check, check_error) = match judged_op.map(|t| finish_checks(geom, s, conducts, t, early)) {
        Some(Ok(c)) => (Some(c), None),
        Some(Err(e)) => (None, Some(e.to_string())),
        None => (None, None),
    };
    Ok((with, without, cpu_s, check, check_error))
}

/// The judged run's operating time alone (s; None when the plate reaches no contact): the run
/// [`evaluate`] judges (with eddy currents when anything conducts), on the same mesh with the
/// same settings and snapshot request, so the value is the same number; without the run that
/// leaves the eddy currents out and without the two-level check runs ([`TwoLevelCheck`]), which
/// only the bound needs. For the optimiser's linear model and the operating time's differences
/// (the full design loop judges the optimum with its bound).
pub fn judged_operating_time(
    geom: &Geometry,
    mech: &MechanicsInput,
    config: &DesignConfig,
    static_op_s: Option<f64>,
    op_limit_s: f64,
) -> Result<Option<f64>, crate::Error> {
    let fem = transient_fem_settings(geom, config)?;
    let s = run_settings(geom, mech, &fem, run_end_s(static_op_s, op_limit_s))?;
    let tm = transient_mesh(geom, &s)?;
    let sigma = crate::fem::transient::geometry::conductivities(geom, &tm.morph.base)?;
    let conducts = sigma.iter().any(|&x| x > 0.0);
    let snap = judged_snapshots();
    let s = GeometryTransientSettings {
        eddy: conducts,
        ..s
    };
    Ok(design_run(geom, &tm, &s, &snap)?.result.operating_time_s)
}

/// The design transient's end: max(2 ms, 2 x the requirement's limit, 2 x the static-map
/// operating time), s.
fn run_end_s(static_op_s: Option<f64>, op_limit_s: f64) -> f64 {
    [2e-3, 2.0 * op_limit_s, 2.0 * static_op_s.unwrap_or(0.0)]
        .into_iter()
        .filter(|x| x.is_finite())
        .fold(0.0f64, f64::max)
}

/// The snapshot request of the judged run (the peak eddy loss).
fn judged_snapshots() -> SnapshotRequest {
    SnapshotRequest {
        peak_eddy_loss: true,
        ..SnapshotRequest::default()
    }
}

/// Runs the design transient: the `[drive]` voltage step with the plate moving, with eddy
/// currents (when anything conducts) and without. `static_op_s` is the static-map operating
/// time, `op_limit_s` the requirement's limit (the run lasts max(2 ms, 2 x either)).
pub fn evaluate(
    geom: &Geometry,
    mech: &MechanicsInput,
    config: &DesignConfig,
    static_op_s: Option<f64>,
    op_limit_s: f64,
) -> Result<DesignTransient, crate::Error> {
    let fem = transient_fem_settings(geom, config)?;
    let r = mech.drive.total_resistance_ohm();
    let v = mech.drive.supply_voltage_v;
    let t_end = run_end_s(static_op_s, op_limit_s);
    let s = run_settings(geom, mech, &fem, t_end)?;
    let tolerance = s.tolerance;
    // one start mesh for both runs (same settings but the conductivities)
    let tm = transient_mesh(geom, &s)?;
    let sigma = crate::fem::transient::geometry::conductivities(geom, &tm.morph.base)?;
    let conducts = sigma.iter().any(|&x| x > 0.0);
    let (with, without, cpu_s, check, check_error) =
        runs_and_checks(geom, &tm, &s, conducts, static_op_s)?;
    let conducting: Vec<(String, f64)> = (tm.morph.base.region_names.iter().cloned())
        .zip(sigma)
        .filter(|(_, s)| *s > 0.0)
        .collect();
    let peak_eddy = with.as_ref().and_then(peak_snapshot);
    let op = |r: Option<&DesignRun>| r.and_then(|r| r.result.operating_time_s);
    let judged = with.as_ref().unwrap_or(&without);
    let eddy_delay_s = match (op(with.as_ref()), op(Some(&without))) {
        (Some(a), Some(b)) => Some(a - b),
        _ => None,
    };
    let explanation = explain(
        &conducting,
        with.as_ref(),
        &without,
        static_op_s,
        eddy_delay_s,
    );
    Ok(DesignTransient {
        conducting_regions: conducting,
        supply_voltage_v: v,
        resistance_ohm: r,
        t_end_s: t_end,
        mesh_scale: fem.mesh_scale.get(),
        order: fem.order,
        nodes: tm.engine.topo.n_nodes,
        tolerance,
        operating_time_s: op(Some(judged)),
        operating_time_bound_s: match (op(Some(judged)), &check) {
            (Some(t), Some(c)) => Some(c.bound_s(t)),
            _ => judged.operating_time_bound.map(|b| b.total_s()),
        },
        check,
        check_error,
        with_eddy: with,
        without_eddy: without,
        static_map_operating_time_s: static_op_s,
        eddy_delay_s,
        peak_eddy,
        explanation,
        cpu_s,
    })
}

/// The snapshot of the eddy currents at their peak (the one not at a requested time).
fn peak_snapshot(run: &DesignRun) -> Option<CurrentSnapshot> {
    run.result
        .snapshots
        .iter()
        .find(|k| k.requested_t_s.is_none())
        .cloned()
}

fn ms(t: Option<f64>) -> String {
    t.map_or("none (no contact)".into(), |t| format!("{:.3} ms", t * 1e3))
}

/// The run's operating time with its bound by the one value +/- bound rule
/// ([`crate::format::with_bound`]: "0.6480 +/- 0.0021 ms").
fn ms_bounded(r: &DesignRun) -> String {
    match (r.result.operating_time_s, r.operating_time_bound) {
        (Some(t), Some(b)) => crate::format::with_bound(t * 1e3, Some(b.total_s() * 1e3), "ms"),
        (t, _) => ms(t),
    }
}

/// The sentence(s) explaining the transient's operating time against the static map, from the
/// measured runs.
fn explain(
    conducting: &[(String, f64)],
    with: Option<&DesignRun>,
    without: &DesignRun,
    static_op_s: Option<f64>,
    delay: Option<f64>,
) -> String {
    let no_eddy = without.result.operating_time_s;
    let vs_static = match (no_eddy, static_op_s) {
        (Some(a), Some(b)) => format!(
            "Without eddy currents the transient reaches the contact at {} against the static \
             map's {} ({:+.1} %: the same magnetostatic physics, solved on the transient's own \
             mesh with its own time steps instead of the flux-linkage ODE on the FEM map).",
            ms_bounded(without),
            ms(Some(b)),
            (a / b - 1.0) * 100.0
        ),
        _ => format!(
            "Without eddy currents the transient gives {}; the static map gives {}.",
            ms(no_eddy),
            ms(static_op_s)
        ),
    };
    let Some(w) = with else {
        return format!(
            "No region conducts (no resistivity, or eddy = false): the operating time is the \
             transient without eddy currents. {vs_static}"
        );
    };
    let names: Vec<&str> = conducting.iter().map(|(n, _)| n.as_str()).collect();
    let eddy = match (w.result.operating_time_s, delay, no_eddy) {
        (Some(t), Some(d), Some(t0)) => format!(
            "Eddy currents in the conducting parts ({}) delay the contact by {:.3} ms \
             ({:+.1} %): {} with them against {} without. Up to the contact they dissipate \
             {:.1} uJ of the {:.1} uJ supplied and oppose the rise of the flux, so the force \
             builds up later; the current at the contact is {} with eddy currents and {} \
             without.",
            names.join(", "),
            d * 1e3,
            (t / t0 - 1.0) * 100.0,
            ms_bounded(w),
            ms_bounded(without),
            w.eddy_energy_to_contact_j * 1e6,
            w.supplied_to_contact_j * 1e6,
            w.current_at_contact_a
                .map_or("n/a".into(), |i| format!("{i:.4} A")),
            without
                .current_at_contact_a
                .map_or("n/a".into(), |i| format!("{i:.4} A")),
        ),
        _ => format!(
            "With eddy currents in {} the operating time is {}, without them {}.",
            names.join(", "),
            ms(w.result.operating_time_s),
            ms(no_eddy)
        ),
    };
    format!("{eddy} {vs_static}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trapezoid_stops_at_the_given_time() {
        let t = [0.0, 1.0, 2.0, 3.0];
        let y = [0.0, 2.0, 4.0, 6.0];
        // int_0^2 2t dt = 4
        assert!((integral_to(&t, &y, 2.0) - 4.0).abs() < 1e-12);
        assert!((integral_to(&t, &y, 9.0) - 9.0).abs() < 1e-12);
    }
}
