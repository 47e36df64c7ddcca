//! The end-to-end design report, drawn from an [`Evaluation`] only: `report.html` (one
//! self-contained file: line plots inline as SVG, the mesh and field pictures, whose SVGs hold
//! every triangle and weigh megabytes, embedded as PNG and linked to their SVG files),
//! `report.json`, CSV tables, and every plot as PNG and SVG, into the staging directory of a
//! [`super::outdir::OutDir`], which renames the whole directory into place at the end, so an
//! interrupted or failed run leaves no half-written report.

use super::data::{col, Table};
use super::html::{kv, table, Block, HtmlReport};
use super::plot::{Figure, LinePlot, Series};
use super::section::{write_files, Plot, SectionOutput};
use super::ReportError;
use crate::design::evaluate::Evaluation;
use crate::geometry::{Geometry, Shape};
use crate::mesh::Mesh;
use std::path::{Path, PathBuf};

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> ReportError + '_ {
    move |source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes the report of `eval` into the directory `out` (a staging directory).
pub fn write_report(
    eval: &Evaluation,
    geom: &Geometry,
    mesh: Option<&Mesh>,
    out: &Path,
) -> Result<Vec<PathBuf>, ReportError> {
    // `out` is the staging directory of a `report::outdir::OutDir`, which makes the whole
    // directory appear at once.
    super::outdir::while_writing(|| std::fs::create_dir_all(out)).map_err(io_err(out))?;
    let files = write_into(eval, geom, mesh, out)?;
    Ok(files.into_iter().map(|f| out.join(f)).collect())
}

pub(crate) fn g(v: f64) -> String {
    readable(v)
}

pub use super::format::{readable, readable_opt};

/// A value with its bound, "2.288 +/- 0.0012": the value by the one rule for numbers people
/// read ([`super::format::readable`]), the bound to 2 significant digits; "(no bound)" when
/// there is none.
pub fn with_bound(v: f64, bound: Option<f64>) -> String {
    let b = match bound {
        None => "(no bound)".to_string(),
        Some(0.0) => "+/- 0".to_string(),
        Some(b) => format!("+/- {}", super::format::sig(b, 2)),
    };
    format!("{} {b}", readable(v))
}

/// The note after f1 when its bound is exactly 0 (the magnetic error reaches f1 only through
/// the contact force, and a flat punch's stiffness does not depend on it): "" otherwise.
pub fn f1_note(bound: Option<f64>) -> &'static str {
    if bound == Some(0.0) {
        "; does not move with the contact force within its bound"
    } else {
        ""
    }
}

/// [`with_bound`] of an optional value ("none" when absent), scaled by `scale`.
pub fn opt_with_bound(v: Option<f64>, bound: Option<f64>, scale: f64) -> String {
    match v {
        Some(x) => with_bound(x * scale, bound.map(|b| b * scale)),
        None => "none".into(),
    }
}

/// A serde value as `key = value, ...` (settings structs without Rust debug syntax).
pub(crate) fn settings_text<T: serde::Serialize>(value: &T) -> String {
    match serde_json::to_value(value) {
        Ok(serde_json::Value::Object(m)) => m
            .iter()
            .map(|(k, v)| format!("{k} = {v}"))
            .collect::<Vec<_>>()
            .join(", "),
        Ok(v) => v.to_string().trim_matches('"').to_string(),
        Err(_) => String::new(),
    }
}

/// The element order in words.
fn order_name(o: crate::mesh::Order) -> &'static str {
    match o {
        crate::mesh::Order::Linear => "linear (P1)",
        crate::mesh::Order::Quadratic => "quadratic (P2)",
    }
}

