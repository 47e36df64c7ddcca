//! `stiffact probe GEOMETRY --gap-um G --current-a I --at R,Z [--at R,Z ...] [--integrals]`:
//! FEMM's post-processing habits on one magnetostatic solve: the field at points (B, H, A_phi,
//! mu, as FEMM's point probe) and, with `--integrals`, the block integrals of every region
//! (area, volume, energy, co-energy, mean flux, mean and peak |B|, axial force by the weighted
//! stress tensor; [`crate::fem::probe`]). Eddy-current losses per region are a transient's:
//! `stiffact transient` reports them (`eddy_loss_by_region`).

use std::path::PathBuf;

use clap::Args;

use crate::fem;
use crate::geometry::Geometry;
use crate::report::{self, outdir};

/// Most `--at` points of one probe.
pub const MAX_POINTS: usize = 1000;

#[derive(Debug, Args)]
#[command(mut_arg("out", |a| a.help(
    "Directory for probe.json, points.csv and (with --integrals) integrals.csv"
)))]
/// Arguments of `stiffact probe`.
pub struct ProbeArgs {
    /// Geometry file (TOML).
    pub geometry: PathBuf,
    /// Gap, um.
    #[arg(long)]
    pub gap_um: f64,
    /// Coil current, A.
    #[arg(long)]
    pub current_a: f64,
    /// A point R,Z in mm (repeatable): B, H, A_phi and mu there.
    #[arg(long = "at", value_name = "R,Z")]
    pub at: Vec<String>,
    /// Block integrals of every region: area, volume, energy, co-energy, mean flux, mean and
    /// peak |B|, axial force by the weighted stress tensor.
    #[arg(long)]
    pub integrals: bool,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// `--out` and `--force`.
    #[command(flatten)]
    pub output: super::OutArgs,
    /// Element order, mesh scale and far-field condition.
    #[command(flatten)]
    pub solver: super::solve::SolverArgs,
}

/// What `stiffact probe` computes (its JSON).
#[derive(Debug, Clone, serde::Serialize)]
pub struct ProbeResult {
    /// Gap of the solve, m.
    pub gap_m: f64,
    /// Coil current, A.
    pub current_a: f64,
    /// The solve's axial force by virtual work (the value used), N.
    pub force_n: f64,
    /// The solve's force by the weighted stress tensor on the moving body, N (attraction
    /// positive; the body's `force_z_n` below is the same integral, +z positive).
    pub force_stress_tensor_n: f64,
    /// The solve's magnetic energy, J.
    pub energy_j: f64,
    /// The field at each `--at` point, in the order given.
    pub points: Vec<fem::probe::PointValue>,
    /// The block integral of every region (empty without `--integrals`).
    pub integrals: Vec<fem::probe::RegionIntegral>,
}

fn bad(arg: &str, problem: String) -> crate::Error {
    crate::Error::Argument {
        arg: arg.into(),
        problem,
    }
}

/// Parses `R,Z` (mm) into (r, z) in m.
pub fn parse_point(spec: &str) -> crate::error::Result<[f64; 2]> {
    let arg = format!("--at {spec}");
    let (r, z) = spec
        .split_once(',')
        .ok_or_else(|| bad(&arg, "expected R,Z in mm, e.g. --at 2.0,3.23".into()))?;
    let num = |s: &str, what: &str| -> crate::error::Result<f64> {
        let v: f64 = s
            .trim()
            .parse()
            .map_err(|_| bad(&arg, format!("{what} {s:?} is not a number (mm)")))?;
        if !v.is_finite() {
            return Err(bad(&arg, format!("{what} is not finite")));
        }
        Ok(v)
    };
    let (r, z) = (num(r, "R")?, num(z, "Z")?);
    if r < 0.0 {
        return Err(bad(
            &arg,
            format!("R = {r} mm is negative: the axis is r = 0"),
        ));
    }
    Ok([r / 1e3, z / 1e3])
}

