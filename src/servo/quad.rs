//! Adaptive quadrature of `(1/2 pi) int |G(j w)|^2 dw` (the squared H2 norm), used to verify the
//! Lyapunov/Gramian result independently.

use num_complex::Complex64;
use std::f64::consts::PI;

/// Adaptive Simpson on one panel; `fa`, `fm`, `fb` are the integrand at a, (a+b)/2, b.
#[allow(clippy::too_many_arguments)]
fn simpson(
    f: &impl Fn(f64) -> f64,
    a: f64,
    b: f64,
    fa: f64,
    fm: f64,
    fb: f64,
    whole: f64,
    tol: f64,
    depth: u32,
) -> f64 {
    let m = 0.5 * (a + b);
    let (lm, rm) = (0.5 * (a + m), 0.5 * (m + b));
    let (flm, frm) = (f(lm), f(rm));
    let left = (m - a) / 6.0 * (fa + 4.0 * flm + fm);
    let right = (b - m) / 6.0 * (fm + 4.0 * frm + fb);
    let delta = left + right - whole;
    if depth == 0 || delta.abs() <= 15.0 * tol {
        return left + right + delta / 15.0;
    }
    simpson(f, a, m, fa, flm, fm, left, tol / 2.0, depth - 1)
        + simpson(f, m, b, fm, frm, fb, right, tol / 2.0, depth - 1)
}

/// `(1/2 pi) int_{-inf}^{inf} |g(j w)|^2 dw = (1/pi) int_0^inf |g|^2 dw` restricted to
/// `[f_lo_hz, f_hi_hz]`, integrated over `u = ln w` on `panels` initial panels refined to an
/// absolute tolerance `rel_tol` times a first estimate. `g` takes omega in rad/s.
pub fn h2_squared_by_quadrature(
    g: &impl Fn(f64) -> Complex64,
    f_lo_hz: f64,
    f_hi_hz: f64,
    panels: usize,
    rel_tol: f64,
) -> f64 {
    let integrand = |u: f64| {
        let w = u.exp();
        g(w).norm_sqr() * w / PI
    };
    let (u0, u1) = ((2.0 * PI * f_lo_hz).ln(), (2.0 * PI * f_hi_hz).ln());
    let h = (u1 - u0) / panels as f64;
    let pts: Vec<f64> = (0..=2 * panels)
        .map(|i| integrand(u0 + 0.5 * h * i as f64))
        .collect();
    let rough: f64 = (0..panels)
        .map(|k| h / 6.0 * (pts[2 * k] + 4.0 * pts[2 * k + 1] + pts[2 * k + 2]))
        .sum();
    let tol = rel_tol * rough.abs() / panels as f64;
    (0..panels)
        .map(|k| {
            let a = u0 + h * k as f64;
            let (fa, fm, fb) = (pts[2 * k], pts[2 * k + 1], pts[2 * k + 2]);
            let whole = h / 6.0 * (fa + 4.0 * fm + fb);
            simpson(&integrand, a, a + h, fa, fm, fb, whole, tol, 40)
        })
        .sum()
}
