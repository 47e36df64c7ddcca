//! Nonlinear B-H curves: validated tables, monotone C1 cubic interpolation of H(B), mu0 tail.
//!
//! # Interpolation (stated, because force results depend on it)
//! The table (H_i A/m, B_i T), i = 0..n-1, starts at (0, 0). We interpolate **H as a function
//! of B** with a piecewise cubic Hermite polynomial whose knot slopes d_i = dH/dB are the
//! Fritsch-Butland weighted harmonic means of the neighbouring secants (the "PCHIP" rule of
//! Fritsch and Carlson, SIAM J. Numer. Anal. 17, 1980, as used by SciPy's `PchipInterpolator`).
//! Every d_i lies in [0, 3 delta] of both neighbouring secants delta, which is Fritsch and
//! Carlson's sufficient condition for monotonicity, so H(B) is monotone and C1 and passes
//! exactly through every table point.
//!
//! * At B = 0 the slope is the three-point end formula clamped to [delta_0 / 2, 3 delta_0]: the
//!   initial reluctivity nu(0) = d_0 stays finite and positive (never an infinite permeability).
//! * At the last point the slope is 1/mu0 (C1 join with the tail) when that satisfies the
//!   monotonicity bound 1/mu0 <= 3 delta_last; otherwise (a table that ends far below
//!   saturation) it is 3 delta_last and the curve has a slope jump at the last point
//!   ([`BhCurve::tail_is_c1`] says which).
//! * Beyond the table: H = H_n + (B - B_n) / mu0 (slope mu0 in B(H), i.e. no further
//!   magnetisation).
//!
//! # Physical checks
//! Strictly increasing H and B, finite values, start at the origin, and every segment's secant
//! dB/dH at least mu0 (1 - [`MU0_SLOPE_TOLERANCE`]): a material cannot be less permeable
//! than vacuum. The tolerance absorbs the rounding of tabulated B to 0.01 T (the reference
//! table's last segment, 2.20 T -> 2.36 T over 128 kA/m, has dB/dH = 0.995 mu0).
//!
//! # Energy
//! w(B) = integral_0^B H(b) db (J/m^3) is integrated exactly on each cubic and on the tail.

use super::{MaterialError, MU0};

/// Relative amount by which a segment's secant dB/dH may fall below mu0 (rounded tables).
pub const MU0_SLOPE_TOLERANCE: f64 = 0.05;

/// A B-H curve given by a table of (H A/m, B T) points starting at (0, 0).
#[derive(Debug, Clone)]
pub struct BhCurve {
    /// Field strength of the table points, A/m (strictly increasing, `h[0] = 0`).
    pub h: Vec<f64>,
    /// Flux density of the table points, T (strictly increasing, `b[0] = 0`).
    pub b: Vec<f64>,
    /// Knot slopes dH/dB, m/H.
    slope: Vec<f64>,
    /// Energy density at the knots, J/m^3.
    energy: Vec<f64>,
    /// Whether the join with the mu0 tail is C1.
    tail_c1: bool,
    /// The cubic of each segment (computed once: the same operations as on the fly).
    segments: Vec<Segment>,
}

/// Cubic segment coefficients: H = h0 + d0 t + c2 t^2 + c3 t^3 with t = B - B_i.
#[derive(Debug, Clone, Copy)]
struct Segment {
    h0: f64,
    d0: f64,
    c2: f64,
    c3: f64,
}

impl Segment {
    fn h(&self, t: f64) -> f64 {
        self.h0 + t * (self.d0 + t * (self.c2 + t * self.c3))
    }
    fn dh(&self, t: f64) -> f64 {
        self.d0 + t * (2.0 * self.c2 + 3.0 * t * self.c3)
    }
    fn d2h(&self, t: f64) -> f64 {
        2.0 * self.c2 + 6.0 * t * self.c3
    }
    fn integral(&self, t: f64) -> f64 {
        t * (self.h0 + t * (self.d0 / 2.0 + t * (self.c2 / 3.0 + t * self.c3 / 4.0)))
    }
}

fn invalid(material: &str, problem: String) -> MaterialError {
    MaterialError::Invalid {
        material: material.to_string(),
        problem,
    }
}

impl BhCurve {
    /// Validates the table (see the module docs) and builds the interpolant.
    pub fn new(h: Vec<f64>, b: Vec<f64>) -> Result<Self, MaterialError> {
        Self::new_named("B-H table", h, b)
    }

