//! Integration tests: fem on the bundled reference geometry (solve, force consistency, open
//! boundary, sweeps and the map handed to mechanics).

use stiffact::fem::{self, FemSettings, OuterChoice};
use stiffact::geometry::{Geometry, MeshMethod, MeshScale};
use stiffact::mesh::Order;

/// The reference geometry on its hand-tuned mesh (the bundled file adapts; see `bundled`).
fn reference() -> Geometry {
    super::bundled::hand_tuned("reference.toml")
}

/// Coarse settings that keep the dev-profile tests fast.
fn coarse(order: Order) -> FemSettings {
    FemSettings {
        order,
        mesh_scale: MeshScale::new(4.0).unwrap(),
        ..Default::default()
    }
}

#[test]
fn reference_solve_attracts_the_plate_and_force_methods_agree() {
    let g = reference();
    let r = fem::solve(&g, &coarse(Order::Quadratic), 62.4e-6, 0.15)
        .unwrap()
        .solution
        .report;
    assert!(r.force_n > 0.0 && r.force_n.is_finite());
    assert!(
        r.force_disagreement.is_some_and(|d| d < 5e-3),
        "VW {} vs MST {}",
        r.force_virtual_work_n,
        r.force_stress_tensor_n
    );
    assert!(r.newton_iterations > 1, "the steel is nonlinear");
    let ni = 252.0 * 0.15;
    let k = 2.0 * stiffact::materials::MU0 * r.force_n / (ni * ni);
    assert!((k - r.k_permeance.unwrap()).abs() <= 1e-12 * k);
    assert!((r.inductance_h - r.flux_linkage_wb / 0.15).abs() <= 1e-12 * r.inductance_h);
    let json = serde_json::to_value(&r).unwrap();
    for key in [
        "force_n",
        "force_stress_tensor_n",
        "force_virtual_work_n",
        "flux_linkage_wb",
        "inductance_h",
        "incremental_inductance_h",
        "coenergy_j",
        "k_permeance",
        "b_max_t",
        "nodes",
        "newton_iterations",
    ] {
        assert!(json.get(key).is_some(), "JSON key {key}");
    }
}

#[test]
fn reference_virtual_work_is_the_coenergy_derivative_between_morphed_gaps() {
    let g = reference();
    let s = coarse(Order::Linear);
    let morph = fem::build_mesh(&g, &s, 50e-6).unwrap();
    let eng = fem::engine_for(&g, &morph, &s).unwrap();
    let mut ls = eng.linear_solver();
    let at = |gap: f64, ls: &mut _| {
        let m = morph.at_gap(gap).unwrap();
        let p = eng.prepare(&m).unwrap();
        eng.solve(&p, 0.3, None, ls).unwrap().report
    };
    let (g0, h) = (60e-6, 0.1e-6);
    let r = at(g0, &mut ls);
    let (wp, wm) = (
        at(g0 + h, &mut ls).coenergy_j,
        at(g0 - h, &mut ls).coenergy_j,
    );
    let fd = -(wp - wm) / (2.0 * h);
    assert!(
        (fd - r.force_virtual_work_n).abs() < 1e-4 * fd,
        "FD {fd} vs VW {}",
        r.force_virtual_work_n
    );
    assert!(
        (fd - r.force_stress_tensor_n).abs() < 1e-2 * fd,
        "FD {fd} vs MST {}",
        r.force_stress_tensor_n
    );
}

#[test]
fn reference_open_boundary_doubling_moves_force_and_flux_linkage_below_0p1_percent() {
    let g = reference();
    let mut raw = g.raw.clone();
    let outer = raw.get_mut("outer").and_then(|o| o.as_table_mut()).unwrap();
    outer.insert("extent_mm".into(), toml::Value::Float(120.0));
    let g2 = Geometry::from_table(raw, "reference-doubled").unwrap();
    let s = FemSettings {
        outer: OuterChoice::Asymptotic,
        ..coarse(Order::Quadratic)
    };
    let a = fem::solve(&g, &s, 100e-6, 0.3).unwrap().solution.report;
    let b = fem::solve(&g2, &s, 100e-6, 0.3).unwrap().solution.report;
    let df = ((a.force_n - b.force_n) / b.force_n).abs();
    let dl = ((a.flux_linkage_wb - b.flux_linkage_wb) / b.flux_linkage_wb).abs();
    assert!(df < 1e-3 && dl < 1e-3, "force {df:e}, flux linkage {dl:e}");
}

