//! Validation cases of the servo stage (documented in `validation/servo.md`): closed forms
//! first (H2 norms, textbook margins, Lyapunov versus quadrature), then the paper's printed
//! numbers within their printed rounding.

use super::evaluate::{evaluate, ServoConfig, ServoEvaluation};
use super::loops::{DsaLoop, IN_D, OUT_YM};
use super::margins::margins;
use super::quad::h2_squared_by_quadrature;
use super::tf::{log_grid_hz, ModeTerm, Section, Tf};
use crate::case::CaseResult;
use num_complex::Complex64;
use serde::Deserialize;
use std::f64::consts::PI;

const PAPER: &str = "the paper, Sect. 2 / 4.2";

/// The reference file, compiled in so `stiffact validate` needs no working directory.
const REFERENCE_TOML: &str = include_str!("../../validation/servo/paper_reference.toml");

/// One printed number with its tolerance (absolute) and the rule behind the tolerance.
#[derive(Debug, Clone, Deserialize)]
struct Ref {
    value: f64,
    tolerance: f64,
    #[allow(dead_code)]
    rule: String,
    #[serde(default)]
    f1_hz: Option<f64>,
    /// When given: the printed value stands for the interval [lo, hi) (rounding), checked as
    /// its centre +- half its width.
    #[serde(default)]
    lo: Option<f64>,
    #[serde(default)]
    hi: Option<f64>,
}

/// `validation/servo/paper_reference.toml`.
#[derive(Debug, Clone, Deserialize)]
struct PaperReference {
    dsa_f1_hz: Vec<f64>,
    dsa_gain_margin_db: Ref,
    dsa_phase_margin_deg: Ref,
    dsa_crossover_hz: Ref,
    sas_gain_margin_db: Ref,
    sas_phase_margin_deg: Ref,
    sas_crossover_hz: Ref,
    rro_current_ratio: Ref,
    fig8_stiffness_normalized: Ref,
    fig7_ym_rms_normalized: Ref,
    table5_nrpe_reduction_percent: Ref,
    table6_stroke_reduction_percent: Ref,
}

fn reference() -> Result<PaperReference, String> {
    toml::from_str(REFERENCE_TOML).map_err(|e| e.to_string())
}

fn failed(case: &str, why: &str) -> CaseResult {
    CaseResult::absolute(case, why, "evaluation", 0.0, f64::NAN, 0.0)
}

fn check(case: &str, source: &str, quantity: &str, r: &Ref, computed: f64) -> CaseResult {
    match (r.lo, r.hi) {
        (Some(lo), Some(hi)) => CaseResult::absolute(
            case,
            source,
            &format!("{quantity}, printed {} = [{lo}, {hi})", r.value),
            0.5 * (lo + hi),
            computed,
            0.5 * (hi - lo),
        ),
        _ => CaseResult::absolute(case, source, quantity, r.value, computed, r.tolerance),
    }
}

fn closed_form_cases() -> Vec<CaseResult> {
    let mut out = Vec::new();
    let g1 = Tf::Cascade {
        gain: 1.0,
        sections: vec![Section::first_order(0.0, 1.0, 1.0, 1.0)],
    };
    let h = g1
        .to_state_space(1.0e3)
        .and_then(|s| s.h2_norm_squared(0, 0))
        .unwrap_or(f64::NAN);
    out.push(CaseResult::absolute(
        "servo/h2-first-order",
        "closed form: ||1/(s+1)||_2^2 = 1/2",
        "H2 norm squared (1/s)",
        0.5,
        h,
        1e-12,
    ));
    let (w, z) = (2.0 * PI * 930.0, 0.05);
    let g2 = Tf::Modal {
        modes: vec![ModeTerm {
            omega: w,
            zeta: z,
            residue: 1.0,
        }],
    };
    let h = g2
        .to_state_space(super::loops::OMEGA0)
        .and_then(|s| s.h2_norm_squared(0, 0))
        .unwrap_or(f64::NAN);
    out.push(CaseResult::relative(
        "servo/h2-second-order",
        "closed form: ||1/(s^2+2 zeta w s+w^2)||_2^2 = 1/(4 zeta w^3)",
        "H2 norm squared (s^3), 930 Hz, zeta 0.05",
        1.0 / (4.0 * z * w.powi(3)),
        h,
        1e-10,
    ));
    let l = |om: f64| {
        let s = Complex64::new(0.0, om);
        2.0 / (s * (s + 1.0) * (s + 2.0))
    };
    let m = margins(&l, &log_grid_hz(1e-3, 10.0, 50));
    out.push(CaseResult::absolute(
        "servo/margin-textbook",
        "closed form: L = 2/(s(s+1)(s+2)), GM = 20 log10 3",
        "gain margin (dB)",
        20.0 * 3f64.log10(),
        m.gain_margin_db.unwrap_or(f64::NAN),
        1e-9,
    ));
    out.push(CaseResult::absolute(
        "servo/margin-textbook-wpc",
        "closed form: phase crossover at sqrt(2) rad/s",
        "phase crossover (rad/s)",
        2f64.sqrt(),
        m.phase_crossover_hz.map_or(f64::NAN, |f| 2.0 * PI * f),
        1e-9,
    ));
    if let Ok(dsa) = DsaLoop::paper(90.0, 0.5, 1.0) {
        let lyap = dsa
            .closed_loop(None)
            .and_then(|c| c.h2_norm_squared(OUT_YM, IN_D))
            .unwrap_or(f64::NAN);
        let quad = h2_squared_by_quadrature(&|om| dsa.ym_over_d(om), 1e-3, 1e7, 4000, 1e-10);
        out.push(CaseResult::relative(
            "servo/lyapunov-vs-quadrature",
            "verification: Gramian versus adaptive Simpson of |y_m/d|^2, f1 = 90 Hz",
            "||y_m/d||_2^2",
            quad,
            lyap,
            1e-6,
        ));
    }
    out
}