    /// As [`BhCurve::new`], naming the material in errors.
    pub fn new_named(material: &str, h: Vec<f64>, b: Vec<f64>) -> Result<Self, MaterialError> {
        validate_table(material, &h, &b)?;
        let n = h.len();
        let delta: Vec<f64> = (0..n - 1)
            .map(|i| (h[i + 1] - h[i]) / (b[i + 1] - b[i]))
            .collect();
        let mut slope = vec![0.0; n];
        for i in 1..n - 1 {
            let (h0, h1) = (b[i] - b[i - 1], b[i + 1] - b[i]);
            let (w1, w2) = (2.0 * h1 + h0, h1 + 2.0 * h0);
            slope[i] = (w1 + w2) / (w1 / delta[i - 1] + w2 / delta[i]);
        }
        slope[0] = if n > 2 {
            let (h0, h1) = (b[1] - b[0], b[2] - b[1]);
            let d = ((2.0 * h0 + h1) * delta[0] - h0 * delta[1]) / (h0 + h1);
            d.clamp(0.5 * delta[0], 3.0 * delta[0])
        } else {
            delta[0]
        };
        let last = delta[n - 2];
        let tail_c1 = 1.0 / MU0 <= 3.0 * last;
        slope[n - 1] = if tail_c1 { 1.0 / MU0 } else { 3.0 * last };
        let mut curve = BhCurve {
            h,
            b,
            slope,
            energy: vec![0.0; n],
            tail_c1,
            segments: Vec::new(),
        };
        curve.segments = (0..n - 1).map(|i| curve.cubic(i)).collect();
        for i in 0..n - 1 {
            let w = curve.segment(i).integral(curve.b[i + 1] - curve.b[i]);
            curve.energy[i + 1] = curve.energy[i] + w;
        }
        Ok(curve)
    }

    /// True when the curve is C1 at the last table point (slope 1/mu0 on both sides).
    pub fn tail_is_c1(&self) -> bool {
        self.tail_c1
    }

    /// Knot slopes dH/dB of the interpolant, m/H.
    pub fn knot_slopes(&self) -> &[f64] {
        &self.slope
    }

    fn segment(&self, i: usize) -> Segment {
        self.segments[i]
    }

    fn cubic(&self, i: usize) -> Segment {
        let hi = self.b[i + 1] - self.b[i];
        let delta = (self.h[i + 1] - self.h[i]) / hi;
        let (d0, d1) = (self.slope[i], self.slope[i + 1]);
        Segment {
            h0: self.h[i],
            d0,
            c2: (3.0 * delta - 2.0 * d0 - d1) / hi,
            c3: (d0 + d1 - 2.0 * delta) / (hi * hi),
        }
    }

    /// Index of the segment holding |B| = `b`, or None beyond the table.
    fn locate(&self, b: f64) -> Option<usize> {
        let n = self.b.len();
        if b >= self.b[n - 1] {
            return None;
        }
        let k = self.b.partition_point(|&x| x <= b);
        Some(k.saturating_sub(1).min(n - 2))
    }

    /// H(B), A/m; odd in B.
    pub fn h_of_b(&self, b: f64) -> f64 {
        let a = b.abs();
        let h = match self.locate(a) {
            Some(i) => self.segment(i).h(a - self.b[i]),
            None => self.h_tail(a),
        };
        h.copysign(b)
    }

    fn h_tail(&self, a: f64) -> f64 {
        let n = self.b.len();
        self.h[n - 1] + (a - self.b[n - 1]) / MU0
    }

    /// Differential reluctivity dH/dB at |B| = `b`, m/H.
    pub fn dh_db(&self, b: f64) -> f64 {
        let a = b.abs();
        match self.locate(a) {
            Some(i) => self.segment(i).dh(a - self.b[i]),
            None => 1.0 / MU0,
        }
    }

    /// d^2 H / dB^2 at |B| = `b` (m/(H T)): the derivative of [`BhCurve::dh_db`] on the cubic
    /// segments (one-sided at the knots, where the interpolant is only C1), 0 on the mu0 tail.
    pub fn d2h_db2(&self, b: f64) -> f64 {
        let a = b.abs();
        match self.locate(a) {
            Some(i) => self.segment(i).d2h(a - self.b[i]),
            None => 0.0,
        }
    }

