//! Benchmark of the mesher: `cargo bench --bench mesh` prints a table of build and morph times
//! (median of repeated runs) for the bundled reference geometry at several refinement factors.

#[path = "common/mod.rs"]
mod common;

use std::time::Instant;
use stiffact::geometry::Geometry;
use stiffact::mesh::{self, MeshQuality, Order};

fn median_ms(mut f: impl FnMut(), reps: usize) -> f64 {
    let mut t: Vec<f64> = (0..reps)
        .map(|_| {
            let t0 = Instant::now();
            f();
            t0.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[reps / 2]
}

fn main() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/geometries/reference.toml");
    let g = common::hand_tuned("reference.toml");
    let parse_ms = median_ms(
        || {
            let _ = Geometry::from_file(path).expect("reference geometry");
        },
        21,
    );
    println!("reference.toml: parse + validate {parse_ms:.3} ms (median of 21)");
    println!(
        "{:>7} {:>10} {:>9} {:>10} {:>10} {:>10} {:>11} {:>10}",
        "refine", "order", "nodes", "triangles", "build ms", "morph ms", "min angle", "steel h um"
    );
    for &factor in &[2.0, 1.0, 0.5, 0.25] {
        for order in [Order::Linear, Order::Quadratic] {
            let c = g
                .mesh
                .scaled(stiffact::geometry::MeshScale::new(factor).expect("scale"));
            let reps = if factor < 0.5 { 5 } else { 11 };
            let mut mm = None;
            let build = median_ms(
                || mm = Some(mesh::build_with(&g, &c, order, 100e-6).expect("mesh")),
                reps,
            );
            let mm = mm.expect("built");
            let morph = median_ms(
                || {
                    let _ = mm.points_at_gap(62.4e-6).expect("morph");
                },
                reps,
            );
            let q = MeshQuality::of(&mm.base, mm.gap_layers);
            println!(
                "{:>7} {:>10} {:>9} {:>10} {:>10.2} {:>10.3} {:>11.3} {:>10.1}",
                factor,
                format!("{order:?}"),
                q.nodes,
                q.elements,
                build,
                morph,
                q.min_angle_deg,
                c.fine_size_m * 1e6
            );
        }
    }
}
