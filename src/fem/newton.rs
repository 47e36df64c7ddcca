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
//! then the exact solve, and its residual is checked).

use serde::Serialize;
use std::time::Instant;

use super::system::{assemble, CellData, Discretization, LinearSolver, Topology};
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
}

/// Relative update below which Newton has reached round-off (see [`solve`]).
pub const STAGNATION: f64 = 1e-13;

fn default_error_residual_tol() -> f64 {
    1e-5
}

impl NewtonSettings {
    /// The settings for a discretisation error target `target` (relative): the error-controlled
    /// stop at 1 % of it.
    pub fn for_target(self, target: f64) -> NewtonSettings {
        NewtonSettings {
            error_tol: Some(1e-2 * target),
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
#[derive(Debug, Clone, Serialize)]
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

impl Functional<'_> {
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
    // Round-off floor: a full step that moves A by less than STAGNATION relative cannot
    // be improved on in double precision (on fine meshes the residual then levels off just
    // above `residual_tol`); accepted when the residual is small all the same.
    let stagnated = alpha == 1.0 && update <= STAGNATION && rnorm <= 1e-6 * fnorm;
    error_stop
        || stagnated
        || (rnorm <= settings.residual_tol * fnorm && (linear || update <= settings.update_tol))
}

/// Solves R(A) = 0 for the load `f` (per dof), starting from nodal values `a` (updated in
/// place, constrained nodes must be 0). `linear` waives the update criterion.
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
) -> Result<NewtonReport, FemError> {
    let fnorm = norm(f);
    let mut report = NewtonReport {
        iterations: 0,
        initial_residual: 0.0,
        steps: Vec::new(),
        timing: NewtonTiming::default(),
    };
    let t_total = Instant::now();
    if fnorm == 0.0 {
        a.iter_mut().for_each(|x| *x = 0.0);
        return Ok(report);
    }
    let free: Vec<(usize, usize)> = topo
        .dof
        .iter()
        .enumerate()
        .filter(|(_, &d)| d != usize::MAX)
        .map(|(n, &d)| (n, d))
        .collect();
    let fun = Functional {
        topo,
        disc,
        data,
        f,
        free,
    };
    let mut cur = fun.at(a, &mut solver.values, &mut report.timing);
    report.initial_residual = cur.rnorm / fnorm;
    let mut trial = a.to_vec();
    for it in 1..=settings.max_iterations {
        if !cur.rnorm.is_finite() {
            return Err(FemError::NotConverged {
                iterations: it - 1,
                residual: cur.rnorm / fnorm,
                update: f64::NAN,
                reason: "residual is not finite".into(),
            });
        }
        let dx = newton_direction(topo, solver, &cur.r, &mut report.timing)?;
        let searched = line_search(
            &fun,
            a,
            &dx,
            &cur,
            settings.max_halvings,
            &mut trial,
            &mut solver.values,
            &mut report.timing,
        );
        let (alpha, next) = match searched {
            Ok(found) => found,
            Err(alpha) => {
                return Err(FemError::NotConverged {
                    iterations: it,
                    residual: cur.rnorm / fnorm,
                    update: alpha * norm(&dx) / norm(a).max(f64::MIN_POSITIVE),
                    reason: "line search found no decrease".into(),
                })
            }
        };
        a.copy_from_slice(&trial);
        cur = next;
        let update = alpha * norm(&dx) / norm(a).max(f64::MIN_POSITIVE);
        report.iterations = it;
        report.steps.push(NewtonStep {
            residual: cur.rnorm / fnorm,
            update,
            alpha,
        });
        let converged = is_converged(settings, &report.steps, linear, cur.rnorm, fnorm);
        if converged {
            // The last factorization (tangent at the previous iterate, |dA|/|A| = update away:
            // <= update_tol, or with the error-controlled stop a few 1e-5 for a 1e-3 target)
            // is kept for the incremental inductance and the continuation predictor: its error
            // is O(update), far below the discretisation error; for linear materials it is exact.
            report.timing.total_s = t_total.elapsed().as_secs_f64();
            return Ok(report);
        }
    }
    let last = report.steps.last().cloned();
    Err(FemError::NotConverged {
        iterations: settings.max_iterations,
        residual: cur.rnorm / fnorm,
        update: last.map(|s| s.update).unwrap_or(f64::NAN),
        reason: "iteration limit".into(),
    })
}
