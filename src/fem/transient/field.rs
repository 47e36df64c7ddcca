//! One implicit time step of the field: Newton on the time-discrete problem, with the circuit
//! unknown eliminated exactly by a rank-one (Sherman-Morrison) correction, and the per-step
//! post-processing (flux linkage, eddy-current loss per region).
//!
//! With dA/dt ~ a0 A + h_A (BDF, [`super::integrator`]) and q = a0 A + h_A, the step solves
//!
//! ```text
//! g(A) = f_int(A) + M q - c i = 0              (per radian; f_int, K from system::assemble)
//! current drive:  i given
//! voltage drive:  R i + a0 lambda(A) + h_lambda = V,  lambda(A) = 2 pi c . A
//! ```
//! Eliminating i = (V - a0 lambda(A) - h_lambda) / R makes g the gradient of the convex
//! functional Phi(A) = W(A) + q.M q / (2 a0) + R i(A)^2 / (4 pi a0) (current drive:
//! W + q.M q / (2 a0) - i c.A), whose Hessian is S + beta c c^T with S = K + a0 M (SPD, the
//! magnetostatic tangent plus a0 times the mass matrix, on the magnetostatic pattern) and
//! beta = 2 pi a0 / R. The Newton step is S^-1 applied twice (to -g and to c) and combined by
//! Sherman-Morrison: exact, and the one symbolic Cholesky of the magnetostatic solver serves.
//! Line search and stopping as in [`crate::fem::newton`] (Armijo on Phi or a residual decrease;
//! relative residual and update tolerances from [`NewtonSettings`]).

use std::f64::consts::PI;

use crate::fem::engine::{Engine, Prepared};
use crate::fem::newton::{at_round_off, NewtonSettings};
use crate::fem::system::{assemble, LinearSolver};
use crate::fem::FemError;

const NONE: usize = usize::MAX;

/// The drive of one step.
#[derive(Debug, Clone, Copy)]
pub(crate) enum StepDrive {
    Current(f64),
    Voltage { v: f64, r: f64 },
}

/// Data of one time step on one mesh.
pub(crate) struct StepData<'a> {
    pub eng: &'a Engine,
    pub prep: &'a Prepared,
    /// Mass matrix values (lower triangle, CSC order of the topology), per radian.
    pub mass: &'a [f64],
    pub a0: f64,
    /// History of dA/dt per dof: a1 A_n + a2 A_{n-1}.
    pub hist_a: &'a [f64],
    /// History of d lambda/dt: a1 lambda_n + a2 lambda_{n-1}, Wb/s.
    pub hist_l: f64,
    /// Current scale for the residual reference, A.
    pub i_scale: f64,
    /// The moving-mesh (ALE) correction of dA/dt in conductors, when the mesh moves.
    pub conv: Option<Convection<'a>>,
    /// Some cell conducts (the mass matrix is not zero).
    pub conducts: bool,
}

/// The mesh moves with w = v_node dg/dt (v_node = dz/dg of the morph) while the material of a
/// cell moves with u = f_cell dg/dt (f = 1 rigidly with the plate, 0 fixed): the eddy current
/// is -sigma DA/Dt with DA/Dt = (nodal dA/dt) + (u - w) dA/dz.
#[derive(Clone, Copy)]
pub(crate) struct Convection<'a> {
    /// Per cell: the material's dz/dg.
    pub cell_factor: &'a [f64],
    /// Per node: the mesh's dz/dg.
    pub node_factor: &'a [f64],
    /// dg/dt, m/s.
    pub dgdt: f64,
    /// Per cell, S/m.
    pub cell_sigma: &'a [f64],
}

