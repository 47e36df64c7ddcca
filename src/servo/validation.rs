//! Validation cases of the servo stage (documented in `validation/servo.md`): closed forms
//! first (H2 norms, textbook margins, Lyapunov versus quadrature), then the paper's printed
//! numbers within their printed rounding.

use super::evaluate::{evaluate, ServoConfig};
use super::loops::{DsaLoop, IN_D, OUT_YM};
use super::margins::margins;
use super::quad::h2_squared_by_quadrature;
use super::tf::{log_grid_hz, ModeTerm, Section, Tf};
use crate::validation::CaseResult;
use num_complex::Complex64;
use std::f64::consts::PI;

const PAPER: &str = "the paper, Sect. 2 / 4.2";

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

/// The paper's numbers with their printed rounding; evaluated with the default configuration
/// on a short f1 sweep.
fn paper_cases() -> Vec<CaseResult> {
    let cfg = ServoConfig {
        f1_sweep_hz: vec![90.0, 210.0, 330.0, 400.0, 450.0],
        damping_study: vec![],
        ..ServoConfig::default()
    };
    let e = match evaluate(&cfg) {
        Ok(e) => e,
        Err(err) => {
            return vec![CaseResult::absolute(
                "servo/evaluate",
                &format!("evaluation failed: {err}"),
                "evaluation",
                0.0,
                f64::NAN,
                0.0,
            )]
        }
    };
    let nan = |v: Option<f64>| v.unwrap_or(f64::NAN);
    let mut out = Vec::new();
    for p in e.dsa.iter().filter(|p| p.f1_hz != 400.0) {
        let f1 = p.f1_hz;
        out.push(CaseResult::absolute(
            &format!("servo/dsa-stable-f1-{f1}"),
            "closed-loop poles of Eq. 1's loop",
            "unstable closed-loop poles (count)",
            0.0,
            p.margins.unstable_pole_count as f64,
            0.0,
        ));
        out.push(CaseResult::absolute(
            &format!("servo/dsa-gm-f1-{f1}"),
            PAPER,
            "gain margin (dB), printed 20",
            20.0,
            nan(p.gain_margin_db),
            0.5,
        ));
        out.push(CaseResult::absolute(
            &format!("servo/dsa-pm-f1-{f1}"),
            PAPER,
            "phase margin (deg), printed 78",
            78.0,
            nan(p.phase_margin_deg),
            1.0,
        ));
        out.push(CaseResult::absolute(
            &format!("servo/dsa-crossover-f1-{f1}"),
            PAPER,
            "0 dB crossover (Hz), printed 4 kHz",
            4000.0,
            nan(p.gain_crossover_hz),
            500.0,
        ));
    }
    let s = &e.sas;
    out.push(CaseResult::absolute(
        "servo/sas-gm",
        "the paper, Sect. 4.2 (Eq. 11 corrected)",
        "SAS gain margin (dB), printed 19.8",
        19.8,
        nan(s.gain_margin_db),
        0.05,
    ));
    out.push(CaseResult::absolute(
        "servo/sas-pm",
        "the paper, Sect. 4.2 (Eq. 11 corrected)",
        "SAS phase margin (deg), printed 70",
        70.0,
        nan(s.phase_margin_deg),
        0.5,
    ));
    out.push(CaseResult::absolute(
        "servo/sas-crossover",
        "the paper, Sect. 4.2",
        "SAS 0 dB crossover (Hz), printed 4 kHz",
        4000.0,
        nan(s.gain_crossover_hz),
        500.0,
    ));
    out.push(CaseResult::absolute(
        "servo/sas-rro-current-ratio",
        "the paper, Sect. 4.2 (rigid-body reference)",
        "120 Hz current ratio, printed 60 (one significant figure)",
        60.0,
        s.rro_current_ratio,
        5.0,
    ));
    if let Some(p) = e.dsa.iter().find(|p| p.f1_hz == 400.0) {
        out.push(CaseResult::absolute(
            "servo/fig8-stiffness-400",
            "the paper, Fig. 8 ('approximately 10 times')",
            "normalised 1/|P_v(j 2 pi 120)| at f1 = 400 Hz (one significant figure)",
            10.0,
            p.stiffness_120hz_normalized,
            5.0,
        ));
    }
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
    let cfg = ServoConfig {
        f1_sweep_hz: vec![90.0, 400.0],
        damping_study: vec![],
        ..ServoConfig::default()
    };
    let Ok(e) = evaluate(&cfg) else {
        return vec![];
    };
    let mut out = Vec::new();
    if let Some(p) = e.dsa.iter().find(|p| p.f1_hz == 400.0) {
        out.push(CaseResult::absolute(
            "servo/fig7-stroke-400",
            "the paper, Fig. 7 ('approximately half')",
            "normalised RMS y_m at f1 = 400 Hz (one significant figure)",
            0.5,
            p.ym_rms_normalized,
            0.05,
        ));
    }
    out.push(CaseResult::absolute(
        "servo/table5-nrpe-reduction",
        "the paper, Table 5 (measured spectra, unpublished); model spectra, zeta 0.05",
        "NRPE reduction (%), printed 35.2-41.8",
        39.2,
        e.noise.nrpe_reduction_percent,
        3.5,
    ));
    out.push(CaseResult::absolute(
        "servo/table6-stroke-reduction",
        "the paper, Table 6 (measured spectra, unpublished); model spectra, zeta 0.05",
        "stroke reduction (%), printed 48.1-56.6, 52 on average",
        52.0,
        e.noise.stroke_reduction_percent,
        4.5,
    ));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_servo_validation_cases_pass() {
        let cases = validation_cases();
        assert!(cases.len() >= 20);
        let failed: Vec<_> = cases.iter().filter(|c| !c.pass).collect();
        assert!(failed.is_empty(), "{failed:#?}");
    }
}
