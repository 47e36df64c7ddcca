//! `stiffact mechanics GEOMETRY [--current-a I] [--json] [--map FILE] [--out DIR]`: the
//! spring, moving-part dynamics and friction contact of a geometry file, on the design's one
//! magnetic model (`design::model::build`, the same as `stiffact design` reads) or on a
//! `--map` file: a `magnetic_model.json` (`mechanics --out`; the same numbers again) or a plain
//! `magnetic_map.json` table (`sweep --out`; interpolated by PCHIP, no bounds).

use std::path::PathBuf;

use clap::Args;

use crate::fem::response::{MagneticMap, MapInterp, Response, ResponseTable};
use crate::mechanics::{self, MechanicsReport};
use crate::report::{self, plot};

#[derive(Debug, Args)]
#[command(mut_arg("out", |a| a.help(
    "Directory for mechanics.json (the full report), magnetic_model.json and the plots \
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
    /// Use this magnetic model instead of building the file's: a `magnetic_model.json`
    /// (`stiffact mechanics --out`) or a plain `magnetic_map.json` table (`stiffact sweep
    /// --out`).
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// Factor on the start mesh of the magnetic model ([`super::MESH_SCALE_HELP`]).
    #[arg(long, default_value_t = crate::geometry::MeshScale::ONE, help = super::MESH_SCALE_HELP)]
    pub mesh_scale: crate::geometry::MeshScale,
    /// `--tolerance`.
    #[command(flatten)]
    pub accuracy: super::ToleranceArgs,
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

/// Largest `--map` file read, bytes.
pub const MAX_MAP_BYTES: u64 = crate::limits::files::MAP_BYTES.max as u64;

/// A `--map` file: the model's table or a plain table.
enum MapFile {
    Model(crate::fem::response::TableInterp),
    Plain(MapInterp),
}

impl MapFile {
    fn response(&self) -> &dyn Response {
        match self {
            MapFile::Model(m) => m,
            MapFile::Plain(m) => m,
        }
    }
}

/// Reads and checks `--map` (exit 2 naming the flag and the file on any problem): a
/// `magnetic_model.json` (an object with a `table`) or a plain `magnetic_map.json`.
fn read_map(args: &MechanicsArgs) -> crate::error::Result<Option<MapFile>> {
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
    let value: serde_json::Value = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
    if let Some(t) = value.get("table") {
        let table: ResponseTable =
            serde_json::from_value(t.clone()).map_err(|e| bad(format!("table: {e}")))?;
        let m = table.interpolant().map_err(|e| bad(e.to_string()))?;
        return Ok(Some(MapFile::Model(m)));
    }
    let map: MagneticMap = serde_json::from_value(value).map_err(|e| bad(e.to_string()))?;
    map.validate().map_err(|e| bad(e.to_string()))?;
    check_map_values(&map).map_err(bad)?;
    let m = MapInterp::new(&map).map_err(|e| bad(e.to_string()))?;
    Ok(Some(MapFile::Plain(m)))
}

/// The plausibility of a map read from a file ([`crate::limits::files`]): its grid sizes,
/// gaps and currents, and every force and flux linkage (attractive forces, flux linkages from
/// zero up; a negative entry is a sign-convention mistake, 1e300 N no force of this device).
/// Checked where the file is read, whatever model the mechanics then build from it.
fn check_map_values(map: &MagneticMap) -> Result<(), String> {
    use crate::limits::files as lim;
    let src = crate::limits::Source::FLAGS;
    let say = |e: crate::limits::Refusal| e.to_string();
    src.count(&lim::MAP_GRID, "gaps_m (values)", map.gaps_m.len())
        .map_err(say)?;
    src.count(&lim::MAP_GRID, "currents_a (values)", map.currents_a.len())
        .map_err(say)?;
    for (k, &g) in map.gaps_m.iter().enumerate() {
        src.check(&lim::MAP_GAP_M, &format!("gaps_m[{k}]"), g)
            .map_err(say)?;
    }
    for (k, &i) in map.currents_a.iter().enumerate() {
        src.check(&lim::MAP_CURRENT_A, &format!("currents_a[{k}]"), i)
            .map_err(say)?;
    }
    let nc = map.currents_a.len();
    let at = |k: usize| {
        format!(
            "gap {} um, current {} A",
            map.gaps_m[k / nc] * 1e6,
            map.currents_a[k % nc]
        )
    };
    for (name, table, limit) in [
        ("force_n", &map.force_n, &lim::MAP_FORCE_N),
        (
            "flux_linkage_wb",
            &map.flux_linkage_wb,
            &lim::MAP_FLUX_LINKAGE_WB,
        ),
    ] {
        for (k, &v) in table.iter().enumerate() {
            src.check(limit, &format!("{name}[{k}] ({})", at(k)), v)
                .map_err(say)?;
        }
    }
    Ok(())
}

