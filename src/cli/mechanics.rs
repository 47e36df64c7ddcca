//! `stiffact mechanics GEOMETRY [--current-a I] [--json] [--map FILE] [--out DIR]`: the
//! spring, moving-part dynamics and friction contact of a geometry file, with the magnetic map
//! from the FEM sweep (`fem::sweep` on the grid of `mechanics::map_grid`) or from a
//! `magnetic_map.json` written by `stiffact sweep --out`.

use std::path::PathBuf;

use clap::Args;

use crate::fem::{self, FemSettings};
use crate::geometry::Geometry;
use crate::mechanics::{self, MagneticMap, MechanicsInput, MechanicsReport};
use crate::report::{self, plot};

#[derive(Debug, Args)]
#[command(mut_arg("out", |a| a.help(
    "Directory for mechanics.json (the full report), magnetic_map.json and the plots \
     (transient.png/svg, sine.png/svg)"
)))]
/// Arguments of `stiffact mechanics`.
pub struct MechanicsArgs {
    /// Geometry file (TOML) with the `[spring]`, `[moving]`, `[contact]`, `[carriage]`, `[drive]`
    /// sections (all optional, documented defaults).
    pub geometry: PathBuf,
    /// Current of the contact-force estimate, A (default: drive.contact_current_a).
    #[arg(long)]
    pub current_a: Option<f64>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Use this magnetic map (JSON of `MagneticMap`, e.g. from `stiffact sweep --out`) instead
    /// of running the FEM sweep.
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// Gaps in the FEM sweep.
    #[arg(long, default_value_t = 10)]
    pub gaps: usize,
    /// Currents in the FEM sweep (including 0).
    #[arg(long, default_value_t = 9)]
    pub currents: usize,
    /// Factor on the geometry's mesh sizes for the FEM sweep (< 1 refines).
    #[arg(long, default_value_t = crate::geometry::MeshScale::ONE)]
    pub mesh_scale: crate::geometry::MeshScale,
    /// `--out` and `--force`.
    #[command(flatten)]
    pub output: super::OutArgs,
    /// Also run the eddy-current transient of the `[drive]` voltage step, with and without eddy
    /// currents (the design report's transient: P2, mesh scale 6, a few seconds), and print
    /// its operating times beside the static map's (text output).
    #[arg(long)]
    pub eddy: bool,
}

fn arg_err(arg: &str, problem: String) -> crate::Error {
    crate::Error::Argument {
        arg: arg.into(),
        problem,
    }
}

/// The magnetic map: read from `--map`, or computed by the FEM sweep.
fn magnetic_map(
    args: &MechanicsArgs,
    geo: &Geometry,
    input: &MechanicsInput,
) -> crate::error::Result<MagneticMap> {
    if let Some(m) = read_map(args)? {
        return Ok(m);
    }
    let (gaps, currents) = mechanics::map_grid(input, args.current_a, args.gaps, args.currents);
    for g in [gaps[0], gaps[gaps.len() - 1]] {
        geo.check_gap(g)?;
    }
    let settings = FemSettings {
        mesh_scale: args.mesh_scale,
        ..FemSettings::default()
    };
    Ok(fem::sweep(geo, &settings, &gaps, &currents)?.magnetic_map())
}

/// Largest `--map` file read, bytes.
pub const MAX_MAP_BYTES: u64 = 16 << 20;
/// Range of `--gaps` and `--currents` (each point is a nonlinear FEM solve).
pub const GRID_RANGE: (usize, usize) = (2, 100);

/// Reads and checks `--map` (exit 2 naming the flag and the file on any problem).
fn read_map(args: &MechanicsArgs) -> crate::error::Result<Option<MagneticMap>> {
    let Some(p) = &args.map else {
        return Ok(None);
    };
    let bad = |e: String| arg_err("--map", format!("{}: {e}", p.display()));
    let len = std::fs::metadata(p).map_err(|e| bad(e.to_string()))?.len();
    if len > MAX_MAP_BYTES {
        return Err(bad(format!(
            "{len} bytes, above the {MAX_MAP_BYTES} bytes of any map stiffact writes"
        )));
    }
    let text = std::fs::read_to_string(p).map_err(|e| bad(e.to_string()))?;
    let map: MagneticMap = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
    map.validate().map_err(|e| bad(e.to_string()))?;
    Ok(Some(map))
}