    /// nu = H/B and nu_d = dH/dB (m/H) at |B| = b. On the first segment H = B (d0 + c2 B +
    /// c3 B^2), so nu is evaluated without division and tends to d0 as B -> 0.
    pub fn reluctivity(&self, b: f64) -> (f64, f64) {
        let a = b.abs();
        match self.locate(a) {
            Some(i) => self.reluctivity_on(i, a),
            None => self.reluctivity_tail(a),
        }
    }

    /// [`BhCurve::reluctivity`] and [`BhCurve::energy_density`] at |B| = `b` from one
    /// segment lookup: (nu, nu_d, w), bitwise the values of the two calls.
    pub fn reluctivity_and_energy(&self, b: f64) -> (f64, f64, f64) {
        let a = b.abs();
        match self.locate(a) {
            Some(i) => {
                let (nu, nu_d) = self.reluctivity_on(i, a);
                (nu, nu_d, self.energy_on(i, a))
            }
            None => {
                let (nu, nu_d) = self.reluctivity_tail(a);
                (nu, nu_d, self.energy_tail(a))
            }
        }
    }

    /// Integral of H dB from 0 to |b|, J/m^3 (exact for the interpolant).
    pub fn energy_density(&self, b: f64) -> f64 {
        let a = b.abs();
        match self.locate(a) {
            Some(i) => self.energy_on(i, a),
            None => self.energy_tail(a),
        }
    }

    /// nu and nu_d at |B| = `a` on segment `i`. On the first segment H = B (d0 + c2 B +
    /// c3 B^2), so nu is evaluated without division and tends to d0 as B -> 0.
    fn reluctivity_on(&self, i: usize, a: f64) -> (f64, f64) {
        let s = self.segment(i);
        let t = a - self.b[i];
        let nu = if i == 0 {
            s.d0 + a * (s.c2 + a * s.c3)
        } else {
            s.h(t) / a
        };
        (nu, s.dh(t))
    }

    /// nu and nu_d on the mu0 tail beyond the table.
    fn reluctivity_tail(&self, a: f64) -> (f64, f64) {
        (self.h_tail(a) / a, 1.0 / MU0)
    }

    /// w at |B| = `a` on segment `i`.
    fn energy_on(&self, i: usize, a: f64) -> f64 {
        self.energy[i] + self.segment(i).integral(a - self.b[i])
    }

    /// w on the mu0 tail beyond the table.
    fn energy_tail(&self, a: f64) -> f64 {
        let n = self.b.len();
        let t = a - self.b[n - 1];
        self.energy[n - 1] + self.h[n - 1] * t + 0.5 * t * t / MU0
    }

