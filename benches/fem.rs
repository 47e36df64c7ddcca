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

/// Two-level probe: per case, the bundled adaptation's mesh, the solve on it, the solve on its
/// uniform refinement (the estimate) and on the refinement of that (a reference).
fn bound_probe() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/geometries/");
    let bundled = Geometry::from_file(format!("{dir}reference.toml")).expect("reference.toml");
    let chamfer = chamfered(dir, false);
    let cases: [(&str, &Geometry, f64, f64, f64, f64); 6] = [
        ("reference", &bundled, 10e-6, 0.6, 26.846518, 9.366128e-3),
        ("reference", &bundled, 62.4e-6, 0.15, 3.570148, 3.598330e-3),
        ("reference", &bundled, 200e-6, 0.3, 1.635686, 2.802944e-3),
        ("chamfered", &chamfer, 10e-6, 0.6, 27.182735, 9.215917e-3),
        ("chamfered", &chamfer, 62.4e-6, 0.15, 3.254765, 3.355389e-3),
        ("chamfered", &chamfer, 200e-6, 0.3, 1.522118, 2.675163e-3),
    ];
    println!("| case | nodes | F err est (2-level) | F err (4x ref) | F true (x0.5) | recovered est | lambda est | lambda (4x ref) | lambda true | recovered | Newton f/ff | CPU coarse/fine/ff |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for (name, g, gap, cur, f_ref, l_ref) in cases {
        let p = fem::Problem::for_range(g, &FemSettings::default(), &[gap], &[cur]).expect("adapt");
        let c0 = common::cpu_s();
        let coarse = p.solve(gap, cur).expect("solve").solution;
        let c1 = common::cpu_s();
        let fl = fem::twolevel::FineLevel::new(&p.morph, &p.engine).expect("fine");
        let prep = fl.prepare(gap).expect("prep");
        let start = fl.prolong.apply(&coarse.a_phi);
        let mut ls = fl.engine.linear_solver();
        let fine = fl
            .engine
            .solve(&prep, cur, Some(&start), &mut ls)
            .expect("fine solve");
        {
            let cm = p.morph.at_gap(gap).expect("gap");
            let cprep = p.engine.prepare(&cm).expect("prep");
            let mut cls = p.engine.linear_solver();
            let cs = p
                .engine
                .solve(&cprep, cur, Some(&coarse.a_phi), &mut cls)
                .expect("c");
            let mut ls = fl.engine.linear_solver();
            let fs = fl
                .solve(&prep, cur, &p.engine, &cprep, &cs, &mut cls, &mut ls)
                .expect("fs");
            let sf: f64 = fs.force_share.iter().sum();
            let sl: f64 = fs.flux_share.iter().sum();
            let af: f64 = fs.force_share.iter().map(|x| x.abs()).sum();
            let al: f64 = fs.flux_share.iter().map(|x| x.abs()).sum();
            let mut one = fem::twolevel::FineLevel::new(&p.morph, &p.engine).expect("fine");
            one.engine.newton = fem::NewtonSettings {
                error_tol: Some(1.0),
                error_residual_tol: 1.0,
                eliminate: false,
                ..one.engine.newton
            };
            let mut ls1 = one.engine.linear_solver();
            let f1 = one
                .solve(&prep, cur, &p.engine, &cprep, &cs, &mut cls, &mut ls1)
                .expect("f1");
            one.engine.newton.eliminate = true;
            let f1e = one
                .solve(&prep, cur, &p.engine, &cprep, &cs, &mut cls, &mut ls1)
                .expect("f1");
            eprintln!(
                "  one step: F {:+.3e} (elim {:+.3e}) lambda {:+.3e} (elim {:+.3e}) [{} {}]",
                f1.force_n - cs.report.force_n,
                f1e.force_n - cs.report.force_n,
                f1.flux_linkage_wb - cs.report.flux_linkage_wb,
                f1e.flux_linkage_wb - cs.report.flux_linkage_wb,
                f1.newton.iterations,
                f1e.newton.iterations
            );
            eprintln!("  shares: F {:+.3e} (sum {:+.3e}, abs {:.3e}), lambda {:+.3e} (sum {:+.3e}, abs {:.3e}); newton {:?}",
                fs.force_n - cs.report.force_n, sf, af, fs.flux_linkage_wb - cs.report.flux_linkage_wb, sl, al,
                fs.newton.steps.iter().map(|s| s.residual).collect::<Vec<_>>());
        }
        let c2 = common::cpu_s();
        let ffl = fem::twolevel::FineLevel::new(&fl.morph, &fl.engine).expect("fine fine");
        let prep2 = ffl.prepare(gap).expect("prep");
        let start2 = ffl.prolong.apply(&fine.a_phi);
        let mut ls2 = ffl.engine.linear_solver();
        let ff = ffl
            .engine
            .solve(&prep2, cur, Some(&start2), &mut ls2)
            .expect("ff solve");
        let c3 = common::cpu_s();
        let (r, f, q) = (&coarse.report, &fine.report, &ff.report);
        let rel = |a: f64, b: f64| (a - b) / b.abs();
        println!(
            "| {name} {:.1} um {cur} A | {} | {:+.2e} | {:+.2e} | {:+.2e} | {:+.2e} | {:+.2e} | {:+.2e} | {:+.2e} | {:+.2e} | {}/{} | {:.3}/{:.3}/{:.3} |",
            gap * 1e6,
            r.nodes,
            rel(f.force_n, r.force_n),
            rel(q.force_n, r.force_n),
            rel(f_ref, r.force_n),
            r.estimated_error.force_rel,
            rel(f.flux_linkage_wb, r.flux_linkage_wb),
            rel(q.flux_linkage_wb, r.flux_linkage_wb),
            rel(l_ref, r.flux_linkage_wb),
            r.estimated_error.flux_linkage_rel,
            f.newton_iterations,
            q.newton_iterations,
            c1 - c0,
            c2 - c1,
            c3 - c2
        );
    }
}