/// The numeric Cholesky factor kept across Newton iterations, field solves and time steps
/// (modified Newton): a stale S = K + a0 M of an earlier iterate, step size or mesh position
/// is still SPD, so S^-1 g is a descent direction and the iteration converges to the same
/// residual tolerance (the residual is always exact); the factor is renewed when an iteration
/// contracts the residual by less than [`REFACTOR_CONTRACTION`], when the iterations still
/// needed at the kept factor's measured rate exceed [`MAX_STALE_ITERATIONS`], when its line
/// search fails, or (conductors) before a step whose a0 differs from the factor's by more than
/// [`A0_DRIFT`].
#[derive(Debug, Default)]
pub(crate) struct FactorReuse {
    /// Reuse at all (false: a new factor every Newton iteration, plain Newton).
    pub enabled: bool,
    /// The solver holds a factor.
    pub have: bool,
    /// S^-1 c for the held factor (the Sherman-Morrison vector of a voltage drive).
    pub u: Option<Vec<f64>>,
    /// Numeric factorizations done.
    pub factorizations: usize,
    /// The a0 (BDF coefficient, 1/s) the held factor was made with.
    pub a0: f64,
}

/// An iteration with a kept factor that reduces the residual by less than this factor asks
/// for a new one.
pub(crate) const REFACTOR_CONTRACTION: f64 = 0.25;

/// A kept factor is renewed when the iterations it still needs at its measured contraction,
/// ln(residual / tol) / ln(1 / contraction), exceed this. Measured on the design transient
/// (2,279 P2 nodes): a new factor (tangent assembly and numeric Cholesky) costs about three
/// residual iterations, and it converges the step in one or two (the problem is close to
/// linear from step to step: 1e-4 -> 1e-13 in one iteration), so more than three stale
/// iterations lose.
pub(crate) const MAX_STALE_ITERATIONS: f64 = 3.0;

/// Relative change of a0 (the step size) beyond which a conducting problem's kept factor is
/// renewed before the first iteration of a step (its contraction is about that change).
pub(crate) const A0_DRIFT: f64 = 0.1;

/// Whether a Newton step of length `alpha` to the relative residual `res` with the relative
/// update `update` ends the iteration: the tolerances of `s`, or the round-off floor of the
/// magnetostatic Newton ([`at_round_off`]; the cylinder's 64-interval P2 reference levels off
/// at 1.4e-9 against the 1e-9 tolerance).
fn step_converged(res: f64, update: f64, alpha: f64, linear: bool, s: &NewtonSettings) -> bool {
    at_round_off(alpha, update, res)
        || (res <= s.residual_tol && (linear || update <= s.update_tol))
}

/// Whether the factor whose last iteration took the residual from `before` to `after`
/// (absolute; `gref` the reference) is to be renewed: it contracted by less than
/// [`REFACTOR_CONTRACTION`], or it is a kept one (not `fresh`) and reaching `residual_tol` at
/// that rate takes more than [`MAX_STALE_ITERATIONS`] iterations.
fn renew_factor(after: f64, before: f64, gref: f64, fresh: bool, s: &NewtonSettings) -> bool {
    let rho = after / before;
    if rho > REFACTOR_CONTRACTION {
        return true;
    }
    let res = after / gref;
    !fresh
        && res > s.residual_tol
        && (res / s.residual_tol).ln() > MAX_STALE_ITERATIONS * (1.0 / rho).ln()
}

/// A line search that finds no decrease from a new factor at a relative residual `res` already
/// within the tolerance is round-off (a predictor close enough starts there): converged when the
/// full Newton correction (`update`, relative) is below the update tolerance too; else the
/// error of iteration `it`.
fn no_decrease_converged(
    res: f64,
    update: f64,
    it: usize,
    linear: bool,
    settings: &NewtonSettings,
) -> Result<(), FemError> {
    if res <= settings.residual_tol && (linear || update <= settings.update_tol) {
        return Ok(());
    }
    Err(FemError::NotConverged {
        iterations: it,
        residual: res,
        update: f64::NAN,
        reason: "transient step: line search found no decrease".into(),
    })
}

