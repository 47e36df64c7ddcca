//! Nonlinear least squares (Levenberg-Marquardt with a forward-difference Jacobian) for fitting
//! uncertain design parameters to measurements, with the parameters' standard errors from the
//! Gauss-Newton covariance s^2 (J^T J)^-1, s^2 = |r|^2 / (m - n).
//!
//! [`bounded_levenberg_marquardt`] (used by `stiffact calibrate`) keeps every parameter inside
//! [lo, hi] by projection: each trial point is the LM step clipped to the box, accepted only if
//! it lowers the cost (so the cost never rises); a parameter sitting on a bound whose gradient
//! points outward is frozen for that step (an active set), so the others can still move. The
//! residuals are expected to be weighted (model - target) / sigma, and the covariance reported is
//! (J^T J)^-1 of those weighted residuals: the targets' stated uncertainties propagated to the
//! parameters (no residual-variance scaling, so it is defined for m = n too).

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// Result of a fit.
#[derive(Debug, Clone, Serialize)]
pub struct FitResult {
    /// Fitted parameters, in the order of `p0`.
    pub params: Vec<f64>,
    /// One standard error per parameter (None when m <= n, so no residual variance is defined,
    /// or when J^T J is singular).
    pub std_errors: Vec<Option<f64>>,
    /// Root mean square of the residuals at the optimum.
    pub rms_residual: f64,
    /// Levenberg-Marquardt iterations taken (Jacobian evaluations).
    pub iterations: usize,
    /// True when the iteration stopped on a small step or because no step lowers the cost; false
    /// when it hit `max_iterations`.
    pub converged: bool,
}

