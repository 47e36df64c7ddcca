//! Newton-Raphson with a backtracking line search for the nonlinear magnetostatic problem.
//!
//! The discrete problem is the minimisation of the convex functional
//! Pi(A) = W(A) - f . A (W: stored magnetic energy per radian, f: source vector), whose
//! gradient is the residual R(A) = int nu B . curl(N_i) dV - f_i and whose Hessian is the exact
//! tangent K = int curl(N_i)^T (nu I + (nu_d - nu) b b^T) curl(N_j) dV.
//!
//! Step: K dA = -R; line search: halve alpha until either Pi decreases by the Armijo amount
//! (1e-4 alpha R . dA) or the residual norm decreases by the factor (1 - 1e-4 alpha).
//!
//! Convergence (defaults in [`NewtonSettings::default`]): relative residual
//! |R| / |f| <= `residual_tol` (1e-9) and relative update |alpha dA| / |A| <= `update_tol`
//! (1e-6). The update criterion is waived when every material is linear (the first Newton step is
//! then the exact solve, and its residual is checked). With a target (`error_tol`, set from
//! `mesh.target_error`) and a goal functional from the engine, Newton also stops when the force
//! and flux linkage of the chord correction K_prev^-1 (-R) (one triangular solve) are at most
//! `error_tol` relative: the measured remaining error is then within 1.1x of that estimate.
//!
//! Nonlinear elimination: after a refinement the prolongated start is within 1e-4 of the fine
//! solution in force and flux linkage, but at a pole corner a few refined cells have |B| well
//! below their fine value (1.25 T for 1.56 T); the first Newton step overshoots them into
//! saturation (2.0 T), and Newton comes down the steep H(B) from there about 0.15 T per step:
//! linear contraction (relative residuals 0.31, 0.095, 0.028, 0.0059 on the reference geometry).
//! So before each step, when the fewest dofs holding 90 % of |R|^2 are at most 64, R = 0 is
//! solved on them alone (dense Newton with line search, the rest fixed; Lanzkron, Rose and
//! Wilkes 1996, Cai and Li 2011) and the residual, Pi and tangent are updated from the patch
//! cells. The converged solution is the same; the global steps contract quadratically again.

use nalgebra::{DMatrix, DVector};
use serde::Serialize;
use std::time::Instant;

use super::system::{
    assemble, assemble_cells, each_cell_terms, robin_nodes, CellData, Discretization, LinearSolver,
    Topology,
};
use super::FemError;

/// Newton settings, with documented defaults.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct NewtonSettings {
    /// Relative residual |R| / |f| at convergence (default 1e-9).
    pub residual_tol: f64,
    /// Relative update |dA| / |A| at convergence (default 1e-6).
    pub update_tol: f64,
    /// Maximum Newton steps (default 40).
    pub max_iterations: usize,
    /// Maximum step halvings of the line search (default 12).
    pub max_halvings: usize,
    /// Error-controlled stop (default off): also converged when the estimated relative error
    /// of A left by Newton, u_k min(1, u_k / u_(k-1)) (u the relative updates of the last two
    /// full steps; quadratic convergence makes the next update about u_k^2 / u_(k-1)), is at
    /// most this and the relative residual at most `error_residual_tol`. Set from
    /// `mesh.target_error` (1 % of it) so Newton stops well below the discretisation error.
    #[serde(default)]
    pub error_tol: Option<f64>,
    /// Relative residual that goes with `error_tol` (default 1e-5).
    #[serde(default = "default_error_residual_tol")]
    pub error_residual_tol: f64,
    /// Nonlinear elimination of a local residual before each Newton step (default on; see
    /// [`solve`]).
    #[serde(default = "default_eliminate")]
    pub eliminate: bool,
}

fn default_eliminate() -> bool {
    true
}

/// Share of the discretisation error target that Newton may leave in a reported solve's force
/// and flux linkage (0.1 %: 5e-7 for the bundled 5e-4 target; measured against Newton run to
/// a 1e-11 residual on the 10 um sweep: at most 1.1e-7).
pub const REPORTED_SHARE: f64 = 1e-3;

/// Share of the target that Newton may leave in the solves of a mesh adaptation pass (1 %),
/// which only estimate and mark.
pub const ADAPTATION_SHARE: f64 = 1e-2;

