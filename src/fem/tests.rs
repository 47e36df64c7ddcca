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

use super::testmesh::{pot_core, PotCoreMesh};
use crate::materials::BhCurve;

pub(crate) fn reference_steel() -> MagneticLaw {
    let (h, b) = crate::materials::library::reference_steel_table();
    MagneticLaw::Nonlinear(BhCurve::new(h, b).unwrap())
}

pub(crate) fn pot_model(steel: MagneticLaw) -> MagneticModel {
    let air = MagneticLaw::Linear { mu_r: 1.0 };
    MagneticModel {
        laws: vec![air.clone(), steel.clone(), air.clone(), steel, air],
        coils: vec![CoilSpec {
            region: testmesh::POT_COIL,
            turns: 252.0,
        }],
        body: vec![false, false, false, true, true],
        moving: vec![false, false, false, true, true],
    }
}

pub(crate) fn pot_engine(
    order: Order,
    gap: f64,
    steel: MagneticLaw,
    c: &PotCoreMesh,
) -> (Engine, mesh::Mesh) {
    let m = pot_core(order, gap, c);
    let eng = Engine::new(
        &m,
        pot_model(steel),
        OuterCondition::Asymptotic { center_z_m: 2.5e-3 },
        NewtonSettings::default(),
    )
    .unwrap();
    (eng, m)
}

use crate::mesh;

#[test]
fn tangent_is_the_finite_difference_of_the_residual() {
    let c = PotCoreMesh {
        h_device_m: 0.8e-3,
        ..Default::default()
    };
    let (eng, m) = pot_engine(Order::Quadratic, 50e-6, reference_steel(), &c);
    let prep = eng.prepare(&m).unwrap();
    let mut ls = eng.linear_solver();
    let sol = eng.solve(&prep, 0.4, None, &mut ls).unwrap();
    assert!(
        sol.report.b_max_t > 1.6,
        "steel should saturate: {}",
        sol.report.b_max_t
    );
    // an off-equilibrium state and a pseudo-random direction
    let a: Vec<f64> = sol.a_phi.iter().map(|x| 1.3 * x).collect();
    let scale = a.iter().cloned().fold(0.0, |m: f64, x| m.max(x.abs()));
    let mut v = vec![0.0; a.len()];
    let mut seed = 12345u64;
    for (n, &d) in eng.topo.dof.iter().enumerate() {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        if d != usize::MAX {
            v[n] = ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * scale;
        }
    }
    let data = eng_cell_data(&eng);
    let mut vals = vec![0.0; eng.topo.nnz()];
    let base = system::assemble(&eng.topo, &prep.disc, &data, &a, Some(&mut vals));
    let vd: Vec<f64> = (0..eng.topo.n_dof)
        .map(|d| v[eng.topo.dof.iter().position(|&x| x == d).unwrap()])
        .collect();
    let kv = eng.topo.sym_matvec(&vals, &vd);
    let eps = 1e-6;
    let shifted = |s: f64| -> Vec<f64> {
        let t: Vec<f64> = a.iter().zip(&v).map(|(a, v)| a + s * v).collect();
        system::assemble(&eng.topo, &prep.disc, &data, &t, None).internal
    };
    let (p, q) = (shifted(eps), shifted(-eps));
    let fd: Vec<f64> = p
        .iter()
        .zip(&q)
        .map(|(p, q)| (p - q) / (2.0 * eps))
        .collect();
    let num: f64 = fd
        .iter()
        .zip(&kv)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    let den: f64 = kv.iter().map(|x| x * x).sum::<f64>().sqrt();
    assert!(
        num / den < 1e-6,
        "tangent vs FD relative difference {}",
        num / den
    );
    // and the residual is the FD of the energy along v
    let ep = system::assemble(
        &eng.topo,
        &prep.disc,
        &data,
        &a.iter()
            .zip(&v)
            .map(|(a, v)| a + eps * v)
            .collect::<Vec<_>>(),
        None,
    )
    .energy;
    let em = system::assemble(
        &eng.topo,
        &prep.disc,
        &data,
        &a.iter()
            .zip(&v)
            .map(|(a, v)| a - eps * v)
            .collect::<Vec<_>>(),
        None,
    )
    .energy;
    let dir: f64 = base.internal.iter().zip(&vd).map(|(r, v)| r * v).sum();
    assert!(
        ((ep - em) / (2.0 * eps) - dir).abs() < 1e-6 * dir.abs(),
        "{} vs {dir}",
        (ep - em) / (2.0 * eps)
    );
}

