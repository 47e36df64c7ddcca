//! Nonlinear least squares (Levenberg-Marquardt with a forward-difference Jacobian) for fitting
//! uncertain design parameters to measurements, with the parameters' standard errors from the
//! Gauss-Newton covariance s^2 (J^T J)^-1, s^2 = |r|^2 / (m - n).

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// Result of a fit.
#[derive(Debug, Clone, Serialize)]
pub struct FitResult {
    pub params: Vec<f64>,
    /// One standard error per parameter (None when m <= n, so no residual variance is defined,
    /// or when J^T J is singular).
    pub std_errors: Vec<Option<f64>>,
    /// Root mean square of the residuals at the optimum.
    pub rms_residual: f64,
    pub iterations: usize,
    pub converged: bool,
}

/// Fit settings.
#[derive(Debug, Clone)]
pub struct FitSettings {
    pub max_iterations: usize,
    /// Stop when an accepted step is smaller than this relative to |p|.
    pub rel_tolerance: f64,
    /// Relative finite-difference step for the Jacobian.
    pub fd_step: f64,
}

impl Default for FitSettings {
    fn default() -> Self {
        FitSettings {
            max_iterations: 100,
            rel_tolerance: 1e-10,
            fd_step: 1e-7,
        }
    }
}

/// Minimises |r(p)|^2 from `p0`. `residuals` returns `None` where the model cannot be evaluated
/// (the step is then rejected as if it increased the cost).
pub fn levenberg_marquardt<F>(
    mut residuals: F,
    p0: &[f64],
    settings: &FitSettings,
) -> Option<FitResult>
where
    F: FnMut(&[f64]) -> Option<Vec<f64>>,
{
    let n = p0.len();
    let mut p = DVector::from_column_slice(p0);
    let mut r = DVector::from_vec(residuals(p.as_slice())?);
    let m = r.len();
    let mut cost = r.norm_squared();
    let mut lambda = 1e-3;
    let mut iterations = 0;
    let mut converged = false;
    let mut jac = DMatrix::zeros(m, n);
    while iterations < settings.max_iterations {
        iterations += 1;
        for j in 0..n {
            let h = if p[j] == 0.0 {
                settings.fd_step
            } else {
                settings.fd_step * p[j].abs()
            };
            let mut q = p.clone();
            q[j] += h;
            let rq = DVector::from_vec(residuals(q.as_slice())?);
            jac.set_column(j, &((rq - &r) / h));
        }
        let jtj = jac.transpose() * &jac;
        let jtr = jac.transpose() * &r;
        let mut accepted = false;
        for _ in 0..30 {
            let mut a = jtj.clone();
            for k in 0..n {
                a[(k, k)] += lambda * jtj[(k, k)].max(1e-300);
            }
            let Some(step) = a.lu().solve(&(-&jtr)) else {
                lambda *= 10.0;
                continue;
            };
            let q = &p + &step;
            if let Some(rq) = residuals(q.as_slice()) {
                let rq = DVector::from_vec(rq);
                let c = rq.norm_squared();
                if c.is_finite() && c <= cost {
                    let small =
                        step.norm() <= settings.rel_tolerance * (p.norm() + settings.rel_tolerance);
                    p = q;
                    r = rq;
                    cost = c;
                    lambda = (lambda * 0.3).max(1e-12);
                    accepted = true;
                    if small {
                        converged = true;
                    }
                    break;
                }
            }
            lambda *= 10.0;
        }
        if !accepted || converged {
            // No step decreases the cost: a (local) minimum to the resolution of the Jacobian.
            converged = true;
            break;
        }
    }
    let std_errors = if m > n {
        let s2 = cost / (m - n) as f64;
        match (jac.transpose() * &jac).try_inverse() {
            Some(cov) => (0..n)
                .map(|k| Some((s2 * cov[(k, k)]).max(0.0).sqrt()))
                .collect(),
            None => vec![None; n],
        }
    } else {
        vec![None; n]
    };
    Some(FitResult {
        params: p.iter().copied().collect(),
        std_errors,
        rms_residual: (cost / m.max(1) as f64).sqrt(),
        iterations,
        converged,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_exponential_parameters_from_exact_data() {
        let xs: Vec<f64> = (0..20).map(|i| i as f64 * 0.1).collect();
        let ys: Vec<f64> = xs.iter().map(|x| 2.5 * (-1.3 * x).exp()).collect();
        let fit = levenberg_marquardt(
            |p| {
                Some(
                    xs.iter()
                        .zip(&ys)
                        .map(|(x, y)| p[0] * (-p[1] * x).exp() - y)
                        .collect(),
                )
            },
            &[1.0, 0.5],
            &FitSettings::default(),
        )
        .unwrap();
        assert!(fit.converged);
        assert!(
            (fit.params[0] - 2.5).abs() < 1e-6 && (fit.params[1] - 1.3).abs() < 1e-6,
            "{:?}",
            fit.params
        );
        assert!(fit.rms_residual < 1e-8);
    }

    #[test]
    fn standard_error_of_a_mean_is_sigma_over_sqrt_n() {
        // Fitting a constant to data with sample standard deviation s gives s / sqrt(m).
        let ys = [1.0, 2.0, 3.0, 4.0, 5.0];
        let fit = levenberg_marquardt(
            |p| Some(ys.iter().map(|y| p[0] - y).collect()),
            &[0.0],
            &FitSettings::default(),
        )
        .unwrap();
        let s = (ys.iter().map(|y| (y - 3.0f64).powi(2)).sum::<f64>() / 4.0).sqrt();
        assert!((fit.params[0] - 3.0).abs() < 1e-8, "{fit:?}");
        let se = fit.std_errors[0].unwrap();
        assert!((se - s / 5f64.sqrt()).abs() < 1e-6, "{se}");
    }
}
