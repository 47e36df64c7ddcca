//! Design-level validation (documented in `validation/design.md`).
//!
//! Gated: the calibrated prototype (`geometries/prototype-calibrated.toml`), run through the
//! whole loop, reproduces the three paper numbers it was calibrated on within what their
//! printed precision and our measured numerical error support: the Eq. 10 contact force
//! 1.24 N at 0.15 A within 2 % (printed to 0.4 %; the design loop's map interpolation and mesh
//! differ from the calibration's direct solves by 1.4 %, measured), k = 5000 N/m and
//! f1 = 930 Hz within half a unit of their last printed digit (these do not involve the FEM).
//! A design that reads Eq. 10 differently, or a change anywhere in the magnetics or the
//! mechanics chain, fails them (`calibrated_cases` is tested with the other readings). The
//! old gate, the > 30 mN requirement of Table 4, passed by a factor of 40 and could not fail. For the record only (`known_differences`): the
//! paper's 1.24 N at 0.15 A (Eq. 10 estimate), 0.9 ms operating time at 145 mA and the 930 Hz
//! activated resonance, which depend on dimensions the paper does not give. The points of the
//! paper's Fig. 13 are not published as numbers and could not be used.

use super::evaluate::{evaluate, EvalOptions, Evaluation};
use crate::case::CaseResult;

/// The bundled prototype geometry (compiled in, so the check needs no working directory).
pub const PROTOTYPE_TOML: &str = include_str!("../../geometries/prototype.toml");

/// Test fixture: the bundled prototype on its hand-tuned mesh (without the `refine` and
/// `target_error` keys it adapts with, and `adapt = false`) and a `[design]` section of linear
/// elements at `mesh_scale`: fast, and the properties the tests check hold on any mesh.
#[cfg(test)]
pub(crate) fn coarse_prototype(mesh_scale: f64) -> super::input::DesignInput {
    let text: String = PROTOTYPE_TOML
        .lines()
        .filter(|l| !l.starts_with("refine = ") && !l.starts_with("target_error = "))
        .map(|l| format!("{l}\n"))
        .collect();
    assert!(text.len() < PROTOTYPE_TOML.len());
    let text = text.replacen("\n[mesh]\n", "\n[mesh]\nadapt = false\n", 1);
    let text = format!("{text}\n[design]\nelement_order = \"linear\"\nmesh_scale = {mesh_scale}\n");
    super::input::DesignInput::from_table(text.parse().unwrap(), "prototype.toml").unwrap()
}

const SOURCE: &str = "paper Table 4 / Sect. 4";

/// Evaluates the prototype with a mesh coarsened by `mesh_scale` (study options).
pub fn prototype_evaluation(
    mesh_scale: crate::geometry::MeshScale,
) -> Result<Evaluation, crate::Error> {
    let mut raw: toml::Table = PROTOTYPE_TOML
        .parse()
        .map_err(|e: toml::de::Error| crate::Error::Validation(format!("prototype.toml: {e}")))?;
    let design = raw
        .entry("design")
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    if let Some(t) = design.as_table_mut() {
        t.insert("mesh_scale".into(), toml::Value::Float(mesh_scale.get()));
    }
    let input = super::input::DesignInput::from_table(raw, "geometries/prototype.toml")?;
    evaluate(
        &input,
        PROTOTYPE_TOML.as_bytes(),
        EvalOptions::STUDY,
        None,
        &|_| {},
    )
}

/// The calibrated prototype (compiled in).
pub const CALIBRATED_TOML: &str = include_str!("../../geometries/prototype-calibrated.toml");

/// Evaluates the calibrated prototype with a mesh coarsened by `mesh_scale` (study options).
pub fn calibrated_evaluation(mesh_scale: f64) -> Result<Evaluation, crate::Error> {
    let mut raw: toml::Table = CALIBRATED_TOML.parse().map_err(|e: toml::de::Error| {
        crate::Error::Validation(format!("prototype-calibrated.toml: {e}"))
    })?;
    let design = raw
        .entry("design")
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    if let Some(t) = design.as_table_mut() {
        t.insert("mesh_scale".into(), toml::Value::Float(mesh_scale));
    }
    let input = super::input::DesignInput::from_table(raw, "geometries/prototype-calibrated.toml")?;
    evaluate(
        &input,
        CALIBRATED_TOML.as_bytes(),
        EvalOptions::STUDY,
        None,
        &|_| {},
    )
}