#[test]
fn sweep_is_deterministic_regardless_of_thread_count_and_maps_for_mechanics() {
    let g = reference();
    let s = coarse(Order::Linear);
    let gaps = [100e-6, 20e-6, 60e-6];
    let currents = [0.1, 0.3];
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| fem::sweep(&g, &s, &gaps, &currents).unwrap())
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a.gaps_m, vec![20e-6, 60e-6, 100e-6]);
    for (p, q) in a.points.iter().zip(&b.points) {
        assert_eq!(p.force_n.to_bits(), q.force_n.to_bits());
        assert_eq!(p.flux_linkage_wb.to_bits(), q.flux_linkage_wb.to_bits());
    }
    // force grows with current and falls with gap
    assert!(a.at(0, 1).force_n > a.at(0, 0).force_n);
    assert!(a.at(0, 0).force_n > a.at(2, 0).force_n);
    let map = a.magnetic_map();
    assert_eq!(map.currents_a, vec![0.0, 0.1, 0.3]);
    assert_eq!(map.force_n.len(), 9);
    assert_eq!(map.force_n[0], 0.0);
    let nc = map.currents_a.len();
    assert_eq!(map.force_n[nc + 2], a.at(1, 1).force_n);
    let csv = stiffact::report::field::sweep_table(&a)
        .to_csv_string()
        .unwrap();
    assert_eq!(csv.lines().count(), 1 + 6);
}

#[test]
fn bad_inputs_give_typed_errors_not_panics() {
    let g = reference();
    let s = coarse(Order::Linear);
    assert!(
        fem::solve(&g, &s, 1e-3, 0.1).is_err(),
        "gap outside the declared range"
    );
    assert!(fem::solve(&g, &s, 50e-6, f64::NAN).is_err());
    assert!(fem::sweep(&g, &s, &[], &[0.1]).is_err());
    for bad in [-1.0, 0.0, 1e-3, 1e3, f64::NAN] {
        assert!(MeshScale::new(bad).is_err(), "mesh scale {bad} refused");
    }
}

#[test]
fn field_picture_and_vtk_are_written_from_a_solve() {
    let g = reference();
    let solved = fem::solve(&g, &coarse(Order::Linear), 62.4e-6, 0.15).unwrap();
    let data = fem::field_data(&solved);
    let svg = stiffact::report::field_picture::field_svg(&data, 10).unwrap();
    assert!(svg.contains("<svg") && svg.contains("<image") && svg.contains("<polyline"));
    let vtk = stiffact::report::field::vtk_text(&data);
    assert!(vtk.contains(&format!("POINTS {} double", data.points.len())));
    let segs = stiffact::report::field::iso_segments(
        &data,
        &data.flux_wb,
        0.5 * data.flux_wb.iter().cloned().fold(0.0, f64::max),
    );
    assert!(!segs.is_empty(), "a flux line crosses the device");
}

#[test]
fn delaunay_and_structured_meshes_give_the_same_force_and_flux_to_0p2_percent() {
    // Two independent meshes of the same geometry (P2, mesh scale 2), both morphed from the
    // nominal gap: the discretisation errors measured by `cargo bench --bench mesher` are
    // 0.1-0.2 % for each at this scale, so a larger difference is a bug in one of them.
    let mut geom = reference();
    let s = FemSettings {
        order: Order::Quadratic,
        mesh_scale: MeshScale::new(2.0).unwrap(),
        ..Default::default()
    };
    let mut out = Vec::new();
    for method in [MeshMethod::Structured, MeshMethod::Delaunay] {
        geom.mesh.method = method;
        let morph = fem::build_mesh(&geom, &s, geom.gap.nominal_m).unwrap();
        assert_eq!(morph.method, method);
        let eng = fem::engine_for(&geom, &morph, &s).unwrap();
        let mesh = morph.at_gap(62.4e-6).unwrap();
        let prep = eng.prepare(&mesh).unwrap();
        let mut ls = eng.linear_solver();
        out.push(eng.solve(&prep, 0.15, None, &mut ls).unwrap().report);
    }
    let df = out[1].force_n / out[0].force_n - 1.0;
    let dl = out[1].flux_linkage_wb / out[0].flux_linkage_wb - 1.0;
    assert!(
        df.abs() < 2e-3,
        "force: structured {} N, Delaunay {} N",
        out[0].force_n,
        out[1].force_n
    );
    assert!(dl.abs() < 2e-3, "flux linkage differs by {dl:e}");
    // Virtual work and the stress tensor agree on the Delaunay mesh too.
    let d = &out[1];
    assert!(
        (d.force_n / d.force_stress_tensor_n - 1.0).abs() < 1e-3,
        "{d:?}"
    );
}