/// Relative update below which Newton has reached round-off (see [`solve`]).
pub const STAGNATION: f64 = 1e-13;

/// The round-off floor: a full step (`alpha` 1) that moves A by less than [`STAGNATION`]
/// relative (`update`) cannot be improved on in double precision (on fine meshes the residual
/// then levels off just above `residual_tol`); accepted when the relative residual `residual`
/// is at most 1e-6 all the same. The magnetostatic and the transient Newton both stop on it.
pub(crate) fn at_round_off(alpha: f64, update: f64, residual: f64) -> bool {
    alpha == 1.0 && update <= STAGNATION && residual <= 1e-6
}

fn default_error_residual_tol() -> f64 {
    1e-5
}

impl NewtonSettings {
    /// The settings for a discretisation error target `target` (relative): the error-controlled
    /// stop at [`REPORTED_SHARE`] of it.
    pub fn for_target(self, target: f64) -> NewtonSettings {
        self.stopping_at(REPORTED_SHARE * target)
    }

    /// The settings with the error-controlled stop at `tol` (relative error of force and flux
    /// linkage left by Newton).
    pub fn stopping_at(self, tol: f64) -> NewtonSettings {
        NewtonSettings {
            error_tol: Some(tol),
            ..self
        }
    }
}

impl Default for NewtonSettings {
    fn default() -> Self {
        NewtonSettings {
            residual_tol: 1e-9,
            update_tol: 1e-6,
            max_iterations: 40,
            max_halvings: 12,
            error_tol: None,
            error_residual_tol: default_error_residual_tol(),
            eliminate: default_eliminate(),
        }
    }
}

/// One Newton step.
#[derive(Debug, Clone, Serialize)]
pub struct NewtonStep {
    /// Relative residual after the step.
    pub residual: f64,
    /// Relative update of the step.
    pub update: f64,
    /// Line-search step length.
    pub alpha: f64,
}

/// The iteration report of a converged solve.
#[derive(Debug, Clone, Default, Serialize)]
pub struct NewtonReport {
    /// Newton steps taken.
    pub iterations: usize,
    /// Residual norm at the start, relative to the load's norm.
    pub initial_residual: f64,
    /// Each step's relative residual, relative update and line-search length.
    pub steps: Vec<NewtonStep>,
    /// Where the time went (profiling; not serialized).
    #[serde(skip)]
    pub timing: NewtonTiming,
}

/// Wall time (s) and counts of the pieces of a Newton solve (for the `fem` benchmark profile).
#[derive(Debug, Clone, Copy, Default)]
pub struct NewtonTiming {
    /// Assemblies (residual + energy + tangent) and their time.
    pub assemblies: usize,
    /// Time in assembly, s.
    pub assemble_s: f64,
    /// Numeric factorizations and their time.
    pub factorizations: usize,
    /// Time in numeric factorization, s.
    pub factorize_s: f64,
    /// Triangular solves and their time.
    pub solves: usize,
    /// Time in triangular solves, s.
    pub solve_s: f64,
    /// Everything in `solve` (including vector work of the line search).
    pub total_s: f64,
    /// Nonlinear eliminations (local solves before a Newton step, see [`solve`]) and their
    /// local Newton steps.
    pub eliminations: usize,
    /// Local Newton steps of the eliminations.
    pub local_steps: usize,
}

fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// The residual R = internal - f (per dof), the functional Pi = W - f . A (J per radian) and
/// |R| at one iterate.
struct Iterate {
    r: Vec<f64>,
    pi: f64,
    rnorm: f64,
}

/// The discrete functional of one load: what is assembled at every trial iterate.
struct Functional<'a> {
    topo: &'a Topology,
    disc: &'a Discretization,
    data: &'a CellData<'a>,
    f: &'a [f64],
    /// (node, dof) of every free node.
    free: Vec<(usize, usize)>,
}

impl<'a> Functional<'a> {
    /// The functional of load `f` on `topo` (its free nodes listed once).
    fn new(
        topo: &'a Topology,
        disc: &'a Discretization,
        data: &'a CellData<'a>,
        f: &'a [f64],
    ) -> Self {
        let free = topo
            .dof
            .iter()
            .enumerate()
            .filter(|(_, &d)| d != usize::MAX)
            .map(|(n, &d)| (n, d))
            .collect();
        Functional {
            topo,
            disc,
            data,
            f,
            free,
        }
    }

