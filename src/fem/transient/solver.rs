//! The time loop: step-size control, breakpoints, the plate's motion on the morphing mesh,
//! contact and release events, energy accounts and the per-step record.

use serde::Serialize;

use super::drive::Excitation;
use super::field::{to_dof, Convection, FactorReuse, StepData, StepDrive};
use super::integrator::{
    coefficients, divided_difference, divided_difference_weights, error_factor,
    extrapolation_weights, Scheme,
};
use crate::fem::engine::{Engine, Prepared};
use crate::fem::newton::NewtonSettings;
use crate::fem::system::{assemble_mass, LinearSolver};
use crate::fem::{FemError, Requirement};
use crate::mechanics::dynamics::Plate;
use crate::mesh::{Mesh, MorphableMesh};

/// How the step size is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum StepControl {
    /// Constant steps of `dt_s` (the last one shortened to land on t_end and breakpoints).
    Fixed {
        /// Step size, s.
        dt_s: f64,
    },
    /// Local-error control: the estimate (see [`super::integrator`]) of the flux linkage, the
    /// current, the nodal field and the plate travel, each relative to its running maximum
    /// (the travel to the clearance), kept below `rtol`; restarts (t = 0, breakpoints, contact)
    /// use `dt0_s`; steps never exceed `dt_max_s`.
    Adaptive {
        /// Relative local-error tolerance.
        rtol: f64,
        /// First step (and the step after each restart), s.
        dt0_s: f64,
        /// Largest step, s.
        dt_max_s: f64,
    },
}

/// Settings of a transient run.
#[derive(Debug, Clone, Copy, Serialize, serde::Deserialize)]
pub struct TransientSettings {
    /// Time integration scheme.
    pub scheme: Scheme,
    /// How the step size is chosen.
    pub control: StepControl,
    /// End time, s.
    pub t_end_s: f64,
    /// Accepted plus rejected steps allowed.
    pub max_steps: usize,
    /// Newton settings of every step's field solve.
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
        /// The mesh and its z morph over the gap.
        morph: &'a MorphableMesh,
        /// The moving part: mass, spring, damping, start gap and clearance.
        plate: Plate,
    },
}

/// One transient problem on an engine's topology.
pub struct TransientProblem<'a> {
    /// The magnetostatic engine (topology, laws, coils) the steps reuse.
    pub engine: &'a Engine,
    /// The mesh over time.
    pub mesh: MeshMotion<'a>,
    /// Conductivity per mesh region, S/m (0: no eddy currents; coils must be 0).
    pub sigma_s_per_m: Vec<f64>,
    /// The coil drive.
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
    /// Mesh region name.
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
    /// int 2 pi sigma (dA/dt)^2 dV dt, J.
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
    /// Time of each entry, s.
    pub t_s: Vec<f64>,
    /// Coil current, A.
    pub current_a: Vec<f64>,
    /// Coil flux linkage (full revolution), Wb.
    pub flux_linkage_wb: Vec<f64>,
    /// Magnetic force on the plate, attraction positive (virtual work), N.
    pub force_n: Vec<f64>,
    /// Gap of the (morphed) mesh, um.
    pub gap_um: Vec<f64>,
    /// Total eddy-current loss, W.
    pub eddy_loss_w: Vec<f64>,
    /// Drive value: the supply voltage V(t) (voltage drive) or the coil voltage d lambda/dt
    /// (current drive), V.
    pub voltage_v: Vec<f64>,
    /// Stored magnetic energy, J.
    pub field_energy_j: Vec<f64>,
    /// Eddy-current loss per mesh region.
    pub eddy_loss_by_region: Vec<RegionLoss>,
    /// Time at which the plate reaches the contact (moving runs), s.
    pub operating_time_s: Option<f64>,
    /// Time at which the plate leaves the contact again, s.
    pub release_time_s: Option<f64>,
    /// Plate velocity at the contact, m/s.
    pub impact_velocity_m_per_s: Option<f64>,
    /// Energy accounts over the run.
    pub energy: EnergyAccount,
    /// The balance residual (`energy.residual`).
    pub energy_residual: f64,
    /// The time integration scheme used.
    pub scheme: Scheme,
    /// Accepted steps.
    pub accepted_steps: usize,
    /// Rejected steps (local error too large, or cut to land on a contact).
    pub rejected_steps: usize,
    /// Newton iterations over every field solve.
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

