//! The spatial error bound of the field at a check: the coarse step's field corrected on the
//! uniform refinement of its mesh (every cell split into four); the outputs' differences,
//! times [`BOUND_SAFETY`], are the bound, as in the magnetostatic two-level bound
//! ([`crate::fem::twolevel`], [`crate::fem::estimate::Estimate::two_level`]).
//!
//! # The correction
//! The step solved g_h(A_h) = f_int(A_h) + M_h q_h - c_h i = 0 on the coarse mesh (q = dA/dt of
//! the scheme). Its field and rate, prolongated exactly (P), leave a residual g_f(P A_h) on the
//! fine mesh (zero against every coarse function). The field at time t carries the spatial
//! error of the whole diffusion since the drive started, not of its last step only: the
//! correction is taken on the operator of one backward-Euler step from rest to t,
//! S_t = K_f + M_f / t (K the magnetostatic tangent at P A_h, M the conductivity mass matrix),
//! whose conductors screen over the diffusion depth the field itself has at t,
//! sqrt(t / (mu sigma)), with the circuit's rank-one term beta c c^T of a voltage drive
//! (beta = 2 pi / (R t), as [`super::field`] eliminates the current; Sherman-Morrison):
//! e = -(S_t + beta c c^T)^-1 g_f(P A_h), one factorization on the fine mesh. (The last step's
//! own operator K + a0 M would screen over its step's depth only, so the estimate would depend
//! on the step size.) Fine-scale error components relax in the conductors within
//! mu sigma h^2 (about 20 us for 50 um cells in the steel), so at the later checks the
//! correction is the quasi-static one of the fine mesh and S_t's history weight matters early
//! only.
//!
//! The differences are the fine level's outputs at P A_h + e against the coarse step's: flux
//! linkage 2 pi c . A, the current through the circuit (on that step i = (V - lambda / t) / R,
//! so its error is -1 / (R t) times the flux linkage's; a current drive prescribes i) and the
//! force on the air-supported field (`Engine::force_air`, the transient's force functional),
//! each relative to its full scale (`super::adapt`, "Full scales").
//!
//! The per-cell indicator (what marking ranks) localises them on the coarse cells: for each
//! output with dual z = (S_t + beta c c^T)^-1 J' on the fine mesh, the curl part of
//! e . S_t z over the four children of a coarse cell (its sum over the mesh is J'(e) up to the
//! mass and circuit terms), plus the energy norm of e there, each relative to its scale.
//!
//! Measured (validation/transient.md section 11): on the prototype's 5 V step the differences
//! at the late checks are within 5 % of the difference between the run and the same run on
//! the uniform refinement of its final mesh. The recovered (ZZ) dual-weighted estimate this
//! replaced was 2-5x below the late-time error there, as the magnetostatic recovered estimate
//! is on P2 meshes (validation/fem.md section 7).

use std::f64::consts::PI;

use super::adapt::{OwnedMotion, Scales};
use super::field::{rank_one_corrected, to_dof, StepDrive};
use super::problem::{MeshMotion, Setup};
use super::state::Candidate;
use super::step::{mesh_state, MeshState, StepHistory};
use crate::fem::element::tangent_tensor;
use crate::fem::engine::Engine;
use crate::fem::estimate::{self as est, BOUND_SAFETY};
use crate::fem::probe::Prolongation;
use crate::fem::system::LinearSolver;
use crate::fem::FemError;
use crate::mesh::{refine::refine_uniform, Mesh};

/// The spatial error bounds of one step, relative to the scales given and absolute
/// ([`BOUND_SAFETY`] times the two-level differences), and the per-cell refinement indicator.
#[derive(Debug, Clone)]
pub(super) struct SpaceEstimate {
    /// Bound on |current error| / current scale (0 for a current drive).
    pub current_rel: f64,
    /// Bound on |flux-linkage error| / flux-linkage scale.
    pub flux_rel: f64,
    /// Bound on |force error| / force scale.
    pub force_rel: f64,
    /// The same three bounds in A, Wb and N (not divided by the scales).
    pub absolute: [f64; 3],
    /// Per cell: the sum of the three outputs' localised relative contributions' magnitudes
    /// and the relative energy-norm term (what marking ranks).
    pub cell: Vec<f64>,
}

impl SpaceEstimate {
    /// The largest of the three relative bounds.
    pub fn worst(&self) -> f64 {
        self.current_rel.max(self.flux_rel).max(self.force_rel)
    }
}