fn eng_cell_data(eng: &Engine) -> system::CellData<'_> {
    eng.cell_data_for_tests()
}

#[test]
fn linear_material_takes_one_newton_step() {
    let c = PotCoreMesh {
        h_device_m: 0.8e-3,
        ..Default::default()
    };
    let (eng, m) = pot_engine(
        Order::Linear,
        50e-6,
        MagneticLaw::Linear { mu_r: 1000.0 },
        &c,
    );
    let prep = eng.prepare(&m).unwrap();
    let mut ls = eng.linear_solver();
    let sol = eng.solve(&prep, 0.2, None, &mut ls).unwrap();
    assert_eq!(sol.report.newton_iterations, 1);
    assert!(sol.report.newton.steps[0].residual < 1e-9);
}

#[test]
fn nonlinear_newton_converges_quadratically_and_continuation_saves_steps() {
    let c = PotCoreMesh {
        h_device_m: 0.8e-3,
        ..Default::default()
    };
    let (eng, m) = pot_engine(Order::Linear, 20e-6, reference_steel(), &c);
    let prep = eng.prepare(&m).unwrap();
    let mut ls = eng.linear_solver();
    let cold = eng.solve(&prep, 0.6, None, &mut ls).unwrap();
    let steps = &cold.report.newton.steps;
    let n = steps.len();
    assert!(n >= 3, "a saturated solve needs several steps: {steps:?}");
    // the last steps contract faster than linearly
    let (r1, r2, r3) = (
        steps[n - 3].residual,
        steps[n - 2].residual,
        steps[n - 1].residual,
    );
    assert!(
        r3 / r2 < 0.1 * (r2 / r1).max(1e-3) || r3 < 1e-12,
        "{steps:?}"
    );
    let warm_from = eng.solve(&prep, 0.5, None, &mut ls).unwrap();
    let warm = eng
        .solve(&prep, 0.6, Some(&warm_from.a_phi), &mut ls)
        .unwrap();
    assert!(warm.report.newton_iterations < cold.report.newton_iterations);
    let rel = (warm.report.force_n - cold.report.force_n).abs() / cold.report.force_n;
    assert!(rel < 1e-7, "warm and cold starts agree: {rel}");
}

/// The two force methods agree with each other and with the finite difference of co-energy at
/// constant current between two morphed gaps (nonlinear steel, both element orders).
#[test]
fn force_methods_agree_with_each_other_and_with_coenergy_finite_difference() {
    let c = PotCoreMesh {
        h_device_m: 0.6e-3,
        ..Default::default()
    };
    for (order, gap) in [(Order::Linear, 20e-6), (Order::Quadratic, 60e-6)] {
        let (eng, m) = pot_engine(order, gap, reference_steel(), &c);
        let prep = eng.prepare(&m).unwrap();
        let mut ls = eng.linear_solver();
        let s = eng.solve(&prep, 0.3, None, &mut ls).unwrap();
        let r = &s.report;
        let h = 0.2e-6;
        let mut wc = |g: f64| {
            let p2 = eng.prepare(&pot_core(order, g, &c)).unwrap();
            eng.solve(&p2, 0.3, Some(&s.a_phi), &mut ls)
                .unwrap()
                .report
                .coenergy_j
        };
        let (wp, wm) = (wc(gap + h), wc(gap - h));
        let fd = -(wp - wm) / (2.0 * h);
        assert!(r.force_n > 0.0, "attractive force is positive");
        assert!(
            (fd - r.force_virtual_work_n).abs() < 1e-4 * fd,
            "{order:?}: FD {fd} vs VW {}",
            r.force_virtual_work_n
        );
        assert!(
            r.force_disagreement.is_some_and(|d| d < 5e-3),
            "{order:?}: VW {} vs MST {}",
            r.force_virtual_work_n,
            r.force_stress_tensor_n
        );
    }
}