/// The report's sections in order, each computed from the evaluation alone. A new section is
/// one function returning a [`SectionOutput`] and one line here.
pub fn sections(
    eval: &Evaluation,
    geom: &Geometry,
    mesh: Option<&Mesh>,
) -> Result<Vec<SectionOutput>, ReportError> {
    use rayon::prelude::*;
    type Maker<'a> = &'a (dyn Fn() -> Result<SectionOutput, ReportError> + Sync);
    let makers: [Maker; 9] = [
        &|| summary_section(eval),
        &|| Ok(calibration_section(eval, geom)),
        &|| design_section(eval, geom, mesh),
        &|| magnetics_section(eval, geom),
        &|| mechanics_section(eval),
        &|| super::transient_section::section_of(eval),
        &|| servo_section(eval),
        &|| super::what_moves_section::section_of(eval),
        &|| provenance_section(eval),
    ];
    // Each section is a pure function of the evaluation (its plots encoded in it): built side
    // by side, kept in report order, the first failure in that order reported.
    let built: Vec<Result<SectionOutput, ReportError>> = makers.par_iter().map(|m| m()).collect();
    built.into_iter().collect()
}

/// Every number the paper gives about the prototype against the computed one
/// ([`super::calibration_section`]).
fn calibration_section(eval: &Evaluation, geom: &Geometry) -> SectionOutput {
    let mut out = SectionOutput::new("Paper vs computed");
    for b in super::calibration_section::calibration_blocks(eval, &geom.raw) {
        out.block(b);
    }
    out
}

fn write_into(
    eval: &Evaluation,
    geom: &Geometry,
    mesh: Option<&Mesh>,
    dir: &Path,
) -> Result<Vec<PathBuf>, ReportError> {
    let mut doc = HtmlReport::new(&format!("stiffact design report: {}", geom.source));
    let mut top = SectionOutput::new("");
    top.json(
        "report.json",
        "the whole evaluation: summary, requirements, magnetics sweep, mechanics, servo, provenance",
        eval,
    )?;
    let mut files = top.files;
    for s in sections(eval, geom, mesh)? {
        doc.section(&s.heading, s.blocks);
        files.extend(s.files);
    }
    files.push(super::section::OutFile {
        name: "report.html".into(),
        bytes: doc.render().into_bytes(),
        about: "the report: one self-contained HTML file (figures embedded)".into(),
        columns: vec![],
    });
    let servo: Vec<_> = files
        .iter()
        .filter_map(|f| {
            f.name
                .strip_prefix("servo/")
                .map(|n| super::section::OutFile {
                    name: n.to_string(),
                    ..f.clone()
                })
        })
        .collect();
    let mut written = write_files(
        dir,
        &format!("stiffact design report: {}", geom.source),
        &files,
    )?;
    if !servo.is_empty() {
        let index = super::data::Index {
            title: "stiffact servo evaluation of this design".into(),
            files: servo
                .iter()
                .map(|f| super::data::FileDoc {
                    name: f.name.clone(),
                    about: f.about.clone(),
                    columns: f.columns.clone(),
                })
                .collect(),
        };
        let p = dir.join("servo").join("README.txt");
        super::write_atomic(&p, index.render().as_bytes())?;
        written.push(p);
    }
    Ok(written)
}

