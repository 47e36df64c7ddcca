//! Variable-step BDF1 (backward Euler) and BDF2: derivative coefficients and the local error
//! estimates from divided differences of the accepted solutions.
//!
//! BDF of order p approximates y'(t_{n+1}) by the derivative of the polynomial through the
//! last p + 1 solutions. With h = t_{n+1} - t_n, w = h / h_prev:
//!
//! ```text
//! BE:   y' ~ (y_{n+1} - y_n) / h
//! BDF2: y' ~ [ (1 + 2w)/(1 + w) y_{n+1} - (1 + w) y_n + w^2/(1 + w) y_{n-1} ] / h
//! ```
//! Local error (the defect of the interpolating polynomial's derivative divided by the
//! coefficient a0 of y_{n+1}): BE h^2 y''/2, BDF2 y''' h (h + h_prev) / 6 * (1 + w) h / (1 + 2w)
//! (= 2/9 h^3 y''' at constant step), with y'' ~ 2 D2 and y''' ~ 6 D3 the divided differences
//! through the newest 3 or 4 solutions. BDF2 is zero-stable for w < 1 + sqrt(2): the
//! controller caps w at 2.

/// The time-integration scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Scheme {
    /// Backward Euler (BDF1), order 1, L-stable (`be`, as `--scheme` spells it).
    #[serde(rename = "be", alias = "backward_euler")]
    BackwardEuler,
    /// Variable-step BDF2, order 2, L-stable (first step after a start or a breakpoint: BE).
    Bdf2,
}

impl Scheme {
    /// Order of accuracy: 1 for backward Euler, 2 for BDF2.
    pub fn order(self) -> usize {
        match self {
            Scheme::BackwardEuler => 1,
            Scheme::Bdf2 => 2,
        }
    }
}

/// Coefficients [a0, a1, a2] with y'(t_{n+1}) ~ a0 y_{n+1} + a1 y_n + a2 y_{n-1}.
pub fn coefficients(order: usize, h: f64, h_prev: f64) -> [f64; 3] {
    if order < 2 {
        return [1.0 / h, -1.0 / h, 0.0];
    }
    let w = h / h_prev;
    [
        (1.0 + 2.0 * w) / ((1.0 + w) * h),
        -(1.0 + w) / h,
        w * w / ((1.0 + w) * h),
    ]
}

/// Local-error factor: (numerical - exact) = factor * D, D the divided difference of order `order + 1`
/// through the newest `order + 2` solutions (times `ts`, newest first).
pub fn error_factor(order: usize, ts: &[f64]) -> f64 {
    let h = ts[0] - ts[1];
    if order < 2 {
        // h^2 y''/2 with y'' = 2 D2
        return h * h;
    }
    let hp = ts[1] - ts[2];
    let w = h / hp;
    // y''' = 6 D3
    h * (h + hp) * (1.0 + w) * h / (1.0 + 2.0 * w)
}

/// Weights w with p(t) = sum_k w_k y_k, p the polynomial through the (up to 3) samples at `ts`
/// (newest first, distinct): Lagrange's basis at `t`; entries past `ts.len()` are 0. The step's
/// predictor (extrapolation to the step's end) of the field and the plate force.
pub fn extrapolation_weights(ts: &[f64], t: f64) -> [f64; 3] {
    let n = ts.len().min(3);
    let mut w = [0.0; 3];
    for k in 0..n {
        w[k] = (0..n)
            .filter(|&j| j != k)
            .map(|j| (t - ts[j]) / (ts[k] - ts[j]))
            .product();
    }
    w
}

/// Weights w with [`divided_difference`]`(ts, ys) = sum_k w_k ys_k`: w_k = 1 / prod_{j != k}
/// (t_k - t_j) (distinct times).
pub fn divided_difference_weights(ts: &[f64]) -> Vec<f64> {
    (0..ts.len())
        .map(|k| {
            1.0 / (0..ts.len())
                .filter(|&j| j != k)
                .map(|j| ts[k] - ts[j])
                .product::<f64>()
        })
        .collect()
}

