//! The dipole asymptotic (Robin) far-field condition on the outer boundary: its edge
//! matrices and the exterior energy they represent (module docs of `fem`).

use super::{Discretization, Topology};
use crate::materials::MU0;
use crate::mesh::Mesh;

/// Dipole asymptotic boundary matrix of one outer edge: int nu0 c N_a N_b r ds with
/// c = (n_R - 2 cot(theta) n_theta) / R (see the module docs of `fem`).
pub(super) fn robin_matrix(mesh: &Mesh, nodes: &[usize; 3], k: usize, zc: f64) -> [f64; 9] {
    let p0 = mesh.points[nodes[0]];
    let p1 = mesh.points[nodes[1]];
    let (dr, dz) = (p1[0] - p0[0], p1[1] - p0[1]);
    let len = (dr * dr + dz * dz).sqrt();
    let mut normal = [dz / len, -dr / len];
    let mid = [0.5 * (p0[0] + p1[0]), 0.5 * (p0[1] + p1[1]) - zc];
    if normal[0] * mid[0] + normal[1] * mid[1] < 0.0 {
        normal = [-normal[0], -normal[1]];
    }
    // 4-point Gauss-Legendre on [0, 1]
    const X: [f64; 4] = [
        0.069_431_844_202_973_7,
        0.330_009_478_207_571_9,
        0.669_990_521_792_428_1,
        0.930_568_155_797_026_3,
    ];
    const W: [f64; 4] = [
        0.173_927_422_568_726_9,
        0.326_072_577_431_273_1,
        0.326_072_577_431_273_1,
        0.173_927_422_568_726_9,
    ];
    let nu0 = 1.0 / MU0;
    let mut m = [0.0; 9];
    for (t, w) in X.iter().zip(W) {
        let r = p0[0] + t * dr;
        let z = p0[1] + t * dz - zc;
        let rr = (r * r + z * z).sqrt();
        if r <= 0.0 || rr <= 0.0 {
            continue;
        }
        let (s, co) = (r / rr, z / rr);
        let n_r = normal[0] * s + normal[1] * co;
        let n_t = normal[0] * co - normal[1] * s;
        let coef = (n_r - 2.0 * co / s * n_t) / rr;
        let sh = if k == 2 {
            [1.0 - t, *t, 0.0]
        } else {
            [
                (1.0 - t) * (1.0 - 2.0 * t),
                t * (2.0 * t - 1.0),
                4.0 * t * (1.0 - t),
            ]
        };
        for i in 0..k {
            for j in 0..k {
                m[i * 3 + j] += w * len * r * nu0 * coef * sh[i] * sh[j];
            }
        }
    }
    m
}

/// Energy of the exterior represented by the asymptotic boundary term, 1/2 A . M A (J per
/// radian); zero for Dirichlet boundaries.
pub fn robin_energy(topo: &Topology, disc: &Discretization, a: &[f64]) -> f64 {
    let mut e = 0.0;
    for ((nodes, k), m) in topo.robin_edges.iter().zip(&disc.robin) {
        for i in 0..*k {
            for j in 0..*k {
                e += 0.5 * a[nodes[i]] * m[i * 3 + j] * a[nodes[j]];
            }
        }
    }
    e
}
