//! Benchmark (transient): the 2 ms voltage step of the prototype with motion and nonlinear
//! steel, with and without eddy currents. Release binary printing a table:
//! `cargo bench --bench transient` (mesh scales 4 and 2 of the hand-tuned sizes; add `-- quick`
//! for scale 4 only: P2 at scale 4 is the mesh that gives the static force to 0.5 %,
//! validation/fem.md; add `-- design` for the design rows only).
//!
//! The first rows ("design") are the design report's transient (`stiffact design`, stage
//! "transient"): `geometries/prototype.toml` as bundled, error-controlled to its
//! `mesh.target_error` from its start mesh (P2), one run per row here (the design runs the two
//! side by side). The other rows run each case on a fixed mesh with the numeric factorization
//! kept across Newton iterations and steps (`reuse` true, the default) and with a new one every
//! Newton iteration (false, plain Newton). CPU time of the process (getrusage) beside the wall
//! time: the machine is shared.
//!
//! `cargo bench --bench transient -- reference`: the accuracy and speed table of
//! validation/transient.md section 8: `stiffact transient` of the 5 ms voltage step, plate held,
//! on the prototype without adaptation keys (error-controlled at the default tolerance, its
//! default, and with `--no-adapt` on the file's sizes), on the bundled file's start mesh (the design report's
//! transient) and on the mesh the magnetostatic error control adapts the bundled file to at its
//! nominal gap, on its own and as the start mesh of `--adapt` (section 9: late times accurate,
//! the skin layer of the first 100 us not, unless `--adapt` refines it), against the GetDP runs
//! stored in validation/transient/ (`getdp_*.csv`: the comparison times; `getdp_*.json`: mesh,
//! steps and CPU of each; `validation/transient/getdp/run.py` makes them): every run's largest
//! relative error from 50 us on, and its largest error relative to each output's full scale
//! (the measure the error control's tolerance is on, section 12), against the finest GetDP run
//! with its time-integration error removed (the difference of a coarser level run at two
//! tolerances, section 11), and the CPU ratio to the cheapest GetDP run at least as accurate
//! as each stiffact run on each measure.

#[path = "common/mod.rs"]
mod common;

use std::time::Instant;

use stiffact::fem::transient::{
    run_geometry, Excitation, GeometryTransientSettings, TransientSettings,
};
use stiffact::fem::FemSettings;
use stiffact::geometry::Geometry;

/// One row: the case, the run's counters and its times (`tolerance`: error-controlled from
/// the mesh at `scale`).
fn row(label: &str, geom: &Geometry, scale: f64, eddy: bool, reuse: bool, tolerance: Option<f64>) {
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
        tolerance,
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
    if std::env::args().any(|a| a == "reference") {
        return reference::table();
    }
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
    let tol = Some(stiffact::fem::transient::adapt::tolerance_of(&bundled));
    for eddy in [true, false] {
        row("design", &bundled, 1.0, eddy, true, tol);
    }
    if design_only {
        return;
    }
    let geom = common::hand_tuned("prototype.toml");
    let scales: &[f64] = if quick { &[4.0] } else { &[4.0, 2.0] };
    for &scale in scales {
        for (eddy, reuse) in [(true, true), (true, false), (false, true)] {
            row("hand", &geom, scale, eddy, reuse, None);
        }
    }
}

mod reference {
    //! The accuracy-and-speed table against the stored GetDP runs.

    use super::common;
    use stiffact::fem::transient::{
        adapt, run_geometry_with, Excitation, GeometryTransientSettings, SnapshotRequest,
        TransientSettings,
    };
    use stiffact::fem::FemSettings;
    use stiffact::geometry::MeshScale;

    /// Errors are taken from this time on, s (1 % of the 5 ms run; the mesh's error control
    /// checks from 0.2 % on, `adapt::FIRST_CHECK_FRACTION`).
    const FROM_S: f64 = 50e-6;

    /// Rows (t, current, flux linkage, force) of a comparison CSV.
    fn rows(path: &std::path::Path) -> Vec<[f64; 4]> {
        let text = std::fs::read_to_string(path).expect("reference CSV");
        text.lines()
            .skip(1)
            .map(|l| {
                let v: Vec<f64> = l
                    .split(',')
                    .map(|x| x.trim().parse().expect("number"))
                    .collect();
                [v[0], v[1], v[2], v[3]]
            })
            .collect()
    }

    /// The row of `run` at time `t` (to 1e-6 relative), if the run landed on it.
    fn row_at(run: &[[f64; 4]], t: f64) -> Option<&[f64; 4]> {
        run.iter().find(|x| (x[0] / t - 1.0).abs() < 1e-6)
    }

