//! The coil drive: a waveform of time (current in A or voltage in V) and whether it is a
//! current or a voltage behind the circuit resistance.
//!
//! Every waveform starts from rest: the field is zero at t = 0 and the drive acts for t > 0,
//! so a step is a jump at t = 0.

use serde::{Deserialize, Serialize};

use crate::fem::{FemError, Requirement};

/// A drive waveform w(t) (A or V).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Waveform {
    /// `value` for 0 < t (< `off_s` when given; 0 afterwards).
    Step {
        /// Level of the step, A or V.
        value: f64,
        /// Switch-off time, s (`None`: on to the end).
        off_s: Option<f64>,
    },
    /// Linear rise from 0 at t = 0 to `value` at `rise_s`, then constant.
    Ramp {
        /// Final level, A or V.
        value: f64,
        /// Rise time, s.
        rise_s: f64,
    },
    /// offset + amplitude sin(2 pi f t).
    Sine {
        /// Amplitude, A or V.
        amplitude: f64,
        /// Frequency f, Hz.
        frequency_hz: f64,
        /// Constant offset, A or V.
        offset: f64,
    },
    /// `high` during the first `duty` fraction of each period, `low` for the rest.
    Pwm {
        /// Level during the on part of the period, A or V.
        high: f64,
        /// Level during the rest of the period, A or V.
        low: f64,
        /// Switching frequency (1 / period), Hz.
        frequency_hz: f64,
        /// On fraction of each period, 0 to 1.
        duty: f64,
    },
    /// Piecewise-linear through (t_s, values), t_s strictly increasing from >= 0; 0 before the
    /// first point only when it is at t = 0 with value 0 (otherwise linear from (0, 0)), the
    /// last value held after the last point.
    Table {
        /// Times, s.
        t_s: Vec<f64>,
        /// Values at those times, A or V.
        values: Vec<f64>,
    },
}

/// A waveform number `what` outside its range.
fn bad(what: &str, value: f64, requirement: Requirement) -> FemError {
    FemError::out_of_range(format!("drive waveform {what}"), value, "", requirement)
}

