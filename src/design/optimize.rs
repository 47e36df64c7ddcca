//! The optimiser core: a gradient-based constrained minimisation over a small [`Model`] trait
//! (objective, nonlinear constraints, their gradients, bounds and linear constraints), with the
//! history of every evaluation, invalid trial points cut back instead of ending the run, and
//! the Lagrange multipliers of the active constraints at the end.
//!
//! # Method
//! SLSQP (Kraft 1988; the `slsqp` crate, a pure-Rust translation of NLopt's SLSQP): a
//! sequential quadratic programme with a BFGS Hessian of the Lagrangian, bounds handled
//! exactly, inequality constraints g_j(x) >= 0 with user gradients. Chosen because it is the
//! method with the fewest function-plus-gradient evaluations on small smooth constrained
//! problems (28-71 on 5-20 variables), it takes the exact gradients the adjoint gives, it is
//! pure Rust without dependencies (no C build), MIT licensed, and maintained (releases in 2026).
//!
//! # Invalid trial points
//! [`Model::evaluate`] may refuse a point ([`Refused`]: a geometry that does not validate, a
//! mesh morph that would invert a cell). The driver then returns +inf to SLSQP, whose line
//! search halves the step on a non-finite merit function (NLopt's rule), records the point in
//! the history as refused and goes on. The start point must be valid.
//!
//! # One point, one evaluation
//! Points within [`SAME_POINT`] of an evaluated one in every variable are that point: SLSQP's
//! stalled line searches ask for the same point again and again, 1e-10 apart, and each would
//! otherwise spend an evaluation of the budget (a design model's solve).
//!
//! # The point returned
//! SLSQP's own choice, unless the last evaluated point that meets every constraint to
//! [`FEASIBILITY_TOL`] (min_j g_j >= -tol, linear constraints included) has a lower objective
//! or SLSQP's choice misses that tolerance: the `slsqp` crate keeps the best point whose
//! constraints hold exactly (a tolerance of 0), so a run that converges onto an active
//! nonlinear constraint, where the last iterates miss it by round-off (g = -1e-11), would hand
//! back its start point. The last such point, not the lowest: the lowest would be one that
//! spends the tolerance on the objective before the run converged. Without a point within the
//! tolerance, SLSQP's is returned (and the caller sees it infeasible).
//!
//! # Multipliers
//! At the returned point, the constraints with |g_j| <= `active_tol` are active; their
//! multipliers solve min |grad f - sum_j lambda_j grad g_j| (least squares over the active
//! set, bounds at their limits included as constraints): lambda_j is what the optimum would
//! gain in f per unit of constraint j relaxed.

use std::cell::RefCell;

use serde::Serialize;

use super::DesignError;

/// A trial point the model cannot evaluate, and why.
#[derive(Debug, Clone)]
pub struct Refused(pub String);

/// The objective, constraints and their gradients at one point.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// Objective (minimised).
    pub objective: f64,
    /// d objective / dx.
    pub gradient: Vec<f64>,
    /// Nonlinear constraints g_j(x), feasible when >= 0.
    pub constraints: Vec<f64>,
    /// Per constraint: dg_j/dx.
    pub jacobian: Vec<Vec<f64>>,
}

/// A linear constraint sum_i coefficients_i x_i >= lower.
#[derive(Debug, Clone, Serialize)]
pub struct Linear {
    /// One coefficient per variable.
    pub coefficients: Vec<f64>,
    /// The lower bound.
    pub lower: f64,
    /// What it keeps, in words.
    pub what: String,
}

/// What the optimiser needs of a model.
pub trait Model {
    /// Number of variables.
    fn dim(&self) -> usize;
    /// (lower, upper) per variable.
    fn bounds(&self) -> Vec<(f64, f64)>;
    /// Linear constraints (validity of the geometry).
    fn linear(&self) -> Vec<Linear>;
    /// Names of the nonlinear constraints (their number is the length).
    fn constraint_names(&self) -> Vec<String>;
    /// The objective, constraints and gradients at `x`, or why `x` cannot be evaluated.
    fn evaluate(&mut self, x: &[f64]) -> Result<Evaluation, Refused>;
}

