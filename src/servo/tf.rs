//! SISO transfer functions as cascades of low-order rational sections or as modal sums,
//! evaluated exactly at complex `s` (rad/s) and realised as time-scaled state space.
//!
//! No high-order polynomial is ever formed: a cascade is evaluated section by section and a
//! modal sum term by term, so the response is accurate from 1 Hz to 100 kHz. The state-space
//! realisation ([`Tf::to_state_space`]) is built per section/mode in scaled time
//! `tau = omega0 t` (complex frequency `p = s / omega0`), which keeps the matrix entries of
//! order one even with modes from 10 Hz to 20 kHz.

use super::ss::StateSpace;
use super::ServoError;
use num_complex::Complex64;
use serde::{Deserialize, Serialize};

/// A proper rational section `num(s) / den(s)` of order <= 2; coefficients in ascending powers
/// of `s` (rad/s): `[c0, c1, c2]` means `c0 + c1 s + c2 s^2`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Section {
    /// Numerator coefficients, ascending powers of s.
    pub num: [f64; 3],
    /// Denominator coefficients, ascending powers of s.
    pub den: [f64; 3],
}

impl Section {
    /// `(s + zero) / (s + pole)`, with `zero`, `pole` in rad/s (first-order lead/lag; `zero`
    /// or `pole` may be 0 for a differentiator/integrator factor).
    pub fn first_order(num1: f64, num0: f64, den1: f64, den0: f64) -> Self {
        Section {
            num: [num0, num1, 0.0],
            den: [den0, den1, 0.0],
        }
    }

    /// `(s^2 + 2 eta w s + w^2) / (s^2 + 2 xi w s + w^2)`, `w` in rad/s (Eq. 7 notch).
    pub fn notch(omega: f64, eta: f64, xi: f64) -> Self {
        Section {
            num: [omega * omega, 2.0 * eta * omega, 1.0],
            den: [omega * omega, 2.0 * xi * omega, 1.0],
        }
    }

    fn order(c: &[f64; 3]) -> usize {
        if c[2] != 0.0 {
            2
        } else if c[1] != 0.0 {
            1
        } else {
            0
        }
    }

    fn validate(&self) -> Result<(), ServoError> {
        let finite = self.num.iter().chain(&self.den).all(|v| v.is_finite());
        if !finite {
            return Err(ServoError::Model(format!(
                "non-finite coefficient in {self:?}"
            )));
        }
        if Self::order(&self.num) > Self::order(&self.den) {
            return Err(ServoError::Model(format!("improper section {self:?}")));
        }
        if self.den.iter().all(|&v| v == 0.0) {
            return Err(ServoError::Model(format!("zero denominator in {self:?}")));
        }
        Ok(())
    }

    /// Value at complex `s` (rad/s).
    pub fn eval(&self, s: Complex64) -> Complex64 {
        let poly = |c: &[f64; 3]| (s * c[2] + c[1]) * s + c[0];
        poly(&self.num) / poly(&self.den)
    }

    /// Controllable-canonical realisation in scaled `p = s / omega0`.
    fn to_state_space(&self, omega0: f64) -> StateSpace {
        let n = Self::order(&self.den);
        // Coefficients in p: c_k omega0^k; normalise the leading denominator coefficient.
        let scale = |c: &[f64; 3]| [c[0], c[1] * omega0, c[2] * omega0 * omega0];
        let (num, den) = (scale(&self.num), scale(&self.den));
        let lead = den[n];
        let a: Vec<f64> = den.iter().map(|v| v / lead).collect();
        let b: Vec<f64> = num.iter().map(|v| v / lead).collect();
        let d = b[n];
        match n {
            0 => StateSpace::static_gain(d, omega0),
            1 => StateSpace::siso(vec![-a[0]], vec![1.0], vec![b[0] - d * a[0]], d, omega0),
            _ => StateSpace::siso(
                vec![0.0, 1.0, -a[0], -a[1]],
                vec![0.0, 1.0],
                vec![b[0] - d * a[0], b[1] - d * a[1]],
                d,
                omega0,
            ),
        }
    }
}

/// One term `residue / (s^2 + 2 zeta omega s + omega^2)` of a modal sum; `omega` in rad/s,
/// `residue` in (output unit) (rad/s)^2 per input unit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModeTerm {
    /// Natural frequency, rad/s.
    pub omega: f64,
    /// Damping ratio.
    pub zeta: f64,
    /// Residue, (output unit) (rad/s)^2 per input unit.
    pub residue: f64,
}

