//! Benchmark (fem): mesh-convergence and timing table on the reference geometries, and sweep
//! timings. Release binary printing tables: `cargo bench --bench fem` (add `-- quick` for fewer
//! levels). Times are wall-clock on one thread per solve (the machine is shared: quote ratios).

#[path = "common/mod.rs"]
mod common;

use std::time::Instant;

use stiffact::fem::{self, FemSettings};
use stiffact::geometry::Geometry;
use stiffact::mesh::Order;

struct Row {
    order: Order,
    scale: f64,
    nodes: usize,
    unknowns: usize,
    setup_s: f64,
    solve_s: f64,
    newton: usize,
    force: f64,
    force_mst: f64,
    flux: f64,
}

fn run(geom: &Geometry, order: Order, scale: f64, gap: f64, current: f64) -> Row {
    let s = FemSettings {
        order,
        mesh_scale: stiffact::geometry::MeshScale::new(scale).expect("scale"),
        ..Default::default()
    };
    let t0 = Instant::now();
    let morph = fem::build_mesh(geom, &s, gap).expect("mesh");
    let eng = fem::engine_for(geom, &morph, &s).expect("engine");
    let mesh = morph.at_gap(gap).expect("gap");
    let prep = eng.prepare(&mesh).expect("prepare");
    let mut ls = eng.linear_solver();
    let setup_s = t0.elapsed().as_secs_f64();
    // best of 3 (the machine is shared)
    let mut best = f64::INFINITY;
    let mut rep = None;
    for _ in 0..3 {
        let t = Instant::now();
        let sol = eng.solve(&prep, current, None, &mut ls).expect("solve");
        best = best.min(t.elapsed().as_secs_f64());
        rep = Some(sol.report);
    }
    let r = rep.expect("report");
    Row {
        order,
        scale,
        nodes: r.nodes,
        unknowns: r.unknowns,
        setup_s,
        solve_s: best,
        newton: r.newton_iterations,
        force: r.force_n,
        force_mst: r.force_stress_tensor_n,
        flux: r.flux_linkage_wb,
    }
}

fn table(title: &str, geom: &Geometry, scales: &[f64], gap: f64, current: f64) {
    println!("\n## {title}: gap {:.1} um, I = {current} A", gap * 1e6);
    let mut rows = Vec::new();
    for order in [Order::Linear, Order::Quadratic] {
        for &sc in scales {
            rows.push(run(geom, order, sc, gap, current));
        }
    }
    // reference: the finest quadratic level
    let fine = rows
        .iter()
        .filter(|r| r.order == Order::Quadratic)
        .min_by(|a, b| a.scale.total_cmp(&b.scale))
        .map(|r| (r.force, r.flux))
        .unwrap_or((f64::NAN, f64::NAN));
    println!("| order | mesh scale | nodes | unknowns | setup ms | solve ms | Newton | F_vw N | F_mst N | F err vs finest | lambda Wb | lambda err |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in &rows {
        println!(
            "| {:?} | {} | {} | {} | {:.1} | {:.1} | {} | {:.6} | {:.6} | {:+.3e} | {:.6e} | {:+.3e} |",
            r.order,
            r.scale,
            r.nodes,
            r.unknowns,
            r.setup_s * 1e3,
            r.solve_s * 1e3,
            r.newton,
            r.force,
            r.force_mst,
            (r.force - fine.0) / fine.0,
            r.flux,
            (r.flux - fine.1) / fine.1
        );
    }
}

