//! Studies that print numbers for `validation/fem.md` and assert nothing: release binary,
//! `cargo bench --bench studies` (both), `-- morph` or `-- outer` (one).
//!
//! - `morph`: a sweep's solves on the mesh built at the smallest gap and morphed, against solves
//!   on a mesh built at each gap (reference geometry, P1 and P2 at mesh scale 2, 10 and 200 um x
//!   0.15 and 0.6 A): force and flux-linkage differences, and the stress-tensor disagreement.
//! - `outer`: the open boundary at 60 mm against the same geometry with the domain doubled to
//!   120 mm, for the Dirichlet and the asymptotic far-field condition (P2, mesh scale 4, 100 um,
//!   0.3 A).

mod common;

use stiffact::fem::{self, FemSettings, OuterChoice};
use stiffact::geometry::{Geometry, MeshScale};
use stiffact::mesh::Order;

fn morphed_vs_direct(g: &Geometry) {
    for order in [Order::Linear, Order::Quadratic] {
        let s = FemSettings {
            order,
            mesh_scale: MeshScale::new(2.0).expect("scale"),
            ..Default::default()
        };
        let sw = fem::sweep(g, &s, &[10e-6, 200e-6], &[0.15, 0.6]).expect("sweep");
        for (ig, gap) in [(0, 10e-6), (1, 200e-6)] {
            for (ic, i) in [(0, 0.15), (1, 0.6)] {
                let d = fem::solve(g, &s, gap, i).expect("solve").solution.report;
                let m = sw.at(ig, ic);
                println!(
                    "{order:?} gap {gap:e} I {i}: morphed F {:.5} lam {:.5e} | direct F {:.5} \
                     lam {:.5e} | dF {:+.2e} dlam {:+.2e} | mst {:.2e}",
                    m.force_n,
                    m.flux_linkage_wb,
                    d.force_n,
                    d.flux_linkage_wb,
                    m.force_n / d.force_n - 1.0,
                    m.flux_linkage_wb / d.flux_linkage_wb - 1.0,
                    m.force_disagreement.unwrap_or(0.0)
                );
            }
        }
    }
}

fn outer_boundary(g: &Geometry) {
    let mut raw = g.raw.clone();
    let outer = raw
        .get_mut("outer")
        .and_then(|o| o.as_table_mut())
        .expect("[outer]");
    outer.insert("extent_mm".into(), toml::Value::Float(120.0));
    let g2 = Geometry::from_table(raw, "reference-doubled").expect("doubled domain");
    for outer in [OuterChoice::Dirichlet, OuterChoice::Asymptotic] {
        let s = FemSettings {
            order: Order::Quadratic,
            mesh_scale: MeshScale::new(4.0).expect("scale"),
            outer,
            ..Default::default()
        };
        let a = fem::solve(g, &s, 100e-6, 0.3)
            .expect("solve")
            .solution
            .report;
        let b = fem::solve(&g2, &s, 100e-6, 0.3)
            .expect("solve")
            .solution
            .report;
        println!(
            "{outer:?}: 60 mm F {:.6} lam {:.6e}; 120 mm F {:.6} lam {:.6e}; dF {:+.2e} dlam {:+.2e}",
            a.force_n,
            a.flux_linkage_wb,
            b.force_n,
            b.flux_linkage_wb,
            a.force_n / b.force_n - 1.0,
            a.flux_linkage_wb / b.flux_linkage_wb - 1.0
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let only = |name: &str| {
        !args.iter().any(|a| a == "morph" || a == "outer") || args.iter().any(|a| a == name)
    };
    let g = common::hand_tuned("reference.toml");
    if only("morph") {
        morphed_vs_direct(&g);
    }
    if only("outer") {
        outer_boundary(&g);
    }
}