/// The paper's numbers with their printed rounding (`validation/servo/paper_reference.toml`);
/// evaluated with the default configuration on a short f1 sweep.
fn paper_cases() -> Vec<CaseResult> {
    paper_cases_with_k(ServoConfig::default().k_estimator)
}

/// `paper_cases` with the unprinted gain K of Eq. 1 set to `k` (the tests prove that a wrong
/// K fails them).
pub fn paper_cases_with_k(k: f64) -> Vec<CaseResult> {
    let r = match reference() {
        Ok(r) => r,
        Err(e) => return vec![failed("servo/reference-file", &e)],
    };
    let fig8_f1 = r.fig8_stiffness_normalized.f1_hz.unwrap_or(400.0);
    let mut sweep = r.dsa_f1_hz.clone();
    sweep.push(fig8_f1);
    let cfg = ServoConfig {
        f1_sweep_hz: sweep,
        damping_study: vec![],
        k_estimator: k,
        ..ServoConfig::default()
    };
    let e = match evaluate(&cfg) {
        Ok(e) => e,
        Err(err) => {
            return vec![failed(
                "servo/evaluate",
                &format!("evaluation failed: {err}"),
            )]
        }
    };
    let mut out = dsa_cases(&r, &e);
    out.extend(sas_cases(&r, &e));
    let p8 = e.dsa.iter().find(|p| p.f1_hz == fig8_f1);
    out.push(check(
        &format!("servo/fig8-stiffness-{fig8_f1}"),
        "the paper, Fig. 8",
        "normalised 1/|P_v(j 2 pi 120)|",
        &r.fig8_stiffness_normalized,
        p8.map_or(f64::NAN, |p| p.stiffness_120hz_normalized),
    ));
    out
}

/// The dual-stage loop at each of the paper's f1: stable, and its margins and crossover.
fn dsa_cases(r: &PaperReference, e: &ServoEvaluation) -> Vec<CaseResult> {
    let nan = |v: Option<f64>| v.unwrap_or(f64::NAN);
    let mut out = Vec::new();
    for p in e.dsa.iter().filter(|p| r.dsa_f1_hz.contains(&p.f1_hz)) {
        let f1 = p.f1_hz;
        out.push(CaseResult::absolute(
            &format!("servo/dsa-stable-f1-{f1}"),
            "closed-loop poles of Eq. 1's loop",
            "unstable closed-loop poles (count)",
            0.0,
            p.margins.unstable_pole_count as f64,
            0.0,
        ));
        out.push(check(
            &format!("servo/dsa-gm-f1-{f1}"),
            PAPER,
            "gain margin (dB)",
            &r.dsa_gain_margin_db,
            nan(p.gain_margin_db),
        ));
        out.push(check(
            &format!("servo/dsa-pm-f1-{f1}"),
            PAPER,
            "phase margin (deg)",
            &r.dsa_phase_margin_deg,
            nan(p.phase_margin_deg),
        ));
        out.push(check(
            &format!("servo/dsa-crossover-f1-{f1}"),
            PAPER,
            "0 dB crossover (Hz)",
            &r.dsa_crossover_hz,
            nan(p.gain_crossover_hz),
        ));
    }
    out
}

