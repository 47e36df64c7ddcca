//! Field pictures and VTK export of a magnetostatic solve, drawn from [`FieldData`] only:
//! |B| as filled triangles (colour) with flux lines as iso-lines of 2 pi r A_phi (marching
//! triangles on the vertex values), and a legacy-ASCII VTK unstructured grid with A_phi, the flux
//! function, B and the region index.

use std::fmt::Write as _;
use std::path::Path;

use plotters::prelude::*;

use super::{write_atomic, ReportError};
use crate::fem::api::FieldData;

/// A perceptually ordered colour scale (viridis, 5 anchors, linear between them); t in [0, 1].
fn viridis(t: f64) -> RGBColor {
    const C: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * 4.0;
    let i = (x.floor() as usize).min(3);
    let f = x - i as f64;
    let lerp = |a: f64, b: f64| (a + (b - a) * f).round() as u8;
    RGBColor(
        lerp(C[i].0, C[i + 1].0),
        lerp(C[i].1, C[i + 1].1),
        lerp(C[i].2, C[i + 1].2),
    )
}

/// Segments of the iso-line `level` of the vertex function `f` (marching triangles).
pub fn iso_segments(data: &FieldData, f: &[f64], level: f64) -> Vec<[[f64; 2]; 2]> {
    let mut out = Vec::new();
    for t in &data.triangles {
        let mut pts = Vec::with_capacity(2);
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let (fa, fb) = (f[a] - level, f[b] - level);
            if (fa < 0.0) != (fb < 0.0) {
                let s = fa / (fa - fb);
                let (pa, pb) = (data.points[a], data.points[b]);
                pts.push([pa[0] + s * (pb[0] - pa[0]), pa[1] + s * (pb[1] - pa[1])]);
            }
        }
        if pts.len() == 2 {
            out.push([pts[0], pts[1]]);
        }
    }
    out
}

/// The drawing window: the bounding box of the non-air cells with a 15 % margin, m.
pub fn device_window(data: &FieldData) -> ([f64; 2], [f64; 2]) {
    let air = data.region_names.iter().position(|n| n == "air");
    let (mut r1, mut z0, mut z1) = (0.0f64, f64::INFINITY, f64::NEG_INFINITY);
    for (c, t) in data.triangles.iter().enumerate() {
        if Some(data.cell_region[c]) == air {
            continue;
        }
        for &v in t {
            r1 = r1.max(data.points[v][0]);
            z0 = z0.min(data.points[v][1]);
            z1 = z1.max(data.points[v][1]);
        }
    }
    if !z0.is_finite() || r1 <= 0.0 {
        return ([0.0, 1.0], [0.0, 1.0]);
    }
    let m = 0.15 * r1.max(z1 - z0);
    ([0.0, r1 + m], [z0 - m, z1 + m])
}

/// Registers the crate's bundled DejaVu Sans (the same file `plot.rs` uses) for text; call it
/// before drawing SVG plots too (plotters needs the font for text metrics).
pub fn register_font() -> bool {
    static OK: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *OK.get_or_init(|| {
        plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            include_bytes!("../../assets/DejaVuSans.ttf"),
        )
        .is_ok()
    })
}

fn plot_err(e: impl ToString) -> ReportError {
    ReportError::Plot {
        what: "field picture".into(),
        problem: e.to_string(),
    }
}

/// Width of the colour-bar strip at the right of the field picture, px.
const COLOUR_BAR_PX: u32 = 110;

/// Picture size in pixels for the window's aspect ratio (the map plus the colour bar).
fn picture_size(data: &FieldData) -> (u32, u32) {
    let (rw, zw) = device_window(data);
    let aspect = (zw[1] - zw[0]) / (rw[1] - rw[0]);
    let width = 900u32;
    let height = ((width as f64 - 120.0) * aspect + 120.0).clamp(300.0, 2000.0) as u32;
    (width + COLOUR_BAR_PX, height)
}

/// The colour scale's top: the peak |B| over the quadrature points of all cells, the same
/// quantity and samples as the saturation table (`SolveReport::b_max_t`).
pub fn b_scale_t(data: &FieldData) -> f64 {
    data.cell_b_peak_t
        .iter()
        .copied()
        .filter(|b| b.is_finite())
        .fold(0.0f64, f64::max)
}

