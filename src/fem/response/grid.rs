//! The domain of a magnetic response and its starting nodes: the points that must be exact,
//! filled with round values.

use super::ResponseError;

/// Largest ratio between neighbouring gaps of the starting nodes (the checks refine from there).
pub const START_GAP_RATIO: f64 = 1.7;
/// Largest current interval of the starting nodes, as a share of the largest current.
pub const START_CURRENT_SHARE: f64 = 0.25;

/// Where a response is sampled: the gaps and currents that must be nodes (exact values), the
/// first and last of each list bounding the domain.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Domain {
    /// Gaps that must be nodes, m: increasing, the first and the last bound the domain.
    pub gaps_m: Vec<f64>,
    /// Currents that must be nodes, A: increasing from 0, the last bounds the domain.
    pub currents_a: Vec<f64>,
}

/// Sorted, deduplicated copy of `v`.
fn sorted(v: &[f64]) -> Vec<f64> {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s.dedup();
    s
}

impl Domain {
    /// A domain from the points that must be nodes (any order, duplicates allowed); I = 0 is
    /// added. Errors: fewer than two gaps, a gap <= 0, a negative or non-finite value, no
    /// current above 0.
    pub fn new(gaps_m: &[f64], currents_a: &[f64]) -> Result<Domain, ResponseError> {
        let bad = |m: String| Err(ResponseError::Table(m));
        if gaps_m.iter().chain(currents_a).any(|x| !x.is_finite()) {
            return bad("domain: non-finite gap or current".into());
        }
        let gaps = sorted(gaps_m);
        if gaps.len() < 2 || gaps[0] <= 0.0 {
            return bad(format!(
                "domain: need two gaps > 0, got {:?} um",
                gaps.iter().map(|g| g * 1e6).collect::<Vec<_>>()
            ));
        }
        let mut cur = vec![0.0];
        cur.extend(currents_a);
        let currents = sorted(&cur);
        if currents[0] < 0.0 || currents.len() < 2 {
            return bad(format!(
                "domain: need currents >= 0 with one above 0, got {currents:?} A"
            ));
        }
        Ok(Domain {
            gaps_m: gaps,
            currents_a: currents,
        })
    }

    /// Gap range, m.
    pub fn gap_range_m(&self) -> (f64, f64) {
        (self.gaps_m[0], self.gaps_m[self.gaps_m.len() - 1])
    }

    /// Largest current, A.
    pub fn max_current_a(&self) -> f64 {
        self.currents_a[self.currents_a.len() - 1]
    }

    /// The starting nodes: the required points, with round values inserted (in the middle
    /// third of the widest interval, [`round_between`]) until neighbouring gaps differ by at
    /// most `START_GAP_RATIO` and currents by at most `START_CURRENT_SHARE` of the largest.
    pub fn start_nodes(&self) -> (Vec<f64>, Vec<f64>) {
        let mut gaps = self.gaps_m.clone();
        while let Some((k, r)) = gaps
            .windows(2)
            .map(|w| w[1] / w[0])
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(&b.1))
        {
            if r <= START_GAP_RATIO {
                break;
            }
            gaps.insert(k + 1, split_gap(gaps[k], gaps[k + 1]));
        }
        let mut cur = self.currents_a.clone();
        let wide = START_CURRENT_SHARE * self.max_current_a();
        while let Some((k, d)) = cur
            .windows(2)
            .map(|w| w[1] - w[0])
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(&b.1))
        {
            if d <= wide * (1.0 + 1e-12) {
                break;
            }
            cur.insert(k + 1, split_current(cur[k], cur[k + 1]));
        }
        (gaps, cur)
    }
}

/// The point where a gap interval [a, b] (m) is checked and split: a round value (in um) in
/// the middle third of ln g.
pub fn split_gap(a: f64, b: f64) -> f64 {
    let (la, lb) = (a.ln(), b.ln());
    let lo = (la + (lb - la) / 3.0).exp();
    let hi = (la + 2.0 * (lb - la) / 3.0).exp();
    round_between(lo, hi, (a * b).sqrt(), -6)
}

