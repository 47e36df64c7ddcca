//! The design report's eddy-current transient section (validation/transient.md section 5), drawn from the
//! evaluation's [`DesignTransient`] only: current, force and gap against time with and without
//! eddy currents, the operating times beside the static-map value, the measured explanation,
//! the eddy loss per region, and the eddy-current density at the time of peak eddy loss
//! (picture via [`super::field_picture`], the field picture's drawing, and VTK).
//! [`snapshot_picture`] and [`snapshot_vtk`] also serve `stiffact transient --snapshots-ms`.

use super::data::{col, Table};
use super::field::vtk_text;
use super::html::{kv, table, Block};
use super::plot::{Figure, LinePlot, Series};
use super::section::{Plot, SectionOutput};
use super::ReportError;
use crate::design::transient::DesignTransient;
use crate::fem::transient::CurrentSnapshot;
use crate::fem::FieldData;
use crate::format::readable;
use std::fmt::Write as _;

/// The field data (mesh, flux lines) of a snapshot.
pub fn snapshot_field(snap: &CurrentSnapshot) -> FieldData {
    crate::fem::field_data_of(&snap.mesh, &snap.a_nodes, snap.current_a)
}

/// Signed J_phi (A/mm^2) at the corners of every cell of a snapshot: at each vertex the
/// area-weighted mean of the cell means of the cells of the same region around it (J is
/// discontinuous across regions of different conductivity), interpolated linearly in the
/// picture. The transient keeps cell means of J only.
pub fn j_corners_a_per_mm2(snap: &CurrentSnapshot) -> Vec<[f64; 3]> {
    let m = &snap.mesh;
    let nv = m.vertex_count();
    let area = |c: usize| {
        let p = m.triangles[c].map(|v| m.points[v]);
        0.5 * ((p[1][0] - p[0][0]) * (p[2][1] - p[0][1])
            - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]))
            .abs()
    };
    let mut sums: std::collections::HashMap<(usize, usize), (f64, f64)> = Default::default();
    for (c, t) in m.triangles.iter().enumerate() {
        let (a, j) = (
            area(c),
            snap.cell_j_a_per_m2.get(c).copied().unwrap_or(0.0) * 1e-6,
        );
        for &v in t.iter().filter(|&&v| v < nv) {
            let e = sums.entry((v, m.cell_region[c])).or_insert((0.0, 0.0));
            e.0 += a * j;
            e.1 += a;
        }
    }
    m.triangles
        .iter()
        .enumerate()
        .map(|(c, t)| {
            t.map(|v| {
                sums.get(&(v, m.cell_region[c]))
                    .map_or(0.0, |(s, a)| if *a > 0.0 { s / a } else { 0.0 })
            })
        })
        .collect()
}

/// The largest |J_phi| (A/mm^2) over the cell means of the snapshots: the shared scale of a
/// run's pictures.
pub fn j_scale_a_per_mm2(snaps: &[&CurrentSnapshot]) -> f64 {
    snaps
        .iter()
        .flat_map(|s| s.cell_j_a_per_m2.iter())
        .filter(|j| j.is_finite())
        .fold(0.0f64, |a, j| a.max((j * 1e-6).abs()))
}

/// The eddy-current density picture of a snapshot (SVG text, PNG bytes): signed J_phi on a
/// diverging scale of +-`max_abs_a_per_mm2` (one scale for every snapshot of a run), the flux
/// lines of the same instant on top, a zoom on the gap.
pub fn snapshot_picture(
    snap: &CurrentSnapshot,
    max_abs_a_per_mm2: f64,
) -> Result<(String, Vec<u8>), ReportError> {
    let data = snapshot_field(snap);
    let corners = j_corners_a_per_mm2(snap);
    let pic = super::field_picture::render(&super::field_picture::Picture {
        data: &data,
        values: super::field_picture::Values::Corners(&corners),
        scale: Some(super::field_picture::Scale::Diverging {
            max_abs: if max_abs_a_per_mm2 > 0.0 {
                max_abs_a_per_mm2
            } else {
                1.0
            },
        }),
        title: format!(
            "eddy-current density J_phi (colour, signed) and flux lines; t = {} ms, gap {} um, i = {} A",
            readable(snap.t_s * 1e3),
            crate::format::um(snap.gap_m),
            readable(snap.current_a)
        ),
        bar: "J_phi (A/mm2)".into(),
        // the eddy currents crowd the flux at the surfaces: fewer lines stay readable
        flux_lines: 12,
    })?;
    Ok((pic.svg, pic.png))
}

/// The snapshot as VTK XML ([`super::export::vtu_text`]): the P2 field, plus the cell data
/// `j_phi_a_per_m2` (cell mean of the eddy-current density) and `sigma_s_per_m`.
pub fn snapshot_vtu(snap: &CurrentSnapshot) -> String {
    let data = snapshot_field(snap);
    super::export::vtu_text(
        &data,
        &[
            ("j_phi_a_per_m2", &snap.cell_j_a_per_m2),
            ("sigma_s_per_m", &snap.cell_sigma_s_per_m),
        ],
    )
}