/// Runs `stiffact probe`. Errors: a bad flag, geometry file, gap or a point outside the mesh
/// (exit code 2), a failed solve (1), `--out` not writable (3).
pub fn run(args: ProbeArgs) -> crate::error::Result<()> {
    if args.at.is_empty() && !args.integrals {
        return Err(bad(
            "probe",
            "give at least one --at R,Z (mm) or --integrals".into(),
        ));
    }
    if args.at.len() > MAX_POINTS {
        return Err(bad(
            "--at",
            format!("{} points; at most {MAX_POINTS}", args.at.len()),
        ));
    }
    let points = args
        .at
        .iter()
        .map(|s| parse_point(s))
        .collect::<crate::error::Result<Vec<_>>>()?;
    let gap = super::solve::finite("--gap-um", args.gap_um)? / 1e6;
    let current = super::solve::check_current("--current-a", args.current_a)?;
    // the mesh of the file's magnetic model, as `solve` uses: the same field, the same numbers
    let (geom, problem) =
        super::solve::problem_for(&args.geometry, &args.solver, &[gap], &[current])?;
    super::check_gap_flag(&geom, "--gap-um", gap)?;
    let out = outdir::open_optional(
        args.output.out.as_deref(),
        args.output.force,
        &[&args.geometry],
    )?;
    let solved = problem()?.solve(gap, current)?;
    let result = probe(&geom, &solved, &args.at, &points, args.integrals)?;
    if let Some(dir) = out.as_ref().map(|o| o.path()) {
        write_outputs(dir, &result)?;
    }
    outdir::commit_optional(out)?;
    if args.json {
        println!("{}", report::data::versioned_json(&result)?);
    } else {
        print!("{}", probe_text(&result));
    }
    Ok(())
}

fn probe(
    geom: &Geometry,
    solved: &fem::Solved,
    specs: &[String],
    points: &[[f64; 2]],
    integrals: bool,
) -> crate::error::Result<ProbeResult> {
    let mesh = &solved.mesh;
    let a = &solved.solution.a_phi;
    let laws = fem::problem::model_of(geom, mesh)?.laws;
    let values = points
        .iter()
        .zip(specs)
        .map(|(&p, spec)| {
            fem::probe::point_value(mesh, a, &laws, p).ok_or_else(|| {
                bad(
                    &format!("--at {spec}"),
                    format!(
                        "the point is outside the mesh of {} (r from 0 to {} mm, |z| up to {} mm)",
                        geom.source,
                        crate::format::readable(geom.outer.extent_m * 1e3),
                        crate::format::readable(geom.outer.extent_m * 1e3)
                    ),
                )
            })
        })
        .collect::<crate::error::Result<Vec<_>>>()?;
    let r = &solved.solution.report;
    Ok(ProbeResult {
        gap_m: r.gap_m,
        current_a: r.current_a,
        force_n: r.force_n,
        force_stress_tensor_n: r.force_stress_tensor_n,
        energy_j: r.energy_j,
        points: values,
        integrals: if integrals {
            fem::probe::region_integrals(mesh, a, &laws)
        } else {
            Vec::new()
        },
    })
}

fn points_table(r: &ProbeResult) -> report::data::Table {
    use report::data::{col, Table};
    let mut t = Table::new(
        "the field at the --at points: one row per point",
        vec![
            col("r_mm", "mm", "radius"),
            col("z_mm", "mm", "height"),
            col("region", "", "region holding the point"),
            col("a_phi_wb_per_m", "Wb/m", "A_phi"),
            col(
                "flux_wb",
                "Wb",
                "2 pi r A_phi, the flux through the point's circle",
            ),
            col("b_r_t", "T", "radial flux density"),
            col("b_z_t", "T", "axial flux density"),
            col("b_abs_t", "T", "|B|"),
            col("h_r_a_per_m", "A/m", "radial field strength"),
            col("h_z_a_per_m", "A/m", "axial field strength"),
            col("h_abs_a_per_m", "A/m", "|H|"),
            col("mu_h_per_m", "H/m", "permeability B/H at the point"),
            col("mu_r_ratio", "1", "relative permeability"),
        ],
    );
    for p in &r.points {
        t.row(vec![
            crate::format::clean(p.r_m * 1e3).into(),
            crate::format::clean(p.z_m * 1e3).into(),
            p.region.as_str().into(),
            p.a_phi_wb_per_m.into(),
            p.flux_wb.into(),
            p.b_r_t.into(),
            p.b_z_t.into(),
            p.b_abs_t.into(),
            p.h_r_a_per_m.into(),
            p.h_z_a_per_m.into(),
            p.h_abs_a_per_m.into(),
            p.mu_h_per_m.into(),
            p.mu_r_ratio.into(),
        ]);
    }
    t
}