/// Summary and verdicts.
fn summary_section(eval: &Evaluation) -> Result<SectionOutput, ReportError> {
    use crate::design::requirements::Bound;
    let mut out = SectionOutput::new("Summary");
    let s = &eval.summary;
    let req_rows = eval
        .requirements
        .iter()
        .map(|r| {
            let (value, limit, unit) = r.for_display();
            vec![
                r.name.clone(),
                readable(value),
                format!("{} {}", r.bound.symbol(), readable(limit)),
                unit.to_string(),
                if r.pass { "pass".into() } else { "FAIL".into() },
                super::format::spelling(&r.basis),
                r.source.clone(),
                r.depends_on.join(", "),
            ]
        })
        .collect();
    let mut t = Table::new(
        "requirement verdicts: one row per requirement",
        vec![
            col("name", "", "requirement"),
            col("value", "see unit", "this design's value"),
            col("bound", "", "at_least or at_most"),
            col("limit", "see unit", "the limit used"),
            col("unit", "", "unit of value and limit"),
            col("pass", "", "true or false"),
            col("basis", "", "paper, physical, convention or file"),
            col("source", "", "where the limit comes from"),
        ],
    );
    for r in &eval.requirements {
        t.row(vec![
            r.name.as_str().into(),
            r.value.into(),
            match r.bound {
                Bound::AtLeast => "at_least".into(),
                Bound::AtMost => "at_most".into(),
            },
            r.limit.into(),
            r.unit.as_str().into(),
            r.pass.into(),
            super::format::spelling(&r.basis).into(),
            r.source.as_str().into(),
        ]);
    }
    out.table("requirements.csv", &t)?;
    out.block(Block::Paragraph(
        "Headline numbers: the carriage's first resonance with the stiffness actuator engaged, the contact force, \
         the operating time, and what the secondary-actuator servo (SAS) gains over the conventional dual-stage \
         loop (DSA) for this design. Forces are for the full revolution of the axisymmetric model."
            .into(),
    ));
    out.block(kv(
        "",
        vec![
            (
                "new first resonance f1 (Hz)",
                format!(
                    "{}{}",
                    with_bound(s.f1_hz, s.f1_bound_hz),
                    f1_note(s.f1_bound_hz)
                ),
            ),
            ("damping ratio of the new mode", readable(s.zeta1)),
            (
                "contact force (N)",
                with_bound(s.contact_force_n, s.contact_force_bound_n),
            ),
            (
                "magnetic force at the rest gap, contact current (N)",
                with_bound(s.magnetic_force_rest_n, s.magnetic_force_rest_bound_n),
            ),
            (
                "magnetic force at the contact gap, contact current (N)",
                with_bound(s.magnetic_force_contact_n, s.magnetic_force_contact_bound_n),
            ),
            (
                "operating time, static map (ms)",
                opt_with_bound(s.operating_time_s, s.operating_time_bound_s, 1e3),
            ),
            (
                "operating time, eddy-current transient (ms)",
                readable_opt(
                    eval.transient
                        .as_ref()
                        .and_then(|t| t.operating_time_s)
                        .map(|t| t * 1e3),
                ),
            ),
            (
                "release time (ms)",
                opt_with_bound(s.release_time_s, s.release_time_bound_s, 1e3),
            ),
            (
                "pull-in current (A)",
                opt_with_bound(s.pull_in_current_a, s.pull_in_current_bound_a, 1.0),
            ),
            (
                "stick margin (-)",
                with_bound(s.stick_margin, s.stick_margin_bound),
            ),
            (
                "secondary-actuator stroke reduction, 3 sigma (%)",
                readable(s.stroke_reduction_pct),
            ),
            (
                "NRPE reduction, 3 sigma (%)",
                readable(s.nrpe_reduction_pct),
            ),
            (
                "120 Hz RRO current ratio SAS / typical VCM servo",
                readable(s.current_120hz_ratio),
            ),
            (
                "DSA gain / phase margin (dB / deg)",
                format!(
                    "{} / {}",
                    readable_opt(s.dsa_gain_margin_db),
                    readable_opt(s.dsa_phase_margin_deg)
                ),
            ),
            (
                "SAS gain / phase margin (dB / deg)",
                format!(
                    "{} / {}",
                    readable_opt(s.sas_gain_margin_db),
                    readable_opt(s.sas_phase_margin_deg)
                ),
            ),
        ],
    ));
    out.block(table(
        "Requirement verdicts: the limit used and its basis (paper: Table 4; physical: needed for the device to work; \
         convention: servo practice, not from the paper; file: the file's [requirements] section), and the file values \
         that move each value most (from the model's structure)",
        &["requirement", "value", "limit", "unit", "verdict", "basis", "source", "moved most by"],
        req_rows,
    ));
    out.block(dependencies(eval));
    Ok(out)
}

