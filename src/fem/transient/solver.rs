//! The time loop: what a run derives once from its problem and mesh ([`Setup`]) and the loop
//! of plan, step, control, events, record ([`run`]), in epochs of one mesh each when the mesh
//! is error-controlled ([`run_controlled`], method in [`super::adapt`]). The parts:
//! [`super::step`] (one step), [`super::clock`] (step-size control and events),
//! [`super::energy`], [`super::record`], [`super::snapshots`].

use super::adapt::Scales;
use super::adapt::{check_times, prolongated, refined, OwnedMotion, SpaceCheck, SpaceControl};
use super::adapt::{SpaceReport, AHEAD_AIM, AHEAD_SHARE, MAX_REFINEMENTS_PER_CHECK, SPACE_SHARE};
use super::clock::Clock;
use super::energy::EnergyBook;
use super::estimate::{CoarseStep, FineCheck, SpaceEstimate};
use super::field::FactorReuse;
use super::problem::Setup;
use super::problem::{check_problem, MeshMotion, TransientProblem};
use super::record::{start_record, TransientResult};
use super::settings::{StepControl, TransientSettings};
use super::snapshots::Snapshots;
use super::step::record_step;
use super::step::{gap_rate, step, step_drive, step_history, Solvers};
use crate::fem::engine::Engine;
use crate::fem::FemError;
use crate::mesh::Mesh;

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
    /// Per accepted step: the spatial bounds (A, Wb, N) of the check covering it (filled
    /// when that check passes).
    bounds: Vec<[f64; 3]>,
}

/// How an epoch (the loop on one mesh) ends.
enum Epoch {
    /// The end time is reached; the numeric factorizations it made.
    Done(usize),
    /// A check failed: refine the marked cells and go on from the last passed check.
    Refine {
        marked: Vec<bool>,
        how: super::adapt::Refinement,
        factorizations: usize,
    },
}

/// [`run`] with the mesh error-controlled when `space` is given (see [`super::adapt`]; the
/// adaptive steps' rtol then at most [`super::adapt::time_rtol`] of its tolerance): the
/// record then holds the steps of the final pass (every step computed on a mesh that passed
/// its check) and `space` what the control did.
pub fn run_controlled(
    p: &TransientProblem,
    s: &TransientSettings,
    space: Option<&Controlled>,
) -> Result<TransientResult, FemError> {
    let full = match space {
        Some(_) => controlled_start(p, s)?,
        None => Scales::default(),
    };
    // a controlled run's steps take at most the time share of its tolerance
    let s = &super::adapt::with_time_share(*s, space.map(|c| c.control.tolerance));
    check_problem(p, s)?;
    let checks = space.map_or_else(Vec::new, |_| check_times(s.t_end_s));
    let mut owned: Option<(Engine, OwnedMotion)> = None;
    let mut progress = start_progress(&Setup::new(p, s, p.engine, p.mesh));
    let mut saved = progress.clone();
    let mut report = space.map(|c| SpaceReport {
        tolerance: c.control.tolerance,
        scales: full,
        checks: Vec::new(),
        start_nodes: p.engine.topo.n_nodes,
        final_nodes: p.engine.topo.n_nodes,
        final_unknowns: p.engine.topo.n_dof,
        refinements: 0,
        recomputed_steps: 0,
        step_bound: Vec::new(),
    });
    let mut work = Work::default();
    loop {
        let (eng, motion) = match &owned {
            Some((e, m)) => (e, m.motion()),
            None => (p.engine, p.mesh),
        };
        let setup = Setup::new(p, s, eng, motion);
        let lands = landing_times(&progress.snaps.lands, &checks);
        let passes = Passes {
            checks: &checks,
            full,
            order: motion.base().order,
            space,
            report: report.as_mut(),
        };
        match epoch(&setup, &mut progress, &mut saved, &lands, passes)? {
            Epoch::Done(f) => {
                work.factorizations += f;
                let (mut out, bounds) = finish(progress, &setup, &work);
                if let Some(mut r) = report {
                    r.final_nodes = eng.topo.n_nodes;
                    r.final_unknowns = eng.topo.n_dof;
                    r.step_bound = bounds;
                    out.space = Some(r);
                }
                return Ok(out);
            }
            Epoch::Refine {
                marked,
                how,
                factorizations,
            } => {
                let (Some(control), Some(r)) = (space, report.as_mut()) else {
                    unreachable!("only a controlled run refines");
                };
                work.factorizations += factorizations;
                work.rolled_back(&progress, &saved, r);
                let new_motion = refined(&motion, &marked, how);
                let new_base = new_motion.base();
                check_budget(&control.control, new_base, work.failures_here, r)?;
                let new_eng = (control.engine_for)(new_base)?;
                saved
                    .clock
                    .refine_history(|a| prolongated(motion.base(), a, new_base))?;
                progress = saved.clone();
                owned = Some((new_eng, new_motion));
            }
        }
    }
}