/// The fine level of one epoch's mesh: its uniform refinement, the engine on it, the exact
/// prolongation of node values and the factorization buffers.
pub(super) struct FineCheck {
    motion: OwnedMotion,
    engine: Engine,
    prolong: Prolongation,
    solver: LinearSolver,
}

/// What one check needs of the coarse step besides the candidate: its BDF coefficient and
/// history terms, the drive, the gap velocity and the run's scales.
pub(super) struct CoarseStep<'s> {
    pub(super) a0: f64,
    pub(super) terms: &'s StepHistory,
    pub(super) drive: StepDrive,
    pub(super) dgdt: f64,
    pub(super) scales: Scales,
}

impl FineCheck {
    /// The fine level of `motion` (engines made by `engine_for`).
    pub(super) fn new(
        motion: &MeshMotion,
        engine_for: &dyn Fn(&Mesh) -> Result<Engine, FemError>,
    ) -> Result<FineCheck, FemError> {
        let fine = match motion {
            MeshMotion::Fixed(m) => OwnedMotion::Fixed(refine_uniform(m)),
            MeshMotion::Moving { morph, plate } => OwnedMotion::Moving {
                morph: morph.refined_uniformly(),
                plate: *plate,
            },
        };
        let prolong = Prolongation::between(motion.base(), fine.base()).ok_or_else(|| {
            FemError::Mesh("the uniform refinement is not nested in the transient mesh".into())
        })?;
        let engine = engine_for(fine.base())?;
        let solver = engine.linear_solver();
        Ok(FineCheck {
            motion: fine,
            engine,
            prolong,
            solver,
        })
    }

    /// The two-level estimate of the candidate `cand` of the coarse step `step` at the travel
    /// `mesh_x` (see the module docs).
    pub(super) fn estimate(
        &mut self,
        setup: &Setup,
        mesh_x: f64,
        cand: &Candidate,
        step: &CoarseStep,
    ) -> Result<SpaceEstimate, FemError> {
        let p = setup.p;
        let mesh = self.motion.motion().mesh_at(mesh_x)?;
        let st = mesh_state(&self.engine, &mesh, &p.sigma_s_per_m, &p.region_motion)?;
        let pa = self.prolong.apply(&cand.level.a);
        let t = cand.level.t;
        let (mut g, op) = self.operator(setup, &st, &pa, step, t)?;
        g.iter_mut().for_each(|x| *x = -*x);
        self.solver.solve(&mut g);
        op.apply(st.prep.unit_load(), &mut g);
        let eng = &self.engine;
        let e = eng.topo.nodal(&g);
        let corrected: Vec<f64> = pa.iter().zip(&e).map(|(a, d)| a + d).collect();
        let d_lambda = eng.flux_linkage(&st.prep, &corrected) - cand.level.lambda;
        let d_force = eng.force_air(&st.prep, &corrected) - cand.force;
        // duals of flux linkage and force on the fine level
        let mut zl: Vec<f64> = op.u.iter().map(|x| 2.0 * PI * x).collect();
        op.apply(st.prep.unit_load(), &mut zl);
        let data = eng.cell_data_public();
        let mut zf =
            est::force_gradient(&eng.topo, &st.prep.disc, &data, &pa, st.prep.air_weight());
        zf.iter_mut().for_each(|x| *x *= 2.0 * PI);
        self.solver.solve(&mut zf);
        op.apply(st.prep.unit_load(), &mut zf);
        let (zl, zf) = (eng.topo.nodal(&zl), eng.topo.nodal(&zf));
        let local = self.localised(&st.prep, &pa, [&e, &zl, &zf], setup.eng.topo.cells.len());
        let di_dl = match step.drive {
            StepDrive::Voltage { r, .. } => 1.0 / (r * t),
            StepDrive::Current(_) => 0.0,
        };
        Ok(estimate_of(d_lambda, d_force, di_dl, step.scales, &local))
    }

