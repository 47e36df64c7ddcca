//! Field pictures and exports of a magnetostatic solve, drawn from [`FieldData`] only: the |B|
//! picture (drawn by [`super::field_picture`]: per-pixel colour from the P2 field, a zoom on the gap,
//! region names), iso-lines of 2 pi r A_phi (marching triangles), VTK and Gmsh files, the sweep
//! plots and tables, and B along line probes.

use std::fmt::Write as _;
use std::path::Path;

use plotters::prelude::*;

use super::{write_atomic, ReportError};
use crate::fem::problem::FieldData;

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

/// Segments of the iso-line `level` of `f` on the triangles `tris` of `points`.
pub fn iso_on_cells(
    points: &[[f64; 2]],
    tris: &[[usize; 3]],
    f: &[f64],
    level: f64,
) -> Vec<[[f64; 2]; 2]> {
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
        .map(|g| crate::format::clean(g * 1e6))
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
                format!("I = {} A", crate::format::readable(sw.currents_a[ic])),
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
            crate::format::clean(p.gap_m * 1e6).into(),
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

/// B along a line probe as a table: distance along the line in mm, position, B_r, B_z, |B|.
pub fn line_table(p: &crate::fem::probe::LineProbe, gap_m: f64) -> super::data::Table {
    use super::data::{col, Table};
    let mut t = Table::new(
        &format!(
            "B along the line '{}' at gap {} um: one row per sample",
            p.name,
            crate::format::um(gap_m)
        ),
        vec![
            col("s_mm", "mm", "distance from the line's start"),
            col("r_mm", "mm", "radius"),
            col("z_mm", "mm", "height"),
            col("b_r_t", "T", "radial flux density (empty outside the mesh)"),
            col("b_z_t", "T", "axial flux density"),
            col("b_abs_t", "T", "|B|"),
            col(
                "b_t_t",
                "T",
                "tangential B = B . t, t the unit vector from the line's start to its end",
            ),
            col(
                "b_n_t",
                "T",
                "normal B = B . n, n = t turned +90 deg (for a line outward along r: B_z)",
            ),
            col("region", "", "region at the sample"),
        ],
    );
    let (tv, nv) = line_frame(p);
    for x in &p.samples {
        let b = [x.b_r_t, x.b_z_t];
        t.row(vec![
            crate::format::clean(x.s_m * 1e3).into(),
            crate::format::clean(x.r_m * 1e3).into(),
            crate::format::clean(x.z_m * 1e3).into(),
            x.b_r_t.into(),
            x.b_z_t.into(),
            x.b_r_t.hypot(x.b_z_t).into(),
            (b[0] * tv[0] + b[1] * tv[1]).into(),
            (b[0] * nv[0] + b[1] * nv[1]).into(),
            x.region.as_str().into(),
        ]);
    }
    t
}

/// The unit tangent t (start to end) of a line probe and its normal n = t turned +90 deg.
pub fn line_frame(p: &crate::fem::probe::LineProbe) -> ([f64; 2], [f64; 2]) {
    let d = [p.to_m[0] - p.from_m[0], p.to_m[1] - p.from_m[1]];
    let len = d[0].hypot(d[1]);
    let t = if len > 0.0 {
        [d[0] / len, d[1] / len]
    } else {
        [1.0, 0.0]
    };
    (t, [-t[1], t[0]])
}

/// Plot of |B|, B_z and B_r along the line probes of the field pictures (one panel per line,
/// the gaps as series); for a line that is neither radial nor axial also its normal and
/// tangential components B_n and B_t ([`line_frame`]).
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
            let gap = format!("gap {} um", crate::format::um(f.gap_m));
            let (tv, nv) = line_frame(p);
            let along = |v: [f64; 2]| -> Vec<f64> {
                p.samples
                    .iter()
                    .map(|x| x.b_r_t * v[0] + x.b_z_t * v[1])
                    .collect()
            };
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
                    s.clone(),
                    p.samples.iter().map(|x| x.b_r_t).collect(),
                ));
            // a slanted line: its normal and tangential components too (for a line along r
            // or z they are B_z and B_r already drawn)
            let axis_aligned = tv[0] == 0.0 || tv[1] == 0.0;
            if !axis_aligned {
                plot = plot
                    .with_series(Series::new(format!("B_n, {gap}"), s.clone(), along(nv)))
                    .with_series(Series::new(format!("B_t, {gap}"), s, along(tv)));
            }
        }
    }
    (!plot.series.is_empty()).then_some(plot)
}
