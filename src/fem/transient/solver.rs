//! The time loop: what a run derives once from its problem and mesh ([`Setup`]) and the loop
//! of plan, step, control, events, record ([`run`]), in epochs of one mesh each when the mesh
//! is error-controlled ([`run_controlled`], method in [`super::adapt`]). The parts:
//! [`super::step`] (one step), [`super::clock`] (step-size control and events),
//! [`super::energy`], [`super::record`], [`super::snapshots`].

use super::adapt::{check_times, prolongated, refined, OwnedMotion, SpaceCheck, SpaceControl};
use super::adapt::{SpaceReport, MAX_REFINEMENTS_PER_CHECK, SPACE_SHARE};
use super::clock::Clock;
use super::energy::EnergyBook;
use super::estimate::Scales;
use super::field::FactorReuse;
use super::plate::Plate;
use super::problem::{check_problem, MeshMotion, TransientProblem};
use super::record::{record_step, start_record, TransientResult};
use super::settings::{StepControl, TransientSettings};
use super::snapshots::Snapshots;
use super::step::{estimate_candidate, step, Solvers};
use crate::fem::engine::Engine;
use crate::fem::FemError;
use crate::mesh::Mesh;

/// What a run derives once from its problem and settings.
pub(super) struct Setup<'r, 'a> {
    pub(super) p: &'r TransientProblem<'a>,
    pub(super) s: &'r TransientSettings,
    /// The engine of the mesh in use (the problem's, or one of a refinement of it).
    pub(super) eng: &'r Engine,
    /// The mesh in use over time.
    pub(super) motion: MeshMotion<'r>,
    /// End time, s.
    pub(super) t_end: f64,
    /// Tolerance of the time comparisons (landings, the end), s.
    pub(super) t_tol: f64,
    /// Current scale of the local-error and residual references, A.
    pub(super) i_scale: f64,
    /// Times at which the drive jumps (the history restarts there), s.
    pub(super) breakpoints: Vec<f64>,
    /// The moving plate (`None`: the mesh is fixed).
    pub(super) plate: Option<Plate>,
    /// Gap at zero travel, m.
    pub(super) g_start: f64,
    pub(super) n_regions: usize,
    /// Every magnetic law is linear (Newton skips its update test).
    pub(super) linear: bool,
    pub(super) adaptive: bool,
    /// First step and restart step, s (the step of a fixed control).
    pub(super) dt0: f64,
    /// Local-error tolerance (infinite for fixed steps).
    pub(super) rtol: f64,
    /// Largest step, s.
    pub(super) dt_max: f64,
}

impl<'r, 'a> Setup<'r, 'a> {
    pub(super) fn new(
        p: &'r TransientProblem<'a>,
        s: &'r TransientSettings,
        eng: &'r Engine,
        motion: MeshMotion<'r>,
    ) -> Self {
        let t_end = s.t_end_s;
        let i_scale = {
            let v = p.excitation.current_scale(t_end);
            if v > 0.0 {
                v
            } else {
                1.0
            }
        };
        let (plate, g_start) = match &motion {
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
            eng,
            motion,
            t_end,
            t_tol: 1e-12 * t_end,
            i_scale,
            breakpoints: p.excitation.waveform().breakpoints(t_end),
            plate,
            g_start,
            n_regions: eng.region_names().len(),
            linear: eng.is_linear(),
            adaptive: matches!(s.control, StepControl::Adaptive { .. }),
            dt0,
            rtol,
            dt_max,
        }
    }

    /// The travel at which the mesh is built: `x` within [0, clearance] (0 without a plate).
    pub(super) fn mesh_travel(&self, x: f64) -> f64 {
        match &self.plate {
            Some(pl) => x.clamp(0.0, pl.clearance_m),
            None => 0.0,
        }
    }
}

/// Runs the transient from rest (A = 0, i = 0, plate at rest) to `settings.t_end_s` on the
/// problem's mesh.
pub fn run(p: &TransientProblem, s: &TransientSettings) -> Result<TransientResult, FemError> {
    run_controlled(p, s, None)
}

/// The error control of a run's mesh: the settings, and how to set up the engine on a refined
/// mesh (numbering, model and symbolic factorization of its topology).
pub struct Controlled<'c> {
    /// Tolerance and node budget.
    pub control: SpaceControl,
    /// The engine on a refinement of the problem's mesh (the morph's base for a moving plate).
    pub engine_for: &'c dyn Fn(&Mesh) -> Result<Engine, FemError>,
}

/// Everything the time loop carries from step to step, saved at each passed check.
#[derive(Clone)]
struct Progress {
    clock: Clock,
    book: EnergyBook,
    out: TransientResult,
    snaps: Snapshots,
    /// Index of the next check time.
    next_check: usize,
    /// Per accepted step: the relative spatial error estimates of the check covering it
    /// (filled when that check passes).
    bounds: Vec<[f64; 3]>,
}