/// What a controlled run needs before its first epoch: no probe nodes (they index the start
/// mesh), and its full scales ([`record_scales`]) from the run on the start mesh to the end at
/// the asked steps (`s`, before the time share), landing where the run lands but keeping no
/// snapshot field.
fn controlled_start(p: &TransientProblem, s: &TransientSettings) -> Result<Scales, FemError> {
    if !p.probe_nodes.is_empty() {
        return Err(FemError::Mesh(
            "probe nodes index the start mesh: they cannot be recorded on an error-controlled \
             (refined) mesh"
                .into(),
        ));
    }
    let snaps = &p.snapshots;
    let pilot = TransientProblem {
        sigma_s_per_m: p.sigma_s_per_m.clone(),
        excitation: p.excitation.clone(),
        region_motion: p.region_motion.clone(),
        probe_nodes: Vec::new(),
        snapshots: super::problem::SnapshotRequest {
            times_s: Vec::new(),
            peak_eddy_loss: false,
            land_only_s: snaps
                .times_s
                .iter()
                .chain(&snaps.land_only_s)
                .copied()
                .collect(),
        },
        ..*p
    };
    Ok(record_scales(&run_controlled(&pilot, s, None)?))
}

/// The state at t = 0 (everything at rest) on the problem's mesh.
fn start_progress(start: &Setup) -> Progress {
    Progress {
        clock: Clock::new(start, start.eng.topo.n_nodes),
        book: EnergyBook::new(start.n_regions),
        out: start_record(start),
        snaps: Snapshots::new(&start.p.snapshots, start.t_end),
        next_check: 0,
        bounds: Vec::new(),
    }
}

/// The work of a run across its epochs: factorizations, and the Newton iterations, field
/// solves and rejected steps of the intervals computed again after a refinement.
#[derive(Default)]
struct Work {
    factorizations: usize,
    discarded: [usize; 3],
    /// Index of the check that failed last, and the refinements made at it.
    failed_check: Option<usize>,
    failures_here: usize,
}