/// Which inputs each headline number depends on, from the model's structure (the chain
/// geometry -> magnetics -> contact force -> contact stiffness -> f1 -> servo).
fn dependencies(eval: &Evaluation) -> Block {
    use crate::mechanics::contact::TipCondition;
    let flat = eval.mechanics.chain.tip_condition == TipCondition::Guided;
    let f1_inputs = if flat {
        "spring, shaft and tip height, carriage inertia and own mode, contact elastic constants. \
         NOT the magnetics: with a flat tip the contact's tangential stiffness (flat punch, 8 G* a) \
         does not depend on the normal force once it is positive, so turns, gap, steel and current \
         leave f1 unchanged"
    } else {
        "spring, shaft and tip height, carriage inertia and own mode, contact elastic constants, \
         AND the contact force (Hertz contact radius ~ F^(1/3) with a crowned tip), hence the magnetics"
    };
    let servo_inputs = if flat {
        "f1 and its damping only (the servo models are the paper's), so not the magnetics either"
    } else {
        "f1 and its damping only (the servo models are the paper's), hence through f1 the magnetics"
    };
    table(
        &format!(
            "What each headline number depends on ({} tip)",
            if flat { "flat" } else { "crowned" }
        ),
        &["headline number", "depends on"],
        vec![
            vec!["new first resonance f1".into(), f1_inputs.into()],
            vec![
                "stroke and NRPE reduction, 120 Hz current ratio".into(),
                servo_inputs.into(),
            ],
            vec![
                "DSA and SAS margins".into(),
                "the paper's loops only (the dual-stage benchmark at f1 = 90 Hz, the SAS loop of Fig. 17): no input of this design".into(),
            ],
            vec![
                "contact force".into(),
                "the magnetics (regions, steel, turns, gap, clearance, contact current), the spring stiffness (k x clearance), the Eq. 10 reading".into(),
            ],
            vec![
                "operating and release time".into(),
                "the magnetics (force and flux-linkage maps), coil resistance, supply voltage, moving mass, spring, clearance".into(),
            ],
            vec![
                "stick margin".into(),
                "contact force (hence the magnetics) and friction coefficient against the expected vibration: the one coupling of the magnetic design to the servo verdict".into(),
            ],
        ],
    )
}

