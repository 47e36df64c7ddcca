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

/// Picture size in pixels for the window's aspect ratio.
fn picture_size(data: &FieldData) -> (u32, u32) {
    let (rw, zw) = device_window(data);
    let aspect = (zw[1] - zw[0]) / (rw[1] - rw[0]);
    let width = 900u32;
    let height = ((width as f64 - 120.0) * aspect + 120.0).clamp(300.0, 2000.0) as u32;
    (width, height)
}

fn draw_field<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    data: &FieldData,
    flux_lines: usize,
) -> Result<(), ReportError> {
    if !register_font() {
        return Err(plot_err("the bundled font could not be loaded"));
    }
    let (rw, zw) = device_window(data);
    root.fill(&WHITE).map_err(plot_err)?;
    let bmax = data
        .cell_b_t
        .iter()
        .map(|b| (b[0] * b[0] + b[1] * b[1]).sqrt())
        .filter(|b| b.is_finite())
        .fold(0.0f64, f64::max)
        .max(f64::MIN_POSITIVE);
    let title = format!(
        "|B| (colour, 0 to {:.2} T) and flux lines; gap {:.1} um, I = {:.3} A",
        bmax,
        data.gap_m * 1e6,
        data.current_a
    );
    let mut chart = ChartBuilder::on(&root)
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
        let b = data.cell_b_t[c];
        let col = viridis((b[0] * b[0] + b[1] * b[1]).sqrt() / bmax);
        Some(Polygon::new(
            p.iter()
                .map(|q| (q[0] * 1e3, q[1] * 1e3))
                .collect::<Vec<_>>(),
            col.filled(),
        ))
    });
    chart.draw_series(tris).map_err(plot_err)?;
    let (lo, hi) = data
        .flux_wb
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    if hi > lo {
        for k in 1..=flux_lines {
            let level = lo + (hi - lo) * k as f64 / (flux_lines + 1) as f64;
            let segs = iso_segments(data, &data.flux_wb, level);
            chart
                .draw_series(segs.into_iter().filter(|s| inside(s[0])).map(|s| {
                    PathElement::new(
                        vec![
                            (s[0][0] * 1e3, s[0][1] * 1e3),
                            (s[1][0] * 1e3, s[1][1] * 1e3),
                        ],
                        WHITE.stroke_width(1),
                    )
                }))
                .map_err(plot_err)?;
        }
    }
    root.present().map_err(plot_err)?;
    Ok(())
}

/// Draws the field picture (SVG text).
pub fn field_svg(data: &FieldData, flux_lines: usize) -> Result<String, ReportError> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, picture_size(data)).into_drawing_area();
        draw_field(root, data, flux_lines)?;
    }
    Ok(svg)
}

/// Draws the field picture as PNG bytes.
pub fn field_png(data: &FieldData, flux_lines: usize) -> Result<Vec<u8>, ReportError> {
    let (w, h) = picture_size(data);
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        draw_field(root, data, flux_lines)?;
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
    let gaps_um: Vec<f64> = sw.gaps_m.iter().map(|g| g * 1e6).collect();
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
        for ic in 0..nc {
            let ys = (0..ng).map(|ig| f(sw.at(ig, ic))).collect();
            p = p.with_series(Series::new(
                format!("I = {:.3} A", sw.currents_a[ic]),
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
                &|r| r.k_permeance,
                "Permeance coefficient K(z) = 2 mu0 F / (N I)^2",
                "K (m)",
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
