//! `stiffact mesh GEOMETRY [--gap-um G] [--out DIR] [--json] [--order linear|quadratic]
//! [--refine F] [--tolerance REL] [--start] [--currents-a I,..]`: the mesh the solves run on at
//! gap G (the adapted mesh: for a design file the mesh of its magnetic model, for a bare
//! geometry the mesh `stiffact solve` adapts at G and the currents), or with `--start` the
//! adaptation's start mesh (without adaptation, `mesh.adapt = false`, both are the file's
//! sizes); prints the quality report (a table, or JSON with `--json`) with the node counts of
//! the start and the adapted mesh, and with `--out` writes `mesh.msh` (Gmsh 4.1), `mesh.vtk`,
//! `mesh.svg`, `mesh.png` and `mesh.json` of the mesh shown.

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
    /// Element order (default: the solves' order, the file's `[design] element_order`,
    /// for the adapted mesh; linear for the start mesh and a mesh without adaptation).
    #[arg(long, value_enum)]
    pub order: Option<OrderArg>,
    /// Factor on the start mesh ([`super::MESH_SCALE_HELP`]).
    #[arg(long, default_value_t = crate::geometry::MeshScale::ONE, help = super::MESH_SCALE_HELP)]
    pub refine: crate::geometry::MeshScale,
    /// Show the adaptation's start mesh instead of the adapted one (no solves), built at
    /// --gap-um (the adaptation builds it at the smallest gap it adapts over: the counts of the
    /// gap layers' columns can differ).
    #[arg(long)]
    pub start: bool,
    /// Currents the adapted mesh is adapted at, A, comma-separated (as `stiffact solve` /
    /// `sweep` at them; default: a design file's model, or 0.15 A for a geometry without
    /// `[drive]`).
    #[arg(long, value_delimiter = ',')]
    pub currents_a: Vec<f64>,
    /// `--tolerance`.
    #[command(flatten)]
    pub accuracy: super::ToleranceArgs,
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
    /// The mesh tolerance of the run (`mesh.target_error`, its default or `--tolerance`);
    /// `None`: `mesh.adapt = false`, the file's sizes are the mesh.
    pub target_error: Option<f64>,
    /// Which mesh this report is of: `adapted` (the mesh the solves run on), `start` (the
    /// adaptation's start mesh, `--start`) or `fixed` (no adaptation: the file's sizes).
    pub shown: &'static str,
    /// Nodes of the adaptation's start mesh (the order of the mesh shown).
    pub start_nodes: usize,
    /// Nodes of the adapted mesh (`None` with `--start` or without adaptation).
    pub adapted_nodes: Option<usize>,
    /// Per refinement of the adaptation: (nodes, worst relative bound of force, of flux
    /// linkage); empty unless adapted.
    pub adaptation: Vec<(usize, f64, f64)>,
}

/// The current of the adapted mesh of a geometry without `[drive]` when `--currents-a` is not
/// given, A (the paper's operating current).
pub const DEFAULT_CURRENT_A: f64 = 0.15;

/// The mesh to report: its morphable mesh, which it is, and what the adaptation did.
struct Shown {
    mm: mesh::MorphableMesh,
    shown: &'static str,
    start_nodes: usize,
    adaptation: Vec<(usize, f64, f64)>,
}

fn order_of(o: OrderArg) -> Order {
    match o {
        OrderArg::Linear => Order::Linear,
        OrderArg::Quadratic => Order::Quadratic,
    }
}

/// The start mesh (`--start`), or the file's sizes without adaptation: no solves.
fn start_mesh(args: &MeshArgs, geom: &Geometry, gap: f64) -> crate::error::Result<Shown> {
    let order = order_of(args.order.unwrap_or(OrderArg::Linear));
    let adapts = geom.mesh.target_error.is_some();
    let mut g = if adapts {
        crate::fem::adapt::start_geometry(geom)
    } else {
        geom.clone()
    };
    g.mesh = g.mesh.scaled(args.refine);
    if let Some(m) = args.method {
        g.mesh.method = m.into();
    }
    let mm = mesh::build_with(&g, &g.mesh, order, gap)?;
    Ok(Shown {
        start_nodes: mm.base.points.len(),
        shown: if adapts { "start" } else { "fixed" },
        mm,
        adaptation: Vec::new(),
    })
}