    /// The dofs a nonlinear elimination may take: none when `linear` (every material linear),
    /// else all but those on a Robin edge (its boundary term is not a cell's).
    fn elimination_eligible(&self, linear: bool) -> Vec<bool> {
        let mut eligible = vec![!linear; self.topo.n_dof];
        for n in robin_nodes(self.topo) {
            if self.topo.dof[n] != usize::MAX {
                eligible[self.topo.dof[n]] = false;
            }
        }
        eligible
    }

    /// Assembles at nodal values `a` (the tangent into `values`), timing it.
    fn at(&self, a: &[f64], values: &mut [f64], timing: &mut NewtonTiming) -> Iterate {
        let t0 = Instant::now();
        let asm = assemble(self.topo, self.disc, self.data, a, Some(values));
        timing.assemblies += 1;
        timing.assemble_s += t0.elapsed().as_secs_f64();
        let r: Vec<f64> = asm
            .internal
            .iter()
            .zip(self.f)
            .map(|(i, f)| i - f)
            .collect();
        let pi = asm.energy
            - self
                .free
                .iter()
                .map(|&(n, d)| self.f[d] * a[n])
                .sum::<f64>();
        let rnorm = norm(&r);
        Iterate { r, pi, rnorm }
    }
}

/// The Newton direction dA = -K^-1 R with the tangent assembled last into `solver.values`.
fn newton_direction(
    topo: &Topology,
    solver: &mut LinearSolver,
    r: &[f64],
    timing: &mut NewtonTiming,
) -> Result<Vec<f64>, FemError> {
    let t = Instant::now();
    solver.factorize(topo)?;
    timing.factorizations += 1;
    timing.factorize_s += t.elapsed().as_secs_f64();
    let mut dx: Vec<f64> = r.iter().map(|v| -v).collect();
    let t = Instant::now();
    solver.solve(&mut dx);
    timing.solves += 1;
    timing.solve_s += t.elapsed().as_secs_f64();
    Ok(dx)
}

/// Halves alpha from 1 until `trial` = a + alpha dA satisfies Armijo or decreases the
/// residual norm: Ok((alpha, iterate at trial)), or Err(last alpha) after `max_halvings`.
#[allow(clippy::too_many_arguments)]
fn line_search(
    fun: &Functional,
    a: &[f64],
    dx: &[f64],
    cur: &Iterate,
    max_halvings: usize,
    trial: &mut [f64],
    values: &mut [f64],
    timing: &mut NewtonTiming,
) -> Result<(f64, Iterate), f64> {
    let slope: f64 = cur.r.iter().zip(dx).map(|(a, b)| a * b).sum();
    let mut alpha = 1.0;
    for _ in 0..=max_halvings {
        trial.copy_from_slice(a);
        for &(n, d) in &fun.free {
            trial[n] += alpha * dx[d];
        }
        let t = fun.at(trial, values, timing);
        let armijo = t.pi <= cur.pi + 1e-4 * alpha * slope;
        let decrease = t.rnorm <= (1.0 - 1e-4 * alpha) * cur.rnorm;
        if t.rnorm.is_finite() && (armijo || decrease) {
            return Ok((alpha, t));
        }
        alpha *= 0.5;
    }
    Err(alpha)
}

/// Share of |R|^2 that the dofs of a nonlinear elimination must carry (see [`solve`]).
pub const ELIMINATION_SHARE: f64 = 0.9;
/// Most dofs of a nonlinear elimination: above it the residual is not local.
pub const ELIMINATION_MAX_DOFS: usize = 64;
/// Most local Newton steps of one elimination.
const ELIMINATION_MAX_STEPS: usize = 16;

/// The local problem of a nonlinear elimination: the dofs `dofs` (nodes `nodes`) and every
/// cell holding one of them (their residual and tangent are complete over these cells).
struct Patch {
    nodes: Vec<usize>,
    dofs: Vec<usize>,
    cells: Vec<usize>,
    /// node -> local index (`usize::MAX` outside the patch).
    local: Vec<usize>,
}