/// What a converged step returns.
pub(crate) struct StepOut {
    pub current_a: f64,
    /// Stored magnetic energy (full revolution, including the exterior term), J.
    pub energy_j: f64,
    pub newton_iterations: usize,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The circuit's rank-one term by Sherman-Morrison: `w` = S^-1 rhs becomes
/// (S + beta c c^T)^-1 rhs, with u = S^-1 c.
pub(super) fn rank_one_corrected(c: &[f64], u: &[f64], beta: f64, w: &mut [f64]) {
    let s = beta * dot(c, w) / (1.0 + beta * dot(c, u));
    w.iter_mut().zip(u).for_each(|(w, u)| *w -= s * u);
}

fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

/// Nodal values -> dof vector.
pub(crate) fn to_dof(eng: &Engine, a: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; eng.topo.n_dof];
    for (n, &d) in eng.topo.dof.iter().enumerate() {
        if d != NONE {
            out[d] = a[n];
        }
    }
    out
}

/// The residual of one iterate and what it gives.
struct Eval {
    /// Residual per dof.
    g: Vec<f64>,
    /// The convex functional Phi (per radian).
    phi: f64,
    /// Coil current, A.
    i: f64,
    /// Stored magnetic energy, per radian, J.
    energy: f64,
}

impl Eval {
    /// The step's result when this iterate is accepted after `iterations` Newton steps.
    fn out(&self, iterations: usize) -> StepOut {
        StepOut {
            current_a: self.i,
            energy_j: 2.0 * PI * self.energy,
            newton_iterations: iterations,
        }
    }
}

/// A Newton direction `dx` (per dof) from the iterate `base` (nodal) evaluated as `cur`.
struct Search<'s> {
    base: &'s [f64],
    dx: &'s [f64],
    cur: &'s Eval,
    /// (node, dof) of every free node.
    free: &'s [(usize, usize)],
}

/// (node, dof) of every node that carries a dof.
fn free_dofs(eng: &Engine) -> Vec<(usize, usize)> {
    eng.topo
        .dof
        .iter()
        .enumerate()
        .filter(|(_, &d)| d != NONE)
        .map(|(n, &d)| (n, d))
        .collect()
}