/// Edges between cells of different regions (region outlines), as vertex pairs.
pub fn region_edges(data: &FieldData) -> Vec<[usize; 2]> {
    let mut seen: std::collections::HashMap<(usize, usize), usize> = Default::default();
    let mut out = Vec::new();
    for (c, t) in data.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let key = (a.min(b), a.max(b));
            match seen.remove(&key) {
                Some(other) => {
                    if data.cell_region[other] != data.cell_region[c] {
                        out.push([a, b]);
                    }
                }
                None => {
                    seen.insert(key, c);
                }
            }
        }
    }
    out
}

/// Flux levels: `n` evenly spaced contours strictly inside the range of the flux function.
fn flux_levels(values: &[f64], n: usize) -> Vec<f64> {
    let (lo, hi) = values
        .iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
        return vec![];
    }
    (1..=n)
        .map(|k| lo + (hi - lo) * k as f64 / (n + 1) as f64)
        .collect()
}

/// Segments of the iso-line `level` of `f` on the triangles `tris` of `points`.
fn iso_on(points: &[[f64; 2]], tris: &[[usize; 3]], f: &[f64], level: f64) -> Vec<[[f64; 2]; 2]> {
    let mut out = Vec::new();
    for t in tris {
        let mut pts = Vec::with_capacity(2);
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let (fa, fb) = (f[a] - level, f[b] - level);
            if (fa < 0.0) != (fb < 0.0) {
                let s = fa / (fa - fb);
                let (pa, pb) = (points[a], points[b]);
                pts.push([pa[0] + s * (pb[0] - pa[0]), pa[1] + s * (pb[1] - pa[1])]);
            }
        }
        if pts.len() == 2 {
            out.push([pts[0], pts[1]]);
        }
    }
    out
}

/// What colours the cells of a field picture: one value per triangle of the [`FieldData`],
/// scaled from 0 to `top` (the picture of |B| uses the cells' peak |B|).
pub struct CellColouring<'a> {
    /// One value per triangle, in the unit of `bar`.
    pub values: &'a [f64],
    /// The value drawn with the top colour of the scale (larger values are clipped to it).
    pub top: f64,
    /// Title of the picture.
    pub title: String,
    /// Caption of the colour bar (with its unit).
    pub bar: String,
}

fn b_colouring(data: &FieldData) -> CellColouring<'_> {
    CellColouring {
        values: &data.cell_b_peak_t,
        top: b_scale_t(data),
        title: format!(
            "|B| (colour) and flux lines (2 pi r A_phi); gap {:.1} um, I = {:.3} A",
            data.gap_m * 1e6,
            data.current_a
        ),
        bar: "|B| (T)".into(),
    }
}