/// Relative band of the gated contact force: the printed 1.24 (0.4 %) plus the measured
/// difference between the design loop (map interpolation, mesh x2) and the calibration's direct
/// solves (validation/design.md section 6).
pub const CONTACT_FORCE_BAND: f64 = 0.02;

/// The gated cases for computed (contact force N, k N/m, f1 Hz).
pub fn calibrated_cases(force_n: f64, k_n_per_m: f64, f1_hz: f64) -> Vec<CaseResult> {
    let src = "paper Sect. 4 / 4.1 (calibrated prototype)";
    vec![
        CaseResult::relative(
            "design/calibrated-contact-force",
            src,
            "contact force at 0.15 A, Eq. 10 at z = 62.4 um (N)",
            1.24,
            force_n,
            CONTACT_FORCE_BAND,
        ),
        CaseResult::absolute(
            "design/calibrated-spring-k",
            src,
            "out-of-plane spring stiffness (N/m), printed 5,000",
            5000.0,
            k_n_per_m,
            0.5,
        ),
        CaseResult::absolute(
            "design/calibrated-f1",
            src,
            "engaged first resonance (Hz), printed 930",
            930.0,
            f1_hz,
            0.5,
        ),
    ]
}

/// Gated design cases.
pub fn validation_cases() -> Vec<CaseResult> {
    match calibrated_evaluation(2.0) {
        Ok(e) => calibrated_cases(
            e.summary.contact_force_n,
            e.mechanics.stiffness_used_n_per_m,
            e.summary.f1_hz,
        ),
        Err(_) => calibrated_cases(f64::NAN, f64::NAN, f64::NAN),
    }
}

/// The paper's prototype numbers against the bundled reconstruction (not gated).
pub fn known_differences() -> Vec<CaseResult> {
    let e = match prototype_evaluation(crate::geometry::MeshScale::ONE) {
        Ok(e) => e,
        Err(err) => {
            return vec![CaseResult::absolute(
                "design/prototype",
                SOURCE,
                &format!("evaluation failed: {err}"),
                0.0,
                f64::NAN,
                0.0,
            )]
        }
    };
    let s = &e.summary;
    vec![
        CaseResult::relative(
            "design/prototype-contact-force",
            "paper Sect. 4.1 (Eq. 10 estimate)",
            "contact force at 0.15 A (N)",
            1.24,
            s.contact_force_n,
            0.1,
        ),
        CaseResult::relative(
            "design/prototype-operating-time",
            "paper Sect. 4 (0.9 ms at 145 mA)",
            "operating time (s)",
            0.9e-3,
            s.operating_time_s.unwrap_or(f64::NAN),
            0.1,
        ),
        CaseResult::relative(
            "design/prototype-f1",
            "paper Sect. 4.1, Fig. 15",
            "activated carriage resonance (Hz)",
            930.0,
            s.f1_hz,
            0.1,
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gated_cases_fail_for_the_other_eq10_readings_and_the_uncalibrated_values() {
        // The values the other readings give for the calibrated file (8.19 / 8.38 N, report
        // table), the uncalibrated prototype's k and f1 (5273 N/m, 1507 Hz): each fails.
        let pass = |f, k, f1| calibrated_cases(f, k, f1).iter().all(|c| c.pass);
        assert!(pass(1.2245, 5000.006, 929.9997));
        assert!(!pass(8.19, 5000.0, 930.0));
        assert!(!pass(1.24 * 1.03, 5000.0, 930.0));
        assert!(!pass(1.24, 5273.0, 930.0));
        assert!(!pass(1.24, 5000.0, 1507.0));
        assert!(!pass(1.24, 5000.0, 931.0));
        assert!(!pass(f64::NAN, 5000.0, 930.0));
    }
}
