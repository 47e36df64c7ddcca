//! Design sensitivities of the force, the flux linkage and the incremental inductance: their
//! exact derivatives, on a fixed mesh topology, with respect to the node coordinates (so, through
//! a mesh velocity field V_p = dX/dp, with respect to any shape parameter p), to the magnetic
//! laws (a permeability factor per region) and to the turns of each coil, by the adjoint method
//! on the Newton tangent at the converged field.
//!
//! # What is differentiated
//! The discrete problem of [`super`] (per radian; X the node coordinates, a the nodal A_phi):
//!
//! ```text
//! E(a, X)    = sum_cells sum_q w_q |T(X)| r_q(X) w(|B_q(a, X)|)   (+ the Robin form 1/2 a.M a)
//! R(a, X)    = dE/da - I u(X),   u_i = sum_coils (N / S(X)) int_coil N_i dV     (R = 0 solved)
//! K          = dR/da                                      (the exact Newton tangent)
//! F          = 2 pi dE_cells/dX [V_g]                     (virtual work, `Engine::forces`)
//! lambda     = 2 pi u . a
//! L_inc      = 2 pi u . w,     K w = u                    (w = dA/dI)
//! ```
//! with B = (-dA/dz, dA/dr + A/r): r moves with the mesh in the volume element 2 pi r dA and in
//! the A/r term. The virtual-work force is itself a shape derivative, of the cell energy at fixed
//! nodal A along the gap's velocity field V_g (`Mesh::gap_velocity`). A parameter p moves the
//! nodes, X(p) = X + dp V_p + O(dp^2), with the topology fixed; V_g is carried with the nodes
//! (its nodal values are those of the mesh: the moving body stays at 1, the stator at 0), so
//! dF/dp contains the *second* shape derivative d^2E/dX^2 [V_g, V_p]: V_g's spatial gradient
//! changes as the cells it lives in change shape. A caller whose V_g changes with p adds
//! dV_g/dp (the second-order term of the morph), which costs one more first shape derivative:
//! 2 pi dE_cells/dX [dV_g/dp].
//!
//! # Shape derivative on a cell
//! Nodes move by s U (U linear on each straight cell, D = grad U constant, D_ij = dU_i/dx_j).
//! At a quadrature point (fixed barycentric coordinates) the area, radius, gradient g = grad A_h
//! and value A_h move as
//!
//! ```text
//! d|T|/ds = |T| tr D,   dr/ds = U_r,   dg/ds = -D^T g,   dA_h/ds = 0
//! dB_r/ds = D_rz g_r + D_zz g_z,       dB_z/ds = -(D_rr g_r + D_zr g_z) - A_h U_r / r^2
//! d(dV)/ds = dV (tr D + U_r / r)
//! ```
//! so dE/ds = sum int [(tr D + U_r/r) w + H . dB/ds] dV: for U = V_g = (0, v_g) this is
//! `post::virtual_work_fz`'s integrand. Every derivative below of a cell integral with
//! respect to its six vertex coordinates (or to its nodal a) is computed exactly by
//! forward-mode dual numbers (module `dual`) running the same integrand (module `kernel`); the law enters
//! with its exact derivatives: H = nu B, the tangent T = nu I + (nu_d - nu) b b^T, and, for the
//! inductance, dT/dB \[dB\] = q (b.dB) I + (H'' - 3 q)(b.dB) b b^T + q (dB b^T + b dB^T) with
//! q = (nu_d - nu)/|B|, b = B/|B| and H'' = d^2H/dB^2 (the d nu / d|B|^2 terms of the nonlinear
//! B-H curve; a linear law has q = H'' = 0).
//!
//! # Adjoint equations (the tangent refactorized at the converged a: exact, not Newton's last)
//! ```text
//! K w = u                      (dA/dI: flux linkage and inductance)
//! K z = 2 pi dF/da             (the force's dual, as in the error estimate)
//! K y = d(w.K w)/da            (the inductance's second-order term, needs H'')
//! ```
//! Then, with rho_v(a, X) = v . R_cells = int H(B) . B(v) dV, sigma = w . K_cells w and
//! m_v = int_coil v_h dV (so v . u = sum_coils N m_v / S), for a velocity V_p:
//!
//! ```text
//! dF/dp      = [2 pi df/dX - d rho_z/dX + I d(z.u)/dX] . V_p + 2 pi dE_cells/dX . dV_g/dp
//! dlambda/dp = 2 pi [d(u.a)/dX - d rho_w/dX + I d(w.u)/dX] . V_p
//! dL_inc/dp  = 2 pi [2 d(w.u)/dX - d sigma/dX + d rho_y/dX - I d(y.u)/dX] . V_p
//! ```
//! (f = F / 2 pi, all partials at fixed a and fixed adjoints). Each bracket is a nodal vector
//! computed once (one pass over the cells); each parameter then costs one dot product with
//! its velocity field. The laws: a permeability factor k_m of region m (H(B)/k_m, so w/k_m;
//! k_m = mu_r / mu_r0 for a linear law) gives dF/dk_m = -2 pi f_m + rho_z,m,
//! dlambda/dk_m = 2 pi rho_w,m, dL/dk_m = 2 pi (sigma_m - rho_y,m) (the region's share of each
//! integral). The turns N_c of coil c (u is proportional to them): dF/dN_c = I z.u_c / N_c,
//! dlambda/dN_c = 2 pi (u_c.a + I w.u_c) / N_c, dL/dN_c = 2 pi (2 w.u_c - I y.u_c) / N_c.
//!
//! # Limits
//! The outer boundary does not move with a design parameter (an asymptotic boundary's Robin
//! matrix would then depend on p; such a velocity is refused). Verified against central
//! differences on the moved mesh, re-solved (tests, and the design-level checks of
//! `design::shape`).

