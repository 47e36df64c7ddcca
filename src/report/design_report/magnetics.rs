//! The report's magnetics section: the gap x current sweep, the B-H curves, the field pictures
//! and exports at the rest and the contact gap, the saturation tables and the line plots.

use super::{order_name, readable};
use crate::design::evaluate::Evaluation;
use crate::geometry::Geometry;
use crate::report::html::{table, Block};
use crate::report::section::{Plot, SectionOutput};
use crate::report::ReportError;

/// Magnetics: the sweep, the field pictures and the saturation table.
pub(super) fn magnetics_section(
    eval: &Evaluation,
    geom: &Geometry,
) -> Result<SectionOutput, ReportError> {
    let mut out = SectionOutput::new("Magnetics");
    let sw = &eval.magnetics;
    out.table(
        "magnetics_sweep.csv",
        &crate::report::field::sweep_table(sw),
    )?;
    out.block(Block::Paragraph(format!(
        "Nonlinear axisymmetric magnetostatic sweep: {} gaps x {} currents, {} elements, {} nodes, {:.2} s. \
         Force is the virtual-work value; the weighted stress tensor is reported beside it as an accuracy indicator. \
         K(z) = 2 mu0 F / (N I)^2 is the permeance coefficient of the paper's Eq. 10.",
        sw.gaps_m.len(),
        sw.currents_a.len(),
        order_name(sw.order),
        sw.nodes,
        sw.elapsed_s
    )));
    for (stem, plot) in crate::report::field::sweep_plots(sw) {
        let cap = plot.title.clone();
        out.plot(&format!("magnetics_{stem}"), &Plot::Line(plot), &cap)?;
    }
    if let Some(plot) = crate::report::bh_plot::bh_plot(eval, geom) {
        out.plot(
            "magnetics_bh_curves",
            &Plot::Line(plot),
            "B-H curves of the nonlinear materials (the solver's interpolation of the table), each region's \
             peak |B| over its quadrature points marked at the rest and the contact gap: how far into saturation \
             each part works.",
        )?;
    }
    let pictures = [
        (
            "rest",
            "rest gap",
            eval.field.as_ref(),
            eval.operating_point.as_ref(),
        ),
        (
            "contact",
            "contact gap (rest gap - clearance, where the contact force is taken)",
            eval.field_contact.as_ref(),
            eval.operating_point_contact.as_ref(),
        ),
    ];
    for (key, what, field, op) in pictures {
        let Some(field) = field else { continue };
        field_outputs(&mut out, key, what, field)?;
        if let Some(op) = op {
            out.block(saturation_table(what, op));
        }
    }
    line_plots(&mut out, eval)?;
    Ok(out)
}

/// The field picture at one gap (`key` "rest" or "contact", `what` its words), its VTU, VTK
/// and MSH exports and the CSV of each line of the field.
fn field_outputs(
    out: &mut SectionOutput,
    key: &str,
    what: &str,
    field: &crate::fem::FieldData,
) -> Result<(), ReportError> {
    let stem = if key == "rest" {
        "field".to_string()
    } else {
        format!("field_{key}")
    };
    let pic = crate::report::field_picture::b_picture(field, 24)?;
    out.plot(
        &stem,
        &Plot::Raster {
            svg: pic.svg,
            png: pic.png,
        },
        &format!(
            "|B| (colour at every pixel from the P2 field; one scale for both panels, its top the largest value drawn, \
             {} T; the saturation table's peak over the quadrature points is {} T), region outlines (white), region \
             names and flux lines (contours of 2 pi r A_phi) at the {what} {} um and {} A; right: the zoom on the gap \
             (red frame on the left).",
            readable(pic.max_drawn),
            readable(crate::report::field::b_scale_t(field)),
            crate::format::um(field.gap_m),
            readable(field.current_a)
        ),
    )?;
    out.file(
        &format!("{stem}.vtu"),
        crate::report::export::vtu_text(field, &[]).into_bytes(),
        &format!("the field at the {what} for ParaView and meshio (VTK XML, the solved mesh's quadratic triangles; point data A_phi, flux, B_r, B_z, |B|, B; cell data region, field data region:NAME; coordinates in m)"),
    );
    out.file(
        &format!("{stem}.vtk"),
        crate::report::field::vtk_text(field).into_bytes(),
        &format!("the field at the {what} on the vertices (legacy VTK for older readers: A_phi, flux 2 pi r A_phi, cell B, |B|, region; coordinates in m; the P2 field is {stem}.vtu)"),
    );
    out.file(
        &format!("{stem}.msh"),
        crate::report::export::msh_text(field).into_bytes(),
        &format!("the solved mesh and field at the {what} (Gmsh MSH 4.1, triangles only: $NodeData A_phi, flux and nodal B, $ElementData B at the centroid and peak |B|; coordinates in m)"),
    );
    for line in &field.lines {
        out.table(
            &format!("b_line_{}_{key}_gap.csv", line.name.replace(' ', "_")),
            &crate::report::field::line_table(line, field.gap_m),
        )?;
    }
    Ok(())
}

/// The saturation table at one operating point: peak |B| per region.
fn saturation_table(what: &str, op: &crate::fem::SolveReport) -> Block {
    let mut rows: Vec<Vec<String>> = op
        .region_b_max
        .iter()
        .map(|p| vec![p.region.clone(), readable(p.b_max_t)])
        .collect();
    rows.push(vec!["(all)".into(), readable(op.b_max_t)]);
    table(
        &format!(
            "Saturation at the {what} ({} um) and contact current: peak |B| per region over the quadrature points \
             (force {} N, stress tensor {} N, disagreement {})",
            crate::format::um(op.gap_m),
            readable(op.force_n),
            readable(op.force_stress_tensor_n),
            op.force_disagreement
                .map_or_else(|| "n/a".into(), |d| crate::format::sig(d, 2))
        ),
        &["region", "peak |B| (T)"],
        rows,
    )
}

/// One plot per named line of the fields, every gap drawn on it.
fn line_plots(out: &mut SectionOutput, eval: &Evaluation) -> Result<(), ReportError> {
    let fields: Vec<&crate::fem::FieldData> =
        eval.field.iter().chain(&eval.field_contact).collect();
    let mut names: Vec<&str> = Vec::new();
    for n in fields
        .iter()
        .flat_map(|f| f.lines.iter().map(|l| l.name.as_str()))
    {
        if !names.contains(&n) {
            names.push(n);
        }
    }
    for name in names {
        if let Some(plot) = crate::report::field::line_plot(name, &fields) {
            let cap = format!(
                "{}: |B|, B_z and B_r along the line (for a slanted line also B_n and B_t; the CSV b_line_{}_*_gap.csv has \
                 all of them), at each gap drawn above.",
                plot.title,
                name.replace(' ', "_")
            );
            out.plot(
                &format!("b_line_{}", name.replace(' ', "_")),
                &Plot::Line(plot),
                &cap,
            )?;
        }
    }
    Ok(())
}