/// Thread CPU time, s.
fn tcpu() -> f64 {
    // SAFETY: clock_gettime writes into the zeroed struct we pass.
    unsafe {
        let mut t: libc::timespec = std::mem::zeroed();
        libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t);
        t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
    }
}

/// Least thread CPU time (ms) of `n` runs of `f`.
fn best_ms(n: usize, mut f: impl FnMut()) -> f64 {
    (0..n)
        .map(|_| {
            let t = tcpu();
            f();
            tcpu() - t
        })
        .fold(f64::INFINITY, f64::min)
        * 1e3
}

/// Times of the pieces of a fine-level estimate on one adapted mesh (thread CPU, best of 5).
fn bound_costs(file: Option<&str>) {
    use stiffact::fem::system;
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/geometries/");
    let path = file.map_or(format!("{dir}reference.toml"), str::to_string);
    let g = Geometry::from_file(path).expect("geometry");
    let (gap, cur) = (10e-6, 0.6);
    let p = fem::Problem::for_range(&g, &FemSettings::default(), &[gap], &[cur]).expect("adapt");
    let coarse = p.solve(gap, cur).expect("solve").solution;
    let fl = fem::twolevel::FineLevel::new(&p.morph, &p.engine).expect("fine");
    let levels: [(&str, &stiffact::fem::Engine, stiffact::mesh::Mesh, Vec<f64>); 2] = [
        (
            "coarse",
            &p.engine,
            p.morph.at_gap(gap).expect("gap"),
            coarse.a_phi.clone(),
        ),
        (
            "fine",
            &fl.engine,
            fl.morph.at_gap(gap).expect("gap"),
            fl.prolong.apply(&coarse.a_phi),
        ),
    ];
    let t_ref = best_ms(5, || {
        let _ = p.morph.refined_uniformly();
    });
    let t_pro = best_ms(5, || {
        let _ = fem::probe::Prolongation::between(&p.morph.base, &fl.morph.base);
    });
    println!("refine uniformly {t_ref:.2} ms, prolongation {t_pro:.2} ms");
    for (name, eng, m, a) in levels {
        let outer = eng.topo.outer;
        let t_topo = best_ms(5, || {
            let _ = system::Topology::new(&m, outer).expect("topo");
        });
        let prep = eng.prepare(&m).expect("prep");
        let t_prep = best_ms(5, || {
            let _ = eng.prepare(&m).expect("prep");
        });
        let data = eng.cell_data_public();
        let mut ls = eng.linear_solver();
        let t_asm = best_ms(5, || {
            let _ = system::assemble(&eng.topo, &prep.disc, &data, &a, Some(&mut ls.values));
        });
        let t_fac = best_ms(5, || ls.factorize(&eng.topo).expect("fac"));
        let mut x = vec![1.0; eng.topo.n_dof];
        let t_sol = best_ms(5, || ls.solve(&mut x));
        println!("{name} {} dofs, nnz {}, L {}: topo+symbolic {t_topo:.2} ms, prepare {t_prep:.2} ms, assemble {t_asm:.2} ms, factorize {t_fac:.2} ms, solve {t_sol:.2} ms", eng.topo.n_dof, eng.topo.nnz(), eng.topo.symbolic.len_val());
    }
}