/// The SAS loop's margins, crossover and 120 Hz current ratio.
fn sas_cases(r: &PaperReference, e: &ServoEvaluation) -> Vec<CaseResult> {
    let nan = |v: Option<f64>| v.unwrap_or(f64::NAN);
    let mut out = Vec::new();
    let s = &e.sas;
    let sas_src = "the paper, Sect. 4.2 (Eq. 11 corrected)";
    out.push(check(
        "servo/sas-gm",
        sas_src,
        "SAS gain margin (dB)",
        &r.sas_gain_margin_db,
        nan(s.gain_margin_db),
    ));
    out.push(check(
        "servo/sas-pm",
        sas_src,
        "SAS phase margin (deg)",
        &r.sas_phase_margin_deg,
        nan(s.phase_margin_deg),
    ));
    out.push(check(
        "servo/sas-crossover",
        sas_src,
        "SAS 0 dB crossover (Hz)",
        &r.sas_crossover_hz,
        nan(s.gain_crossover_hz),
    ));
    out.push(check(
        "servo/sas-rro-current-ratio",
        "the paper, Sect. 4.2 (rigid-body reference)",
        "120 Hz current ratio SAS / typical VCM",
        &r.rro_current_ratio,
        s.rro_current_ratio,
    ));
    out
}

/// All servo validation cases (fast: well under a second in a dev build).
pub fn validation_cases() -> Vec<CaseResult> {
    let mut v = closed_form_cases();
    v.extend(paper_cases());
    v
}

/// Paper numbers this implementation does NOT reproduce within printed rounding, for the
/// record (explained in `validation/servo.md`); `pass` is whatever the comparison gives.
pub fn known_differences() -> Vec<CaseResult> {
    let r = match reference() {
        Ok(r) => r,
        Err(e) => return vec![failed("servo/reference-file", &e)],
    };
    let f7 = r.fig7_ym_rms_normalized.f1_hz.unwrap_or(400.0);
    let cfg = ServoConfig {
        f1_sweep_hz: vec![90.0, f7],
        damping_study: vec![],
        ..ServoConfig::default()
    };
    let e = match evaluate(&cfg) {
        Ok(e) => e,
        Err(err) => {
            return vec![failed(
                "servo/evaluate",
                &format!("evaluation failed: {err}"),
            )]
        }
    };
    let p7 = e.dsa.iter().find(|p| p.f1_hz == f7);
    vec![
        check(
            &format!("servo/fig7-stroke-{f7}"),
            "the paper, Fig. 7",
            "normalised RMS y_m (white d)",
            &r.fig7_ym_rms_normalized,
            p7.map_or(f64::NAN, |p| p.ym_rms_normalized),
        ),
        check(
            &format!("servo/fig7-peak-reading-{f7}"),
            "the paper, Fig. 7, read as the peak of |y_m/d| (Fig. 6) instead of the RMS",
            "normalised peak |y_m/d|",
            &r.fig7_ym_rms_normalized,
            p7.map_or(f64::NAN, |p| p.ym_peak_normalized),
        ),
        check(
            "servo/table5-nrpe-reduction",
            "the paper, Table 5 (measured spectra unpublished); model spectra, zeta 0.05",
            "NRPE reduction (%)",
            &r.table5_nrpe_reduction_percent,
            e.noise.nrpe_reduction_percent,
        ),
        check(
            "servo/table6-stroke-reduction",
            "the paper, Table 6 (measured spectra unpublished); model spectra, zeta 0.05",
            "stroke reduction (%)",
            &r.table6_stroke_reduction_percent,
            e.noise.stroke_reduction_percent,
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    // The gated cases run once in `cargo test`, with every stage's: the integration test
    // `design::every_validation_case_of_every_stage_passes`.

    #[test]
    fn reference_file_parses_and_known_differences_are_reported() {
        assert!(reference().is_ok());
        let d = known_differences();
        assert_eq!(d.len(), 4);
        // Fig. 7 (RMS) is a recorded difference: it must stay visible, not silently pass;
        // its peak-gain reading does agree.
        assert!(d[0].computed.is_finite() && !d[0].pass, "{:?}", d[0]);
        assert!(d[1].pass, "{:?}", d[1]);
    }

    fn failing(k: f64) -> Vec<String> {
        paper_cases_with_k(k)
            .into_iter()
            .filter(|c| !c.pass)
            .map(|c| c.case)
            .collect()
    }

    #[test]
    fn a_wrong_estimator_gain_k_fails_the_printed_margins_and_crossover() {
        // K = 1 (the documented choice) passes; K = 0 (no estimator) and K = 1.5 used to pass
        // the old +-500 Hz / +-1 deg bands and must fail the tightened ones.
        assert!(failing(1.0).is_empty(), "{:?}", failing(1.0));
        for k in [0.0, 1.5] {
            let f = failing(k);
            assert!(
                f.iter()
                    .any(|c| c.starts_with("servo/dsa-pm") || c.starts_with("servo/dsa-crossover")),
                "K = {k} passes every DSA case"
            );
        }
    }
}
