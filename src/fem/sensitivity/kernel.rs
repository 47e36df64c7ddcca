//! The cell integrands of the sensitivities (pure element maths, generic over [`Scalar`]): run
//! on `f64` they are the cell's energy, virtual-work force, adjoint contractions and coil
//! integrals; run on [`super::dual::Dual`] seeded on the vertex coordinates (or on the nodal
//! values of A) they give the exact partial derivatives of each. The formulas are those of the
//! module docs of [`super`] (section "Per cell").

use super::dual::Scalar;
use crate::fem::element::{nodes_per_cell, stiffness_rule, tangent_tensor};
use crate::materials::MagneticLaw;
use crate::mesh::Order;

/// Number of constant nodal fields a cell pass contracts with (the adjoints z, w, y).
pub const FIELDS: usize = 3;

/// The inputs of one cell.
pub struct CellIn<'a, S> {
    /// Element order.
    pub order: Order,
    /// The cell's magnetic law.
    pub law: &'a MagneticLaw,
    /// Vertex coordinates (r, z), m.
    pub x: [[S; 2]; 3],
    /// Nodal A_phi (3 or 6 used), Wb/m.
    pub a: [S; 6],
    /// Constant nodal fields (the adjoints), per field 3 or 6 values.
    pub fields: [[f64; 6]; FIELDS],
    /// The gap velocity (r, z) at the three vertices (m/m).
    pub vg: [[f64; 2]; 3],
    /// True for a coil cell (its source and linkage integrals are wanted).
    pub coil: bool,
}

/// The integrals of one cell, per radian.
#[derive(Debug, Clone, Copy)]
pub struct CellOut<S> {
    /// Stored energy int w(|B|) dV, J.
    pub energy: S,
    /// Virtual-work force integrand int [(div V + V_r / r) w + H . dB/ds] dV along the gap
    /// velocity, N (F = 2 pi times the sum over cells).
    pub force: S,
    /// int H(B) . B(field_j) dV: the contraction field_j . R_cell of the internal forces.
    pub rho: [S; FIELDS],
    /// int B(w)^T T(B) B(w) dV with w = field 1: the contraction w . K_cell w of the tangent.
    pub sigma: S,
    /// Coil cells: int A dV and int field_j dV (the contractions with the unit source before
    /// the factor N / S), then 0 elsewhere.
    pub m: [S; FIELDS + 1],
    /// Coil cells: the area, m^2 (0 elsewhere).
    pub area: S,
}

/// Barycentric gradients and area of a straight triangle (generic [`crate::fem::element::affine`]).
#[inline]
fn affine<S: Scalar>(v: &[[S; 2]; 3]) -> (S, [[S; 2]; 3]) {
    let (r0, z0) = (v[0][0], v[0][1]);
    let (r1, z1) = (v[1][0], v[1][1]);
    let (r2, z2) = (v[2][0], v[2][1]);
    let det = (r1 - r0) * (z2 - z0) - (r2 - r0) * (z1 - z0);
    let inv = S::cst(1.0) / det;
    let grad = [
        [(z1 - z2) * inv, (r2 - r1) * inv],
        [(z2 - z0) * inv, (r0 - r2) * inv],
        [(z0 - z1) * inv, (r1 - r0) * inv],
    ];
    (det * 0.5, grad)
}

/// Shape values (constants) and physical gradients at barycentric point `l`
/// (generic [`crate::fem::element::shape`]).
#[inline]
fn shape<S: Scalar>(order: Order, l: &[f64; 3], gl: &[[S; 2]; 3]) -> ([f64; 6], [[S; 2]; 6]) {
    let mut n = [0.0; 6];
    let mut dn = [[S::cst(0.0); 2]; 6];
    match order {
        Order::Linear => {
            n[..3].copy_from_slice(l);
            dn[..3].copy_from_slice(gl);
        }
        Order::Quadratic => {
            for i in 0..3 {
                n[i] = l[i] * (2.0 * l[i] - 1.0);
                let s = 4.0 * l[i] - 1.0;
                dn[i] = [gl[i][0] * s, gl[i][1] * s];
            }
            for (k, (a, b)) in [(0, 1), (1, 2), (2, 0)].into_iter().enumerate() {
                n[3 + k] = 4.0 * l[a] * l[b];
                dn[3 + k] = [
                    gl[b][0] * (4.0 * l[a]) + gl[a][0] * (4.0 * l[b]),
                    gl[b][1] * (4.0 * l[a]) + gl[a][1] * (4.0 * l[b]),
                ];
            }
        }
    }
    (n, dn)
}