fn draw_field<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    data: &FieldData,
    flux_lines: usize,
    colouring: &CellColouring,
) -> Result<(), ReportError> {
    if !register_font() {
        return Err(plot_err("the bundled font could not be loaded"));
    }
    let (rw, zw) = device_window(data);
    root.fill(&WHITE).map_err(plot_err)?;
    let bmax = colouring.top.max(f64::MIN_POSITIVE);
    let (w, _) = root.dim_in_pixel();
    let (map_area, bar_area) = root.split_horizontally(w.saturating_sub(COLOUR_BAR_PX));
    let title = colouring.title.clone();
    let mut chart = ChartBuilder::on(&map_area)
        .caption(title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(rw[0] * 1e3..rw[1] * 1e3, zw[0] * 1e3..zw[1] * 1e3)
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .x_desc("r (mm)")
        .y_desc("z (mm)")
        .disable_mesh()
        .draw()
        .map_err(plot_err)?;
    let inside = |p: [f64; 2]| p[0] <= rw[1] && p[1] >= zw[0] && p[1] <= zw[1];
    let tris = data.triangles.iter().enumerate().filter_map(|(c, t)| {
        let p = t.map(|v| data.points[v]);
        if !p.iter().any(|&q| inside(q)) {
            return None;
        }
        let col = viridis(colouring.values.get(c).copied().unwrap_or(0.0) / bmax);
        Some(Polygon::new(
            p.iter()
                .map(|q| (q[0] * 1e3, q[1] * 1e3))
                .collect::<Vec<_>>(),
            col.filled(),
        ))
    });
    chart.draw_series(tris).map_err(plot_err)?;
    // Smooth flux lines: contours of the flux function on each cell refined into 9 (its own
    // P2 interpolation inside), drawn dark so they show over the bright (saturated) colours.
    let in_window: Vec<usize> = (0..data.triangles.len())
        .filter(|&c| data.triangles[c].iter().any(|&v| inside(data.points[v])))
        .collect();
    let sub = crate::fem::probe::refined_flux_cells(&data.mesh, &data.a_nodes, 3, &in_window);
    let line_style = RGBColor(20, 20, 20).stroke_width(1);
    for level in flux_levels(&data.flux_wb, flux_lines) {
        let segs = iso_on(&sub.0, &sub.1, &sub.2, level);
        chart
            .draw_series(segs.into_iter().map(|s| {
                PathElement::new(
                    vec![
                        (s[0][0] * 1e3, s[0][1] * 1e3),
                        (s[1][0] * 1e3, s[1][1] * 1e3),
                    ],
                    line_style,
                )
            }))
            .map_err(plot_err)?;
    }
    // Region outlines.
    let outline = WHITE.stroke_width(2);
    chart
        .draw_series(
            region_edges(data)
                .into_iter()
                .filter(|e| inside(data.points[e[0]]) || inside(data.points[e[1]]))
                .map(|e| {
                    let (a, b) = (data.points[e[0]], data.points[e[1]]);
                    PathElement::new(
                        vec![(a[0] * 1e3, a[1] * 1e3), (b[0] * 1e3, b[1] * 1e3)],
                        outline,
                    )
                }),
        )
        .map_err(plot_err)?;
    // Colour bar in T.
    let mut bar = ChartBuilder::on(&bar_area)
        .margin_top(40)
        .margin_bottom(50)
        .margin_right(30)
        .y_label_area_size(50)
        .caption(colouring.bar.as_str(), ("sans-serif", 16))
        .build_cartesian_2d(0.0..1.0, 0.0..bmax)
        .map_err(plot_err)?;
    bar.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(8)
        .label_style(("sans-serif", 14))
        .y_label_formatter(&|v| format!("{v:.2}"))
        .draw()
        .map_err(plot_err)?;
    let steps = 100;
    bar.draw_series((0..steps).map(|k| {
        let (y0, y1) = (
            bmax * k as f64 / steps as f64,
            bmax * (k + 1) as f64 / steps as f64,
        );
        Rectangle::new(
            [(0.0, y0), (1.0, y1)],
            viridis((k as f64 + 0.5) / steps as f64).filled(),
        )
    }))
    .map_err(plot_err)?;
    root.present().map_err(plot_err)?;
    Ok(())
}

/// Draws the field picture (SVG text).
pub fn field_svg(data: &FieldData, flux_lines: usize) -> Result<String, ReportError> {
    cell_map_svg(data, flux_lines, &b_colouring(data))
}

/// Draws the field picture as PNG bytes.
pub fn field_png(data: &FieldData, flux_lines: usize) -> Result<Vec<u8>, ReportError> {
    cell_map_png(data, flux_lines, &b_colouring(data))
}

/// The field picture with the cells coloured by `colouring` (SVG text).
pub fn cell_map_svg(
    data: &FieldData,
    flux_lines: usize,
    colouring: &CellColouring,
) -> Result<String, ReportError> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, picture_size(data)).into_drawing_area();
        draw_field(root, data, flux_lines, colouring)?;
    }
    Ok(svg)
}

/// The field picture with the cells coloured by `colouring` (PNG bytes).
pub fn cell_map_png(
    data: &FieldData,
    flux_lines: usize,
    colouring: &CellColouring,
) -> Result<Vec<u8>, ReportError> {
    let (w, h) = picture_size(data);
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        draw_field(root, data, flux_lines, colouring)?;
    }
    super::png::encode_rgb(&buf, w, h).map_err(plot_err)
}

/// Writes the field picture as PNG.
pub fn write_field_png(data: &FieldData, path: &Path) -> Result<(), ReportError> {
    write_atomic(path, &field_png(data, 24)?)
}

/// Writes the field picture as SVG.
pub fn write_field_svg(data: &FieldData, path: &Path) -> Result<(), ReportError> {
    let svg = field_svg(data, 24)?;
    write_atomic(path, svg.as_bytes())
}

