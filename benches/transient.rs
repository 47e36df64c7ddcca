//! Benchmark (transient): the 2 ms voltage step of the prototype with motion and nonlinear
//! steel, with and without eddy currents. Release binary printing a table:
//! `cargo bench --bench transient` (mesh scales 4 and 2 of the hand-tuned sizes; add `-- quick`
//! for scale 4 only: P2 at scale 4 is the mesh that gives the static force to 0.5 %,
//! validation/fem.md; add `-- design` for the design rows only).
//!
//! The first rows ("design") are the design report's transient (`stiffact design`, stage
//! "transient"): `geometries/prototype.toml` as bundled (its adaptation's start mesh, P2, 2,279
//! nodes), one run per row here (the design runs the two side by side). The other rows run each
//! case with the numeric factorization kept across Newton iterations and steps (`reuse` true,
//! the default) and with a new one every Newton iteration (false, plain Newton). CPU time of
//! the process (getrusage) beside the wall time: the machine is shared.

#[path = "common/mod.rs"]
mod common;

use std::time::Instant;

use stiffact::fem::transient::{
    run_geometry, Excitation, GeometryTransientSettings, TransientSettings,
};
use stiffact::fem::FemSettings;
use stiffact::geometry::Geometry;

/// One row: the case, the run's counters and its times.
fn row(label: &str, geom: &Geometry, scale: f64, eddy: bool, reuse: bool) {
    let input = stiffact::mechanics::MechanicsInput::from_geometry(geom).expect("mechanics");
    let mut transient = TransientSettings::adaptive(2e-3);
    transient.reuse_factorization = reuse;
    let s = GeometryTransientSettings {
        fem: FemSettings {
            mesh_scale: stiffact::geometry::MeshScale::new(scale).expect("bench scale in range"),
            ..Default::default()
        },
        transient,
        excitation: Excitation::voltage_step(
            input.drive.supply_voltage_v,
            input.drive.total_resistance_ohm(),
        ),
        gap_m: None,
        plate: Some(
            stiffact::mechanics::dynamics::plate_at(&input, geom.gap.nominal_m).expect("plate"),
        ),
        eddy,
        tolerance: None,
    };
    let (w0, c0) = (Instant::now(), common::cpu_s());
    let g = run_geometry(geom, &s).expect("transient");
    let (wall, cpu) = (w0.elapsed().as_secs_f64(), common::cpu_s() - c0);
    let res = &g.result;
    println!(
        "{:>7} {:>6} {:>6} {:>6} {:>6} {:>5} {:>7} {:>7} {:>7} {:>7} {:>9} {:>9.1e} {:>7.2} {:>7.2}",
        label,
        scale,
        eddy,
        reuse,
        g.nodes,
        res.accepted_steps,
        res.rejected_steps,
        res.field_solves,
        res.newton_iterations,
        res.factorizations,
        res.operating_time_s
            .map_or("-".to_string(), |t| format!("{:.5}", t * 1e3)),
        res.energy_residual,
        wall,
        cpu
    );
}

fn main() {
    let quick = std::env::args().any(|a| a == "quick");
    let design_only = std::env::args().any(|a| a == "design");
    println!(
        "{:>7} {:>6} {:>6} {:>6} {:>6} {:>5} {:>7} {:>7} {:>7} {:>7} {:>9} {:>9} {:>7} {:>7}",
        "mesh",
        "scale",
        "eddy",
        "reuse",
        "nodes",
        "steps",
        "reject",
        "solves",
        "newton",
        "factor",
        "t_op_ms",
        "residual",
        "wall_s",
        "cpu_s"
    );
    let path = format!("{}/geometries/prototype.toml", env!("CARGO_MANIFEST_DIR"));
    let bundled = Geometry::from_file(&path).expect("bundled geometry");
    for eddy in [true, false] {
        row("design", &bundled, 1.0, eddy, true);
    }
    if design_only {
        return;
    }
    let geom = common::hand_tuned("prototype.toml");
    let scales: &[f64] = if quick { &[4.0] } else { &[4.0, 2.0] };
    for &scale in scales {
        for (eddy, reuse) in [(true, true), (true, false), (false, true)] {
            row("hand", &geom, scale, eddy, reuse);
        }
    }
}