/// How an epoch (the loop on one mesh) ends.
enum Epoch {
    /// The end time is reached; the numeric factorizations it made.
    Done(usize),
    /// A check failed: refine the marked cells and go on from the last passed check.
    Refine {
        marked: Vec<bool>,
        factorizations: usize,
    },
}

/// [`run`] with the mesh error-controlled when `space` is given (see [`super::adapt`]): the
/// record then holds the steps of the final pass (every step computed on a mesh that passed
/// its check) and `space` what the control did.
pub fn run_controlled(
    p: &TransientProblem,
    s: &TransientSettings,
    space: Option<&Controlled>,
) -> Result<TransientResult, FemError> {
    check_problem(p, s)?;
    if space.is_some() && !p.probe_nodes.is_empty() {
        return Err(FemError::Mesh(
            "probe nodes index the start mesh: they cannot be recorded on an error-controlled \
             (refined) mesh"
                .into(),
        ));
    }
    let checks = space.map_or_else(Vec::new, |_| check_times(s.t_end_s));
    let mut owned: Option<(Engine, OwnedMotion)> = None;
    let start = Setup::new(p, s, p.engine, p.mesh);
    let mut progress = Progress {
        clock: Clock::new(&start, p.engine.topo.n_nodes),
        book: EnergyBook::new(start.n_regions),
        out: start_record(&start),
        snaps: Snapshots::new(&p.snapshots, start.t_end),
        next_check: 0,
        bounds: Vec::new(),
    };
    let mut saved = progress.clone();
    let mut report = space.map(|c| SpaceReport {
        tolerance: c.control.tolerance,
        checks: Vec::new(),
        start_nodes: p.engine.topo.n_nodes,
        final_nodes: p.engine.topo.n_nodes,
        final_unknowns: p.engine.topo.n_dof,
        refinements: 0,
        recomputed_steps: 0,
        step_bound_rel: Vec::new(),
    });
    let (mut factorizations, mut discarded) = (0, [0usize; 3]);
    // refinements made at the check that failed last (its index)
    let (mut failed_check, mut failures_here) = (usize::MAX, 0);
    loop {
        let (eng, motion) = match &owned {
            Some((e, m)) => (e, m.motion()),
            None => (p.engine, p.mesh),
        };
        let setup = Setup::new(p, s, eng, motion);
        let lands = landing_times(&progress.snaps.lands, &checks);
        let outcome = epoch(
            &setup,
            &mut progress,
            &mut saved,
            &lands,
            &checks,
            space,
            report.as_mut(),
        )?;
        match outcome {
            Epoch::Done(f) => {
                factorizations += f;
                let (mut out, bounds) = finish(progress, &setup, factorizations, discarded);
                if let Some(mut r) = report {
                    r.final_nodes = eng.topo.n_nodes;
                    r.final_unknowns = eng.topo.n_dof;
                    r.step_bound_rel = bounds;
                    out.space = Some(r);
                }
                return Ok(out);
            }
            Epoch::Refine {
                marked,
                factorizations: f,
            } => {
                factorizations += f;
                let (control, r) = match (space, report.as_mut()) {
                    (Some(c), Some(r)) => (c, r),
                    _ => unreachable!("only a controlled run refines"),
                };
                failures_here = if progress.next_check == failed_check {
                    failures_here + 1
                } else {
                    1
                };
                failed_check = progress.next_check;
                for (d, (a, b)) in discarded.iter_mut().zip([
                    (progress.out.newton_iterations, saved.out.newton_iterations),
                    (progress.out.field_solves, saved.out.field_solves),
                    (progress.out.rejected_steps, saved.out.rejected_steps),
                ]) {
                    *d += a - b;
                }
                r.recomputed_steps += progress.out.accepted_steps - saved.out.accepted_steps;
                r.refinements += 1;
                let new_motion = refined(&motion, &marked);
                let new_base = new_motion.motion().base().clone();
                check_budget(&control.control, &new_base, failures_here, r)?;
                let new_eng = (control.engine_for)(&new_base)?;
                for l in &mut saved.clock.hist {
                    l.a = prolongated(motion.base(), &l.a, &new_base)?;
                }
                progress = saved.clone();
                owned = Some((new_eng, new_motion));
            }
        }
    }
}

/// Refuses a refinement past the node budget or the refinements allowed at one check.
fn check_budget(
    c: &SpaceControl,
    mesh: &Mesh,
    failures_here: usize,
    r: &SpaceReport,
) -> Result<(), FemError> {
    let last = r.checks.last();
    if mesh.points.len() > c.max_nodes || failures_here > MAX_REFINEMENTS_PER_CHECK {
        return Err(FemError::TransientTolerance {
            tolerance: c.tolerance,
            t_s: last.map_or(0.0, |k| k.t_s),
            nodes: mesh.points.len(),
            worst_rel: last.map_or(0.0, |k| {
                k.current_rel.max(k.flux_linkage_rel).max(k.force_rel)
            }),
            refinements: failures_here,
        });
    }
    Ok(())
}