/// Fit settings.
#[derive(Debug, Clone)]
pub struct FitSettings {
    /// Largest number of iterations.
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
pub fn levenberg_marquardt<F>(residuals: F, p0: &[f64], settings: &FitSettings) -> Option<FitResult>
where
    F: FnMut(&[f64]) -> Option<Vec<f64>>,
{
    levenberg_marquardt_observed(residuals, p0, settings, &mut |_| {})
}

/// [`levenberg_marquardt`] telling `on_iteration` the starting point (iteration 0) and every
/// accepted iteration, as [`bounded_levenberg_marquardt`] does (for progress lines).
pub fn levenberg_marquardt_observed<F>(
    mut residuals: F,
    p0: &[f64],
    settings: &FitSettings,
    on_iteration: &mut dyn FnMut(&LmIteration),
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
    on_iteration(&LmIteration::at(0, cost, &r, &p, 0.0));
    let mut iterations = 0;
    let mut converged = false;
    let mut jac = DMatrix::zeros(m, n);
    while iterations < settings.max_iterations {
        iterations += 1;
        forward_jacobian(&mut residuals, &p, &r, settings.fd_step, &mut jac)?;
        let jtj = jac.transpose() * &jac;
        let jtr = jac.transpose() * &r;
        let trial = unbounded_trial(
            &mut residuals,
            (&jtj, &jtr),
            &p,
            cost,
            &mut lambda,
            settings,
        );
        let accepted = trial.is_some();
        if let Some((q, rq, c, small)) = trial {
            p = q;
            r = rq;
            cost = c;
            on_iteration(&LmIteration::at(iterations, cost, &r, &p, lambda));
            lambda = (lambda * 0.3).max(1e-12);
            if small {
                converged = true;
            }
        }
        if !accepted || converged {
            // No step decreases the cost: a (local) minimum to the resolution of the Jacobian.
            converged = true;
            break;
        }
    }
    Some(FitResult {
        params: p.iter().copied().collect(),
        std_errors: standard_errors(&jac, cost, m, n),
        rms_residual: (cost / m.max(1) as f64).sqrt(),
        iterations,
        converged,
    })
}

/// The forward-difference Jacobian of `residuals` at `p` (residuals `r`) into `jac`: step
/// `fd_step` relative to |p_j| (absolute at p_j = 0). None when the model cannot be evaluated.
fn forward_jacobian<F>(
    residuals: &mut F,
    p: &DVector<f64>,
    r: &DVector<f64>,
    fd_step: f64,
    jac: &mut DMatrix<f64>,
) -> Option<()>
where
    F: FnMut(&[f64]) -> Option<Vec<f64>>,
{
    for j in 0..p.len() {
        let h = if p[j] == 0.0 {
            fd_step
        } else {
            fd_step * p[j].abs()
        };
        let mut q = p.clone();
        q[j] += h;
        let rq = DVector::from_vec(residuals(q.as_slice())?);
        jac.set_column(j, &((rq - r) / h));
    }
    Some(())
}

/// Up to 30 damped Gauss-Newton trials (J^T J + lambda diag(J^T J)) dp = -J^T r from `p`
/// (`lambda` x10 after each rejected one): the first that does not raise the cost, as (point,
/// residuals, cost, whether the step was small), `lambda` as it was accepted; None when none.
fn unbounded_trial<F>(
    residuals: &mut F,
    (jtj, jtr): (&DMatrix<f64>, &DVector<f64>),
    p: &DVector<f64>,
    cost: f64,
    lambda: &mut f64,
    settings: &FitSettings,
) -> Option<(DVector<f64>, DVector<f64>, f64, bool)>
where
    F: FnMut(&[f64]) -> Option<Vec<f64>>,
{
    for _ in 0..30 {
        let mut a = jtj.clone();
        for k in 0..p.len() {
            a[(k, k)] += *lambda * jtj[(k, k)].max(1e-300);
        }
        let Some(step) = a.lu().solve(&(-jtr)) else {
            *lambda *= 10.0;
            continue;
        };
        let q = p + &step;
        if let Some(rq) = residuals(q.as_slice()) {
            let rq = DVector::from_vec(rq);
            let c = rq.norm_squared();
            if c.is_finite() && c <= cost {
                let small =
                    step.norm() <= settings.rel_tolerance * (p.norm() + settings.rel_tolerance);
                return Some((q, rq, c, small));
            }
        }
        *lambda *= 10.0;
    }
    None
}

/// The parameters' standard errors from the Gauss-Newton covariance s^2 (J^T J)^-1,
/// s^2 = cost / (m - n): None each when m <= n or J^T J is singular.
fn standard_errors(jac: &DMatrix<f64>, cost: f64, m: usize, n: usize) -> Vec<Option<f64>> {
    if m > n {
        let s2 = cost / (m - n) as f64;
        match (jac.transpose() * jac).try_inverse() {
            Some(cov) => (0..n)
                .map(|k| Some((s2 * cov[(k, k)]).max(0.0).sqrt()))
                .collect(),
            None => vec![None; n],
        }
    } else {
        vec![None; n]
    }
}

/// One accepted (or final) iteration of [`bounded_levenberg_marquardt`].
#[derive(Debug, Clone, Serialize)]
pub struct LmIteration {
    /// Iteration number (0: the starting point).
    pub iteration: usize,
    /// Sum of squared (weighted) residuals.
    pub cost: f64,
    /// Largest |residual|.
    pub max_abs_residual: f64,
    /// Parameters after this iteration.
    pub params: Vec<f64>,
    /// Damping parameter lambda of the accepted step (0 for the starting point).
    pub lambda: f64,
}

impl LmIteration {
    /// The record of iteration `iteration` at parameters `p` with residuals `r`.
    fn at(iteration: usize, cost: f64, r: &DVector<f64>, p: &DVector<f64>, lambda: f64) -> Self {
        LmIteration {
            iteration,
            cost,
            max_abs_residual: r.iter().fold(0.0f64, |a, x| a.max(x.abs())),
            params: p.iter().copied().collect(),
            lambda,
        }
    }
}

/// Result of [`bounded_levenberg_marquardt`].
#[derive(Debug, Clone)]
pub struct BoundedFit {
    /// Parameters at the end, inside [lo, hi].
    pub params: Vec<f64>,
    /// Residuals at `params` (weighted, as `residuals` returns them).
    pub residuals: Vec<f64>,
    /// Jacobian d r_i / d p_j at `params` (forward or, at an upper bound, backward differences).
    pub jacobian: DMatrix<f64>,
    /// Sum of squared residuals at `params`.
    pub cost: f64,
    /// Accepted iterations.
    pub iterations: usize,
    /// True when it stopped for a reason other than the iteration limit (see `stop`).
    pub converged: bool,
    /// Why it stopped.
    pub stop: String,
    /// The starting point and every accepted iteration.
    pub history: Vec<LmIteration>,
}

/// Settings of [`bounded_levenberg_marquardt`].
#[derive(Debug, Clone)]
pub struct BoundedSettings {
    /// Largest number of accepted iterations.
    pub max_iterations: usize,
    /// Stop when every |residual| is below this (weighted residuals: a fraction of sigma).
    pub residual_tolerance: f64,
    /// Stop when an accepted step lowers the cost by less than this fraction.
    pub cost_tolerance: f64,
    /// Finite-difference step, as a fraction of each parameter's scale (|p|, or the bound
    /// range when that is smaller and finite, or 1 for p = 0 and no bounds).
    pub fd_step: f64,
}

impl Default for BoundedSettings {
    fn default() -> Self {
        BoundedSettings {
            max_iterations: 30,
            residual_tolerance: 0.05,
            cost_tolerance: 1e-9,
            fd_step: 1e-3,
        }
    }
}

fn clip(v: f64, lo: f64, hi: f64) -> f64 {
    v.max(lo).min(hi)
}

fn jacobian_at<F>(
    residuals: &mut F,
    p: &DVector<f64>,
    r: &DVector<f64>,
    lo: &[f64],
    hi: &[f64],
    fd: f64,
) -> Option<DMatrix<f64>>
where
    F: FnMut(&[f64]) -> Option<Vec<f64>>,
{
    let (m, n) = (r.len(), p.len());
    let mut jac = DMatrix::zeros(m, n);
    for j in 0..n {
        let range = hi[j] - lo[j];
        let mut scale = p[j].abs();
        if range.is_finite() && (scale == 0.0 || range < scale) {
            scale = range;
        }
        if scale == 0.0 || !scale.is_finite() {
            scale = 1.0;
        }
        let mut h = fd * scale;
        if p[j] + h > hi[j] {
            h = -h;
        }
        let mut q = p.clone();
        q[j] += h;
        let rq = DVector::from_vec(residuals(q.as_slice())?);
        if rq.len() != m {
            return None;
        }
        jac.set_column(j, &((rq - r) / h));
    }
    Some(jac)
}

/// The parameters free to move: all but those on a bound whose descent direction (-J^T r)
/// points out of the box (the active set).
fn free_parameters(
    jac: &DMatrix<f64>,
    r: &DVector<f64>,
    p: &DVector<f64>,
    lo: &[f64],
    hi: &[f64],
) -> Vec<usize> {
    let g = jac.transpose() * r;
    (0..p.len())
        .filter(|&j| !((p[j] <= lo[j] && g[j] > 0.0) || (p[j] >= hi[j] && g[j] < 0.0)))
        .collect()
}

/// One Levenberg-Marquardt iteration's data: the Jacobian and residuals at `p`, its cost
/// |r|^2, the free parameters and the box.
struct Damped<'a> {
    jac: &'a DMatrix<f64>,
    r: &'a DVector<f64>,
    p: &'a DVector<f64>,
    cost: f64,
    free: &'a [usize],
    lo: &'a [f64],
    hi: &'a [f64],
}

