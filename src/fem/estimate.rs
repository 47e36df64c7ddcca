//! A posteriori error estimates of a solve: flux recovery (Zienkiewicz-Zhu) and goal-oriented
//! (dual-weighted) estimates of the force and the flux linkage.
//!
//! # Recovery
//! B_h = curl(A_h e_phi) is discontinuous between cells. The recovered field B* is the
//! continuous (per material region) field of the same element order whose nodal values are the
//! area-weighted averages of the B_h of the cells of that region sharing the node (vertices and,
//! for P2, edge midpoints). Nodes on a material interface get one value per region, so B* keeps
//! the jump of B_t across steel/air faces. B* - B_h is the estimate of B - B_h (Zienkiewicz and
//! Zhu 1987; the same averaging as deal.II's `DerivativeApproximation`).
//!
//! # Energy norm
//! eta^2 = sum_K int_K (B* - B_h) . T_h (B* - B_h) dV, T_h = nu I + (nu_d - nu) b b^T the tangent
//! reluctivity at B_h (nu for linear materials): the estimate of the error in the energy norm.
//! Its per-cell terms, with those of the two goal-oriented estimates below, make the refinement
//! indicator [`crate::fem::Solution::cell_indicator`].
//!
//! # Goal-oriented estimates (dual-weighted residual with recovered duals)
//! For a functional J(A) with derivative J'(A_h), the dual z solves the tangent problem
//! K z = J'(A_h) (the factorization of the last Newton step serves it: one triangular solve).
//! To first order J(A) - J(A_h) = J'(A_h)\[e\] = (K e, z) = (K e, z - z_h) (Galerkin
//! orthogonality), estimated by int (B* - B_h) . T_h (C* - C_h) dV with C = curl z and C* its
//! recovery (cf. Becker and Rannacher 2001; recovery-based duals as in Gonzalez-Estrada et al.
//! 2014).
//! * Flux linkage lambda = 2 pi u . A (u the coil's unit load): z = 2 pi dA/dI, which the solve
//!   computes anyway for the incremental inductance. For linear materials z is proportional to A
//!   and the estimate is exactly (2 pi / I) eta^2: lambda is the compliance and
//!   lambda - lambda_h = (2 pi / I) ||e||^2 >= 0 exactly (Galerkin orthogonality).
//! * Force (virtual work on the field V, `Mesh::gap_velocity`): F = 2 pi int phi(B, grad V) dV,
//!   phi = dVz/dz (w - H_r B_r) + dVz/dr H_z B_r. grad V is non-zero only in the stretching gap
//!   layers, which are air (linear), where phi is quadratic in B: F(A) - F(A_h) = F'(A_h)\[e\] +
//!   2 pi Q(B - B_h) exactly, Q the quadratic part. Both terms are estimated with B* - B_h.
//!
//! Estimates are signed (estimated true minus computed), relative to the computed value.

use super::element::{affine, curl_basis, nodes_per_cell, shape, tangent_tensor};
use super::post::weight_gradient;
use super::system::{CellData, Discretization, Topology};
use crate::mesh::Order;

/// Barycentric coordinates of the P2 nodes (vertices, then midpoints of (0,1), (1,2), (2,0)).
const NODE_L: [[f64; 3]; 6] = [
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [0.5, 0.5, 0.0],
    [0.0, 0.5, 0.5],
    [0.5, 0.0, 0.5],
];

/// The recovered field: per cell, B* at its nodes (T, or the curl of any other nodal field).
pub struct Recovered {
    /// Per cell, the recovered (B_r, B_z) at its 3 or 6 nodes (vertices, then edge midpoints).
    pub nodal: Vec<[[f64; 2]; 6]>,
}

