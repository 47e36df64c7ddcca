//! Element mathematics on straight-sided triangles: Lagrange shape functions of order 1 and 2
//! in barycentric coordinates, symmetric quadrature rules, and the axisymmetric curl operator
//! that maps nodal A_phi values to (B_r, B_z).
//!
//! Pure functions; no mesh numbering here (the assembler in `system/` owns that).

use crate::mesh::Order;

/// A quadrature rule on the reference triangle: barycentric points and weights summing to 1
/// (multiply by the triangle area).
pub struct Rule {
    /// Barycentric coordinates of the quadrature points.
    pub points: &'static [[f64; 3]],
    /// Weight of each point (summing to 1).
    pub weights: &'static [f64],
}

const A4: f64 = 0.445_948_490_915_965;
const B4: f64 = 0.091_576_213_509_771;
const W4A: f64 = 0.223_381_589_678_011;
const W4B: f64 = 0.109_951_743_655_322;

/// Degree-2, 3-point rule (Strang-Fix).
pub const RULE_2: Rule = Rule {
    points: &[
        [2.0 / 3.0, 1.0 / 6.0, 1.0 / 6.0],
        [1.0 / 6.0, 2.0 / 3.0, 1.0 / 6.0],
        [1.0 / 6.0, 1.0 / 6.0, 2.0 / 3.0],
    ],
    weights: &[1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0],
};

/// Degree-4, 6-point rule (Dunavant 1985).
pub const RULE_4: Rule = Rule {
    points: &[
        [1.0 - 2.0 * A4, A4, A4],
        [A4, 1.0 - 2.0 * A4, A4],
        [A4, A4, 1.0 - 2.0 * A4],
        [1.0 - 2.0 * B4, B4, B4],
        [B4, 1.0 - 2.0 * B4, B4],
        [B4, B4, 1.0 - 2.0 * B4],
    ],
    weights: &[W4A, W4A, W4A, W4B, W4B, W4B],
};

const A5: f64 = 0.059_715_871_789_770;
const B5: f64 = 0.470_142_064_105_115;
const C5: f64 = 0.797_426_985_353_087;
const D5: f64 = 0.101_286_507_323_456;
const W5A: f64 = 0.132_394_152_788_506;
const W5B: f64 = 0.125_939_180_544_827;

/// Degree-5, 7-point rule (Dunavant 1985), used for error norms.
pub const RULE_5: Rule = Rule {
    points: &[
        [1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0],
        [A5, B5, B5],
        [B5, A5, B5],
        [B5, B5, A5],
        [C5, D5, D5],
        [D5, C5, D5],
        [D5, D5, C5],
    ],
    weights: &[0.225, W5A, W5A, W5A, W5B, W5B, W5B],
};

/// The stiffness/residual rule for an element order: degree 2 for P1, degree 4 for P2 (exact
/// for the r-weighted products of gradients on straight triangles; the A/r terms are smooth
/// away from the axis and integrable at it).
pub fn stiffness_rule(order: Order) -> &'static Rule {
    match order {
        Order::Linear => &RULE_2,
        Order::Quadratic => &RULE_4,
    }
}

/// Number of nodes per triangle.
pub fn nodes_per_cell(order: Order) -> usize {
    match order {
        Order::Linear => 3,
        Order::Quadratic => 6,
    }
}

/// Affine data of a straight triangle: signed area (m^2) and gradients of the barycentric
/// coordinates (1/m), `grad[i] = [dL_i/dr, dL_i/dz]`.
pub fn affine(v: &[[f64; 2]; 3]) -> (f64, [[f64; 2]; 3]) {
    let (r0, z0) = (v[0][0], v[0][1]);
    let (r1, z1) = (v[1][0], v[1][1]);
    let (r2, z2) = (v[2][0], v[2][1]);
    let det = (r1 - r0) * (z2 - z0) - (r2 - r0) * (z1 - z0);
    let area = 0.5 * det;
    let inv = 1.0 / det;
    let grad = [
        [(z1 - z2) * inv, (r2 - r1) * inv],
        [(z2 - z0) * inv, (r0 - r2) * inv],
        [(z0 - z1) * inv, (r1 - r0) * inv],
    ];
    (area, grad)
}

/// Shape values and physical gradients at barycentric point `l`; writes `n` and `dn`
/// (length 3 or 6). P2 node order: vertices, then midpoints of edges (0,1), (1,2), (2,0).
pub fn shape(order: Order, l: &[f64; 3], gl: &[[f64; 2]; 3], n: &mut [f64], dn: &mut [[f64; 2]]) {
    match order {
        Order::Linear => {
            n[..3].copy_from_slice(l);
            dn[..3].copy_from_slice(gl);
        }
        Order::Quadratic => {
            for i in 0..3 {
                n[i] = l[i] * (2.0 * l[i] - 1.0);
                let s = 4.0 * l[i] - 1.0;
                dn[i] = [s * gl[i][0], s * gl[i][1]];
            }
            for (k, (a, b)) in [(0, 1), (1, 2), (2, 0)].into_iter().enumerate() {
                n[3 + k] = 4.0 * l[a] * l[b];
                dn[3 + k] = [
                    4.0 * (l[a] * gl[b][0] + l[b] * gl[a][0]),
                    4.0 * (l[a] * gl[b][1] + l[b] * gl[a][1]),
                ];
            }
        }
    }
}