/// The snapshot as legacy VTK: the field file's grid, A_phi, flux and B, plus the cell data
/// `j_phi_a_per_m2` (cell mean of the eddy-current density) and `sigma_s_per_m`.
pub fn snapshot_vtk(snap: &CurrentSnapshot) -> String {
    let data = snapshot_field(snap);
    let mut s = vtk_text(&data);
    let _ = writeln!(s, "SCALARS j_phi_a_per_m2 double 1\nLOOKUP_TABLE default");
    for j in &snap.cell_j_a_per_m2 {
        let _ = writeln!(s, "{j:e}");
    }
    let _ = writeln!(s, "SCALARS sigma_s_per_m double 1\nLOOKUP_TABLE default");
    for x in &snap.cell_sigma_s_per_m {
        let _ = writeln!(s, "{x:e}");
    }
    s
}

fn ms(t: Option<f64>) -> String {
    t.map_or("none".into(), |t| readable(t * 1e3))
}

/// The section.
pub fn transient_section(t: &DesignTransient) -> Result<SectionOutput, ReportError> {
    let mut out = SectionOutput::new("Eddy-current transient");
    out.block(intro(t));
    out.block(operating_times(t));
    out.block(Block::Paragraph(t.explanation.clone()));
    out.table("transient.csv", &runs_table(t))?;
    out.plot(
        "transient",
        &Plot::Fig(runs_figure(t)),
        "Current, force and gap against time with and without eddy currents (the contact is where the gap stops falling).",
    )?;
    if let Some(w) = t.with_eddy.as_ref() {
        out.block(losses(t, w));
    }
    peak_snapshot(&mut out, t)?;
    Ok(out)
}

/// The paragraph on what was solved, on which mesh, at what cost.
fn intro(t: &DesignTransient) -> Block {
    Block::Paragraph(format!(
        "The {} V step of [drive] through {} ohm (coil plus series resistance) with the plate \
         moving from the rest gap, solved as a magnetodynamic transient (axisymmetric A_phi with \
         sigma dA/dt in every conducting region, the circuit solved monolithically, nonlinear \
         steel, BDF2 with adaptive steps, the plate's motion on the morphing mesh: \
         validation/transient.md). Once with eddy currents and once with every conductivity 0. \
         Mesh: {} elements at mesh scale {} ({} nodes), the coarsest that gives the operating \
         time to 0.1 % (validation/transient.md); CPU {} s for both runs.",
        readable(t.supply_voltage_v),
        readable(t.resistance_ohm),
        match t.order {
            crate::mesh::Order::Linear => "P1",
            crate::mesh::Order::Quadratic => "P2",
        },
        t.mesh_scale,
        t.nodes,
        t.cpu_s.map_or("n/a".into(), readable),
    ))
}

/// The operating times: with and without eddy currents, the static map, the delay.
fn operating_times(t: &DesignTransient) -> Block {
    let w = t.with_eddy.as_ref();
    kv(
        "Operating time (drive on to contact)",
        vec![
            (
                "eddy-current transient (ms)",
                w.map_or("- (nothing conducts)".into(), |w| {
                    ms(w.result.operating_time_s)
                }),
            ),
            (
                "error bound of the judged transient's operating time (ms; mesh and time steps)",
                t.operating_time_bound_s
                    .map_or("n/a".into(), |b| format!("{:.2e}", b * 1e3)),
            ),
            (
                "transient without eddy currents (ms)",
                ms(t.without_eddy.result.operating_time_s),
            ),
            (
                "static magnetic map, flux-linkage ODE (ms)",
                ms(t.static_map_operating_time_s),
            ),
            (
                "eddy-current delay (ms)",
                t.eddy_delay_s.map_or("n/a".into(), |d| readable(d * 1e3)),
            ),
            (
                "energy balance residual with / without eddy currents",
                format!(
                    "{} / {:.1e}",
                    w.map_or("-".into(), |w| format!("{:.1e}", w.result.energy_residual)),
                    t.without_eddy.result.energy_residual
                ),
            ),
        ],
    )
}

