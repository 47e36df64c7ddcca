//! One time step: the BDF history, the predictors, the field solve on the mesh at the plate's
//! travel and the fixed-point iteration of the motion coupling.

use super::clock::{Clock, StepPlan};
use super::drive::Excitation;
use super::field::{to_dof, Convection, FactorReuse, StepData, StepDrive};
use super::integrator::extrapolation_weights;
use super::plate::Plate;
use super::problem::Setup;
use super::state::{Candidate, Level, Mode};
use crate::fem::engine::{Engine, Prepared};
use crate::fem::system::{assemble_mass, LinearSolver};
use crate::fem::FemError;
use crate::mesh::Mesh;

/// The per-mesh data of the field solve: prepared discretisation, conductivity mass matrix and
/// the per-cell and per-node factors of the moving-mesh correction.
pub(super) struct MeshState {
    pub(super) prep: Prepared,
    pub(super) mass: Vec<f64>,
    pub(super) cell_sigma: Vec<f64>,
    pub(super) cell_factor: Vec<f64>,
    pub(super) node_factor: Vec<f64>,
    /// Some cell conducts.
    pub(super) conducts: bool,
}

pub(super) fn mesh_state(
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
        conducts: cell_sigma.iter().any(|&s| s > 0.0),
        cell_sigma,
        cell_factor,
        node_factor,
    })
}

impl MeshState {
    /// The field solve's data on this mesh for a step with BDF coefficient `a0`, history
    /// `terms`, current scale `i_scale` (A) and gap velocity `dgdt` (m/s; 0: no moving-mesh
    /// term).
    pub(super) fn step_data<'s>(
        &'s self,
        eng: &'s Engine,
        a0: f64,
        terms: &'s StepHistory,
        i_scale: f64,
        dgdt: f64,
    ) -> StepData<'s> {
        StepData {
            eng,
            prep: &self.prep,
            mass: &self.mass,
            a0,
            hist_a: &terms.a,
            hist_l: terms.lambda,
            i_scale,
            conv: (dgdt != 0.0).then_some(Convection {
                cell_factor: &self.cell_factor,
                node_factor: &self.node_factor,
                dgdt,
                cell_sigma: &self.cell_sigma,
            }),
            conducts: self.conducts,
        }
    }
}

/// Largest number of field solves of the motion coupling in one step.
pub(super) const MAX_COUPLING_SOLVES: usize = 30;

/// The linear-algebra state carried across steps: the mesh state of the last fixed position
/// (fixed run, or stuck at the contact), the Cholesky solver and its reuse book-keeping.
pub(super) struct Solvers {
    pub(super) fixed_state: Option<(f64, MeshState)>,
    /// The mesh state of the last free-plate field solve. Kept (and replaced only once its
    /// successor is built) so the allocator hands its blocks to the next mesh state instead of
    /// returning them to the system and faulting them in again (measured: page faults were
    /// 12 % of the design transient's CPU with a state dropped after every solve).
    pub(super) moving_state: Option<MeshState>,
    pub(super) linear: LinearSolver,
    pub(super) reuse: FactorReuse,
}

/// The BDF history terms of one step, a1 y_n + a2 y_{n-1}: of the field (per dof), the flux
/// linkage (Wb), the travel (m) and the velocity (m/s).
pub(super) struct StepHistory {
    pub(super) a: Vec<f64>,
    pub(super) lambda: f64,
    pub(super) x: f64,
    pub(super) v: f64,
}

pub(super) fn step_history(
    eng: &Engine,
    hist: &[Level],
    coef: [f64; 3],
    order: usize,
) -> StepHistory {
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
    StepHistory {
        a: to_dof(eng, &a_hist_nodes),
        lambda: hist_of(&|l| l.lambda),
        x: hist_of(&|l| l.x),
        v: hist_of(&|l| l.v),
    }
}

/// The initial guess of the step's field at `t1`: the polynomial through the levels since the
/// last restart (at most 3: quadratic, the order of BDF2's own interpolant, so the guess is off
/// by O(h^3) and Newton starts closer than from the linear extrapolation).
pub(super) fn extrapolated_field(hist: &[Level], t1: f64) -> Vec<f64> {
    let ts: Vec<f64> = hist.iter().map(|l| l.t).collect();
    let w = extrapolation_weights(&ts, t1);
    match hist {
        [n0] => n0.a.clone(),
        [n0, m1] => {
            n0.a.iter()
                .zip(&m1.a)
                .map(|(a, b)| w[0] * a + w[1] * b)
                .collect()
        }
        [n0, m1, m2, ..] => (n0.a.iter().zip(&m1.a).zip(&m2.a))
            .map(|((a, b), c)| w[0] * a + w[1] * b + w[2] * c)
            .collect(),
        [] => unreachable!("the history holds the start level"),
    }
}

