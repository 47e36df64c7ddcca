//! The one-screen summary of a [`ServoEvaluation`] (what `stiffact servo --json` prints).
//! Files and plots are written by `crate::report::servo_files`.

use super::evaluate::{NoiseTable, ServoEvaluation};
use serde::Serialize;

/// One row of the `--json` summary's `dsa` array.
#[derive(Debug, Clone, Serialize)]
pub struct DsaSummary {
    /// First-mode frequency, Hz.
    pub f1_hz: f64,
    /// True when every closed-loop pole has a negative real part.
    pub closed_loop_stable: bool,
    /// Smallest upper gain margin, dB (`None`: no phase crossover).
    pub gain_margin_db: Option<f64>,
    /// Smallest phase margin over the gain crossovers, deg (`None`: no crossover).
    pub phase_margin_deg: Option<f64>,
    /// Frequency of that gain crossover, Hz.
    pub gain_crossover_hz: Option<f64>,
    /// Frequency of that phase crossover, Hz.
    pub phase_crossover_hz: Option<f64>,
    /// Fig. 7: RMS of y_m over its value at `f1_reference_hz`.
    pub ym_rms_normalized: f64,
    /// Peak-gain reading of Fig. 7 (extra; see `validation/servo.md`).
    pub ym_peak_normalized: f64,
    /// Fig. 8: 1 / |P_v| at the RRO frequency over its value at `f1_reference_hz`.
    pub stiffness_120hz_normalized: f64,
}

/// The `--json` summary's `sas` object.
#[derive(Debug, Clone, Serialize)]
pub struct SasSummary {
    /// True when every closed-loop pole has a negative real part.
    pub closed_loop_stable: bool,
    /// Smallest upper gain margin, dB (`None`: no phase crossover).
    pub gain_margin_db: Option<f64>,
    /// Smallest phase margin over the gain crossovers, deg (`None`: no crossover).
    pub phase_margin_deg: Option<f64>,
    /// Frequency of that gain crossover, Hz.
    pub gain_crossover_hz: Option<f64>,
    /// Frequency of that phase crossover, Hz.
    pub phase_crossover_hz: Option<f64>,
    /// The 120 Hz RRO current ratio (the paper: 60).
    pub rro_current_ratio: f64,
}

/// What `stiffact servo --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct ServoSummary {
    /// The dual-stage sweep.
    pub dsa: Vec<DsaSummary>,
    /// The SAS loop.
    pub sas: SasSummary,
    /// Tables 5, 6 (3 sigma, m) and reduction ratios (%), configured spectra.
    pub tables_5_6: NoiseTable,
    /// Gain `K` of Eq. 1 used.
    pub k_estimator: f64,
    /// The reading of Eq. 11 used.
    pub eq11: super::models::Eq11Form,
}

/// The summary of an evaluation.
pub fn summary(e: &ServoEvaluation) -> ServoSummary {
    ServoSummary {
        dsa: e
            .dsa
            .iter()
            .map(|p| DsaSummary {
                f1_hz: p.f1_hz,
                closed_loop_stable: p.closed_loop_stable,
                gain_margin_db: p.gain_margin_db,
                phase_margin_deg: p.phase_margin_deg,
                gain_crossover_hz: p.gain_crossover_hz,
                phase_crossover_hz: p.phase_crossover_hz,
                ym_rms_normalized: p.ym_rms_normalized,
                ym_peak_normalized: p.ym_peak_normalized,
                stiffness_120hz_normalized: p.stiffness_120hz_normalized,
            })
            .collect(),
        sas: SasSummary {
            closed_loop_stable: e.sas.closed_loop_stable,
            gain_margin_db: e.sas.gain_margin_db,
            phase_margin_deg: e.sas.phase_margin_deg,
            gain_crossover_hz: e.sas.gain_crossover_hz,
            phase_crossover_hz: e.sas.phase_crossover_hz,
            rro_current_ratio: e.sas.rro_current_ratio,
        },
        tables_5_6: e.noise.clone(),
        k_estimator: e.config.k_estimator,
        eq11: e.config.eq11,
    }
}
