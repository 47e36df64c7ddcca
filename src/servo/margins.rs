//! Stability margins of a loop gain `L(j w)`, with every crossing located by bisection on
//! log-frequency between grid points (never the nearest grid point).
//!
//! Definitions (python-control conventions, frequencies reported in Hz):
//! - gain crossover: `|L| = 1`; phase margin there `PM = 180 deg + arg L`, wrapped to
//!   (-180, 180]; the reported phase margin is the smallest over all gain crossovers;
//! - phase crossover: `L` real and negative (`Im L = 0`, `Re L < 0`); gain margin there
//!   `GM = -20 log10 |L|` dB. Crossings with `|L| < 1` give upper gain margins (GM > 0, how
//!   much the gain may rise); with `|L| > 1` lower ones (GM < 0, how much it may fall, for
//!   conditionally stable loops). The reported `gain_margin_db` is the smallest upper margin.
//! - No crossing is `None`, never infinity or NaN.
//!
//! Margins say nothing unless the closed loop is stable: callers attach the closed-loop
//! stability verdict ([`LoopMargins`]) and report no margins for an unstable loop.

use num_complex::Complex64;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// One gain crossover (`|L| = 1`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GainCrossover {
    /// Frequency, Hz.
    pub frequency_hz: f64,
    /// 180 deg + arg L there, wrapped to (-180, 180], deg.
    pub phase_margin_deg: f64,
}

/// One phase crossover (`L` real negative).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhaseCrossover {
    /// Frequency, Hz.
    pub frequency_hz: f64,
    /// -20 log10 |L| there, dB.
    pub gain_margin_db: f64,
}

/// All crossings and the headline margins.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Margins {
    /// Every gain crossover, in frequency order.
    pub gain_crossovers: Vec<GainCrossover>,
    /// Every phase crossover, in frequency order.
    pub phase_crossovers: Vec<PhaseCrossover>,
    /// Smallest upper gain margin, dB.
    pub gain_margin_db: Option<f64>,
    /// Frequency of that phase crossover, Hz.
    pub phase_crossover_hz: Option<f64>,
    /// Lower gain margin (negative, dB) closest to 0 dB, for conditionally stable loops.
    pub lower_gain_margin_db: Option<f64>,
    /// Smallest phase margin over all gain crossovers, degrees.
    pub phase_margin_deg: Option<f64>,
    /// Frequency of that gain crossover, Hz.
    pub gain_crossover_hz: Option<f64>,
}

/// Margins together with the closed-loop stability verdict.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoopMargins {
    /// All closed-loop poles have negative real part.
    pub closed_loop_stable: bool,
    /// Largest real part of the closed-loop poles, 1/s.
    pub max_pole_real_per_s: f64,
    /// Number of closed-loop poles with non-negative real part.
    pub unstable_pole_count: usize,
    /// Crossings of the open loop; headline margins are `None` when the loop is unstable.
    pub margins: Margins,
}

impl LoopMargins {
    /// Attaches the stability verdict; an unstable loop keeps its crossings (for diagnosis)
    /// but reports no headline margin.
    pub fn new(mut margins: Margins, poles: &[Complex64]) -> Self {
        let max_re = poles.iter().map(|p| p.re).fold(f64::NEG_INFINITY, f64::max);
        let unstable = poles.iter().filter(|p| p.re >= 0.0).count();
        if unstable > 0 {
            margins.gain_margin_db = None;
            margins.phase_crossover_hz = None;
            margins.lower_gain_margin_db = None;
            margins.phase_margin_deg = None;
            margins.gain_crossover_hz = None;
        }
        LoopMargins {
            closed_loop_stable: unstable == 0,
            max_pole_real_per_s: if max_re.is_finite() { max_re } else { 0.0 },
            unstable_pole_count: unstable,
            margins,
        }
    }
}

