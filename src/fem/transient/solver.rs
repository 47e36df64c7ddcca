//! The time loop: step-size control, breakpoints, the plate's motion on the morphing mesh,
//! contact and release events, energy accounts and the per-step record.

use serde::Serialize;

use super::drive::Excitation;
use super::field::{to_dof, Convection, StepData, StepDrive};
use super::integrator::{coefficients, divided_difference, error_factor, Scheme};
use crate::fem::engine::{Engine, Prepared};
use crate::fem::newton::NewtonSettings;
use crate::fem::system::assemble_mass;
use crate::fem::FemError;
use crate::mechanics::dynamics::Plate;
use crate::mesh::{Mesh, MorphableMesh};

/// How the step size is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum StepControl {
    /// Constant steps of `dt_s` (the last one shortened to land on t_end and breakpoints).
    Fixed { dt_s: f64 },
    /// Local-error control: the estimate (see [`super::integrator`]) of the flux linkage, the
    /// current, the nodal field and the plate travel, each relative to its running maximum
    /// (the travel to the clearance), kept below `rtol`; restarts (t = 0, breakpoints, contact)
    /// use `dt0_s`; steps never exceed `dt_max_s`.
    Adaptive {
        rtol: f64,
        dt0_s: f64,
        dt_max_s: f64,
    },
}

/// Settings of a transient run.
#[derive(Debug, Clone, Copy, Serialize, serde::Deserialize)]
pub struct TransientSettings {
    pub scheme: Scheme,
    pub control: StepControl,
    /// End time, s.
    pub t_end_s: f64,
    /// Accepted plus rejected steps allowed.
    pub max_steps: usize,
    pub newton: NewtonSettings,
    /// Plate-position coupling iteration stops when the travel changes by less than this
    /// fraction of the clearance (default 1e-7).
    pub coupling_tol: f64,
    /// Keep the numeric factorization across Newton iterations, field solves and steps
    /// (modified Newton, renewed when the residual contracts by less than 4x per iteration;
    /// default true). false: a new factorization every Newton iteration.
    #[serde(default = "yes")]
    pub reuse_factorization: bool,
}

fn yes() -> bool {
    true
}

impl TransientSettings {
    /// BDF2, adaptive with rtol 1e-4, first step t_end * 1e-6, largest step t_end / 50.
    pub fn adaptive(t_end_s: f64) -> Self {
        TransientSettings {
            scheme: Scheme::Bdf2,
            control: StepControl::Adaptive {
                rtol: 1e-4,
                dt0_s: t_end_s * 1e-6,
                dt_max_s: t_end_s / 50.0,
            },
            t_end_s,
            max_steps: 100_000,
            newton: NewtonSettings::default(),
            coupling_tol: 1e-7,
            reuse_factorization: true,
        }
    }

    /// Constant steps of `dt_s`.
    pub fn fixed(scheme: Scheme, dt_s: f64, t_end_s: f64) -> Self {
        TransientSettings {
            scheme,
            control: StepControl::Fixed { dt_s },
            ..Self::adaptive(t_end_s)
        }
    }
}

/// The mesh over time: fixed, or morphing with the plate's motion.
pub enum MeshMotion<'a> {
    /// The plate held at this mesh's gap.
    Fixed(&'a Mesh),
    /// The plate starts at rest at `plate.gap0_m` and moves (travel towards the stator up to
    /// `plate.clearance_m`, where it meets the carriage).
    Moving {
        morph: &'a MorphableMesh,
        plate: Plate,
    },
}

/// One transient problem on an engine's topology.
pub struct TransientProblem<'a> {
    pub engine: &'a Engine,
    pub mesh: MeshMotion<'a>,
    /// Conductivity per mesh region, S/m (0: no eddy currents; coils must be 0).
    pub sigma_s_per_m: Vec<f64>,
    pub excitation: Excitation,
    /// Per mesh region: dz/dg of its material, 1 for parts moving rigidly with the plate, 0 for
    /// the stator (only conducting regions matter; empty: all 0).
    pub region_motion: Vec<f64>,
    /// Nodes whose A_phi is recorded at every accepted step (tests, probes).
    pub probe_nodes: Vec<usize>,
    /// Eddy-current density fields to keep ([`CurrentSnapshot`]).
    pub snapshots: SnapshotRequest,
}