    /// Largest relative error of current, flux linkage and force from FROM_S on.
    fn errors(run: &[[f64; 4]], reference: &[[f64; 4]]) -> [f64; 3] {
        let mut e = [0.0f64; 3];
        for r in reference.iter().filter(|r| r[0] >= FROM_S * (1.0 - 1e-9)) {
            let x = row_at(run, r[0]).expect("the run lands on every comparison time");
            for q in 0..3 {
                e[q] = e[q].max((x[q + 1] / r[q + 1] - 1.0).abs());
            }
        }
        e
    }

    /// Largest error of current, flux linkage and force over all comparison times, relative
    /// to each one's full scale (its largest magnitude in the reference): the measure the
    /// error control's tolerance is on.
    fn full_scale_errors(run: &[[f64; 4]], reference: &[[f64; 4]]) -> [f64; 3] {
        let mut scale = [0.0f64; 3];
        for r in reference {
            for q in 0..3 {
                scale[q] = scale[q].max(r[q + 1].abs());
            }
        }
        let mut e = [0.0f64; 3];
        for r in reference {
            let x = row_at(run, r[0]).expect("the run lands on every comparison time");
            for q in 0..3 {
                e[q] = e[q].max((x[q + 1] - r[q + 1]).abs() / scale[q]);
            }
        }
        e
    }

    /// An error measure of a run against the reference: [`errors`] (pointwise relative from
    /// FROM_S on) or [`full_scale_errors`] (relative to the full scale at every time).
    type Errors = fn(&[[f64; 4]], &[[f64; 4]]) -> [f64; 3];

    /// One stored GetDP run.
    struct GetdpRun {
        name: String,
        rows: Vec<[f64; 4]>,
        unknowns: f64,
        steps: f64,
        cpu_s: f64,
        reltol: f64,
    }

    /// The stored GetDP runs, the finest (most unknowns, then the tightest tolerance) first.
    fn getdp_runs() -> Vec<GetdpRun> {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("validation/transient");
        let mut out = Vec::new();
        for e in std::fs::read_dir(&dir).expect("validation/transient") {
            let p = e.expect("entry").path();
            let name = p.file_name().unwrap().to_string_lossy().to_string();
            if !(name.starts_with("getdp_") && name.ends_with(".csv")) {
                continue;
            }
            let meta: serde_json::Value = serde_json::from_str(
                &std::fs::read_to_string(p.with_extension("json")).expect("run JSON"),
            )
            .expect("JSON");
            let num = |k: &str| meta[k].as_f64().unwrap_or(f64::NAN);
            out.push(GetdpRun {
                name: name.trim_end_matches(".csv").to_string(),
                rows: rows(&p),
                unknowns: num("unknowns"),
                steps: num("accepted_steps"),
                cpu_s: num("cpu_s"),
                reltol: num("reltol"),
            });
        }
        out.sort_by(|a, b| {
            b.unknowns
                .total_cmp(&a.unknowns)
                .then(a.reltol.total_cmp(&b.reltol))
                .then(a.name.cmp(&b.name))
        });
        out
    }

    /// The reference: the finest run, its time-integration error removed by the finest mesh
    /// level stored at two tolerances (reference = finest + (tight - loose) of that level;
    /// the time error hardly depends on the mesh: validation/transient.md section 11), and
    /// its name.
    fn reference_of(runs: &[GetdpRun]) -> (String, Vec<[f64; 4]>) {
        let finest = &runs[0];
        let pair = runs.iter().find_map(|tight| {
            let loose = runs.iter().find(|r| {
                r.unknowns == tight.unknowns && r.reltol > tight.reltol && r.reltol == finest.reltol
            })?;
            (tight.reltol < finest.reltol).then_some((tight, loose))
        });
        let Some((tight, loose)) = pair else {
            return (finest.name.clone(), finest.rows.clone());
        };
        let rows = finest
            .rows
            .iter()
            .zip(tight.rows.iter().zip(&loose.rows))
            .map(|(f, (t, l))| {
                assert!((t[0] / f[0] - 1.0).abs() < 1e-6 && (l[0] / f[0] - 1.0).abs() < 1e-6);
                [
                    f[0],
                    f[1] + t[1] - l[1],
                    f[2] + t[2] - l[2],
                    f[3] + t[3] - l[3],
                ]
            })
            .collect();
        (
            format!("{} + ({} - {})", finest.name, tight.name, loose.name),
            rows,
        )
    }

    /// One stiffact run of the 5 ms step, plate held: (label, unknowns, steps, errors, CPU s).
    type OurRun = (String, usize, usize, [f64; 3], f64, Vec<[f64; 4]>);