/// The reference geometry with the centre pole's top outer corner (stator vertex 6, (3.0, 3.0)
/// mm) rounded by a 0.2 mm fillet tangent to the gap face (Delaunay mesher, column path).
fn filleted(dir: &str) -> Geometry {
    let text = std::fs::read_to_string(format!("{dir}reference.toml")).expect("reference.toml");
    let anchor = "material = \"steel\"";
    let at = text.find(anchor).expect("stator") + anchor.len();
    let end = at + text[at..].find('\n').expect("line");
    let text = format!(
        "{}\nfillets = [{{ corner = 6, radius_mm = 0.2 }}]{}",
        &text[..end],
        &text[end..]
    );
    Geometry::from_table(text.parse().expect("toml"), "reference-filleted").expect("geometry")
}

/// The reference geometry with the coil window's two bottom corners (stator vertices 4 and 5,
/// (6.0, 0.8) and (3.0, 0.8) mm: re-entrant steel corners) rounded by 0.3 mm fillets.
fn filleted_window(dir: &str) -> Geometry {
    let text = std::fs::read_to_string(format!("{dir}reference.toml")).expect("reference.toml");
    let anchor = "material = \"steel\"";
    let at = text.find(anchor).expect("stator") + anchor.len();
    let end = at + text[at..].find('\n').expect("line");
    let text = format!(
        "{}\nfillets = [{{ corner = 4, radius_mm = 0.3 }}, {{ corner = 5, radius_mm = 0.3 }}]{}",
        &text[..end],
        &text[end..]
    );
    Geometry::from_table(text.parse().expect("toml"), "reference-filleted-window")
        .expect("geometry")
}

/// Sum of the absolute two-level shares of the force (`force`) or the flux linkage.
fn abs_share(s: &fem::Solution, force: bool) -> f64 {
    s.fine.as_ref().map_or(f64::NAN, |f| {
        let v = if force { &f.force_share } else { &f.flux_share };
        v.iter().map(|x| x.abs()).sum()
    })
}

