//! Carriage-vibration spectra (paper Fig. 15): measured tables read from CSV, or the default
//! model, white acceleration through the carriage's first mode (60 Hz with the stiffness
//! actuator suspended, 930 Hz engaged).

use super::models;
use super::tf::Tf;
use super::ServoError;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Most rows of a PSD table.
pub const MAX_PSD_ROWS: usize = crate::limits::files::PSD_ROWS.max_count();
/// Largest PSD file read, bytes.
pub const MAX_PSD_FILE_BYTES: u64 = crate::limits::files::PSD_BYTES.max as u64;
/// Largest displacement PSD accepted, m^2/Hz (100 um rms in a 1 Hz band).
pub const MAX_PSD_M2_PER_HZ: f64 = crate::limits::files::PSD_M2_PER_HZ.max;
/// Highest frequency of a PSD table, Hz.
pub const MAX_PSD_FREQUENCY_HZ: f64 = crate::limits::files::PSD_FREQUENCY_HZ.max;

/// A one-sided displacement PSD table: `psd_m2_per_hz[i]` (m^2/Hz) at `frequency_hz[i]` (Hz).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PsdTable {
    /// Frequencies, Hz, increasing.
    pub frequency_hz: Vec<f64>,
    /// One-sided PSD, m^2/Hz.
    pub psd_m2_per_hz: Vec<f64>,
}

impl PsdTable {
    /// Checks: at least two points, frequencies finite, > 0 and strictly increasing, PSD finite
    /// and >= 0.
    pub fn validate(&self, what: &str) -> Result<(), ServoError> {
        let bad = |problem: String| ServoError::Csv {
            path: what.into(),
            line: 0,
            problem,
        };
        if self.frequency_hz.len() != self.psd_m2_per_hz.len() || self.frequency_hz.len() < 2 {
            return Err(bad("need at least two (frequency, PSD) rows".into()));
        }
        if self.frequency_hz.len() > MAX_PSD_ROWS {
            return Err(bad(format!(
                "{} rows; at most {MAX_PSD_ROWS} are read",
                self.frequency_hz.len()
            )));
        }
        for (i, (&f, &p)) in self
            .frequency_hz
            .iter()
            .zip(&self.psd_m2_per_hz)
            .enumerate()
        {
            if !(f.is_finite() && f > 0.0 && p.is_finite() && p >= 0.0) {
                return Err(bad(format!("row {i}: frequency {f} Hz, PSD {p} m^2/Hz")));
            }
            if i > 0 && f <= self.frequency_hz[i - 1] {
                return Err(bad(format!("row {i}: frequencies must increase ({f} Hz)")));
            }
            if p > MAX_PSD_M2_PER_HZ {
                return Err(bad(format!(
                    "row {i}: PSD {p:e} m^2/Hz is above {MAX_PSD_M2_PER_HZ:e} m^2/Hz, i.e. more \
                     than 100 um rms in a single 1 Hz band (a thousand track pitches): no \
                     carriage vibrates so; is the unit m^2/Hz?"
                )));
            }
            if f > MAX_PSD_FREQUENCY_HZ {
                return Err(bad(format!(
                    "row {i}: frequency {f} Hz is above {MAX_PSD_FREQUENCY_HZ} Hz, beyond any \
                     HDD servo's sampling rate"
                )));
            }
        }
        Ok(())
    }

    /// Parses CSV text with two columns `frequency_hz, psd_m2_per_hz` (one-sided PSD in m^2/Hz).
    /// Lines that are empty or start with `#` are skipped, as is a first line that does not
    /// parse as numbers (a header).
    pub fn parse_csv(text: &str, what: &str) -> Result<Self, ServoError> {
        let mut t = PsdTable {
            frequency_hz: vec![],
            psd_m2_per_hz: vec![],
        };
        let mut seen_data = false;
        for (i, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let cols: Vec<&str> = line.split([',', ';', '\t']).map(str::trim).collect();
            let parsed: Option<(f64, f64)> = match cols.as_slice() {
                [f, p, ..] => f.parse().ok().zip(p.parse().ok()),
                _ => None,
            };
            match parsed {
                Some(_) if t.frequency_hz.len() == MAX_PSD_ROWS => {
                    return Err(ServoError::Csv {
                        path: what.into(),
                        line: i + 1,
                        problem: format!("more than {MAX_PSD_ROWS} rows"),
                    })
                }
                Some((f, p)) => {
                    seen_data = true;
                    t.frequency_hz.push(f);
                    t.psd_m2_per_hz.push(p);
                }
                None if !seen_data && t.frequency_hz.is_empty() => continue,
                None => {
                    return Err(ServoError::Csv {
                        path: what.into(),
                        line: i + 1,
                        problem: format!("expected 'frequency_hz, psd_m2_per_hz', got '{line}'"),
                    })
                }
            }
        }
        t.validate(what)?;
        Ok(t)
    }