mod dual;
mod kernel;
#[cfg(test)]
mod tests;

use std::f64::consts::PI;

use serde::Serialize;

use self::dual::{Dual, N};
use self::kernel::{cell, CellIn, CellOut, FIELDS};
use super::engine::{CoilSpec, Engine, Prepared};
use super::system::{assemble, robin_nodes, LinearSolver, OuterCondition};
use super::FemError;
use crate::mesh::{Mesh, Order};

/// Derivatives of the three magnetic quantities with respect to one parameter (full
/// revolution: N, Wb and H per unit of the parameter).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Derivatives {
    /// d force / dp, N per unit.
    pub force_n: f64,
    /// d flux linkage / dp, Wb per unit.
    pub flux_linkage_wb: f64,
    /// d incremental inductance / dp, H per unit.
    pub incremental_inductance_h: f64,
}

/// The force, flux linkage and incremental inductance of a converged solve (the inductance from
/// the tangent refactorized at the solution) and their gradients (see the module docs).
#[derive(Debug, Clone)]
pub struct MagneticSensitivity {
    /// Current of the solve, A.
    pub current_a: f64,
    /// Virtual-work force, N (as `Engine::forces`).
    pub force_n: f64,
    /// Flux linkage, Wb.
    pub flux_linkage_wb: f64,
    /// Incremental inductance 2 pi u . K(a)^-1 u, H.
    pub incremental_inductance_h: f64,
    /// Per node: d(F, lambda, L)/d(r, z) of the node (zero at P2 midpoints: cells are straight).
    shape: Vec<[[f64; 2]; 3]>,
    /// Per node: 2 pi dE_cells/dX, J/m (for a gap velocity that changes with p).
    energy_shape: Vec<[f64; 2]>,
    /// Per region of the mesh: derivatives with respect to its permeability factor.
    region_factor: Vec<Derivatives>,
    /// Per coil of the model: derivatives with respect to its turns.
    turns: Vec<Derivatives>,
    /// Nodes carrying an asymptotic boundary term (they must not move).
    fixed_nodes: Vec<usize>,
}

impl MagneticSensitivity {
    /// The derivatives along the node velocity field `v` (m per unit of the parameter, one
    /// [r, z] per mesh node) and, when the gap velocity changes with the parameter, its
    /// derivative `dvg` (per node, dz/dg per unit). Refuses a field that moves a node of an
    /// asymptotic outer boundary.
    pub fn along(&self, v: &[[f64; 2]], dvg: Option<&[f64]>) -> Result<Derivatives, FemError> {
        if v.len() != self.shape.len() || dvg.is_some_and(|d| d.len() != self.shape.len()) {
            return Err(FemError::Mesh(format!(
                "velocity field with {} nodes for a mesh of {}",
                v.len(),
                self.shape.len()
            )));
        }
        if let Some(&n) = self
            .fixed_nodes
            .iter()
            .find(|&&n| v[n][0] != 0.0 || v[n][1] != 0.0)
        {
            return Err(FemError::Mesh(format!(
                "the velocity field moves node {n} of the asymptotic outer boundary (its \
                 boundary term is not differentiated): keep the outer boundary fixed"
            )));
        }
        let mut d = [0.0; 3];
        for (g, vn) in self.shape.iter().zip(v) {
            for k in 0..3 {
                d[k] += g[k][0] * vn[0] + g[k][1] * vn[1];
            }
        }
        if let Some(dvg) = dvg {
            d[0] += self
                .energy_shape
                .iter()
                .zip(dvg)
                .map(|(e, w)| e[1] * w)
                .sum::<f64>();
        }
        Ok(Derivatives {
            force_n: d[0],
            flux_linkage_wb: d[1],
            incremental_inductance_h: d[2],
        })
    }