/// The fields as a legacy ASCII VTK unstructured grid (coordinates in m, (r, z, 0)).
pub fn vtk_text(data: &FieldData) -> String {
    let mut s = String::new();
    let n = data.points.len();
    let nc = data.triangles.len();
    let _ = writeln!(s, "# vtk DataFile Version 3.0");
    let _ = writeln!(
        s,
        "stiffact magnetostatic field, gap {:e} m, current {:e} A",
        data.gap_m, data.current_a
    );
    let _ = writeln!(s, "ASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS {n} double");
    for p in &data.points {
        let _ = writeln!(s, "{:e} {:e} 0", p[0], p[1]);
    }
    let _ = writeln!(s, "CELLS {nc} {}", nc * 4);
    for t in &data.triangles {
        let _ = writeln!(s, "3 {} {} {}", t[0], t[1], t[2]);
    }
    let _ = writeln!(s, "CELL_TYPES {nc}");
    for _ in 0..nc {
        let _ = writeln!(s, "5");
    }
    let _ = writeln!(
        s,
        "POINT_DATA {n}\nSCALARS a_phi_wb_per_m double 1\nLOOKUP_TABLE default"
    );
    for a in &data.a_phi {
        let _ = writeln!(s, "{a:e}");
    }
    let _ = writeln!(s, "SCALARS flux_wb double 1\nLOOKUP_TABLE default");
    for a in &data.flux_wb {
        let _ = writeln!(s, "{a:e}");
    }
    let _ = writeln!(s, "CELL_DATA {nc}\nVECTORS b_t double");
    for b in &data.cell_b_t {
        let _ = writeln!(s, "{:e} {:e} 0", b[0], b[1]);
    }
    let _ = writeln!(s, "SCALARS b_abs_t double 1\nLOOKUP_TABLE default");
    for b in &data.cell_b_t {
        let _ = writeln!(s, "{:e}", (b[0] * b[0] + b[1] * b[1]).sqrt());
    }
    let _ = writeln!(s, "SCALARS region int 1\nLOOKUP_TABLE default");
    for r in &data.cell_region {
        let _ = writeln!(s, "{r}");
    }
    s
}

/// Writes the VTK file.
pub fn write_vtk(data: &FieldData, path: &Path) -> Result<(), ReportError> {
    write_atomic(path, vtk_text(data).as_bytes())
}

/// The sweep plots, drawn from a [`SweepResult`](crate::fem::SweepResult) only: force versus
/// current per gap (the paper's Fig. 13 form), force versus gap, K(z) versus z, apparent
/// inductance versus gap and versus current. Returns (file stem, plot).
pub fn sweep_plots(sw: &crate::fem::SweepResult) -> Vec<(String, super::plot::LinePlot)> {
    use super::plot::{LinePlot, Series};
    let (ng, nc) = (sw.gaps_m.len(), sw.currents_a.len());
    let gaps_um: Vec<f64> = sw
        .gaps_m
        .iter()
        .map(|g| super::format::clean(g * 1e6))
        .collect();
    let per_gap = |f: &dyn Fn(&crate::fem::SolveReport) -> f64, title: &str, y: &str| {
        let mut p = LinePlot::new(title, "Current (A)", y);
        for (ig, g) in gaps_um.iter().enumerate() {
            let ys = (0..nc).map(|ic| f(sw.at(ig, ic))).collect();
            p = p.with_series(Series::new(
                format!("gap {g:.1} um"),
                sw.currents_a.clone(),
                ys,
            ));
        }
        p
    };
    let per_current = |f: &dyn Fn(&crate::fem::SolveReport) -> f64, title: &str, y: &str| {
        let mut p = LinePlot::new(title, "Gap (um)", y);
        // a quantity undefined at a current (K at I = 0) has no curve there
        for ic in (0..nc).filter(|&ic| (0..ng).any(|ig| f(sw.at(ig, ic)).is_finite())) {
            let ys = (0..ng).map(|ig| f(sw.at(ig, ic))).collect();
            p = p.with_series(Series::new(
                format!("I = {} A", super::format::readable(sw.currents_a[ic])),
                gaps_um.clone(),
                ys,
            ));
        }
        p
    };
    vec![
        (
            "force_vs_current".into(),
            per_gap(&|r| r.force_n, "Magnetic force versus current", "Force (N)"),
        ),
        (
            "force_vs_gap".into(),
            per_current(&|r| r.force_n, "Magnetic force versus gap", "Force (N)"),
        ),
        (
            "k_vs_gap".into(),
            per_current(
                &|r| r.k_permeance.unwrap_or(f64::NAN),
                "Permeance coefficient K(z) = 2 mu0 F / (N I)^2",
                "K ((H/m)^2 = N^2/A^4)",
            ),
        ),
        (
            "inductance_vs_gap".into(),
            per_current(
                &|r| r.inductance_h,
                "Apparent inductance lambda / I versus gap",
                "Inductance (H)",
            ),
        ),
        (
            "inductance_vs_current".into(),
            per_gap(
                &|r| r.inductance_h,
                "Apparent inductance lambda / I versus current",
                "Inductance (H)",
            ),
        ),
    ]
}