/// A trial point that lowered the cost.
struct Accepted {
    p: DVector<f64>,
    r: DVector<f64>,
    cost: f64,
}

impl Damped<'_> {
    /// Up to 30 damped Gauss-Newton trials on the free parameters, (J^T J + lambda
    /// diag(J^T J)) dp = -J^T r clipped into the box: `lambda` x10 after each rejected trial,
    /// x0.3 (at least 1e-12) on the first that lowers the cost, which is returned.
    fn step<F>(&self, residuals: &mut F, lambda: &mut f64) -> Option<Accepted>
    where
        F: FnMut(&[f64]) -> Option<Vec<f64>>,
    {
        let (free, p, lo, hi) = (self.free, self.p, self.lo, self.hi);
        let jf = DMatrix::from_fn(self.r.len(), free.len(), |i, k| self.jac[(i, free[k])]);
        let jtj = jf.transpose() * &jf;
        let jtr = jf.transpose() * self.r;
        for _ in 0..30 {
            let mut a = jtj.clone();
            for k in 0..free.len() {
                a[(k, k)] += *lambda * jtj[(k, k)].max(1e-300);
            }
            let Some(step) = a.lu().solve(&(-&jtr)) else {
                *lambda *= 10.0;
                continue;
            };
            let mut q = p.clone();
            for (k, &j) in free.iter().enumerate() {
                q[j] = clip(p[j] + step[k], lo[j], hi[j]);
            }
            if q == *p {
                *lambda *= 10.0;
                continue;
            }
            if let Some(rq) = residuals(q.as_slice()) {
                let rq = DVector::from_vec(rq);
                let c = rq.norm_squared();
                if c.is_finite() && c < self.cost {
                    *lambda = (*lambda * 0.3).max(1e-12);
                    return Some(Accepted {
                        p: q,
                        r: rq,
                        cost: c,
                    });
                }
            }
            *lambda *= 10.0;
        }
        None
    }
}