/// Flag checks, before any file is read or any FEM runs.
fn check_args(args: &MechanicsArgs) -> crate::error::Result<()> {
    if let Some(i) = args.current_a {
        let flags = crate::limits::Source::FLAGS;
        if flags.check(&crate::limits::flags::CURRENT_A, "--current-a", i)? <= 0.0 {
            return Err(arg_err(
                "--current-a",
                format!("{i} A: the contact current must be positive (about 0.15 A)"),
            ));
        }
    }
    Ok(())
}

/// Runs `stiffact mechanics`: the mechanics stage ([`crate::mechanics::evaluate()`]) on the
/// design's magnetic model or a `--map` file, printed as text or JSON; with `--out`,
/// mechanics.json, magnetic_model.json (without `--map`) and the plots. Errors: bad flags,
/// geometry file or a `--map` that does not cover what the mechanics needs (exit code 2), a
/// failed solve or mechanics stage (1), `--out` not writable (3).
pub fn run(args: MechanicsArgs) -> crate::error::Result<()> {
    check_args(&args)?;
    let mut design_input = args
        .accuracy
        .input(crate::design::input::DesignInput::from_file(
            &args.geometry,
        )?)?;
    design_input.design.mesh_scale = design_input
        .design
        .mesh_scale
        .then(args.mesh_scale.get())
        .map_err(|e| arg_err("--mesh-scale", e))?;
    let input = &design_input.mechanics;
    let mut inputs = vec![args.geometry.as_path()];
    inputs.extend(args.map.as_deref());
    let out =
        report::outdir::open_optional(args.output.out.as_deref(), args.output.force, &inputs)?;
    let file = read_map(&args)?;
    let model = match &file {
        Some(_) => None,
        None => Some(crate::design::model::build(&design_input, None, &|| {})?.0),
    };
    let response: &dyn Response = match (&file, &model) {
        (Some(f), _) => f.response(),
        (_, Some(m)) => m.as_ref(),
        (None, None) => {
            return Err(arg_err("--map", "neither a --map file nor a model".into()));
        }
    };
    let rep =
        mechanics::evaluate(input, response, args.current_a).map_err(|e| match &args.map {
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
        write_outputs(dir, &rep, model.as_deref())?;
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
            print_eddy(&design_input, &s)?;
        }
    }
    Ok(())
}

/// mechanics.json, the magnetic model (when built, not read from `--map`) and the plots into
/// `dir`.
fn write_outputs(
    dir: &std::path::Path,
    rep: &MechanicsReport,
    model: Option<&crate::fem::response::MagneticResponse>,
) -> crate::error::Result<()> {
    report::write_json(&dir.join("mechanics.json"), rep)?;
    if let Some(m) = model {
        report::write_json(&dir.join("magnetic_model.json"), m)?;
    }
    for (name, fig) in figures(rep)? {
        fig.write_png(&dir.join(format!("{name}.png")))?;
        fig.write_svg(&dir.join(format!("{name}.svg")))?;
    }
    Ok(())
}