/// Which eddy-current density fields a run keeps.
#[derive(Debug, Clone, Default)]
pub struct SnapshotRequest {
    /// Times, s: the step control lands an accepted step on each (without restarting the
    /// history) and keeps its field.
    pub times_s: Vec<f64>,
    /// Keep the field of the accepted step with the largest total eddy loss.
    pub peak_eddy_loss: bool,
}

impl SnapshotRequest {
    fn any(&self) -> bool {
        self.peak_eddy_loss || !self.times_s.is_empty()
    }
}

/// The eddy-current density J_phi = -sigma DA/Dt of one accepted step.
#[derive(Debug, Clone, Serialize)]
pub struct CurrentSnapshot {
    /// Time of the step, s.
    pub t_s: f64,
    /// The requested time it answers (None: the peak-eddy-loss snapshot), s.
    pub requested_t_s: Option<f64>,
    /// Gap of the (morphed) mesh at that time, m.
    pub gap_m: f64,
    /// Coil current at that time, A.
    pub current_a: f64,
    /// The solver's total eddy loss at that step (2 pi int sigma (DA/Dt)^2 dV over the
    /// quadrature points), W.
    pub eddy_loss_w: f64,
    /// The mesh at that time.
    #[serde(skip)]
    pub mesh: Mesh,
    /// Nodal A_phi, Wb/m.
    #[serde(skip)]
    pub a_nodes: Vec<f64>,
    /// Per cell of `mesh`: mean J_phi over the cell, A/m^2.
    #[serde(skip)]
    pub cell_j_a_per_m2: Vec<f64>,
    /// Per cell: conductivity, S/m.
    #[serde(skip)]
    pub cell_sigma_s_per_m: Vec<f64>,
}

/// Eddy-current loss of one region.
#[derive(Debug, Clone, Serialize)]
pub struct RegionLoss {
    pub region: String,
    /// Loss per accepted step, W.
    pub loss_w: Vec<f64>,
    /// Time integral of the loss, J.
    pub energy_j: f64,
}

/// Energy accounts over the run (J) and the balance residual.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct EnergyAccount {
    /// int V i dt (voltage drive) or int i d lambda/dt dt (current drive: the power into the
    /// coil's field, copper loss not counted on either side).
    pub supplied_j: f64,
    /// int R i^2 dt (voltage drive; 0 for a current drive).
    pub copper_loss_j: f64,
    pub eddy_loss_j: f64,
    /// Stored magnetic energy at the end (zero at the start).
    pub field_energy_j: f64,
    /// int F v dt (work on the plate, including what the impact dissipates).
    pub mechanical_work_j: f64,
    /// (supplied - copper - eddy - field - mechanical) / supplied.
    pub residual: f64,
}

/// The record of a run: one entry per accepted step, plus t = 0.
#[derive(Debug, Clone, Serialize)]
pub struct TransientResult {
    pub t_s: Vec<f64>,
    pub current_a: Vec<f64>,
    pub flux_linkage_wb: Vec<f64>,
    /// Magnetic force on the plate, attraction positive (virtual work), N.
    pub force_n: Vec<f64>,
    pub gap_um: Vec<f64>,
    /// Total eddy-current loss, W.
    pub eddy_loss_w: Vec<f64>,
    /// Drive value: the supply voltage V(t) (voltage drive) or the coil voltage d lambda/dt
    /// (current drive), V.
    pub voltage_v: Vec<f64>,
    pub field_energy_j: Vec<f64>,
    pub eddy_loss_by_region: Vec<RegionLoss>,
    /// Time at which the plate reaches the contact (moving runs), s.
    pub operating_time_s: Option<f64>,
    /// Time at which the plate leaves the contact again, s.
    pub release_time_s: Option<f64>,
    pub impact_velocity_m_per_s: Option<f64>,
    pub energy: EnergyAccount,
    pub energy_residual: f64,
    pub scheme: Scheme,
    pub accepted_steps: usize,
    pub rejected_steps: usize,
    pub newton_iterations: usize,
    /// Field solves (more than the steps when the motion coupling iterates).
    pub field_solves: usize,
    /// Numeric Cholesky factorizations (fewer than the Newton steps when they are reused).
    pub factorizations: usize,
    /// A_phi at the probe nodes per entry, Wb/m.
    #[serde(skip)]
    pub probe_a: Vec<Vec<f64>>,
    /// Nodal A_phi at the end, Wb/m.
    #[serde(skip)]
    pub final_a: Vec<f64>,
    /// The requested eddy-current density fields (requested times first, in order, then the
    /// peak-loss one).
    pub snapshots: Vec<CurrentSnapshot>,
}