/// Minimises |r(p)|^2 over the box [lo, hi] from `p0` (clipped into the box). `residuals`
/// returns `None` where the model cannot be evaluated (the trial is rejected). `on_iteration`
/// sees every accepted iteration. `None` if the model cannot be evaluated at the start.
pub fn bounded_levenberg_marquardt<F>(
    mut residuals: F,
    p0: &[f64],
    lo: &[f64],
    hi: &[f64],
    settings: &BoundedSettings,
    on_iteration: &mut dyn FnMut(&LmIteration),
) -> Option<BoundedFit>
where
    F: FnMut(&[f64]) -> Option<Vec<f64>>,
{
    let n = p0.len();
    let mut p = DVector::from_iterator(n, (0..n).map(|j| clip(p0[j], lo[j], hi[j])));
    let mut r = DVector::from_vec(residuals(p.as_slice())?);
    let mut cost = r.norm_squared();
    let max_abs = |r: &DVector<f64>| r.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let mut history = vec![LmIteration::at(0, cost, &r, &p, 0.0)];
    on_iteration(&history[0]);
    let mut lambda = 1e-3;
    let mut iterations = 0;
    let mut stop = String::from("iteration limit");
    let mut converged = false;
    let mut jac = jacobian_at(&mut residuals, &p, &r, lo, hi, settings.fd_step)?;
    loop {
        if max_abs(&r) <= settings.residual_tolerance {
            stop = format!(
                "every |residual| <= {} (weighted)",
                settings.residual_tolerance
            );
            converged = true;
            break;
        }
        if iterations >= settings.max_iterations {
            break;
        }
        iterations += 1;
        let free = free_parameters(&jac, &r, &p, lo, hi);
        if free.is_empty() {
            stop = "every parameter is held by a bound".into();
            converged = true;
            break;
        }
        let trial = Damped {
            jac: &jac,
            r: &r,
            p: &p,
            cost,
            free: &free,
            lo,
            hi,
        };
        let Some(t) = trial.step(&mut residuals, &mut lambda) else {
            stop = "no step lowers the cost (a minimum to the Jacobian's resolution)".into();
            converged = true;
            break;
        };
        let small_gain = cost - t.cost <= settings.cost_tolerance * cost;
        (p, r, cost) = (t.p, t.r, t.cost);
        let it = LmIteration::at(iterations, cost, &r, &p, lambda);
        on_iteration(&it);
        history.push(it);
        jac = jacobian_at(&mut residuals, &p, &r, lo, hi, settings.fd_step)?;
        if small_gain {
            stop = "the cost stopped falling".into();
            converged = true;
            break;
        }
    }
    Some(BoundedFit {
        params: p.iter().copied().collect(),
        residuals: r.iter().copied().collect(),
        jacobian: jac,
        cost,
        iterations,
        converged,
        stop,
        history,
    })
}

/// Identifiability of a fit from its (weighted) Jacobian.
#[derive(Debug, Clone, Serialize)]
pub struct Identifiability {
    /// Parameter covariance (J^T J)^-1 (None when singular).
    pub covariance: Option<Vec<Vec<f64>>>,
    /// Correlation matrix from the covariance.
    pub correlation: Option<Vec<Vec<f64>>>,
    /// Singular values of J with each column scaled by its parameter's scale, descending.
    pub singular_values: Vec<f64>,
    /// Largest over smallest scaled singular value (infinite when singular).
    pub condition_number: f64,
    /// Identifiability problems in words: more parameters than targets, a parameter no target
    /// depends on, a near-singular Jacobian.
    pub warnings: Vec<String>,
}

/// Condition numbers above this make the Jacobian "near-singular" for the warning.
pub const NEAR_SINGULAR_CONDITION: f64 = 1e6;