    /// The fine residual of the prolongated step at the field `pa` (nodal) with the mesh state
    /// `st`, and S_t = K + M / t factorized into the solver with its circuit correction.
    fn operator(
        &mut self,
        setup: &Setup,
        st: &MeshState,
        pa: &[f64],
        step: &CoarseStep,
        t: f64,
    ) -> Result<(Vec<f64>, Bordered), FemError> {
        let eng = &self.engine;
        let hist = StepHistory {
            a: to_dof(
                eng,
                &self.prolong.apply(&setup.eng.topo.nodal(&step.terms.a)),
            ),
            lambda: step.terms.lambda,
            x: step.terms.x,
            v: step.terms.v,
        };
        let sd = st.step_data(eng, step.a0, &hist, setup.i_scale, step.dgdt);
        let g = sd.residual(pa, step.drive, Some(&mut self.solver.values));
        for (v, m) in self.solver.values.iter_mut().zip(&st.mass) {
            *v += m / t;
        }
        self.solver.factorize(&eng.topo)?;
        let c = st.prep.unit_load();
        let mut u = c.to_vec();
        self.solver.solve(&mut u);
        let beta = match step.drive {
            StepDrive::Voltage { r, .. } => 2.0 * PI / (r * t),
            StepDrive::Current(_) => 0.0,
        };
        Ok((g, Bordered { u, beta }))
    }

    /// Per coarse cell, over its children: the energy norm of `e` and the curl parts of
    /// e . S z for the duals `zl` and `zf`; and the total energy of the field `a`.
    fn localised(
        &self,
        prep: &crate::fem::engine::Prepared,
        a: &[f64],
        [e, zl, zf]: [&[f64]; 3],
        n_coarse: usize,
    ) -> Local {
        let eng = &self.engine;
        let data = eng.cell_data_public();
        let disc = &prep.disc;
        let mut out = Local {
            energy: vec![0.0; n_coarse],
            flux: vec![0.0; n_coarse],
            force: vec![0.0; n_coarse],
            field_energy: 0.0,
        };
        for (c, nodes) in eng.topo.cells.iter().enumerate() {
            let law = &data.laws[data.cell_law[c]];
            let k = self.prolong.parent[c];
            for q in 0..disc.nq {
                let iq = c * disc.nq + q;
                let dv = disc.dv[iq];
                let b = disc.field_at(iq, &nodes[..], a);
                let (nu, nu_d) = law.reluctivity(b[0].hypot(b[1]));
                let tt = tangent_tensor(b, nu, nu_d);
                let form = |x: [f64; 2], y: [f64; 2]| {
                    x[0] * (tt[0] * y[0] + tt[1] * y[1]) + x[1] * (tt[1] * y[0] + tt[2] * y[1])
                };
                let be = disc.field_at(iq, &nodes[..], e);
                out.energy[k] += dv * form(be, be);
                out.flux[k] += dv * form(be, disc.field_at(iq, &nodes[..], zl));
                out.force[k] += dv * form(be, disc.field_at(iq, &nodes[..], zf));
                out.field_energy += dv * form(b, b);
            }
        }
        out
    }
}

/// The circuit's rank-one term of a voltage drive (beta 0 for a current drive), with
/// u = S^-1 c.
struct Bordered {
    u: Vec<f64>,
    beta: f64,
}

impl Bordered {
    /// `w` = S^-1 rhs becomes (S + beta c c^T)^-1 rhs ([`rank_one_corrected`]).
    fn apply(&self, c: &[f64], w: &mut [f64]) {
        rank_one_corrected(c, &self.u, self.beta, w);
    }
}

/// Per coarse cell: the energy norm of the correction and its dual-weighted parts.
struct Local {
    energy: Vec<f64>,
    flux: Vec<f64>,
    force: Vec<f64>,
    field_energy: f64,
}

/// The bounds, absolute and relative to `scales` ([`BOUND_SAFETY`] times the differences
/// `d_lambda` (Wb) and `d_force` (N); the current's through `di_dl`, A/Wb) and the marking
/// indicator.
fn estimate_of(
    d_lambda: f64,
    d_force: f64,
    di_dl: f64,
    scales: Scales,
    local: &Local,
) -> SpaceEstimate {
    let pos = |x: f64| x.abs().max(f64::MIN_POSITIVE);
    let (si, sl, sf) = (
        pos(scales.current_a),
        pos(scales.flux_wb),
        pos(scales.force_n),
    );
    let energy = pos(local.field_energy);
    let cell = (0..local.energy.len())
        .map(|k| {
            local.energy[k] / energy
                + local.flux[k].abs() / sl
                + di_dl * local.flux[k].abs() / si
                + local.force[k].abs() / sf
        })
        .collect();
    let absolute = [
        BOUND_SAFETY * di_dl * d_lambda.abs(),
        BOUND_SAFETY * d_lambda.abs(),
        BOUND_SAFETY * d_force.abs(),
    ];
    SpaceEstimate {
        current_rel: absolute[0] / si,
        flux_rel: absolute[1] / sl,
        force_rel: absolute[2] / sf,
        absolute,
        cell,
    }
}
