//! The design's eddy-current transient (issue 10, item 7): the voltage step of `[drive]`
//! (supply voltage through the coil plus series resistance, as the static-map dynamics use)
//! with the plate moving, once with the eddy currents of every conducting region and once
//! without (every conductivity 0: the magnetostatic model through the same circuit), on one
//! coarse mesh of the design ([`transient_fem_settings`]). The operating time of the
//! transient with eddy currents is the one the `operating_time_max_s` requirement is judged
//! on when the geometry has conducting parts; the static-map value stays beside it.
//!
//! Mesh: the design's own [`crate::fem::Problem`] is built for the sweep's force accuracy; a
//! transient on it costs ~100 s at the prototype's default mesh. The operating time converges
//! much faster than the force (validation/transient.md, "operating time vs mesh scale": P2 at
//! mesh scale 6, 2.3k nodes, is within 0.1 % of scale 2 with and without eddy currents), so the
//! transient runs on its own, unadapted mesh, same element order ([`transient_mesh_scale`]):
//! - with `mesh.target_error`, on the adaptation's start mesh (the file's sizes, times the
//!   design's `mesh_scale`): the file's sizes are then the coarse mesh the adaptation refines
//!   from (the bundled files: their hand-tuned sizes times `mesh.refine = 6`, the validated
//!   transient mesh);
//! - without it, at [`TRANSIENT_MESH_SCALE`] times the file's sizes (or the design's scale when
//!   that is coarser).
//!
//! Nothing here draws: [`crate::report::transient_section`] plots from [`DesignTransient`].

use serde::Serialize;

use super::config::DesignConfig;
use crate::fem::transient::{
    geometry::{run_on, transient_mesh, TransientMesh},
    CurrentSnapshot, Excitation, GeometryTransientSettings, SnapshotRequest, TransientResult,
    TransientSettings,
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

/// The FEM settings of the design transient: the design's order, mesh scale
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
    /// Mesh scale and element order of the transient's mesh, and its nodes.
    pub mesh_scale: f64,
    /// Element order of the transient's mesh (see `mesh_scale`).
    pub order: crate::mesh::Order,
    /// Number of nodes of the transient's mesh (see `mesh_scale`).
    pub nodes: usize,
    /// The run with eddy currents (None when nothing conducts).
    pub with_eddy: Option<DesignRun>,
    /// The run without eddy currents (every conductivity 0).
    pub without_eddy: DesignRun,
    /// The operating time the requirement is judged on: with eddy currents when the geometry
    /// conducts, else the transient without them, s.
    pub operating_time_s: Option<f64>,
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

/// One transient run on `tm` and what the report needs of it, with the mesh's node count.
fn design_run(
    geom: &Geometry,
    tm: &TransientMesh,
    s: &GeometryTransientSettings,
    snapshots: &SnapshotRequest,
) -> Result<(DesignRun, usize), crate::Error> {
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
    Ok((
        DesignRun {
            eddy: s.eddy,
            result: g.result,
            eddy_energy_to_contact_j: eddy_e,
            supplied_to_contact_j: supplied,
            current_at_contact_a: i_c,
            elapsed_s: g.elapsed_s,
        },
        g.nodes,
    ))
}

/// Runs the design transient: the `[drive]` voltage step with the plate moving, with eddy
/// currents (when anything conducts; keeping the current density at peak eddy loss) and
/// without. `static_op_s` is the static-map operating time, `op_limit_s` the requirement's
/// limit (the run lasts max(2 ms, 2 x either)).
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
    let t_end = [2e-3, 2.0 * op_limit_s, 2.0 * static_op_s.unwrap_or(0.0)]
        .into_iter()
        .filter(|x| x.is_finite())
        .fold(0.0f64, f64::max);
    let s = GeometryTransientSettings {
        fem: fem.clone(),
        transient: TransientSettings::adaptive(t_end),
        excitation: Excitation::voltage_step(v, r),
        gap_m: None,
        fixed: false,
        eddy: false,
    };
    // one mesh for both runs (same settings but the conductivities); with eddy currents keeps
    // the peak-loss field. When something conducts, the two runs are independent and run side
    // by side (rayon::join); each measures the CPU of its own thread (the solver is serial).
    let tm = transient_mesh(geom, &s)?;
    let sigma = crate::fem::transient::geometry::conductivities(geom, &tm.morph.base)?;
    let conducts = sigma.iter().any(|&x| x > 0.0);
    let snap = SnapshotRequest {
        times_s: Vec::new(),
        peak_eddy_loss: true,
    };
    let timed = |eddy: bool, snap: &SnapshotRequest| {
        let c0 = thread_cpu_s();
        let s = GeometryTransientSettings { eddy, ..s.clone() };
        let r = design_run(geom, &tm, &s, snap);
        let cpu = match (c0, thread_cpu_s()) {
            (Some(a), Some(b)) => Some(b - a),
            _ => None,
        };
        r.map(|r| (r, cpu))
    };
    let (with, (without, cpu_without)) = if conducts {
        let (a, b) = rayon::join(
            || timed(true, &snap),
            || timed(false, &SnapshotRequest::default()),
        );
        let ((w, cpu_w), b) = (a?, b?);
        (Some((w, cpu_w)), b)
    } else {
        (None, timed(false, &snap)?)
    };
    let nodes = without.1;
    let without = without.0;
    let conducting: Vec<(String, f64)> = (tm.morph.base.region_names.iter().cloned())
        .zip(sigma)
        .filter(|(_, s)| *s > 0.0)
        .collect();
    let cpu_s = match &with {
        Some((_, c)) => c.zip(cpu_without).map(|(a, b)| a + b),
        None => cpu_without,
    };
    let with = with.map(|((w, _), _)| w);
    let peak_eddy = with
        .as_ref()
        .and_then(|w| {
            w.result
                .snapshots
                .iter()
                .find(|k| k.requested_t_s.is_none())
        })
        .cloned();
    let op = |r: &Option<DesignRun>| r.as_ref().and_then(|r| r.result.operating_time_s);
    let op_without = without.result.operating_time_s;
    let operating_time_s = if with.is_some() {
        op(&with)
    } else {
        op_without
    };
    let eddy_delay_s = match (op(&with), op_without) {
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
        nodes,
        with_eddy: with,
        without_eddy: without,
        operating_time_s,
        static_map_operating_time_s: static_op_s,
        eddy_delay_s,
        peak_eddy,
        explanation,
        cpu_s,
    })
}

fn ms(t: Option<f64>) -> String {
    t.map_or("none (no contact)".into(), |t| format!("{:.3} ms", t * 1e3))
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
             map's {} ({:+.1} %: the same magnetostatic physics, solved on the transient's \
             coarser mesh with its own time steps instead of the flux-linkage ODE on the FEM map).",
            ms(Some(a)),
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
            ms(Some(t)),
            ms(Some(t0)),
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
