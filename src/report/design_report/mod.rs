//! The end-to-end design report, drawn from an [`Evaluation`] only: `report.html` (one
//! self-contained file: line plots inline as SVG, the mesh and field pictures, whose SVGs hold
//! every triangle and weigh megabytes, embedded as PNG and linked to their SVG files),
//! `report.json`, CSV tables, and every plot as PNG and SVG, into the staging directory of a
//! [`super::outdir::OutDir`], which renames the whole directory into place at the end, so an
//! interrupted or failed run leaves no half-written report.
//!
//! This file writes the report and holds the number formatting its sections share; one file
//! per section builds it from the evaluation: `summary.rs`, `design.rs`, `magnetics.rs`,
//! `mechanics.rs`, `servo.rs`, `provenance.rs` (the paper comparison, the transient and
//! what-moves sections are the report's `calibration_section`, `transient_section` and
//! `what_moves_section`).

mod design;
mod magnetics;
mod mechanics;
mod provenance;
mod servo;
mod summary;

use super::html::HtmlReport;
use super::section::{write_files, SectionOutput};
use super::ReportError;
use crate::design::evaluate::Evaluation;
use crate::geometry::Geometry;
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

pub use crate::format::{readable, readable_opt};

/// A headline with its bound by the one rule ([`crate::format::with_bound`]: the bound to 2
/// significant digits, the value to the same decimal place, "2.28800 +/- 0.00057"), keeping
/// apart the two cases that rule prints as the value alone: "+/- 0" when the bound is exactly
/// zero (the number does not move with any error source, see [`f1_note`]) and "(no bound)"
/// when there is none.
pub fn with_bound(v: f64, bound: Option<f64>) -> String {
    match bound {
        None => format!("{} (no bound)", readable(v)),
        Some(0.0) => format!("{} +/- 0", readable(v)),
        Some(b) => crate::format::with_bound(v, Some(b), ""),
    }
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
        &|| summary::summary_section(eval),
        &|| Ok(calibration_section(eval, geom)),
        &|| design::design_section(eval, geom, mesh),
        &|| magnetics::magnetics_section(eval, geom),
        &|| mechanics::mechanics_section(eval),
        &|| super::transient_section::section_of(eval),
        &|| servo::servo_section(eval),
        &|| super::what_moves_section::section_of(eval),
        &|| provenance::provenance_section(eval),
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
    for b in super::calibration_section::calibration_blocks(eval, geom.gap.nominal_m * 1e6) {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_headline_shows_the_digits_its_bound_knows_and_tells_zero_from_no_bound() {
        // the one rule of crate::format::with_bound: bound to 2 digits, value to its place
        assert_eq!(with_bound(1.243781, Some(3.7e-4)), "1.24378 +/- 0.00037");
        assert_eq!(with_bound(1507.19, Some(32.0)), "1507 +/- 32");
        assert_eq!(
            with_bound(1.243781, Some(3.7e-4)),
            crate::format::with_bound(1.243781, Some(3.7e-4), "")
        );
        // exact zero and no bound stay apart (the general rule prints both as the value alone)
        assert_eq!(with_bound(1507.19, Some(0.0)), "1507 +/- 0");
        assert_eq!(with_bound(2.23498, None), "2.235 (no bound)");
        assert_eq!(opt_with_bound(None, Some(1.0), 1e3), "none");
        assert_eq!(
            opt_with_bound(Some(6.2867e-4), Some(5.1e-7), 1e3),
            "0.62867 +/- 0.00051"
        );
    }
}