/// The plate travel at which a free plate's step starts its motion coupling: the BDF-discrete
/// travel (`plate_update`) under the force extrapolated from the levels since the last restart
/// (quadratic through three); with one level only, the old x_n + h v_n. The converged step does
/// not depend on it (the coupling iterates to `coupling_tol`), only how many solves it takes:
/// the discrete travel's sensitivity to the force is 1 / (m a0^2 + c a0 + k) ~ h^2 / m, so an
/// O(h^3) force guess lands within the tolerance far more often than x_n + h v_n (O(h^2) in x).
pub(super) fn predicted_travel(
    setup: &Setup,
    clock: &Clock,
    plan: &StepPlan,
    terms: &StepHistory,
) -> f64 {
    let hist = &clock.hist;
    if hist.len() < 2 {
        return hist[0].x + clock.h * hist[0].v;
    }
    let ts: Vec<f64> = hist.iter().map(|l| l.t).collect();
    let w = extrapolation_weights(&ts, plan.t1);
    let force: f64 = hist.iter().zip(w).map(|(l, w)| w * l.f).sum();
    plate_update(clock.mode, setup.plate.as_ref(), plan.coef[0], force, terms).0
}

/// The drive value at the step's end time.
pub(super) fn step_drive(excitation: &Excitation, t1: f64) -> StepDrive {
    match excitation {
        Excitation::Current(w) => StepDrive::Current(w.value(t1)),
        Excitation::Voltage {
            volts,
            resistance_ohm,
        } => StepDrive::Voltage {
            v: volts.value(t1),
            r: *resistance_ohm,
        },
    }
}

/// The motion coupling's iterate: the field guess, the travel and the Newton steps so far.
pub(super) struct Coupling {
    pub(super) guess: Vec<f64>,
    /// Travel at the step's end, m.
    pub(super) x1: f64,
    pub(super) newton: usize,
}

/// Solves one step (with the motion coupling iteration), without accepting it.
pub(super) fn step(
    setup: &Setup,
    solvers: &mut Solvers,
    clock: &Clock,
    plan: &StepPlan,
) -> Result<Candidate, FemError> {
    let hist = &clock.hist;
    let terms = step_history(setup.eng, hist, plan.coef, plan.order);
    let mut it = Coupling {
        guess: extrapolated_field(hist, plan.t1),
        x1: match clock.mode {
            Mode::Free => predicted_travel(setup, clock, plan, &terms),
            Mode::Stuck => setup.plate.map_or(0.0, |pl| pl.clearance_m),
            Mode::Fixed => 0.0,
        },
        newton: 0,
    };
    let drive = step_drive(&setup.p.excitation, plan.t1);
    for solves in 1..=MAX_COUPLING_SOLVES {
        let cand = coupling_iteration(setup, solvers, clock.mode, plan, &terms, drive, &mut it)?;
        if let Some(mut c) = cand {
            c.solves = solves;
            return Ok(c);
        }
    }
    Err(FemError::CouplingNotConverged {
        t_s: plan.t1,
        field_solves: MAX_COUPLING_SOLVES,
    })
}

/// The mesh state at the travel `mesh_x`: rebuilt for a free plate (into `moving`), cached in
/// `fixed` for a held or stuck one.
pub(super) fn state_at<'s>(
    setup: &Setup,
    mode: Mode,
    mesh_x: f64,
    fixed: &'s mut Option<(f64, MeshState)>,
    moving: &'s mut Option<MeshState>,
) -> Result<&'s MeshState, FemError> {
    let p = setup.p;
    if mode == Mode::Free {
        let mesh = setup.motion.mesh_at(mesh_x)?;
        *moving = Some(mesh_state(
            setup.eng,
            &mesh,
            &p.sigma_s_per_m,
            &p.region_motion,
        )?);
        return Ok(moving.as_ref().expect("just set"));
    }
    let stale = fixed.as_ref().is_none_or(|(x, _)| *x != mesh_x);
    if stale {
        let mesh = setup.motion.mesh_at(mesh_x)?;
        *fixed = Some((
            mesh_x,
            mesh_state(setup.eng, &mesh, &p.sigma_s_per_m, &p.region_motion)?,
        ));
    }
    Ok(&fixed.as_ref().expect("just set").1)
}

/// dg/dt (m/s) at the end of a step with BDF coefficient `a0`, history `terms` and travel `x`
/// (the gap closes as the travel grows); 0 unless the plate is free.
pub(super) fn gap_rate(setup: &Setup, mode: Mode, a0: f64, x: f64, terms: &StepHistory) -> f64 {
    match (mode, setup.plate) {
        (Mode::Free, Some(_)) => -(a0 * x + terms.x),
        _ => 0.0,
    }
}

/// The plate's travel and velocity at the step's end from the force: the BDF-discrete
/// m x'' + c x' + k x = F for a free plate, the clearance for a stuck one.
pub(super) fn plate_update(
    mode: Mode,
    plate: Option<&Plate>,
    a0: f64,
    force: f64,
    terms: &StepHistory,
) -> (f64, f64) {
    let (hx, hv) = (terms.x, terms.v);
    match (mode, plate) {
        (Mode::Free, Some(pl)) => {
            let (m, k, c) = (pl.mass_kg, pl.stiffness_n_per_m, pl.damping_n_s_per_m);
            let x = (force - m * a0 * hx - m * hv - c * hx) / (m * a0 * a0 + c * a0 + k);
            (x, a0 * x + hx)
        }
        (Mode::Stuck, Some(pl)) => (pl.clearance_m, 0.0),
        _ => (0.0, 0.0),
    }
}