/// The state at one time level.
#[derive(Clone)]
struct Level {
    /// Time, s.
    t: f64,
    /// Nodal A_phi, Wb/m.
    a: Vec<f64>,
    /// Flux linkage, Wb.
    lambda: f64,
    /// Coil current, A.
    i: f64,
    /// Plate travel towards the stator, m.
    x: f64,
    /// Plate velocity, m/s.
    v: f64,
    /// Magnetic force on the plate, N.
    f: f64,
}

/// What the plate does: held by the mesh (fixed run), free, or stuck on the carriage.
#[derive(Clone, Copy, PartialEq)]
enum Mode {
    Fixed,
    Free,
    Stuck,
}

/// The per-mesh data of the field solve: prepared discretisation, conductivity mass matrix and
/// the per-cell and per-node factors of the moving-mesh correction.
struct MeshState {
    prep: Prepared,
    mass: Vec<f64>,
    cell_sigma: Vec<f64>,
    cell_factor: Vec<f64>,
    node_factor: Vec<f64>,
    /// Some cell conducts.
    conducts: bool,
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
        conducts: cell_sigma.iter().any(|&s| s > 0.0),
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
    check_conductivities(p)?;
    if !(s.t_end_s.is_finite() && s.t_end_s > 0.0) {
        return Err(FemError::out_of_range(
            "end time",
            s.t_end_s,
            "s",
            Requirement::Positive,
        ));
    }
    check_step_control(s.control)?;
    if let MeshMotion::Moving { morph, plate } = &p.mesh {
        crate::mechanics::dynamics::check(
            plate,
            &crate::mechanics::dynamics::Drive {
                supply_voltage_v: 1.0,
                resistance_ohm: 1.0,
            },
        )
        .map_err(|e| FemError::Plate(Box::new(e)))?;
        morph.check_gap(plate.gap0_m)?;
        morph.check_gap(plate.gap0_m - plate.clearance_m)?;
    }
    Ok(())
}