/// curl(a) at the nodes of cell `nodes` (vertex coordinates from `points`); on the axis
/// (r = 0) the limit B_z = 2 dA/dr is used (A = 0 there).
fn curl_at_nodes(
    order: Order,
    points: &[[f64; 2]],
    nodes: &[usize; 6],
    a: &[f64],
) -> [[f64; 2]; 6] {
    let nn = nodes_per_cell(order);
    let v = [points[nodes[0]], points[nodes[1]], points[nodes[2]]];
    let (_, gl) = affine(&v);
    let mut out = [[0.0; 2]; 6];
    let mut n = [0.0; 6];
    let mut dn = [[0.0; 2]; 6];
    for k in 0..nn {
        let l = &NODE_L[k];
        shape(order, l, &gl, &mut n[..nn], &mut dn[..nn]);
        let r = l[0] * v[0][0] + l[1] * v[1][0] + l[2] * v[2][0];
        let mut b = [0.0; 2];
        for i in 0..nn {
            let ai = a[nodes[i]];
            if r > 0.0 {
                let cb = curl_basis(n[i], dn[i], r);
                b[0] += ai * cb[0];
                b[1] += ai * cb[1];
            } else {
                b[0] -= ai * dn[i][1];
                b[1] += 2.0 * ai * dn[i][0];
            }
        }
        out[k] = b;
    }
    out
}

/// Recovers curl(a) by area-weighted nodal averaging within each region (see the module docs).
pub fn recover(
    topo: &Topology,
    points: &[[f64; 2]],
    cell_region: &[usize],
    cell_area: &[f64],
    n_regions: usize,
    a: &[f64],
) -> Recovered {
    let nn = nodes_per_cell(topo.order);
    let nr = n_regions.max(1);
    let mut acc = vec![[0.0f64; 3]; topo.n_nodes * nr];
    for (c, nodes) in topo.cells.iter().enumerate() {
        let b = curl_at_nodes(topo.order, points, nodes, a);
        let w = cell_area[c];
        for k in 0..nn {
            let s = &mut acc[nodes[k] * nr + cell_region[c]];
            s[0] += w * b[k][0];
            s[1] += w * b[k][1];
            s[2] += w;
        }
    }
    let nodal = topo
        .cells
        .iter()
        .enumerate()
        .map(|(c, nodes)| {
            let mut out = [[0.0; 2]; 6];
            for k in 0..nn {
                let s = acc[nodes[k] * nr + cell_region[c]];
                out[k] = [s[0] / s[2], s[1] / s[2]];
            }
            out
        })
        .collect();
    Recovered { nodal }
}

impl Recovered {
    /// B* at quadrature point `q` of cell `c`.
    #[inline]
    fn at(&self, disc: &Discretization, c: usize, q: usize) -> [f64; 2] {
        let iq = c * disc.nq + q;
        let n = &disc.n[iq * disc.nn..iq * disc.nn + disc.nn];
        let nod = &self.nodal[c];
        let mut b = [0.0; 2];
        for i in 0..disc.nn {
            b[0] += n[i] * nod[i][0];
            b[1] += n[i] * nod[i][1];
        }
        b
    }
}

/// Per-cell integrals of (B* - B_h) . T_h (C* - C_h), per radian (J/A per radian for the flux
/// dual, J for the energy), with T_h the tangent reluctivity at the primal B_h.
pub fn dual_weighted(
    topo: &Topology,
    disc: &Discretization,
    data: &CellData,
    a: &[f64],
    rec_a: &Recovered,
    z: &[f64],
    rec_z: &Recovered,
) -> Vec<f64> {
    topo.cells
        .iter()
        .enumerate()
        .map(|(c, nodes)| {
            let law = &data.laws[data.cell_law[c]];
            let mut s = 0.0;
            for q in 0..disc.nq {
                let iq = c * disc.nq + q;
                let b = disc.field_at(iq, &nodes[..], a);
                let bz = disc.field_at(iq, &nodes[..], z);
                let bs = rec_a.at(disc, c, q);
                let cs = rec_z.at(disc, c, q);
                let bm = (b[0] * b[0] + b[1] * b[1]).sqrt();
                let (nu, nu_d) = law.reluctivity(bm);
                let t = tangent_tensor(b, nu, nu_d);
                let d = [bs[0] - b[0], bs[1] - b[1]];
                let e = [cs[0] - bz[0], cs[1] - bz[1]];
                s += disc.dv[iq]
                    * (d[0] * (t[0] * e[0] + t[1] * e[1]) + d[1] * (t[1] * e[0] + t[2] * e[1]));
            }
            s
        })
        .collect()
}