/// Local residual, dense tangent and energy (cells' energy minus f . A on the patch) at `a`.
fn local_terms(fun: &Functional, patch: &Patch, a: &[f64]) -> (DVector<f64>, DMatrix<f64>, f64) {
    let k = patch.dofs.len();
    let nn = fun.disc.nn;
    let mut r = DVector::zeros(k);
    let mut km = DMatrix::zeros(k, k);
    let energy = each_cell_terms(
        fun.topo,
        fun.disc,
        fun.data,
        a,
        &patch.cells,
        |_, nodes, fe, ke| {
            for i in 0..nn {
                let li = patch.local[nodes[i]];
                if li == usize::MAX {
                    continue;
                }
                r[li] += fe[i];
                for j in 0..nn {
                    let lj = patch.local[nodes[j]];
                    if lj != usize::MAX {
                        km[(li, lj)] += if j <= i {
                            ke[i * nn + j]
                        } else {
                            ke[j * nn + i]
                        };
                    }
                }
            }
        },
    );
    let mut pi = energy;
    for (l, (&n, &d)) in patch.nodes.iter().zip(&patch.dofs).enumerate() {
        r[l] -= fun.f[d];
        pi -= fun.f[d] * a[n];
    }
    (r, km, pi)
}

/// Nonlinear elimination (Lanzkron, Rose and Wilkes, SIAM J. Sci. Comput. 17, 1996; Cai and
/// Li, SIAM J. Sci. Comput. 33, 2011): when the fewest dofs carrying [`ELIMINATION_SHARE`] of
/// |R|^2 are at most [`ELIMINATION_MAX_DOFS`], solves R = 0 on them alone (the rest of `a`
/// fixed; dense Newton with the same line search on the patch's part of Pi) until their
/// residual is a tenth of the rest's, then updates `a`, the residual, Pi and the tangent in
/// `values` by the patch cells' change. Returns false (nothing changed) when the residual is
/// not local or the local solve fails.
fn eliminate(
    fun: &Functional,
    eligible: &[bool],
    a: &mut [f64],
    cur: &mut Iterate,
    values: &mut [f64],
    max_halvings: usize,
    timing: &mut NewtonTiming,
) -> bool {
    let Some((patch, share, rest)) = elimination_patch(fun, eligible, cur) else {
        return false;
    };
    let old: Vec<f64> = patch.nodes.iter().map(|&n| a[n]).collect();
    let mut trial = a.to_vec();
    let (solved, rnorm) = solve_patch(fun, &patch, &mut trial, rest, max_halvings, timing);
    if !solved && rnorm > 0.5 * share.sqrt() {
        // no real progress: leave the iterate as it was
        return false;
    }
    update_from_patch(fun, &patch, a, &trial, &old, cur, values);
    timing.eliminations += 1;
    true
}

/// The patch of a nonlinear elimination: the fewest eligible dofs carrying
/// [`ELIMINATION_SHARE`] of |R|^2, when at most [`ELIMINATION_MAX_DOFS`], with their share
/// of |R|^2 and the norm of the rest of the residual; None when the residual is not local.
fn elimination_patch(
    fun: &Functional,
    eligible: &[bool],
    cur: &Iterate,
) -> Option<(Patch, f64, f64)> {
    let total = cur.rnorm * cur.rnorm;
    if !(total > 0.0 && total.is_finite()) {
        return None;
    }
    let mut order: Vec<usize> = (0..cur.r.len()).filter(|&d| eligible[d]).collect();
    order.sort_unstable_by(|&x, &y| (cur.r[y] * cur.r[y]).total_cmp(&(cur.r[x] * cur.r[x])));
    let mut share = 0.0;
    let mut dofs = Vec::new();
    for &d in &order {
        if share >= ELIMINATION_SHARE * total {
            break;
        }
        if dofs.len() == ELIMINATION_MAX_DOFS {
            return None;
        }
        share += cur.r[d] * cur.r[d];
        dofs.push(d);
    }
    if share < ELIMINATION_SHARE * total {
        return None;
    }
    let rest = (total - share).max(0.0).sqrt();
    dofs.sort_unstable();
    let topo = fun.topo;
    let nodes: Vec<usize> = dofs.iter().map(|&d| fun.free[d].0).collect();
    let mut local = vec![usize::MAX; topo.n_nodes];
    for (l, &n) in nodes.iter().enumerate() {
        local[n] = l;
    }
    let nn = fun.disc.nn;
    let cells: Vec<usize> = (0..topo.cells.len())
        .filter(|&c| topo.cells[c][..nn].iter().any(|&n| local[n] != usize::MAX))
        .collect();
    let patch = Patch {
        nodes,
        dofs,
        cells,
        local,
    };
    Some((patch, share, rest))
}