/// A kept field before its mesh is rebuilt (the travel gives it).
struct Kept {
    t: f64,
    requested: Option<f64>,
    x: f64,
    i: f64,
    loss: f64,
    a: Vec<f64>,
    j: Vec<f64>,
}

#[derive(Clone)]
struct Level {
    t: f64,
    a: Vec<f64>,
    lambda: f64,
    i: f64,
    x: f64,
    v: f64,
}

#[derive(Clone, Copy, PartialEq)]
enum Mode {
    Fixed,
    Free,
    Stuck,
}

struct MeshState {
    prep: Prepared,
    mass: Vec<f64>,
    cell_sigma: Vec<f64>,
    cell_factor: Vec<f64>,
    node_factor: Vec<f64>,
}

fn mesh_state(
    eng: &Engine,
    mesh: &Mesh,
    sigma: &[f64],
    motion: &[f64],
) -> Result<MeshState, FemError> {
    let prep = eng.prepare(mesh)?;
    let cell_sigma: Vec<f64> = mesh.cell_region.iter().map(|&r| sigma[r]).collect();
    let cell_factor = mesh
        .cell_region
        .iter()
        .map(|&r| motion.get(r).copied().unwrap_or(0.0))
        .collect();
    let mass = assemble_mass(&eng.topo, &prep.disc, &cell_sigma);
    let node_factor = if mesh.gap_velocity.len() == mesh.points.len() {
        mesh.gap_velocity.clone()
    } else {
        vec![0.0; mesh.points.len()]
    };
    Ok(MeshState {
        prep,
        mass,
        cell_sigma,
        cell_factor,
        node_factor,
    })
}

/// One converged step candidate.
struct Candidate {
    level: Level,
    force: f64,
    energy: f64,
    eddy: Vec<f64>,
    dlambda_dt: f64,
    newton: usize,
    solves: usize,
    /// Cell-mean J_phi (when snapshots are requested), A/m^2.
    cell_j: Option<Vec<f64>>,
}

fn check_problem(p: &TransientProblem, s: &TransientSettings) -> Result<(), FemError> {
    p.excitation.validate()?;
    let nr = p.engine.region_names().len();
    if p.sigma_s_per_m.len() != nr {
        return Err(FemError::Invalid(format!(
            "{} conductivities for {nr} regions",
            p.sigma_s_per_m.len()
        )));
    }
    for (k, &s) in p.sigma_s_per_m.iter().enumerate() {
        if !(s.is_finite() && s >= 0.0) {
            return Err(FemError::Region {
                region: p.engine.region_names()[k].clone(),
                problem: format!("conductivity {s} S/m must be finite and >= 0"),
            });
        }
    }
    for c in &p.engine.model.coils {
        if p.sigma_s_per_m[c.region] != 0.0 {
            return Err(FemError::Region {
                region: p.engine.region_names()[c.region].clone(),
                problem: "a stranded coil carries no eddy currents: its conductivity must be 0"
                    .into(),
            });
        }
    }
    if !(s.t_end_s.is_finite() && s.t_end_s > 0.0) {
        return Err(FemError::Invalid(format!(
            "end time {} s must be positive",
            s.t_end_s
        )));
    }
    let ok = match s.control {
        StepControl::Fixed { dt_s } => dt_s.is_finite() && dt_s > 0.0,
        StepControl::Adaptive {
            rtol,
            dt0_s,
            dt_max_s,
        } => {
            rtol.is_finite()
                && rtol > 0.0
                && dt0_s > 0.0
                && dt_max_s >= dt0_s
                && dt_max_s.is_finite()
        }
    };
    if !ok {
        return Err(FemError::Invalid(format!(
            "bad step control {:?}",
            s.control
        )));
    }
    if let MeshMotion::Moving { morph, plate } = &p.mesh {
        crate::mechanics::dynamics::check(
            plate,
            &crate::mechanics::dynamics::Drive {
                supply_voltage_v: 1.0,
                resistance_ohm: 1.0,
            },
        )
        .map_err(|e| FemError::Invalid(e.to_string()))?;
        morph.check_gap(plate.gap0_m)?;
        morph.check_gap(plate.gap0_m - plate.clearance_m)?;
    }
    Ok(())
}

