//! The report's "Paper vs computed" section: every number the paper gives about its prototype
//! next to this design's value, with the relative error, and which numbers a calibration fitted
//! (the rest are predictions). Pure: from an [`Evaluation`] to report blocks.

use super::html::Block;
use crate::design::evaluate::{Evaluation, Summary};
use crate::mechanics::dynamics::SineResponse;
use crate::mechanics::MechanicsReport;

/// One row: a number of the paper against the design.
#[derive(Debug, Clone, serde::Serialize)]
pub struct PaperRow {
    /// What is compared, with the paper's figure or table where it comes from.
    pub quantity: String,
    /// The paper's value as printed (a number, or words such as "at 2f only").
    pub paper: String,
    /// The paper's value as a number, when it is one.
    pub paper_value: Option<f64>,
    /// The design's value, in `unit`.
    pub computed: f64,
    /// Unit of `paper_value` and `computed` ("" for a ratio).
    pub unit: String,
    /// (computed - paper) / paper.
    pub relative_error: Option<f64>,
    /// Whether the row was fitted by calibration or is a prediction, and what explains a
    /// difference.
    pub note: String,
}

fn row(q: &str, paper: f64, computed: f64, unit: &str, note: &str) -> PaperRow {
    PaperRow {
        quantity: q.into(),
        paper: format!("{paper}"),
        paper_value: Some(paper),
        computed,
        unit: unit.into(),
        relative_error: (paper != 0.0 && computed.is_finite()).then(|| (computed - paper) / paper),
        note: note.into(),
    }
}

/// The rows (also used by tests and the JSON); `g0_um` is the file's rest gap, um.
pub fn paper_rows(eval: &Evaluation, g0_um: f64) -> Vec<PaperRow> {
    let s = &eval.summary;
    let m = &eval.mechanics;
    let fitted = Fitted(&eval.fitted_targets);
    let mut rows = mechanics_rows(m, &fitted, g0_um);
    rows.extend(servo_rows(eval, &fitted));
    rows.push(sine_row(&m.sine));
    rows.push(required_force_row(s));
    rows
}

/// The names of the targets the file was calibrated on.
struct Fitted<'a>(&'a [String]);

impl Fitted<'_> {
    /// "FITTED" when target `name` was fitted, else "prediction".
    fn tag(&self, name: &str) -> &'static str {
        if self.0.iter().any(|f| f == name) {
            "FITTED"
        } else {
            "prediction"
        }
    }
}

/// Spring stiffness, the Eq. 10 contact force readings and the magnetic force at rest
/// (`g0_um`: the file's nominal gap, um).
fn mechanics_rows(m: &MechanicsReport, fitted: &Fitted, g0_um: f64) -> Vec<PaperRow> {
    let tag = |name: &str| fitted.tag(name);
    let e = &m.eq10;
    vec![
        row(
            "out-of-plane spring stiffness k",
            5000.0,
            m.stiffness_used_n_per_m,
            "N/m",
            &format!("{}; Sect. 4", tag("spring_k_n_per_m")),
        ),
        row(
            "contact force at 0.15 A, Eq. 10 as the paper evaluates it (z = measured gap)",
            1.24,
            e.literal_rest_gap_n,
            "N",
            &format!(
                "{}; Sect. 4.1; reading chosen from the load-cell set-up (validation/design.md)",
                tag("contact_force_n")
            ),
        ),
        row(
            "  alternative: remaining-gap reading F(g0 - c) - k c",
            1.24,
            e.remaining_gap_n,
            "N",
            "labelled alternative (the plate travels the 50 um clearance first)",
        ),
        row(
            "  alternative: literal, z = remaining gap",
            1.24,
            e.literal_remaining_gap_n,
            "N",
            "labelled alternative",
        ),
        row(
            &format!("magnetic force at the rest gap {g0_um:.1} um, 0.15 A"),
            1.24 + 5000.0 * 62.4e-6,
            e.magnetic_at_rest_n,
            "N",
            "implied by Eq. 10: 1.24 N + k z with k = 5000 N/m, z = 62.4 um",
        ),
    ]
}

