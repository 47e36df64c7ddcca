//! The adjoint sensitivities against central differences on the same topology (the mesh moved
//! by +-h V, the law or the turns changed, each re-solved to round-off), on the coarse pot-core
//! mesh with the nonlinear reference steel, linear and quadratic elements.

use super::*;
use crate::fem::testmesh::{PotCoreMesh, POT_COIL, POT_STEEL};
use crate::fem::tests::{pot_engine, reference_steel};
use crate::fem::NewtonSettings;
use crate::materials::{BhCurve, MagneticLaw};

const GAP: f64 = 50e-6;
const CURRENT: f64 = 0.4;

fn tight() -> NewtonSettings {
    NewtonSettings {
        residual_tol: 1e-10,
        update_tol: 1e-10,
        error_tol: None,
        ..NewtonSettings::default()
    }
}

/// The coarse pot core with the asymptotic outer boundary (`dirichlet`: A = 0 there instead).
fn setup_with(order: Order, dirichlet: bool) -> (Engine, Mesh) {
    let c = PotCoreMesh {
        h_device_m: 0.8e-3,
        ..Default::default()
    };
    let (mut eng, m) = pot_engine(order, GAP, reference_steel(), &c);
    if dirichlet {
        let model = eng.model.clone();
        eng = Engine::new(&m, model, OuterCondition::Dirichlet, tight()).unwrap();
    }
    eng.newton = tight();
    (eng, m)
}

fn setup(order: Order) -> (Engine, Mesh) {
    setup_with(order, false)
}

/// (F, lambda, L_inc) and the sensitivities on `mesh` with the engine's model.
fn solve(eng: &Engine, mesh: &Mesh) -> MagneticSensitivity {
    let prep = eng.prepare(mesh).unwrap();
    let mut ls = eng.linear_solver();
    let s = eng.solve(&prep, CURRENT, None, &mut ls).unwrap();
    sensitivity(eng, &prep, mesh, CURRENT, &s.a_phi, &mut ls).unwrap()
}

fn moved(mesh: &Mesh, v: &[[f64; 2]], h: f64) -> Mesh {
    let mut m = mesh.clone();
    for (p, vn) in m.points.iter_mut().zip(v) {
        p[0] += h * vn[0];
        p[1] += h * vn[1];
    }
    m
}

/// A P1 field (midpoints the mean of their edge's ends): `f` at the vertices.
fn field(mesh: &Mesh, f: impl Fn(f64, f64) -> [f64; 2]) -> Vec<[f64; 2]> {
    let mut v: Vec<[f64; 2]> = mesh.points.iter().map(|p| f(p[0], p[1])).collect();
    if let Some(mids) = &mesh.midpoints {
        for (t, m) in mesh.triangles.iter().zip(mids) {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                v[m[k]] = [0.5 * (v[a][0] + v[b][0]), 0.5 * (v[a][1] + v[b][1])];
            }
        }
    }
    v
}