impl Work {
    /// Books the interval from `saved` to `progress` as computed again.
    fn rolled_back(&mut self, progress: &Progress, saved: &Progress, r: &mut SpaceReport) {
        let k = progress.next_check;
        self.failures_here = if self.failed_check == Some(k) {
            self.failures_here + 1
        } else {
            1
        };
        self.failed_check = Some(k);
        let (a, b) = (&progress.out, &saved.out);
        for (d, n) in self.discarded.iter_mut().zip([
            a.newton_iterations - b.newton_iterations,
            a.field_solves - b.field_solves,
            a.rejected_steps - b.rejected_steps,
        ]) {
            *d += n;
        }
        r.recomputed_steps += a.accepted_steps - b.accepted_steps;
        r.refinements += 1;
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
fn finish(progress: Progress, setup: &Setup, work: &Work) -> (TransientResult, Vec<[f64; 3]>) {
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
    out.factorizations = work.factorizations;
    out.newton_iterations += work.discarded[0];
    out.field_solves += work.discarded[1];
    out.rejected_steps += work.discarded[2];
    out.final_a = clock.hist[0].a.clone();
    out.snapshots = snaps.finish(setup);
    (out, bounds)
}

/// The checks of an epoch: their times, the control, and where to record them.
struct Passes<'a, 'c> {
    checks: &'a [f64],
    /// The run's full scales (see [`record_scales`]).
    full: Scales,
    /// Element order of the mesh (the marking depends on it).
    order: crate::mesh::Order,
    space: Option<&'a Controlled<'c>>,
    report: Option<&'a mut SpaceReport>,
}

/// The time loop on one mesh, from `progress` to the end time or to a failed check; each
/// passed check is saved into `saved`.
fn epoch(
    setup: &Setup,
    progress: &mut Progress,
    saved: &mut Progress,
    lands: &[f64],
    mut passes: Passes,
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
    let mut fine: Option<FineCheck> = None;
    let mut ahead = None;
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
        let check = passes
            .checks
            .get(*next_check)
            .is_some_and(|&t| (cand.level.t - t).abs() <= setup.t_tol);
        if check {
            let at = (&plan, &cand, &*out, *next_check);
            match passes.verdict(setup, &mut fine, clock, at, bounds)? {
                Verdict::Refine(m) => return Ok(refine_epoch(m, solvers.reuse.factorizations)),
                Verdict::Pass(a) => ahead = a,
            }
        }
        let powers = book.accumulate(setup.p, &cand, plan.t0, plan.order, clock.mode);
        let force = cand.force;
        let restart_event = clock.apply_event(event, setup, force, &mut cand.level, out, book);
        let restart = restart_event || (plan.hit_bp && setup.adaptive);
        clock.track_scales(&cand.level);
        record_step(out, setup, &cand, &powers, clock.travel_error);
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
            if let Some(m) = ahead.take() {
                return Ok(refine_epoch(m, solvers.reuse.factorizations));
            }
        }
    }
    Ok(Epoch::Done(solvers.reuse.factorizations))
}

impl Passes<'_, '_> {
    /// Records the check of the step at `t_s` on a mesh of `nodes` nodes with estimate `e`;
    /// the cells to refine and how when it fails (Doerfler marking of its indicator), else
    /// `None`.
    fn judge(&mut self, e: &SpaceEstimate, t_s: f64, nodes: usize) -> Option<Marked> {
        let (Some(c), Some(r)) = (self.space, self.report.as_deref_mut()) else {
            return None;
        };
        let passed = e.worst() <= SPACE_SHARE * c.control.tolerance;
        r.checks.push(SpaceCheck {
            t_s,
            nodes,
            current_rel: e.current_rel,
            flux_linkage_rel: e.flux_rel,
            force_rel: e.force_rel,
            passed,
        });
        (!passed).then(|| self.marked(e, SPACE_SHARE * c.control.tolerance))
    }

    /// The cells of `e`'s indicator to refine, and how, so that its estimate would reach
    /// `aim` (Doerfler marking with the share and refinement of [`super::adapt::marking`]).
    fn marked(&self, e: &SpaceEstimate, aim: f64) -> Marked {
        let mut marked = vec![false; e.cell.len()];
        let (theta, how) = super::adapt::marking(e.worst(), aim, self.order);
        super::adapt::doerfler_mark(&e.cell, theta, &mut marked);
        (marked, how)
    }
}

/// Cells to refine and how.
type Marked = (Vec<bool>, super::adapt::Refinement);

/// What a check decides: refine and compute the interval since the last passed check again,
/// or go on (refining ahead when given, [`Passes::ahead`]).
enum Verdict {
    Refine(Marked),
    Pass(Option<Marked>),
}

/// The end of an epoch that refines `marked`, after `factorizations` numeric factorizations.
fn refine_epoch((marked, how): Marked, factorizations: usize) -> Epoch {
    Epoch::Refine {
        marked,
        how,
        factorizations,
    }
}