/// f1, operating time, stroke and NRPE reductions, the 120 Hz RRO current ratio.
fn servo_rows(eval: &Evaluation, fitted: &Fitted) -> Vec<PaperRow> {
    let s = &eval.summary;
    let tag = |name: &str| fitted.tag(name);
    vec![
        row(
            "engaged first resonance f1",
            930.0,
            s.f1_hz,
            "Hz",
            &format!("{}; Sect. 4.1, Fig. 15", tag("f1_hz")),
        ),
        row(
            "operating time, 5 V step, 145 mA",
            0.9,
            s.operating_time_s.map_or(f64::NAN, |t| t * 1e3),
            "ms",
            &format!(
                "{}; Sect. 4; static magnetic map (no eddy currents: a lower bound)",
                tag("operating_time_s")
            ),
        ),
        row(
            "operating time, 5 V step, 145 mA, eddy-current transient",
            0.9,
            eval.transient
                .as_ref()
                .and_then(|t| t.operating_time_s)
                .map_or(f64::NAN, |t| t * 1e3),
            "ms",
            &format!(
                "{}; Sect. 4; with eddy currents (design transient section)",
                tag("operating_time_transient_s")
            ),
        ),
        row(
            "stroke reduction (3 sigma), SAS vs DSA",
            52.0,
            s.stroke_reduction_pct,
            "%",
            &format!("{}; Table 6 (51.2 / 48.1 / 56.6 %)", tag("stroke_reduction")),
        ),
        row(
            "NRPE reduction (3 sigma), SAS vs DSA",
            39.2,
            s.nrpe_reduction_pct,
            "%",
            "prediction; Table 5 (35.2 / 40.7 / 41.8 %, mid-range shown); carriage spectra modelled",
        ),
        row(
            "120 Hz RRO current ratio",
            60.0,
            s.current_120hz_ratio,
            "",
            "prediction; Sect. 4.2",
        ),
    ]
}

/// Fig. 12: the 2f / f amplitude ratio of the sine response (the paper gives no amplitude).
fn sine_row(sine: &SineResponse) -> PaperRow {
    let ratio = if sine.amplitude_at_f_m > 0.0 {
        sine.amplitude_at_2f_m / sine.amplitude_at_f_m
    } else {
        f64::INFINITY
    };
    PaperRow {
        quantity: format!(
            "Fig. 12: motion at twice the {} Hz drive (2f / f amplitude)",
            sine.frequency_hz
        ),
        paper: "at 2f only".into(),
        paper_value: None,
        computed: ratio,
        unit: "".into(),
        relative_error: None,
        note: format!(
            "prediction; 2f amplitude {:.3} um at {:.4} A (Fig. 12's amplitude is not given)",
            sine.amplitude_at_2f_m * 1e6,
            sine.amplitude_a
        ),
    }
}

/// Table 4's required contact force (> 0.030 N), met or not.
fn required_force_row(s: &Summary) -> PaperRow {
    PaperRow {
        quantity: "required contact force".into(),
        paper: "> 0.030".into(),
        paper_value: None,
        computed: s.contact_force_n,
        unit: "N".into(),
        relative_error: None,
        note: if s.contact_force_n > 0.03 {
            "met (Table 4)".into()
        } else {
            "NOT met (Table 4)".into()
        },
    }
}

/// The section's blocks: an explanatory paragraph and the table.
pub fn calibration_blocks(eval: &Evaluation, g0_um: f64) -> Vec<Block> {
    let rows = paper_rows(eval, g0_um);
    let fmt = |v: f64| {
        if v.is_finite() {
            format!("{v:.4}")
        } else {
            "n/a".into()
        }
    };
    let fitted = &eval.fitted_targets;
    let para = if fitted.is_empty() {
        "Every number the paper gives about its prototype, against this design. This file is not \
         calibrated: its dimensions are assumptions (geometries/prototype.toml), so the errors \
         show how far the reconstruction is from the built device."
            .to_string()
    } else {
        format!(
            "Every number the paper gives about its prototype, against this design. This file was \
             calibrated on {} (rows marked FITTED; `stiffact calibrate`, validation/design.md); \
             every other row is a prediction made without further fitting.",
            fitted.join(", ")
        )
    };
    vec![
        Block::Paragraph(para),
        Block::Table {
            caption: "Paper vs computed".into(),
            headers: [
                "quantity",
                "paper",
                "computed",
                "unit",
                "rel. error",
                "note",
            ]
            .iter()
            .map(|s| s.to_string())
            .collect(),
            rows: rows
                .iter()
                .map(|r| {
                    vec![
                        r.quantity.clone(),
                        r.paper.clone(),
                        fmt(r.computed),
                        r.unit.clone(),
                        r.relative_error
                            .map_or("-".into(), |e| format!("{:+.1} %", 100.0 * e)),
                        r.note.clone(),
                    ]
                })
                .collect(),
        },
    ]
}