/// The adapted mesh the solves at `gap` run on ([`super::solve::problem_for`], as `solve`).
fn adapted_mesh(args: &MeshArgs, geom: &Geometry, gap: f64) -> crate::error::Result<Shown> {
    if args.method.is_some() {
        return Err(crate::Error::Argument {
            arg: "--method".into(),
            problem: "chooses the mesher of the start mesh: give it with --start (the adapted \
                      mesh is refined from the start mesh the solves use)"
                .into(),
        });
    }
    let bare = geom.doc.drive.is_none();
    let currents = match (&args.currents_a[..], bare) {
        ([], true) => vec![DEFAULT_CURRENT_A],
        (c, _) => c.to_vec(),
    };
    for &i in &currents {
        super::solve::check_current("--currents-a", i)?;
    }
    let flags = super::solve::SolverArgs {
        order: args.order.map(|o| match o {
            OrderArg::Linear => super::solve::OrderArg::Linear,
            OrderArg::Quadratic => super::solve::OrderArg::Quadratic,
        }),
        mesh_scale: args.refine,
        accuracy: args.accuracy.clone(),
        outer: super::solve::OuterArg::File,
    };
    let (_, problem) = super::solve::problem_for(&args.geometry, &flags, &[gap], &currents)?;
    let p = problem()?;
    let adaptation = p.adaptation.clone();
    Ok(Shown {
        start_nodes: adaptation.first().map_or(p.nodes(), |a| a.0),
        shown: "adapted",
        mm: p.morph,
        adaptation,
    })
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
    let geom = args
        .accuracy
        .geometry(Geometry::from_file(&args.geometry)?)?;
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
    let t0 = std::time::Instant::now();
    let shown = if args.start || geom.mesh.target_error.is_none() {
        start_mesh(&args, &geom, gap)?
    } else {
        adapted_mesh(&args, &geom, gap)?
    };
    let build_ms = t0.elapsed().as_secs_f64() * 1e3;
    let mm = &shown.mm;
    let at_gap = mm.at_gap(gap)?;
    let m = &at_gap;
    let quality = MeshQuality::of(m, mm.gap_layers);
    let mut files = Vec::new();
    // Files are named by their final place; they are written into the staging directory.
    let target = args.output.out.clone().unwrap_or_default();
    if let Some(dir) = out.as_ref().map(|o| o.path()) {
        files = write_mesh_files(dir, &target, &geom, m)?;
    }
    let morphed = morphed_quality(mm, &geom)?;
    let mut report = MeshReport {
        geometry: geom.source.clone(),
        method: mm.method,
        quality,
        build_ms,
        triangulation: mm.triangulation_shape(),
        morphed,
        files,
        target_error: geom.mesh.target_error,
        shown: shown.shown,
        start_nodes: shown.start_nodes,
        adapted_nodes: (shown.shown == "adapted").then_some(mm.base.points.len()),
        adaptation: shown.adaptation.clone(),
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

/// mesh.msh, mesh.vtk, mesh.svg and mesh.png of `m` written into `dir`; returns their names
/// in their final place `target`.
fn write_mesh_files(
    dir: &std::path::Path,
    target: &std::path::Path,
    geom: &Geometry,
    m: &mesh::Mesh,
) -> crate::error::Result<Vec<String>> {
    let mut files = Vec::new();
    let put = |name: &str, text: &str| -> crate::error::Result<String> {
        crate::report::write_atomic(&dir.join(name), text.as_bytes())?;
        Ok(target.join(name).display().to_string())
    };
    files.push(put("mesh.msh", &mesh::export::to_gmsh(m))?);
    files.push(put("mesh.vtk", &mesh::export::to_vtk(m))?);
    let spec = PictureSpec::for_geometry(geom, m);
    files.push(put("mesh.svg", &mesh_picture::render_svg(m, &spec)?)?);
    let png = dir.join("mesh.png");
    let tmp = dir.join(format!(".mesh.{}.tmp.png", std::process::id()));
    mesh_picture::render_png(m, &spec, &tmp)?;
    std::fs::rename(&tmp, &png).map_err(|source| crate::report::ReportError::Io {
        path: png.clone(),
        source,
    })?;
    files.push(target.join("mesh.png").display().to_string());
    Ok(files)
}

/// The quality of the mesh `mm` morphed to both ends of the gap range.
fn morphed_quality(
    mm: &mesh::MorphableMesh,
    geom: &Geometry,
) -> crate::error::Result<Vec<MorphedQuality>> {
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
    Ok(morphed)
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
        crate::format::spelling(&q.order),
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
    print_morph_and_adaptation(r);
    for f in &r.files {
        println!("wrote         {f}");
    }
}

/// The lines of `stiffact mesh` after the region table: the Delaunay triangulation's quality,
/// the morphed meshes' and the adaptation.
fn print_morph_and_adaptation(r: &MeshReport) {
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
    match (r.target_error, r.adapted_nodes) {
        (Some(t), Some(n)) => {
            let (k, f, l) = r.adaptation.last().copied().unwrap_or((n, 0.0, 0.0));
            println!(
                "adaptation    tolerance {t:e}: start mesh {} nodes, adapted {k} nodes after {} \
                 refinements (worst bound: force {f:.2e}, flux linkage {l:.2e}); this is the \
                 adapted mesh the solves run on (--start: the start mesh)",
                r.start_nodes,
                r.adaptation.len().saturating_sub(1)
            );
        }
        (Some(t), None) => println!(
            "adaptation    tolerance {t:e}: this is the adaptation's start mesh ({} nodes); \
             every solve refines it to that tolerance (without --start: the adapted mesh)",
            r.start_nodes
        ),
        (None, _) => println!(
            "adaptation    off (mesh.adapt = false): this is the mesh the solves run on ({} \
             nodes)",
            r.start_nodes
        ),
    }
}