/// Flag checks, before any file is read or any FEM runs.
fn check_args(args: &MechanicsArgs) -> crate::error::Result<()> {
    if let Some(i) = args.current_a {
        if !(i.is_finite() && i > 0.0 && i <= crate::fem::MAX_CURRENT_A) {
            return Err(arg_err(
                "--current-a",
                format!(
                    "{i} A must be a finite current in (0, {}] A (the actuator runs at about \
                     0.15 A)",
                    crate::fem::MAX_CURRENT_A
                ),
            ));
        }
    }
    let (lo, hi) = GRID_RANGE;
    for (flag, n) in [("--gaps", args.gaps), ("--currents", args.currents)] {
        if !(lo..=hi).contains(&n) {
            return Err(arg_err(
                flag,
                format!("{n} must be in [{lo}, {hi}] (each grid point is a nonlinear FEM solve)"),
            ));
        }
    }
    Ok(())
}

/// Runs `stiffact mechanics`: the mechanics stage ([`crate::mechanics::evaluate()`]) on a magnetic
/// map read from `--map` or computed by a FEM sweep, printed as text or JSON; with `--out`,
/// mechanics.json, magnetic_map.json and the plots. Errors: bad flags, geometry file or a `--map`
/// that does not cover what the mechanics needs (exit code 2), a failed solve or mechanics stage
/// (1), `--out` not writable (3).
pub fn run(args: MechanicsArgs) -> crate::error::Result<()> {
    check_args(&args)?;
    let design_input = crate::design::input::DesignInput::from_file(&args.geometry)?;
    let (geo, input) = (&design_input.geometry, &design_input.mechanics);
    let out = report::outdir::open_optional(args.output.out.as_deref(), args.output.force)?;
    let map = magnetic_map(&args, geo, input)?;
    let rep = mechanics::evaluate(input, &map, args.current_a).map_err(|e| match &args.map {
        // A map read from --map that does not cover what the mechanics needs is bad input.
        Some(p) if e.is_map() => arg_err(
            "--map",
            format!(
                "{}: does not cover what the mechanics of {} needs: {e}",
                p.display(),
                args.geometry.display()
            ),
        ),
        _ => crate::Error::Mechanics(e),
    })?;
    if let Some(dir) = out.as_ref().map(|o| o.path()) {
        report::write_json(&dir.join("mechanics.json"), &rep)?;
        report::write_json(&dir.join("magnetic_map.json"), &map)?;
        for (name, fig) in figures(&rep)? {
            fig.write_png(&dir.join(format!("{name}.png")))?;
            fig.write_svg(&dir.join(format!("{name}.svg")))?;
        }
    }
    report::outdir::commit_optional(out)?;
    let s = rep.summary();
    if args.json {
        let text = serde_json::to_string_pretty(&s).map_err(|e| {
            crate::Error::Report(report::ReportError::Serialize {
                what: "mechanics summary".into(),
                problem: e.to_string(),
            })
        })?;
        println!("{text}");
    } else {
        print_text(&rep);
        if args.eddy {
            let t = crate::design::transient::evaluate(
                geo,
                input,
                &design_input.design,
                s.operating_time_s,
                f64::NAN,
            )?;
            println!(
                "operating time: static map {}, eddy-current transient {}, transient without eddy currents {} ({} elements, mesh scale {}, {} nodes)",
                opt(s.operating_time_s, 1e3, "ms"),
                opt(t.with_eddy.as_ref().and_then(|w| w.result.operating_time_s), 1e3, "ms"),
                opt(t.without_eddy.result.operating_time_s, 1e3, "ms"),
                crate::report::format::spelling(&t.order),
                t.mesh_scale,
                t.nodes
            );
            println!("{}", t.explanation);
        }
    }
    Ok(())
}

fn opt(v: Option<f64>, scale: f64, unit: &str) -> String {
    v.map_or("none".into(), |x| format!("{:.4} {unit}", x * scale))
}