/// `--eddy`: the design's eddy-current transient, with and without eddy currents, beside the
/// static map's operating time of the summary `s`.
fn print_eddy(
    design_input: &crate::design::input::DesignInput,
    s: &crate::mechanics::evaluate::MechanicsSummary,
) -> crate::error::Result<()> {
    let t = crate::design::transient::evaluate(
        &design_input.geometry,
        &design_input.mechanics,
        &design_input.design,
        s.operating_time_s,
        f64::NAN,
    )?;
    println!(
        "operating time: static map {}, eddy-current transient {}, transient without eddy currents {} ({} elements, mesh scale {}, {} nodes)",
        opt(s.operating_time_s, 1e3, "ms"),
        opt(t.with_eddy.as_ref().and_then(|w| w.result.operating_time_s), 1e3, "ms"),
        opt(t.without_eddy.result.operating_time_s, 1e3, "ms"),
        crate::format::spelling(&t.order),
        t.mesh_scale,
        t.nodes
    );
    println!("{}", t.explanation);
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
        crate::format::spelling(&r.chain.tip_condition),
        r.chain.tip_lateral_pinned_n_per_m,
        r.chain.tip_lateral_guided_n_per_m,
        s.tip_lateral_dominant_path
    );
    use crate::report::design_report::with_bound;
    println!(
        "contact at {:.4} A: {} N ({}; readings of Eq. 10: remaining-gap {:.4} N, literal-remaining-gap {:.4} N, literal-rest-gap {:.4} N)",
        s.contact_current_a,
        with_bound(s.contact_force_n, s.contact_force_bound_n),
        crate::format::spelling(&r.eq10_reading),
        r.eq10.remaining_gap_n,
        r.eq10.literal_remaining_gap_n,
        r.eq10.literal_rest_gap_n
    );
    println!(
        "contact tangential: {:.4e} N/m; chain {:.4e} N/m; K_theta {:.4} N m/rad",
        s.contact_tangential_n_per_m, r.chain.chain_n_per_m, s.rotational_stiffness_nm_per_rad
    );
    print_mode_and_drive(r, &s);
    println!("assumptions used ({}):", r.assumptions.len());
    for a in &r.assumptions {
        println!("  {a}");
    }
}

/// The lines of `stiffact mechanics` on the carriage mode, the magnetic forces, the drive and
/// the sine response (`s` the report's summary).
fn print_mode_and_drive(r: &MechanicsReport, s: &crate::mechanics::evaluate::MechanicsSummary) {
    use crate::report::design_report::{opt_with_bound, with_bound};
    println!(
        "carriage: f0 {:.1} Hz -> f1 {} Hz, zeta1 {:.4}; stick margin {} (limit {:.3e} m vs expected {:.3e} m)",
        r.carriage.f0_hz,
        with_bound(s.f1_hz, s.f1_bound_hz),
        s.zeta1,
        with_bound(s.stick_margin, s.stick_margin_bound),
        r.stick.limiting_amplitude_m,
        r.stick.expected_amplitude_m
    );
    println!(
        "magnetic force at the rest gap {} N, at the contact gap {} N",
        with_bound(
            r.eq10.magnetic_at_rest_n,
            s.contact_force_bound_n
                .map(|_| r.eq10.magnetic_at_rest_bound_n)
        ),
        with_bound(
            r.eq10.magnetic_at_contact_n,
            s.contact_force_bound_n
                .map(|_| r.eq10.magnetic_at_contact_bound_n)
        ),
    );
    println!(
        "drive: {:.2} V, R {:.2} + {:.2} ohm, steady {:.4} A; operating time {} ms, release time {} ms, pull-in current {} A",
        r.drive.supply_voltage_v,
        r.drive.coil_resistance_ohm,
        r.drive.series_resistance_ohm,
        r.drive.steady_current_a,
        opt_with_bound(s.operating_time_s, s.operating_time_bound_s, 1e3),
        opt_with_bound(s.release_time_s, s.release_time_bound_s, 1e3),
        opt_with_bound(s.pull_in_current_a, s.pull_in_current_bound_a, 1.0)
    );
    println!(
        "{} Hz sine of {:.4} A: travel {:.4} um peak-to-peak, {:.4} um at 2f vs {:.4} um at f",
        r.sine.frequency_hz,
        r.sine.amplitude_a,
        r.sine.peak_to_peak_m * 1e6,
        r.sine.amplitude_at_2f_m * 1e6,
        r.sine.amplitude_at_f_m * 1e6
    );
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