/// Design: geometry, materials, mesh.
fn design_section(
    eval: &Evaluation,
    geom: &Geometry,
    mesh: Option<&Mesh>,
) -> Result<SectionOutput, ReportError> {
    let mut out = SectionOutput::new("Design");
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
    out.block(table(
        "Regions",
        &["region", "material", "shape", "moves with gap", "coil"],
        region_rows,
    ));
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
    out.block(table(
        "Materials",
        &["material", "magnetic law", "density (kg/m^3)", "source"],
        mat_rows,
    ));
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

/// Magnetics: the sweep, the field pictures and the saturation table.
fn magnetics_section(eval: &Evaluation, geom: &Geometry) -> Result<SectionOutput, ReportError> {
    let mut out = SectionOutput::new("Magnetics");
    let sw = &eval.magnetics;
    out.table("magnetics_sweep.csv", &super::field::sweep_table(sw))?;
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
    for (stem, plot) in super::field::sweep_plots(sw) {
        let cap = plot.title.clone();
        out.plot(&format!("magnetics_{stem}"), &Plot::Line(plot), &cap)?;
    }
    if let Some(plot) = super::bh_plot::bh_plot(eval, geom) {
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
        let stem = if key == "rest" {
            "field".to_string()
        } else {
            format!("field_{key}")
        };
        let pic = super::field_picture::b_picture(field, 24)?;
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
                readable(super::field::b_scale_t(field)),
                super::format::um(field.gap_m),
                readable(field.current_a)
            ),
        )?;
        out.file(
            &format!("{stem}.vtu"),
            super::export::vtu_text(field, &[]).into_bytes(),
            &format!("the field at the {what} for ParaView and meshio (VTK XML, the solved mesh's quadratic triangles; point data A_phi, flux, B_r, B_z, |B|, B; cell data region, field data region:NAME; coordinates in m)"),
        );
        out.file(
            &format!("{stem}.vtk"),
            super::field::vtk_text(field).into_bytes(),
            &format!("the field at the {what} on the vertices (legacy VTK for older readers: A_phi, flux 2 pi r A_phi, cell B, |B|, region; coordinates in m; the P2 field is {stem}.vtu)"),
        );
        out.file(
            &format!("{stem}.msh"),
            super::export::msh_text(field).into_bytes(),
            &format!("the solved mesh and field at the {what} (Gmsh MSH 4.1, triangles only: $NodeData A_phi, flux and nodal B, $ElementData B at the centroid and peak |B|; coordinates in m)"),
        );
        for line in &field.lines {
            out.table(
                &format!("b_line_{}_{key}_gap.csv", line.name.replace(' ', "_")),
                &super::field::line_table(line, field.gap_m),
            )?;
        }
        if let Some(op) = op {
            let mut rows: Vec<Vec<String>> = op
                .region_b_max
                .iter()
                .map(|p| vec![p.region.clone(), readable(p.b_max_t)])
                .collect();
            rows.push(vec!["(all)".into(), readable(op.b_max_t)]);
            out.block(table(
                &format!(
                    "Saturation at the {what} ({} um) and contact current: peak |B| per region over the quadrature points \
                     (force {} N, stress tensor {} N, disagreement {})",
                    super::format::um(op.gap_m),
                    readable(op.force_n),
                    readable(op.force_stress_tensor_n),
                    op.force_disagreement
                        .map_or_else(|| "n/a".into(), |d| super::format::sig(d, 2))
                ),
                &["region", "peak |B| (T)"],
                rows,
            ));
        }
    }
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
        if let Some(plot) = super::field::line_plot(name, &fields) {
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
    Ok(out)
}

/// Mechanics: spring, contact, transient and sine response.
fn mechanics_section(eval: &Evaluation) -> Result<SectionOutput, ReportError> {
    let mut out = SectionOutput::new("Mechanics");
    let m = &eval.mechanics;
    out.block(kv(
        "Spring, moving part, contact, carriage",
        mechanics_rows(m),
    ));
    transient_outputs(&mut out, m)?;
    sine_plot(&mut out, m)?;
    if !m.assumptions.is_empty() {
        out.block(Block::Paragraph(
            "Assumptions (values not given by the paper):".into(),
        ));
        out.block(Block::Pre(m.assumptions.join("\n")));
    }
    Ok(out)
}