impl Waveform {
    /// Checks every number (finite, positive periods, duty in [0, 1], increasing table).
    pub fn validate(&self) -> Result<(), FemError> {
        let fin = |n: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(bad(n, v, Requirement::Finite))
            }
        };
        let pos = |n: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(bad(n, v, Requirement::Positive))
            }
        };
        match self {
            Waveform::Step { value, off_s } => {
                fin("step.value", *value)?;
                if let Some(t) = off_s {
                    pos("step.off_s", *t)?;
                }
            }
            Waveform::Ramp { value, rise_s } => {
                fin("ramp.value", *value)?;
                pos("ramp.rise_s", *rise_s)?;
            }
            Waveform::Sine {
                amplitude,
                frequency_hz,
                offset,
            } => {
                fin("sine.amplitude", *amplitude)?;
                fin("sine.offset", *offset)?;
                pos("sine.frequency_hz", *frequency_hz)?;
            }
            Waveform::Pwm {
                high,
                low,
                frequency_hz,
                duty,
            } => {
                fin("pwm.high", *high)?;
                fin("pwm.low", *low)?;
                pos("pwm.frequency_hz", *frequency_hz)?;
                if !(0.0..=1.0).contains(duty) {
                    return Err(bad("pwm.duty", *duty, Requirement::UnitInterval));
                }
            }
            Waveform::Table { t_s, values } => {
                if t_s.is_empty() || t_s.len() != values.len() {
                    return Err(FemError::TableLengths {
                        times: t_s.len(),
                        values: values.len(),
                    });
                }
                for (k, (&t, &v)) in t_s.iter().zip(values).enumerate() {
                    fin(&format!("table row {}", k + 1), v)?;
                    let row = || format!("drive waveform table row {} time", k + 1);
                    if !(t.is_finite() && t >= 0.0) {
                        return Err(FemError::out_of_range(
                            row(),
                            t,
                            "s",
                            Requirement::NonNegative,
                        ));
                    }
                    if k > 0 && t <= t_s[k - 1] {
                        return Err(FemError::out_of_range(
                            row(),
                            t,
                            "s",
                            Requirement::Above(t_s[k - 1]),
                        ));
                    }
                }
            }
        }
        Ok(())
    }

    /// w(t) for t > 0 (0 for t <= 0).
    pub fn value(&self, t: f64) -> f64 {
        if t <= 0.0 {
            return 0.0;
        }
        match self {
            Waveform::Step { value, off_s } => match off_s {
                Some(off) if t > *off => 0.0,
                _ => *value,
            },
            Waveform::Ramp { value, rise_s } => value * (t / rise_s).min(1.0),
            Waveform::Sine {
                amplitude,
                frequency_hz,
                offset,
            } => offset + amplitude * (2.0 * std::f64::consts::PI * frequency_hz * t).sin(),
            Waveform::Pwm {
                high,
                low,
                frequency_hz,
                duty,
            } => {
                let phase = (t * frequency_hz).fract();
                if phase < *duty {
                    *high
                } else {
                    *low
                }
            }
            Waveform::Table { t_s, values } => {
                let (mut t0, mut v0) = (0.0, 0.0);
                for (&t1, &v1) in t_s.iter().zip(values) {
                    if t <= t1 {
                        if t1 == t0 {
                            return v1;
                        }
                        return v0 + (v1 - v0) * (t - t0) / (t1 - t0);
                    }
                    (t0, v0) = (t1, v1);
                }
                v0
            }
        }
    }

    /// Times in (0, t_end) where w or its slope jumps (the integrator lands a step on each and
    /// restarts its history there).
    pub fn breakpoints(&self, t_end: f64) -> Vec<f64> {
        let mut out = Vec::new();
        match self {
            Waveform::Step { off_s, .. } => out.extend(off_s.iter().copied()),
            Waveform::Ramp { rise_s, .. } => out.push(*rise_s),
            Waveform::Sine { .. } => {}
            Waveform::Pwm {
                frequency_hz, duty, ..
            } => {
                let period = 1.0 / frequency_hz;
                let n = (t_end / period).ceil() as usize;
                for k in 0..=n.min(1_000_000) {
                    out.push(k as f64 * period + duty * period);
                    out.push((k + 1) as f64 * period);
                }
            }
            Waveform::Table { t_s, .. } => out.extend(t_s.iter().copied()),
        }
        out.retain(|&t| t > 0.0 && t < t_end);
        out.sort_by(f64::total_cmp);
        out.dedup();
        out
    }

    /// Largest |w| on [0, t_end] (sampled at the breakpoints and 1000 points), for scales.
    pub fn peak(&self, t_end: f64) -> f64 {
        let mut m: f64 = 0.0;
        for k in 1..=1000 {
            m = m.max(self.value(t_end * k as f64 / 1000.0).abs());
        }
        for t in self.breakpoints(t_end) {
            m = m
                .max(self.value(t).abs())
                .max(self.value(t * (1.0 + 1e-12)).abs());
        }
        m
    }

    /// A table waveform from CSV text: two columns `t_s,value` per line; a first line that does
    /// not parse as numbers is a header; `#` starts a comment. `name` names the file in errors.
    pub fn from_csv(text: &str, name: &str) -> Result<Self, FemError> {
        let mut t_s = Vec::new();
        let mut values = Vec::new();
        for (k, line) in text.lines().enumerate() {
            let line = line.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let cols: Vec<&str> = line.split(',').map(str::trim).collect();
            let parsed = (cols.len() == 2)
                .then(|| (cols[0].parse::<f64>(), cols[1].parse::<f64>()))
                .and_then(|(a, b)| a.ok().zip(b.ok()));
            match parsed {
                Some((t, v)) => {
                    t_s.push(t);
                    values.push(v);
                }
                None if t_s.is_empty() && k == 0 => {}
                None => {
                    return Err(FemError::CsvLine {
                        file: name.to_string(),
                        line: k + 1,
                        text: line.to_string(),
                    })
                }
            }
        }
        let w = Waveform::Table { t_s, values };
        w.validate().map_err(|e| FemError::InFile {
            file: name.to_string(),
            source: Box::new(e),
        })?;
        Ok(w)
    }
}

/// How the coil is driven.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Excitation {
    /// A given coil current i(t), A.
    Current(Waveform),
    /// A voltage V(t) (V) behind the total circuit resistance R (ohm): V = R i + d lambda/dt.
    Voltage {
        /// The voltage waveform V(t), V.
        volts: Waveform,
        /// Total circuit resistance R (coil plus series resistance), ohm.
        resistance_ohm: f64,
    },
}