/// A SISO transfer function.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Tf {
    /// `gain * prod(sections)`.
    Cascade {
        /// Static gain.
        gain: f64,
        /// The factors.
        sections: Vec<Section>,
    },
    /// `sum(residue_i / (s^2 + 2 zeta_i omega_i s + omega_i^2))`.
    Modal {
        /// The terms.
        modes: Vec<ModeTerm>,
    },
}

impl Tf {
    /// Checks coefficients are finite and every section proper; modes need `omega > 0`,
    /// `zeta >= 0` for a state-space realisation.
    pub fn validate(&self) -> Result<(), ServoError> {
        match self {
            Tf::Cascade { gain, sections } => {
                if !gain.is_finite() {
                    return Err(ServoError::Model(format!("non-finite gain {gain}")));
                }
                sections.iter().try_for_each(Section::validate)
            }
            Tf::Modal { modes } => {
                for m in modes {
                    let ok = m.omega.is_finite()
                        && m.omega > 0.0
                        && m.zeta.is_finite()
                        && m.zeta >= 0.0
                        && m.residue.is_finite();
                    if !ok {
                        return Err(ServoError::Model(format!("invalid mode {m:?}")));
                    }
                }
                Ok(())
            }
        }
    }

    /// Value at complex `s` (rad/s).
    pub fn eval(&self, s: Complex64) -> Complex64 {
        match self {
            Tf::Cascade { gain, sections } => sections
                .iter()
                .fold(Complex64::new(*gain, 0.0), |acc, sec| acc * sec.eval(s)),
            Tf::Modal { modes } => modes.iter().fold(Complex64::new(0.0, 0.0), |acc, m| {
                acc + m.residue / ((s + 2.0 * m.zeta * m.omega) * s + m.omega * m.omega)
            }),
        }
    }

    /// Frequency response at `omega` (rad/s).
    pub fn at(&self, omega: f64) -> Complex64 {
        self.eval(Complex64::new(0.0, omega))
    }

    /// State-space realisation in scaled time `tau = omega0 t` (`omega0` in rad/s).
    pub fn to_state_space(&self, omega0: f64) -> Result<StateSpace, ServoError> {
        self.validate()?;
        match self {
            Tf::Cascade { gain, sections } => {
                let mut ss = StateSpace::static_gain(*gain, omega0);
                for sec in sections {
                    ss = ss.series(&sec.to_state_space(omega0))?;
                }
                Ok(ss)
            }
            Tf::Modal { modes } => {
                let mut ss = StateSpace::static_gain(0.0, omega0);
                for m in modes {
                    ss = ss.parallel(&mode_state_space(m, omega0))?;
                }
                Ok(ss)
            }
        }
    }
}

/// Realisation of one mode with states scaled so entries are `omega / omega0`:
/// `x1' = w x2`, `x2' = -w x1 - 2 zeta w x2 + w u`, `y = (residue / omega^2) x1`.
fn mode_state_space(m: &ModeTerm, omega0: f64) -> StateSpace {
    let w = m.omega / omega0;
    StateSpace::siso(
        vec![0.0, w, -w, -2.0 * m.zeta * w],
        vec![0.0, w],
        vec![m.residue / (m.omega * m.omega), 0.0],
        0.0,
        omega0,
    )
}

/// Logarithmic frequency grid from `f_lo_hz` to `f_hi_hz` (Hz) with `per_decade` points per
/// decade (both ends included).
pub fn log_grid_hz(f_lo_hz: f64, f_hi_hz: f64, per_decade: usize) -> Vec<f64> {
    if !(f_lo_hz > 0.0 && f_hi_hz > f_lo_hz && per_decade > 0) {
        return vec![];
    }
    let decades = (f_hi_hz / f_lo_hz).log10();
    let n = ((decades * per_decade as f64).ceil() as usize).max(1);
    (0..=n)
        .map(|i| f_lo_hz * 10f64.powf(decades * i as f64 / n as f64))
        .collect()
}

/// Peak of `|g(j omega)|` over `grid_hz` (Hz, increasing): the largest grid value refined by
/// golden-section search on log-frequency between its neighbours. Returns `(f_hz, |g|)`, or
/// `None` for an empty grid or a non-finite response.
pub fn peak_magnitude(g: &impl Fn(f64) -> Complex64, grid_hz: &[f64]) -> Option<(f64, f64)> {
    let mag = |f: f64| g(2.0 * std::f64::consts::PI * f).norm();
    let vals: Vec<f64> = grid_hz.iter().map(|&f| mag(f)).collect();
    if vals.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let (i, _) = vals.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?;
    let lo = grid_hz[i.saturating_sub(1)].ln();
    let hi = grid_hz[(i + 1).min(grid_hz.len() - 1)].ln();
    let (mut a, mut b) = (lo, hi);
    let r = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..80 {
        let (c, d) = (b - r * (b - a), a + r * (b - a));
        if mag(c.exp()) > mag(d.exp()) {
            b = d;
        } else {
            a = c;
        }
    }
    let f = (0.5 * (a + b)).exp();
    let (f, v) = if mag(f) >= vals[i] {
        (f, mag(f))
    } else {
        (grid_hz[i], vals[i])
    };
    Some((f, v))
}

