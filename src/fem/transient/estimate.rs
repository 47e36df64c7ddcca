//! The spatial error estimate of the field at one time: goal-oriented (dual-weighted residual
//! with recovered fields, as [`crate::fem::estimate`]) for the coil current, the flux linkage
//! and the force.
//!
//! # The error representation
//! The field at time t carries the spatial error of the whole diffusion since the drive started,
//! not of its last step only. Its dual is taken on the operator of one backward-Euler step from
//! rest to t: S_t = K + M / t (K the magnetostatic tangent at the field, M the conductivity mass
//! matrix), whose conductors screen the dual over the diffusion depth the field itself has at t,
//! sqrt(t / (mu sigma)); plus, for a voltage drive, the circuit's rank-one term beta c c^T,
//! beta = 2 pi / (R t) (as [`super::field`] eliminates the current). (The last step's own
//! operator K + a0 M would screen over its step's depth only, so its estimate would depend on
//! the step size: measured, it dropped 100-fold on a short step landing on a check time.)
//! For a functional J of the field the dual z solves (S_t + beta c c^T) z = J', and to first
//! order J(A) - J(A_h) = (S_t e, z - z_h). Its curl part is estimated as in the magnetostatic
//! case by the recovered fields, sum_K int (B* - B_h) . T_h (C* - C_h) dV with C = curl z; the
//! mass part int sigma e (z - z_h) / t is of one order higher in h (values, not curls) and left
//! out.
//! * Flux linkage lambda = 2 pi c . A: z_lambda = 2 pi S_t^-1 c / (1 + beta c . S_t^-1 c)
//!   (Sherman-Morrison on the bordered system; current drive: beta = 0).
//! * Current (voltage drive): on that step i = (V - lambda / t) / R, so the current's error is
//!   -1 / (R t) times the flux linkage's (for t R / L << 1 this is -i dL / L, the current a
//!   wrong inductance gives; for t R / L >> 1 it vanishes with the steady current V / R). A
//!   current drive prescribes i.
//! * Force (virtual work on the air-supported field `Prepared::air_weight`, the transient's
//!   force functional): z_F from the force's gradient, plus the exact quadratic remainder in
//!   the air cells where that field varies ([`crate::fem::estimate::force_quadratic_term`]).
//!
//! S_t gets its own numeric factorization (the tangent assembled at the field, M / t added):
//! one per check. At late times (M / t small against K) the estimate becomes the
//! magnetostatic one of the same field.

use std::f64::consts::PI;

use super::field::StepDrive;
use crate::fem::engine::{Engine, Prepared};
use crate::fem::estimate as est;
use crate::fem::system::{assemble, LinearSolver};
use crate::fem::FemError;

/// Estimated spatial errors of one step, relative to the scales given, and the per-cell
/// refinement indicator.
#[derive(Debug, Clone)]
pub(super) struct SpaceEstimate {
    /// |estimated current error| / current scale (0 for a current drive).
    pub current_rel: f64,
    /// |estimated flux-linkage error| / flux-linkage scale.
    pub flux_rel: f64,
    /// |estimated force error| / force scale.
    pub force_rel: f64,
    /// Per cell: the sum of the three relative contributions' magnitudes and the relative
    /// energy-norm term (what marking ranks).
    pub cell: Vec<f64>,
}

impl SpaceEstimate {
    /// The largest of the three relative estimates.
    pub fn worst(&self) -> f64 {
        self.current_rel.max(self.flux_rel).max(self.force_rel)
    }
}

/// Reference magnitudes of the step's outputs (the run's maxima so far, this step included).
#[derive(Debug, Clone, Copy)]
pub(super) struct Scales {
    /// Current, A.
    pub current_a: f64,
    /// Flux linkage, Wb.
    pub flux_wb: f64,
    /// Force, N.
    pub force_n: f64,
}