    /// The derivatives with respect to a factor k on the permeability of the regions `regions`
    /// (indices into the mesh's `region_names`): H(B) / k in all of them (for a linear law,
    /// mu_r -> k mu_r).
    pub fn permeability(&self, regions: &[usize]) -> Derivatives {
        let mut d = Derivatives::default();
        for &k in regions {
            if let Some(r) = self.region_factor.get(k) {
                d.force_n += r.force_n;
                d.flux_linkage_wb += r.flux_linkage_wb;
                d.incremental_inductance_h += r.incremental_inductance_h;
            }
        }
        d
    }

    /// The derivatives with respect to the turns of coil `coil` (index into the model's coils;
    /// zero for an index out of range).
    pub fn turns(&self, coil: usize) -> Derivatives {
        self.turns.get(coil).copied().unwrap_or_default()
    }
}

/// Per-cell data gathered from the engine and the mesh.
struct Cells<'a> {
    engine: &'a Engine,
    mesh: &'a Mesh,
    coil_of_region: Vec<Option<usize>>,
}

impl Cells<'_> {
    fn input<S: dual::Scalar>(
        &self,
        c: usize,
        x: [[S; 2]; 3],
        a: [S; 6],
        fields: [&[f64]; FIELDS],
    ) -> CellIn<'_, S> {
        let nodes = &self.engine.topo.cells[c];
        let region = self.engine.cell_region_public()[c];
        let mut f = [[0.0; 6]; FIELDS];
        for (j, field) in fields.iter().enumerate() {
            for i in 0..6 {
                if nodes[i] != usize::MAX && !field.is_empty() {
                    f[j][i] = field[nodes[i]];
                }
            }
        }
        let gv = |k: usize| self.mesh.gap_velocity.get(nodes[k]).copied().unwrap_or(0.0);
        CellIn {
            order: self.mesh.order,
            law: &self.engine.model.laws[region],
            x,
            a,
            fields: f,
            vg: [[0.0, gv(0)], [0.0, gv(1)], [0.0, gv(2)]],
            coil: self.coil_of_region[region].is_some(),
        }
    }

    fn nn(&self) -> usize {
        match self.mesh.order {
            Order::Linear => 3,
            Order::Quadratic => 6,
        }
    }

    fn vertices(&self, c: usize) -> [[f64; 2]; 3] {
        let nodes = &self.engine.topo.cells[c];
        [0, 1, 2].map(|k| self.mesh.points[nodes[k]])
    }
}

/// Accumulated X-partials of one pass (per node, [r, z]) and per-region / per-coil values.
struct ShapePass {
    energy: Vec<[f64; 2]>,
    force: Vec<[f64; 2]>,
    rho: [Vec<[f64; 2]>; FIELDS],
    sigma: Vec<[f64; 2]>,
    /// Per coil: partials of m_a, m_z, m_w, m_y and of the area.
    coil_m: Vec<[Vec<[f64; 2]>; FIELDS + 2]>,
    /// Per region: (f, rho_z, rho_w, rho_y, sigma) values.
    region: Vec<[f64; 5]>,
    /// Per coil: m_a, m_z, m_w, m_y and area values.
    coil: Vec<[f64; FIELDS + 2]>,
}

/// Scatters the six partials of `s` (vertex k, coordinate i at index 2 k + i) into `out`.
fn scatter(out: &mut [[f64; 2]], nodes: &[usize; 6], s: &Dual) {
    for k in 0..3 {
        out[nodes[k]][0] += s.d[2 * k];
        out[nodes[k]][1] += s.d[2 * k + 1];
    }
}