/// Time of the pieces of one Newton step, and the Newton history, on one mesh.
fn profile(geom: &Geometry, order: Order, scale: f64, gap: f64, current: f64) {
    use stiffact::fem::system;
    let s = FemSettings {
        order,
        mesh_scale: stiffact::geometry::MeshScale::new(scale).expect("scale"),
        ..Default::default()
    };
    let morph = fem::build_mesh(geom, &s, gap).expect("mesh");
    let t = Instant::now();
    let eng = fem::engine_for(geom, &morph, &s).expect("engine");
    let t_sym = t.elapsed().as_secs_f64();
    let mesh = morph.at_gap(gap).expect("gap");
    let t = Instant::now();
    let prep = eng.prepare(&mesh).expect("prepare");
    let t_prep = t.elapsed().as_secs_f64();
    let mut ls = eng.linear_solver();
    let sol = eng.solve(&prep, current, None, &mut ls).expect("solve");
    let data = eng.cell_data_public();
    let t = Instant::now();
    let _ = system::assemble(
        &eng.topo,
        &prep.disc,
        &data,
        &sol.a_phi,
        Some(&mut ls.values),
    );
    let t_asm = t.elapsed().as_secs_f64();
    let t = Instant::now();
    ls.factorize(&eng.topo).expect("factorize");
    let t_fac = t.elapsed().as_secs_f64();
    let mut x = vec![1.0; eng.topo.n_dof];
    let t = Instant::now();
    ls.solve(&mut x);
    let t_sol = t.elapsed().as_secs_f64();
    println!(
        "profile {order:?} x{scale}: {} unknowns, nnz {}: symbolic+setup {:.1} ms, prepare {:.1} ms, assemble {:.1} ms, factorize {:.1} ms, solve {:.1} ms",
        eng.topo.n_dof, eng.topo.nnz(), t_sym * 1e3, t_prep * 1e3, t_asm * 1e3, t_fac * 1e3, t_sol * 1e3
    );
    for st in &sol.report.newton.steps {
        println!(
            "   residual {:.3e} update {:.3e} alpha {}",
            st.residual, st.update, st.alpha
        );
    }
}

/// Where the time of a sweep goes: setup (mesh, numbering + symbolic factorization), then per
/// solve the Newton pieces (assembly, numeric factorization, triangular solves, the rest of the
/// Newton loop: line-search vector work), d lambda/dI, forces and the other post-processing.
/// Summed over all solves of the sweep; wall time on `threads` threads.
fn sweep_profile(label: &str, geom: &Geometry, gaps: &[f64], currents: &[f64], threads: usize) {
    let s = FemSettings::default();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    let t = Instant::now();
    let morph = fem::build_mesh(geom, &s, gaps[0]).expect("mesh");
    let t_mesh = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let eng = fem::engine_for(geom, &morph, &s).expect("engine");
    let t_sym = t.elapsed().as_secs_f64();
    println!(
        "\nunknowns {}, nnz(K lower) {}, nnz(L) {}",
        eng.topo.n_dof,
        eng.topo.nnz(),
        eng.topo.symbolic.len_val()
    );
    let t = Instant::now();
    let sw = pool.install(|| fem::sweep(geom, &s, gaps, currents).expect("sweep"));
    let wall = t.elapsed().as_secs_f64();
    let (mut asm, mut nasm, mut fac, mut nfac, mut sol, mut nsol, mut newton) =
        (0.0, 0, 0.0, 0, 0.0, 0, 0.0);
    let (mut inc, mut frc, mut oth) = (0.0, 0.0, 0.0);
    let mut steps = Vec::new();
    for p in &sw.points {
        let t = &p.newton.timing;
        asm += t.assemble_s;
        nasm += t.assemblies;
        fac += t.factorize_s;
        nfac += t.factorizations;
        sol += t.solve_s;
        nsol += t.solves;
        newton += t.total_s;
        inc += p.timing.incremental_s;
        frc += p.timing.forces_s;
        oth += p.timing.other_post_s;
        steps.push(p.newton_iterations);
    }
    let total: usize = steps.iter().sum();
    let cpu = newton + inc + frc + oth;
    println!(
        "\n### {label}: {} gaps x {} currents, {} nodes, {threads} thread(s): sweep wall {wall:.3} s, Newton steps {total} {steps:?}",
        gaps.len(),
        currents.len(),
        sw.nodes
    );
    println!("| piece | count | s (summed over solves) | share of solve time |");
    println!("|---|---|---|---|");
    let row = |name: &str, n: String, x: f64| {
        println!("| {name} | {n} | {x:.3} | {:.1} % |", 100.0 * x / cpu);
    };
    println!("| setup: mesh (not in sweep wall) | 1 | {t_mesh:.3} | - |");
    println!("| setup: numbering + symbolic LLT | 1 | {t_sym:.3} | - |");
    row(
        "Newton: assembly (residual, energy, tangent)",
        nasm.to_string(),
        asm,
    );
    row("Newton: numeric LLT", nfac.to_string(), fac);
    row("Newton: triangular solve", nsol.to_string(), sol);
    row(
        "Newton: rest (line-search vectors, norms, copies)",
        "-".into(),
        newton - asm - fac - sol,
    );
    row("d lambda/dI (1 solve)", sw.points.len().to_string(), inc);
    row("forces (VW + MST)", sw.points.len().to_string(), frc);
    row("energies, flux, peak B", sw.points.len().to_string(), oth);
    row("total in Engine::solve", sw.points.len().to_string(), cpu);
}

