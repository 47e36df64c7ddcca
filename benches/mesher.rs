//! Benchmark (mesher): the structured and the Delaunay mesher side by side on
//! `geometries/reference.toml`, measured by what the solver gets from them: nodes, build time,
//! quality at the solve gap, and the force and flux linkage of a P2 nonlinear solve against
//! GetDP's finest meshes (`validation/fem.md` section 6). Each mesher is used both ways: built
//! at the solve gap, and built at the nominal gap (100 um) and morphed to the solve gap, as a
//! gap sweep uses it. `cargo bench --bench mesher` (add `-- quick` for scale 2 and 1 only).

#[path = "common/mod.rs"]
mod common;

use std::time::Instant;

use stiffact::fem::{self, FemSettings};
use stiffact::geometry::MeshMethod;
use stiffact::mesh::{MeshQuality, Order};

/// GetDP 3.2.0 on its finest meshes (validation/fem.md section 6): (gap m, current A, F N,
/// lambda Wb).
const CASES: [(f64, f64, f64, f64); 3] = [
    (62.4e-6, 0.15, 3.570598, 3.598585e-3),
    (10e-6, 0.6, 26.846449, 9.366085e-3),
    (200e-6, 0.6, f64::NAN, f64::NAN),
];

fn main() {
    let quick = std::env::args().any(|a| a == "quick");
    let mut geom = common::hand_tuned("reference.toml");
    let scales: &[f64] = if quick { &[2.0, 1.0] } else { &[2.0, 1.0, 0.5] };
    println!(
        "| case | method | built at um | mesh scale | nodes | build ms | min angle | max angle | \
         max aspect | solve ms | F N | F err vs GetDP | F_mst N | lambda err vs GetDP |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for &(gap, current, f_ref, l_ref) in &CASES {
        for method in [MeshMethod::Structured, MeshMethod::Delaunay] {
            geom.mesh.method = method;
            for build_at in [gap, geom.gap.nominal_m] {
                for &scale in scales {
                    let s = FemSettings {
                        order: Order::Quadratic,
                        mesh_scale: stiffact::geometry::MeshScale::new(scale).expect("scale"),
                        ..Default::default()
                    };
                    let t0 = Instant::now();
                    let morph = fem::build_mesh(&geom, &s, build_at).expect("mesh");
                    let build_ms = t0.elapsed().as_secs_f64() * 1e3;
                    let mesh = morph.at_gap(gap).expect("gap");
                    let q = MeshQuality::of(&mesh, morph.gap_layers);
                    let eng = fem::engine_for(&geom, &morph, &s).expect("engine");
                    let prep = eng.prepare(&mesh).expect("prepare");
                    let mut ls = eng.linear_solver();
                    let t = Instant::now();
                    let sol = eng.solve(&prep, current, None, &mut ls).expect("solve");
                    let solve_ms = t.elapsed().as_secs_f64() * 1e3;
                    let r = sol.report;
                    let err = |x: f64, x_ref: f64| {
                        if x_ref.is_finite() {
                            format!("{:+.3e}", x / x_ref - 1.0)
                        } else {
                            "-".into()
                        }
                    };
                    println!(
                        "| {:.1} um, {} A | {} | {:.1} | {} | {} | {:.1} | {:.2} | {:.1} | {:.1} | \
                         {:.0} | {:.6} | {} | {:.6} | {} |",
                        gap * 1e6,
                        current,
                        method.name(),
                        build_at * 1e6,
                        scale,
                        r.nodes,
                        build_ms,
                        q.min_angle_deg,
                        q.max_angle_deg,
                        q.max_aspect_ratio,
                        solve_ms,
                        r.force_n,
                        err(r.force_n, f_ref),
                        r.force_stress_tensor_n,
                        err(r.flux_linkage_wb, l_ref),
                    );
                }
            }
        }
    }
}