/// Effectivity table of the error bound: per geometry (reference, chamfered pole, filleted
/// pole) the mesh its file's tolerance adapts to over gaps 10-200 um and currents 0.05-0.6 A
/// (`Problem::for_range`, as `stiffact sweep` does), every point of the 5 x 4 grid solved and
/// bounded on it, and the reference: the same point on the mesh refined uniformly twice,
/// solved from the prolongated fine solution. Effectivity = bound / |true error|.
fn bound_table(only: Option<&str>) {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/geometries/");
    let reference = Geometry::from_file(format!("{dir}reference.toml")).expect("reference.toml");
    let geoms = [
        ("reference", reference),
        ("chamfered pole", chamfered(dir, false)),
        ("filleted pole", filleted(dir)),
        ("filleted window", filleted_window(dir)),
    ];
    let gaps = [10e-6, 25e-6, 62.4e-6, 100e-6, 200e-6];
    let currents = [0.05, 0.15, 0.3, 0.6];
    println!("| case | nodes | F N | F bound | F true err | F eff. | lambda Wb | lambda bound | lambda true err | lambda eff. | ref. nodes | ref. kappa F / lambda | abs. shares F / lambda |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for (name, g) in &geoms {
        if only.is_some_and(|o| !name.starts_with(o)) {
            continue;
        }
        let c0 = common::cpu_s();
        let p =
            fem::Problem::for_range(g, &FemSettings::default(), &gaps, &currents).expect("adapt");
        let adapt_cpu = common::cpu_s() - c0;
        let f1 = fem::twolevel::FineLevel::new(&p.morph, &p.engine).expect("fine");
        let f2 = fem::twolevel::FineLevel::new(&f1.morph, &f1.engine).expect("fine fine");
        eprintln!(
            "{name}: {} nodes after {} refinements ({adapt_cpu:.1} s CPU), reference {} nodes",
            p.nodes(),
            p.adaptation.len() - 1,
            f2.morph.base.points.len()
        );
        for &gap in &gaps {
            let coarse: Vec<fem::Solution> = p
                .solve_continued(gap, &currents, &[], |s| s)
                .expect("sweep");
            let prep1 = f1.prepare(gap).expect("prep");
            let prep2 = f2.prepare(gap).expect("prep");
            let mut ls1 = f1.engine.linear_solver();
            let mut ls2 = f2.engine.linear_solver();
            for s in &coarse {
                let r = &s.report;
                let fine = s.solution_fine_a();
                let a1 = match fine {
                    Some(a) => a.to_vec(),
                    None => {
                        let start = f1.prolong.apply(&s.a_phi);
                        f1.engine
                            .solve_field(&prep1, r.current_a, Some(&start), &mut ls1)
                            .expect("fine")
                            .0
                    }
                };
                let start = f2.prolong.apply(&a1);
                let (a2, _) = f2
                    .engine
                    .solve_field(&prep2, r.current_a, Some(&start), &mut ls2)
                    .expect("reference solve");
                let (f_1, l_1) = (
                    f1.engine.force_vw(&prep1, &a1),
                    f1.engine.flux_linkage(&prep1, &a1),
                );
                let (f_ref, l_ref) = (
                    f2.engine.force_vw(&prep2, &a2),
                    f2.engine.flux_linkage(&prep2, &a2),
                );
                let b = r.error_bound();
                let (tf, tl) = (f_ref - r.force_n, l_ref - r.flux_linkage_wb);
                let (ef, el) = (b.force_n / tf.abs(), b.flux_linkage_wb / tl.abs());
                lo = lo.min(ef).min(el);
                hi = hi.max(ef).max(el);
                let kappa = |c: f64, f: f64, r: f64| (r - f) / (r - c);
                println!(
                    "| {name} {:.1} um {} A | {} | {:.6} | {:.2e} | {:+.2e} | {:.2} | {:.6e} | {:.2e} | {:+.2e} | {:.2} | {} | {:.2} / {:.2} | {:.2e} / {:.2e} |",
                    gap * 1e6,
                    r.current_a,
                    r.nodes,
                    r.force_n,
                    b.force_n / r.force_n.abs(),
                    tf / r.force_n.abs(),
                    ef,
                    r.flux_linkage_wb,
                    b.flux_linkage_wb / r.flux_linkage_wb.abs(),
                    tl / r.flux_linkage_wb.abs(),
                    el,
                    f2.morph.base.points.len(),
                    kappa(r.force_n, f_1, f_ref),
                    kappa(r.flux_linkage_wb, l_1, l_ref),
                    abs_share(s, true) / r.force_n.abs(),
                    abs_share(s, false) / r.flux_linkage_wb.abs(),
                );
            }
        }
    }
    println!("\neffectivity range {lo:.2} - {hi:.2}");
}