/// Divided difference of order ts.len() - 1 of scalar samples (newest first).
pub fn divided_difference(ts: &[f64], ys: &[f64]) -> f64 {
    let mut d: Vec<f64> = ys.to_vec();
    let n = ts.len();
    for k in 1..n {
        for j in 0..n - k {
            d[j] = (d[j] - d[j + 1]) / (ts[j] - ts[j + k]);
        }
    }
    d[0]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bdf2_is_exact_for_quadratics_at_any_step_ratio() {
        let y = |t: f64| 3.0 - 2.0 * t + 5.0 * t * t;
        let dy = |t: f64| -2.0 + 10.0 * t;
        for (h, hp) in [(0.1, 0.1), (0.2, 0.1), (0.05, 0.13)] {
            let t1 = 1.0;
            let c = coefficients(2, h, hp);
            let d = c[0] * y(t1) + c[1] * y(t1 - h) + c[2] * y(t1 - h - hp);
            assert!((d - dy(t1)).abs() < 1e-10, "{h} {hp}: {d}");
        }
    }

    #[test]
    fn extrapolation_weights_reproduce_polynomials_of_the_sample_count_minus_one() {
        let ts = [1.0, 0.9, 0.83];
        let t = 1.12;
        // quadratic through 3 samples, line through 2, constant through 1: exact
        let q = |t: f64| 2.0 - 3.0 * t + 4.0 * t * t;
        let w = extrapolation_weights(&ts, t);
        let p: f64 = (0..3).map(|k| w[k] * q(ts[k])).sum();
        assert!((p - q(t)).abs() < 1e-12, "{p} vs {}", q(t));
        let l = |t: f64| 0.5 + 7.0 * t;
        let w = extrapolation_weights(&ts[..2], t);
        assert_eq!(w[2], 0.0);
        assert!((w[0] * l(ts[0]) + w[1] * l(ts[1]) - l(t)).abs() < 1e-12);
        assert_eq!(extrapolation_weights(&ts[..1], t), [1.0, 0.0, 0.0]);
        // a cubic is not reproduced by three samples: the weights are no identity
        let c = |t: f64| t * t * t;
        let w = extrapolation_weights(&ts, t);
        let p: f64 = (0..3).map(|k| w[k] * c(ts[k])).sum();
        assert!((p - c(t)).abs() > 1e-4);
    }

    #[test]
    fn divided_difference_weights_give_the_recursive_divided_difference() {
        let ts = [1.0, 0.93, 0.81, 0.8];
        let ys = [0.3, -1.2, 2.5, 0.7];
        for n in 1..=4 {
            let w = divided_difference_weights(&ts[..n]);
            let d: f64 = w.iter().zip(&ys).map(|(w, y)| w * y).sum();
            let r = divided_difference(&ts[..n], &ys[..n]);
            assert!((d - r).abs() <= 1e-9 * r.abs().max(1.0), "{n}: {d} vs {r}");
        }
        // D3 of t^3 is its leading coefficient 1
        let w = divided_difference_weights(&ts);
        let d: f64 = w.iter().zip(&ts).map(|(w, t)| w * t * t * t).sum();
        assert!((d - 1.0).abs() < 1e-9, "{d}");
    }

    #[test]
    fn error_estimate_equals_the_true_local_error_for_a_cubic() {
        // y = t^3: y''' = 6 = 6 D3 exactly. One BDF2 step of y' = 3 t^2 from exact history:
        // a0 y1 + a1 y0 + a2 y_{-1} = 3 t1^2 -> y1; y1 - t1^3 is the local error.
        let (h, hp, t1) = (0.1, 0.07, 1.0);
        let c = coefficients(2, h, hp);
        let (t0, tm) = (t1 - h, t1 - h - hp);
        let y1 = (3.0 * t1 * t1 - c[1] * t0.powi(3) - c[2] * tm.powi(3)) / c[0];
        let lte = y1 - t1.powi(3);
        let ts = [t1, t0, tm, tm - 0.05];
        let d3 = divided_difference(&ts, &ts.map(|t| t.powi(3)));
        let est = error_factor(2, &ts) * d3;
        assert!(
            (est - lte).abs() < 1e-12 * lte.abs().max(1e-3),
            "{est} vs {lte}"
        );
    }
}