/// Runs the transient from rest (A = 0, i = 0, plate at rest) to `settings.t_end_s`.
pub fn run(p: &TransientProblem, s: &TransientSettings) -> Result<TransientResult, FemError> {
    check_problem(p, s)?;
    let eng = p.engine;
    let nreg = eng.region_names().len();
    let t_end = s.t_end_s;
    let i_scale = {
        let v = p.excitation.current_scale(t_end);
        if v > 0.0 {
            v
        } else {
            1.0
        }
    };
    let bps = p.excitation.waveform().breakpoints(t_end);
    let (mut mode, plate, g_fixed) = match &p.mesh {
        MeshMotion::Fixed(m) => (Mode::Fixed, None, m.gap_m),
        MeshMotion::Moving { plate, .. } => (Mode::Free, Some(*plate), plate.gap0_m),
    };
    let mesh_at = |x: f64| -> Result<Mesh, FemError> {
        match &p.mesh {
            MeshMotion::Fixed(m) => Ok((*m).clone()),
            MeshMotion::Moving { morph, plate } => Ok(morph.at_gap(plate.gap0_m - x)?),
        }
    };
    // The mesh state for the fixed positions (fixed run, or stuck at the contact).
    let mut fixed_state: Option<(f64, MeshState)> = None;
    let mut solver = eng.linear_solver();
    let mut reuse = super::field::FactorReuse {
        enabled: s.reuse_factorization,
        ..Default::default()
    };
    let linear = eng.is_linear();

    let n_nodes = eng.topo.n_nodes;
    let start = Level {
        t: 0.0,
        a: vec![0.0; n_nodes],
        lambda: 0.0,
        i: 0.0,
        x: 0.0,
        v: 0.0,
    };
    let mut out = TransientResult {
        t_s: vec![0.0],
        current_a: vec![0.0],
        flux_linkage_wb: vec![0.0],
        force_n: vec![0.0],
        gap_um: vec![g_fixed * 1e6],
        eddy_loss_w: vec![0.0],
        voltage_v: vec![p.excitation.waveform().value(0.0)],
        field_energy_j: vec![0.0],
        eddy_loss_by_region: eng
            .region_names()
            .iter()
            .map(|n| RegionLoss {
                region: n.clone(),
                loss_w: vec![0.0],
                energy_j: 0.0,
            })
            .collect(),
        operating_time_s: None,
        release_time_s: None,
        impact_velocity_m_per_s: None,
        energy: EnergyAccount::default(),
        energy_residual: 0.0,
        scheme: s.scheme,
        accepted_steps: 0,
        rejected_steps: 0,
        newton_iterations: 0,
        field_solves: 0,
        factorizations: 0,
        probe_a: vec![p.probe_nodes.iter().map(|_| 0.0).collect()],
        final_a: Vec::new(),
        snapshots: Vec::new(),
    };
    let mut lands: Vec<f64> = p
        .snapshots
        .times_s
        .iter()
        .copied()
        .filter(|&t| t > 0.0 && t <= t_end)
        .collect();
    lands.sort_by(f64::total_cmp);
    lands.dedup();
    let mut pending = lands.clone();
    let mut kept: Vec<Kept> = Vec::new();
    let mut peak: Option<Kept> = None;
    // newest first, since the last restart
    let mut hist: Vec<Level> = vec![start];
    let (dt0, rtol, dt_max) = match s.control {
        StepControl::Fixed { dt_s } => (dt_s, f64::INFINITY, dt_s),
        StepControl::Adaptive {
            rtol,
            dt0_s,
            dt_max_s,
        } => (dt0_s, rtol, dt_max_s),
    };
    let adaptive = matches!(s.control, StepControl::Adaptive { .. });
    let mut h = dt0;
    let mut h_prev = dt0;
    let mut prev_power = [0.0f64; 4]; // supply, copper, eddy, mechanical
    let mut energy = EnergyAccount::default();
    let mut region_energy = vec![0.0; nreg];
    let mut prev_region = vec![0.0; nreg];
    let (mut max_a, mut max_l) = (0.0f64, 0.0f64);
    let mut event_refinements = 0usize;
    let mut prev_contact_force: Option<f64> = None;
    let mut steps = 0usize;
    let t_tol = 1e-12 * t_end;

    while hist[0].t < t_end - t_tol {
        steps += 1;
        if steps > s.max_steps {
            return Err(FemError::Invalid(format!(
                "transient: more than {} steps before t = {t_end} s (reached {} s)",
                s.max_steps, hist[0].t
            )));
        }
        let t0 = hist[0].t;
        let next_bp = bps
            .iter()
            .copied()
            .find(|&b| b > t0 + t_tol)
            .unwrap_or(t_end);
        // snapshot times: landed on, without a restart
        let next_stop = lands
            .iter()
            .copied()
            .find(|&b| b > t0 + t_tol)
            .map_or(next_bp, |b| b.min(next_bp));
        let mut hit_bp = false;
        if t0 + h >= next_stop - t_tol {
            h = next_stop - t0;
            hit_bp = next_stop == next_bp && next_bp < t_end;
        } else if adaptive && t0 + 1.5 * h > next_stop {
            // avoid a sliver step before a breakpoint
            h = 0.5 * (next_stop - t0);
        }
        let order = if s.scheme == Scheme::BackwardEuler || hist.len() < 2 {
            1
        } else {
            2
        };
        let coef = coefficients(order, h, h_prev);
        let t1 = t0 + h;
        let cand = step(
            p,
            s,
            &hist,
            coef,
            order,
            t1,
            h,
            h_prev,
            mode,
            plate.as_ref(),
            &mesh_at,
            &mut fixed_state,
            &mut solver,
            &mut reuse,
            linear,
            i_scale,
            nreg,
        )?;
        // local error estimate
        if adaptive && hist.len() > order {
            let mut ts = vec![cand.level.t];
            ts.extend(hist.iter().take(order + 1).map(|l| l.t));
            let fac = error_factor(order, &ts);
            let lv: Vec<&Level> = std::iter::once(&cand.level)
                .chain(hist.iter().take(order + 1))
                .collect();
            let scal = |f: &dyn Fn(&Level) -> f64| -> f64 {
                let ys: Vec<f64> = lv.iter().map(|l| f(l)).collect();
                (fac * divided_difference(&ts, &ys)).abs()
            };
            let la = cand.level.a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let ll = cand.level.lambda.abs();
            let sa = max_a.max(la).max(1e-300);
            let sl = max_l.max(ll).max(1e-300);
            let mut ea = 0.0f64;
            for n in 0..n_nodes {
                let ys: Vec<f64> = lv.iter().map(|l| l.a[n]).collect();
                ea = ea.max((fac * divided_difference(&ts, &ys)).abs());
            }
            let mut err = (ea / sa)
                .max(scal(&|l| l.lambda) / sl)
                .max(scal(&|l| l.i) / i_scale);
            if let Some(pl) = &plate {
                if mode == Mode::Free {
                    err = err.max(scal(&|l| l.x) / pl.clearance_m);
                }
            }
            let p1 = (order + 1) as f64;
            let fac_h = 0.9 * (rtol / err.max(1e-300)).powf(1.0 / p1);
            if err > rtol {
                out.rejected_steps += 1;
                h *= fac_h.clamp(0.1, 0.9);
                if h < 1e-14 * t_end {
                    return Err(FemError::Invalid(format!(
                        "transient: step size underflow at t = {t0} s"
                    )));
                }
                continue;
            }
            // next step
            h_prev = h;
            h *= fac_h.clamp(0.2, 2.0);
        } else {
            h_prev = h;
            if adaptive {
                // no estimate yet: keep the start step
            } else {
                h = dt0;
            }
        }
        // events
        let mut contact_now = false;
        let mut release_now = false;
        if let Some(pl) = &plate {
            match mode {
                Mode::Free if cand.level.x > pl.clearance_m * (1.0 + 1e-4) => {
                    let x0 = hist[0].x;
                    if event_refinements < 12 {
                        event_refinements += 1;
                        let frac = ((pl.clearance_m - x0) / (cand.level.x - x0)).clamp(0.05, 0.999);
                        h = h_prev * frac;
                        h_prev = hist.get(1).map_or(h, |l| hist[0].t - l.t).max(1e-300);
                        out.rejected_steps += 1;
                        continue;
                    }
                    contact_now = true;
                }
                Mode::Free if cand.level.x >= pl.clearance_m * (1.0 - 1e-4) => contact_now = true,
                Mode::Stuck => {
                    let fc = cand.force - pl.stiffness_n_per_m * pl.clearance_m;
                    if fc < 0.0 {
                        release_now = true;
                        let tr = match prev_contact_force {
                            Some(f0) if f0 > 0.0 => t0 + h_prev * f0 / (f0 - fc),
                            _ => cand.level.t,
                        };
                        out.release_time_s.get_or_insert(tr);
                    }
                    prev_contact_force = Some(fc);
                }
                _ => {}
            }
        }
        event_refinements = 0;
        // accept
        let mut lvl = cand.level;
        let dt = lvl.t - t0;
        let volt = match &p.excitation {
            Excitation::Voltage { volts, .. } => volts.value(lvl.t),
            Excitation::Current(_) => cand.dlambda_dt,
        };
        let supply = match &p.excitation {
            Excitation::Voltage { .. } => volt * lvl.i,
            Excitation::Current(_) => lvl.i * cand.dlambda_dt,
        };
        let copper = match &p.excitation {
            Excitation::Voltage { resistance_ohm, .. } => resistance_ohm * lvl.i * lvl.i,
            Excitation::Current(_) => 0.0,
        };
        let eddy_total: f64 = cand.eddy.iter().sum();
        let mech = if mode == Mode::Free {
            cand.force * lvl.v
        } else {
            0.0
        };
        let power = [supply, copper, eddy_total, mech];
        // BE steps: right-point rule (the scheme's own discrete energy identity, exact across
        // a restart); BDF2 steps: trapezoid (second order).
        let rule = |prev: f64, now: f64| {
            if order == 1 {
                dt * now
            } else {
                0.5 * dt * (prev + now)
            }
        };
        let acc = |k: usize| rule(prev_power[k], power[k]);
        energy.supplied_j += acc(0);
        energy.copper_loss_j += acc(1);
        energy.eddy_loss_j += acc(2);
        energy.mechanical_work_j += acc(3);
        for r in 0..nreg {
            region_energy[r] += rule(prev_region[r], cand.eddy[r]);
        }
        prev_region.clone_from(&cand.eddy);
        prev_power = power;
        energy.field_energy_j = cand.energy;
        let mut restart = hit_bp && adaptive;
        if contact_now {
            let pl = plate.as_ref().expect("contact only with a plate");
            out.operating_time_s.get_or_insert(lvl.t);
            out.impact_velocity_m_per_s.get_or_insert(lvl.v);
            lvl.x = pl.clearance_m;
            lvl.v = 0.0;
            prev_power[3] = 0.0;
            mode = if cand.force - pl.stiffness_n_per_m * pl.clearance_m > 0.0 {
                prev_contact_force = Some(cand.force - pl.stiffness_n_per_m * pl.clearance_m);
                Mode::Stuck
            } else {
                Mode::Free
            };
            restart = true;
        }
        if release_now {
            mode = Mode::Free;
            restart = true;
        }
        max_a = max_a.max(lvl.a.iter().fold(0.0f64, |m, x| m.max(x.abs())));
        max_l = max_l.max(lvl.lambda.abs());
        out.t_s.push(lvl.t);
        out.current_a.push(lvl.i);
        out.flux_linkage_wb.push(lvl.lambda);
        out.force_n.push(cand.force);
        out.gap_um.push((g_fixed - lvl.x) * 1e6);
        out.eddy_loss_w.push(eddy_total);
        out.voltage_v.push(volt);
        out.field_energy_j.push(cand.energy);
        for (r, l) in out.eddy_loss_by_region.iter_mut().enumerate() {
            l.loss_w.push(cand.eddy[r]);
        }
        out.probe_a
            .push(p.probe_nodes.iter().map(|&n| lvl.a[n]).collect());
        if let Some(j) = &cand.cell_j {
            let keep = |requested: Option<f64>| Kept {
                t: lvl.t,
                requested,
                x: lvl.x,
                i: lvl.i,
                loss: eddy_total,
                a: lvl.a.clone(),
                j: j.clone(),
            };
            while pending.first().is_some_and(|&t| lvl.t >= t - t_tol) {
                let t = pending.remove(0);
                kept.push(keep(Some(t)));
            }
            if p.snapshots.peak_eddy_loss && peak.as_ref().is_none_or(|k| eddy_total > k.loss) {
                peak = Some(keep(None));
            }
        }
        out.accepted_steps += 1;
        out.newton_iterations += cand.newton;
        out.field_solves += cand.solves;
        if restart {
            hist.clear();
            if adaptive {
                h = dt0.min(t_end - lvl.t).max(t_tol);
            }
            h_prev = h;
        }
        hist.insert(0, lvl);
        hist.truncate(3);
        if adaptive {
            h = h.min(dt_max);
            if hist.len() >= 2 {
                // BDF2 zero-stability: step ratio at most 2
                h = h.min(2.0 * h_prev);
            }
        }
    }
    for (l, e) in out.eddy_loss_by_region.iter_mut().zip(&region_energy) {
        l.energy_j = *e;
    }
    let e = &mut energy;
    e.residual = if e.supplied_j != 0.0 {
        (e.supplied_j - e.copper_loss_j - e.eddy_loss_j - e.field_energy_j - e.mechanical_work_j)
            / e.supplied_j
    } else {
        0.0
    };
    out.energy = energy;
    out.energy_residual = energy.residual;
    out.factorizations = reuse.factorizations;
    out.final_a = hist[0].a.clone();
    for k in kept.into_iter().chain(peak) {
        let x = match &plate {
            Some(pl) => k.x.clamp(0.0, pl.clearance_m),
            None => 0.0,
        };
        let mesh = mesh_at(x)?;
        let cell_sigma = mesh
            .cell_region
            .iter()
            .map(|&r| p.sigma_s_per_m[r])
            .collect();
        out.snapshots.push(CurrentSnapshot {
            t_s: k.t,
            requested_t_s: k.requested,
            gap_m: mesh.gap_m,
            current_a: k.i,
            eddy_loss_w: k.loss,
            mesh,
            a_nodes: k.a,
            cell_j_a_per_m2: k.j,
            cell_sigma_s_per_m: cell_sigma,
        });
    }
    Ok(out)
}