/// Where the two-level difference lives: per region the signed and absolute sums of the
/// shares, and the 12 largest cells, on the mesh adapted at one (gap, current).
fn bound_where(gap: f64, cur: f64) {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/geometries/");
    let g = Geometry::from_file(format!("{dir}reference.toml")).expect("reference.toml");
    let p = fem::Problem::for_range(&g, &FemSettings::default(), &[gap], &[cur]).expect("adapt");
    let s = p.solve(gap, cur).expect("solve").solution;
    let f = s.fine.as_ref().expect("fine");
    let m = &p.morph.base;
    println!(
        "{} nodes; F {:.6} est {:+.2e}; lambda {:.6e} est {:+.2e}",
        p.nodes(),
        s.report.force_n,
        s.report.estimated_error.force_rel,
        s.report.flux_linkage_wb,
        s.report.estimated_error.flux_linkage_rel
    );
    for (what, sh, v) in [
        ("force", &f.force_share, s.report.force_n),
        ("flux", &f.flux_share, s.report.flux_linkage_wb),
    ] {
        for (k, name) in m.region_names.iter().enumerate() {
            let (mut a, mut b, mut n) = (0.0, 0.0, 0);
            for (x, _) in sh.iter().zip(&m.cell_region).filter(|(_, &r)| r == k) {
                a += x;
                b += x.abs();
                n += 1;
            }
            println!(
                "{what} {name}: {n} cells, sum {:+.2e}, abs {:.2e}",
                a / v.abs(),
                b / v.abs()
            );
        }
        let mut order: Vec<usize> = (0..sh.len()).collect();
        order.sort_by(|&a, &b| sh[b].abs().total_cmp(&sh[a].abs()));
        for &c in order.iter().take(12) {
            let t = m.triangles[c];
            let cx = (m.points[t[0]][0] + m.points[t[1]][0] + m.points[t[2]][0]) / 3.0 * 1e3;
            let cz = (m.points[t[0]][1] + m.points[t[1]][1] + m.points[t[2]][1]) / 3.0 * 1e3;
            println!(
                "  {what} cell {c} {} at ({cx:.4}, {cz:.4}) mm area {:.2e} mm2: {:+.2e}",
                m.region_names[m.cell_region[c]],
                m.triangle_area(c) * 1e6,
                sh[c] / v.abs()
            );
        }
    }
}