#[test]
fn an_adaptation_ends_on_the_same_mesh_and_values_on_one_thread_and_on_two() {
    // its rounds after the first solve every pair in parallel from its given start
    let g = reference();
    let s = FemSettings {
        order: Order::Quadratic,
        mesh_scale: MeshScale::new(8.0).unwrap(),
        ..Default::default()
    };
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                fem::Problem::adapted_over(&g, &s, &[10e-6, 200e-6], &[0.1, 0.3], 2e-3, 6).unwrap()
            })
    };
    let ((p1, h1), (p2, h2)) = (run(1), run(2));
    assert!(h1.len() > 2, "more than one round after the first: {h1:?}");
    assert_eq!(h1.len(), h2.len());
    for (a, b) in h1.iter().zip(&h2) {
        assert_eq!(a.0, b.0, "nodes per round");
        assert_eq!(
            (a.1.to_bits(), a.2.to_bits()),
            (b.1.to_bits(), b.2.to_bits())
        );
    }
    assert_eq!(p1.warm.len(), 4);
    for (a, b) in p1.warm.iter().zip(&p2.warm) {
        let (ra, rb) = (&a.solution.report, &b.solution.report);
        assert_eq!((a.gap_m, a.current_a), (b.gap_m, b.current_a));
        assert_eq!(ra.force_n.to_bits(), rb.force_n.to_bits());
        assert_eq!(ra.flux_linkage_wb.to_bits(), rb.flux_linkage_wb.to_bits());
    }
}

#[test]
fn adaptive_refinement_reaches_the_target_at_every_gap_of_the_range_on_one_topology() {
    let g = reference();
    let s = FemSettings {
        order: Order::Quadratic,
        mesh_scale: MeshScale::new(8.0).unwrap(),
        ..Default::default()
    };
    // 1e-3: the Delaunay start mesh of the adaptation (mesh.method auto) already meets 5e-3
    let target = 1e-3;
    let (p, hist) = fem::Problem::adapted(&g, &s, &[10e-6, 200e-6], 0.3, target, 6).unwrap();
    eprintln!("adaptive history (nodes, |F est|, |lambda est|): {hist:?}");
    let last = hist.last().unwrap();
    assert!(last.1 <= target && last.2 <= target, "{hist:?}");
    assert!(hist.len() > 1 && last.0 > hist[0].0, "it refined: {hist:?}");
    // one topology for the range: the sweep morphs it to gaps it was not adapted at
    let sw = p.sweep(&[10e-6, 62.4e-6, 200e-6], &[0.3], &|| {}).unwrap();
    assert_eq!(sw.nodes, last.0);
    // the true error fell: against the default mesh (8x finer than the start), at 10 um
    let fine = fem::solve(
        &g,
        &FemSettings {
            mesh_scale: MeshScale::ONE,
            ..s.clone()
        },
        10e-6,
        0.3,
    )
    .unwrap()
    .solution
    .report;
    let start = fem::solve(&g, &s, 10e-6, 0.3).unwrap().solution.report;
    let adapted = sw.at(0, 0);
    let err = |r: &fem::SolveReport| (r.force_n / fine.force_n - 1.0).abs();
    let lerr = |r: &fem::SolveReport| (r.flux_linkage_wb / fine.flux_linkage_wb - 1.0).abs();
    eprintln!(
        "true error vs scale 1: start F {:.2e} lambda {:.2e}; adapted F {:.2e} lambda {:.2e}",
        err(&start),
        lerr(&start),
        err(adapted),
        lerr(adapted)
    );
    assert!(lerr(adapted) < 0.7 * lerr(&start));
    assert!(
        err(adapted) < err(&start),
        "adapted {} vs start {}",
        err(adapted),
        err(&start)
    );
}