/// One row per accepted step of each run.
fn runs_table(t: &DesignTransient) -> Table {
    let w = t.with_eddy.as_ref();
    // Table of the runs (one row per step and run).
    let mut tab = Table::new(
        "eddy-current transient of the [drive] voltage step: one row per accepted step of each run",
        vec![
            col(
                "eddy",
                "",
                "true: with eddy currents, false: every conductivity 0",
            ),
            col("t_s", "s", "time"),
            col("current_a", "A", "coil current"),
            col("flux_linkage_wb", "Wb", "flux linkage"),
            col("force_n", "N", "magnetic force on the plate"),
            col("gap_um", "um", "gap"),
            col("eddy_loss_w", "W", "total eddy-current loss"),
        ],
    );
    for run in w.into_iter().chain(std::iter::once(&t.without_eddy)) {
        let r = &run.result;
        for k in 0..r.t_s.len() {
            tab.row(vec![
                run.eddy.into(),
                r.t_s[k].into(),
                r.current_a[k].into(),
                r.flux_linkage_wb[k].into(),
                r.force_n[k].into(),
                crate::format::clean(r.gap_um[k]).into(),
                r.eddy_loss_w[k].into(),
            ]);
        }
    }
    tab
}

/// Current, force and gap against time, both runs on each panel.
fn runs_figure(t: &DesignTransient) -> Figure {
    let w = t.with_eddy.as_ref();
    let series = |get: &dyn Fn(&crate::fem::transient::TransientResult) -> &Vec<f64>| {
        let mut v = Vec::new();
        for run in w.into_iter().chain(std::iter::once(&t.without_eddy)) {
            let r = &run.result;
            v.push(Series::new(
                if run.eddy {
                    "with eddy currents"
                } else {
                    "without eddy currents"
                },
                r.t_s.iter().map(|x| x * 1e3).collect(),
                get(r).clone(),
            ));
        }
        v
    };
    let panel = |title: &str, y: &str, s: Vec<Series>| {
        s.into_iter()
            .fold(LinePlot::new(title, "Time (ms)", y), |p, s| {
                p.with_series(s)
            })
    };
    Figure::stacked(
        "Voltage step with and without eddy currents",
        vec![
            panel("Coil current", "Current (A)", series(&|r| &r.current_a)),
            panel(
                "Magnetic force on the plate",
                "Force (N)",
                series(&|r| &r.force_n),
            ),
            panel("Gap", "Gap (um)", series(&|r| &r.gap_um)),
        ],
    )
}

/// Eddy-current energy and peak power per region of the eddy run.
fn losses(t: &DesignTransient, w: &crate::design::transient::DesignRun) -> Block {
    let rows = w
        .result
        .eddy_loss_by_region
        .iter()
        .filter(|l| l.energy_j > 0.0)
        .map(|l| {
            let peak = l.loss_w.iter().copied().fold(0.0, f64::max);
            vec![
                l.region.clone(),
                readable(l.energy_j * 1e6),
                readable(peak * 1e3),
            ]
        })
        .collect();
    table(
        &format!(
            "Eddy-current loss per region over the run (0 to {} ms)",
            readable(t.t_end_s * 1e3)
        ),
        &["region", "energy (uJ)", "peak power (mW)"],
        rows,
    )
}

/// The |J| picture and VTK at the time of peak eddy loss.
fn peak_snapshot(out: &mut SectionOutput, t: &DesignTransient) -> Result<(), ReportError> {
    if let Some(snap) = &t.peak_eddy {
        let (svg, png) = snapshot_picture(snap, j_scale_a_per_mm2(&[snap]))?;
        out.plot(
            "transient_eddy_current",
            &Plot::Raster { svg, png },
            &format!(
                "Eddy-current density J_phi = -sigma dA/dt (signed: red along +phi, blue against; linear between the \
                 node averages of the cell means of each region) at the time of peak eddy loss, t = {} ms ({} W).",
                readable(snap.t_s * 1e3),
                readable(snap.eddy_loss_w)
            ),
        )?;
        out.file(
            "transient_eddy_current.vtk",
            snapshot_vtk(snap).into_bytes(),
            "eddy-current density at peak eddy loss on the vertices (legacy VTK: A_phi, B, j_phi_a_per_m2, sigma_s_per_m)",
        );
        out.file(
            "transient_eddy_current.vtu",
            snapshot_vtu(snap).into_bytes(),
            "eddy-current density at peak eddy loss for ParaView and meshio (VTK XML, quadratic triangles: point data A_phi, flux, B_r, B_z, |B|; cell data region, j_phi_a_per_m2, sigma_s_per_m)",
        );
    }
    Ok(())
}

/// The section of an evaluation (a note when the transient was not run).
pub fn section_of(
    eval: &crate::design::evaluate::Evaluation,
) -> Result<SectionOutput, ReportError> {
    match &eval.transient {
        Some(t) => transient_section(t),
        None => {
            let mut out = SectionOutput::new("Eddy-current transient");
            out.block(Block::Paragraph(match &eval.transient_error {
                Some(e) => format!(
                    "The eddy-current transient failed: {e}. The operating-time requirement is \
                     judged on the static map."
                ),
                None => "Not computed in this evaluation (studies skip it); the operating time \
                         is the static map's."
                    .into(),
            }));
            Ok(out)
        }
    }
}