    /// B(H), T, the inverse of [`BhCurve::h_of_b`] (bisection on the monotone segment).
    pub fn b_of_h(&self, h: f64) -> f64 {
        let a = h.abs();
        let n = self.h.len();
        if !a.is_finite() {
            return f64::NAN;
        }
        if a >= self.h[n - 1] {
            return (self.b[n - 1] + (a - self.h[n - 1]) * MU0).copysign(h);
        }
        let k = self
            .h
            .partition_point(|&x| x <= a)
            .saturating_sub(1)
            .min(n - 2);
        let s = self.segment(k);
        let (mut lo, mut hi) = (0.0, self.b[k + 1] - self.b[k]);
        for _ in 0..80 {
            let mid = 0.5 * (lo + hi);
            if s.h(mid) < a {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        (self.b[k] + 0.5 * (lo + hi)).copysign(h)
    }
}

fn validate_table(material: &str, h: &[f64], b: &[f64]) -> Result<(), MaterialError> {
    if h.len() != b.len() {
        return Err(invalid(
            material,
            format!(
                "B-H table has {} H values but {} B values",
                h.len(),
                b.len()
            ),
        ));
    }
    if h.len() < 2 {
        return Err(invalid(
            material,
            "B-H table needs at least 2 points, (0, 0) and one more".into(),
        ));
    }
    for (i, (&hi, &bi)) in h.iter().zip(b).enumerate() {
        if !hi.is_finite() || !bi.is_finite() {
            return Err(invalid(
                material,
                format!("B-H point {i} (H = {hi} A/m, B = {bi} T) is not finite"),
            ));
        }
    }
    if h[0] != 0.0 || b[0] != 0.0 {
        return Err(invalid(
            material,
            format!(
                "B-H table must start at (H, B) = (0, 0), got ({} A/m, {} T)",
                h[0], b[0]
            ),
        ));
    }
    for i in 1..h.len() {
        if h[i] <= h[i - 1] || b[i] <= b[i - 1] {
            return Err(invalid(
                material,
                format!(
                    "B-H table is not strictly increasing at point {i}: ({} A/m, {} T) follows \
                     ({} A/m, {} T); H and B must both increase",
                    h[i],
                    b[i],
                    h[i - 1],
                    b[i - 1]
                ),
            ));
        }
        let mu = (b[i] - b[i - 1]) / (h[i] - h[i - 1]);
        if mu < MU0 * (1.0 - MU0_SLOPE_TOLERANCE) {
            return Err(invalid(
                material,
                format!(
                    "B-H segment from point {} to {i} has slope dB/dH = {:.4e} H/m = {:.3} mu0, \
                     below vacuum's mu0: not physical",
                    i - 1,
                    mu,
                    mu / MU0
                ),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The reference steel (`steel_reference`, H A/m, B T).
    fn reference() -> BhCurve {
        let (h, b) = crate::materials::reference_steel_table();
        BhCurve::new(h, b).unwrap()
    }

    fn samples(c: &BhCurve) -> Vec<f64> {
        let bmax = c.b[c.b.len() - 1] * 1.3;
        (0..=4000).map(|k| bmax * k as f64 / 4000.0).collect()
    }

    #[test]
    fn bh_curve_reproduces_table_points() {
        let c = reference();
        for (&h, &b) in c.h.iter().zip(&c.b) {
            assert!(
                (c.h_of_b(b) - h).abs() <= 1e-9 * h.max(1.0),
                "H({b}) != {h}"
            );
            assert!((c.b_of_h(h) - b).abs() <= 1e-9, "B({h}) != {b}");
        }
    }

    #[test]
    fn bh_curve_is_monotone_with_positive_slope() {
        for c in [reference(), crate::materials::steel_1010_curve()] {
            let bs = samples(&c);
            for w in bs.windows(2) {
                assert!(
                    c.h_of_b(w[1]) > c.h_of_b(w[0]),
                    "H not increasing at B = {}",
                    w[1]
                );
            }
            for &b in &bs {
                assert!(c.dh_db(b) > 0.0, "dH/dB <= 0 at B = {b}");
            }
        }
    }

    #[test]
    fn bh_curve_is_c1_at_knots() {
        let c = reference();
        for i in 1..c.b.len() - 1 {
            let left = c.segment(i - 1);
            let right = c.segment(i);
            let t = c.b[i] - c.b[i - 1];
            let (hl, hr) = (left.h(t), right.h(0.0));
            let (dl, dr) = (left.dh(t), right.dh(0.0));
            assert!((hl - hr).abs() <= 1e-9 * hr.abs(), "H jumps at knot {i}");
            assert!(
                (dl - dr).abs() <= 1e-9 * dr.abs(),
                "dH/dB jumps at knot {i}"
            );
        }
        assert!(c.tail_is_c1());
        let n = c.b.len();
        let dl = c.segment(n - 2).dh(c.b[n - 1] - c.b[n - 2]);
        assert!((dl * MU0 - 1.0).abs() < 1e-9, "tail join not C1");
    }

    #[test]
    fn derivative_equals_finite_difference_of_h() {
        let c = reference();
        for &b in samples(&c).iter().skip(1) {
            let e = 1e-6;
            if c.b.iter().any(|&k| (k - b).abs() < 2.0 * e) {
                continue;
            }
            let fd = (c.h_of_b(b + e) - c.h_of_b(b - e)) / (2.0 * e);
            let (_, nu_d) = c.reluctivity(b);
            assert!(
                (fd - nu_d).abs() <= 1e-5 * nu_d.abs(),
                "B {b}: fd {fd} vs {nu_d}"
            );
        }
    }

    #[test]
    fn energy_equals_gauss_quadrature_of_h() {
        let c = reference();
        // 5-point Gauss-Legendre on 2000 sub-intervals: exact for cubics inside a segment.
        let x = [
            0.0,
            -0.538_469_310_105_683,
            0.538_469_310_105_683,
            -0.906_179_845_938_664,
            0.906_179_845_938_664,
        ];
        let w = [
            0.568_888_888_888_889,
            0.478_628_670_499_366,
            0.478_628_670_499_366,
            0.236_926_885_056_189,
            0.236_926_885_056_189,
        ];
        for &btop in &[0.1, 0.55, 1.0, 1.9, 2.36, 2.8] {
            let m = 2000;
            let hstep = btop / m as f64;
            let mut q = 0.0;
            for k in 0..m {
                let mid = (k as f64 + 0.5) * hstep;
                for j in 0..5 {
                    q += 0.5 * hstep * w[j] * c.h_of_b(mid + 0.5 * hstep * x[j]);
                }
            }
            let e = c.energy_density(btop);
            assert!((q - e).abs() <= 1e-6 * e, "B {btop}: quadrature {q} vs {e}");
        }
    }

    #[test]
    fn reluctivity_has_finite_limit_at_zero() {
        let c = reference();
        let (nu0, nud0) = c.reluctivity(0.0);
        assert!(nu0.is_finite() && nu0 > 0.0);
        assert!((nu0 - c.knot_slopes()[0]).abs() < 1e-12 * nu0);
        assert!((nud0 - nu0).abs() < 1e-12 * nu0);
        let (nu_small, _) = c.reluctivity(1e-9);
        assert!((nu_small - nu0).abs() <= 1e-6 * nu0);
        let (nu_neg, _) = c.reluctivity(-0.3);
        assert_eq!(nu_neg, c.reluctivity(0.3).0);
    }

    #[test]
    fn the_fused_evaluation_is_bitwise_the_separate_ones() {
        let c = reference();
        let knots = c.b.clone();
        let mut bs: Vec<f64> = (0..=3000).map(|k| k as f64 * 1e-3).collect();
        bs.extend(knots.iter().flat_map(|&b| [b, -b, b * (1.0 + 1e-15)]));
        bs.extend([1e-12, -0.7, 5.0]);
        for b in bs {
            let (nu, nu_d, w) = c.reluctivity_and_energy(b);
            let (nu2, nu_d2) = c.reluctivity(b);
            assert_eq!(nu.to_bits(), nu2.to_bits(), "nu at {b}");
            assert_eq!(nu_d.to_bits(), nu_d2.to_bits(), "nu_d at {b}");
            assert_eq!(w.to_bits(), c.energy_density(b).to_bits(), "w at {b}");
        }
    }

    #[test]
    fn tail_has_slope_mu0() {
        let c = reference();
        let (b1, b2) = (3.0, 4.0);
        let dh = c.h_of_b(b2) - c.h_of_b(b1);
        assert!((dh * MU0 - 1.0).abs() < 1e-12);
    }

    #[test]
    fn non_monotone_table_is_rejected_naming_the_point() {
        let err = BhCurve::new(vec![0.0, 100.0, 200.0, 150.0], vec![0.0, 0.2, 0.5, 0.6])
            .unwrap_err()
            .to_string();
        assert!(err.contains("point 3"), "{err}");
        let err = BhCurve::new(vec![0.0, 100.0, 200.0], vec![0.0, 0.5, 0.4])
            .unwrap_err()
            .to_string();
        assert!(err.contains("point 2"), "{err}");
    }

    #[test]
    fn unphysical_tables_are_rejected() {
        // Does not start at the origin.
        assert!(BhCurve::new(vec![10.0, 100.0], vec![0.0, 0.2]).is_err());
        // Not finite.
        assert!(BhCurve::new(vec![0.0, f64::NAN], vec![0.0, 0.2]).is_err());
        assert!(BhCurve::new(vec![0.0, 100.0], vec![0.0, f64::INFINITY]).is_err());
        // Mismatched lengths and too short.
        assert!(BhCurve::new(vec![0.0, 100.0], vec![0.0]).is_err());
        assert!(BhCurve::new(vec![0.0], vec![0.0]).is_err());
        // Less permeable than vacuum on the last segment.
        let err = BhCurve::new(vec![0.0, 100.0, 1.0e6], vec![0.0, 1.0, 1.5])
            .unwrap_err()
            .to_string();
        assert!(err.contains("mu0"), "{err}");
    }

    #[test]
    fn table_ending_below_saturation_is_monotone_with_kinked_tail() {
        let c = BhCurve::new(vec![0.0, 100.0, 200.0], vec![0.0, 0.5, 0.9]).unwrap();
        assert!(!c.tail_is_c1());
        let bs: Vec<f64> = (0..=1000).map(|k| 2.0 * k as f64 / 1000.0).collect();
        for w in bs.windows(2) {
            assert!(c.h_of_b(w[1]) > c.h_of_b(w[0]));
        }
    }
}