impl Passes<'_, '_> {
    /// The check of the candidate `cand` of step `plan` (the record `out` so far, the check's
    /// index `k`): its two-level bound on the scales of [`scales_with`], judged
    /// ([`Passes::judge`]); when it passes, its bounds are those of the steps since the last
    /// check (`bounds`).
    fn verdict(
        &mut self,
        setup: &Setup,
        fine: &mut Option<FineCheck>,
        clock: &Clock,
        (plan, cand, out, k): (
            &super::clock::StepPlan,
            &super::state::Candidate,
            &TransientResult,
            usize,
        ),
        bounds: &mut Vec<[f64; 3]>,
    ) -> Result<Verdict, FemError> {
        let scales = scales_with(out, &cand.level, self.full);
        let control = self.space.expect("a check is controlled");
        let e = two_level(setup, (fine, control), clock, plan, cand, scales)?;
        if let Some(m) = self.judge(&e, cand.level.t, setup.eng.topo.n_nodes) {
            return Ok(Verdict::Refine(m));
        }
        bounds.resize(out.accepted_steps + 1, e.absolute);
        let last = k + 1 == self.checks.len();
        Ok(Verdict::Pass(if last { None } else { self.ahead(&e) }))
    }

    /// The refinement ahead of a passed check whose estimate `e` is above [`AHEAD_SHARE`] of
    /// its target: the cells to refine towards [`AHEAD_AIM`] of it (Doerfler marking), so
    /// that the next check, whose error the diffusing field has grown, passes without the
    /// interval since this one computed again.
    fn ahead(&self, e: &SpaceEstimate) -> Option<Marked> {
        let target = SPACE_SHARE * self.space?.control.tolerance;
        (e.worst() > AHEAD_SHARE * target).then(|| self.marked(e, AHEAD_AIM * target))
    }
}

/// The largest magnitudes of current, flux linkage and force so far, the candidate's
/// included, each at least its full scale `full`.
fn scales_with(out: &TransientResult, lvl: &super::state::Level, full: Scales) -> Scales {
    let at = Scales {
        current_a: lvl.i.abs(),
        flux_wb: lvl.lambda.abs(),
        force_n: lvl.f.abs(),
    };
    record_scales(out).max(at).max(full)
}

/// The largest magnitudes of current, flux linkage and force over the record `r`. Of the run
/// on the start mesh, they are the run's full scales (whose own error, about 1 % on the
/// bundled start meshes, is that of these scales, not of the bounds): a check judges each
/// output relative to the larger of these and its magnitude so far, so a step's tolerance is
/// on the run's scale (what an operating time or a peak force is read against), not on the
/// small values of the first microseconds, where a current step's field is a skin layer
/// whose relative accuracy nobody reads.
fn record_scales(r: &TransientResult) -> Scales {
    let max = |v: &[f64]| v.iter().fold(0.0f64, |m, y| m.max(y.abs()));
    Scales {
        current_a: max(&r.current_a),
        flux_wb: max(&r.flux_linkage_wb),
        force_n: max(&r.force_n),
    }
}

/// The two-level bound ([`super::estimate`]) of the candidate `cand` of step `plan`, on the
/// epoch's fine level (made by the control's engines at the epoch's first check).
fn two_level(
    setup: &Setup,
    (fine, control): (&mut Option<FineCheck>, &Controlled),
    clock: &Clock,
    plan: &super::clock::StepPlan,
    cand: &super::state::Candidate,
    scales: Scales,
) -> Result<SpaceEstimate, FemError> {
    let terms = step_history(setup.eng, &clock.hist, plan.coef, plan.order);
    let dgdt = gap_rate(setup, clock.mode, plan.coef[0], cand.level.x, &terms);
    let step = CoarseStep {
        a0: plan.coef[0],
        terms: &terms,
        drive: step_drive(&setup.p.excitation, plan.t1),
        dgdt,
        scales,
    };
    if fine.is_none() {
        *fine = Some(FineCheck::new(&setup.motion, control.engine_for)?);
    }
    let fine = fine.as_mut().expect("just set");
    fine.estimate(setup, setup.mesh_travel(cand.level.x), cand, &step)
}