/// Dense Newton on the patch (the rest of `trial` fixed) with the line search on the patch's
/// part of Pi, until its residual is a tenth of `rest` (solved) or a step fails. Returns
/// whether it was solved and the patch residual's norm at the end.
fn solve_patch(
    fun: &Functional,
    patch: &Patch,
    trial: &mut [f64],
    rest: f64,
    max_halvings: usize,
    timing: &mut NewtonTiming,
) -> (bool, f64) {
    let (mut r, mut km, mut pi) = local_terms(fun, patch, trial);
    let mut solved = false;
    for _ in 0..ELIMINATION_MAX_STEPS {
        if r.norm() <= 0.1 * rest {
            solved = true;
            break;
        }
        let Some(chol) = km.clone().cholesky() else {
            break;
        };
        let dx = chol.solve(&(-&r));
        timing.local_steps += 1;
        let slope = r.dot(&dx);
        let base: Vec<f64> = patch.nodes.iter().map(|&n| trial[n]).collect();
        let mut alpha = 1.0;
        let mut accepted = None;
        for _ in 0..=max_halvings {
            for (l, &n) in patch.nodes.iter().enumerate() {
                trial[n] = base[l] + alpha * dx[l];
            }
            let t = local_terms(fun, patch, trial);
            let armijo = t.2 <= pi + 1e-4 * alpha * slope;
            let decrease = t.0.norm() <= (1.0 - 1e-4 * alpha) * r.norm();
            if t.0.norm().is_finite() && (armijo || decrease) {
                accepted = Some(t);
                break;
            }
            alpha *= 0.5;
        }
        let Some(t) = accepted else {
            break;
        };
        (r, km, pi) = t;
    }
    (solved, r.norm())
}

/// `a`, R, Pi and the tangent in `values` after the patch moved from `old` to its values in
/// `trial`: the patch cells' contributions at the old values out, at the new ones in.
fn update_from_patch(
    fun: &Functional,
    patch: &Patch,
    a: &mut [f64],
    trial: &[f64],
    old: &[f64],
    cur: &mut Iterate,
    values: &mut [f64],
) {
    let topo = fun.topo;
    let mut de = 0.0;
    assemble_cells(
        topo,
        fun.disc,
        fun.data,
        a,
        &patch.cells,
        -1.0,
        &mut cur.r,
        &mut de,
        Some(values),
    );
    for (l, &n) in patch.nodes.iter().enumerate() {
        a[n] = trial[n];
        de -= fun.f[patch.dofs[l]] * (a[n] - old[l]);
    }
    assemble_cells(
        topo,
        fun.disc,
        fun.data,
        a,
        &patch.cells,
        1.0,
        &mut cur.r,
        &mut de,
        Some(values),
    );
    cur.pi += de;
    cur.rnorm = norm(&cur.r);
}

/// The stopping test after a step (the last of `steps`; residual norm `rnorm`, load norm
/// `fnorm`): the error-controlled stop, the round-off floor, or both tolerances (the update
/// waived when `linear`).
fn is_converged(
    settings: &NewtonSettings,
    steps: &[NewtonStep],
    linear: bool,
    rnorm: f64,
    fnorm: f64,
) -> bool {
    let Some(last) = steps.last() else {
        return false;
    };
    let (alpha, update) = (last.alpha, last.update);
    let estimated = match steps.iter().rev().nth(1) {
        Some(prev) if alpha == 1.0 && prev.alpha == 1.0 && prev.update > 0.0 => {
            update * (update / prev.update).min(1.0)
        }
        _ => f64::INFINITY,
    };
    let error_stop = settings
        .error_tol
        .is_some_and(|tol| estimated <= tol && rnorm <= settings.error_residual_tol * fnorm);
    error_stop
        || at_round_off(alpha, update, rnorm / fnorm)
        || (rnorm <= settings.residual_tol * fnorm && (linear || update <= settings.update_tol))
}