impl Excitation {
    /// A voltage step of `volts` (V) at t = 0, held, behind `resistance_ohm` (ohm): the drive of
    /// an operating-time run.
    pub fn voltage_step(volts: f64, resistance_ohm: f64) -> Excitation {
        Excitation::Voltage {
            volts: Waveform::Step {
                value: volts,
                off_s: None,
            },
            resistance_ohm,
        }
    }

    /// Checks the waveform ([`Waveform::validate`]) and, for a voltage drive, that the resistance
    /// is positive and finite; the error names the problem.
    pub fn validate(&self) -> Result<(), FemError> {
        match self {
            Excitation::Current(w) => w.validate(),
            Excitation::Voltage {
                volts,
                resistance_ohm,
            } => {
                volts.validate()?;
                if !(resistance_ohm.is_finite() && *resistance_ohm > 0.0) {
                    return Err(FemError::out_of_range(
                        "circuit resistance",
                        *resistance_ohm,
                        "ohm",
                        Requirement::Positive,
                    ));
                }
                Ok(())
            }
        }
    }

    /// The drive waveform (current or voltage).
    pub fn waveform(&self) -> &Waveform {
        match self {
            Excitation::Current(w) => w,
            Excitation::Voltage { volts, .. } => volts,
        }
    }

    /// A current scale, A: the peak current, or peak voltage / R.
    pub fn current_scale(&self, t_end: f64) -> f64 {
        match self {
            Excitation::Current(w) => w.peak(t_end),
            Excitation::Voltage {
                volts,
                resistance_ohm,
            } => volts.peak(t_end) / resistance_ohm,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn waveforms_take_their_defining_values() {
        let s = Waveform::Step {
            value: 2.0,
            off_s: Some(1.0),
        };
        assert_eq!((s.value(0.0), s.value(0.5), s.value(1.5)), (0.0, 2.0, 0.0));
        let r = Waveform::Ramp {
            value: 4.0,
            rise_s: 2.0,
        };
        assert_eq!((r.value(1.0), r.value(3.0)), (2.0, 4.0));
        let p = Waveform::Pwm {
            high: 1.0,
            low: -1.0,
            frequency_hz: 10.0,
            duty: 0.25,
        };
        assert_eq!(
            (p.value(0.01), p.value(0.05), p.value(0.12)),
            (1.0, -1.0, 1.0)
        );
        assert_eq!(p.breakpoints(0.2), vec![0.025, 0.1, 0.125]);
        let t = Waveform::from_csv("t_s,i_a\n0,0\n1,2\n2,2 # hold\n", "x.csv").unwrap();
        assert_eq!((t.value(0.5), t.value(1.5), t.value(9.0)), (1.0, 2.0, 2.0));
        assert!(Waveform::from_csv("0,0\n1,x\n", "x.csv").is_err());
        assert!(Waveform::from_csv("0,0\n0,1\n", "x.csv").is_err());
    }

    #[test]
    fn a_waveform_number_out_of_range_names_the_quantity_the_value_and_the_range() {
        let w = Waveform::Pwm {
            high: 1.0,
            low: 0.0,
            frequency_hz: 1e3,
            duty: 1.5,
        };
        let e = w.validate().unwrap_err();
        assert!(
            matches!(
                e,
                FemError::OutOfRange {
                    value,
                    requirement: Requirement::UnitInterval,
                    ..
                } if value == 1.5
            ),
            "{e:?}"
        );
        assert_eq!(
            e.to_string(),
            "drive waveform pwm.duty 1.5 must be in [0, 1]"
        );
        let t = Waveform::Table {
            t_s: vec![0.0, 2e-3, 1e-3],
            values: vec![0.0, 1.0, 1.0],
        };
        let e = t.validate().unwrap_err();
        assert!(
            matches!(
                e,
                FemError::OutOfRange { value, requirement: Requirement::Above(prev), .. }
                    if value == 1e-3 && prev == 2e-3
            ),
            "{e:?}"
        );
        assert!(e.to_string().contains("table row 3 time 0.001 s"), "{e}");
    }
}