fn integrals_table(r: &ProbeResult) -> report::data::Table {
    use report::data::{col, Table};
    let mut t = Table::new(
        "block integrals (full revolution): one row per region",
        vec![
            col("region", "", "region"),
            col("area_m2", "m^2", "cross-section area in the r-z plane"),
            col("volume_m3", "m^3", "volume of revolution"),
            col("energy_j", "J", "magnetic energy"),
            col("coenergy_j", "J", "magnetic co-energy"),
            col("mean_flux_wb", "Wb", "(1/S) int 2 pi r A_phi dS"),
            col("b_mean_t", "T", "volume average of |B|"),
            col("b_max_t", "T", "peak |B| over the quadrature points"),
            col(
                "force_z_n",
                "N",
                "axial force by the weighted stress tensor (+z)",
            ),
        ],
    );
    for g in &r.integrals {
        t.row(vec![
            g.region.as_str().into(),
            g.area_m2.into(),
            g.volume_m3.into(),
            g.energy_j.into(),
            g.coenergy_j.into(),
            g.mean_flux_wb.into(),
            g.b_mean_t.into(),
            g.b_max_t.into(),
            g.force_z_n.into(),
        ]);
    }
    t
}

fn write_outputs(dir: &std::path::Path, r: &ProbeResult) -> crate::error::Result<()> {
    let mut o = report::section::SectionOutput::new("probe");
    o.json(
        "probe.json",
        "the solve's force and energy, the points and the integrals (SI units)",
        r,
    )?;
    if !r.points.is_empty() {
        o.table("points.csv", &points_table(r))?;
    }
    if !r.integrals.is_empty() {
        o.table("integrals.csv", &integrals_table(r))?;
    }
    report::section::write_files(dir, "stiffact probe", &o.files)?;
    Ok(())
}

/// The text `stiffact probe` prints: the points, then the integrals, numbers by the report's
/// rule.
pub fn probe_text(r: &ProbeResult) -> String {
    use crate::format::{readable, si, um};
    let mut t = format!(
        "gap {} um, current {} A: force {} (virtual work), energy {}\n",
        um(r.gap_m),
        readable(r.current_a),
        si(r.force_n, "N"),
        si(r.energy_j, "J")
    );
    if !r.points.is_empty() {
        t.push_str(&points_text(r));
    }
    if !r.integrals.is_empty() {
        t.push_str(&integrals_text(r));
    }
    t
}

/// The table of the probed points.
fn points_text(r: &ProbeResult) -> String {
    use crate::format::{readable, text_table, Align};
    let rows: Vec<Vec<String>> = r
        .points
        .iter()
        .map(|p| {
            vec![
                readable(p.r_m * 1e3),
                readable(p.z_m * 1e3),
                p.region.clone(),
                readable(p.b_abs_t),
                readable(p.b_r_t),
                readable(p.b_z_t),
                readable(p.h_abs_a_per_m),
                readable(p.mu_r_ratio),
                readable(p.a_phi_wb_per_m),
            ]
        })
        .collect();
    let mut align = vec![Align::Right; 9];
    align[2] = Align::Left;
    text_table(
        0,
        &align,
        &[
            "r mm",
            "z mm",
            "region",
            "|B| T",
            "B_r T",
            "B_z T",
            "|H| A/m",
            "mu_r",
            "A_phi Wb/m",
        ],
        &rows,
    )
}

/// The table of the block integrals per region.
fn integrals_text(r: &ProbeResult) -> String {
    use crate::format::{readable, si, text_table, Align};
    let rows: Vec<Vec<String>> = r
        .integrals
        .iter()
        .map(|g| {
            vec![
                g.region.clone(),
                readable(g.area_m2 * 1e6),
                readable(g.volume_m3 * 1e9),
                si(g.energy_j, "J"),
                si(g.coenergy_j, "J"),
                si(g.mean_flux_wb, "Wb"),
                readable(g.b_mean_t),
                readable(g.b_max_t),
                si(g.force_z_n, "N"),
            ]
        })
        .collect();
    let mut align = vec![Align::Right; 9];
    align[0] = Align::Left;
    let mut t = String::from(
        "block integrals (full revolution; force +z by the weighted stress tensor):\n",
    );
    t.push_str(&text_table(
        0,
        &align,
        &[
            "region",
            "area mm2",
            "volume mm3",
            "energy",
            "co-energy",
            "mean flux",
            "mean |B| T",
            "peak |B| T",
            "force z",
        ],
        &rows,
    ));
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_are_read_in_mm_and_bad_ones_named() {
        assert_eq!(parse_point("2,3.25").unwrap(), [2e-3, 3.25e-3]);
        for (spec, needle) in [
            ("2", "R,Z"),
            ("x,1", "R \"x\""),
            ("-1,0", "negative"),
            ("1,inf", "not finite"),
        ] {
            let e = parse_point(spec).unwrap_err().to_string();
            assert!(e.contains(needle) && e.contains("--at"), "{spec}: {e}");
        }
    }
}