/// Finds a root of `g` on `[a, b]` (log-frequency `u = ln w`) given a sign change, by bisection
/// to a relative frequency tolerance of 1e-12.
fn bisect(g: &impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    let mut ga = g(a);
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        let gm = g(m);
        if gm == 0.0 {
            return m;
        }
        if (gm > 0.0) == (ga > 0.0) {
            a = m;
            ga = gm;
        } else {
            b = m;
        }
        if (b - a).abs() < 1e-12 {
            break;
        }
    }
    0.5 * (a + b)
}

/// Margins of `loop_gain(omega)` (omega in rad/s) scanned on `grid_hz` (increasing, Hz).
/// The grid must resolve the loop's lightly damped modes (a crossing pair closer than one grid
/// step can be missed); crossings are then refined between grid points.
pub fn margins(loop_gain: &impl Fn(f64) -> Complex64, grid_hz: &[f64]) -> Margins {
    let us: Vec<f64> = grid_hz.iter().map(|f| (2.0 * PI * f).ln()).collect();
    let at = |u: f64| loop_gain(u.exp());
    let log_mag = |u: f64| at(u).norm().ln();
    let sin_phase = |u: f64| {
        let l = at(u);
        l.im / l.norm()
    };
    let mut gain_crossovers = Vec::new();
    let mut phase_crossovers = Vec::new();
    let values: Vec<Complex64> = us.iter().map(|&u| at(u)).collect();
    for i in 1..us.len() {
        let (l0, l1) = (values[i - 1], values[i]);
        if !(l0.norm().is_finite() && l1.norm().is_finite()) || l0.norm() == 0.0 {
            continue;
        }
        if (l0.norm().ln() > 0.0) != (l1.norm().ln() > 0.0) {
            let u = bisect(&log_mag, us[i - 1], us[i]);
            let l = at(u);
            let mut pm = l.arg().to_degrees() + 180.0;
            if pm > 180.0 {
                pm -= 360.0;
            }
            gain_crossovers.push(GainCrossover {
                frequency_hz: u.exp() / (2.0 * PI),
                phase_margin_deg: pm,
            });
        }
        let (s0, s1) = (l0.im / l0.norm(), l1.im / l1.norm());
        if (s0 > 0.0) != (s1 > 0.0) && (l0.re < 0.0 || l1.re < 0.0) {
            let u = bisect(&sin_phase, us[i - 1], us[i]);
            let l = at(u);
            if l.re < 0.0 {
                phase_crossovers.push(PhaseCrossover {
                    frequency_hz: u.exp() / (2.0 * PI),
                    gain_margin_db: -20.0 * l.norm().log10(),
                });
            }
        }
    }
    let pm_min = gain_crossovers
        .iter()
        .min_by(|a, b| a.phase_margin_deg.total_cmp(&b.phase_margin_deg));
    let gm_up = phase_crossovers
        .iter()
        .filter(|c| c.gain_margin_db > 0.0)
        .min_by(|a, b| a.gain_margin_db.total_cmp(&b.gain_margin_db));
    let gm_low = phase_crossovers
        .iter()
        .filter(|c| c.gain_margin_db <= 0.0)
        .max_by(|a, b| a.gain_margin_db.total_cmp(&b.gain_margin_db));
    Margins {
        gain_margin_db: gm_up.map(|c| c.gain_margin_db),
        phase_crossover_hz: gm_up.map(|c| c.frequency_hz),
        lower_gain_margin_db: gm_low.map(|c| c.gain_margin_db),
        phase_margin_deg: pm_min.map(|c| c.phase_margin_deg),
        gain_crossover_hz: pm_min.map(|c| c.frequency_hz),
        gain_crossovers,
        phase_crossovers,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::servo::tf::log_grid_hz;

    fn c(re: f64, im: f64) -> Complex64 {
        Complex64::new(re, im)
    }

    #[test]
    fn integrator_with_two_lags_has_textbook_margins() {
        // L = k / (s (s+1)(s+2)) with k = 2: phase crossover at w = sqrt(2) where |L| = k/6,
        // so GM = 20 log10(6/k) = 9.542 dB exactly.
        let k = 2.0;
        let l = |w: f64| {
            let s = c(0.0, w);
            k / (s * (s + 1.0) * (s + 2.0))
        };
        let m = margins(&l, &log_grid_hz(1e-3, 10.0, 50));
        let gm = m.gain_margin_db.expect("gm");
        assert!((gm - 20.0 * (6.0f64 / k).log10()).abs() < 1e-9, "{gm}");
        let wpc = 2.0 * PI * m.phase_crossover_hz.expect("wpc");
        assert!((wpc - 2f64.sqrt()).abs() < 1e-9, "{wpc}");
        // Gain crossover: w^2 (w^2+1)(w^2+4) = k^2; check |L| = 1 and PM from the phase.
        let wgc = 2.0 * PI * m.gain_crossover_hz.expect("wgc");
        assert!((l(wgc).norm() - 1.0).abs() < 1e-9);
        let pm = 180.0 - 90.0 - wgc.atan().to_degrees() - (wgc / 2.0).atan().to_degrees();
        assert!((m.phase_margin_deg.expect("pm") - pm).abs() < 1e-7);
    }

    #[test]
    fn first_order_loop_has_no_phase_crossover() {
        // L = 10/(s+1): |L| = 1 at w = sqrt(99), PM = 180 - atan(sqrt 99) deg, GM none.
        let l = |w: f64| 10.0 / c(1.0, w);
        let m = margins(&l, &log_grid_hz(1e-2, 1e3, 40));
        assert!(m.gain_margin_db.is_none() && m.phase_crossovers.is_empty());
        let pm = 180.0 - 99f64.sqrt().atan().to_degrees();
        assert!((m.phase_margin_deg.expect("pm") - pm).abs() < 1e-8);
        assert!((2.0 * PI * m.gain_crossover_hz.expect("wgc") - 99f64.sqrt()).abs() < 1e-8);
    }

    #[test]
    fn all_crossings_of_a_resonant_loop_are_reported() {
        // L = k / (s (s^2 + 0.02 s + 1)) (lightly damped mode at 1 rad/s): with k = 0.05 the
        // gain crosses 1 three times (near 0.05 rad/s, then up and down around the resonance)
        // and the phase crosses -180 deg at w = 1 with |L| = k / 0.02 = 2.5 (a lower margin).
        let k = 0.05;
        let l = |w: f64| {
            let s = c(0.0, w);
            k / (s * (s * s + 0.02 * s + 1.0))
        };
        let m = margins(&l, &log_grid_hz(1e-4, 1e2, 400));
        assert_eq!(m.gain_crossovers.len(), 3, "{:?}", m.gain_crossovers);
        assert_eq!(m.phase_crossovers.len(), 1);
        let pc = &m.phase_crossovers[0];
        assert!((2.0 * PI * pc.frequency_hz - 1.0).abs() < 1e-9);
        assert!((pc.gain_margin_db + 20.0 * (k / 0.02f64).log10()).abs() < 1e-9);
        assert!(m.gain_margin_db.is_none());
        assert_eq!(m.lower_gain_margin_db, Some(pc.gain_margin_db));
    }

    #[test]
    fn unstable_loop_reports_no_headline_margin() {
        let l = |w: f64| 10.0 / c(1.0, w);
        let m = margins(&l, &log_grid_hz(1e-2, 1e3, 40));
        let lm = LoopMargins::new(m, &[c(0.5, 0.0), c(-1.0, 0.0)]);
        assert!(!lm.closed_loop_stable);
        assert_eq!(lm.unstable_pole_count, 1);
        assert!(lm.margins.phase_margin_deg.is_none());
        assert!(!lm.margins.gain_crossovers.is_empty());
    }
}