/// The reference geometry with a 0.2 mm x 45 deg chamfer on the outer top corner of the centre
/// pole (a slanted edge: meshed by the Delaunay mesher).
fn chamfered(dir: &str, hand_tuned: bool) -> Geometry {
    let text = std::fs::read_to_string(format!("{dir}reference.toml")).expect("reference.toml");
    let text = if hand_tuned {
        common::hand_tuned_text("reference.toml")
    } else {
        text
    };
    let text = text.replace(
        "[3.0, 3.0], [1.2, 3.0]",
        "[3.0, 2.8], [2.8, 3.0], [1.2, 3.0]",
    );
    assert!(text.contains("[2.8, 3.0]"), "chamfer edit applied");
    Geometry::from_table(text.parse().expect("toml"), "reference-chamfered").expect("geometry")
}

/// Error-estimate table: per case, uniform P2 meshes of the hand-tuned sizes, the mesh the
/// bundled file adapts to (`refine = 6`, `target_error = 5e-4`: `Problem::for_range` at the
/// case's gap and current, as `stiffact solve` does) and the fine reference (hand-tuned sizes
/// at mesh scale 0.5). CPU is the process's (the cases run one after another).
fn estimate_table() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/geometries/");
    let tuned = common::hand_tuned("reference.toml");
    let bundled = Geometry::from_file(format!("{dir}reference.toml")).expect("reference.toml");
    let (tuned_chamfer, bundled_chamfer) = (chamfered(dir, true), chamfered(dir, false));
    let (tc, bc) = (&tuned_chamfer, &bundled_chamfer);
    let cases: [(&str, &Geometry, &Geometry, f64, f64); 6] = [
        ("reference", &tuned, &bundled, 10e-6, 0.6),
        ("reference", &tuned, &bundled, 62.4e-6, 0.15),
        ("reference", &tuned, &bundled, 200e-6, 0.3),
        ("chamfered pole", tc, bc, 10e-6, 0.6),
        ("chamfered pole", tc, bc, 62.4e-6, 0.15),
        ("chamfered pole", tc, bc, 200e-6, 0.3),
    ];
    println!("| case | mesh | unknowns | F N | F est. err | F true err | lambda Wb | lambda est. err | lambda true err | Newton | CPU s |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    let settings = |sc: f64| FemSettings {
        order: Order::Quadratic,
        mesh_scale: stiffact::geometry::MeshScale::new(sc).expect("scale"),
        ..Default::default()
    };
    for (name, tuned, bundled, gap, cur) in cases {
        let fine = fem::solve(tuned, &settings(0.5), gap, cur).expect("reference solve");
        let (f_ref, l_ref) = (
            fine.solution.report.force_n,
            fine.solution.report.flux_linkage_wb,
        );
        let case = format!("{name} {:.1} um {cur} A", gap * 1e6);
        let row = |label: &str, s: &fem::SolveReport, cpu: f64| {
            let e = &s.estimated_error;
            println!(
                "| {case} | {label} | {} | {:.6} | {:+.2e} | {:+.2e} | {:.6e} | {:+.2e} | {:+.2e} | {} | {cpu:.3} |",
                s.unknowns,
                s.force_n,
                e.force_rel,
                (f_ref - s.force_n) / s.force_n,
                s.flux_linkage_wb,
                e.flux_linkage_rel,
                (l_ref - s.flux_linkage_wb) / s.flux_linkage_wb,
                s.newton_iterations,
            );
        };
        for sc in [4.0, 2.0, 1.0] {
            let c0 = common::cpu_s();
            let p = fem::Problem::new(tuned, &settings(sc), gap).expect("problem");
            let s = p.solve(gap, cur).expect("solve").solution.report;
            row(
                &format!("hand-tuned sizes x {sc}"),
                &s,
                common::cpu_s() - c0,
            );
        }
        let c0 = common::cpu_s();
        let p = fem::Problem::for_range(bundled, &FemSettings::default(), &[gap], &[cur])
            .expect("adapt");
        let s = p.solve(gap, cur).expect("solve").solution.report;
        let cpu = common::cpu_s() - c0;
        row(
            &format!(
                "as bundled: adapted, {} refinements (CPU incl. adaptation)",
                p.adaptation.len() - 1
            ),
            &s,
            cpu,
        );
        println!(
            "| {case} | reference: hand-tuned x 0.5 | {} | {f_ref:.6} | | | {l_ref:.6e} | | | {} | |",
            fine.solution.report.unknowns, fine.solution.report.newton_iterations
        );
    }
}