/// The law at the flux density `b`: energy density, H and the tangent reluctivity as functions
/// of B carrying their exact derivatives (the tangent's through d^2H/dB^2).
#[inline]
fn law_at<S: Scalar>(law: &MagneticLaw, b: [S; 2], want_tangent: bool) -> (S, [S; 2], [S; 3]) {
    let b0 = [b[0].val(), b[1].val()];
    let bm = (b0[0] * b0[0] + b0[1] * b0[1]).sqrt();
    let (nu, nu_d) = law.reluctivity(bm);
    let t0 = tangent_tensor(b0, nu, nu_d);
    let h0 = [nu * b0[0], nu * b0[1]];
    let w = S::lift(b, law.energy_density(bm), h0);
    let h = [
        S::lift(b, h0[0], [t0[0], t0[1]]),
        S::lift(b, h0[1], [t0[1], t0[2]]),
    ];
    if !want_tangent {
        return (w, h, [S::cst(t0[0]), S::cst(t0[1]), S::cst(t0[2])]);
    }
    // dT/dB (module docs): q = (nu_d - nu)/|B|, c = H'' - 3 q, b^ = B/|B|
    let (grr, grz, gzz) = if bm > 0.0 {
        let (br, bz) = (b0[0] / bm, b0[1] / bm);
        let q = (nu_d - nu) / bm;
        let c = law.d2h_db2(bm) - 3.0 * q;
        (
            [
                q * br + c * br * br * br + 2.0 * q * br,
                q * bz + c * br * br * bz,
            ],
            [c * br * bz * br + q * bz, c * br * bz * bz + q * br],
            [
                q * br + c * bz * bz * br,
                q * bz + c * bz * bz * bz + 2.0 * q * bz,
            ],
        )
    } else {
        ([0.0; 2], [0.0; 2], [0.0; 2])
    };
    let t = [
        S::lift(b, t0[0], grr),
        S::lift(b, t0[1], grz),
        S::lift(b, t0[2], gzz),
    ];
    (w, h, t)
}

/// Gradient and value of the finite-element function with nodal values `v` at a point with
/// shape values `n` and gradients `dn`.
#[inline]
fn interp<S: Scalar>(nn: usize, v: &[S; 6], n: &[f64; 6], dn: &[[S; 2]; 6]) -> ([S; 2], S) {
    let mut g = [S::cst(0.0); 2];
    let mut u = S::cst(0.0);
    for i in 0..nn {
        g[0] = g[0] + dn[i][0] * v[i];
        g[1] = g[1] + dn[i][1] * v[i];
        u = u + v[i] * n[i];
    }
    (g, u)
}

/// The integrals of one cell (see [`CellOut`]); `tangent`: compute `sigma` (needs dT/dB).
pub fn cell<S: Scalar>(c: &CellIn<S>, tangent: bool) -> CellOut<S> {
    let nn = nodes_per_cell(c.order);
    let rule = stiffness_rule(c.order);
    let zero = S::cst(0.0);
    let mut out = CellOut {
        energy: zero,
        force: zero,
        rho: [zero; FIELDS],
        sigma: zero,
        m: [zero; FIELDS + 1],
        area: zero,
    };
    let (area, gl) = affine(&c.x);
    // gradient of the gap velocity, D_ij = dV_i/dx_j, constant on the cell
    let vg = &c.vg;
    let moves = vg.iter().any(|v| v[0] != 0.0) || vg[1][1] != vg[0][1] || vg[2][1] != vg[0][1];
    let mut d = [[zero; 2]; 2];
    for k in 0..3 {
        for i in 0..2 {
            for j in 0..2 {
                d[i][j] = d[i][j] + gl[k][j] * vg[k][i];
            }
        }
    }
    let div = d[0][0] + d[1][1];
    let fields: [[S; 6]; FIELDS] = c.fields.map(|f| f.map(S::cst));
    for (l, &wq) in rule.points.iter().zip(rule.weights) {
        let r = c.x[0][0] * l[0] + c.x[1][0] * l[1] + c.x[2][0] * l[2];
        let inv_r = S::cst(1.0) / r;
        let dv = area * r * wq;
        let (n, dn) = shape(c.order, l, &gl);
        let (g, u) = interp(nn, &c.a, &n, &dn);
        let b = [-g[1], g[0] + u * inv_r];
        let (w, h, t) = law_at(c.law, b, tangent);
        out.energy = out.energy + dv * w;
        if moves {
            let vr = vg[0][0] * l[0] + vg[1][0] * l[1] + vg[2][0] * l[2];
            let ddv = dv * (div + inv_r * vr);
            let dbr = d[0][1] * g[0] + d[1][1] * g[1];
            let dbz = -(d[0][0] * g[0] + d[1][0] * g[1]) - u * inv_r * inv_r * vr;
            out.force = out.force + ddv * w + dv * (h[0] * dbr + h[1] * dbz);
        }
        for j in 0..FIELDS {
            let (gf, uf) = interp(nn, &fields[j], &n, &dn);
            let bf = [-gf[1], gf[0] + uf * inv_r];
            out.rho[j] = out.rho[j] + dv * (h[0] * bf[0] + h[1] * bf[1]);
            if tangent && j == 1 {
                let q = t[0] * bf[0] * bf[0] + t[1] * bf[0] * bf[1] * 2.0 + t[2] * bf[1] * bf[1];
                out.sigma = out.sigma + dv * q;
            }
            if c.coil {
                out.m[j + 1] = out.m[j + 1] + dv * uf;
            }
        }
        if c.coil {
            out.m[0] = out.m[0] + dv * u;
        }
    }
    if c.coil {
        out.area = area;
    }
    out
}