/// One field solve of the motion coupling on the mesh at the travel iterate: the candidate
/// (its `solves` left to the caller) when the travel the force gives agrees with the iterate
/// within `coupling_tol`, else `None` with the iterate moved there.
pub(super) fn coupling_iteration(
    setup: &Setup,
    solvers: &mut Solvers,
    mode: Mode,
    plan: &StepPlan,
    terms: &StepHistory,
    drive: StepDrive,
    it: &mut Coupling,
) -> Result<Option<Candidate>, FemError> {
    let (p, eng, coef) = (setup.p, setup.eng, plan.coef);
    let mesh_x = setup.mesh_travel(it.x1);
    let state = state_at(
        setup,
        mode,
        mesh_x,
        &mut solvers.fixed_state,
        &mut solvers.moving_state,
    )?;
    let dgdt = gap_rate(setup, mode, coef[0], it.x1, terms);
    let sd = state.step_data(eng, coef[0], terms, setup.i_scale, dgdt);
    let mut a = it.guess.clone();
    let so = sd.solve(
        &mut a,
        drive,
        setup.linear,
        &setup.s.newton,
        &mut solvers.linear,
        &mut solvers.reuse,
    )?;
    it.newton += so.newton_iterations;
    let lambda = eng.flux_linkage(&state.prep, &a);
    let force = if setup.plate.is_some() || mode == Mode::Fixed {
        eng.force_air(&state.prep, &a)
    } else {
        0.0
    };
    let (x_new, v_new) = plate_update(mode, setup.plate.as_ref(), coef[0], force, terms);
    let converged = match (mode, &setup.plate) {
        (Mode::Free, Some(pl)) => (x_new - it.x1).abs() <= setup.s.coupling_tol * pl.clearance_m,
        _ => true,
    };
    it.guess.clone_from(&a);
    if !converged {
        it.x1 = x_new;
        return Ok(None);
    }
    let eddy = sd.eddy_loss(&a, &state.cell_sigma, setup.n_regions);
    let cell_j = p
        .snapshots
        .any()
        .then(|| sd.cell_current_density(&a, &state.cell_sigma));
    Ok(Some(Candidate {
        level: Level {
            t: plan.t1,
            a,
            lambda,
            i: so.current_a,
            x: x_new,
            v: v_new,
            f: force,
        },
        force,
        energy: so.energy_j,
        eddy,
        dlambda_dt: coef[0] * lambda + terms.lambda,
        newton: it.newton,
        solves: 0,
        cell_j,
    }))
}

/// The energy integrals of an accepted step (here, beside the step's [`Candidate`] and
/// [`Mode`] it reads).
impl super::energy::EnergyBook {
    /// Adds the accepted step's powers to the integrals (BE steps: the right-point rule, the
    /// scheme's own discrete energy identity, exact across a restart; BDF2 steps: trapezoid).
    pub(super) fn accumulate(
        &mut self,
        p: &super::problem::TransientProblem,
        cand: &Candidate,
        t0: f64,
        order: usize,
        mode: Mode,
    ) -> super::energy::StepPowers {
        let lvl = &cand.level;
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
        let rule = |prev: f64, now: f64| {
            if order == 1 {
                dt * now
            } else {
                0.5 * dt * (prev + now)
            }
        };
        let prev = self.prev_power;
        let acc = |k: usize| rule(prev[k], power[k]);
        let e = &mut self.account;
        e.supplied_j += acc(0);
        e.copper_loss_j += acc(1);
        e.eddy_loss_j += acc(2);
        e.mechanical_work_j += acc(3);
        for r in 0..self.region.len() {
            self.region[r] += rule(self.prev_region[r], cand.eddy[r]);
        }
        self.prev_region.clone_from(&cand.eddy);
        self.prev_power = power;
        self.account.field_energy_j = cand.energy;
        super::energy::StepPowers { volt, eddy_total }
    }
}

/// Appends an accepted step to the record.
pub(super) fn record_step(
    out: &mut super::record::TransientResult,
    setup: &Setup,
    cand: &Candidate,
    pw: &super::energy::StepPowers,
    travel_error: f64,
) {
    out.travel_local_error_m.push(travel_error);
    let lvl = &cand.level;
    out.t_s.push(lvl.t);
    out.current_a.push(lvl.i);
    out.flux_linkage_wb.push(lvl.lambda);
    out.force_n.push(cand.force);
    out.gap_um.push((setup.g_start - lvl.x) * 1e6);
    out.eddy_loss_w.push(pw.eddy_total);
    out.voltage_v.push(pw.volt);
    out.field_energy_j.push(cand.energy);
    for (r, l) in out.eddy_loss_by_region.iter_mut().enumerate() {
        l.loss_w.push(cand.eddy[r]);
    }
    out.probe_a
        .push(setup.p.probe_nodes.iter().map(|&n| lvl.a[n]).collect());
    out.accepted_steps += 1;
    out.newton_iterations += cand.newton;
    out.field_solves += cand.solves;
}