    /// The 5 ms voltage step of `geom`'s drive, plate held at the nominal gap, on `fem`'s mesh
    /// (error-controlled to `tolerance` when given), and the comparison times it lands on.
    fn step_settings(
        geom: &stiffact::geometry::Geometry,
        fem: FemSettings,
        tolerance: Option<f64>,
        reference: &[[f64; 4]],
    ) -> (GeometryTransientSettings, SnapshotRequest) {
        let input = stiffact::mechanics::MechanicsInput::from_geometry(geom).expect("mechanics");
        let s = GeometryTransientSettings {
            fem,
            transient: TransientSettings::adaptive(5e-3),
            excitation: Excitation::voltage_step(
                input.drive.supply_voltage_v,
                input.drive.total_resistance_ohm(),
            ),
            gap_m: None,
            plate: None,
            eddy: true,
            tolerance,
        };
        let lands = SnapshotRequest {
            land_only_s: reference.iter().map(|r| r[0]).collect(),
            ..Default::default()
        };
        (s, lands)
    }

    /// The run `g` (CPU `cpu` s) compared with `reference`.
    fn compared(
        label: &str,
        g: &stiffact::fem::transient::GeometryTransient,
        cpu: f64,
        reference: &[[f64; 4]],
    ) -> OurRun {
        let r = &g.result;
        let rows: Vec<[f64; 4]> = (0..r.t_s.len())
            .map(|k| [r.t_s[k], r.current_a[k], r.flux_linkage_wb[k], r.force_n[k]])
            .collect();
        let e = errors(&rows, reference);
        (
            label.to_string(),
            g.unknowns,
            r.accepted_steps,
            e,
            cpu,
            rows,
        )
    }

    /// The 5 ms step, plate held, on the mesh the magnetostatic error control adapts `geom` to
    /// at its nominal gap (`Problem::for_range` over 0.25 and 1 times the full current, as
    /// `stiffact sweep` does; the adaptation's CPU is counted in the run's), error-controlled
    /// from it to `tolerance` when given (`--adapt`).
    fn ours_static_adapted(
        label: &str,
        geom: &stiffact::geometry::Geometry,
        tolerance: Option<f64>,
        reference: &[[f64; 4]],
    ) -> OurRun {
        let (s, lands) = step_settings(geom, FemSettings::default(), tolerance, reference);
        let g0 = geom.gap.nominal_m;
        let i_full = s.excitation.current_scale(s.transient.t_end_s);
        let c0 = common::cpu_s();
        let p = stiffact::fem::Problem::for_range(geom, &s.fem, &[g0], &[0.25 * i_full, i_full])
            .expect("static adaptation");
        let engine = stiffact::fem::problem::engine_for(geom, &p.morph, &s.fem).expect("engine");
        let tm = stiffact::fem::transient::geometry::TransientMesh {
            morph: p.morph,
            engine,
            build_gap_m: g0,
        };
        let g =
            stiffact::fem::transient::geometry::run_on(geom, &tm, &s, &lands).expect("transient");
        compared(label, &g, common::cpu_s() - c0, reference)
    }

    /// Runs `geom` on the mesh of `scale` (error-controlled from it to `tolerance` when given)
    /// and compares it with `reference`.
    fn ours(
        label: &str,
        geom: &stiffact::geometry::Geometry,
        scale: f64,
        tolerance: Option<f64>,
        reference: &[[f64; 4]],
    ) -> OurRun {
        let fem = FemSettings {
            mesh_scale: MeshScale::new(scale).expect("scale"),
            ..Default::default()
        };
        let (s, lands) = step_settings(geom, fem, tolerance, reference);
        let c0 = common::cpu_s();
        let g = run_geometry_with(geom, &s, &lands).expect("transient");
        compared(label, &g, common::cpu_s() - c0, reference)
    }