/// One evaluation of the run.
#[derive(Debug, Clone, Serialize)]
pub struct Iterate {
    /// Evaluation number (from 1).
    pub k: usize,
    /// The point.
    pub x: Vec<f64>,
    /// Objective (None when refused).
    pub objective: Option<f64>,
    /// The most violated constraint value min_j g_j, linear ones included (None when refused).
    pub worst_constraint: Option<f64>,
    /// |grad f| (None when refused).
    pub gradient_norm: Option<f64>,
    /// Why the point was refused (None when evaluated).
    pub refused: Option<String>,
}

/// An active constraint at the optimum and its multiplier.
#[derive(Debug, Clone, Serialize)]
pub struct Active {
    /// The constraint (name of a nonlinear one, a linear one's words, or "bound on x_i").
    pub what: String,
    /// Its value at the optimum (about 0).
    pub value: f64,
    /// Multiplier: d(optimal objective) / d(constraint relaxed by one unit), >= 0.
    pub multiplier: f64,
}

/// Largest constraint violation (in the constraints' scaled units) of a point that counts as
/// feasible: the returned point's and a design round's end's (module docs).
pub const FEASIBILITY_TOL: f64 = 1e-6;

/// Points closer than this in every scaled variable are one point (evaluated once).
pub const SAME_POINT: f64 = 1e-9;

/// Settings of a run.
#[derive(Debug, Clone, Copy)]
pub struct Settings {
    /// Largest number of evaluations.
    pub max_evaluations: usize,
    /// Stop when the objective changes by less than this, relative (default 1e-8).
    pub ftol_rel: f64,
    /// Constraints with |g| below this are active (default 1e-6, in the constraint's unit).
    pub active_tol: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            max_evaluations: 100,
            ftol_rel: 1e-8,
            active_tol: 1e-6,
        }
    }
}

/// The outcome of a run.
#[derive(Debug, Clone, Serialize)]
pub struct Outcome {
    /// The point returned (module docs: SLSQP's, or the last one feasible to
    /// [`FEASIBILITY_TOL`]).
    pub x: Vec<f64>,
    /// Its objective.
    pub objective: f64,
    /// SLSQP's termination status.
    pub status: String,
    /// Whether SLSQP stopped on its tolerances (`FtolReached`, `XtolReached`), not on its
    /// budget or a failure.
    #[serde(skip)]
    pub converged: bool,
    /// Every evaluation, in order.
    pub history: Vec<Iterate>,
    /// The active constraints at `x` with their multipliers.
    pub active: Vec<Active>,
    /// The stationarity residual at `x`: |grad f - A lambda| / |grad f|, A the active
    /// constraints' gradients and lambda their least-squares multipliers (0 at a KKT point).
    pub kkt_residual: f64,
}

impl Outcome {
    /// Whether `x` is a KKT point to [`KKT_TOL`]: the objective's gradient is spanned by the
    /// active constraints' to that share, with multipliers of the right sign. A run that ends
    /// where it started without converging is at an optimum when its start is stationary
    /// (SLSQP's search direction is zero there, so its line search reports round-off).
    pub fn stationary(&self) -> bool {
        stationary(&self.active, self.kkt_residual)
    }
}

/// Whether active constraints `active` with the stationarity residual `residual` make a KKT
/// point to [`KKT_TOL`] ([`Outcome::stationary`]).
fn stationary(active: &[Active], residual: f64) -> bool {
    let scale = active
        .iter()
        .fold(0.0_f64, |m, a| m.max(a.multiplier.abs()));
    residual <= KKT_TOL && active.iter().all(|a| a.multiplier >= -KKT_TOL * scale)
}

/// The largest stationarity residual of a KKT point ([`Outcome::stationary`]).
pub const KKT_TOL: f64 = 1e-3;