/// d phi / dB of the virtual-work integrand phi = gv_z (w - H_r B_r) + gv_r H_z B_r.
fn dphi_db(b: [f64; 2], nu: f64, nu_d: f64, gv: [f64; 2]) -> [f64; 2] {
    let t = tangent_tensor(b, nu, nu_d);
    let h = [nu * b[0], nu * b[1]];
    // d(H_r B_r)/dB = B_r T[r,:] + H_r e_r;  d(H_z B_r)/dB = B_r T[z,:] + H_z e_r
    let d_hrbr = [b[0] * t[0] + h[0], b[0] * t[1]];
    let d_hzbr = [b[0] * t[1] + h[1], b[0] * t[2]];
    [
        gv[1] * (h[0] - d_hrbr[0]) + gv[0] * d_hzbr[0],
        gv[1] * (h[1] - d_hrbr[1]) + gv[0] * d_hzbr[1],
    ]
}

/// The derivative of the per-radian virtual-work force integral int phi dV (see the module
/// docs) with respect to the dofs: the load of the force's dual problem.
pub fn force_gradient(
    topo: &Topology,
    disc: &Discretization,
    data: &CellData,
    a: &[f64],
    weight: &[f64],
) -> Vec<f64> {
    let mut g = vec![0.0; topo.n_dof];
    for (c, nodes) in topo.cells.iter().enumerate() {
        let gv = weight_gradient(disc, nodes, c, weight);
        if gv[0] == 0.0 && gv[1] == 0.0 {
            continue;
        }
        let law = &data.laws[data.cell_law[c]];
        for q in 0..disc.nq {
            let iq = c * disc.nq + q;
            let b = disc.field_at(iq, &nodes[..], a);
            let bm = (b[0] * b[0] + b[1] * b[1]).sqrt();
            let (nu, nu_d) = law.reluctivity(bm);
            let d = dphi_db(b, nu, nu_d, gv);
            let bq = &disc.b[iq * disc.nn..iq * disc.nn + disc.nn];
            for i in 0..disc.nn {
                let k = topo.dof[nodes[i]];
                if k != usize::MAX {
                    g[k] += disc.dv[iq] * (d[0] * bq[i][0] + d[1] * bq[i][1]);
                }
            }
        }
    }
    g
}

/// The quadratic remainder of the force integral, int [gv_z (nu |d|^2 / 2 - nu d_r^2) +
/// gv_r nu d_z d_r] dV with d = B* - B_h (exact second-order term in linear cells; nu at B_h
/// elsewhere), per radian.
pub fn force_quadratic_term(
    topo: &Topology,
    disc: &Discretization,
    data: &CellData,
    a: &[f64],
    rec_a: &Recovered,
    weight: &[f64],
) -> f64 {
    let mut s = 0.0;
    for (c, nodes) in topo.cells.iter().enumerate() {
        let gv = weight_gradient(disc, nodes, c, weight);
        if gv[0] == 0.0 && gv[1] == 0.0 {
            continue;
        }
        let law = &data.laws[data.cell_law[c]];
        for q in 0..disc.nq {
            let iq = c * disc.nq + q;
            let b = disc.field_at(iq, &nodes[..], a);
            let bs = rec_a.at(disc, c, q);
            let d = [bs[0] - b[0], bs[1] - b[1]];
            let bm = (b[0] * b[0] + b[1] * b[1]).sqrt();
            let (nu, _) = law.reluctivity(bm);
            s += disc.dv[iq]
                * (gv[1] * nu * (0.5 * (d[0] * d[0] + d[1] * d[1]) - d[0] * d[0])
                    + gv[0] * nu * d[1] * d[0]);
        }
    }
    s
}

/// How an [`Estimate`] was computed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EstimateMethod {
    /// Flux recovery with recovered duals on the solve's own mesh (see the module docs): an
    /// indicator, not a bound (its magnitude is reported as the bound, with no guarantee).
    #[default]
    Recovered,
    /// The two-level estimate of [`super::twolevel`]: the functionals on the uniformly refined
    /// mesh minus those of the solve; the bound is [`BOUND_SAFETY`] times it.
    TwoLevel,
}