/// One finite conductivity >= 0 per region, 0 in every (stranded) coil.
fn check_conductivities(p: &TransientProblem) -> Result<(), FemError> {
    let nr = p.engine.region_names().len();
    if p.sigma_s_per_m.len() != nr {
        return Err(FemError::ConductivityCount {
            given: p.sigma_s_per_m.len(),
            regions: nr,
        });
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
    Ok(())
}

/// Positive finite steps, rtol > 0 and dt_max >= dt0.
fn check_step_control(control: StepControl) -> Result<(), FemError> {
    let ok = match control {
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
    if ok {
        Ok(())
    } else {
        Err(FemError::StepControl { control })
    }
}

impl TransientProblem<'_> {
    /// The mesh at the plate travel `x` (m): the fixed mesh, or the morph at the gap g0 - x.
    fn mesh_at(&self, x: f64) -> Result<Mesh, FemError> {
        match &self.mesh {
            MeshMotion::Fixed(m) => Ok((*m).clone()),
            MeshMotion::Moving { morph, plate } => Ok(morph.at_gap(plate.gap0_m - x)?),
        }
    }
}

/// Largest number of field solves of the motion coupling in one step.
const MAX_COUPLING_SOLVES: usize = 30;

/// What a run derives once from its problem and settings.
struct Setup<'r, 'a> {
    p: &'r TransientProblem<'a>,
    s: &'r TransientSettings,
    /// End time, s.
    t_end: f64,
    /// Tolerance of the time comparisons (landings, the end), s.
    t_tol: f64,
    /// Current scale of the local-error and residual references, A.
    i_scale: f64,
    /// Times at which the drive jumps (the history restarts there), s.
    breakpoints: Vec<f64>,
    /// The moving plate (`None`: the mesh is fixed).
    plate: Option<Plate>,
    /// Gap at zero travel, m.
    g_start: f64,
    n_regions: usize,
    /// Every magnetic law is linear (Newton skips its update test).
    linear: bool,
    adaptive: bool,
    /// First step and restart step, s (the step of a fixed control).
    dt0: f64,
    /// Local-error tolerance (infinite for fixed steps).
    rtol: f64,
    /// Largest step, s.
    dt_max: f64,
}

impl<'r, 'a> Setup<'r, 'a> {
    fn new(p: &'r TransientProblem<'a>, s: &'r TransientSettings) -> Self {
        let t_end = s.t_end_s;
        let i_scale = {
            let v = p.excitation.current_scale(t_end);
            if v > 0.0 {
                v
            } else {
                1.0
            }
        };
        let (plate, g_start) = match &p.mesh {
            MeshMotion::Fixed(m) => (None, m.gap_m),
            MeshMotion::Moving { plate, .. } => (Some(*plate), plate.gap0_m),
        };
        let (dt0, rtol, dt_max) = match s.control {
            StepControl::Fixed { dt_s } => (dt_s, f64::INFINITY, dt_s),
            StepControl::Adaptive {
                rtol,
                dt0_s,
                dt_max_s,
            } => (dt0_s, rtol, dt_max_s),
        };
        Setup {
            p,
            s,
            t_end,
            t_tol: 1e-12 * t_end,
            i_scale,
            breakpoints: p.excitation.waveform().breakpoints(t_end),
            plate,
            g_start,
            n_regions: p.engine.region_names().len(),
            linear: p.engine.is_linear(),
            adaptive: matches!(s.control, StepControl::Adaptive { .. }),
            dt0,
            rtol,
            dt_max,
        }
    }

    /// The travel at which the mesh is built: `x` within [0, clearance] (0 without a plate).
    fn mesh_travel(&self, x: f64) -> f64 {
        match &self.plate {
            Some(pl) => x.clamp(0.0, pl.clearance_m),
            None => 0.0,
        }
    }
}

/// The linear-algebra state carried across steps: the mesh state of the last fixed position
/// (fixed run, or stuck at the contact), the Cholesky solver and its reuse book-keeping.
struct Solvers {
    fixed_state: Option<(f64, MeshState)>,
    /// The mesh state of the last free-plate field solve. Kept (and replaced only once its
    /// successor is built) so the allocator hands its blocks to the next mesh state instead of
    /// returning them to the system and faulting them in again (measured: page faults were
    /// 12 % of the design transient's CPU with a state dropped after every solve).
    moving_state: Option<MeshState>,
    linear: LinearSolver,
    reuse: FactorReuse,
}

/// The step-size control between steps.
struct Clock {
    /// The levels since the last restart, newest first (at most 3).
    hist: Vec<Level>,
    mode: Mode,
    /// Next step, s.
    h: f64,
    /// Last step, s.
    h_prev: f64,
    /// Step cuts spent landing on the coming contact.
    event_refinements: usize,
    /// Contact force F - k clearance of the last stuck step, N.
    prev_contact_force: Option<f64>,
    /// Accepted plus rejected steps so far.
    steps: usize,
    /// Running maximum of |A| (the field's local-error scale), Wb/m.
    max_a: f64,
    /// Running maximum of |lambda|, Wb.
    max_l: f64,
}

/// The step about to be tried.
struct StepPlan {
    /// Start time, s.
    t0: f64,
    /// End time, s.
    t1: f64,
    /// BDF order (1: backward Euler).
    order: usize,
    /// BDF coefficients (a0, a1, a2) of dy/dt = a0 y_{n+1} + a1 y_n + a2 y_{n-1}.
    coef: [f64; 3],
    /// The step ends on a drive breakpoint (before the end).
    hit_bp: bool,
}

/// What the plate did in an accepted step.
#[derive(Clone, Copy, PartialEq)]
enum Event {
    None,
    Contact,
    Release,
}

impl Clock {
    fn new(setup: &Setup, n_nodes: usize) -> Self {
        let start = Level {
            t: 0.0,
            a: vec![0.0; n_nodes],
            lambda: 0.0,
            i: 0.0,
            x: 0.0,
            v: 0.0,
            f: 0.0,
        };
        Clock {
            hist: vec![start],
            mode: if setup.plate.is_some() {
                Mode::Free
            } else {
                Mode::Fixed
            },
            h: setup.dt0,
            h_prev: setup.dt0,
            event_refinements: 0,
            prev_contact_force: None,
            steps: 0,
            max_a: 0.0,
            max_l: 0.0,
        }
    }

    /// Counts one step attempt; refuses those beyond `max_steps`.
    fn count_attempt(&mut self, setup: &Setup) -> Result<(), FemError> {
        self.steps += 1;
        if self.steps > setup.s.max_steps {
            return Err(FemError::TooManySteps {
                max_steps: setup.s.max_steps,
                t_end_s: setup.t_end,
                reached_s: self.hist[0].t,
            });
        }
        Ok(())
    }

    /// The next step: cut to land on the next breakpoint or snapshot time (`lands`), halved
    /// to avoid a sliver step before one; BE after a restart or for the BE scheme.
    fn plan(&mut self, setup: &Setup, lands: &[f64]) -> StepPlan {
        let (t_end, t_tol) = (setup.t_end, setup.t_tol);
        let t0 = self.hist[0].t;
        let next_bp = setup
            .breakpoints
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
        if t0 + self.h >= next_stop - t_tol {
            self.h = next_stop - t0;
            hit_bp = next_stop == next_bp && next_bp < t_end;
        } else if setup.adaptive && t0 + 1.5 * self.h > next_stop {
            // avoid a sliver step before a breakpoint
            self.h = 0.5 * (next_stop - t0);
        }
        let order = if setup.s.scheme == Scheme::BackwardEuler || self.hist.len() < 2 {
            1
        } else {
            2
        };
        StepPlan {
            t0,
            t1: t0 + self.h,
            order,
            coef: coefficients(order, self.h, self.h_prev),
            hit_bp,
        }
    }

    /// The candidate's local-error estimate relative to the running scales: the field, the
    /// flux linkage, the current and (while the plate is free) the travel to the clearance.
    fn local_error(&self, setup: &Setup, cand: &Candidate, order: usize) -> f64 {
        let hist = &self.hist;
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
        let sa = self.max_a.max(la).max(1e-300);
        let sl = self.max_l.max(ll).max(1e-300);
        // the nodal divided differences, as one weighted sum per node (no per-node buffers)
        let w = divided_difference_weights(&ts);
        let mut ea = 0.0f64;
        for n in 0..setup.p.engine.topo.n_nodes {
            let d: f64 = lv.iter().zip(&w).map(|(l, w)| w * l.a[n]).sum();
            ea = ea.max((fac * d).abs());
        }
        let mut err = (ea / sa)
            .max(scal(&|l| l.lambda) / sl)
            .max(scal(&|l| l.i) / setup.i_scale);
        if let Some(pl) = &setup.plate {
            if self.mode == Mode::Free {
                err = err.max(scal(&|l| l.x) / pl.clearance_m);
            }
        }
        err
    }

    /// Accepts the step by its local error (when there is an estimate) and sets the next step
    /// size; `Ok(false)`: rejected (counted in `rejected`), to be retried with a shorter step.
    fn control(
        &mut self,
        setup: &Setup,
        cand: &Candidate,
        order: usize,
        rejected: &mut usize,
    ) -> Result<bool, FemError> {
        if !(setup.adaptive && self.hist.len() > order) {
            self.h_prev = self.h;
            if !setup.adaptive {
                self.h = setup.dt0;
            }
            // adaptive without an estimate yet: keep the start step
            return Ok(true);
        }
        let err = self.local_error(setup, cand, order);
        let p1 = (order + 1) as f64;
        let fac_h = 0.9 * (setup.rtol / err.max(1e-300)).powf(1.0 / p1);
        if err > setup.rtol {
            *rejected += 1;
            self.h *= fac_h.clamp(0.1, 0.9);
            if self.h < 1e-14 * setup.t_end {
                return Err(FemError::StepUnderflow {
                    t_s: self.hist[0].t,
                    step_s: self.h,
                });
            }
            return Ok(false);
        }
        self.h_prev = self.h;
        self.h *= fac_h.clamp(0.2, 2.0);
        Ok(true)
    }

    /// The plate's event in the step: a step overshooting the clearance is cut to land on it
    /// (up to 12 times: `None`, to be retried, counted as rejected); a stuck plate whose contact
    /// force turns negative is released (time interpolated into `out.release_time_s`).
    fn event(
        &mut self,
        setup: &Setup,
        cand: &Candidate,
        t0: f64,
        out: &mut TransientResult,
    ) -> Option<Event> {
        let event = match (&setup.plate, self.mode) {
            (Some(pl), Mode::Free) if cand.level.x > pl.clearance_m * (1.0 + 1e-4) => {
                if self.event_refinements < 12 {
                    self.cut_to_contact(pl, cand);
                    out.rejected_steps += 1;
                    return None;
                }
                Event::Contact
            }
            (Some(pl), Mode::Free) if cand.level.x >= pl.clearance_m * (1.0 - 1e-4) => {
                Event::Contact
            }
            (Some(pl), Mode::Stuck) => self.release_check(pl, cand, t0, out),
            _ => Event::None,
        };
        self.event_refinements = 0;
        Some(event)
    }

    /// Shortens the step that overshot the clearance in proportion to the travel left.
    fn cut_to_contact(&mut self, pl: &Plate, cand: &Candidate) {
        let hist = &self.hist;
        let x0 = hist[0].x;
        self.event_refinements += 1;
        let frac = ((pl.clearance_m - x0) / (cand.level.x - x0)).clamp(0.05, 0.999);
        self.h = self.h_prev * frac;
        self.h_prev = hist.get(1).map_or(self.h, |l| hist[0].t - l.t).max(1e-300);
    }

    /// Release when the contact force F - k clearance turns negative (time by linear
    /// interpolation from the last stuck step).
    fn release_check(
        &mut self,
        pl: &Plate,
        cand: &Candidate,
        t0: f64,
        out: &mut TransientResult,
    ) -> Event {
        let fc = cand.force - pl.stiffness_n_per_m * pl.clearance_m;
        let mut event = Event::None;
        if fc < 0.0 {
            event = Event::Release;
            let tr = match self.prev_contact_force {
                Some(f0) if f0 > 0.0 => t0 + self.h_prev * f0 / (f0 - fc),
                _ => cand.level.t,
            };
            out.release_time_s.get_or_insert(tr);
        }
        self.prev_contact_force = Some(fc);
        event
    }

    /// Applies the event to the accepted level: at contact (perfectly plastic) the plate stops
    /// on the clearance and sticks while the force exceeds k clearance; a release frees it.
    /// Returns whether the history restarts.
    fn apply_event(
        &mut self,
        event: Event,
        setup: &Setup,
        force: f64,
        lvl: &mut Level,
        out: &mut TransientResult,
        book: &mut EnergyBook,
    ) -> bool {
        match event {
            Event::Contact => {
                let pl = setup.plate.as_ref().expect("contact only with a plate");
                out.operating_time_s.get_or_insert(lvl.t);
                out.impact_velocity_m_per_s.get_or_insert(lvl.v);
                lvl.x = pl.clearance_m;
                lvl.v = 0.0;
                book.prev_power[3] = 0.0;
                self.mode = if force - pl.stiffness_n_per_m * pl.clearance_m > 0.0 {
                    self.prev_contact_force = Some(force - pl.stiffness_n_per_m * pl.clearance_m);
                    Mode::Stuck
                } else {
                    Mode::Free
                };
                true
            }
            Event::Release => {
                self.mode = Mode::Free;
                true
            }
            Event::None => false,
        }
    }

    /// Updates the local-error scales with an accepted level.
    fn track_scales(&mut self, lvl: &Level) {
        self.max_a = self
            .max_a
            .max(lvl.a.iter().fold(0.0f64, |m, x| m.max(x.abs())));
        self.max_l = self.max_l.max(lvl.lambda.abs());
    }

    /// Puts the accepted level into the history (emptied on a restart, which also sets the
    /// next step back to dt0) and bounds the next step (dt_max; BDF2 zero-stability).
    fn advance(&mut self, setup: &Setup, lvl: Level, restart: bool) {
        if restart {
            self.hist.clear();
            if setup.adaptive {
                self.h = setup.dt0.min(setup.t_end - lvl.t).max(setup.t_tol);
            }
            self.h_prev = self.h;
        }
        self.hist.insert(0, lvl);
        self.hist.truncate(3);
        if setup.adaptive {
            self.h = self.h.min(setup.dt_max);
            if self.hist.len() >= 2 {
                // BDF2 zero-stability: step ratio at most 2
                self.h = self.h.min(2.0 * self.h_prev);
            }
        }
    }
}

/// The running energy integrals and the last step's powers.
struct EnergyBook {
    account: EnergyAccount,
    /// Supply, copper, eddy and mechanical power of the last accepted step, W.
    prev_power: [f64; 4],
    /// Eddy-loss energy per region, J.
    region: Vec<f64>,
    /// Eddy loss per region of the last accepted step, W.
    prev_region: Vec<f64>,
}

/// The drive value and the total eddy loss of an accepted step (for the record).
struct StepPowers {
    /// Supply voltage (voltage drive) or coil voltage d lambda/dt (current drive), V.
    volt: f64,
    /// Total eddy loss, W.
    eddy_total: f64,
}

impl EnergyBook {
    fn new(n_regions: usize) -> Self {
        EnergyBook {
            account: EnergyAccount::default(),
            prev_power: [0.0; 4],
            region: vec![0.0; n_regions],
            prev_region: vec![0.0; n_regions],
        }
    }

    /// Adds the accepted step's powers to the integrals (BE steps: the right-point rule, the
    /// scheme's own discrete energy identity, exact across a restart; BDF2 steps: trapezoid).
    fn accumulate(
        &mut self,
        p: &TransientProblem,
        cand: &Candidate,
        t0: f64,
        order: usize,
        mode: Mode,
    ) -> StepPowers {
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
        StepPowers { volt, eddy_total }
    }

    /// The closed account with its balance residual, and the eddy-loss energy per region.
    fn close(self) -> (EnergyAccount, Vec<f64>) {
        let mut e = self.account;
        e.residual = if e.supplied_j != 0.0 {
            (e.supplied_j
                - e.copper_loss_j
                - e.eddy_loss_j
                - e.field_energy_j
                - e.mechanical_work_j)
                / e.supplied_j
        } else {
            0.0
        };
        (e, self.region)
    }
}

/// The record with its t = 0 entry (everything at rest).
fn start_record(setup: &Setup) -> TransientResult {
    let p = setup.p;
    TransientResult {
        t_s: vec![0.0],
        current_a: vec![0.0],
        flux_linkage_wb: vec![0.0],
        force_n: vec![0.0],
        gap_um: vec![setup.g_start * 1e6],
        eddy_loss_w: vec![0.0],
        voltage_v: vec![p.excitation.waveform().value(0.0)],
        field_energy_j: vec![0.0],
        eddy_loss_by_region: p
            .engine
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
        scheme: setup.s.scheme,
        accepted_steps: 0,
        rejected_steps: 0,
        newton_iterations: 0,
        field_solves: 0,
        factorizations: 0,
        probe_a: vec![p.probe_nodes.iter().map(|_| 0.0).collect()],
        final_a: Vec::new(),
        snapshots: Vec::new(),
    }
}

/// Appends an accepted step to the record.
fn record_step(out: &mut TransientResult, setup: &Setup, cand: &Candidate, pw: &StepPowers) {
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

/// The eddy-current fields a run keeps.
struct Snapshots {
    /// Requested times in (0, t_end], sorted and distinct, s: the step control lands on them.
    lands: Vec<f64>,
    /// Requested times not reached yet, s.
    pending: Vec<f64>,
    kept: Vec<Kept>,
    /// The field of the largest total eddy loss so far (when asked for).
    peak: Option<Kept>,
    peak_wanted: bool,
}

impl Snapshots {
    fn new(req: &SnapshotRequest, t_end: f64) -> Self {
        let mut lands: Vec<f64> = req
            .times_s
            .iter()
            .copied()
            .filter(|&t| t > 0.0 && t <= t_end)
            .collect();
        lands.sort_by(f64::total_cmp);
        lands.dedup();
        Snapshots {
            pending: lands.clone(),
            lands,
            kept: Vec::new(),
            peak: None,
            peak_wanted: req.peak_eddy_loss,
        }
    }

    /// Keeps the accepted level's field for every requested time it reaches, and as the peak
    /// when its eddy loss is the largest so far.
    fn keep(&mut self, lvl: &Level, cell_j: Option<&Vec<f64>>, eddy_total: f64, t_tol: f64) {
        let Some(j) = cell_j else {
            return;
        };
        let keep = |requested: Option<f64>| Kept {
            t: lvl.t,
            requested,
            x: lvl.x,
            i: lvl.i,
            loss: eddy_total,
            a: lvl.a.clone(),
            j: j.clone(),
        };
        while self.pending.first().is_some_and(|&t| lvl.t >= t - t_tol) {
            let t = self.pending.remove(0);
            self.kept.push(keep(Some(t)));
        }
        if self.peak_wanted && self.peak.as_ref().is_none_or(|k| eddy_total > k.loss) {
            self.peak = Some(keep(None));
        }
    }

    /// The kept fields (requested times first, in order, then the peak), each with its mesh.
    fn finish(self, setup: &Setup) -> Result<Vec<CurrentSnapshot>, FemError> {
        let p = setup.p;
        let mut out = Vec::new();
        for k in self.kept.into_iter().chain(self.peak) {
            let mesh = p.mesh_at(setup.mesh_travel(k.x))?;
            let cell_sigma = mesh
                .cell_region
                .iter()
                .map(|&r| p.sigma_s_per_m[r])
                .collect();
            out.push(CurrentSnapshot {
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
}

/// Runs the transient from rest (A = 0, i = 0, plate at rest) to `settings.t_end_s`.
pub fn run(p: &TransientProblem, s: &TransientSettings) -> Result<TransientResult, FemError> {
    check_problem(p, s)?;
    let setup = Setup::new(p, s);
    let mut solvers = Solvers {
        fixed_state: None,
        moving_state: None,
        linear: p.engine.linear_solver(),
        reuse: FactorReuse {
            enabled: s.reuse_factorization,
            ..Default::default()
        },
    };
    let mut out = start_record(&setup);
    let mut snaps = Snapshots::new(&p.snapshots, setup.t_end);
    let mut clock = Clock::new(&setup, p.engine.topo.n_nodes);
    let mut book = EnergyBook::new(setup.n_regions);
    while clock.hist[0].t < setup.t_end - setup.t_tol {
        clock.count_attempt(&setup)?;
        let plan = clock.plan(&setup, &snaps.lands);
        let mut cand = step(&setup, &mut solvers, &clock, &plan)?;
        if !clock.control(&setup, &cand, plan.order, &mut out.rejected_steps)? {
            continue;
        }
        let Some(event) = clock.event(&setup, &cand, plan.t0, &mut out) else {
            continue;
        };
        let powers = book.accumulate(p, &cand, plan.t0, plan.order, clock.mode);
        let force = cand.force;
        let restart_event =
            clock.apply_event(event, &setup, force, &mut cand.level, &mut out, &mut book);
        let restart = restart_event || (plan.hit_bp && setup.adaptive);
        clock.track_scales(&cand.level);
        record_step(&mut out, &setup, &cand, &powers);
        snaps.keep(
            &cand.level,
            cand.cell_j.as_ref(),
            powers.eddy_total,
            setup.t_tol,
        );
        clock.advance(&setup, cand.level, restart);
    }
    let (energy, region_energy) = book.close();
    for (l, e) in out.eddy_loss_by_region.iter_mut().zip(&region_energy) {
        l.energy_j = *e;
    }
    out.energy = energy;
    out.energy_residual = energy.residual;
    out.factorizations = solvers.reuse.factorizations;
    out.final_a = clock.hist[0].a.clone();
    out.snapshots = snaps.finish(&setup)?;
    Ok(out)
}

/// The BDF history terms of one step, a1 y_n + a2 y_{n-1}: of the field (per dof), the flux
/// linkage (Wb), the travel (m) and the velocity (m/s).
struct StepHistory {
    a: Vec<f64>,
    lambda: f64,
    x: f64,
    v: f64,
}

fn step_history(eng: &Engine, hist: &[Level], coef: [f64; 3], order: usize) -> StepHistory {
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
fn extrapolated_field(hist: &[Level], t1: f64) -> Vec<f64> {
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
fn predicted_travel(setup: &Setup, clock: &Clock, plan: &StepPlan, terms: &StepHistory) -> f64 {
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
fn step_drive(excitation: &Excitation, t1: f64) -> StepDrive {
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
struct Coupling {
    guess: Vec<f64>,
    /// Travel at the step's end, m.
    x1: f64,
    newton: usize,
}

/// Solves one step (with the motion coupling iteration), without accepting it.
fn step(
    setup: &Setup,
    solvers: &mut Solvers,
    clock: &Clock,
    plan: &StepPlan,
) -> Result<Candidate, FemError> {
    let hist = &clock.hist;
    let terms = step_history(setup.p.engine, hist, plan.coef, plan.order);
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
fn state_at<'s>(
    setup: &Setup,
    mode: Mode,
    mesh_x: f64,
    fixed: &'s mut Option<(f64, MeshState)>,
    moving: &'s mut Option<MeshState>,
) -> Result<&'s MeshState, FemError> {
    let p = setup.p;
    if mode == Mode::Free {
        let mesh = p.mesh_at(mesh_x)?;
        *moving = Some(mesh_state(
            p.engine,
            &mesh,
            &p.sigma_s_per_m,
            &p.region_motion,
        )?);
        return Ok(moving.as_ref().expect("just set"));
    }
    let stale = fixed.as_ref().is_none_or(|(x, _)| *x != mesh_x);
    if stale {
        let mesh = p.mesh_at(mesh_x)?;
        *fixed = Some((
            mesh_x,
            mesh_state(p.engine, &mesh, &p.sigma_s_per_m, &p.region_motion)?,
        ));
    }
    Ok(&fixed.as_ref().expect("just set").1)
}

/// The plate's travel and velocity at the step's end from the force: the BDF-discrete
/// m x'' + c x' + k x = F for a free plate, the clearance for a stuck one.
fn plate_update(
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
fn coupling_iteration(
    setup: &Setup,
    solvers: &mut Solvers,
    mode: Mode,
    plan: &StepPlan,
    terms: &StepHistory,
    drive: StepDrive,
    it: &mut Coupling,
) -> Result<Option<Candidate>, FemError> {
    let (p, eng, coef) = (setup.p, setup.p.engine, plan.coef);
    let mesh_x = setup.mesh_travel(it.x1);
    let state = state_at(
        setup,
        mode,
        mesh_x,
        &mut solvers.fixed_state,
        &mut solvers.moving_state,
    )?;
    // dg/dt of this iterate (the gap closes as the travel grows)
    let dgdt = match (mode, setup.plate) {
        (Mode::Free, Some(_)) => -(coef[0] * it.x1 + terms.x),
        _ => 0.0,
    };
    let sd = StepData {
        eng,
        prep: &state.prep,
        mass: &state.mass,
        a0: coef[0],
        hist_a: &terms.a,
        hist_l: terms.lambda,
        i_scale: setup.i_scale,
        conv: (dgdt != 0.0).then_some(Convection {
            cell_factor: &state.cell_factor,
            node_factor: &state.node_factor,
            dgdt,
            cell_sigma: &state.cell_sigma,
        }),
        conducts: state.conducts,
    };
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
        eng.forces(&state.prep, &a).0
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::transient::Waveform;

    #[test]
    fn a_step_control_with_dt_max_below_dt0_is_refused_carrying_that_control() {
        let c = StepControl::Adaptive {
            rtol: 1e-4,
            dt0_s: 1e-3,
            dt_max_s: 1e-4,
        };
        match check_step_control(c) {
            Err(FemError::StepControl { control }) => assert_eq!(control, c),
            other => panic!("{other:?}"),
        }
        assert!(check_step_control(StepControl::Fixed { dt_s: 1e-6 }).is_ok());
        assert!(check_step_control(StepControl::Fixed { dt_s: f64::NAN }).is_err());
    }

    #[test]
    fn a_waveform_number_out_of_range_names_the_quantity_the_value_and_the_range() {
        let w = Waveform::Pwm {
            high: 1.0,
            low: 0.0,
            frequency_hz: 1e3,
            duty: 1.5,
        };
        let e = w.validate().unwrap_err();
        assert!(
            matches!(
                e,
                FemError::OutOfRange {
                    value,
                    requirement: Requirement::UnitInterval,
                    ..
                } if value == 1.5
            ),
            "{e:?}"
        );
        assert_eq!(
            e.to_string(),
            "drive waveform pwm.duty 1.5 must be in [0, 1]"
        );
        let t = Waveform::Table {
            t_s: vec![0.0, 2e-3, 1e-3],
            values: vec![0.0, 1.0, 1.0],
        };
        let e = t.validate().unwrap_err();
        assert!(
            matches!(
                e,
                FemError::OutOfRange { value, requirement: Requirement::Above(prev), .. }
                    if value == 1e-3 && prev == 2e-3
            ),
            "{e:?}"
        );
        assert!(e.to_string().contains("table row 3 time 0.001 s"), "{e}");
    }
}
