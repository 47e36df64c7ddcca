//! `stiffact mesh GEOMETRY [--gap-um G] [--out DIR] [--json] [--order linear|quadratic]
//! [--refine F]`: meshes a geometry file, prints the quality report (a table, or JSON with
//! `--json`), and with `--out` writes `mesh.msh` (Gmsh 4.1), `mesh.vtk`, `mesh.svg`, `mesh.png`
//! and `mesh.json`.

use crate::geometry::Geometry;
use crate::mesh::{self, MeshQuality, Order};
use crate::report::mesh_picture::{self, PictureSpec};
use clap::Args;
use std::path::PathBuf;

#[derive(Debug, Args)]
#[command(mut_arg("out", |a| a.help(
    "Directory for mesh.msh, mesh.vtk, mesh.svg, mesh.png, mesh.json"
)))]
/// Arguments of `stiffact mesh`.
pub struct MeshArgs {
    /// Geometry file (TOML).
    pub geometry: PathBuf,
    /// Gap to mesh at, um (default: the file's nominal gap).
    #[arg(long)]
    pub gap_um: Option<f64>,
    /// `--out` and `--force`.
    #[command(flatten)]
    pub output: super::OutArgs,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Element order.
    #[arg(long, value_enum, default_value = "linear")]
    pub order: OrderArg,
    /// Multiply all element sizes by this factor (< 1 refines).
    #[arg(long, default_value_t = crate::geometry::MeshScale::ONE)]
    pub refine: crate::geometry::MeshScale,
    /// Mesher (default: the file's `mesh.method`, else auto: structured when every region
    /// edge is horizontal or vertical, Delaunay otherwise).
    #[arg(long, value_enum)]
    pub method: Option<MethodArg>,
}

/// The mesher to use (`--method`).
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum MethodArg {
    /// Structured where every region edge is horizontal or vertical, Delaunay otherwise.
    Auto,
    /// Graded tensor-product mesh (rectangles and axis-aligned polygons only).
    Structured,
    /// Constrained Delaunay triangulation with refinement; any straight-edged polygon.
    Delaunay,
}

impl From<MethodArg> for crate::geometry::MeshMethod {
    fn from(m: MethodArg) -> Self {
        match m {
            MethodArg::Auto => crate::geometry::MeshMethod::Auto,
            MethodArg::Structured => crate::geometry::MeshMethod::Structured,
            MethodArg::Delaunay => crate::geometry::MeshMethod::Delaunay,
        }
    }
}

/// Element order (`--order`).
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum OrderArg {
    /// Linear (P1) triangles.
    Linear,
    /// Quadratic (P2) triangles, with edge-midpoint nodes.
    Quadratic,
}

/// What `stiffact mesh` prints.
#[derive(Debug, Clone, serde::Serialize)]
pub struct MeshReport {
    /// The geometry file as given.
    pub geometry: String,
    /// "structured" or "delaunay".
    pub method: crate::geometry::MeshMethod,
    /// Quality of the mesh at the gap it was built at (flattened into the JSON).
    #[serde(flatten)]
    pub quality: MeshQuality,
    /// Wall time of building the mesh, ms.
    pub build_ms: f64,
    /// Quality where the mesher triangulated (with the gaps closed for the Delaunay mesher):
    /// outside the gap layers, and whether the layers are right triangles.
    pub triangulation: mesh::TriangulationShape,
    /// Quality of the same topology morphed to the ends of the gap range.
    pub morphed: Vec<MorphedQuality>,
    /// The files written into `--out` (empty without it), by their final path.
    pub files: Vec<String>,
    /// The file's `mesh.target_error`, when set: this mesh is then the adaptation's start
    /// mesh, which every solve refines to that target (`sweep --json`: `adaptation`).
    pub target_error: Option<f64>,
}

/// Quality of the morphed mesh at one gap.
#[derive(Debug, Clone, serde::Serialize)]
pub struct MorphedQuality {
    /// The gap, um.
    pub gap_um: f64,
    /// Smallest angle, deg.
    pub min_angle_deg: f64,
    /// Largest angle, deg.
    pub max_angle_deg: f64,
    /// Largest aspect ratio (1 for equilateral).
    pub max_aspect_ratio: f64,
    /// Smallest triangle area, m^2 (> 0: no inverted or degenerate element).
    pub min_area_m2: f64,
}