#[test]
fn mesh_target_error_in_the_file_adapts_the_mesh_and_newton_stops_well_below_it() {
    let text = super::bundled::hand_tuned_text("reference.toml");
    let target = 2e-3;
    let edited = text.replacen(
        "[mesh]\nadapt = false\n",
        &format!("[mesh]\nrefine = 6\ntarget_error = {target}\n"),
        1,
    );
    let g = Geometry::from_str(&edited, "reference-adaptive.toml").unwrap();
    assert_eq!(g.mesh.target_error, Some(target));
    let s = FemSettings::default();
    let (gaps, currents) = ([62.4e-6], [0.05, 0.15]);
    let sw = fem::sweep(&g, &s, &gaps, &currents).unwrap();
    let last = *sw.adaptation.last().expect("the mesh was adapted");
    assert!(last.1 <= target && last.2 <= target, "{:?}", sw.adaptation);
    // Against the default P2 mesh of the file's sizes (true error about 4e-4 there,
    // validation/fem.md section 7): within the target plus that error, on a quarter of the
    // nodes or fewer.
    let fine = fem::sweep(&reference(), &s, &gaps, &currents).unwrap();
    for (a, f) in sw.points.iter().zip(&fine.points) {
        let ef = (a.force_n / f.force_n - 1.0).abs();
        let el = (a.flux_linkage_wb / f.flux_linkage_wb - 1.0).abs();
        eprintln!(
            "I = {} A: {} vs {} nodes, F error {ef:.2e}, lambda error {el:.2e}",
            a.current_a, sw.nodes, fine.nodes
        );
        assert!(ef <= target + 5e-4 && el <= target + 5e-4, "{ef} {el}");
    }
    assert!(4 * sw.nodes < fine.nodes, "{} vs {}", sw.nodes, fine.nodes);
    // The error-controlled Newton stop (1 % of the target) against the strict default stop on
    // the same adapted mesh: no more steps, and the answer within 1 % of the target.
    // Both from A = 0: the adaptation's fields (warm starts) are dropped, so the steps
    // counted are the stopping rule's alone.
    let mut p = fem::Problem::for_range(&g, &s, &gaps, &currents).unwrap();
    p.warm.clear();
    let strict = fem::Problem {
        engine: fem::engine_for(&reference(), &p.morph, &s).unwrap(),
        morph: p.morph.clone(),
        settings: s.clone(),
        adaptation: Vec::new(),
        warm: Vec::new(),
        fine: None,
    };
    let loose = p.solve(62.4e-6, 0.15).unwrap().solution.report;
    let tight = strict.solve(62.4e-6, 0.15).unwrap().solution.report;
    eprintln!(
        "Newton steps: error-controlled {}, strict {}",
        loose.newton_iterations, tight.newton_iterations
    );
    assert!(loose.newton_iterations <= tight.newton_iterations);
    assert!((loose.force_n / tight.force_n - 1.0).abs() <= 1e-2 * target);
    assert!((loose.flux_linkage_wb / tight.flux_linkage_wb - 1.0).abs() <= 1e-2 * target);
}

#[test]
fn a_target_error_outside_its_range_is_refused_naming_the_key() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/geometries/reference.toml"
    ))
    .unwrap();
    for bad in ["1e-6", "0.5", "-1e-3"] {
        let edited = text.replacen("[mesh]\n", &format!("[mesh]\ntarget_error = {bad}\n"), 1);
        let e = Geometry::from_str(&edited, "r.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("mesh.target_error"), "{bad}: {e}");
    }
}

#[test]
fn with_a_target_error_mesh_scale_scales_the_start_mesh_and_the_target_still_holds() {
    // The bundled reference.toml as shipped: `refine = 6`, `target_error = 5e-4`. A mesh
    // scale multiplies the start mesh's sizes (2x coarser: fewer nodes); the
    // adaptation then refines either start until the estimate meets the file's target.
    let g = Geometry::from_file(super::util::root().join("geometries/reference.toml")).unwrap();
    let target = g.mesh.target_error.expect("the bundled file adapts");
    let mut starts = Vec::new();
    for scale in [1.0, 2.0] {
        let s = FemSettings {
            mesh_scale: MeshScale::new(scale).unwrap(),
            ..Default::default()
        };
        let p = fem::Problem::for_range(&g, &s, &[62.4e-6], &[0.15]).unwrap();
        let (first, last) = (p.adaptation[0], *p.adaptation.last().unwrap());
        assert!(last.1 <= target && last.2 <= target, "{:?}", p.adaptation);
        assert_eq!(last.0, p.nodes());
        starts.push(first.0);
    }
    // The start mesh is the Delaunay mesher's: the gap keeps its structured layers at any
    // scale, so twice the sizes gives about half the nodes (4151 and 2102 on 2026-12-23).
    let ratio = starts[0] as f64 / starts[1] as f64;
    assert!((1.5..6.0).contains(&ratio), "start meshes {starts:?}");
}

#[test]
fn an_adaptation_that_runs_out_of_refinements_is_an_error_naming_the_target() {
    // Never a silent stop: one refinement from the coarse start cannot reach 1e-4.
    let g = reference();
    let s = FemSettings {
        mesh_scale: MeshScale::new(8.0).unwrap(),
        ..Default::default()
    };
    let e = fem::Problem::adapted(&g, &s, &[62.4e-6], 0.15, 1e-4, 1)
        .err()
        .expect("the target is out of reach");
    assert!(
        matches!(e, fem::FemError::TargetNotReached { steps: 1, .. }),
        "{e}"
    );
    let text = e.to_string();
    assert!(
        text.contains("mesh.target_error = 1e-4 not reached"),
        "{text}"
    );
}