/// Per-cell error reduction of one uniform refinement, on one case: the two-level shares of
/// the adapted mesh's cells against the shares one level finer, summed back onto them; split
/// into the cells touching a region corner and the rest.
fn bound_kappa(name: &str, gap: f64, cur: f64) {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/geometries/");
    let g = match name {
        "chamfered" => chamfered(dir, false),
        "filleted" => filleted(dir),
        _ => Geometry::from_file(format!("{dir}reference.toml")).expect("reference.toml"),
    };
    let gaps = [10e-6, 25e-6, 62.4e-6, 100e-6, 200e-6];
    let currents = [0.05, 0.15, 0.3, 0.6];
    let p = fem::Problem::for_range(&g, &FemSettings::default(), &gaps, &currents).expect("adapt");
    let s = p.solve(gap, cur).expect("solve").solution;
    let f1 = p.fine.as_ref().expect("fine");
    let fs = s.fine.as_ref().expect("fine solve");
    let prep1 = f1.prepare(gap).expect("prep");
    let mut ls1 = f1.engine.linear_solver();
    let start = f1.prolong.apply(&s.a_phi);
    let s1 = f1
        .engine
        .solve(&prep1, cur, Some(&start), &mut ls1)
        .expect("fine");
    let f2 = fem::twolevel::FineLevel::new(&f1.morph, &f1.engine).expect("ff");
    let prep2 = f2.prepare(gap).expect("prep");
    let mut ls2 = f2.engine.linear_solver();
    let fs2 = f2
        .solve(&prep2, cur, &f1.engine, &prep1, &s1, &mut ls1, &mut ls2)
        .expect("ff solve");
    // corner cells: a vertex where the region boundary turns (a vertex of a cell of another
    // region and not collinear...): approximate by vertices shared by >= 3 regions or on a
    // region boundary with a turning angle
    let m = &p.morph.base;
    let nv = m.vertex_count();
    let mut regions: Vec<Vec<usize>> = vec![Vec::new(); nv];
    for (c, t) in m.triangles.iter().enumerate() {
        for &v in t {
            if !regions[v].contains(&m.cell_region[c]) {
                regions[v].push(m.cell_region[c]);
            }
        }
    }
    // a corner vertex: its region-boundary edges are not collinear
    let mut bedges: Vec<Vec<usize>> = vec![Vec::new(); nv];
    let mut edge_cells: std::collections::HashMap<(usize, usize), Vec<usize>> = Default::default();
    for (c, t) in m.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]));
            edge_cells.entry((a, b)).or_default().push(c);
        }
    }
    for (&(a, b), cs) in &edge_cells {
        if cs.len() == 2 && m.cell_region[cs[0]] != m.cell_region[cs[1]] {
            bedges[a].push(b);
            bedges[b].push(a);
        }
    }
    let corner: Vec<bool> = (0..nv)
        .map(|v| {
            let e = &bedges[v];
            if e.len() < 2 {
                return false;
            }
            if e.len() > 2 {
                return true;
            }
            let p0 = m.points[v];
            let (p1, p2) = (m.points[e[0]], m.points[e[1]]);
            let (u, w) = (
                [p1[0] - p0[0], p1[1] - p0[1]],
                [p2[0] - p0[0], p2[1] - p0[1]],
            );
            let cross = u[0] * w[1] - u[1] * w[0];
            let nu = u[0].hypot(u[1]) * w[0].hypot(w[1]);
            (cross / nu).abs() > 0.05
        })
        .collect();
    let at_corner: Vec<bool> = m
        .triangles
        .iter()
        .map(|t| t.iter().any(|&v| corner[v]))
        .collect();
    let nc = m.triangles.len();
    for (what, sh, sh2, v) in [
        ("force", &fs.force_share, &fs2.force_share, s.report.force_n),
        (
            "flux",
            &fs.flux_share,
            &fs2.flux_share,
            s.report.flux_linkage_wb,
        ),
    ] {
        let mut back = vec![0.0; nc];
        for (c1, x) in sh2.iter().enumerate() {
            back[f1.prolong.parent[c1]] += x;
        }
        for cls in [true, false] {
            let (mut a, mut b, mut n) = (0.0, 0.0, 0);
            for c in 0..nc {
                if at_corner[c] == cls {
                    a += sh[c];
                    b += back[c];
                    n += 1;
                }
            }
            println!("{what} corner={cls}: {n} cells, level-h shares {:+.3e}, level-h/2 shares {:+.3e}, kappa {:.3}", a / v.abs(), b / v.abs(), b / a);
        }
        let mut order: Vec<usize> = (0..nc).filter(|&c| !at_corner[c]).collect();
        order.sort_by(|&a, &b| back[b].abs().total_cmp(&back[a].abs()));
        for &c in order.iter().take(10) {
            let t = m.triangles[c];
            let cx = (m.points[t[0]][0] + m.points[t[1]][0] + m.points[t[2]][0]) / 3.0 * 1e3;
            let cz = (m.points[t[0]][1] + m.points[t[1]][1] + m.points[t[2]][1]) / 3.0 * 1e3;
            println!(
                "  {what} cell {c} {} at ({cx:.4}, {cz:.4}) mm area {:.2e} mm2: {:+.2e} -> {:+.2e}",
                m.region_names[m.cell_region[c]],
                m.triangle_area(c) * 1e6,
                sh[c] / v.abs(),
                back[c] / v.abs()
            );
        }
        let e1: f64 = sh.iter().sum::<f64>();
        let e2: f64 = sh2.iter().sum::<f64>();
        println!(
            "{what}: sum {:+.3e} -> {:+.3e}; differences {:+.3e} -> {:+.3e}",
            e1 / v.abs(),
            e2 / v.abs(),
            (if what == "force" {
                fs.force_n - s.report.force_n
            } else {
                fs.flux_linkage_wb - s.report.flux_linkage_wb
            }) / v.abs(),
            (if what == "force" {
                fs2.force_n - s1.report.force_n
            } else {
                fs2.flux_linkage_wb - s1.report.flux_linkage_wb
            }) / v.abs()
        );
    }
}

/// The argument after the word `name`, unless it is a flag (`cargo bench` appends `--bench`,
/// which is not a case name).
fn argument_after(name: &str) -> Option<String> {
    std::env::args()
        .skip_while(|a| a != name)
        .nth(1)
        .filter(|a| !a.starts_with("--"))
}

fn main() {
    if std::env::args().any(|a| a == "bound") {
        bound_table(argument_after("bound").as_deref());
        return;
    }
    if std::env::args().any(|a| a == "boundkappa") {
        let a: Vec<String> = std::env::args().skip_while(|a| a != "boundkappa").collect();
        bound_kappa(
            &a[1],
            a[2].parse::<f64>().expect("gap") * 1e-6,
            a[3].parse().expect("I"),
        );
        return;
    }
    if std::env::args().any(|a| a == "boundwhere") {
        bound_where(10e-6, 0.05);
        bound_where(10e-6, 0.6);
        return;
    }
    if std::env::args().any(|a| a == "boundcosts") {
        bound_costs(argument_after("boundcosts").as_deref());
        return;
    }
    if std::env::args().any(|a| a == "boundprobe") {
        bound_probe();
        return;
    }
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