/// Flux linkage is the derivative of co-energy with respect to current, and the incremental
/// inductance is the derivative of flux linkage (nonlinear steel).
#[test]
fn flux_linkage_and_incremental_inductance_are_current_derivatives() {
    let c = PotCoreMesh {
        h_device_m: 0.8e-3,
        ..Default::default()
    };
    let (eng, m) = pot_engine(Order::Linear, 30e-6, reference_steel(), &c);
    let prep = eng.prepare(&m).unwrap();
    let mut ls = eng.linear_solver();
    let (i0, di) = (0.3, 1e-4);
    let s0 = eng.solve(&prep, i0, None, &mut ls).unwrap().report;
    let sp = eng.solve(&prep, i0 + di, None, &mut ls).unwrap().report;
    let sm = eng.solve(&prep, i0 - di, None, &mut ls).unwrap().report;
    let dwc = (sp.coenergy_j - sm.coenergy_j) / (2.0 * di);
    let dl = (sp.flux_linkage_wb - sm.flux_linkage_wb) / (2.0 * di);
    assert!(
        (dwc - s0.flux_linkage_wb).abs() < 1e-5 * s0.flux_linkage_wb,
        "{dwc} vs {}",
        s0.flux_linkage_wb
    );
    assert!(
        (dl - s0.incremental_inductance_h).abs() < 1e-4 * dl,
        "{dl} vs {}",
        s0.incremental_inductance_h
    );
    // energy + co-energy = lambda I
    let sum = s0.energy_j + s0.coenergy_j;
    assert!((sum - s0.flux_linkage_wb * i0).abs() < 1e-8 * sum);
}

/// Doubling the air box moves force and flux linkage by < 0.1 % with the asymptotic boundary
/// condition (the device mesh is identical; only the outer air grows).
#[test]
fn open_boundary_doubling_changes_force_and_flux_linkage_below_0p1_percent() {
    for extent in [15e-3, 30e-3] {
        let c1 = PotCoreMesh {
            h_device_m: 0.8e-3,
            extent_m: extent,
            ..Default::default()
        };
        let c2 = PotCoreMesh {
            extent_m: 2.0 * extent,
            ..c1
        };
        let run = |c: &PotCoreMesh| {
            let (eng, m) = pot_engine(Order::Quadratic, 100e-6, reference_steel(), c);
            let prep = eng.prepare(&m).unwrap();
            let mut ls = eng.linear_solver();
            eng.solve(&prep, 0.15, None, &mut ls).unwrap().report
        };
        let (a, b) = (run(&c1), run(&c2));
        let df = ((a.force_n - b.force_n) / b.force_n).abs();
        let dl = ((a.flux_linkage_wb - b.flux_linkage_wb) / b.flux_linkage_wb).abs();
        eprintln!("extent {extent}: force change {df:e}, flux linkage change {dl:e}");
        assert!(
            df < 1e-3 && dl < 1e-3,
            "extent {extent}: force {df:e}, flux linkage {dl:e}"
        );
    }
}

// The validation cases run once in `cargo test`, with every stage's: the integration test
// `design::every_validation_case_of_every_stage_passes`.

#[test]
fn newton_failure_is_a_typed_error_with_the_last_norms() {
    let c = PotCoreMesh {
        h_device_m: 0.8e-3,
        ..Default::default()
    };
    let m = pot_core(Order::Linear, 20e-6, &c);
    let settings = NewtonSettings {
        max_iterations: 2,
        ..Default::default()
    };
    let eng = Engine::new(
        &m,
        pot_model(reference_steel()),
        OuterCondition::Asymptotic { center_z_m: 2.5e-3 },
        settings,
    )
    .unwrap();
    let prep = eng.prepare(&m).unwrap();
    let mut ls = eng.linear_solver();
    match eng.solve(&prep, 0.6, None, &mut ls) {
        Err(e @ FemError::Solve { .. }) => {
            let msg = e.to_string();
            let FemError::Solve {
                current_a,
                source,
                field,
                ..
            } = e
            else {
                unreachable!()
            };
            assert_eq!(current_a, 0.6);
            let FemError::NotConverged {
                iterations,
                residual,
                ..
            } = *source
            else {
                panic!("expected NotConverged inside, got {source}")
            };
            assert_eq!(iterations, 2);
            assert!(residual.is_finite() && residual > 1e-9);
            // The message names the gap, the current, the residual's region and each nonlinear
            // region's peak |B| against its table.
            assert!(
                msg.contains("gap 20.0000 um") && msg.contains("current 0.6 A"),
                "{msg}"
            );
            assert!(field.contains("largest residual in region"), "{field}");
            assert!(
                field.contains("peak |B|") && field.contains("B-H table"),
                "{field}"
            );
        }
        other => panic!(
            "expected a failed solve, got {:?}",
            other.map(|s| s.report.newton_iterations)
        ),
    }
}

