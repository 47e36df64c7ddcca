//! Verification of the transient magnetodynamic solver against closed forms:
//! the L-R step of the static model (sigma = 0), the long conducting cylinder in a stepped and
//! in a sinusoidal axial field (Bessel series, Kelvin functions), the static limit, and the
//! energy balance. Every expected value is a closed form or a separate static solve, but the
//! moving prototype's operating time, which no closed form gives: it is judged against a run
//! on a 12x finer mesh at a hundredth of the step tolerance (validation/transient.md
//! section 9).

use std::f64::consts::PI;

use stiffact::fem::engine::{CoilSpec, Engine, MagneticModel};
use stiffact::fem::testmesh;
use stiffact::fem::transient::{
    adapt, closed_form, run, run_controlled, run_geometry, Controlled, Excitation,
    GeometryTransientSettings, MeshMotion, Scheme, SnapshotRequest, SpaceControl, StepControl,
    TransientProblem, TransientResult, TransientSettings, Waveform,
};
use stiffact::fem::{FemSettings, NewtonSettings, OuterCondition};
use stiffact::geometry::Geometry;
use stiffact::materials::{MagneticLaw, MU0};
use stiffact::mesh::{BoundaryKind, Mesh, Order};

/// A long cylinder (radius A_CYL) inside a long one-turn solenoid: the strip
/// [0, 1.375 a] x [0, HZ] with one element layer; only the axis is Dirichlet, the other
/// edges are natural (H_t = 0: B_r = 0 at the strip ends, H_z = 0 outside the coil), which is
/// the infinitely long device. In the air gap H_z = N i / HZ exactly.
const A_CYL: f64 = 1e-3;
const HZ: f64 = 0.2e-3;
const MU_R: f64 = 100.0;
const SIGMA: f64 = 1e6;

struct Cylinder {
    mesh: Mesh,
    engine: Engine,
    probe: usize,
}

/// `cyl_lines`: the radial grid lines of the cylinder [0, a]; the air gap [a, 1.125 a] and the
/// coil [1.125 a, 1.375 a] get lines at about the cylinder's outermost interval (A has a 1/r part
/// there, so they must be refined with the cylinder for the flux to converge).
fn cylinder(cyl_lines: Vec<f64>, order: Order) -> Cylinder {
    let n = cyl_lines.len();
    let h = cyl_lines[n - 1] - cyl_lines[n - 2];
    let k = |len: f64| ((len / h).round() as usize).max(1);
    let mut rs = cyl_lines;
    rs.pop();
    rs.extend(testmesh::lines(&[
        (A_CYL, 1.125 * A_CYL, k(0.125 * A_CYL)),
        (1.125 * A_CYL, 1.375 * A_CYL, k(0.25 * A_CYL)),
    ]));
    let zs = [0.0, HZ];
    let mut mesh = testmesh::structured(
        &rs,
        &zs,
        order,
        &["cylinder", "gap", "coil"],
        |r, _| {
            if r < A_CYL {
                0
            } else if r < 1.125 * A_CYL {
                1
            } else {
                2
            }
        },
        |_, _| 0.0,
    );
    mesh.boundary.retain(|e| e.kind == BoundaryKind::Axis);
    let model = MagneticModel {
        laws: vec![
            MagneticLaw::Linear { mu_r: MU_R },
            MagneticLaw::Linear { mu_r: 1.0 },
            MagneticLaw::Linear { mu_r: 1.0 },
        ],
        coils: vec![CoilSpec {
            region: 2,
            turns: 1.0,
        }],
        body: vec![false; 3],
        moving: vec![false; 3],
    };
    let engine = Engine::new(
        &mesh,
        model,
        OuterCondition::Dirichlet,
        NewtonSettings::default(),
    )
    .unwrap();
    let probe = mesh
        .points
        .iter()
        .position(|p| (p[0] - A_CYL).abs() < 1e-12 && p[1] == 0.0)
        .unwrap();
    Cylinder {
        mesh,
        engine,
        probe,
    }
}

fn uniform(n: usize) -> Vec<f64> {
    (0..=n).map(|k| A_CYL * k as f64 / n as f64).collect()
}

