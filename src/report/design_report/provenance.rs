//! The report's provenance and profile: version, input hash, settings, time per stage.

use super::{order_name, readable, settings_text};
use crate::design::evaluate::Evaluation;
use crate::report::data::{col, Table};
use crate::report::html::{kv, table};
use crate::report::section::SectionOutput;
use crate::report::ReportError;

/// Provenance and profile.
pub(super) fn provenance_section(eval: &Evaluation) -> Result<SectionOutput, ReportError> {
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
                crate::report::data::FORMAT_VERSION.to_string(),
            ),
        ],
    ));
    out.block(table("Time per stage", &["stage", "seconds"], rows));
    Ok(out)
}