/// The shape pass: every cell with its vertex coordinates seeded (see [`ShapePass`]).
fn shape_pass(cells: &Cells, a: &[f64], fields: [&[f64]; FIELDS], n_coils: usize) -> ShapePass {
    let n = cells.mesh.points.len();
    let nr = cells.mesh.region_names.len();
    let zeros = || vec![[0.0; 2]; n];
    let mut p = ShapePass {
        energy: zeros(),
        force: zeros(),
        rho: [zeros(), zeros(), zeros()],
        sigma: zeros(),
        coil_m: (0..n_coils)
            .map(|_| [zeros(), zeros(), zeros(), zeros(), zeros()])
            .collect(),
        region: vec![[0.0; 5]; nr],
        coil: vec![[0.0; FIELDS + 2]; n_coils],
    };
    let nn = cells.nn();
    for (c, nodes) in cells.engine.topo.cells.iter().enumerate() {
        let v = cells.vertices(c);
        let x = [0, 1, 2].map(|k| [Dual::var(v[k][0], 2 * k), Dual::var(v[k][1], 2 * k + 1)]);
        let mut av = [Dual::cst_value(0.0); 6];
        for i in 0..nn {
            av[i] = Dual::cst_value(a[nodes[i]]);
        }
        let input = cells.input(c, x, av, fields);
        let out: CellOut<Dual> = cell(&input, true);
        scatter(&mut p.energy, nodes, &out.energy);
        scatter(&mut p.force, nodes, &out.force);
        for j in 0..FIELDS {
            scatter(&mut p.rho[j], nodes, &out.rho[j]);
        }
        scatter(&mut p.sigma, nodes, &out.sigma);
        let region = cells.engine.cell_region_public()[c];
        let rv = &mut p.region[region];
        rv[0] += out.force.v;
        for j in 0..FIELDS {
            rv[1 + j] += out.rho[j].v;
        }
        rv[4] += out.sigma.v;
        if let Some(k) = cells.coil_of_region[region] {
            for j in 0..FIELDS + 1 {
                scatter(&mut p.coil_m[k][j], nodes, &out.m[j]);
                p.coil[k][j] += out.m[j].v;
            }
            scatter(&mut p.coil_m[k][FIELDS + 1], nodes, &out.area);
            p.coil[k][FIELDS + 1] += out.area.v;
        }
    }
    p
}

impl Dual {
    /// A constant (no partials).
    fn cst_value(v: f64) -> Dual {
        <Dual as dual::Scalar>::cst(v)
    }
}

/// The field pass: every cell with its nodal A seeded; returns (F / 2 pi and its gradient per
/// dof, d(w . K w)/da per dof).
fn field_pass(cells: &Cells, a: &[f64], w: &[f64]) -> (f64, Vec<f64>, Vec<f64>) {
    let topo = &cells.engine.topo;
    let nn = cells.nn();
    debug_assert!(nn <= N);
    let mut f = 0.0;
    let mut fa = vec![0.0; topo.n_dof];
    let mut g = vec![0.0; topo.n_dof];
    for (c, nodes) in topo.cells.iter().enumerate() {
        let v = cells.vertices(c);
        let x = v.map(|p| [Dual::cst_value(p[0]), Dual::cst_value(p[1])]);
        let mut av = [Dual::cst_value(0.0); 6];
        for i in 0..nn {
            av[i] = Dual::var(a[nodes[i]], i);
        }
        let input = cells.input(c, x, av, [&[], w, &[]]);
        let nonlinear = !input.law.is_linear();
        let out = cell(&input, nonlinear);
        f += out.force.v;
        for i in 0..nn {
            let d = topo.dof[nodes[i]];
            if d != usize::MAX {
                fa[d] += out.force.d[i];
                g[d] += out.sigma.d[i];
            }
        }
    }
    (f, fa, g)
}

/// Per node, d/dX of (force, flux linkage, incremental inductance) per radian x 2 pi, at
/// current `i`: the shape pass's terms and the coils' current density change with their
/// cross-section (module docs).
fn node_shape(p: &ShapePass, coils: &[CoilSpec], i: f64, n: usize) -> Vec<[[f64; 2]; 3]> {
    let tp = 2.0 * PI;
    let mut shape = vec![[[0.0; 2]; 3]; n];
    for node in 0..n {
        for c in 0..2 {
            // d(v . u)/dX for v = a, z, w, y: sum over coils of N (dm_v / S - m_v dS / S^2)
            let mut du = [0.0; FIELDS + 1];
            for (k, coil) in coils.iter().enumerate() {
                let s = p.coil[k][FIELDS + 1];
                let ds = p.coil_m[k][FIELDS + 1][node][c];
                for (j, d) in du.iter_mut().enumerate() {
                    let m = p.coil[k][j];
                    *d += coil.turns * (p.coil_m[k][j][node][c] / s - m * ds / (s * s));
                }
            }
            let [du_a, du_z, du_w, du_y] = du;
            shape[node][0][c] = tp * p.force[node][c] - p.rho[0][node][c] + i * du_z;
            shape[node][1][c] = tp * (du_a - p.rho[1][node][c] + i * du_w);
            shape[node][2][c] = tp * (2.0 * du_w - p.sigma[node][c] + p.rho[2][node][c] - i * du_y);
        }
    }
    shape
}