/// Graded towards the surface r = a (first interval h0), at most a/12.
fn graded_to_surface(h0: f64) -> Vec<f64> {
    let mut v = testmesh::graded(A_CYL, 0.0, h0, 1.2, A_CYL / 12.0);
    v.reverse();
    v[0] = 0.0;
    v
}

/// Flux through the cylinder, 2 pi a A(a), per step, over its final value mu H0 pi a^2.
fn run_cylinder(
    c: &Cylinder,
    wave: Waveform,
    settings: &TransientSettings,
) -> (Vec<f64>, Vec<f64>) {
    let p = TransientProblem {
        engine: &c.engine,
        mesh: MeshMotion::Fixed(&c.mesh),
        sigma_s_per_m: vec![SIGMA, 0.0, 0.0],
        excitation: Excitation::Current(wave),
        region_motion: Vec::new(),
        probe_nodes: vec![c.probe],
        snapshots: Default::default(),
    };
    let r = run(&p, settings).unwrap();
    let h0 = 1.0 / HZ; // N i / length for i = 1 A
    let phi_inf = MU0 * MU_R * h0 * PI * A_CYL * A_CYL;
    let phi = r
        .probe_a
        .iter()
        .map(|a| 2.0 * PI * A_CYL * a[0] / phi_inf)
        .collect();
    (r.t_s, phi)
}

/// The cylinder's current step on `c` (BDF2, rtol 1e-6), its steps landing on `lands`; with
/// `tolerance`, the mesh error-controlled from `c` (engines of refined meshes built like
/// `c.engine`).
fn cylinder_record(c: &Cylinder, lands: &[f64], tolerance: Option<f64>) -> TransientResult {
    let t_end = 0.5 * tau();
    let mut settings = TransientSettings::adaptive(t_end);
    settings.control = StepControl::Adaptive {
        rtol: 1e-6,
        dt0_s: 1e-6 * t_end,
        dt_max_s: t_end / 50.0,
    };
    let p = TransientProblem {
        engine: &c.engine,
        mesh: MeshMotion::Fixed(&c.mesh),
        sigma_s_per_m: vec![SIGMA, 0.0, 0.0],
        excitation: Excitation::Current(Waveform::Step {
            value: 1.0,
            off_s: None,
        }),
        region_motion: Vec::new(),
        probe_nodes: Vec::new(),
        snapshots: SnapshotRequest {
            land_only_s: lands.to_vec(),
            ..Default::default()
        },
    };
    let engine_for = |m: &Mesh| {
        Engine::new(
            m,
            c.engine.model.clone(),
            OuterCondition::Dirichlet,
            NewtonSettings::default(),
        )
    };
    let control = tolerance.map(|tolerance| Controlled {
        control: SpaceControl {
            tolerance,
            max_nodes: 100_000,
        },
        engine_for: &engine_for,
    });
    run_controlled(&p, &settings, control.as_ref()).unwrap()
}