/// Solves one step (with the motion coupling iteration), without accepting it.
#[allow(clippy::too_many_arguments)]
fn step(
    p: &TransientProblem,
    s: &TransientSettings,
    hist: &[Level],
    coef: [f64; 3],
    order: usize,
    t1: f64,
    h: f64,
    h_prev: f64,
    mode: Mode,
    plate: Option<&Plate>,
    mesh_at: &dyn Fn(f64) -> Result<Mesh, FemError>,
    fixed_state: &mut Option<(f64, MeshState)>,
    solver: &mut crate::fem::system::LinearSolver,
    reuse: &mut super::field::FactorReuse,
    linear: bool,
    i_scale: f64,
    nreg: usize,
) -> Result<Candidate, FemError> {
    let eng = p.engine;
    let n0 = &hist[0];
    let hist_of = |f: &dyn Fn(&Level) -> f64| -> f64 {
        coef[1] * f(n0)
            + if order == 2 {
                coef[2] * f(&hist[1])
            } else {
                0.0
            }
    };
    let a_hist_nodes: Vec<f64> = (0..n0.a.len())
        .map(|n| {
            coef[1] * n0.a[n]
                + if order == 2 {
                    coef[2] * hist[1].a[n]
                } else {
                    0.0
                }
        })
        .collect();
    let hist_a = to_dof(eng, &a_hist_nodes);
    let hist_l = hist_of(&|l| l.lambda);
    let hx = hist_of(&|l| l.x);
    let hv = hist_of(&|l| l.v);
    // initial guess: linear extrapolation of the field
    let mut guess: Vec<f64> = match hist.get(1) {
        Some(m1) => {
            let r = h / h_prev;
            n0.a.iter()
                .zip(&m1.a)
                .map(|(a, b)| a + r * (a - b))
                .collect()
        }
        None => n0.a.clone(),
    };
    let drive = match &p.excitation {
        Excitation::Current(w) => StepDrive::Current(w.value(t1)),
        Excitation::Voltage {
            volts,
            resistance_ohm,
        } => StepDrive::Voltage {
            v: volts.value(t1),
            r: *resistance_ohm,
        },
    };
    let mut x1 = match mode {
        Mode::Free => n0.x + h * n0.v,
        Mode::Stuck => plate.map_or(0.0, |pl| pl.clearance_m),
        Mode::Fixed => 0.0,
    };
    let mut newton = 0;
    let mut moving_state: Option<MeshState>;
    for solves in 1..=30usize {
        let mesh_x = match plate {
            Some(pl) => x1.clamp(0.0, pl.clearance_m),
            None => 0.0,
        };
        let state: &MeshState = if mode == Mode::Free {
            let mesh = mesh_at(mesh_x)?;
            moving_state = Some(mesh_state(eng, &mesh, &p.sigma_s_per_m, &p.region_motion)?);
            moving_state.as_ref().expect("just set")
        } else {
            let stale = fixed_state.as_ref().is_none_or(|(x, _)| *x != mesh_x);
            if stale {
                let mesh = mesh_at(mesh_x)?;
                *fixed_state = Some((
                    mesh_x,
                    mesh_state(eng, &mesh, &p.sigma_s_per_m, &p.region_motion)?,
                ));
            }
            &fixed_state.as_ref().expect("just set").1
        };
        // dg/dt of this iterate (the gap closes as the travel grows)
        let dgdt = match (mode, plate) {
            (Mode::Free, Some(_)) => -(coef[0] * x1 + hx),
            _ => 0.0,
        };
        let sd = StepData {
            eng,
            prep: &state.prep,
            mass: &state.mass,
            a0: coef[0],
            hist_a: &hist_a,
            hist_l,
            i_scale,
            conv: (dgdt != 0.0).then_some(Convection {
                cell_factor: &state.cell_factor,
                node_factor: &state.node_factor,
                dgdt,
                cell_sigma: &state.cell_sigma,
            }),
        };
        let mut a = guess.clone();
        let so = sd.solve(&mut a, drive, linear, &s.newton, solver, reuse)?;
        newton += so.newton_iterations;
        let lambda = eng.flux_linkage(&state.prep, &a);
        let force = if plate.is_some() || mode == Mode::Fixed {
            eng.forces(&state.prep, &a).0
        } else {
            0.0
        };
        let (x_new, v_new) = match (mode, plate) {
            (Mode::Free, Some(pl)) => {
                let (m, k, c) = (pl.mass_kg, pl.stiffness_n_per_m, pl.damping_n_s_per_m);
                let a0 = coef[0];
                let x = (force - m * a0 * hx - m * hv - c * hx) / (m * a0 * a0 + c * a0 + k);
                (x, a0 * x + hx)
            }
            (Mode::Stuck, Some(pl)) => (pl.clearance_m, 0.0),
            _ => (0.0, 0.0),
        };
        let converged = match (mode, plate) {
            (Mode::Free, Some(pl)) => (x_new - x1).abs() <= s.coupling_tol * pl.clearance_m,
            _ => true,
        };
        guess.clone_from(&a);
        if converged {
            let eddy = sd.eddy_loss(&a, &state.cell_sigma, nreg);
            let cell_j = p
                .snapshots
                .any()
                .then(|| sd.cell_current_density(&a, &state.cell_sigma));
            return Ok(Candidate {
                level: Level {
                    t: t1,
                    a,
                    lambda,
                    i: so.current_a,
                    x: x_new,
                    v: v_new,
                },
                force,
                energy: so.energy_j,
                eddy,
                dlambda_dt: coef[0] * lambda + hist_l,
                newton,
                solves,
                cell_j,
            });
        }
        x1 = x_new;
    }
    Err(FemError::Invalid(format!(
        "transient: the plate-position coupling did not converge at t = {t1} s"
    )))
}
