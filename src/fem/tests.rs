//! Unit tests of the solver: manufactured solutions with fitted convergence rates, the exact
//! tangent against finite differences of the residual, one Newton step for linear materials.

use super::testmesh::{lines, structured};
use super::*;
use crate::materials::{MagneticLaw, MU0};
use crate::mesh::Order;
use std::f64::consts::PI;

/// nu = 1 m/H.
fn unit_law() -> MagneticLaw {
    MagneticLaw::Linear { mu_r: 1.0 / MU0 }
}

fn mms_exact_a(r: f64, z: f64) -> f64 {
    r * (1.0 - r * r) * (PI * z).sin()
}
fn mms_exact_b(r: f64, z: f64) -> [f64; 2] {
    [
        -PI * r * (1.0 - r * r) * (PI * z).cos(),
        (2.0 - 4.0 * r * r) * (PI * z).sin(),
    ]
}
fn mms_j(r: f64, z: f64) -> f64 {
    (8.0 * r + PI * PI * (r - r * r * r)) * (PI * z).sin()
}

/// (h, L2 error, energy error) of the manufactured solution on an n x n unit-square mesh.
pub(crate) fn mms_errors(order: Order, n: usize) -> (f64, f64, f64) {
    let g = lines(&[(0.0, 1.0, n)]);
    let mesh = structured(&g, &g, order, &["domain"], |_, _| 0, |_, _| 0.0);
    let model = MagneticModel {
        laws: vec![unit_law()],
        coils: vec![],
        body: vec![false],
    };
    let eng = Engine::new(
        &mesh,
        model,
        OuterCondition::Dirichlet,
        NewtonSettings::default(),
    )
    .unwrap();
    let prep = eng.prepare(&mesh).unwrap();
    let f = eng.source_load(&prep, &mms_j);
    let mut ls = eng.linear_solver();
    let (a, _) = eng.solve_load(&prep, &f, &mut ls).unwrap();
    let (l2, en) = post::error_norms(&mesh, &eng.topo.cells, &a, &mms_exact_a, &mms_exact_b);
    (1.0 / n as f64, l2, en)
}

/// Least-squares slope of log(err) against log(h).
pub(crate) fn fitted_rate(pts: &[(f64, f64)]) -> f64 {
    let n = pts.len() as f64;
    let (sx, sy) = pts
        .iter()
        .fold((0.0, 0.0), |s, p| (s.0 + p.0.ln(), s.1 + p.1.ln()));
    let (mx, my) = (sx / n, sy / n);
    let num: f64 = pts.iter().map(|p| (p.0.ln() - mx) * (p.1.ln() - my)).sum();
    let den: f64 = pts.iter().map(|p| (p.0.ln() - mx).powi(2)).sum();
    num / den
}

#[test]
fn manufactured_solution_converges_at_theoretical_rates_linear_and_quadratic() {
    for (order, ns, l2_rate, en_rate) in [
        (Order::Linear, [8, 16, 32, 64], 2.0, 1.0),
        (Order::Quadratic, [4, 8, 16, 32], 3.0, 2.0),
    ] {
        let e: Vec<_> = ns.iter().map(|&n| mms_errors(order, n)).collect();
        let l2 = fitted_rate(&e.iter().map(|x| (x.0, x.1)).collect::<Vec<_>>());
        let en = fitted_rate(&e.iter().map(|x| (x.0, x.2)).collect::<Vec<_>>());
        eprintln!("{order:?}: L2 rate {l2:.3}, energy rate {en:.3}: {e:?}");
        assert!(
            (l2 - l2_rate).abs() < 0.15,
            "{order:?} L2 rate {l2} ({e:?})"
        );
        assert!(
            (en - en_rate).abs() < 0.15,
            "{order:?} energy rate {en} ({e:?})"
        );
    }
}