/// Every evaluation of the run, shared by SLSQP's objective and constraint callbacks (it asks
/// for them one after another at the same point) and the read of the point it returns (one it
/// evaluated: without the whole list that point cost one evaluation beyond the budget whenever
/// it was not the last one tried).
struct Cache<'m> {
    model: &'m mut dyn Model,
    seen: Vec<(Vec<f64>, Result<Evaluation, Refused>)>,
    history: Vec<Iterate>,
    linear: Vec<Linear>,
}

impl Cache<'_> {
    fn at(&mut self, x: &[f64]) -> Result<Evaluation, Refused> {
        // newest first: SLSQP asks for the point it just evaluated (or one within SAME_POINT)
        if let Some((_, e)) = self.seen.iter().rev().find(|(sx, _)| same_point(sx, x)) {
            return e.clone();
        }
        let e = self.model.evaluate(x);
        let worst = e.as_ref().ok().map(|e| {
            let lin = self.linear.iter().map(|c| slack(c, x));
            e.constraints
                .iter()
                .copied()
                .chain(lin)
                .fold(f64::INFINITY, f64::min)
        });
        self.history.push(Iterate {
            k: self.history.len() + 1,
            x: x.to_vec(),
            objective: e.as_ref().ok().map(|e| e.objective),
            worst_constraint: worst,
            gradient_norm: e
                .as_ref()
                .ok()
                .map(|e| e.gradient.iter().map(|g| g * g).sum::<f64>().sqrt()),
            refused: e.as_ref().err().map(|r| r.0.clone()),
        });
        self.seen.push((x.to_vec(), e.clone()));
        e
    }
}

/// Whether `a` and `b` are one point: within [`SAME_POINT`] in every scaled variable. A
/// variable that is not a number in both counts as equal: after a step across an incompatible
/// linearisation SLSQP asks for NaN points until its budget ends, and those are one refused
/// point, not one per call.
fn same_point(a: &[f64], b: &[f64]) -> bool {
    a.iter()
        .zip(b)
        .all(|(p, q)| (p - q).abs() <= SAME_POINT || (p.is_nan() && q.is_nan()))
}

fn slack(c: &Linear, x: &[f64]) -> f64 {
    c.coefficients
        .iter()
        .zip(x)
        .map(|(a, b)| a * b)
        .sum::<f64>()
        - c.lower
}

/// Minimises `model` from `x0` (which must be valid and within the bounds).
pub fn minimize(
    model: &mut dyn Model,
    x0: &[f64],
    settings: &Settings,
) -> Result<Outcome, DesignError> {
    let n = model.dim();
    let bounds = model.bounds();
    let names = model.constraint_names();
    let linear = model.linear();
    let bad = |problem: String| DesignError::Argument {
        arg: "optimisation start".into(),
        problem,
    };
    check_start(x0, &bounds, n).map_err(bad)?;
    let cache = RefCell::new(Cache {
        model,
        seen: Vec::new(),
        history: Vec::new(),
        linear: linear.clone(),
    });
    if let Err(r) = cache.borrow_mut().at(x0) {
        return Err(bad(format!("the start point is refused: {}", r.0)));
    }
    let objective = objective_of(&cache);
    // SLSQP's constraints are c(x) <= 0: c = -g.
    let nonlinear = nonlinear_constraints(&cache, names.len());
    let lin = linear_constraints(&linear);
    let cons: Vec<&dyn slsqp::Func<()>> = nonlinear
        .iter()
        .chain(lin.iter())
        .map(|b| b.as_ref())
        .collect();
    let stop = slsqp::StopTols {
        ftol_rel: settings.ftol_rel,
        ..Default::default()
    };
    let result = slsqp::minimize(
        objective,
        x0,
        &bounds,
        &cons,
        (),
        settings.max_evaluations,
        Some(stop),
    );
    let (status, converged, x, f) = match result {
        Ok((s, x, f)) => (
            format!("{s:?}"),
            matches!(
                s,
                slsqp::SuccessStatus::FtolReached | slsqp::SuccessStatus::XtolReached
            ),
            x,
            f,
        ),
        Err((s, x, f)) => (format!("{s:?}"), false, x, f),
    };
    drop(cons);
    drop(nonlinear);
    drop(lin);
    let mut cache = cache.into_inner();
    let (x, f) = returned_point(&cache.history, x, f);
    let at_x = cache.at(&x).map_err(|r| DesignError::Stage {
        stage: "optimisation".into(),
        problem: format!("the returned point is refused: {}", r.0),
    })?;
    let (active, kkt_residual) =
        multipliers(&at_x, &x, &bounds, &names, &linear, settings.active_tol);
    Ok(Outcome {
        x,
        objective: f,
        status,
        converged,
        history: cache.history,
        active,
        kkt_residual,
    })
}