#[test]
fn an_error_controlled_cylinder_step_refines_towards_the_surface_meets_its_flux_tolerance_and_bounds_its_error(
) {
    // Current step on the cylinder (the skin layer diffuses in from r = a): P1 on 4 uniform
    // intervals is far off; controlled to 1e-3 from that mesh, the flux linkage at the landing
    // times and at every check time is within 1e-3 of its full scale (its largest value over
    // the run, what the tolerance is relative to) of a fine uniform P2 mesh (64 intervals,
    // converged to ~1e-6, validation/transient.md section 1), each passed check's bound
    // within half of it and above the true error there (the two-level bound,
    // validation/transient.md sections 11 and 12; the recovered estimate it replaced was
    // below it).
    let t_end = 0.5 * tau();
    let mut lands: Vec<f64> = [0.02, 0.05, 0.1, 0.2, 0.35]
        .iter()
        .map(|f| f * tau())
        .collect();
    // the check times, so that the runs without control land on them too
    lands.extend(adapt::check_times(t_end));
    let fine = cylinder_record(&cylinder(uniform(64), Order::Quadratic), &lands, None);
    let coarse_mesh = cylinder(uniform(4), Order::Linear);
    let coarse = cylinder_record(&coarse_mesh, &lands, None);
    let ctrl = cylinder_record(&coarse_mesh, &lands, Some(1e-3));
    let step_of = |r: &TransientResult, t: f64| {
        r.t_s
            .iter()
            .position(|x| (x - t).abs() < 1e-9 * t_end)
            .unwrap()
    };
    let at = |r: &TransientResult, t: f64| r.flux_linkage_wb[step_of(r, t)];
    let space = ctrl.space.as_ref().unwrap();
    eprintln!(
        "controlled: {} -> {} nodes, {} refinements, {} steps recomputed",
        space.start_nodes, space.final_nodes, space.refinements, space.recomputed_steps
    );
    for c in &space.checks {
        eprintln!(
            "  check t/tau {:.4}: {} nodes, estimated flux error {:.2e}, passed {}",
            c.t_s / tau(),
            c.nodes,
            c.flux_linkage_rel,
            c.passed
        );
    }
    let full = fine
        .flux_linkage_wb
        .iter()
        .fold(0.0f64, |m, x| m.max(x.abs()));
    let mut worst_coarse = 0.0f64;
    for &t in &lands {
        let (f, c, k) = (at(&fine, t), at(&coarse, t), at(&ctrl, t));
        let (ec, ek) = ((c - f).abs() / full, (k - f).abs() / full);
        eprintln!(
            "  t/tau {:.4}: flux error / full scale: coarse {ec:.2e}, controlled {ek:.2e} \
             (pointwise {:.2e})",
            t / tau(),
            (k / f - 1.0).abs()
        );
        worst_coarse = worst_coarse.max(ec);
        assert!(
            ek < 1e-3,
            "t = {t}: controlled error {ek} of the full scale"
        );
    }
    assert!(
        worst_coarse > 1e-2,
        "the start mesh is already fine: {worst_coarse}"
    );
    assert!(space.refinements > 0 && space.final_nodes > space.start_nodes);
    // each passed check's bound holds: the true error of the step it checked is below the
    // bound the record carries for that step (Wb: the check's relative bound on its own scale)
    for c in space.checks.iter().filter(|c| c.passed) {
        let bound = space.step_bound[step_of(&ctrl, c.t_s) - 1][1];
        let e = (at(&ctrl, c.t_s) - at(&fine, c.t_s)).abs();
        eprintln!(
            "  check t/tau {:.4}: bound {:.2e} of the check's scale, true {e:.2e} Wb, \
             effectivity {:.2}",
            c.t_s / tau(),
            c.flux_linkage_rel,
            bound / e
        );
        assert!(c.flux_linkage_rel <= 0.5e-3);
        assert!(
            e <= bound,
            "t = {}: true error {e} Wb above the bound {bound} Wb",
            c.t_s
        );
    }
}

fn tau() -> f64 {
    MU0 * MU_R * SIGMA * A_CYL * A_CYL
}

fn step_error(c: &Cylinder, scheme: Scheme, n_steps: usize, t_end: f64) -> f64 {
    let zeros = closed_form::j0_zeros(200);
    let s = TransientSettings::fixed(scheme, t_end / n_steps as f64, t_end);
    let (t, phi) = run_cylinder(
        c,
        Waveform::Step {
            value: 1.0,
            off_s: None,
        },
        &s,
    );
    let k = t.len() - 1;
    assert!((t[k] - t_end).abs() < 1e-12 * t_end);
    (phi[k] - closed_form::cylinder_step_flux(t[k], tau(), &zeros)).abs()
}