/// The axisymmetric curl of the basis function N e_phi at radius `r` (m):
/// B_r = -dN/dz, B_z = dN/dr + N/r (1/m).
#[inline]
pub fn curl_basis(n: f64, dn: [f64; 2], r: f64) -> [f64; 2] {
    [-dn[1], dn[0] + n / r]
}

/// The Newton tangent of the reluctivity tensor, nu I + (nu_d - nu) b b^T with b = B/|B|,
/// as the symmetric 2x2 [d_rr, d_rz, d_zz] (m/H).
#[inline]
pub fn tangent_tensor(b: [f64; 2], nu: f64, nu_d: f64) -> [f64; 3] {
    let bb = b[0] * b[0] + b[1] * b[1];
    if bb <= 0.0 {
        return [nu, 0.0, nu];
    }
    let c = (nu_d - nu) / bb;
    [nu + c * b[0] * b[0], c * b[0] * b[1], nu + c * b[1] * b[1]]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn poly_integral(rule: &Rule, f: impl Fn(f64, f64) -> f64) -> f64 {
        // reference triangle (0,0), (1,0), (0,1), area 1/2
        rule.points
            .iter()
            .zip(rule.weights)
            .map(|(l, w)| w * 0.5 * f(l[1], l[2]))
            .sum()
    }

    #[test]
    fn quadrature_rules_integrate_monomials_to_their_degree() {
        // exact: int x^a y^b over the unit triangle = a! b! / (a+b+2)!
        let fact = |n: u32| (1..=n).map(f64::from).product::<f64>();
        for (rule, deg) in [(&RULE_2, 2), (&RULE_4, 4), (&RULE_5, 5)] {
            for a in 0..=deg {
                for b in 0..=(deg - a) {
                    let exact = fact(a) * fact(b) / fact(a + b + 2);
                    let q = poly_integral(rule, |x, y| x.powi(a as i32) * y.powi(b as i32));
                    assert!(
                        (q - exact).abs() < 1e-12,
                        "deg {deg} x^{a} y^{b}: {q} vs {exact}"
                    );
                }
            }
        }
    }

    #[test]
    fn shape_functions_are_a_partition_of_unity_with_zero_gradient_sum() {
        let v = [[0.1, 0.2], [0.5, 0.25], [0.2, 0.7]];
        let (area, gl) = affine(&v);
        assert!(area > 0.0);
        for order in [Order::Linear, Order::Quadratic] {
            let nn = nodes_per_cell(order);
            let mut n = [0.0; 6];
            let mut dn = [[0.0; 2]; 6];
            for l in RULE_5.points {
                shape(order, l, &gl, &mut n[..nn], &mut dn[..nn]);
                let s: f64 = n[..nn].iter().sum();
                let gr: f64 = dn[..nn].iter().map(|d| d[0]).sum();
                let gz: f64 = dn[..nn].iter().map(|d| d[1]).sum();
                assert!((s - 1.0).abs() < 1e-13 && gr.abs() < 1e-10 && gz.abs() < 1e-10);
            }
        }
    }

    #[test]
    fn quadratic_shape_gradients_match_finite_differences() {
        let v = [[0.1, 0.2], [0.5, 0.25], [0.2, 0.7]];
        let (_, gl) = affine(&v);
        let l = [0.2, 0.3, 0.5];
        let x = |l: &[f64; 3]| {
            [
                l[0] * v[0][0] + l[1] * v[1][0] + l[2] * v[2][0],
                l[0] * v[0][1] + l[1] * v[1][1] + l[2] * v[2][1],
            ]
        };
        let mut n0 = [0.0; 6];
        let mut dn = [[0.0; 2]; 6];
        shape(Order::Quadratic, &l, &gl, &mut n0, &mut dn);
        // move along dr: dl_i = gl[i][0] * h
        let h = 1e-6;
        let l2 = [
            l[0] + gl[0][0] * h,
            l[1] + gl[1][0] * h,
            l[2] + gl[2][0] * h,
        ];
        let p0 = x(&l);
        let p1 = x(&l2);
        assert!((p1[0] - p0[0] - h).abs() < 1e-12 && (p1[1] - p0[1]).abs() < 1e-12);
        let mut n1 = [0.0; 6];
        let mut d1 = [[0.0; 2]; 6];
        shape(Order::Quadratic, &l2, &gl, &mut n1, &mut d1);
        for i in 0..6 {
            assert!(((n1[i] - n0[i]) / h - dn[i][0]).abs() < 1e-4);
        }
    }
}