    pub fn table() {
        let runs = getdp_runs();
        if runs.is_empty() {
            println!("no validation/transient/getdp_*.csv: run validation/transient/getdp/run.py");
            return;
        }
        let (reference_name, reference) = reference_of(&runs);
        // the prototype without adaptation keys (`stiffact transient`'s default: controlled
        // from the coarsened start; `--no-adapt`: the file's sizes, no error control), and the
        // bundled file's start mesh (the design report's judged transient)
        let geom = common::hand_tuned("prototype.toml");
        let bundled_path = format!("{}/geometries/prototype.toml", env!("CARGO_MANIFEST_DIR"));
        let bundled =
            stiffact::geometry::Geometry::from_file(&bundled_path).expect("bundled geometry");
        let tolerance = adapt::tolerance_of(&geom);
        let mine = [
            ours("--no-adapt (file sizes)", &geom, 1.0, None, &reference),
            ours(
                &format!("stiffact transient {tolerance:.0e}"),
                &geom,
                adapt::start_mesh_scale(&geom, 1.0),
                Some(tolerance),
                &reference,
            ),
            ours("stiffact design mesh", &bundled, 1.0, None, &reference),
            ours_static_adapted("stiffact static-adapted", &bundled, None, &reference),
            ours_static_adapted("static-adapted --adapt", &bundled, Some(1e-3), &reference),
        ];
        println!(
            "reference: {} (errors from {} us on, relative)",
            reference_name,
            FROM_S * 1e6
        );
        println!(
            "{:<28} {:>9} {:>6} {:>9} {:>9} {:>9} {:>8}",
            "run", "unknowns", "steps", "current", "flux", "force", "cpu_s"
        );
        for (label, unknowns, steps, e, cpu, rows) in &mine {
            let f = full_scale_errors(rows, &reference);
            println!(
                "{:<28} {:>9} {:>6} {:>9.1e} {:>9.1e} {:>9.1e} {:>8.2}   full scale {:.1e} {:.1e} {:.1e}",
                label, unknowns, steps, e[0], e[1], e[2], cpu, f[0], f[1], f[2]
            );
        }
        for g in &runs {
            let eg = errors(&g.rows, &reference);
            let f = full_scale_errors(&g.rows, &reference);
            println!(
                "{:<28} {:>9} {:>6} {:>9.1e} {:>9.1e} {:>9.1e} {:>8.1}   full scale {:.1e} {:.1e} {:.1e}",
                g.name, g.unknowns, g.steps, eg[0], eg[1], eg[2], g.cpu_s, f[0], f[1], f[2]
            );
        }
        for (measure, name) in [
            (errors as Errors, "pointwise from 50 us"),
            (full_scale_errors as Errors, "full scale"),
        ] {
            println!("at equal accuracy ({name}):");
            for (label, _, _, _, cpu, rows) in &mine {
                equal_accuracy(
                    label,
                    &measure(rows, &reference),
                    *cpu,
                    &runs,
                    &reference,
                    measure,
                );
            }
        }
        by_time(&mine, &runs, &reference);
    }

    /// The signed relative error of every run at each comparison time: current, flux linkage
    /// and force (run / reference - 1).
    fn by_time(mine: &[OurRun], runs: &[GetdpRun], reference: &[[f64; 4]]) {
        let mut series: Vec<(&str, &[[f64; 4]])> = mine
            .iter()
            .map(|m| (m.0.as_str(), m.5.as_slice()))
            .collect();
        series.extend(runs.iter().map(|r| (r.name.as_str(), r.rows.as_slice())));
        for (q, name) in ["current", "flux linkage", "force"].iter().enumerate() {
            println!("signed relative error of the {name} (run / reference - 1):");
            print!("{:>10}", "t_us");
            for (label, _) in &series {
                print!(" {label:>24}");
            }
            println!();
            for r in reference {
                print!("{:>10.1}", r[0] * 1e6);
                for (_, rows) in &series {
                    match row_at(rows, r[0]) {
                        Some(x) => print!(" {:>24.2e}", x[q + 1] / r[q + 1] - 1.0),
                        None => print!(" {:>24}", "-"),
                    }
                }
                println!();
            }
        }
    }

    /// The cheapest stored GetDP run at least as accurate as a stiffact run (against the
    /// time-corrected reference, so the finest run itself is one), and the CPU ratio.
    fn equal_accuracy(
        label: &str,
        e: &[f64; 3],
        cpu: f64,
        runs: &[GetdpRun],
        reference: &[[f64; 4]],
        measure: Errors,
    ) {
        let worst = e.iter().copied().fold(0.0, f64::max);
        let mut equal: Option<(String, f64)> = None;
        for g in runs {
            let w = measure(&g.rows, reference)
                .iter()
                .copied()
                .fold(0.0, f64::max);
            if w <= worst && equal.as_ref().is_none_or(|(_, c)| g.cpu_s < *c) {
                equal = Some((g.name.clone(), g.cpu_s));
            }
        }
        match equal {
            Some((name, c)) => println!(
                "{label}: GetDP at equal accuracy {name}, {c:.1} s CPU; ratio GetDP / stiffact {:.1}",
                c / cpu
            ),
            None => println!(
                "{label}: no stored GetDP run is as accurate as its {worst:.1e}"
            ),
        }
    }
}
