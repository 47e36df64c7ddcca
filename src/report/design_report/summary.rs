//! The report's summary: the requirement verdicts (`requirements.csv`), the headline numbers
//! with their bounds and what each depends on.

use super::{f1_note, opt_with_bound, readable, readable_opt, with_bound};
use crate::design::evaluate::Evaluation;
use crate::report::data::{col, Table};
use crate::report::html::{kv, table, Block};
use crate::report::section::SectionOutput;
use crate::report::ReportError;

/// Summary and verdicts.
pub(super) fn summary_section(eval: &Evaluation) -> Result<SectionOutput, ReportError> {
    let mut out = SectionOutput::new("Summary");
    out.table("requirements.csv", &requirements_table(eval))?;
    out.block(Block::Paragraph(
        "Headline numbers: the carriage's first resonance with the stiffness actuator engaged, the contact force, \
         the operating time, and what the secondary-actuator servo (SAS) gains over the conventional dual-stage \
         loop (DSA) for this design. Forces are for the full revolution of the axisymmetric model."
            .into(),
    ));
    out.block(kv("", headline_rows(eval)));
    out.block(table(
        "Requirement verdicts: the limit used and its basis (paper: Table 4; physical: needed for the device to work; \
         convention: servo practice, not from the paper; file: the file's [requirements] section), and the file values \
         that move each value most (from the model's structure)",
        &["requirement", "value", "limit", "unit", "verdict", "basis", "source", "moved most by"],
        verdict_rows(eval),
    ));
    out.block(dependencies(eval));
    Ok(out)
}

/// The requirement verdicts for people: one row per requirement with the file values that
/// move it most.
fn verdict_rows(eval: &Evaluation) -> Vec<Vec<String>> {
    eval.requirements
        .iter()
        .map(|r| {
            let (value, limit, unit) = r.for_display();
            vec![
                r.name.clone(),
                readable(value),
                format!("{} {}", r.bound.symbol(), readable(limit)),
                unit.to_string(),
                if r.pass { "pass".into() } else { "FAIL".into() },
                crate::format::spelling(&r.basis),
                r.source.clone(),
                r.depends_on.join(", "),
            ]
        })
        .collect()
}

/// `requirements.csv`: one row per requirement.
fn requirements_table(eval: &Evaluation) -> Table {
    use crate::design::requirements::Bound;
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
            crate::format::spelling(&r.basis).into(),
            r.source.as_str().into(),
        ]);
    }
    t
}

/// The headline numbers with their bounds.
fn headline_rows(eval: &Evaluation) -> Vec<(&'static str, String)> {
    let s = &eval.summary;
    let mut rows = vec![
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
            "coil fill factor, bare copper over window (-)",
            readable_opt(s.coil_fill_factor),
        ),
    ];
    rows.extend(servo_headline_rows(s));
    rows
}

/// The headline numbers of the servo: what the SAS gains over the DSA, and both margins.
fn servo_headline_rows(s: &crate::design::evaluate::Summary) -> Vec<(&'static str, String)> {
    vec![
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
    ]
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