/// The mechanics key-value table: spring, moving part, contact, carriage, drive.
fn mechanics_rows(m: &crate::mechanics::MechanicsReport) -> Vec<(&'static str, String)> {
    vec![
        (
            "spring out-of-plane stiffness (N/m)",
            g(m.spring.axial_n_per_m),
        ),
        (
            "out-of-plane stiffness used (N/m)",
            format!("{} ({})", g(m.stiffness_used_n_per_m), m.stiffness_origin),
        ),
        (
            "spring in-plane (lateral) stiffness (N/m)",
            g(m.spring.lateral_n_per_m),
        ),
        (
            "spring rocking stiffness (N m/rad)",
            g(m.spring.rocking_nm_per_rad),
        ),
        (
            "shaft-tip lateral stiffness (N/m)",
            format!(
                "{} (dominant: {})",
                g(m.chain.tip_lateral_n_per_m),
                m.chain.dominant
            ),
        ),
        (
            "moving mass",
            format!(
                "{} ({})",
                super::format::si(m.moving_mass_kg * 1e3, "g"),
                m.mass_source
            ),
        ),
        ("contact current (A)", readable(m.contact_current_a)),
        (
            "contact force (N)",
            with_bound(m.contact_force_n, m.bounds.contact_force_bound_n),
        ),
        (
            "Eq. 10, F(g0 - c) - k c (N)",
            readable(m.eq10.remaining_gap_n),
        ),
        (
            "Eq. 10, F(g0 - c) - k (g0 - c) (N)",
            readable(m.eq10.literal_remaining_gap_n),
        ),
        (
            "Eq. 10, F(g0) - k g0 (N)",
            readable(m.eq10.literal_rest_gap_n),
        ),
        (
            "contact tangential stiffness (N/m)",
            g(m.hertz.tangential_stiffness_n_per_m),
        ),
        (
            "imparted rotational stiffness (N m/rad)",
            g(m.carriage.rotational_stiffness_nm_per_rad),
        ),
        ("carriage own first mode (Hz)", readable(m.carriage.f0_hz)),
        ("new first mode f1 (Hz)", readable(m.carriage.f1_hz)),
        (
            "stick: limiting / expected amplitude",
            format!(
                "{} / {}",
                super::format::si(m.stick.limiting_amplitude_m, "m"),
                super::format::si(m.stick.expected_amplitude_m, "m")
            ),
        ),
        (
            "spring fatigue safety factor at full stroke",
            readable(m.spring_stress_full.safety_factor_fatigue),
        ),
        (
            "supply (V) / coil resistance (ohm) / steady current (A)",
            format!(
                "{} / {} / {}",
                readable(m.drive.supply_voltage_v),
                readable(m.drive.coil_resistance_ohm),
                readable(m.drive.steady_current_a)
            ),
        ),
        (
            "operating time (ms)",
            opt_with_bound(
                m.transient.operating_time_s,
                m.bounds.operating_time_bound_s,
                1e3,
            ),
        ),
        (
            "release time (ms)",
            opt_with_bound(
                m.transient.release_time_s,
                m.bounds.release_time_bound_s,
                1e3,
            ),
        ),
        (
            "pull-in current (A)",
            opt_with_bound(
                m.statics.pull_in_current_a,
                m.bounds.pull_in_current_bound_a,
                1.0,
            ),
        ),
    ]
}

/// The static-map voltage-step transient: its CSV and the travel/current figure.
fn transient_outputs(
    out: &mut SectionOutput,
    m: &crate::mechanics::MechanicsReport,
) -> Result<(), ReportError> {
    let tr = &m.transient.trace;
    if tr.len() >= 2 {
        let mut t = Table::new(
            "voltage-step transient (operating and release time): one row per time step",
            vec![
                col("t_s", "s", "time"),
                col("voltage_v", "V", "supply voltage"),
                col("current_a", "A", "coil current"),
                col("flux_linkage_wb", "Wb", "flux linkage"),
                col("travel_um", "um", "plate travel towards the stator"),
                col("velocity_m_per_s", "m/s", "plate velocity"),
                col("force_n", "N", "magnetic force on the plate"),
            ],
        );
        for p in tr {
            t.row(vec![
                p.t_s.into(),
                p.voltage_v.into(),
                p.current_a.into(),
                p.flux_linkage_wb.into(),
                (p.position_m * 1e6).into(),
                p.velocity_m_per_s.into(),
                p.force_n.into(),
            ]);
        }
        out.table("mechanics_transient.csv", &t)?;
        let t_ms: Vec<f64> = tr.iter().map(|p| p.t_s * 1e3).collect();
        let fig =
            Figure::stacked(
                "Voltage step: plate travel and coil current",
                vec![
                    LinePlot::new(
                        "Plate travel towards the stator",
                        "Time (ms)",
                        "Travel (um)",
                    )
                    .with_series(Series::new(
                        "travel",
                        t_ms.clone(),
                        tr.iter().map(|p| p.position_m * 1e6).collect(),
                    )),
                    LinePlot::new("Coil current", "Time (ms)", "Current (A)").with_series(
                        Series::new("current", t_ms, tr.iter().map(|p| p.current_a).collect()),
                    ),
                ],
            );
        out.plot(
            "mechanics_transient",
            &Plot::Fig(fig),
            "Operating-time transient (voltage step to contact and release).",
        )?;
    }
    Ok(())
}