/// One damped Newton step from the iterate `a` (residual in `cur`; both updated): the
/// nonlinear elimination first (nonlinear materials, when enabled), the Newton direction, the
/// line search (`trial` its scratch). Returns the step length and the relative update |dA|/|A|;
/// Ok(Err(update)) with that update at the last step length tried when the line search found
/// no decrease; Err when the tangent cannot be factorized.
#[allow(clippy::too_many_arguments)]
fn damped_step(
    fun: &Functional,
    eligible: &[bool],
    a: &mut [f64],
    cur: &mut Iterate,
    trial: &mut [f64],
    (linear, settings): (bool, &NewtonSettings),
    solver: &mut LinearSolver,
    timing: &mut NewtonTiming,
) -> Result<Result<(f64, f64), f64>, FemError> {
    if !linear && settings.eliminate {
        eliminate(
            fun,
            eligible,
            a,
            cur,
            &mut solver.values,
            settings.max_halvings,
            timing,
        );
    }
    let dx = newton_direction(fun.topo, solver, &cur.r, timing)?;
    let searched = line_search(
        fun,
        a,
        &dx,
        cur,
        settings.max_halvings,
        trial,
        &mut solver.values,
        timing,
    );
    let (alpha, next) = match searched {
        Ok(found) => found,
        Err(alpha) => return Ok(Err(alpha * norm(&dx) / norm(a).max(f64::MIN_POSITIVE))),
    };
    a.copy_from_slice(trial);
    *cur = next;
    Ok(Ok((
        alpha,
        alpha * norm(&dx) / norm(a).max(f64::MIN_POSITIVE),
    )))
}

/// The goals' estimated error (`goal`) at the iterate `a` from its next Newton correction
/// K^-1 (-R) with the tangent of the step just taken (factorized in `solver`; one
/// triangular solve).
fn goal_error_of_next_step(
    fun: &Functional,
    solver: &mut LinearSolver,
    r: &[f64],
    a: &[f64],
    goal: GoalError,
    timing: &mut NewtonTiming,
) -> f64 {
    let t = Instant::now();
    let mut delta: Vec<f64> = r.iter().map(|v| -v).collect();
    solver.solve(&mut delta);
    timing.solves += 1;
    timing.solve_s += t.elapsed().as_secs_f64();
    let mut nodal = vec![0.0; a.len()];
    for &(n, d) in &fun.free {
        nodal[n] = delta[d];
    }
    goal(a, &nodal)
}

/// The estimated relative error of the reported quantities (force, flux linkage) of the
/// iterate `a` (nodal) whose remaining Newton correction is about `delta` (nodal).
pub type GoalError<'a> = &'a dyn Fn(&[f64], &[f64]) -> f64;