/// Bode data of a complex response: magnitude in dB and phase in degrees, unwrapped along the
/// grid (continuous) from a first point in (-270, 90] (so a loop gain with an integrator starts
/// near -90 deg and a differentiating response near +90 deg).
pub fn bode(values: &[Complex64]) -> (Vec<f64>, Vec<f64>) {
    let mag_db = values.iter().map(|v| 20.0 * v.norm().log10()).collect();
    let mut phase = Vec::with_capacity(values.len());
    let mut prev: Option<f64> = None;
    for v in values {
        let mut p = v.arg().to_degrees();
        match prev {
            Some(q) => {
                while p - q > 180.0 {
                    p -= 360.0;
                }
                while p - q < -180.0 {
                    p += 360.0;
                }
            }
            None => {
                if p > 90.0 {
                    p -= 360.0;
                }
            }
        }
        prev = Some(p);
        phase.push(p);
    }
    (mag_db, phase)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn state_space_response_matches_direct_evaluation() {
        let w0 = 2.0 * std::f64::consts::PI * 1.0e4;
        let tfs = [
            Tf::Cascade {
                gain: 3.1e-3,
                sections: vec![
                    Section::first_order(3.0, 1000.0 * std::f64::consts::PI, 1.0, 0.0),
                    Section::notch(2.0 * std::f64::consts::PI * 4100.0, 0.025, 0.25),
                    Section::first_order(0.0, 5.0, 1.0, 7.0),
                ],
            },
            Tf::Modal {
                modes: vec![
                    ModeTerm {
                        omega: 565.0,
                        zeta: 0.5,
                        residue: 3.94e9,
                    },
                    ModeTerm {
                        omega: 25761.0,
                        zeta: 0.03,
                        residue: -3.94e9,
                    },
                ],
            },
        ];
        for tf in &tfs {
            let ss = tf.to_state_space(w0).expect("realisation");
            for f in [3.0, 90.0, 1000.0, 4100.0, 2.0e4] {
                let w = 2.0 * std::f64::consts::PI * f;
                let direct = tf.at(w);
                let via_ss = ss.response(w, 0, 0).expect("response");
                let rel = (direct - via_ss).norm() / direct.norm();
                assert!(rel < 1e-10, "f = {f}: {direct} vs {via_ss}");
            }
        }
    }

    #[test]
    fn peak_of_a_resonance_is_refined_between_grid_points() {
        // |1/(s^2 + 2 zeta s + 1)| peaks at w = sqrt(1 - 2 zeta^2) with 1/(2 zeta sqrt(1-zeta^2)).
        let z: f64 = 0.05;
        let g = |w: f64| {
            let s = Complex64::new(0.0, w);
            1.0 / (s * s + 2.0 * z * s + 1.0)
        };
        let grid = log_grid_hz(0.01, 10.0, 20);
        let (f, v) = peak_magnitude(&g, &grid).expect("peak");
        let w_peak = (1.0 - 2.0 * z * z).sqrt();
        assert!((2.0 * std::f64::consts::PI * f - w_peak).abs() < 1e-6);
        assert!((v - 1.0 / (2.0 * z * (1.0 - z * z).sqrt())).abs() < 1e-9);
    }

    #[test]
    fn improper_section_is_rejected() {
        let tf = Tf::Cascade {
            gain: 1.0,
            sections: vec![Section {
                num: [0.0, 0.0, 1.0],
                den: [1.0, 1.0, 0.0],
            }],
        };
        assert!(tf.to_state_space(1.0).is_err());
    }

    #[test]
    fn bode_phase_is_unwrapped() {
        let tf = Tf::Cascade {
            gain: 1.0,
            sections: vec![
                Section::first_order(0.0, 1.0, 1.0, 1.0),
                Section::first_order(0.0, 1.0, 1.0, 1.0),
                Section::first_order(0.0, 1.0, 1.0, 1.0),
            ],
        };
        let w: Vec<f64> = log_grid_hz(0.01, 1.0e4, 50);
        let v: Vec<_> = w.iter().map(|&w| tf.at(w)).collect();
        let (_, ph) = bode(&v);
        assert!(
            (ph[ph.len() - 1] + 270.0).abs() < 1.0,
            "{}",
            ph[ph.len() - 1]
        );
        assert!(ph.windows(2).all(|p| p[1] <= p[0] + 1e-9));
    }
}