fn print_text(r: &MechanicsReport) {
    let s = r.summary();
    println!("mechanics of {}", r.source);
    println!(
        "spring: k_axial {:.1} N/m (used {:.1} N/m, {}), k_lateral {:.4e} N/m, rocking {:.4e} N m/rad",
        s.spring_axial_n_per_m, r.stiffness_used_n_per_m, r.stiffness_origin, s.spring_lateral_n_per_m, s.spring_rocking_nm_per_rad
    );
    println!(
        "spring stress at the gap stroke: {:.1} MPa, safety factor proof {:.2}, fatigue {:.2}",
        r.spring_stress_full.max_von_mises_pa * 1e-6,
        r.spring_stress_full.safety_factor_proof,
        r.spring_stress_full.safety_factor_fatigue
    );
    println!(
        "moving mass: {:.4} g ({})",
        s.moving_mass_kg * 1e3,
        r.mass_source
    );
    println!(
        "tip lateral: {:.4e} N/m ({}; pinned {:.4e}, guided {:.4e}); dominant path: {}",
        s.tip_lateral_n_per_m,
        crate::report::format::spelling(&r.chain.tip_condition),
        r.chain.tip_lateral_pinned_n_per_m,
        r.chain.tip_lateral_guided_n_per_m,
        s.tip_lateral_dominant_path
    );
    println!(
        "contact at {:.4} A: {:.4} N ({}; readings of Eq. 10: remaining-gap {:.4} N, literal-remaining-gap {:.4} N, literal-rest-gap {:.4} N)",
        s.contact_current_a,
        s.contact_force_n,
        crate::report::format::spelling(&r.eq10_reading),
        r.eq10.remaining_gap_n,
        r.eq10.literal_remaining_gap_n,
        r.eq10.literal_rest_gap_n
    );
    println!(
        "contact tangential: {:.4e} N/m; chain {:.4e} N/m; K_theta {:.4} N m/rad",
        s.contact_tangential_n_per_m, r.chain.chain_n_per_m, s.rotational_stiffness_nm_per_rad
    );
    println!(
        "carriage: f0 {:.1} Hz -> f1 {:.1} Hz, zeta1 {:.4}; stick margin {:.3} (limit {:.3e} m vs expected {:.3e} m)",
        r.carriage.f0_hz,
        s.f1_hz,
        s.zeta1,
        s.stick_margin,
        r.stick.limiting_amplitude_m,
        r.stick.expected_amplitude_m
    );
    println!(
        "drive: {:.2} V, R {:.2} + {:.2} ohm, steady {:.4} A; operating time {}, release time {}, pull-in current {}",
        r.drive.supply_voltage_v,
        r.drive.coil_resistance_ohm,
        r.drive.series_resistance_ohm,
        r.drive.steady_current_a,
        opt(s.operating_time_s, 1e3, "ms"),
        opt(s.release_time_s, 1e3, "ms"),
        opt(s.pull_in_current_a, 1.0, "A")
    );
    println!(
        "{} Hz sine of {:.4} A: travel {:.4} um peak-to-peak, {:.4} um at 2f vs {:.4} um at f",
        r.sine.frequency_hz,
        r.sine.amplitude_a,
        r.sine.peak_to_peak_m * 1e6,
        r.sine.amplitude_at_2f_m * 1e6,
        r.sine.amplitude_at_f_m * 1e6
    );
    println!("assumptions used ({}):", r.assumptions.len());
    for a in &r.assumptions {
        println!("  {a}");
    }
}

/// Plots of the step response and the sinusoidal response, from the report only.
pub fn figures(r: &MechanicsReport) -> crate::error::Result<Vec<(String, plot::Figure)>> {
    let tr = &r.transient.trace;
    let t: Vec<f64> = tr.iter().map(|s| s.t_s * 1e3).collect();
    let col = |f: &dyn Fn(&mechanics::dynamics::TraceSample) -> f64| -> Vec<f64> {
        tr.iter().map(f).collect()
    };
    let step = plot::Figure::stacked(
        "Voltage step: operating and release",
        vec![
            plot::LinePlot::new("Coil current", "Time (ms)", "Current (mA)").with_series(
                plot::Series::new("i", t.clone(), col(&|s| s.current_a * 1e3)),
            ),
            plot::LinePlot::new("Plate travel", "Time (ms)", "Travel (um)").with_series(
                plot::Series::new("x", t.clone(), col(&|s| s.position_m * 1e6)),
            ),
            plot::LinePlot::new("Magnetic force", "Time (ms)", "Force (N)")
                .with_series(plot::Series::new("F", t, col(&|s| s.force_n))),
        ],
    );
    let sn = &r.sine.trace;
    let ts: Vec<f64> = sn.iter().map(|s| s.t_s * 1e3).collect();
    let sine = plot::Figure::stacked(
        format!(
            "{} Hz sinusoidal current (cf. Fig. 12)",
            r.sine.frequency_hz
        ),
        vec![
            plot::LinePlot::new("Coil current", "Time (ms)", "Current (mA)").with_series(
                plot::Series::new(
                    "i",
                    ts.clone(),
                    sn.iter().map(|s| s.current_a * 1e3).collect(),
                ),
            ),
            plot::LinePlot::new("Plate travel", "Time (ms)", "Travel (um)").with_series(
                plot::Series::new("x", ts, sn.iter().map(|s| s.position_m * 1e6).collect()),
            ),
        ],
    );
    Ok(vec![("transient".into(), step), ("sine".into(), sine)])
}