/// Nodal values of a dof vector (0 at constrained nodes).
fn to_nodes(eng: &Engine, x: &[f64]) -> Vec<f64> {
    eng.topo
        .dof
        .iter()
        .map(|&d| if d == usize::MAX { 0.0 } else { x[d] })
        .collect()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The estimate of the nodal field `a` at time `t_s` (s) under `drive` on the mesh of `prep`
/// with conductivity mass matrix `mass`; `solver` receives the factor of S_t (the caller's kept
/// factor is gone afterwards).
#[allow(clippy::too_many_arguments)]
pub(super) fn estimate_step(
    eng: &Engine,
    prep: &Prepared,
    mass: &[f64],
    a: &[f64],
    t_s: f64,
    drive: StepDrive,
    scales: Scales,
    solver: &mut LinearSolver,
) -> Result<SpaceEstimate, FemError> {
    let data = eng.cell_data_public();
    let (topo, disc) = (&eng.topo, &prep.disc);
    let nr = eng.region_names().len();
    let recover = |x: &[f64]| {
        est::recover(
            topo,
            prep.points(),
            eng.cell_region_public(),
            &disc.cell_area,
            nr,
            x,
        )
    };
    let a0 = 1.0 / t_s;
    assemble(topo, disc, &data, a, Some(&mut solver.values));
    for (v, m) in solver.values.iter_mut().zip(mass) {
        *v += a0 * m;
    }
    solver.factorize(topo)?;
    let c = prep.unit_load();
    let mut u = c.to_vec();
    solver.solve(&mut u);
    let beta = match drive {
        StepDrive::Voltage { r, .. } => 2.0 * PI * a0 / r,
        StepDrive::Current(_) => 0.0,
    };
    let cu = dot(c, &u);
    // the bordered operator's inverse applied to a load w = S^-1 rhs (Sherman-Morrison)
    let bordered = |w: Vec<f64>| -> Vec<f64> {
        if beta == 0.0 {
            return w;
        }
        let s = beta * dot(c, &w) / (1.0 + beta * cu);
        w.iter().zip(&u).map(|(w, u)| w - s * u).collect()
    };
    let rec_a = recover(a);
    let eta2 = est::dual_weighted(topo, disc, &data, a, &rec_a, a, &rec_a);
    let energy = est::energy_scale(topo, disc, &data, a).powi(2);
    // flux linkage
    let z_l = to_nodes(eng, &bordered(u.iter().map(|x| 2.0 * PI * x).collect()));
    let w_l = est::dual_weighted(topo, disc, &data, a, &rec_a, &z_l, &recover(&z_l));
    // force
    let mut g = est::force_gradient(topo, disc, &data, a, prep.air_weight());
    g.iter_mut().for_each(|x| *x *= 2.0 * PI);
    solver.solve(&mut g);
    let z_f = to_nodes(eng, &bordered(g));
    let w_f = est::dual_weighted(topo, disc, &data, a, &rec_a, &z_f, &recover(&z_f));
    let q = 2.0 * PI * est::force_quadratic_term(topo, disc, &data, a, &rec_a, prep.air_weight());
    Ok(relative_estimate(
        (drive, a0),
        scales,
        (&eta2, energy),
        (&w_l, &w_f, q),
    ))
}

/// The step's relative estimates from its indicators: the energy norm's `eta2` (per cell, over
/// `energy`), the flux linkage's dual-weighted `w_l`, the force's `w_f` with its quadratic
/// term `q`, each over its scale; the current's from the flux linkage's through the circuit
/// (a voltage drive: dI = dlambda / (r dt), `a0` = 1/dt).
fn relative_estimate(
    (drive, a0): (StepDrive, f64),
    scales: Scales,
    (eta2, energy): (&[f64], f64),
    (w_l, w_f, q): (&[f64], &[f64], f64),
) -> SpaceEstimate {
    // the current's sensitivity to the step's flux-linkage error
    let di_dl = match drive {
        StepDrive::Voltage { r, .. } => a0 / r,
        StepDrive::Current(_) => 0.0,
    };
    let pos = |x: f64| x.abs().max(f64::MIN_POSITIVE);
    let (si, sl, sf) = (
        pos(scales.current_a),
        pos(scales.flux_wb),
        pos(scales.force_n),
    );
    let d_l: f64 = w_l.iter().sum();
    let d_f: f64 = w_f.iter().sum::<f64>() + q;
    let cell = (0..eta2.len())
        .map(|k| {
            eta2[k].abs() / pos(energy)
                + w_l[k].abs() / sl
                + di_dl * w_l[k].abs() / si
                + w_f[k].abs() / sf
        })
        .collect();
    SpaceEstimate {
        current_rel: di_dl * d_l.abs() / si,
        flux_rel: d_l.abs() / sl,
        force_rel: d_f.abs() / sf,
        cell,
    }
}
