//! The two-level companion of a mesh: its uniform refinement (every cell split into four,
//! [`crate::mesh::refine::refine_uniform`]), the engine on it, and the exact prolongation of
//! fields from the mesh onto it ([`super::probe::Prolongation`]).

use super::engine::{Engine, FineSolve, Prepared};
use super::probe::Prolongation;
use super::FemError;
use crate::mesh::MorphableMesh;

/// The fine solve's Newton may leave this many times the coarse solve's share of the target
/// in the functionals (it only estimates the coarse error; the bound adds its tolerance).
pub const FINE_NEWTON_FACTOR: f64 = 10.0;

/// A mesh's uniform refinement with its engine and the prolongation onto it.
pub struct FineLevel {
    /// The uniformly refined morphable mesh.
    pub morph: MorphableMesh,
    /// The engine on it (same model, far field and Newton settings as the coarse one).
    pub engine: Engine,
    /// Coarse fields onto the fine mesh.
    pub prolong: Prolongation,
}

impl FineLevel {
    /// The fine level of the morphable mesh `coarse` solved by `engine`.
    pub fn new(coarse: &MorphableMesh, engine: &Engine) -> Result<FineLevel, FemError> {
        let morph = coarse.refined_uniformly();
        let prolong = Prolongation::between(&coarse.base, &morph.base).ok_or_else(|| {
            FemError::Mesh("the uniform refinement is not nested in its mesh".into())
        })?;
        let newton = super::NewtonSettings {
            error_tol: engine.newton.error_tol.map(|t| t * FINE_NEWTON_FACTOR),
            ..engine.newton
        };
        let mut fine = Engine::new(&morph.base, engine.model.clone(), engine.topo.outer, newton)?;
        fine.recovered_estimate = false;
        fine.set_region_materials(engine.region_materials().to_vec());
        Ok(FineLevel {
            morph,
            engine: fine,
            prolong,
        })
    }

    /// The fine mesh's quadrature data at gap `gap_m`.
    pub fn prepare(&self, gap_m: f64) -> Result<Prepared, FemError> {
        self.engine.prepare(&self.morph.at_gap(gap_m)?)
    }
}

/// The derivative of the per-radian force integrand phi = gv_z (w - H_r B_r) + gv_r H_z B_r
/// with respect to B, at B (reluctivity nu, differential nu_d).
fn dphi(b: [f64; 2], nu: f64, nu_d: f64, gv: [f64; 2]) -> [f64; 2] {
    let t = super::element::tangent_tensor(b, nu, nu_d);
    let h = [nu * b[0], nu * b[1]];
    let d_hrbr = [b[0] * t[0] + h[0], b[0] * t[1]];
    let d_hzbr = [b[0] * t[1] + h[1], b[0] * t[2]];
    [
        gv[1] * (h[0] - d_hrbr[0]) + gv[0] * d_hzbr[0],
        gv[1] * (h[1] - d_hrbr[1]) + gv[0] * d_hzbr[1],
    ]
}

/// The force integrand phi at B.
fn phi(law: &crate::materials::MagneticLaw, b: [f64; 2], gv: [f64; 2]) -> f64 {
    let bm = (b[0] * b[0] + b[1] * b[1]).sqrt();
    let (nu, _) = law.reluctivity(bm);
    let w = law.energy_density(bm);
    gv[1] * (w - nu * b[0] * b[0]) + gv[0] * nu * b[1] * b[0]
}

