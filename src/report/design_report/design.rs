//! The report's design section: regions, materials, the mesh and its adaptation, the mesh picture.

use super::{order_name, readable};
use crate::design::evaluate::Evaluation;
use crate::geometry::{Geometry, Shape};
use crate::mesh::Mesh;
use crate::report::html::{kv, table, Block};
use crate::report::section::{Plot, SectionOutput};
use crate::report::ReportError;

/// Design: geometry, materials, mesh.
pub(super) fn design_section(
    eval: &Evaluation,
    geom: &Geometry,
    mesh: Option<&Mesh>,
) -> Result<SectionOutput, ReportError> {
    let mut out = SectionOutput::new("Design");
    out.block(regions_table(geom));
    out.block(materials_table(geom));
    let q = &eval.mesh_quality;
    out.block(kv(
        "Mesh (at the rest gap)",
        vec![
            ("mesher", eval.mesh_method.name().to_string()),
            ("order", order_name(q.order).to_string()),
            ("nodes", q.nodes.to_string()),
            ("elements", q.elements.to_string()),
            ("element layers across the gap", q.gap_layers.to_string()),
            ("minimum angle (deg)", readable(q.min_angle_deg)),
            ("maximum angle (deg)", readable(q.max_angle_deg)),
            ("maximum aspect ratio", readable(q.max_aspect_ratio)),
        ],
    ));
    if let Some(block) = adaptation_block(geom.mesh.target_error, &eval.magnetics) {
        out.block(block);
    }
    if let Some(mesh) = mesh {
        let spec = crate::report::mesh_picture::PictureSpec::for_geometry(geom, mesh);
        let err = |e: crate::mesh::MeshError| ReportError::Plot {
            what: "mesh picture".into(),
            problem: e.to_string(),
        };
        let svg = crate::report::mesh_picture::render_svg(mesh, &spec).map_err(err)?;
        let png = crate::report::mesh_picture::render_png_bytes(mesh, &spec).map_err(err)?;
        out.plot(
            "mesh",
            &Plot::Raster { svg, png },
            "Geometry and mesh, regions coloured, with a zoom on the gap.",
        )?;
    }
    Ok(out)
}

/// One row per region: material, shape at the rest gap, motion, coil.
fn regions_table(geom: &Geometry) -> Block {
    let region_rows = geom
        .regions
        .iter()
        .map(|r| {
            let shape = match &r.shape {
                Shape::Rect { r0, r1, z0, z1 } => format!(
                    "rect r [{}, {}] z [{}, {}] mm at rest gap",
                    readable(r0.at(geom.gap.nominal_m) * 1e3),
                    readable(r1.at(geom.gap.nominal_m) * 1e3),
                    readable(z0.at(geom.gap.nominal_m) * 1e3),
                    readable(z1.at(geom.gap.nominal_m) * 1e3)
                ),
                Shape::Polygon(p) => format!("polygon, {} vertices", p.len()),
            };
            vec![
                r.name.clone(),
                r.material.clone(),
                shape,
                if r.moving { "yes".into() } else { "no".into() },
                r.coil
                    .as_ref()
                    .map(|c| format!("{} turns", c.turns))
                    .unwrap_or_default(),
            ]
        })
        .collect();
    table(
        "Regions",
        &["region", "material", "shape", "moves with gap", "coil"],
        region_rows,
    )
}

/// One row per material used by a region: its magnetic law, density and source.
fn materials_table(geom: &Geometry) -> Block {
    let mat_rows = geom
        .materials
        .materials
        .values()
        .filter(|mat| geom.regions.iter().any(|r| r.material == mat.name))
        .map(|mat| {
            let law = match &mat.magnetic {
                crate::materials::MagneticLaw::Linear { mu_r } => format!("linear, mu_r = {mu_r}"),
                crate::materials::MagneticLaw::Nonlinear(c) => {
                    format!("B-H table, {} points", c.h.len())
                }
            };
            vec![
                mat.name.clone(),
                law,
                readable(mat.density),
                mat.source.clone(),
            ]
        })
        .collect();
    table(
        "Materials",
        &["material", "magnetic law", "density (kg/m^3)", "source"],
        mat_rows,
    )
}

/// The mesh adaptation to `mesh.target_error` (None without a target): per refinement the
/// nodes and the worst estimated relative errors at the adaptation's pairs, and the worst
/// estimate over every point of the sweep on the final mesh.
fn adaptation_block(target: Option<f64>, sw: &crate::fem::SweepResult) -> Option<Block> {
    let target = target?;
    let mut rows: Vec<Vec<String>> = sw
        .adaptation
        .iter()
        .enumerate()
        .map(|(k, (nodes, ef, el))| {
            vec![
                if k == 0 {
                    "start".into()
                } else {
                    k.to_string()
                },
                nodes.to_string(),
                format!("{ef:.2e}"),
                format!("{el:.2e}"),
            ]
        })
        .collect();
    let worst = |g: fn(&crate::fem::SolveReport) -> f64| {
        sw.points.iter().map(g).fold(0.0f64, |a, b| a.max(b.abs()))
    };
    rows.push(vec![
        format!("sweep, {} points", sw.points.len()),
        sw.nodes.to_string(),
        format!("{:.2e}", worst(|p| p.estimated_error.force_rel)),
        format!("{:.2e}", worst(|p| p.estimated_error.flux_linkage_rel)),
    ]);
    Some(table(
        &format!(
            "Mesh adaptation to mesh.target_error = {target:e} (estimated relative errors; the \
             estimate is within ~2.3x of the true error, validation/fem.md section 8)"
        ),
        &[
            "refinement",
            "nodes",
            "force error (est.)",
            "flux linkage error (est.)",
        ],
        rows,
    ))
}