/// Runs `stiffact mesh`: meshes the geometry at `--gap-um` (default: the nominal gap), reports its
/// quality and that of the same topology morphed to both ends of the gap range; with `--out`,
/// mesh.msh, mesh.vtk, mesh.svg, mesh.png and mesh.json. Errors: a bad geometry file or `--gap-um`,
/// a mesh refused by the limits (exit code 2), a failed mesh (1), `--out` not writable (3).
pub fn run(args: MeshArgs) -> crate::error::Result<()> {
    let geom = Geometry::from_file(&args.geometry)?;
    let gap = match args.gap_um {
        Some(g) if g.is_finite() && g > 0.0 => g * 1e-6,
        Some(g) => {
            return Err(crate::Error::Argument {
                arg: "--gap-um".into(),
                problem: format!("{g} must be a positive number of micrometres"),
            })
        }
        None => geom.gap.nominal_m,
    };
    super::check_gap_flag(&geom, "--gap-um", gap)?;
    let out = crate::report::outdir::open_optional(
        args.output.out.as_deref(),
        args.output.force,
        &[&args.geometry],
    )?;
    let order = match args.order {
        OrderArg::Linear => Order::Linear,
        OrderArg::Quadratic => Order::Quadratic,
    };
    let t0 = std::time::Instant::now();
    let mut controls = geom.mesh.scaled(args.refine);
    if let Some(m) = args.method {
        controls.method = m.into();
    }
    let mm = mesh::build_with(&geom, &controls, order, gap)?;
    let build_ms = t0.elapsed().as_secs_f64() * 1e3;
    let m = &mm.base;
    let quality = MeshQuality::of(m, mm.gap_layers);
    let mut files = Vec::new();
    // Files are named by their final place; they are written into the staging directory.
    let target = args.output.out.clone().unwrap_or_default();
    if let Some(dir) = out.as_ref().map(|o| o.path()) {
        let put = |name: &str, text: &str| -> crate::error::Result<String> {
            crate::report::write_atomic(&dir.join(name), text.as_bytes())?;
            Ok(target.join(name).display().to_string())
        };
        files.push(put("mesh.msh", &mesh::export::to_gmsh(m))?);
        files.push(put("mesh.vtk", &mesh::export::to_vtk(m))?);
        let spec = PictureSpec::for_geometry(&geom, m);
        files.push(put("mesh.svg", &mesh_picture::render_svg(m, &spec)?)?);
        let png = dir.join("mesh.png");
        let tmp = dir.join(format!(".mesh.{}.tmp.png", std::process::id()));
        mesh_picture::render_png(m, &spec, &tmp)?;
        std::fs::rename(&tmp, &png).map_err(|source| crate::report::ReportError::Io {
            path: png.clone(),
            source,
        })?;
        files.push(target.join("mesh.png").display().to_string());
    }
    let mut morphed = Vec::new();
    for g in [geom.gap.min_m, geom.gap.max_m] {
        let q = mm.quality_at(g)?;
        morphed.push(MorphedQuality {
            gap_um: q.gap_um,
            min_angle_deg: q.min_angle_deg,
            max_angle_deg: q.max_angle_deg,
            max_aspect_ratio: q.max_aspect_ratio,
            min_area_m2: q.min_area_m2,
        });
    }
    let mut report = MeshReport {
        geometry: geom.source.clone(),
        method: mm.method,
        quality,
        build_ms,
        triangulation: mm.triangulation_shape(),
        morphed,
        files,
        target_error: geom.mesh.target_error,
    };
    if let Some(dir) = out.as_ref().map(|o| o.path()) {
        report
            .files
            .push(target.join("mesh.json").display().to_string());
        crate::report::write_json(&dir.join("mesh.json"), &report)?;
    }
    crate::report::outdir::commit_optional(out)?;
    if args.json {
        let text = serde_json::to_string_pretty(&report).map_err(|e| {
            crate::report::ReportError::Serialize {
                what: "mesh report".into(),
                problem: e.to_string(),
            }
        })?;
        println!("{text}");
    } else {
        print_table(&report);
    }
    Ok(())
}

fn print_table(r: &MeshReport) {
    let q = &r.quality;
    println!("geometry      {}", r.geometry);
    println!(
        "gap           {:.3} um, {} element layers",
        q.gap_um, q.gap_layers
    );
    println!(
        "mesh          {} {}, {} nodes ({} vertices), {} triangles, built in {:.1} ms",
        crate::report::format::spelling(&q.order),
        r.method.name(),
        q.nodes,
        q.vertices,
        q.elements,
        r.build_ms
    );
    println!(
        "quality       min angle {:.3} deg, max angle {:.1} deg, max aspect ratio {:.1}",
        q.min_angle_deg, q.max_angle_deg, q.max_aspect_ratio
    );
    println!(
        "{:<14}{:>10}{:>14}{:>16}{:>12}",
        "region", "elements", "area (mm2)", "min angle (deg)", "max aspect"
    );
    for (name, rq) in &q.region_quality {
        println!(
            "{:<14}{:>10}{:>14.6}{:>16.3}{:>12.1}",
            name,
            rq.elements,
            rq.area_m2 * 1e6,
            rq.min_angle_deg,
            rq.max_aspect_ratio
        );
    }
    let t = &r.triangulation;
    // The structured mesher promises no angle; the Delaunay mesher 25 deg where it triangulated.
    if r.method == crate::geometry::MeshMethod::Delaunay {
        println!(
            "triangulated  at {:.3} um{}: min angle {:.3} deg, max aspect {:.1} outside the {} \
         gap-layer cells ({} of them not right triangles)",
            t.gap_um,
            if t.gap_um == 0.0 {
                " (gaps closed)"
            } else {
                ""
            },
            t.min_angle_deg,
            t.max_aspect_ratio,
            t.layer_cells,
            t.layer_cells_not_aligned_right
        );
    }
    for m in &r.morphed {
        println!(
            "morphed to    {:.3} um: min angle {:.3} deg, max angle {:.1} deg, max aspect {:.1}, \
             min area {:.3e} m2",
            m.gap_um, m.min_angle_deg, m.max_angle_deg, m.max_aspect_ratio, m.min_area_m2
        );
    }
    if let Some(t) = r.target_error {
        println!(
            "note          mesh.target_error = {t:e}: this is the adaptation's start mesh; every \
             solve refines it to that target (sweep --json shows the adaptation)"
        );
    }
    for f in &r.files {
        println!("wrote         {f}");
    }
}