/// The point where a current interval [a, b] (A) is checked and split: a round value in its
/// middle third.
pub fn split_current(a: f64, b: f64) -> f64 {
    let lo = a + (b - a) / 3.0;
    let hi = a + 2.0 * (b - a) / 3.0;
    round_between(lo, hi, 0.5 * (a + b), 0)
}

/// The roundest number in [lo, hi] (> 0; SI), written in the unit 10^`unit_exp` (-6: um):
/// a multiple of the coarsest step of the sequence 10^e, 5 10^(e-1), 2 10^(e-1), 10^(e-1),
/// ... that has one in the interval, the one nearest `target` among them. The value is the
/// double nearest to its decimal (no float noise: 30 um is 3e-5 exactly as written). Falls
/// back to `target` when the interval is narrower than 1e-6 of its value.
pub fn round_between(lo: f64, hi: f64, target: f64, unit_exp: i32) -> f64 {
    let s = 10f64.powi(-unit_exp);
    let (l, h, t) = (lo * s, hi * s, target * s);
    if !(l > 0.0 && h > l && l.is_finite() && h.is_finite()) {
        return target;
    }
    let top = h.log10().floor() as i32;
    for e in (top - 7..=top + 1).rev() {
        for (step_m, step_e) in [(1i64, e), (5, e - 1), (2, e - 1)] {
            let step = step_m as f64 * 10f64.powi(step_e);
            let n_lo = (l / step).ceil() as i64;
            let n_hi = (h / step).floor() as i64;
            if n_lo > n_hi {
                continue;
            }
            let n = ((t / step).round() as i64).clamp(n_lo, n_hi);
            let text = format!("{}e{}", n * step_m, step_e + unit_exp);
            if let Ok(v) = text.parse::<f64>() {
                if v >= lo && v <= hi {
                    return v;
                }
            }
        }
    }
    target
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_values_are_the_coarsest_in_the_interval_and_free_of_float_noise() {
        assert_eq!(round_between(21.3e-6, 36.3e-6, 27.8e-6, -6), 30e-6);
        assert_eq!(round_between(38.3e-6, 50.8e-6, 43.3e-6, -6), 50e-6);
        assert_eq!(round_between(38.3e-6, 49.9e-6, 43.3e-6, -6), 40e-6);
        assert_eq!(round_between(0.0667, 0.1333, 0.1, 0), 0.1);
        assert_eq!(round_between(0.1463, 0.1477, 0.147, 0), 0.147);
        assert_eq!(round_between(0.0484, 0.0967, 0.0725, 0), 0.05);
        // the decimal as written, not 3 * 1e-5
        assert_eq!(
            round_between(29e-6, 31e-6, 30e-6, -6).to_bits(),
            3e-5f64.to_bits()
        );
    }

    #[test]
    fn start_nodes_keep_the_required_points_and_fill_with_round_values() {
        let d = Domain::new(&[12.4e-6, 62.4e-6, 70e-6], &[0.145, 0.15, 0.2]).unwrap();
        let (g, c) = d.start_nodes();
        for x in [12.4e-6, 62.4e-6, 70e-6] {
            assert!(g.contains(&x), "{g:?}");
        }
        assert!(g.windows(2).all(|w| w[1] / w[0] <= START_GAP_RATIO));
        assert_eq!(c[0], 0.0);
        for x in [0.145, 0.15, 0.2] {
            assert!(c.contains(&x), "{c:?}");
        }
        assert!(c.windows(2).all(|w| w[1] - w[0] <= 0.05 + 1e-15), "{c:?}");
        assert!(c.contains(&0.05) && c.contains(&0.1), "{c:?}");
        assert!(g.contains(&30e-6) && g.contains(&20e-6), "{g:?}");
    }
}