/// Least-squares slope of log(e) against log(h).
fn slope(h: &[f64], e: &[f64]) -> f64 {
    let n = h.len() as f64;
    let x: Vec<f64> = h.iter().map(|v| v.ln()).collect();
    let y: Vec<f64> = e.iter().map(|v| v.ln()).collect();
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

#[test]
fn cylinder_step_flux_follows_the_bessel_series_with_time_orders_one_and_two() {
    // Carslaw & Jaeger Sec. 7.4: flux/flux_inf = 1 - sum 4/alpha_n^2 exp(-alpha_n^2 t/tau).
    // Fine P2 mesh (spatial error 8e-7, measured; far below the time errors here).
    let c = cylinder(uniform(64), Order::Quadratic);
    let t_end = 0.2 * tau();
    let ns = [10usize, 20, 40, 80];
    let h: Vec<f64> = ns.iter().map(|&n| t_end / n as f64).collect();
    let be: Vec<f64> = ns
        .iter()
        .map(|&n| step_error(&c, Scheme::BackwardEuler, n, t_end))
        .collect();
    let bdf2: Vec<f64> = ns
        .iter()
        .map(|&n| step_error(&c, Scheme::Bdf2, n, t_end))
        .collect();
    let (p1, p2) = (slope(&h, &be), slope(&h, &bdf2));
    eprintln!("BE errors {be:?} order {p1:.3}; BDF2 errors {bdf2:?} order {p2:.3}");
    assert!((p1 - 1.0).abs() < 0.15, "BE order {p1}");
    assert!((p2 - 2.0).abs() < 0.2, "BDF2 order {p2}");
    assert!(bdf2[3] < 1e-4, "BDF2 error {}", bdf2[3]);
}

#[test]
fn cylinder_step_flux_converges_with_the_mesh() {
    // BDF2 with 800 steps to 0.2 tau (time error ~1.4e-7, measured from 200 vs 800 steps);
    // P1 on 16..64 and P2 on 8..32 radial intervals (gap and coil refined alike).
    let t_end = 0.2 * tau();
    let zeros = closed_form::j0_zeros(200);
    let exact = closed_form::cylinder_step_flux(t_end, tau(), &zeros);
    let err = |order: Order, n: usize| {
        let c = cylinder(uniform(n), order);
        let s = TransientSettings::fixed(Scheme::Bdf2, t_end / 800.0, t_end);
        let (_, phi) = run_cylinder(
            &c,
            Waveform::Step {
                value: 1.0,
                off_s: None,
            },
            &s,
        );
        (phi[phi.len() - 1] - exact).abs()
    };
    let h = [1.0, 0.5, 0.25];
    let p1: Vec<f64> = [16, 32, 64]
        .iter()
        .map(|&n| err(Order::Linear, n))
        .collect();
    let p2: Vec<f64> = [8, 16, 32]
        .iter()
        .map(|&n| err(Order::Quadratic, n))
        .collect();
    let (o1, o2) = (slope(&h, &p1), slope(&h, &p2));
    eprintln!("P1 errors {p1:?} order {o1:.3}; P2 errors {p2:?} order {o2:.3}");
    assert!((o1 - 2.0).abs() < 0.2, "P1 mesh order {o1}");
    assert!(o2 > 1.8, "P2 mesh order {o2}");
    // P2 at 32 intervals is far better than P1 at 32
    assert!(p2[2] < p1[1] / 100.0, "{p2:?} vs {p1:?}");
}

#[test]
fn adaptive_bdf2_meets_its_tolerance_on_the_cylinder_step() {
    let c = cylinder(uniform(16), Order::Quadratic);
    let t_end = 0.5 * tau();
    let zeros = closed_form::j0_zeros(200);
    let mut s = TransientSettings::adaptive(t_end);
    s.control = StepControl::Adaptive {
        rtol: 1e-5,
        dt0_s: t_end * 1e-6,
        dt_max_s: t_end / 10.0,
    };
    let (t, phi) = run_cylinder(
        &c,
        Waveform::Step {
            value: 1.0,
            off_s: None,
        },
        &s,
    );
    let worst = t
        .iter()
        .zip(&phi)
        .filter(|(t, _)| **t > 0.01 * tau())
        .map(|(t, p)| (p - closed_form::cylinder_step_flux(*t, tau(), &zeros)).abs())
        .fold(0.0f64, f64::max);
    eprintln!("adaptive: {} steps, worst error {worst:e}", t.len() - 1);
    assert!(worst < 2e-3, "worst {worst}");
    assert!(t.len() < 400, "{} steps", t.len());
}

#[test]
fn cylinder_in_an_ac_field_matches_the_kelvin_function_flux() {
    // flux / (mu H0 pi a^2) = 2 J1(ka) / (ka J0(ka)), k = (1 - i)/delta; delta 0.1..10 radii.
    for delta_over_a in [0.1, 0.3, 1.0, 3.0, 10.0] {
        let delta = delta_over_a * A_CYL;
        let w = 2.0 / (MU0 * MU_R * SIGMA * delta * delta);
        let f = w / (2.0 * PI);
        let period = 1.0 / f;
        let tau1 = tau() / 2.404_825_557_695_773f64.powi(2);
        let periods = ((12.0 * tau1 / period).ceil() as usize).max(2) + 1;
        let c = cylinder(
            graded_to_surface((delta / 6.0).min(A_CYL / 12.0)),
            Order::Quadratic,
        );
        let per = 200usize;
        let t_end = periods as f64 * period;
        let s = TransientSettings::fixed(Scheme::Bdf2, period / per as f64, t_end);
        let (t, phi) = run_cylinder(
            &c,
            Waveform::Sine {
                amplitude: 1.0,
                frequency_hz: f,
                offset: 0.0,
            },
            &s,
        );
        // Fourier projection over the last period: flux = a_s sin(wt) + a_c cos(wt).
        let n = t.len();
        let (mut a_s, mut a_c) = (0.0, 0.0);
        for k in n - per..n {
            a_s += 2.0 / per as f64 * phi[k] * (w * t[k]).sin();
            a_c += 2.0 / per as f64 * phi[k] * (w * t[k]).cos();
        }
        // sin drive = Im(e^{iwt}): flux = |F| sin(wt + arg F) -> a_s + i a_c = F.
        let num = num_complex::Complex64::new(a_s, a_c);
        let exact = closed_form::cylinder_ac_flux(1.0 / delta_over_a);
        let rel = (num - exact).norm() / exact.norm();
        let dphase = (num.arg() - exact.arg()).to_degrees();
        eprintln!(
            "delta/a {delta_over_a}: |F| {:.5} vs {:.5}, phase {:.3} vs {:.3} deg, rel {rel:.2e}",
            num.norm(),
            exact.norm(),
            num.arg().to_degrees(),
            exact.arg().to_degrees()
        );
        assert!(rel < 5e-4, "delta/a {delta_over_a}: rel error {rel}");
        assert!(
            dphase.abs() < 0.02,
            "delta/a {delta_over_a}: phase {dphase} deg"
        );
    }
}

/// reference-linear on its hand-tuned mesh (the bundled file adapts; see `bundled`).
fn reference_linear() -> Geometry {
    super::bundled::hand_tuned("reference-linear.toml")
}

fn coarse() -> FemSettings {
    FemSettings {
        order: Order::Linear,
        mesh_scale: stiffact::geometry::MeshScale::new(4.0).unwrap(),
        ..Default::default()
    }
}

#[test]
fn without_conductivity_a_voltage_step_gives_the_lr_response_of_the_static_model() {
    // sigma = 0, linear steel (mu_r 1000), plate held at 100 um: i = V/R (1 - exp(-t R/L)),
    // L = lambda / I from a separate magnetostatic solve of the same mesh (the independent L).
    let g = reference_linear();
    let gap = 100e-6;
    let st = stiffact::fem::solve(&g, &coarse(), gap, 0.1).unwrap();
    let l = st.solution.report.inductance_h;
    let (v, r) = (5.0, 34.5);
    let tau_e = l / r;
    let t_end = 5.0 * tau_e;
    let s = GeometryTransientSettings {
        fem: coarse(),
        transient: TransientSettings::fixed(Scheme::Bdf2, tau_e / 200.0, t_end),
        excitation: Excitation::Voltage {
            volts: Waveform::Step {
                value: v,
                off_s: None,
            },
            resistance_ohm: r,
        },
        gap_m: Some(gap),
        plate: None,
        eddy: false,
        tolerance: None,
    };
    let res = run_geometry(&g, &s).unwrap().result;
    let mut worst = 0.0f64;
    for (t, i) in res.t_s.iter().zip(&res.current_a) {
        worst = worst.max((i - closed_form::rl_step_current(*t, v, r, l)).abs());
    }
    eprintln!("L = {l:e} H, worst |i - i_LR| = {worst:e} A");
    assert!(worst < 1e-4 * v / r, "worst {worst}");
    // flux linkage is L i at every step (linear, sigma = 0)
    for (lam, i) in res.flux_linkage_wb.iter().zip(&res.current_a) {
        assert!((lam - l * i).abs() < 1e-8 * l * v / r);
    }
}

#[test]
fn with_eddy_currents_the_static_solution_is_the_late_time_limit_and_energy_balances() {
    // Voltage step with solid conducting steel and shaft, plate held: the late-time state is
    // the magnetostatic solution at V/R (separate static solve), and supplied = copper + eddy
    // + field energy within 1e-3.
    let g = reference_linear();
    let gap = 100e-6;
    let (v, r) = (3.45, 34.5);
    let st = stiffact::fem::solve(&g, &coarse(), gap, v / r)
        .unwrap()
        .solution
        .report;
    let t_end = 0.1;
    let mut tr = TransientSettings::adaptive(t_end);
    tr.control = StepControl::Adaptive {
        rtol: 1e-5,
        dt0_s: 1e-8,
        dt_max_s: t_end / 20.0,
    };
    let s = GeometryTransientSettings {
        fem: coarse(),
        transient: tr,
        excitation: Excitation::Voltage {
            volts: Waveform::Step {
                value: v,
                off_s: None,
            },
            resistance_ohm: r,
        },
        gap_m: Some(gap),
        plate: None,
        eddy: true,
        tolerance: None,
    };
    let res = run_geometry(&g, &s).unwrap().result;
    // the same step without eddy currents: the static solution at every step, its force by the
    // transient's own functional (the Maxwell stress in the air around the moving regions)
    let no_eddy = GeometryTransientSettings { eddy: false, ..s };
    let quasi = run_geometry(&g, &no_eddy).unwrap().result;
    let k = res.t_s.len() - 1;
    let kq = quasi.t_s.len() - 1;
    let dl = (res.flux_linkage_wb[k] / st.flux_linkage_wb - 1.0).abs();
    let df = (res.force_n[k] / quasi.force_n[kq] - 1.0).abs();
    let di = (res.current_a[k] / (v / r) - 1.0).abs();
    // the static solve's force is the virtual work on the gap morph's field: another consistent
    // functional of the same field, so the two differ by discretisation error, within its bound
    let d_static = (res.force_n[k] - st.force_n).abs();
    let bound = st.error_bound().force_n;
    eprintln!(
        "{} steps; late flux linkage {:e} vs static {:e}; force {:e} vs {:e} without eddy \
         currents, {:e} static (|difference| {d_static:e} N, static bound {bound:e} N); energy {:?}",
        res.accepted_steps,
        res.flux_linkage_wb[k],
        st.flux_linkage_wb,
        res.force_n[k],
        quasi.force_n[kq],
        st.force_n,
        res.energy
    );
    assert!(dl < 1e-5 && df < 1e-5 && di < 1e-6, "{dl} {df} {di}");
    assert!(d_static <= bound, "{d_static} > {bound}");
    assert!(res.energy.eddy_loss_j > 0.0);
    assert!(res.energy_residual.abs() < 1e-3, "{:?}", res.energy);
}

/// Numbers after a VTK section header line `HEADER ...` (the next `count` lines' first fields).
fn vtk_block<'a>(lines: &[&'a str], header: &str, count: usize) -> Vec<&'a str> {
    let k = lines
        .iter()
        .position(|l| l.starts_with(header))
        .unwrap_or_else(|| panic!("no {header} in the VTK file"));
    // SCALARS headers are followed by a LOOKUP_TABLE line
    let skip = if header.starts_with("SCALARS") { 2 } else { 1 };
    lines[k + skip..k + skip + count].to_vec()
}