/// The sweep as a table: one row per (gap, current) point, gaps in um.
pub fn sweep_table(sw: &crate::fem::SweepResult) -> super::data::Table {
    use super::data::{col, Table};
    let mut t = Table::new(
        "magnetostatic gap x current sweep (full revolution): one row per gap and current",
        vec![
            col("gap_um", "um", "gap between plate and stator"),
            col("current_a", "A", "coil current"),
            col(
                "force_n",
                "N",
                "axial force on the plate (virtual work; the value used)",
            ),
            col(
                "force_stress_tensor_n",
                "N",
                "the same force by the weighted Maxwell stress tensor",
            ),
            col(
                "force_virtual_work_n",
                "N",
                "the virtual-work force (= force_n)",
            ),
            col(
                "force_disagreement_ratio",
                "1",
                "|virtual work - stress tensor| / |virtual work| (empty at zero force)",
            ),
            col("flux_linkage_wb", "Wb", "coil flux linkage"),
            col(
                "inductance_h",
                "H",
                "apparent inductance flux linkage / current",
            ),
            col(
                "incremental_inductance_h",
                "H",
                "d(flux linkage)/d(current)",
            ),
            col("energy_j", "J", "magnetic energy"),
            col("coenergy_j", "J", "magnetic co-energy"),
            col(
                "k_permeance_h2_per_m2",
                "(H/m)^2",
                "K(z) = 2 mu0 F / (N I)^2 (paper Eq. 10), (H/m)^2 = N^2/A^4 (empty at zero current)",
            ),
            col(
                "b_max_t",
                "T",
                "peak |B| over the quadrature points of all regions",
            ),
            col(
                "newton_iterations",
                "",
                "Newton steps of the solve (integer)",
            ),
        ],
    );
    for p in &sw.points {
        t.row(vec![
            super::format::clean(p.gap_m * 1e6).into(),
            p.current_a.into(),
            p.force_n.into(),
            p.force_stress_tensor_n.into(),
            p.force_virtual_work_n.into(),
            p.force_disagreement.into(),
            p.flux_linkage_wb.into(),
            p.inductance_h.into(),
            p.incremental_inductance_h.into(),
            p.energy_j.into(),
            p.coenergy_j.into(),
            p.k_permeance.into(),
            p.b_max_t.into(),
            p.newton_iterations.into(),
        ]);
    }
    t
}