    /// Reads [`PsdTable::parse_csv`] from a file (at most [`MAX_PSD_FILE_BYTES`]).
    pub fn read_csv(path: &Path) -> Result<Self, ServoError> {
        if let Ok(m) = std::fs::metadata(path) {
            if m.len() > MAX_PSD_FILE_BYTES {
                return Err(ServoError::Csv {
                    path: path.display().to_string(),
                    line: 0,
                    problem: format!(
                        "{} bytes; a PSD file is at most {MAX_PSD_FILE_BYTES} bytes",
                        m.len()
                    ),
                });
            }
        }
        let text = std::fs::read_to_string(path).map_err(|e| ServoError::Csv {
            path: path.display().to_string(),
            line: 0,
            problem: e.to_string(),
        })?;
        Self::parse_csv(&text, &path.display().to_string())
    }

    /// `int |h(f)|^2 psd(f) df` over the table by the trapezoidal rule; `gain2(f_hz)` is
    /// `|h(j 2 pi f)|^2`. Returns a variance in (output unit)^2.
    pub fn variance_through(&self, gain2: &impl Fn(f64) -> f64) -> f64 {
        let y: Vec<f64> = self
            .frequency_hz
            .iter()
            .zip(&self.psd_m2_per_hz)
            .map(|(&f, &p)| gain2(f) * p)
            .collect();
        self.frequency_hz
            .windows(2)
            .zip(y.windows(2))
            .map(|(f, y)| 0.5 * (y[0] + y[1]) * (f[1] - f[0]))
            .sum()
    }
}

/// A carriage mode used by the default spectrum model: frequency (Hz) and damping ratio.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CarriageMode {
    /// Mode frequency, Hz.
    pub f_hz: f64,
    /// Damping ratio.
    pub zeta: f64,
}

impl CarriageMode {
    /// Displacement per unit acceleration `1 / (s^2 + 2 zeta w s + w^2)`.
    pub fn tf(&self) -> Result<Tf, ServoError> {
        models::carriage_mode(self.f_hz, self.zeta)
    }
}

/// Absolute level of the model spectra (ratios do not depend on it).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SpectrumLevel {
    /// One-sided white acceleration PSD, (m/s^2)^2/Hz, the same for both states (same air flow).
    AccelerationPsd(f64),
    /// Scale the acceleration PSD so that the dual-stage NRPE (3 sigma, m) equals this value:
    /// an explicit calibration of the unpublished absolute level (default: Table 5, outer
    /// track, 13.91 nm). Only absolute nanometres depend on it, never the reduction ratios.
    CalibrateDsaNrpe3Sigma(f64),
}

/// The carriage-vibration spectra of both states.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VibrationSpectra {
    /// White acceleration through the carriage mode, actuator suspended (free) and engaged.
    Model {
        /// The carriage mode with the actuator suspended.
        free: CarriageMode,
        /// The carriage mode with the actuator engaged.
        engaged: CarriageMode,
        /// The absolute level.
        level: SpectrumLevel,
    },
    /// Measured displacement PSD tables (e.g. digitised Fig. 15).
    Tables {
        /// Actuator suspended.
        free: PsdTable,
        /// Actuator engaged.
        engaged: PsdTable,
    },
}

impl Default for VibrationSpectra {
    fn default() -> Self {
        VibrationSpectra::Model {
            free: CarriageMode {
                f_hz: 60.0,
                zeta: 0.05,
            },
            engaged: CarriageMode {
                f_hz: 930.0,
                zeta: 0.05,
            },
            level: SpectrumLevel::CalibrateDsaNrpe3Sigma(13.91e-9),
        }
    }
}
