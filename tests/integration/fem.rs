//! Integration tests: fem (reference geometry, sweeps, map for mechanics).

use stiffact::fem::{self, FemSettings};
use stiffact::geometry::Geometry;
use stiffact::mesh::Order;

fn reference() -> Geometry {
    Geometry::from_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/geometries/reference.toml"
    ))
    .unwrap()
}

#[test]
fn debug_reference_solve() {
    let g = reference();
    for (order, scale) in [
        (Order::Linear, 1.0),
        (Order::Quadratic, 1.0),
        (Order::Quadratic, 2.0),
    ] {
        let s = FemSettings {
            order,
            mesh_scale: scale,
            ..Default::default()
        };
        let t = std::time::Instant::now();
        let r = fem::solve(&g, &s, 62.4e-6, 0.15).unwrap().solution.report;
        eprintln!("{order:?} x{scale}: {:?} nodes {} F {:.5} Fmst {:.5} lam {:.5e} K {:.4e} bmax {:.3} it {}", t.elapsed(), r.nodes, r.force_n, r.force_stress_tensor_n, r.flux_linkage_wb, r.k_permeance, r.b_max_t, r.newton_iterations);
    }
}