/// Newton from the prolongated solution of a coarser mesh, at a current that saturates the
/// steel, with and without the nonlinear elimination of [`newton::solve`]: (steps, residuals).
fn prolongated_solve(eliminate: bool) -> (usize, Vec<f64>, f64) {
    let c = PotCoreMesh {
        h_device_m: 0.8e-3,
        ..Default::default()
    };
    let (eng, m) = pot_engine(Order::Quadratic, 20e-6, reference_steel(), &c);
    let prep = eng.prepare(&m).unwrap();
    let mut ls = eng.linear_solver();
    let coarse = eng.solve(&prep, 0.6, None, &mut ls).unwrap();
    // refine the cells holding half the estimated error (as the adaptation does)
    let ind = &coarse.cell_indicator;
    let mut order: Vec<usize> = (0..ind.len()).collect();
    order.sort_by(|&a, &b| ind[b].total_cmp(&ind[a]));
    let total: f64 = ind.iter().sum();
    let mut marked = vec![false; ind.len()];
    let mut s = 0.0;
    for c in order {
        if s >= 0.5 * total {
            break;
        }
        s += ind[c];
        marked[c] = true;
    }
    let fine = mesh::refine::refine(&m, &marked);
    let settings = NewtonSettings {
        eliminate,
        ..NewtonSettings::default()
    };
    let eng2 = Engine::new(
        &fine,
        pot_model(reference_steel()),
        OuterCondition::Asymptotic { center_z_m: 2.5e-3 },
        settings,
    )
    .unwrap();
    let prep2 = eng2.prepare(&fine).unwrap();
    let start = probe::prolongate(&m, &coarse.a_phi, &fine).unwrap();
    let mut ls2 = eng2.linear_solver();
    let s = eng2.solve(&prep2, 0.6, Some(&start), &mut ls2).unwrap();
    let r: Vec<f64> = std::iter::once(s.report.newton.initial_residual)
        .chain(s.report.newton.steps.iter().map(|x| x.residual))
        .collect();
    (s.report.newton_iterations, r, s.report.force_n)
}

/// The cause of slow Newton steps after a refinement (measured on the reference geometry, 10 um):
/// the first step from the prolongated field overshoots into saturation in the few refined
/// cells at a pole corner (|B| 1.25 -> 2.0 T where the solution has 1.56 T), and Newton then
/// comes down the steep H(B) from the saturated side about 0.15 T per step: linear
/// contraction. With the nonlinear elimination every step contracts quadratically, |R_k+1| <=
/// |R_k|^2 (relative residuals, above the round-off floor); without it a step does not.
#[test]
fn newton_from_a_prolongated_start_contracts_quadratically_with_nonlinear_elimination() {
    let (n_off, r_off, f_off) = prolongated_solve(false);
    let (n_on, r_on, f_on) = prolongated_solve(true);
    let quadratic = |r: &[f64]| r.windows(2).all(|w| w[1] <= w[0] * w[0] || w[1] < 1e-10);
    assert!(quadratic(&r_on), "with elimination: {r_on:?}");
    assert!(!quadratic(&r_off), "without elimination: {r_off:?}");
    assert!(n_on < n_off, "{n_on} vs {n_off} steps");
    assert!(
        (f_on - f_off).abs() < 1e-7 * f_off.abs(),
        "same solution: {f_on} vs {f_off}"
    );
}