fn main() {
    if std::env::args().any(|a| a == "estimate") {
        estimate_table();
        return;
    }
    if std::env::args().any(|a| a == "sweepprofile") {
        let g = common::hand_tuned("reference.toml");
        let cur = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6];
        sweep_profile("reference, 10 um", &g, &[10e-6], &cur, 1);
        if std::env::args().any(|a| a == "ref") {
            return;
        }
        let p = common::hand_tuned("prototype.toml");
        let input = stiffact::design::input::DesignInput::from_text(
            &common::hand_tuned_text("prototype.toml"),
            "prototype.toml",
        )
        .expect("design input");
        let (gaps, currents) = stiffact::design::model::domain(&input)
            .expect("domain")
            .start_nodes();
        sweep_profile("prototype, design grid", &p, &gaps, &currents, 1);
        if std::env::args().any(|a| a == "threads2") {
            sweep_profile("prototype, design grid", &p, &gaps, &currents, 2);
        }
        return;
    }
    let quick = std::env::args().any(|a| a == "quick");
    if std::env::args().any(|a| a == "profile") {
        let g = common::hand_tuned("reference.toml");
        profile(&g, Order::Quadratic, 4.0, 62.4e-6, 0.15);
        profile(&g, Order::Linear, 1.0, 62.4e-6, 0.15);
        profile(&g, Order::Quadratic, 4.0, 10e-6, 0.6);
        return;
    }
    let nonlinear = common::hand_tuned("reference.toml");
    let linear = common::hand_tuned("reference-linear.toml");
    let scales: &[f64] = if quick {
        &[8.0, 4.0, 2.0, 1.0]
    } else {
        &[8.0, 4.0, 2.0, 1.0, 0.5]
    };
    println!("# stiffact fem benchmark (release, one thread per solve)");
    let sweeps_only = std::env::args().any(|a| a == "sweeps");
    if !sweeps_only {
        tables(&linear, &nonlinear, scales);
    }
    sweeps(&nonlinear);
}

fn tables(linear: &Geometry, nonlinear: &Geometry, scales: &[f64]) {
    table(
        "reference-linear (mu_r 1000)",
        linear,
        scales,
        62.4e-6,
        0.15,
    );
    table(
        "reference (nonlinear B-H)",
        nonlinear,
        scales,
        62.4e-6,
        0.15,
    );
    table(
        "reference (nonlinear B-H), saturated",
        nonlinear,
        scales,
        10e-6,
        0.6,
    );
}

fn sweeps(nonlinear: &Geometry) {
    println!("\n## sweeps (reference, nonlinear)");
    println!("| case | order | mesh scale | nodes | threads | wall s | Newton steps (total) |");
    println!("|---|---|---|---|---|---|---|");
    let threads = rayon::current_num_threads();
    for (order, sc) in [
        (Order::Linear, 2.0),
        (Order::Quadratic, 4.0),
        (Order::Quadratic, 2.0),
    ] {
        let s = FemSettings {
            order,
            mesh_scale: stiffact::geometry::MeshScale::new(sc).expect("scale"),
            ..Default::default()
        };
        let gaps = [10e-6, 25e-6, 50e-6, 62.4e-6, 100e-6, 200e-6];
        let currents = [0.1, 0.2, 0.3, 0.45, 0.6];
        let t = Instant::now();
        let sw = fem::sweep(nonlinear, &s, &gaps, &currents).expect("sweep");
        let wall = t.elapsed().as_secs_f64();
        let it: usize = sw.points.iter().map(|p| p.newton_iterations).sum();
        println!(
            "| 6 gaps x 5 currents | {order:?} | {sc} | {} | {threads} | {wall:.3} | {it} |",
            sw.nodes
        );
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .expect("pool");
        let t = Instant::now();
        let sw1 = one.install(|| fem::sweep(nonlinear, &s, &[10e-6], &currents).expect("sweep"));
        let wall1 = t.elapsed().as_secs_f64();
        let it1: usize = sw1.points.iter().map(|p| p.newton_iterations).sum();
        let per: Vec<String> = sw1
            .points
            .iter()
            .map(|p| p.newton_iterations.to_string())
            .collect();
        println!(
            "| 10 um x 5 currents | {order:?} | {sc} | {} | 1 | {wall1:.3} | {it1} ({}) |",
            sw1.nodes,
            per.join(", ")
        );
    }
}