/// The sinusoidal-current response (paper Fig. 12).
fn sine_plot(
    out: &mut SectionOutput,
    m: &crate::mechanics::MechanicsReport,
) -> Result<(), ReportError> {
    let st = &m.sine.trace;
    if st.len() >= 2 {
        let t_ms: Vec<f64> = st.iter().map(|p| p.t_s * 1e3).collect();
        let fig = Figure::stacked(
            format!(
                "{} Hz sinusoidal current (paper Fig. 12)",
                m.sine.frequency_hz
            ),
            vec![
                LinePlot::new("Plate travel", "Time (ms)", "Travel (um)").with_series(Series::new(
                    "travel",
                    t_ms.clone(),
                    st.iter().map(|p| p.position_m * 1e6).collect(),
                )),
                LinePlot::new("Coil current", "Time (ms)", "Current (A)").with_series(Series::new(
                    "current",
                    t_ms,
                    st.iter().map(|p| p.current_a).collect(),
                )),
            ],
        );
        out.plot(
            "mechanics_sine",
            &Plot::Fig(fig),
            &format!(
                "Travel under a sinusoidal current: Fourier amplitude at f {} m, at 2f {} m (the force goes with I^2).",
                g(m.sine.amplitude_at_f_m),
                g(m.sine.amplitude_at_2f_m)
            ),
        )?;
    }
    Ok(())
}