/// The estimates of one solve (relative errors are estimated true minus computed, divided by
/// |computed|; signed) and the relative bounds made from them.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Estimate {
    /// Estimated relative error of the (virtual-work) force.
    pub force_rel: f64,
    /// Estimated relative error of the flux linkage.
    pub flux_linkage_rel: f64,
    /// Estimated relative error in the energy norm, eta / sqrt(int B_h . T_h B_h dV).
    pub energy_rel: f64,
    /// Bound on |F - F_h| / |F_h| (>= 0).
    pub force_bound_rel: f64,
    /// Bound on |lambda - lambda_h| / |lambda_h| (>= 0).
    pub flux_linkage_bound_rel: f64,
    /// How the numbers were computed.
    pub method: EstimateMethod,
}

/// The factor from the two-level estimate to the bound. With J_f the functional on the
/// uniform refinement (every cell halved), J - J_h = (J_f - J_h) / (1 - kappa) where kappa =
/// (J - J_f) / (J - J_h) is the error reduction of one uniform refinement: 2^-4 for a smooth
/// solution with P2 elements, 2^(-2 lambda) where a corner singularity r^lambda dominates
/// (functional errors converge like h^(2 lambda): the primal and the dual error each like
/// h^lambda). At the geometry's corners lambda >= 2/3 (a right-angled corner of a material of
/// much higher permeability: 270 degrees of the other material, Neumann-like), so kappa <=
/// 2^(-4/3) = 0.40 and 1/(1 - kappa) <= 1.66; the factor 2 holds down to lambda = 1/2 (a slit,
/// the strongest singularity of a Lipschitz interface) and puts the bound's effectivity
/// between 2 (1 - kappa) >= 1.2 and 2 when the estimate is in its asymptotic range.
pub const BOUND_SAFETY: f64 = 2.0;

/// Absolute error bounds of one solve's force and flux linkage (both >= 0): what the numbers a
/// user reads carry from the discretisation. [`Estimate::bound`] is the one place an estimate
/// becomes a bound.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ErrorBound {
    /// Bound on |F - F_h|, N.
    pub force_n: f64,
    /// Bound on |lambda - lambda_h|, Wb.
    pub flux_linkage_wb: f64,
}

impl Estimate {
    /// The recovered estimate (an indicator): its magnitudes stand in for the bounds.
    pub fn recovered(force_rel: f64, flux_linkage_rel: f64, energy_rel: f64) -> Estimate {
        Estimate {
            force_rel,
            flux_linkage_rel,
            energy_rel,
            force_bound_rel: force_rel.abs(),
            flux_linkage_bound_rel: flux_linkage_rel.abs(),
            method: EstimateMethod::Recovered,
        }
    }

    /// The two-level estimate of a solve whose force and flux linkage are `coarse` (F_h,
    /// lambda_h) from the same functionals `fine` on the uniformly refined mesh, `energy_rel`
    /// the relative energy norm of their difference, and `newton_tol` the relative errors the
    /// coarse and the fine Newton iterations may leave in the functionals (their goal-oriented
    /// stops; 0 when they ran to the residual tolerance). Relative bound: [`BOUND_SAFETY`]
    /// (|J_f - J_h| / |J_h| + tol_h + tol_f) + tol_h (the exact J_f - J_h is within tol_h +
    /// tol_f of the computed one, the reported J_h within tol_h of the exact one).
    pub fn two_level(
        coarse: (f64, f64),
        fine: (f64, f64),
        energy_rel: f64,
        newton_tol: (f64, f64),
    ) -> Estimate {
        let rel = |h: f64, f: f64| if h != 0.0 { (f - h) / h.abs() } else { 0.0 };
        let (th, tf) = newton_tol;
        let bound = |e: f64, h: f64| {
            if h != 0.0 {
                BOUND_SAFETY * (e.abs() + th + tf) + th
            } else {
                0.0
            }
        };
        let (force_rel, flux_linkage_rel) = (rel(coarse.0, fine.0), rel(coarse.1, fine.1));
        Estimate {
            force_rel,
            flux_linkage_rel,
            energy_rel,
            force_bound_rel: bound(force_rel, coarse.0),
            flux_linkage_bound_rel: bound(flux_linkage_rel, coarse.1),
            method: EstimateMethod::TwoLevel,
        }
    }

    /// The discretisation-error bound of a solve whose force is `force_n` and flux linkage
    /// `flux_linkage_wb`: the relative bounds times the magnitudes.
    pub fn bound(&self, force_n: f64, flux_linkage_wb: f64) -> ErrorBound {
        ErrorBound {
            force_n: self.force_bound_rel * force_n.abs(),
            flux_linkage_wb: self.flux_linkage_bound_rel * flux_linkage_wb.abs(),
        }
    }
}