/// The solved mesh as Gmsh MSH 4.1 with the field: `$NodeData` "A_phi (Wb/m)" and
/// "flux 2 pi r A_phi (Wb)" at every node, `$ElementData` "B (T)" (B_r, B_z, 0 at the cell
/// centroid) and "|B| peak (T)" (over the cell's quadrature points) on every triangle.
/// Coordinates in m; open with `gmsh field.msh` (Tools > Visibility, Views).
pub fn msh_text(data: &FieldData) -> String {
    let mesh = &data.mesh;
    let mut s = crate::mesh::export::to_gmsh(mesh);
    let n = mesh.points.len();
    let header = |s: &mut String, kind: &str, name: &str, comps: usize, count: usize| {
        let _ = writeln!(s, "${kind}\n1\n\"{name}\"\n1\n0\n3\n0\n{comps}\n{count}");
    };
    if data.a_nodes.len() == n {
        header(&mut s, "NodeData", "A_phi (Wb/m)", 1, n);
        for (k, a) in data.a_nodes.iter().enumerate() {
            let _ = writeln!(s, "{} {a:e}", k + 1);
        }
        let _ = writeln!(s, "$EndNodeData");
        header(&mut s, "NodeData", "flux 2 pi r A_phi (Wb)", 1, n);
        for (k, (a, p)) in data.a_nodes.iter().zip(&mesh.points).enumerate() {
            let _ = writeln!(s, "{} {:e}", k + 1, 2.0 * std::f64::consts::PI * p[0] * a);
        }
        let _ = writeln!(s, "$EndNodeData");
    }
    // Element tags as to_gmsh numbers them: boundary edges first, then triangles by region.
    let nb = mesh.boundary.len();
    let nreg = mesh.region_names.len();
    let mut tags = Vec::with_capacity(mesh.triangles.len());
    let mut tag = nb + 1;
    for k in 0..nreg {
        for c in (0..mesh.triangles.len()).filter(|&c| mesh.cell_region[c] == k) {
            tags.push((tag, c));
            tag += 1;
        }
    }
    let nc = tags.len();
    header(&mut s, "ElementData", "B (T)", 3, nc);
    for &(t, c) in &tags {
        let b = data.cell_b_t[c];
        let _ = writeln!(s, "{t} {:e} {:e} 0", b[0], b[1]);
    }
    let _ = writeln!(s, "$EndElementData");
    header(&mut s, "ElementData", "|B| peak (T)", 1, nc);
    for &(t, c) in &tags {
        let _ = writeln!(s, "{t} {:e}", data.cell_b_peak_t[c]);
    }
    let _ = writeln!(s, "$EndElementData");
    s
}

/// B along a line probe as a table: distance along the line in mm, position, B_r, B_z, |B|.
pub fn line_table(p: &crate::fem::probe::LineProbe, gap_m: f64) -> super::data::Table {
    use super::data::{col, Table};
    let mut t = Table::new(
        &format!(
            "B along the line '{}' at gap {} um: one row per sample",
            p.name,
            super::format::um(gap_m)
        ),
        vec![
            col("s_mm", "mm", "distance from the line's start"),
            col("r_mm", "mm", "radius"),
            col("z_mm", "mm", "height"),
            col("b_r_t", "T", "radial flux density (empty outside the mesh)"),
            col("b_z_t", "T", "axial flux density"),
            col("b_abs_t", "T", "|B|"),
            col("region", "", "region at the sample"),
        ],
    );
    for x in &p.samples {
        t.row(vec![
            (x.s_m * 1e3).into(),
            (x.r_m * 1e3).into(),
            (x.z_m * 1e3).into(),
            x.b_r_t.into(),
            x.b_z_t.into(),
            x.b_r_t.hypot(x.b_z_t).into(),
            x.region.as_str().into(),
        ]);
    }
    t
}

/// Plot of |B|, B_z and B_r along the line probes of the field pictures (one panel per line,
/// the gaps as series).
pub fn line_plot(name: &str, fields: &[&FieldData]) -> Option<super::plot::LinePlot> {
    use super::plot::{LinePlot, Series};
    let mut plot = LinePlot::new(
        format!("B along the line '{name}'"),
        "Distance along the line (mm)",
        "Flux density (T)",
    );
    for f in fields {
        if let Some(p) = f.lines.iter().find(|l| l.name == name) {
            let s: Vec<f64> = p.samples.iter().map(|x| x.s_m * 1e3).collect();
            let gap = format!("gap {:.1} um", f.gap_m * 1e6);
            plot = plot
                .with_series(Series::new(
                    format!("|B|, {gap}"),
                    s.clone(),
                    p.samples.iter().map(|x| x.b_r_t.hypot(x.b_z_t)).collect(),
                ))
                .with_series(Series::new(
                    format!("B_z, {gap}"),
                    s.clone(),
                    p.samples.iter().map(|x| x.b_z_t).collect(),
                ))
                .with_series(Series::new(
                    format!("B_r, {gap}"),
                    s,
                    p.samples.iter().map(|x| x.b_r_t).collect(),
                ));
        }
    }
    (!plot.series.is_empty()).then_some(plot)
}