/// Covariance, correlation and identifiability warnings for Jacobian `jac` (m x n) at
/// parameters with scales `scales` (e.g. the bound ranges), named `names`.
pub fn identifiability(jac: &DMatrix<f64>, scales: &[f64], names: &[String]) -> Identifiability {
    let (m, n) = jac.shape();
    let mut warnings = Vec::new();
    if n > m {
        warnings.push(format!(
            "{n} parameters but only {m} targets: the targets cannot identify them all"
        ));
    }
    let js = DMatrix::from_fn(m, n, |i, j| jac[(i, j)] * scales[j]);
    let mut sv: Vec<f64> = js
        .clone()
        .svd(false, false)
        .singular_values
        .iter()
        .copied()
        .collect();
    sv.sort_by(|a, b| b.total_cmp(a));
    let smax = sv.first().copied().unwrap_or(0.0);
    let smin = if n > m {
        0.0
    } else {
        sv.last().copied().unwrap_or(0.0)
    };
    let cond = if smin > 0.0 {
        smax / smin
    } else {
        f64::INFINITY
    };
    for (j, name) in names.iter().enumerate().take(n) {
        if js.column(j).norm() <= 1e-12 * smax.max(1e-300) {
            warnings.push(format!(
                "{name}: no target depends on it (its Jacobian column is zero)"
            ));
        }
    }
    if n <= m && cond > NEAR_SINGULAR_CONDITION {
        warnings.push(format!(
            "near-singular Jacobian (condition number {cond:.3e} > {NEAR_SINGULAR_CONDITION:e}): \
             some combination of parameters is not determined by the targets"
        ));
    }
    let cov = (jac.transpose() * jac)
        .try_inverse()
        .filter(|c| c.iter().all(|v| v.is_finite()) && (0..n).all(|k| c[(k, k)] > 0.0));
    let cov = if n > m || cond.is_infinite() {
        None
    } else {
        cov
    };
    let corr = cov.as_ref().map(|c| {
        (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| c[(i, j)] / (c[(i, i)] * c[(j, j)]).sqrt())
                    .collect()
            })
            .collect()
    });
    Identifiability {
        covariance: cov.map(|c| {
            (0..n)
                .map(|i| (0..n).map(|j| c[(i, j)]).collect())
                .collect()
        }),
        correlation: corr,
        singular_values: sv,
        condition_number: cond,
        warnings,
    }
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

    #[test]
    fn bounded_fit_stops_on_the_bound_and_finds_an_interior_optimum() {
        // r = p - 3 with p in [0, 2]: the optimum is the bound 2.
        let mut seen = 0;
        let fit = bounded_levenberg_marquardt(
            |p| Some(vec![p[0] - 3.0]),
            &[0.5],
            &[0.0],
            &[2.0],
            &BoundedSettings::default(),
            &mut |_| seen += 1,
        )
        .unwrap();
        assert_eq!(fit.params[0], 2.0);
        assert!(seen >= 2);
        // Rosenbrock-like exact system with an interior solution (1, 1) inside [0, 5]^2.
        let fit = bounded_levenberg_marquardt(
            |p| Some(vec![10.0 * (p[1] - p[0] * p[0]), 1.0 - p[0]]),
            &[3.0, 0.5],
            &[0.0, 0.0],
            &[5.0, 5.0],
            &BoundedSettings {
                residual_tolerance: 1e-9,
                max_iterations: 200,
                ..BoundedSettings::default()
            },
            &mut |_| {},
        )
        .unwrap();
        assert!(fit.converged, "{}", fit.stop);
        assert!((fit.params[0] - 1.0).abs() < 1e-6 && (fit.params[1] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn identifiability_warns_for_collinear_columns_and_gives_linear_covariance() {
        let names = vec!["a".to_string(), "b".to_string()];
        // Linear model r = J p - y with known J: covariance (J^T J)^-1 exactly.
        let j = DMatrix::from_row_slice(2, 2, &[2.0, 0.0, 0.0, 4.0]);
        let id = identifiability(&j, &[1.0, 1.0], &names);
        assert!(id.warnings.is_empty(), "{:?}", id.warnings);
        let c = id.covariance.unwrap();
        assert!((c[0][0] - 0.25).abs() < 1e-12 && (c[1][1] - 1.0 / 16.0).abs() < 1e-12);
        // Two parameters acting only through their sum: singular.
        let j = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 2.0, 2.0]);
        let id = identifiability(&j, &[1.0, 1.0], &names);
        assert!(
            id.warnings.iter().any(|w| w.contains("near-singular")),
            "{:?}",
            id.warnings
        );
        assert!(id.covariance.is_none());
        // More parameters than targets.
        let j = DMatrix::from_row_slice(1, 2, &[1.0, 3.0]);
        let id = identifiability(&j, &[1.0, 1.0], &names);
        assert!(id.warnings.iter().any(|w| w.contains("only 1 targets")));
    }
}
