//! Benchmark (transient): the 2 ms voltage step of the prototype with motion and nonlinear
//! steel, with and without eddy currents, at mesh scales 1 and 2 (issue 10 target: < 5 s on one
//! core at the mesh that gives the static force to 0.5 %). Release binary printing a table:
//! `cargo bench --bench transient` (add `-- quick` for mesh scale 4 only: P2 at scale 4 is the
//! mesh that gives the static force to 0.5 %, validation/fem.md). Each case runs with the
//! numeric factorization kept across Newton iterations and steps (`reuse` true, the default)
//! and with a new one every Newton iteration (false, plain Newton). CPU time of the process
//! (getrusage) beside the wall time: the machine is shared.

#[path = "common/mod.rs"]
mod common;

use std::time::Instant;

use stiffact::fem::transient::{
    run_geometry, Excitation, GeometryTransientSettings, TransientSettings, Waveform,
};
use stiffact::fem::FemSettings;

fn main() {
    let quick = std::env::args().any(|a| a == "quick");
    let geom = common::hand_tuned("prototype.toml");
    let input = stiffact::mechanics::MechanicsInput::from_geometry(&geom).expect("mechanics");
    let r = input.drive.total_resistance_ohm();
    let scales: &[f64] = if quick { &[4.0] } else { &[4.0, 2.0] };
    println!(
        "{:>6} {:>6} {:>6} {:>8} {:>7} {:>7} {:>7} {:>7} {:>8} {:>9} {:>8} {:>8}",
        "scale",
        "eddy",
        "reuse",
        "nodes",
        "steps",
        "solves",
        "newton",
        "factor",
        "t_op_ms",
        "residual",
        "wall_s",
        "cpu_s"
    );
    for &scale in scales {
        for (eddy, reuse) in [(true, true), (true, false), (false, true)] {
            let mut transient = TransientSettings::adaptive(2e-3);
            transient.reuse_factorization = reuse;
            let s = GeometryTransientSettings {
                fem: FemSettings {
                    mesh_scale: stiffact::geometry::MeshScale::new(scale)
                        .expect("bench scale in range"),
                    ..Default::default()
                },
                transient,
                excitation: Excitation::Voltage {
                    volts: Waveform::Step {
                        value: input.drive.supply_voltage_v,
                        off_s: None,
                    },
                    resistance_ohm: r,
                },
                gap_m: None,
                fixed: false,
                eddy,
            };
            let (w0, c0) = (Instant::now(), common::cpu_s());
            let g = run_geometry(&geom, &s).expect("transient");
            let (wall, cpu) = (w0.elapsed().as_secs_f64(), common::cpu_s() - c0);
            let res = &g.result;
            println!(
                "{:>6} {:>6} {:>6} {:>8} {:>7} {:>7} {:>7} {:>7} {:>8} {:>9.1e} {:>8.2} {:>8.2}",
                scale,
                eddy,
                reuse,
                g.nodes,
                res.accepted_steps,
                res.field_solves,
                res.newton_iterations,
                res.factorizations,
                res.operating_time_s
                    .map_or("-".to_string(), |t| format!("{:.4}", t * 1e3)),
                res.energy_residual,
                wall,
                cpu
            );
        }
    }
}