/// The point the run returns (module docs): SLSQP's `x` (objective `f`), or the last one of
/// `history` feasible to [`FEASIBILITY_TOL`] when that one is lower or `x` misses the tolerance.
/// SLSQP's `x` is returned as the history holds it: the cache may have served it from a point
/// within [`SAME_POINT`], whose values are the ones evaluated (and logged by the model).
fn returned_point(history: &[Iterate], x: Vec<f64>, f: f64) -> (Vec<f64>, f64) {
    let at_x = history.iter().rev().find(|it| same_point(&it.x, &x));
    match last_feasible(history) {
        Some(b) if b.objective.is_some_and(|fb| fb < f) || !at_x.is_some_and(Iterate::feasible) => {
            (b.x.clone(), b.objective.unwrap_or(f))
        }
        _ => (at_x.map_or(x, |it| it.x.clone()), f),
    }
}

/// The last evaluated point that meets every constraint to [`FEASIBILITY_TOL`] (the lowest objective
/// among them would prefer a point that spends the tolerance over the converged one).
fn last_feasible(history: &[Iterate]) -> Option<&Iterate> {
    history
        .iter()
        .rev()
        .filter(|it| it.feasible())
        .find(|it| it.objective.is_some_and(f64::is_finite))
}

impl Iterate {
    /// Whether it meets every constraint to [`FEASIBILITY_TOL`] (false when refused).
    fn feasible(&self) -> bool {
        self.worst_constraint.is_some_and(|w| w >= -FEASIBILITY_TOL)
    }
}

/// Why `x0` cannot start the minimisation of `n` variables within `bounds`, if it cannot.
fn check_start(x0: &[f64], bounds: &[(f64, f64)], n: usize) -> Result<(), String> {
    if x0.len() != n || bounds.len() != n {
        return Err(format!(
            "{} values and {} bounds for {n} variables",
            x0.len(),
            bounds.len()
        ));
    }
    if let Some(i) = (0..n).find(|&i| !(bounds[i].0..=bounds[i].1).contains(&x0[i])) {
        return Err(format!(
            "x_{i} = {} outside its bounds {:?}",
            x0[i], bounds[i]
        ));
    }
    Ok(())
}

/// SLSQP's objective: the model's through `cache` (a refused point costs infinity, gradient 0).
fn objective_of<'c, 'm: 'c>(
    cache: &'c RefCell<Cache<'m>>,
) -> impl Fn(&[f64], Option<&mut [f64]>, &mut ()) -> f64 + use<'c, 'm> {
    move |x: &[f64], grad: Option<&mut [f64]>, _: &mut ()| -> f64 {
        match cache.borrow_mut().at(x) {
            Ok(e) => {
                if let Some(g) = grad {
                    g.copy_from_slice(&e.gradient);
                }
                e.objective
            }
            Err(_) => {
                if let Some(g) = grad {
                    g.iter_mut().for_each(|v| *v = 0.0);
                }
                f64::INFINITY
            }
        }
    }
}