/// A smooth bump of radius `rad` about (r0, z0), moving along `dir`.
fn bump(r0: f64, z0: f64, rad: f64, dir: [f64; 2]) -> impl Fn(f64, f64) -> [f64; 2] {
    move |r, z| {
        let d2 = ((r - r0).powi(2) + (z - z0).powi(2)) / (rad * rad);
        let s = if d2 < 1.0 { (1.0 - d2).powi(3) } else { 0.0 };
        [s * dir[0], s * dir[1]]
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
}

fn q(s: &MagneticSensitivity) -> [f64; 3] {
    [s.force_n, s.flux_linkage_wb, s.incremental_inductance_h]
}

fn dq(d: &Derivatives) -> [f64; 3] {
    [d.force_n, d.flux_linkage_wb, d.incremental_inductance_h]
}

/// Central difference of the three quantities.
fn central(plus: &MagneticSensitivity, minus: &MagneticSensitivity, h: f64) -> [f64; 3] {
    let (p, m) = (q(plus), q(minus));
    [0, 1, 2].map(|k| (p[k] - m[k]) / (2.0 * h))
}

fn check(name: &str, adjoint: [f64; 3], fd: [f64; 3], tol: f64) {
    for (k, what) in ["force", "flux linkage", "inductance"].iter().enumerate() {
        let e = rel(adjoint[k], fd[k]);
        eprintln!(
            "{name:28} {what:12} adjoint {:+.9e} fd {:+.9e} rel {e:.2e}",
            adjoint[k], fd[k]
        );
        assert!(
            e < tol,
            "{name} {what}: adjoint {} fd {}",
            adjoint[k],
            fd[k]
        );
    }
}

#[test]
fn shape_gradients_equal_central_differences_of_the_moved_mesh_linear_and_quadratic() {
    for order in [Order::Linear, Order::Quadratic] {
        let (eng, mesh) = setup(order);
        let (eng_d, _) = setup_with(order, true);
        let base = solve(&eng, &mesh);
        let base_d = solve(&eng_d, &mesh);
        // the steel at the pole corner moving sideways and up (r moves: the 2 pi r and A/r
        // terms), the coil stretching, and the gap's own field (the stiffness)
        let gap_field: Vec<[f64; 2]> = mesh.gap_velocity.iter().map(|&v| [0.0, v]).collect();
        let fields = [
            (
                "pole corner bump (r, z)",
                field(&mesh, bump(2.5e-3, 3.0e-3, 1.2e-3, [0.6, 0.8])),
            ),
            (
                "coil bump (r)",
                field(&mesh, bump(4.0e-3, 2.0e-3, 1.5e-3, [1.0, 0.0])),
            ),
            ("gap velocity", gap_field),
        ];
        for (k, (name, v)) in fields.iter().enumerate() {
            // the gap velocity moves the outer boundary: on the Dirichlet box only
            let (eng, base) = if k == 2 {
                (&eng_d, &base_d)
            } else {
                (&eng, &base)
            };
            let h = if k == 2 { 5e-9 } else { 2e-8 };
            let fd = central(
                &solve(eng, &moved(&mesh, v, h)),
                &solve(eng, &moved(&mesh, v, -h)),
                h,
            );
            let ad = dq(&base.along(v, None).unwrap());
            check(&format!("{order:?} {name}"), ad, fd, 1e-5);
        }
        // the asymptotic boundary's term is not differentiated: refused, not wrong
        assert!(base.along(&fields[2].1, None).is_err());
    }
}

/// The law of `eng` with the steel's H(B) divided by `k` (exact below the table's
/// second-last point, where every knot slope scales with the table).
fn scaled_steel(k: f64) -> MagneticLaw {
    let (h, b) = crate::materials::library::reference_steel_table();
    MagneticLaw::Nonlinear(BhCurve::new(h.iter().map(|x| x / k).collect(), b).unwrap())
}

#[test]
fn permeability_and_turns_derivatives_equal_central_differences() {
    let (eng, mesh) = setup(Order::Quadratic);
    let base = solve(&eng, &mesh);
    let (_, b) = crate::materials::library::reference_steel_table();
    let peak = {
        let prep = eng.prepare(&mesh).unwrap();
        let mut ls = eng.linear_solver();
        eng.solve(&prep, CURRENT, None, &mut ls)
            .unwrap()
            .report
            .b_max_t
    };
    assert!(
        peak < b[b.len() - 2],
        "peak {peak} T reaches the last segment"
    );
    let h = 1e-4;
    let with = |f: &dyn Fn(&mut Engine)| {
        let (mut e, _) = setup(Order::Quadratic);
        f(&mut e);
        solve(&e, &mesh)
    };
    let steel = |k: f64| move |e: &mut Engine| e.model.laws[POT_STEEL] = scaled_steel(k);
    let fd = central(&with(&steel(1.0 + h)), &with(&steel(1.0 - h)), h);
    check(
        "steel permeability factor",
        dq(&base.permeability(&[POT_STEEL])),
        fd,
        1e-6,
    );
    let air = |k: f64| move |e: &mut Engine| e.model.laws[0] = MagneticLaw::Linear { mu_r: k };
    let fd = central(&with(&air(1.0 + h)), &with(&air(1.0 - h)), h);
    check("air mu_r", dq(&base.permeability(&[0])), fd, 1e-6);
    let turns = |n: f64| move |e: &mut Engine| e.model.coils[0].turns = n;
    let (n0, hn) = (252.0, 1e-2);
    let fd = central(&with(&turns(n0 + hn)), &with(&turns(n0 - hn)), hn);
    check("turns", dq(&base.turns(0)), fd, 1e-6);
    let _ = POT_COIL;
}

#[test]
fn the_taylor_remainder_of_the_shape_gradient_is_second_order() {
    let (eng, mesh) = setup(Order::Linear);
    let base = solve(&eng, &mesh);
    let v = field(&mesh, bump(2.5e-3, 3.0e-3, 1.2e-3, [0.6, 0.8]));
    let d = dq(&base.along(&v, None).unwrap());
    let remainder = |h: f64| {
        let s = q(&solve(&eng, &moved(&mesh, &v, h)));
        let b = q(&base);
        [0, 1, 2].map(|k| (s[k] - b[k] - h * d[k]).abs())
    };
    let (r1, r2) = (remainder(4e-6), remainder(2e-6));
    for k in 0..3 {
        let order = (r1[k] / r2[k]).log2();
        eprintln!(
            "quantity {k}: remainders {:.3e} {:.3e}, order {order:.3}",
            r1[k], r2[k]
        );
        assert!((order - 2.0).abs() < 0.2, "quantity {k}: order {order}");
    }
}

#[test]
fn a_changing_gap_velocity_adds_the_first_shape_derivative_of_the_energy() {
    let (eng, mesh) = setup(Order::Quadratic);
    let base = solve(&eng, &mesh);
    // a change of V_g inside the gap layers only (body and stator nodes keep 1 and 0)
    let dvg: Vec<f64> = mesh
        .points
        .iter()
        .zip(&mesh.gap_velocity)
        .map(|(p, &v)| {
            if v > 0.0 && v < 1.0 {
                (p[0] / 7.5e-3).sin()
            } else {
                0.0
            }
        })
        .collect();
    assert!(dvg.iter().any(|&x| x != 0.0));
    let zero = vec![[0.0; 2]; mesh.points.len()];
    let d = base.along(&zero, Some(&dvg)).unwrap().force_n;
    let h = 0.5;
    let force = |s: f64| {
        let mut m = mesh.clone();
        m.gap_velocity
            .iter_mut()
            .zip(&dvg)
            .for_each(|(v, d)| *v += s * d);
        solve(&eng, &m).force_n
    };
    let fd = (force(h) - force(-h)) / (2.0 * h);
    eprintln!("dV_g term: adjoint {d:e} fd {fd:e}");
    assert!(rel(d, fd) < 1e-9, "{d} {fd}");
}