/// Solves R(A) = 0 for the load `f` (per dof), starting from nodal values `a` (updated in
/// place, constrained nodes must be 0). `linear` waives the update criterion. With
/// `goal_error` and `settings.error_tol`, Newton also stops when the goals' error estimated
/// from the chord correction K_prev^-1 (-R) (one triangular solve with the factorization of
/// the step just taken) is at most `error_tol`.
///
/// The last factorization (tangent at the previous iterate, |dA|/|A| = update away: <=
/// update_tol, or with the error-controlled stop a few 1e-5 for a 1e-3 target) is kept in
/// `solver` for the incremental inductance and the continuation predictor: its error is
/// O(update), far below the discretisation error; for linear materials it is exact.
#[allow(clippy::too_many_arguments)]
pub fn solve(
    topo: &Topology,
    disc: &Discretization,
    data: &CellData,
    f: &[f64],
    a: &mut [f64],
    linear: bool,
    settings: &NewtonSettings,
    solver: &mut LinearSolver,
    goal_error: Option<GoalError>,
) -> Result<NewtonReport, FemError> {
    let fnorm = norm(f);
    let mut report = NewtonReport::default();
    let t_total = Instant::now();
    if fnorm == 0.0 {
        a.iter_mut().for_each(|x| *x = 0.0);
        return Ok(report);
    }
    let fun = Functional::new(topo, disc, data, f);
    let mut cur = fun.at(a, &mut solver.values, &mut report.timing);
    report.initial_residual = cur.rnorm / fnorm;
    let eligible = fun.elimination_eligible(linear);
    let not_converged = |iterations, rnorm: f64, update, reason: &str| FemError::NotConverged {
        iterations,
        residual: rnorm / fnorm,
        update,
        reason: reason.into(),
    };
    let mut trial = a.to_vec();
    for it in 1..=settings.max_iterations {
        if !cur.rnorm.is_finite() {
            return Err(not_converged(
                it - 1,
                cur.rnorm,
                f64::NAN,
                "residual is not finite",
            ));
        }
        let (alpha, update) = damped_step(
            &fun,
            &eligible,
            a,
            &mut cur,
            &mut trial,
            (linear, settings),
            solver,
            &mut report.timing,
        )?
        .map_err(|update| not_converged(it, cur.rnorm, update, "line search found no decrease"))?;
        report.iterations = it;
        report.steps.push(NewtonStep {
            residual: cur.rnorm / fnorm,
            update,
            alpha,
        });
        // the goals' error is estimated only after a full step that did not stop otherwise
        let converged = is_converged(settings, &report.steps, linear, cur.rnorm, fnorm)
            || match (linear, alpha, settings.error_tol, goal_error) {
                (false, 1.0, Some(tol), Some(goal)) => {
                    let e =
                        goal_error_of_next_step(&fun, solver, &cur.r, a, goal, &mut report.timing);
                    e.is_finite() && e <= tol
                }
                _ => false,
            };
        if converged {
            report.timing.total_s = t_total.elapsed().as_secs_f64();
            return Ok(report);
        }
    }
    let update = report.steps.last().map_or(f64::NAN, |s| s.update);
    Err(not_converged(
        settings.max_iterations,
        cur.rnorm,
        update,
        "iteration limit",
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::testmesh::PotCoreMesh;
    use crate::fem::tests::{pot_engine, reference_steel};
    use crate::mesh::Order;

    /// After a nonlinear elimination the residual, Pi and tangent updated from the patch
    /// cells equal a fresh assembly at the new field (to round-off), and the patch's residual
    /// is at most a tenth of the rest's.
    #[test]
    fn nonlinear_elimination_updates_residual_energy_and_tangent_exactly() {
        let c = PotCoreMesh {
            h_device_m: 0.8e-3,
            ..Default::default()
        };
        let (eng, m) = pot_engine(Order::Quadratic, 20e-6, reference_steel(), &c);
        let prep = eng.prepare(&m).unwrap();
        let mut ls = eng.linear_solver();
        let sol = eng.solve(&prep, 0.6, None, &mut ls).unwrap();
        // a converged field disturbed at one node of the saturated plate corner: a local residual
        let data = eng.cell_data_for_tests();
        let topo = &eng.topo;
        let f: Vec<f64> = prep.unit_load().iter().map(|u| 0.6 * u).collect();
        let mut a = sol.a_phi.clone();
        let node = (0..topo.n_nodes)
            .filter(|&n| topo.dof[n] != usize::MAX)
            .max_by(|&x, &y| a[x].abs().total_cmp(&a[y].abs()))
            .unwrap();
        a[node] *= 1.01;
        let fun = Functional::new(topo, &prep.disc, &data, &f);
        let mut timing = NewtonTiming::default();
        let mut values = vec![0.0; topo.nnz()];
        let mut cur = fun.at(&a, &mut values, &mut timing);
        let before = cur.rnorm;
        let eligible = fun.elimination_eligible(false);
        assert!(eliminate(
            &fun,
            &eligible,
            &mut a,
            &mut cur,
            &mut values,
            12,
            &mut timing
        ));
        assert!(cur.rnorm < 0.5 * before, "{} -> {}", before, cur.rnorm);
        let mut fresh_values = vec![0.0; topo.nnz()];
        let fresh = fun.at(&a, &mut fresh_values, &mut timing);
        let scale = norm(&f);
        let dr: Vec<f64> = cur.r.iter().zip(&fresh.r).map(|(x, y)| x - y).collect();
        assert!(norm(&dr) <= 1e-12 * scale, "residual {}", norm(&dr) / scale);
        assert!(
            (cur.pi - fresh.pi).abs() <= 1e-12 * fresh.pi.abs(),
            "{} vs {}",
            cur.pi,
            fresh.pi
        );
        let vmax = fresh_values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let dv = values
            .iter()
            .zip(&fresh_values)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        assert!(dv <= 1e-12 * vmax, "tangent {}", dv / vmax);
    }
}