/// SLSQP's form (c(x) <= 0, c = -g) of the model's `count` nonlinear constraints, each
/// evaluated through `cache` (a refused point gives 0).
fn nonlinear_constraints<'c>(
    cache: &'c RefCell<Cache<'_>>,
    count: usize,
) -> Vec<Box<dyn slsqp::Func<()> + 'c>> {
    (0..count)
        .map(|j| {
            Box::new(
                move |x: &[f64], grad: Option<&mut [f64]>, _: &mut ()| -> f64 {
                    match cache.borrow_mut().at(x) {
                        Ok(e) => {
                            if let Some(g) = grad {
                                for (gi, d) in g.iter_mut().zip(&e.jacobian[j]) {
                                    *gi = -d;
                                }
                            }
                            -e.constraints[j]
                        }
                        Err(_) => 0.0,
                    }
                },
            ) as Box<dyn slsqp::Func<()> + 'c>
        })
        .collect()
}

/// SLSQP's form (c(x) <= 0) of the linear constraints.
fn linear_constraints(linear: &[Linear]) -> Vec<Box<dyn slsqp::Func<()> + '_>> {
    linear
        .iter()
        .map(|c| {
            Box::new(
                move |x: &[f64], grad: Option<&mut [f64]>, _: &mut ()| -> f64 {
                    if let Some(g) = grad {
                        for (gi, a) in g.iter_mut().zip(&c.coefficients) {
                            *gi = -a;
                        }
                    }
                    -slack(c, x)
                },
            ) as Box<dyn slsqp::Func<()> + '_>
        })
        .collect()
}