/// Per coil, the derivatives with respect to its turns at current `i`.
fn turn_derivatives(p: &ShapePass, coils: &[CoilSpec], i: f64) -> Vec<Derivatives> {
    let tp = 2.0 * PI;
    coils
        .iter()
        .enumerate()
        .map(|(k, _)| {
            let v = &p.coil[k];
            let s = v[FIELDS + 1];
            let per = |m: f64| m / s; // v . u_c / N_c
            Derivatives {
                force_n: i * per(v[1]),
                flux_linkage_wb: tp * (per(v[0]) + i * per(v[2])),
                incremental_inductance_h: tp * (2.0 * per(v[2]) - i * per(v[3])),
            }
        })
        .collect()
}

/// The sensitivities of a converged solve `a` (nodal A_phi at `current_a` A) on `mesh`, the
/// mesh `prep` was prepared from. Reassembles and refactorizes the tangent at `a` in `solver`
/// (one assembly and factorization), then three triangular solves and two passes over the
/// cells (see the module docs).
pub fn sensitivity(
    engine: &Engine,
    prep: &Prepared,
    mesh: &Mesh,
    current_a: f64,
    a: &[f64],
    solver: &mut LinearSolver,
) -> Result<MagneticSensitivity, FemError> {
    let topo = &engine.topo;
    if !topo.matches(mesh) || a.len() != topo.n_nodes {
        return Err(FemError::Mesh(
            "sensitivity: the mesh or the field is not the engine's topology".into(),
        ));
    }
    let data = engine.cell_data_public();
    assemble(topo, &prep.disc, &data, a, Some(&mut solver.values));
    solver.factorize(topo)?;
    let u = prep.unit_load();
    let mut w = u.to_vec();
    solver.solve(&mut w);
    let inductance = 2.0 * PI * u.iter().zip(&w).map(|(x, y)| x * y).sum::<f64>();
    let w = engine.topo.nodal(&w);
    let flux = engine.flux_linkage(prep, a);
    let nr = mesh.region_names.len();
    let mut coil_of_region = vec![None; nr];
    for (k, c) in engine.model.coils.iter().enumerate() {
        coil_of_region[c.region] = Some(k);
    }
    let cells = Cells {
        engine,
        mesh,
        coil_of_region,
    };
    let (f, mut z, mut y) = field_pass(&cells, a, &w);
    z.iter_mut().for_each(|x| *x *= 2.0 * PI);
    solver.solve(&mut z);
    solver.solve(&mut y);
    let (z, y) = (engine.topo.nodal(&z), engine.topo.nodal(&y));
    let coils = &engine.model.coils;
    let p = shape_pass(&cells, a, [&z, &w, &y], coils.len());
    let i = current_a;
    let tp = 2.0 * PI;
    let shape = node_shape(&p, coils, i, mesh.points.len());
    let energy_shape = p.energy.iter().map(|e| [tp * e[0], tp * e[1]]).collect();
    let region_factor = p
        .region
        .iter()
        .map(|r| Derivatives {
            force_n: -tp * r[0] + r[1],
            flux_linkage_wb: tp * r[2],
            incremental_inductance_h: tp * (r[4] - r[3]),
        })
        .collect();
    let turns = turn_derivatives(&p, coils, i);
    let fixed_nodes = match topo.outer {
        OuterCondition::Asymptotic { .. } => robin_nodes(topo),
        OuterCondition::Dirichlet => Vec::new(),
    };
    Ok(MagneticSensitivity {
        current_a,
        force_n: tp * f,
        flux_linkage_wb: flux,
        incremental_inductance_h: inductance,
        shape,
        energy_shape,
        region_factor,
        turns,
        fixed_nodes,
    })
}
