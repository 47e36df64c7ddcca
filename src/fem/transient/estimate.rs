//! The spatial error estimate of one accepted time step: goal-oriented (dual-weighted residual
//! with recovered fields, as [`crate::fem::estimate`]) for the coil current, the flux linkage
//! and the force, on the step's own operator.
//!
//! # The step's error representation
//! A step of the scheme solves g(A) = f_int(A) + M (a0 A + h_A) - c i = 0 with the history h_A
//! given; its Newton operator is S = K + a0 M (K the magnetostatic tangent, M the conductivity
//! mass matrix) plus, for a voltage drive, the circuit's rank-one term beta c c^T,
//! beta = 2 pi a0 / R ([`super::field`]). For a functional J of the step's field the dual z
//! solves the same operator, (S + beta c c^T) z = J', and to first order
//! J(A) - J(A_h) = (S e, z - z_h). Its curl part is estimated as in the magnetostatic case by
//! the recovered fields, sum_K int (B* - B_h) . T_h (C* - C_h) dV with C = curl z; the mass
//! part a0 int sigma e (z - z_h) is of one order higher in h (values, not curls) and left out.
//! * Flux linkage lambda = 2 pi c . A: z_lambda = 2 pi S^-1 c / (1 + beta c . S^-1 c) (the
//!   Sherman-Morrison solution of the bordered system; current drive: beta = 0).
//! * Current (voltage drive): i = (V - a0 lambda - h_lambda) / R, so the step's current error
//!   is -(a0 / R) times its flux-linkage error. A current drive prescribes i.
//! * Force (virtual work): z_F from the force's gradient, plus the exact quadratic remainder
//!   in the gap layers ([`crate::fem::estimate::force_quadratic_term`]).
//!
//! The duals use the step's kept Cholesky factor of S (the one Newton used last: two triangular
//! solves each). At large steps (a0 M small against K) the estimate becomes the magnetostatic
//! one of the same field; at small steps the duals are confined to the skin layer of one step,
//! sqrt(dt / (mu sigma)) deep, where the step's residual lives.
//!
//! This weighs the residual of the current step only: the error carried in from earlier steps
//! (the field of the conductors) is not part of the estimate. The run controls it by checking
//! at times that grow geometrically and recomputing from the last passed check after a
//! refinement (`super::adapt`), so every step from there on is solved on a mesh that passed.

use std::f64::consts::PI;

use super::field::StepDrive;
use crate::fem::engine::{Engine, Prepared};
use crate::fem::estimate as est;
use crate::fem::system::LinearSolver;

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

/// The estimate of the step whose converged nodal field is `a`, with BDF coefficient `a0`
/// (1/s) and drive `drive`, on the mesh of `prep`; `solver` holds the factor of S.
pub(super) fn estimate_step(
    eng: &Engine,
    prep: &Prepared,
    a: &[f64],
    a0: f64,
    drive: StepDrive,
    scales: Scales,
    solver: &mut LinearSolver,
) -> SpaceEstimate {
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
    let mut g = est::force_gradient(topo, disc, &data, a, prep.gap_velocity());
    g.iter_mut().for_each(|x| *x *= 2.0 * PI);
    solver.solve(&mut g);
    let z_f = to_nodes(eng, &bordered(g));
    let w_f = est::dual_weighted(topo, disc, &data, a, &rec_a, &z_f, &recover(&z_f));
    let q = 2.0 * PI * est::force_quadratic_term(topo, disc, &data, a, &rec_a, prep.gap_velocity());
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