/// The active constraints at `x`, their least-squares multipliers (module docs) and the
/// relative residual of that fit ([`Outcome::kkt_residual`]).
fn multipliers(
    e: &Evaluation,
    x: &[f64],
    bounds: &[(f64, f64)],
    names: &[String],
    linear: &[Linear],
    tol: f64,
) -> (Vec<Active>, f64) {
    let n = x.len();
    let mut rows: Vec<(String, f64, Vec<f64>)> = Vec::new();
    for (j, g) in e.constraints.iter().enumerate() {
        if g.abs() <= tol {
            rows.push((names[j].clone(), *g, e.jacobian[j].clone()));
        }
    }
    for c in linear {
        let s = slack(c, x);
        if s.abs() <= tol {
            rows.push((c.what.clone(), s, c.coefficients.clone()));
        }
    }
    for i in 0..n {
        let unit = |s: f64| {
            (0..n)
                .map(|k| if k == i { s } else { 0.0 })
                .collect::<Vec<f64>>()
        };
        let span = (bounds[i].1 - bounds[i].0).abs().max(1.0);
        if (x[i] - bounds[i].0).abs() <= tol * span {
            rows.push((
                format!("lower bound on x_{i}"),
                x[i] - bounds[i].0,
                unit(1.0),
            ));
        } else if (bounds[i].1 - x[i]).abs() <= tol * span {
            rows.push((
                format!("upper bound on x_{i}"),
                bounds[i].1 - x[i],
                unit(-1.0),
            ));
        }
    }
    let g = nalgebra::DVector::from_column_slice(&e.gradient);
    let g_norm = g.norm().max(f64::MIN_POSITIVE);
    if rows.is_empty() {
        return (Vec::new(), g.norm() / g_norm);
    }
    let a = nalgebra::DMatrix::from_fn(n, rows.len(), |i, j| rows[j].2[i]);
    let lambda = a
        .clone()
        .svd(true, true)
        .solve(&g, 1e-12)
        .unwrap_or_else(|_| nalgebra::DVector::zeros(rows.len()));
    let residual = (&g - &a * &lambda).norm() / g_norm;
    let active = rows
        .into_iter()
        .zip(lambda.iter())
        .map(|((what, value, _), &m)| Active {
            what,
            value,
            multiplier: m,
        })
        .collect();
    (active, residual)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A stand-in model with a known constrained optimum: minimise the "height" x0 + x1 under
    /// a "force" x0 x1 >= 1 and a linear constraint x0 >= 1.5; the optimum is (1.5, 2/3), with
    /// multipliers 2/3 on the force and 5/9 on the linear constraint. It refuses the
    /// evaluations numbered in `refuse` (as an invalid geometry would).
    struct StandIn {
        calls: usize,
        refuse: Vec<usize>,
    }

    impl Model for StandIn {
        fn dim(&self) -> usize {
            2
        }
        fn bounds(&self) -> Vec<(f64, f64)> {
            vec![(0.1, 10.0), (0.1, 10.0)]
        }
        fn linear(&self) -> Vec<Linear> {
            vec![Linear {
                coefficients: vec![1.0, 0.0],
                lower: 1.5,
                what: "x0 >= 1.5".into(),
            }]
        }
        fn constraint_names(&self) -> Vec<String> {
            vec!["force x0 x1 >= 1".into()]
        }
        fn evaluate(&mut self, x: &[f64]) -> Result<Evaluation, Refused> {
            self.calls += 1;
            if self.refuse.contains(&self.calls) {
                return Err(Refused(format!("evaluation {} refused", self.calls)));
            }
            Ok(Evaluation {
                objective: x[0] + x[1],
                gradient: vec![1.0, 1.0],
                constraints: vec![x[0] * x[1] - 1.0],
                jacobian: vec![vec![x[1], x[0]]],
            })
        }
    }

    #[test]
    fn slsqp_finds_the_known_constrained_optimum_and_its_multipliers() {
        let mut m = StandIn {
            calls: 0,
            refuse: Vec::new(),
        };
        let out = minimize(&mut m, &[4.0, 3.0], &Settings::default()).unwrap();
        eprintln!(
            "{:?} {} {}: {:?}",
            out.x, out.objective, out.status, out.active
        );
        assert!(
            (out.x[0] - 1.5).abs() < 1e-6 && (out.x[1] - 2.0 / 3.0).abs() < 1e-6,
            "{:?}",
            out.x
        );
        assert!((out.objective - (1.5 + 2.0 / 3.0)).abs() < 1e-8);
        let mult = |w: &str| {
            out.active
                .iter()
                .find(|a| a.what.contains(w))
                .unwrap()
                .multiplier
        };
        assert!((mult("force") - 2.0 / 3.0).abs() < 1e-5);
        assert!((mult("x0 >= 1.5") - 5.0 / 9.0).abs() < 1e-5);
        assert!(out.history.len() < 40, "{} evaluations", out.history.len());
    }

    #[test]
    fn refused_trial_points_are_cut_back_and_the_run_goes_on() {
        let mut m = StandIn {
            calls: 0,
            refuse: vec![2, 3],
        };
        let out = minimize(&mut m, &[4.0, 3.0], &Settings::default()).unwrap();
        let refused = out.history.iter().filter(|h| h.refused.is_some()).count();
        assert_eq!(refused, 2, "{:?}", out.history);
        assert!(
            (out.x[0] - 1.5).abs() < 1e-6 && (out.x[1] - 2.0 / 3.0).abs() < 1e-6,
            "{:?}",
            out.x
        );
    }

    #[test]
    fn a_run_never_evaluates_more_points_than_its_budget() {
        for budget in 2..12 {
            let mut m = StandIn {
                calls: 0,
                refuse: Vec::new(),
            };
            let settings = Settings {
                max_evaluations: budget,
                ..Settings::default()
            };
            let out = minimize(&mut m, &[4.0, 3.0], &settings).unwrap();
            assert!(
                m.calls <= budget && out.history.len() == m.calls,
                "budget {budget}: {} model calls, {} logged ({})",
                m.calls,
                out.history.len(),
                out.status
            );
        }
    }

    /// The stand-in's problem with its force constraint reported 1e-11 short of 0 within 1e-6
    /// of its boundary (the round-off with which a converged run meets an active constraint:
    /// no point that close counts as exactly feasible).
    struct RoundOff(StandIn);

    impl Model for RoundOff {
        fn dim(&self) -> usize {
            self.0.dim()
        }
        fn bounds(&self) -> Vec<(f64, f64)> {
            self.0.bounds()
        }
        fn linear(&self) -> Vec<Linear> {
            self.0.linear()
        }
        fn constraint_names(&self) -> Vec<String> {
            self.0.constraint_names()
        }
        fn evaluate(&mut self, x: &[f64]) -> Result<Evaluation, Refused> {
            let mut e = self.0.evaluate(x)?;
            if e.constraints[0].abs() < 1e-6 {
                e.constraints[0] = e.constraints[0].min(0.0) - 1e-11;
            }
            Ok(e)
        }
    }

    #[test]
    fn a_run_that_meets_its_active_constraint_to_round_off_returns_its_optimum_not_its_start() {
        let mut m = RoundOff(StandIn {
            calls: 0,
            refuse: Vec::new(),
        });
        let out = minimize(&mut m, &[4.0, 3.0], &Settings::default()).unwrap();
        // every point near the optimum misses the force constraint by 1e-11: without the
        // tolerance the run would return an earlier, worse point
        let best = 1.5 + 2.0 / 3.0;
        assert!(
            (out.objective - best).abs() < 1e-6,
            "objective {} at {:?}, optimum {best}",
            out.objective,
            out.x
        );
        let at = out.history.iter().rev().find(|it| it.x == out.x).unwrap();
        let w = at.worst_constraint.unwrap();
        assert!((-FEASIBILITY_TOL..0.0).contains(&w), "worst constraint {w}");
    }

    #[test]
    fn points_within_the_same_point_tolerance_are_evaluated_once() {
        let mut m = StandIn {
            calls: 0,
            refuse: Vec::new(),
        };
        let mut cache = Cache {
            model: &mut m,
            seen: Vec::new(),
            history: Vec::new(),
            linear: Vec::new(),
        };
        let a = cache.at(&[1.0, 2.0]).unwrap();
        let b = cache
            .at(&[1.0 + 0.5 * SAME_POINT, 2.0 - 0.5 * SAME_POINT])
            .unwrap();
        assert_eq!(a.objective, b.objective);
        cache.at(&[1.0 + 2.0 * SAME_POINT, 2.0]).unwrap();
        assert_eq!(cache.history.len(), 2);
        // SLSQP's NaN requests after an incompatible step: one point, however often asked
        let _ = cache.at(&[f64::NAN, f64::NAN]);
        let _ = cache.at(&[f64::NAN, f64::NAN]);
        assert_eq!(cache.history.len(), 3);
        drop(cache);
        assert_eq!(m.calls, 3);
    }

    #[test]
    fn the_stationarity_test_tells_the_kkt_point_from_feasible_points_that_are_not() {
        let m = StandIn {
            calls: 0,
            refuse: Vec::new(),
        };
        let (bounds, names, linear) = (m.bounds(), m.constraint_names(), m.linear());
        let kkt = |x: &[f64], sign: f64| {
            let mut e = StandIn {
                calls: 0,
                refuse: Vec::new(),
            }
            .evaluate(x)
            .unwrap();
            e.gradient.iter_mut().for_each(|g| *g *= sign);
            let (active, residual) = multipliers(&e, x, &bounds, &names, &linear, 1e-6);
            (stationary(&active, residual), residual)
        };
        // the optimum (1.5, 2/3): both constraints active, multipliers 2/3 and 5/9
        let (ok, r) = kkt(&[1.5, 2.0 / 3.0], 1.0);
        assert!(ok && r < 1e-12, "residual {r}");
        // (1.5, 2): only x0 >= 1.5 active; the gradient (1, 1) is not spanned by (1, 0)
        let (ok, r) = kkt(&[1.5, 2.0], 1.0);
        assert!(!ok && (r - 0.5_f64.sqrt()).abs() < 1e-12, "residual {r}");
        // the optimum of the opposite objective: spanned, but the multipliers are negative
        let (ok, r) = kkt(&[1.5, 2.0 / 3.0], -1.0);
        assert!(!ok && r < 1e-12, "residual {r}");
    }

    #[test]
    fn a_refused_start_point_is_a_typed_error() {
        let mut m = StandIn {
            calls: 0,
            refuse: vec![1],
        };
        let e = minimize(&mut m, &[4.0, 3.0], &Settings::default()).unwrap_err();
        assert!(e.to_string().contains("start point is refused"), "{e}");
    }
}
