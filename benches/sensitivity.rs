//! Benchmark (sensitivity): the cost of one gradient of force, flux linkage and incremental
//! inductance with respect to every parameter of the file, against one solve, on the bundled
//! geometries. Release binary printing a table: `cargo bench --bench sensitivity`. CPU time of
//! the process (user + system), best of 3 (the machine is shared: quote the ratios).

#[path = "common/mod.rs"]
mod common;

use stiffact::design::shape::ParameterSet;
use stiffact::fem::sensitivity::sensitivity;
use stiffact::fem::{self, FemSettings};
use stiffact::geometry::Geometry;
use stiffact::mesh::Order;

fn best<T>(f: &mut dyn FnMut() -> T) -> (f64, T) {
    let mut out = None;
    let mut t = f64::INFINITY;
    for _ in 0..3 {
        let c0 = common::cpu_s();
        let v = f();
        t = t.min(common::cpu_s() - c0);
        out = Some(v);
    }
    (t, out.expect("ran"))
}

fn case(label: &str, geom: &Geometry, current: f64) {
    let s = FemSettings::default();
    let gap = geom.gap.nominal_m;
    let morph = fem::build_mesh(geom, &s, gap).expect("mesh");
    let eng = fem::engine_for(geom, &morph, &s).expect("engine");
    let mesh = morph.at_gap(gap).expect("gap");
    let prep = eng.prepare(&mesh).expect("prepare");
    let mut ls = eng.linear_solver();
    let (t_solve, sol) = best(&mut || eng.solve(&prep, current, None, &mut ls).expect("solve"));
    let (t_grad, sens) = best(&mut || {
        sensitivity(&eng, &prep, &mesh, current, &sol.a_phi, &mut ls).expect("sensitivity")
    });
    let (t_fields, set) = best(&mut || ParameterSet::enumerate(geom, &mesh).expect("parameters"));
    let (t_dot, d) = best(&mut || set.derivatives(&sens).expect("derivatives"));
    println!(
        "| {label} | {:.2} A | {} | {} | {} | {:.4} | {:.4} | {:.4} | {:.2} | {:.4} |",
        current,
        sol.report.nodes,
        sol.report.newton_iterations,
        d.len(),
        t_solve,
        t_grad,
        t_dot,
        (t_grad + t_dot) / t_solve,
        t_fields,
    );
}

fn main() {
    println!("| geometry, mesh | current | nodes (P2) | Newton steps | parameters | solve CPU s | gradient CPU s (adjoints + passes) | per-parameter dots CPU s | gradient / solve | velocity fields CPU s (once per mesh) |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for name in ["reference.toml", "prototype.toml"] {
        let path = format!("{}/geometries/{name}", env!("CARGO_MANIFEST_DIR"));
        let start = Geometry::from_file(&path).expect("geometry");
        let tuned = common::hand_tuned(name);
        for current in [0.15, 0.6] {
            case(&format!("{name}, start mesh (sizes x 6)"), &start, current);
            case(&format!("{name}, hand-tuned sizes"), &tuned, current);
        }
    }
    let _ = Order::Quadratic;
}