#[test]
fn snapshots_land_on_their_times_and_their_current_density_integrates_to_the_eddy_loss() {
    // `stiffact transient --snapshots-ms`: the files exist and are well formed (PNG signature,
    // SVG document, VTK with one J value per cell), the snapshot steps land on the requested
    // times, and sum_c J_c^2 / sigma_c V_c over the VTK cells (V_c = 2 pi r_centroid area,
    // Pappus, computed here from the file's points) is the solver's eddy loss from below:
    // J_c is the cell mean of J, so by Jensen sum J_c^2/sigma V_c <= int J^2/sigma dV, and
    // the difference is the within-cell variation the coarse mesh does not resolve.
    let scratch = super::util::scratch("snapshots");
    let dir = scratch.join("out");
    let out = dir.to_string_lossy().to_string();
    let file = super::bundled::hand_tuned_file("prototype.toml", &scratch.join("in"));
    let o = super::util::stiffact(&[
        "transient",
        &file.to_string_lossy(),
        "--voltage-v",
        "5",
        "--mesh-scale",
        "6",
        "--t-end-ms",
        "0.5",
        "--snapshots-ms",
        "0.15,0.35",
        "--out",
        &out,
        "--json",
    ]);
    assert!(
        o.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    let snaps = j["snapshots"].as_array().expect("snapshots");
    assert_eq!(snaps.len(), 2);
    let mut ratios = Vec::new();
    for (s, (want, name)) in snaps
        .iter()
        .zip([(0.15e-3, "j_0p15ms"), (0.35e-3, "j_0p35ms")])
    {
        let t = s["t_s"].as_f64().unwrap();
        assert!(
            (t - want).abs() < 1e-9 * want,
            "snapshot at {t} s, asked {want}"
        );
        let stem = dir.join(s["file_stem"].as_str().unwrap());
        let stem = stem.to_string_lossy();
        assert!(stem.ends_with(name), "{stem}");
        let png = std::fs::read(format!("{stem}.png")).expect("png");
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        let svg = std::fs::read_to_string(format!("{stem}.svg")).expect("svg");
        assert!(svg.contains("<svg") && svg.trim_end().ends_with("</svg>"));
        let vtk = std::fs::read_to_string(format!("{stem}.vtk")).expect("vtk");
        let lines: Vec<&str> = vtk.lines().collect();
        let n: usize = lines
            .iter()
            .find_map(|l| l.strip_prefix("POINTS "))
            .and_then(|l| l.split_whitespace().next())
            .and_then(|x| x.parse().ok())
            .unwrap();
        let nc: usize = lines
            .iter()
            .find_map(|l| l.strip_prefix("CELLS "))
            .and_then(|l| l.split_whitespace().next())
            .and_then(|x| x.parse().ok())
            .unwrap();
        let pts: Vec<[f64; 2]> = vtk_block(&lines, "POINTS", n)
            .iter()
            .map(|l| {
                let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
                [v[0], v[1]]
            })
            .collect();
        let cells: Vec<[usize; 3]> = vtk_block(&lines, "CELLS", nc)
            .iter()
            .map(|l| {
                let v: Vec<usize> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
                assert_eq!(v[0], 3);
                [v[1], v[2], v[3]]
            })
            .collect();
        let num = |h: &str| -> Vec<f64> {
            vtk_block(&lines, h, nc)
                .iter()
                .map(|l| l.trim().parse::<f64>().unwrap())
                .collect()
        };
        let jc = num("SCALARS j_phi_a_per_m2");
        let sig = num("SCALARS sigma_s_per_m");
        let mut p = 0.0;
        for (c, t) in cells.iter().enumerate() {
            if sig[c] == 0.0 {
                assert_eq!(jc[c], 0.0, "current outside a conductor");
                continue;
            }
            let [a, b, d] = t.map(|k| pts[k]);
            let area = 0.5 * ((b[0] - a[0]) * (d[1] - a[1]) - (d[0] - a[0]) * (b[1] - a[1])).abs();
            let rc = (a[0] + b[0] + d[0]) / 3.0;
            p += jc[c] * jc[c] / sig[c] * 2.0 * PI * rc * area;
        }
        let loss = s["eddy_loss_w"].as_f64().unwrap();
        eprintln!("t = {t:e} s: sum J^2/sigma dV = {p:e} W, solver eddy loss {loss:e} W");
        assert!(loss > 0.0);
        assert!(p <= loss * (1.0 + 1e-9), "{p} > {loss}");
        assert!(p >= 0.8 * loss, "{p} vs {loss}");
        ratios.push(p / loss);
    }
    // the skin depth grows with time (sqrt(t / mu sigma)), so the cell means resolve more of
    // the field later: the lower bound tightens
    assert!(ratios[1] > ratios[0], "{ratios:?}");
}

#[test]
fn design_transient_judges_the_operating_time_on_the_eddy_current_run_and_explains_the_delay() {
    // The design loop's transient on the prototype (P1, design mesh scale 4 -> transient at
    // scale 6): eddy currents can only delay the contact (Lenz: they oppose the flux rise), the
    // transient without eddy currents reproduces the static-map operating time (an
    // independent method: flux-linkage ODE on the FEM map) to the 1 % the coarse mesh allows,
    // the requirement is judged on the eddy-current value with the static value named, and
    // the report section writes its table, figure, picture and VTK.
    use stiffact::design::evaluate::{evaluate, EvalOptions};
    let text = format!(
        "{}\n[design]\nelement_order = \"linear\"\nmesh_scale = 4.0\n",
        super::bundled::hand_tuned_text("prototype.toml")
    );
    let input =
        stiffact::design::input::DesignInput::from_table(text.parse().unwrap(), "prototype.toml")
            .unwrap();
    let opts = EvalOptions {
        transient: true,
        ..EvalOptions::STUDY
    };
    let e = evaluate(&input, b"", opts, None, &|_| {}).unwrap();
    let t = e.transient.as_ref().expect("transient");
    let with = t
        .with_eddy
        .as_ref()
        .expect("the prototype's steel conducts");
    let op_e = with.result.operating_time_s.unwrap();
    let op_0 = t.without_eddy.result.operating_time_s.unwrap();
    let op_static = e.mechanics.transient.operating_time_s.unwrap();
    eprintln!(
        "op with eddy {op_e:e}, without {op_0:e}, static map {op_static:e}; cpu {:?}; {}",
        t.cpu_s, t.explanation
    );
    assert!(op_e > op_0, "eddy currents must delay the contact");
    assert!(
        (op_0 / op_static - 1.0).abs() < 0.01,
        "{op_0} vs {op_static}"
    );
    assert_eq!(t.eddy_delay_s, Some(op_e - op_0));
    // the optimiser's and the sensitivities' operating time (the judged run alone, without the
    // run that leaves the eddy currents out and without the bound's check runs) is the same
    // number as the report's
    let lean = stiffact::design::chain::operating_time(
        &input,
        Some(op_static),
        input.requirements.limits.operating_time_max_s,
    )
    .unwrap();
    assert_eq!(lean, Some(op_e));
    let req = e
        .requirements
        .iter()
        .find(|r| r.name.starts_with("operating time"))
        .unwrap();
    assert_eq!(req.value, op_e);
    assert!(req.source.contains("static map"), "{}", req.source);
    let snap = t.peak_eddy.as_ref().expect("peak snapshot");
    let peak = with.result.eddy_loss_w.iter().copied().fold(0.0, f64::max);
    assert_eq!(snap.eddy_loss_w, peak);
    let sec = stiffact::report::transient_section::section_of(&e).unwrap();
    let names: Vec<&str> = sec.files.iter().map(|f| f.name.as_str()).collect();
    for want in [
        "transient.csv",
        "plots/transient.svg",
        "plots/transient.png",
        "plots/transient_eddy_current.png",
        "transient_eddy_current.vtk",
    ] {
        assert!(names.contains(&want), "{want} missing from {names:?}");
    }
}

#[test]
fn an_error_controlled_moving_run_bounds_its_operating_time_against_a_finer_run() {
    // The bundled prototype's 5 V step with the plate moving, controlled to 1e-2: the
    // operating time's bound (the force's spatial bound in newtons and the steps' travel
    // errors, carried through the linearised motion) covers its distance to the fine run of
    // validation/transient.md section 9 (27,633 nodes at a quarter of the file's sizes, rtol
    // 1e-6: 0.6518675 ms), and is not absurdly loose (below 1 % of the operating time).
    let o = crate::util::stiffact(&[
        "transient",
        "geometries/prototype.toml",
        "--voltage-v",
        "5",
        "--tolerance",
        "1e-2",
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let t_op = v["operating_time_s"].as_f64().unwrap();
    let b = &v["operating_time_bound"];
    let (mesh, time) = (b["mesh_s"].as_f64().unwrap(), b["time_s"].as_f64().unwrap());
    let reference = 0.6518675e-3;
    let error = (t_op - reference).abs();
    eprintln!(
        "t_op {:.5} ms, bound {:.2e} ms (mesh {:.2e}, time {:.2e}), error {:.2e} ms",
        t_op * 1e3,
        (mesh + time) * 1e3,
        mesh * 1e3,
        time * 1e3,
        error * 1e3
    );
    assert!(mesh > 0.0 && time > 0.0, "{b}");
    assert!(
        mesh + time >= error,
        "bound {} < error {error}",
        mesh + time
    );
    assert!(
        mesh + time <= 0.01 * t_op,
        "bound {} too loose",
        mesh + time
    );
}