impl FineLevel {
    /// Solves the fine problem at `current_a` from the prolongated coarse solution `coarse`
    /// (on `coarse_engine` with `coarse_prep`; `coarse_solver` holds its factorized tangent),
    /// with the fine quadrature data `prep` and factorization buffers `solver`. The shares of
    /// the differences per coarse cell K are the dual-weighted terms
    /// sum over the fine cells c of K of int_c (H(B_f) - H(B_Ph)) . (C_f - C_Ph) dV, C the
    /// curl of each functional's dual (flux linkage: 2 pi dA/dI; force: K^-1 dF/dA, on each
    /// mesh with its own factorized tangent), Ph the prolongated coarse fields; the force adds
    /// its remainder F(A_f) - F(P A_h) - F'(A_f)(A_f - P A_h) in the gap cells. Their sum is
    /// J_f - J_h to second order (coarse Galerkin orthogonality removes C_Ph).
    #[allow(clippy::too_many_arguments)] // both levels' problem, field and solver
    pub fn solve(
        &self,
        prep: &Prepared,
        current_a: f64,
        coarse_engine: &Engine,
        coarse_prep: &Prepared,
        coarse: &super::engine::Solution,
        coarse_solver: &mut super::system::LinearSolver,
        solver: &mut super::system::LinearSolver,
    ) -> Result<FineSolve, FemError> {
        use std::f64::consts::PI;
        let eng = &self.engine;
        let start = self.prolong.apply(&coarse.a_phi);
        let (a, newton) = eng.solve_field(prep, current_a, Some(&start), solver)?;
        let force_n = eng.force_vw(prep, &a);
        let flux_linkage_wb = eng.flux_linkage(prep, &a);
        // duals: fine with the fine factorization, coarse with the coarse one, prolongated
        let data = eng.cell_data_public();
        let (topo, disc) = (&eng.topo, &prep.disc);
        let (zl, zf) = self.fine_duals(prep, &a, solver);
        let (czl, czf) = self.coarse_duals(coarse_engine, coarse_prep, coarse, coarse_solver);
        let n_coarse = coarse_engine.topo.cells.len();
        let mut force_share = vec![0.0; n_coarse];
        let mut flux_share = vec![0.0; n_coarse];
        let (mut e2, mut u2) = (0.0, 0.0);
        for (c, nodes) in topo.cells.iter().enumerate() {
            let law = &data.laws[data.cell_law[c]];
            let gv = super::post::weight_gradient(disc, nodes, c, prep.gap_velocity());
            let (mut tf, mut tl) = (0.0, 0.0);
            for q in 0..disc.nq {
                let iq = c * disc.nq + q;
                let dv = disc.dv[iq];
                let b = disc.field_at(iq, &nodes[..], &a);
                let bh = disc.field_at(iq, &nodes[..], &start);
                let d = [b[0] - bh[0], b[1] - bh[1]];
                let (bm, bhm) = (b[0].hypot(b[1]), bh[0].hypot(bh[1]));
                let ((nu, nu_d), (nuh, _)) = (law.reluctivity(bm), law.reluctivity(bhm));
                let t = super::element::tangent_tensor(b, nu, nu_d);
                e2 +=
                    dv * (d[0] * (t[0] * d[0] + t[1] * d[1]) + d[1] * (t[1] * d[0] + t[2] * d[1]));
                u2 +=
                    dv * (b[0] * (t[0] * b[0] + t[1] * b[1]) + b[1] * (t[1] * b[0] + t[2] * b[1]));
                // H(B_f) - H(B_Ph): the secant form of T d, exact where the law is linear
                let dh = [nu * b[0] - nuh * bh[0], nu * b[1] - nuh * bh[1]];
                let dot = |x: [f64; 2], y: [f64; 2]| dh[0] * (x[0] - y[0]) + dh[1] * (x[1] - y[1]);
                let on = |z: &[f64]| disc.field_at(iq, &nodes[..], z);
                tl += dv * dot(on(&zl), on(&czl));
                tf += dv * dot(on(&zf), on(&czf));
                if gv[0] != 0.0 || gv[1] != 0.0 {
                    // the force's remainder F(A_f) - F(P A_h) - F'(A_f)(A_f - P A_h)
                    let g = dphi(b, nu, nu_d, gv);
                    let rem = phi(law, b, gv) - phi(law, bh, gv) - (g[0] * d[0] + g[1] * d[1]);
                    tf += 2.0 * PI * dv * rem;
                }
            }
            let k = self.prolong.parent[c];
            force_share[k] += tf;
            flux_share[k] += tl;
        }
        let energy_rel = if u2 > 0.0 { (e2 / u2).sqrt() } else { 0.0 };
        Ok(FineSolve {
            force_n,
            flux_linkage_wb,
            a_phi: a,
            newton,
            force_share,
            flux_share,
            energy_rel,
        })
    }

    /// The fine level's duals at its solution `a` (nodal), with its factorization in
    /// `solver`: flux linkage 2 pi K^-1 u and force K^-1 2 pi dF/dA.
    fn fine_duals(
        &self,
        prep: &Prepared,
        a: &[f64],
        solver: &mut super::system::LinearSolver,
    ) -> (Vec<f64>, Vec<f64>) {
        use std::f64::consts::PI;
        let eng = &self.engine;
        let data = eng.cell_data_public();
        let (topo, disc) = (&eng.topo, &prep.disc);
        let mut zl = prep
            .unit_load()
            .iter()
            .map(|u| 2.0 * PI * u)
            .collect::<Vec<_>>();
        solver.solve(&mut zl);
        let mut zf = super::estimate::force_gradient(topo, disc, &data, a, prep.gap_velocity());
        zf.iter_mut().for_each(|x| *x *= 2.0 * PI);
        solver.solve(&mut zf);
        (topo.nodal(&zl), topo.nodal(&zf))
    }

    /// The coarse solve's duals prolongated to the fine mesh: flux linkage 2 pi dA/dI and force
    /// K_h^-1 2 pi dF/dA (the coarse factorization in `coarse_solver`).
    fn coarse_duals(
        &self,
        coarse_engine: &Engine,
        coarse_prep: &Prepared,
        coarse: &super::engine::Solution,
        coarse_solver: &mut super::system::LinearSolver,
    ) -> (Vec<f64>, Vec<f64>) {
        use std::f64::consts::PI;
        let cdata = coarse_engine.cell_data_public();
        let ctopo = &coarse_engine.topo;
        let mut czf = super::estimate::force_gradient(
            ctopo,
            &coarse_prep.disc,
            &cdata,
            &coarse.a_phi,
            coarse_prep.gap_velocity(),
        );
        czf.iter_mut().for_each(|x| *x *= 2.0 * PI);
        coarse_solver.solve(&mut czf);
        let czf = self.prolong.apply(&ctopo.nodal(&czf));
        let czl: Vec<f64> = coarse.da_di.iter().map(|x| 2.0 * PI * x).collect();
        let czl = self.prolong.apply(&czl);
        (czl, czf)
    }
}