impl StepData<'_> {
    /// The step's residual per dof at the field `a` (nodal) under `drive`, the tangent K
    /// (without a0 M) assembled into `values` when given.
    pub(super) fn residual(
        &self,
        a: &[f64],
        drive: StepDrive,
        values: Option<&mut [f64]>,
    ) -> Vec<f64> {
        self.eval(a, drive, values).g
    }

    fn eval(&self, a: &[f64], drive: StepDrive, values: Option<&mut [f64]>) -> Eval {
        let topo = &self.eng.topo;
        let c = self.prep.unit_load();
        let asm = assemble(
            topo,
            &self.prep.disc,
            &self.eng.cell_data_public(),
            a,
            values,
        );
        let ad = to_dof(self.eng, a);
        let q: Vec<f64> = ad
            .iter()
            .zip(self.hist_a)
            .map(|(x, h)| self.a0 * x + h)
            .collect();
        // without conductors M = 0: skip its product over the whole pattern
        let mq = if self.conducts {
            topo.sym_matvec(self.mass, &q)
        } else {
            vec![0.0; q.len()]
        };
        let ca = dot(c, &ad);
        let (i, extra) = match drive {
            StepDrive::Current(i) => (i, -i * ca),
            StepDrive::Voltage { v, r } => {
                let i = (v - self.a0 * 2.0 * PI * ca - self.hist_l) / r;
                (i, r * i * i / (4.0 * PI * self.a0))
            }
        };
        let g: Vec<f64> = asm
            .internal
            .iter()
            .zip(&mq)
            .zip(c)
            .map(|((f, m), c)| f + m - c * i)
            .collect();
        let mut g = g;
        if let Some(cv) = &self.conv {
            self.convection(cv, a, None, Some(&mut g));
        }
        let phi = asm.energy + dot(&q, &mq) / (2.0 * self.a0) + extra;
        Eval {
            g,
            phi,
            i,
            energy: asm.energy,
        }
    }

    /// Solves the step from the initial guess `a` (nodal, updated in place).
    pub fn solve(
        &self,
        a: &mut [f64],
        drive: StepDrive,
        linear: bool,
        settings: &NewtonSettings,
        solver: &mut LinearSolver,
        reuse: &mut FactorReuse,
    ) -> Result<StepOut, FemError> {
        let free = free_dofs(self.eng);
        // With a kept factor the tangent is assembled only when a new factor is due
        // (residual-only assembly skips the element matrices).
        // In conductors a kept factor of K + a0' M contracts by about |1 - a0' / a0| per
        // iteration: a step size that drifted by more than A0_DRIFT asks for a new one at once.
        let drifted = self.conducts && (self.a0 / reuse.a0 - 1.0).abs() > A0_DRIFT;
        let keep = reuse.enabled && reuse.have && !drifted;
        let mut cur = self.eval(a, drive, (!keep).then_some(&mut solver.values[..]));
        let mut tangent_of_cur = !keep;
        let gref = (norm(self.prep.unit_load()) * self.i_scale).max(norm(&cur.g) * 1e-300);
        let gref = if gref > 0.0 { gref } else { 1.0 };
        if norm(&cur.g) <= settings.residual_tol * gref * 1e-3 {
            return Ok(cur.out(0));
        }
        let mut trial = a.to_vec();
        let mut refactor = !keep;
        for it in 1..=settings.max_iterations {
            // `cur` was evaluated with the tangent into solver.values: a new factor of it
            let fresh = refactor;
            if refactor {
                if !tangent_of_cur {
                    cur = self.eval(a, drive, Some(&mut solver.values));
                }
                self.factorize(solver, reuse)?;
                refactor = !reuse.enabled;
            }
            let dx = self.direction(&cur.g, drive, solver, reuse);
            let gn = norm(&cur.g);
            let search = Search {
                base: a,
                dx: &dx,
                cur: &cur,
                free: &free,
            };
            let values = (!reuse.enabled).then_some(&mut solver.values[..]);
            let found = self.line_search(&search, drive, settings.max_halvings, &mut trial, values);
            let Some((t, alpha)) = found else {
                if !fresh {
                    // the kept factor is too stale for this iterate: renew it
                    tangent_of_cur = false;
                    refactor = true;
                    continue;
                }
                let update = norm(&dx) / norm(a).max(f64::MIN_POSITIVE);
                no_decrease_converged(gn / gref, update, it, linear, settings)?;
                return Ok(cur.out(it));
            };
            a.copy_from_slice(&trial);
            if reuse.enabled && renew_factor(norm(&t.g), gn, gref, fresh, settings) {
                refactor = true;
            }
            tangent_of_cur = !reuse.enabled;
            cur = t;
            let update = alpha * norm(&dx) / norm(a).max(f64::MIN_POSITIVE);
            let res = norm(&cur.g) / gref;
            if step_converged(res, update, alpha, linear, settings) {
                return Ok(cur.out(it));
            }
        }
        Err(FemError::NotConverged {
            iterations: settings.max_iterations,
            residual: norm(&cur.g) / gref,
            update: f64::NAN,
            reason: "transient step: iteration limit".into(),
        })
    }

    /// A new numeric factor of S = K + a0 M from the tangent K in `solver.values`.
    fn factorize(
        &self,
        solver: &mut LinearSolver,
        reuse: &mut FactorReuse,
    ) -> Result<(), FemError> {
        for (v, m) in solver.values.iter_mut().zip(self.mass) {
            *v += self.a0 * m;
        }
        solver.factorize(&self.eng.topo)?;
        reuse.a0 = self.a0;
        reuse.have = true;
        reuse.u = None;
        reuse.factorizations += 1;
        Ok(())
    }

    /// The Newton direction -(S + beta c c^T)^-1 g: S^-1 applied to -g, and for a voltage drive
    /// the Sherman-Morrison correction with u = S^-1 c (kept with the factor).
    fn direction(
        &self,
        g: &[f64],
        drive: StepDrive,
        solver: &mut LinearSolver,
        reuse: &mut FactorReuse,
    ) -> Vec<f64> {
        let c = self.prep.unit_load();
        let mut w: Vec<f64> = g.iter().map(|x| -x).collect();
        solver.solve(&mut w);
        match drive {
            StepDrive::Current(_) => w,
            StepDrive::Voltage { r, .. } => {
                let u = reuse.u.get_or_insert_with(|| {
                    let mut u = c.to_vec();
                    solver.solve(&mut u);
                    u
                });
                rank_one_corrected(c, u, 2.0 * PI * self.a0 / r, &mut w);
                w
            }
        }
    }

    /// Halves the step along `search.dx` (at most `max_halvings` times) until Armijo on Phi or
    /// a residual decrease holds; the accepted iterate is left in `trial`, its evaluation and
    /// step length returned (`values`: where to assemble the tangent, when wanted).
    fn line_search(
        &self,
        search: &Search,
        drive: StepDrive,
        max_halvings: usize,
        trial: &mut [f64],
        mut values: Option<&mut [f64]>,
    ) -> Option<(Eval, f64)> {
        let cur = search.cur;
        let slope = dot(&cur.g, search.dx);
        let gn = norm(&cur.g);
        let mut alpha = 1.0;
        for _ in 0..=max_halvings {
            trial.copy_from_slice(search.base);
            for &(n, d) in search.free {
                trial[n] += alpha * search.dx[d];
            }
            let t = self.eval(trial, drive, values.as_deref_mut());
            let tn = norm(&t.g);
            // with the (non-symmetric, not in the tangent) moving-mesh term the residual is
            // no gradient of Phi: only the residual decrease counts
            let armijo = self.conv.is_none() && t.phi <= cur.phi + 1e-4 * alpha * slope;
            let decrease = tn <= (1.0 - 1e-4 * alpha) * gn;
            if tn.is_finite() && (armijo || decrease) {
                return Some((t, alpha));
            }
            alpha *= 0.5;
        }
        None
    }

    /// The moving-mesh term: adds int sigma (u - w) dA/dz N_j dV to `g` (per dof) and/or
    /// (u - w) dA/dz per quadrature point to `per_qp`.
    fn convection(
        &self,
        cv: &Convection,
        a: &[f64],
        mut per_qp: Option<&mut Vec<f64>>,
        mut g: Option<&mut Vec<f64>>,
    ) {
        let topo = &self.eng.topo;
        let disc = &self.prep.disc;
        let nn = disc.nn;
        for (c, nodes) in topo.cells.iter().enumerate() {
            let s = cv.cell_sigma[c];
            if s == 0.0 || cv.dgdt == 0.0 {
                continue;
            }
            for q in 0..disc.nq {
                let iq = c * disc.nq + q;
                let nq = &disc.n[iq * nn..iq * nn + nn];
                let w: f64 = (0..nn).map(|i| nq[i] * cv.node_factor[nodes[i]]).sum();
                let rel = cv.dgdt * (cv.cell_factor[c] - w);
                if rel == 0.0 {
                    continue;
                }
                // dA/dz = -B_r
                let dadz = -disc.field_at(iq, &nodes[..], a)[0];
                if let Some(p) = per_qp.as_deref_mut() {
                    p[iq] = rel * dadz;
                }
                if let Some(g) = g.as_deref_mut() {
                    let f = disc.dv[iq] * s * rel * dadz;
                    for i in 0..nn {
                        let d = topo.dof[nodes[i]];
                        if d != NONE {
                            g[d] += f * nq[i];
                        }
                    }
                }
            }
        }
    }

    /// Cell mean of the eddy-current density J_phi = -sigma DA/Dt (A/m^2): int J dV / int dV
    /// over each cell's quadrature points (0 in non-conducting cells). Same DA/Dt as
    /// [`Self::eddy_loss`]; by Jensen's inequality sum J_c^2 / sigma V_c <= the loss.
    pub fn cell_current_density(&self, a: &[f64], cell_sigma: &[f64]) -> Vec<f64> {
        let topo = &self.eng.topo;
        let disc = &self.prep.disc;
        let ad = to_dof(self.eng, a);
        let mut extra = vec![0.0; topo.cells.len() * disc.nq];
        if let Some(cv) = &self.conv {
            self.convection(cv, a, Some(&mut extra), None);
        }
        let mut out = vec![0.0; topo.cells.len()];
        for (c, nodes) in topo.cells.iter().enumerate() {
            let s = cell_sigma[c];
            if s == 0.0 {
                continue;
            }
            let mut d = [0.0; 6];
            for i in 0..disc.nn {
                let k = topo.dof[nodes[i]];
                if k != NONE {
                    d[i] = self.a0 * ad[k] + self.hist_a[k];
                }
            }
            let (mut num, mut vol) = (0.0, 0.0);
            for q in 0..disc.nq {
                let iq = c * disc.nq + q;
                let nq = &disc.n[iq * disc.nn..iq * disc.nn + disc.nn];
                let e: f64 = (0..disc.nn).map(|i| nq[i] * d[i]).sum::<f64>() + extra[iq];
                num += disc.dv[iq] * e;
                vol += disc.dv[iq];
            }
            if vol > 0.0 {
                out[c] = -s * num / vol;
            }
        }
        out
    }

    /// Eddy-current loss per region (W, full revolution): 2 pi int sigma (DA/Dt)^2 dV with
    /// DA/Dt = a0 A + h_A (the scheme's nodal derivative) plus the moving-mesh term.
    pub fn eddy_loss(&self, a: &[f64], cell_sigma: &[f64], n_regions: usize) -> Vec<f64> {
        let topo = &self.eng.topo;
        let disc = &self.prep.disc;
        let ad = to_dof(self.eng, a);
        let mut out = vec![0.0; n_regions];
        let region = &self.eng.cell_region_public();
        let mut extra = vec![0.0; topo.cells.len() * disc.nq];
        if let Some(cv) = &self.conv {
            self.convection(cv, a, Some(&mut extra), None);
        }
        for (c, nodes) in topo.cells.iter().enumerate() {
            let s = cell_sigma[c];
            if s == 0.0 {
                continue;
            }
            let mut d = [0.0; 6];
            for i in 0..disc.nn {
                let k = topo.dof[nodes[i]];
                if k != NONE {
                    d[i] = self.a0 * ad[k] + self.hist_a[k];
                }
            }
            let mut p = 0.0;
            for q in 0..disc.nq {
                let iq = c * disc.nq + q;
                let nq = &disc.n[iq * disc.nn..iq * disc.nn + disc.nn];
                let e: f64 = (0..disc.nn).map(|i| nq[i] * d[i]).sum::<f64>() + extra[iq];
                p += disc.dv[iq] * s * e * e;
            }
            out[region[c]] += 2.0 * PI * p;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_factor_is_renewed_when_its_contraction_is_poor_or_the_tolerance_is_over_three_kept_iterations_away(
    ) {
        let s = NewtonSettings::default(); // residual_tol 1e-9
        let gref = 1.0;
        // contraction worse than 4x: renewed, kept or new
        assert!(renew_factor(0.3e-4, 1e-4, gref, false, &s));
        assert!(renew_factor(0.3e-4, 1e-4, gref, true, &s));
        // 10x per iteration from 1e-5: 4 more iterations to 1e-9 (> 3): a kept factor is renewed
        assert!(renew_factor(1e-5, 1e-4, gref, false, &s));
        // ... a new one is not (it is the tangent of an earlier iterate of this step)
        assert!(!renew_factor(1e-5, 1e-4, gref, true, &s));
        // 10x from 1e-7: 2 more iterations: kept
        assert!(!renew_factor(1e-7, 1e-6, gref, false, &s));
        // 1000x from 1e-5: 1.33 more iterations: kept
        assert!(!renew_factor(1e-5, 1e-2, gref, false, &s));
        // within the tolerance already: kept
        assert!(!renew_factor(5e-10, 1e-8, gref, false, &s));
        // the reference scales the residual: 1e-5 absolute on gref 1e3 is 1e-8 relative
        assert!(!renew_factor(1e-5, 1e-4, 1e3, false, &s));
    }
}