/// sqrt(int B_h . T_h B_h dV) per radian (the energy-norm scale).
pub fn energy_scale(topo: &Topology, disc: &Discretization, data: &CellData, a: &[f64]) -> f64 {
    let mut s = 0.0;
    for (c, nodes) in topo.cells.iter().enumerate() {
        let law = &data.laws[data.cell_law[c]];
        for q in 0..disc.nq {
            let iq = c * disc.nq + q;
            let b = disc.field_at(iq, &nodes[..], a);
            let bm = (b[0] * b[0] + b[1] * b[1]).sqrt();
            let (nu, nu_d) = law.reluctivity(bm);
            let t = tangent_tensor(b, nu, nu_d);
            s += disc.dv[iq]
                * (b[0] * (t[0] * b[0] + t[1] * b[1]) + b[1] * (t[1] * b[0] + t[2] * b[1]));
        }
    }
    s.sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::testmesh::{lines, structured, PotCoreMesh};
    use crate::fem::tests::{pot_engine, reference_steel};
    use crate::fem::{post, Engine, MagneticModel, NewtonSettings, OuterCondition};
    use crate::materials::{MagneticLaw, MU0};
    use std::f64::consts::PI;

    #[test]
    fn force_gradient_is_the_finite_difference_of_the_force_integral() {
        let c = PotCoreMesh {
            h_device_m: 0.8e-3,
            ..Default::default()
        };
        let (eng, m) = pot_engine(Order::Quadratic, 50e-6, reference_steel(), &c);
        let prep = eng.prepare(&m).unwrap();
        let mut ls = eng.linear_solver();
        let sol = eng.solve(&prep, 0.4, None, &mut ls).unwrap();
        let data = eng.cell_data_public();
        let w = &m.gap_velocity;
        let g = force_gradient(&eng.topo, &prep.disc, &data, &sol.a_phi, w);
        // direction: the solution itself plus a pseudo-random perturbation
        let mut seed = 99u64;
        let scale = sol
            .a_phi
            .iter()
            .cloned()
            .fold(0.0, |m: f64, x| m.max(x.abs()));
        let v: Vec<f64> = (0..sol.a_phi.len())
            .map(|n| {
                seed = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                if eng.topo.dof[n] == usize::MAX {
                    0.0
                } else {
                    ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * scale
                }
            })
            .collect();
        let f = |s: f64| {
            let t: Vec<f64> = sol.a_phi.iter().zip(&v).map(|(a, v)| a + s * v).collect();
            -post::virtual_work_fz(&eng.topo, &prep.disc, &data, &t, w)
        };
        let eps = 1e-5;
        let fd = (f(eps) - f(-eps)) / (2.0 * eps);
        let an: f64 = (0..v.len())
            .filter(|&n| eng.topo.dof[n] != usize::MAX)
            .map(|n| g[eng.topo.dof[n]] * v[n])
            .sum();
        assert!(
            (fd - an).abs() < 1e-6 * an.abs(),
            "FD {fd} vs gradient {an}"
        );
    }

    /// nu = 1 m/H; the manufactured solution of `fem::tests`.
    fn mms_energy_effectivity(order: Order, n: usize) -> (f64, f64) {
        let g = lines(&[(0.0, 1.0, n)]);
        let mesh = structured(&g, &g, order, &["domain"], |_, _| 0, |_, _| 0.0);
        let model = MagneticModel {
            laws: vec![MagneticLaw::Linear { mu_r: 1.0 / MU0 }],
            coils: vec![],
            body: vec![false],
            moving: vec![false],
        };
        let eng = Engine::new(
            &mesh,
            model,
            OuterCondition::Dirichlet,
            NewtonSettings::default(),
        )
        .unwrap();
        let prep = eng.prepare(&mesh).unwrap();
        let j = |r: f64, z: f64| (8.0 * r + PI * PI * (r - r * r * r)) * (PI * z).sin();
        let f = eng.source_load(&prep, &j);
        let mut ls = eng.linear_solver();
        let (a, _) = eng.solve_load(&prep, &f, &mut ls).unwrap();
        let exact_a = |r: f64, z: f64| r * (1.0 - r * r) * (PI * z).sin();
        let exact_b = |r: f64, z: f64| {
            [
                -PI * r * (1.0 - r * r) * (PI * z).cos(),
                (2.0 - 4.0 * r * r) * (PI * z).sin(),
            ]
        };
        let (_, true_err) = post::error_norms(&mesh, &eng.topo.cells, &a, &exact_a, &exact_b);
        let data = eng.cell_data_public();
        let rec = recover(
            &eng.topo,
            &mesh.points,
            &mesh.cell_region,
            &prep.disc.cell_area,
            1,
            &a,
        );
        let eta2: f64 = dual_weighted(&eng.topo, &prep.disc, &data, &a, &rec, &a, &rec)
            .iter()
            .sum();
        // compliance: l(A) - l(A_h) = ||e||^2 (nu = 1) for the load l(v) = int J v dV
        (eta2.sqrt() / true_err, true_err)
    }

    #[test]
    fn recovered_energy_error_matches_the_true_error_of_the_manufactured_solution() {
        // Zienkiewicz-Zhu is asymptotically exact for P1 on structured meshes; averaging P2
        // gradients is not superconvergent at every node, hence the wider band.
        for (order, ns, band) in [
            (Order::Linear, [8, 16, 32], (0.8, 1.2)),
            (Order::Quadratic, [4, 8, 16], (0.5, 2.0)),
        ] {
            for n in ns {
                let (eff, err) = mms_energy_effectivity(order, n);
                eprintln!("{order:?} n {n}: energy error {err:.3e}, effectivity {eff:.3}");
                assert!(
                    eff > band.0 && eff < band.1,
                    "{order:?} n = {n}: effectivity {eff}"
                );
            }
        }
    }

    /// (force, flux linkage, estimated rel. errors) of the pot core at 60 um, 0.3 A.
    fn pot(order: Order, h: f64, steel: MagneticLaw) -> (f64, f64, Estimate) {
        let c = PotCoreMesh {
            h_device_m: h,
            ..Default::default()
        };
        let (eng, m) = pot_engine(order, 60e-6, steel, &c);
        let prep = eng.prepare(&m).unwrap();
        let mut ls = eng.linear_solver();
        let r = eng.solve(&prep, 0.3, None, &mut ls).unwrap().report;
        (r.force_n, r.flux_linkage_wb, r.estimated_error)
    }

    #[test]
    fn force_and_flux_linkage_estimates_track_the_true_error_on_a_mesh_sequence() {
        for steel in [MagneticLaw::Linear { mu_r: 1000.0 }, reference_steel()] {
            let (f_ref, l_ref, _) = pot(Order::Quadratic, 0.05e-3, steel.clone());
            for (order, h) in [
                (Order::Linear, 0.4e-3),
                (Order::Linear, 0.2e-3),
                (Order::Quadratic, 0.4e-3),
                (Order::Quadratic, 0.2e-3),
            ] {
                let (f, l, e) = pot(order, h, steel.clone());
                let (tf, tl) = ((f_ref - f) / f.abs(), (l_ref - l) / l.abs());
                // flux linkage: measured effectivity 0.84-1.16 (the compliance functional);
                // force: a conservative over-estimate, measured 2.1-4.5 (the dual of the
                // virtual-work functional is concentrated in the gap layers and its recovery
                // there is poor); the bands leave a margin on both sides.
                assert!(
                    (0.7..1.4).contains(&(e.flux_linkage_rel / tl)),
                    "{order:?} h {h}: flux effectivity {}",
                    e.flux_linkage_rel / tl
                );
                assert!(
                    (1.0..6.0).contains(&(e.force_rel / tf)),
                    "{order:?} h {h}: force effectivity {}",
                    e.force_rel / tf
                );
                eprintln!(
                    "{} {order:?} h {h:e}: force true {tf:+.3e} est {:+.3e} ({:.2}); flux true {tl:+.3e} est {:+.3e} ({:.2}); energy {:.3e}",
                    steel.is_linear(),
                    e.force_rel,
                    e.force_rel / tf,
                    e.flux_linkage_rel,
                    e.flux_linkage_rel / tl,
                    e.energy_rel
                );
            }
        }
    }
}