/// The times the step control lands on: the snapshot times and the check times, sorted.
fn landing_times(snapshots: &[f64], checks: &[f64]) -> Vec<f64> {
    let mut v: Vec<f64> = snapshots.iter().chain(checks).copied().collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// The closed record (energy accounts, counters with the work of recomputed intervals, final
/// field, snapshots) and the per-step spatial estimates.
fn finish(
    progress: Progress,
    setup: &Setup,
    factorizations: usize,
    discarded: [usize; 3],
) -> (TransientResult, Vec<[f64; 3]>) {
    let Progress {
        clock,
        book,
        mut out,
        snaps,
        bounds,
        ..
    } = progress;
    let (energy, region_energy) = book.close();
    for (l, e) in out.eddy_loss_by_region.iter_mut().zip(&region_energy) {
        l.energy_j = *e;
    }
    out.energy = energy;
    out.energy_residual = energy.residual;
    out.factorizations = factorizations;
    out.newton_iterations += discarded[0];
    out.field_solves += discarded[1];
    out.rejected_steps += discarded[2];
    out.final_a = clock.hist[0].a.clone();
    out.snapshots = snaps.finish(setup);
    (out, bounds)
}

/// The time loop on one mesh, from `progress` to the end time or to a failed check; each
/// passed check is saved into `saved`.
fn epoch(
    setup: &Setup,
    progress: &mut Progress,
    saved: &mut Progress,
    lands: &[f64],
    checks: &[f64],
    space: Option<&Controlled>,
    mut report: Option<&mut SpaceReport>,
) -> Result<Epoch, FemError> {
    let mut solvers = Solvers {
        fixed_state: None,
        moving_state: None,
        linear: setup.eng.linear_solver(),
        reuse: FactorReuse {
            enabled: setup.s.reuse_factorization,
            ..Default::default()
        },
    };
    let Progress {
        clock,
        book,
        out,
        snaps,
        next_check,
        bounds,
    } = progress;
    while clock.hist[0].t < setup.t_end - setup.t_tol {
        clock.count_attempt(setup)?;
        let plan = clock.plan(setup, lands);
        let mut cand = step(setup, &mut solvers, clock, &plan)?;
        if !clock.control(setup, &cand, plan.order, &mut out.rejected_steps)? {
            continue;
        }
        let Some(event) = clock.event(setup, &cand, plan.t0, out) else {
            continue;
        };
        let check = checks
            .get(*next_check)
            .is_some_and(|&t| (cand.level.t - t).abs() <= setup.t_tol);
        if let (true, Some(c), Some(r)) = (check, space, report.as_deref_mut()) {
            let scales = scales_with(out, &cand.level);
            let e = estimate_candidate(setup, &mut solvers, clock.mode, &plan, &cand, scales);
            let passed = e.worst() <= SPACE_SHARE * c.control.tolerance;
            r.checks.push(SpaceCheck {
                t_s: cand.level.t,
                nodes: setup.eng.topo.n_nodes,
                current_rel: e.current_rel,
                flux_linkage_rel: e.flux_rel,
                force_rel: e.force_rel,
                passed,
            });
            if !passed {
                let mut marked = vec![false; e.cell.len()];
                crate::fem::api::doerfler_mark(
                    &e.cell,
                    crate::fem::api::DOERFLER_THETA,
                    &mut marked,
                );
                return Ok(Epoch::Refine {
                    marked,
                    factorizations: solvers.reuse.factorizations,
                });
            }
            bounds.resize(
                out.accepted_steps + 1,
                [e.current_rel, e.flux_rel, e.force_rel],
            );
        }
        let powers = book.accumulate(setup.p, &cand, plan.t0, plan.order, clock.mode);
        let force = cand.force;
        let restart_event = clock.apply_event(event, setup, force, &mut cand.level, out, book);
        let restart = restart_event || (plan.hit_bp && setup.adaptive);
        clock.track_scales(&cand.level);
        record_step(out, setup, &cand, &powers);
        snaps.keep(setup, &cand.level, cand.cell_j.as_ref(), powers.eddy_total)?;
        clock.advance(setup, cand.level, restart);
        if check {
            *next_check += 1;
            *saved = Progress {
                clock: clock.clone(),
                book: book.clone(),
                out: out.clone(),
                snaps: snaps.clone(),
                next_check: *next_check,
                bounds: bounds.clone(),
            };
        }
    }
    Ok(Epoch::Done(solvers.reuse.factorizations))
}

/// The largest magnitudes of current, flux linkage and force so far, the candidate's included.
fn scales_with(out: &TransientResult, lvl: &super::step::Level) -> Scales {
    let max = |v: &[f64], x: f64| v.iter().fold(x.abs(), |m, y| m.max(y.abs()));
    Scales {
        current_a: max(&out.current_a, lvl.i),
        flux_wb: max(&out.flux_linkage_wb, lvl.lambda),
        force_n: max(&out.force_n, lvl.f),
    }
}
