//! The design report's "What moves each headline": per headline the file values with the
//! largest normalised sensitivity (% of the headline per % of the value), from the
//! evaluation's [`WhatMoves`] only (computed by [`crate::design::sensitivities`] on the
//! design's own magnetic model, so the values are the design's numbers), as a table and as
//! `what_moves.csv`.

use super::data::{col, Column, Table};
use super::html::{table, Block};
use super::section::SectionOutput;
use super::ReportError;
use crate::design::evaluate::Evaluation;
use crate::design::sensitivities::WhatMoves;
use crate::format::{readable, readable_opt, sig};

/// The columns of a sensitivity CSV, one line per (quantity, parameter): `what_moves.csv` of
/// the design and `sensitivities.csv` of `stiffact sensitivities` share them. The values'
/// units are in the `*_unit` columns.
pub fn sensitivity_columns() -> Vec<Column> {
    vec![
        col("quantity", "-", "report.json key of the quantity"),
        col("quantity_unit", "-", "its unit"),
        col(
            "quantity_value",
            "quantity_unit",
            "its value at the design point",
        ),
        col(
            "parameter",
            "-",
            "file path(s) of the parameter (tied values joined by =)",
        ),
        col("parameter_unit", "-", "its unit"),
        col("parameter_value", "parameter_unit", "its value"),
        col(
            "derivative",
            "quantity_unit per parameter_unit",
            "dQ/dp at the design point",
        ),
        col(
            "normalised_pct_per_pct",
            "%/%",
            "(p / Q) dQ/dp: % of Q per % of p (empty where p or Q is 0)",
        ),
    ]
}

/// The CSV of every driver shown: one row per (headline, driver), the largest first.
pub fn drivers_table(w: &WhatMoves) -> Table {
    let mut t = Table::new(
        "one file value that moves a headline (the largest normalised sensitivities first)",
        sensitivity_columns(),
    );
    for h in &w.headlines {
        for d in &h.drivers {
            t.row(vec![
                h.quantity.into(),
                h.unit.into(),
                h.value.into(),
                d.parameter.as_str().into(),
                d.unit.as_str().into(),
                d.value.into(),
                d.derivative.into(),
                d.normalised_pct_per_pct.into(),
            ]);
        }
    }
    t
}

/// The section.
pub fn section_of(eval: &Evaluation) -> Result<SectionOutput, ReportError> {
    let w = &eval.what_moves;
    let mut out = SectionOutput::new("What moves each headline");
    if let Some(e) = &w.error {
        out.block(Block::Paragraph(format!(
            "The sensitivities could not be computed: {e}"
        )));
        return Ok(out);
    }
    if w.headlines.is_empty() {
        out.block(Block::Paragraph("Not computed for this run.".into()));
        return Ok(out);
    }
    out.block(Block::Paragraph(format!(
        "For each headline, the file values (of {} differentiated) that move it most: % of the \
         headline per % of the value, and the derivative itself. A value missing from a \
         headline's rows moves it less, or not at all (e.g. f1 with a flat tip does not depend \
         on the magnetics). The operating time's sensitivities need two eddy-current transients \
         per value: `stiffact sensitivities FILE --of operating_time_s`. All rows: \
         `stiffact sensitivities FILE`.",
        w.parameters
    )));
    let mut rows = Vec::new();
    for h in &w.headlines {
        let head = format!("{} = {} {}", h.quantity, readable_opt(h.value), h.unit);
        if h.drivers.is_empty() {
            rows.push(vec![
                head,
                "(every derivative is 0 at this design)".into(),
                String::new(),
                String::new(),
            ]);
            continue;
        }
        for (k, d) in h.drivers.iter().enumerate() {
            rows.push(vec![
                if k == 0 { head.clone() } else { String::new() },
                format!("{} = {} {}", d.parameter, readable(d.value), d.unit),
                d.normalised_pct_per_pct
                    .map_or("-".into(), |v| format!("{:+.3}", v)),
                format!("{} {}/{}", sig(d.derivative, 4), h.unit, d.unit),
            ]);
        }
    }
    out.block(table(
        "Largest sensitivities of each headline",
        &["headline", "file value", "%/%", "dQ/dp"],
        rows,
    ));
    for m in &w.method {
        out.block(Block::Paragraph(format!("Method: {m}")));
    }
    out.table("what_moves.csv", &drivers_table(w))?;
    Ok(out)
}