/// Servo: the paper's evaluator fed with this design's carriage mode (files under `servo/`).
fn servo_section(eval: &Evaluation) -> Result<SectionOutput, ReportError> {
    let mut out = SectionOutput::new("Servo");
    let s = &eval.summary;
    let servo_files = super::servo_files::outputs(&eval.servo)?;
    out.block(Block::Paragraph(format!(
        "The paper's servo evaluator fed with this design's carriage mode: the conventional dual-stage loop (DSA, \
         benchmark carriage with f1 = {} Hz) against the secondary-actuator servo (SAS) with the stiffness actuator \
         engaged (f1 = {:.1} Hz, zeta = {:.3}). Stroke and NRPE use the carriage-vibration model (white acceleration \
         through the carriage mode; free mode of the LDV spring, engaged at the computed f1).",
        eval.servo.config.dsa_mode.f1_hz, s.f1_hz, s.zeta1
    )));
    let n = &eval.servo.noise;
    out.block(table(
        "Stroke and NRPE (3 sigma), actuator suspended (DSA) and engaged (SAS)",
        &["quantity", "DSA (nm)", "SAS (nm)", "reduction (%)"],
        vec![
            vec![
                "NRPE".into(),
                readable(n.nrpe_3sigma_dsa_m * 1e9),
                readable(n.nrpe_3sigma_sas_m * 1e9),
                readable(n.nrpe_reduction_percent),
            ],
            vec![
                "secondary-actuator stroke".into(),
                readable(n.stroke_3sigma_dsa_m * 1e9),
                readable(n.stroke_3sigma_sas_m * 1e9),
                readable(n.stroke_reduction_percent),
            ],
        ],
    ));
    let d = &eval.servo.dsa_nominal;
    let a = &eval.servo.sas;
    out.block(table(
        "Stability margins and crossover frequencies",
        &[
            "loop",
            "gain margin (dB)",
            "phase margin (deg)",
            "gain crossover (Hz)",
            "phase crossover (Hz)",
        ],
        vec![
            vec![
                "DSA".into(),
                readable_opt(d.gain_margin_db),
                readable_opt(d.phase_margin_deg),
                readable_opt(d.gain_crossover_hz),
                readable_opt(d.phase_crossover_hz),
            ],
            vec![
                "SAS".into(),
                readable_opt(a.gain_margin_db),
                readable_opt(a.phase_margin_deg),
                readable_opt(a.gain_crossover_hz),
                readable_opt(a.phase_crossover_hz),
            ],
        ],
    ));
    for (file, cap) in [
        ("fig5_dsa_open_loop.svg", "Fig. 5 form: dual-stage open loop for the benchmark and this design's f1, margins marked."),
        ("fig6_ym_over_d.svg", "Fig. 6 form: |y_m/d| for the benchmark and this design's f1."),
        ("fig7_ym_rms_vs_f1.svg", "Fig. 7 form: secondary-actuator displacement versus f1 (normalised to 90 Hz)."),
        ("fig8_stiffness_120hz_vs_f1.svg", "Fig. 8 form: stiffness at 120 Hz versus f1 (normalised), the current penalty."),
        ("fig17_sas_open_loop.svg", "Fig. 17 form: SAS open loop, margins marked."),
        ("fig18_sensitivity.svg", "Fig. 18 form: sensitivity functions of the DSA and the SAS."),
        ("fig19_fig20_psd.svg", "Figs. 19-20 form: PSDs of the position error and of the secondary-actuator displacement."),
    ] {
        if let Some(svg) = servo_files.iter().find(|x| x.name == file) {
            out.block(Block::Figure {
                svg: String::from_utf8_lossy(&svg.bytes).into_owned(),
                caption: cap.into(),
            });
        }
    }
    out.take_files("servo", servo_files);
    if !eval.servo.damping_sensitivity.is_empty() {
        let rows = eval
            .servo
            .damping_sensitivity
            .iter()
            .map(|t| {
                vec![
                    readable_opt(t.zeta_free),
                    readable_opt(t.zeta_engaged),
                    readable(t.nrpe_reduction_percent),
                    readable(t.stroke_reduction_percent),
                ]
            })
            .collect();
        out.block(table(
            "Dependence on the assumed carriage-mode damping",
            &[
                "zeta free",
                "zeta engaged",
                "NRPE reduction (%)",
                "stroke reduction (%)",
            ],
            rows,
        ));
    }
    Ok(out)
}

/// Provenance and profile.
fn provenance_section(eval: &Evaluation) -> Result<SectionOutput, ReportError> {
    let mut out = SectionOutput::new("Provenance and profile");
    let p = &eval.provenance;
    let mut t = Table::new(
        "wall time per stage of the evaluation: one row per stage",
        vec![
            col("stage", "", "stage name"),
            col("wall_time_s", "s", "wall time"),
        ],
    );
    let total: f64 = eval.timings.iter().map(|t| t.seconds).sum();
    let mut rows = Vec::new();
    for x in &eval.timings {
        t.row(vec![x.stage.as_str().into(), x.seconds.into()]);
        rows.push(vec![x.stage.clone(), readable(x.seconds)]);
    }
    rows.push(vec!["total".into(), readable(total)]);
    out.table("timings.csv", &t)?;
    out.block(kv(
        "",
        vec![
            ("stiffact version", p.stiffact_version.clone()),
            ("input file", p.input_file.clone()),
            ("input SHA-256", p.input_sha256.clone()),
            ("date (UTC)", p.date_utc.clone()),
            ("threads", p.threads.to_string()),
            (
                "element order",
                order_name(eval.fem_settings.order).to_string(),
            ),
            ("mesh scale", readable(eval.fem_settings.mesh_scale.get())),
            ("Newton settings", settings_text(&eval.fem_settings.newton)),
            (
                "data format version",
                super::data::FORMAT_VERSION.to_string(),
            ),
        ],
    ));
    out.block(table("Time per stage", &["stage", "seconds"], rows));
    Ok(out)
}
