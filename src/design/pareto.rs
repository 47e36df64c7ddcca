//! Pareto fronts of two quantities (`stiffact optimize --pareto A:DIR,B:DIR --points N`) by
//! epsilon-constraint runs of the optimiser, each warm-started from the last feasible point
//! before it.
//!
//! # Method
//! With A and B each minimised or maximised (`DIR` is `min` or `max`), and the run's
//! constraints C (the `--require` flags, or the file's requirements) in force throughout:
//! - point 0, the anchor of A: A optimised under C, from the file's values;
//! - point N-1, the anchor of B: B optimised under C, from the file's values;
//! - points k = 1..N-2: A optimised under C and "B no worse than eps_k" (B <= eps_k when B is
//!   minimised, B >= eps_k when maximised), with the levels spread evenly between the anchors'
//!   B values,
//!
//!   ```text
//!   eps_k = B(x_A) + k / (N - 1) . (B(x_B) - B(x_A)),      k = 1 .. N-2,
//!   ```
//!   each run starting from the last feasible point before it (point k-1 in one run; the
//!   anchor of A for the first level).
//!
//! Along k, B gets better and A worse: a front point that is not (a better point in both, found
//! by another level) is marked dominated ([`mark_dominated`]): the optimiser stopped in a local
//! optimum or on its budget there.
//!
//! # Status of a point
//! `feasible` (every constraint of its run met at its end), `infeasible` (the run ended with a
//! constraint violated: the level is out of reach from the warm start within the run's budget,
//! or not at all) or `failed` (the run stopped with an error, its message kept). Neither ends the
//! front; the next level starts from the last feasible point. The anchors are the exception: the
//! levels are defined by them, so an anchor that fails or ends infeasible ends the command.
//!
//! # Shards
//! `--shard I/S` runs the points k with k mod S = I - 1 (as `stiffact study` shards its points,
//! [`super::shard`]). Every shard runs both anchors (the levels need them) and records their
//! values; `stiffact merge` checks that the shards are of one front (same file, request and
//! levels, each shard once, every point once: [`super::pareto_record`]) and writes the whole
//! front. A level's warm start
//! is the last feasible point before it in its own shard, so a merged front's points can differ
//! from one run's within the optimiser's tolerance (each row names the point it started from).

use serde::{Deserialize, Serialize};

use super::chain::Quantity;
use super::design_model::{moved_input, Constraint, OnRecord, Variable};
use super::input::DesignInput;
use super::optimum::{self, ActiveConstraint, Request};
use super::requirements::Bound;
use super::shard::Shard;
use super::DesignError;

/// Most points of a front (each is one optimisation): [`crate::limits::flags::PARETO_POINTS`].
pub const MAX_POINTS: usize = crate::limits::flags::PARETO_POINTS.max_count();

/// A quantity and the direction it is optimised in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(into = "GoalFile", try_from = "GoalFile")]
pub struct Goal {
    /// The quantity.
    pub quantity: Quantity,
    /// Maximised (else minimised).
    pub maximize: bool,
}

/// A [`Goal`] as written: the quantity's report.json key, `min` or `max`, the unit.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct GoalFile {
    quantity: String,
    direction: String,
    #[serde(default)]
    unit: String,
}

impl From<Goal> for GoalFile {
    fn from(g: Goal) -> GoalFile {
        GoalFile {
            quantity: g.quantity.key().into(),
            direction: g.direction().into(),
            unit: g.quantity.unit().into(),
        }
    }
}

impl TryFrom<GoalFile> for Goal {
    type Error = String;
    fn try_from(f: GoalFile) -> Result<Goal, String> {
        Goal::parse(&format!("{}:{}", f.quantity, f.direction))
    }
}

impl Goal {
    /// `min` or `max`.
    pub fn direction(self) -> &'static str {
        if self.maximize {
            "max"
        } else {
            "min"
        }
    }

    /// `KEY:min` or `KEY:max`.
    pub fn parse(spec: &str) -> Result<Goal, String> {
        let (key, dir) = spec
            .split_once(':')
            .ok_or_else(|| format!("{spec:?}: give QUANTITY:min or QUANTITY:max"))?;
        let quantity = Quantity::parse(key)
            .ok_or_else(|| format!("{key:?} is not a quantity; one of {}", Quantity::keys()))?;
        let maximize = match dir.trim() {
            "min" => false,
            "max" => true,
            d => return Err(format!("{spec:?}: direction {d:?} is not min or max")),
        };
        Ok(Goal { quantity, maximize })
    }

    /// True when `x` is better than `y` by more than `tol`.
    pub fn better(self, x: f64, y: f64, tol: f64) -> bool {
        if self.maximize {
            x > y + tol
        } else {
            x < y - tol
        }
    }

    /// "B no worse than `level`" as a constraint.
    pub fn no_worse_than(self, level: f64, source: String) -> Constraint {
        Constraint {
            quantity: self.quantity,
            bound: if self.maximize {
                Bound::AtLeast
            } else {
                Bound::AtMost
            },
            limit: level,
            source,
        }
    }

    /// "actuator_height_mm (min)".
    pub fn name(self) -> String {
        format!("{} ({})", self.quantity.key(), self.direction())
    }
}

/// The two goals of `--pareto A:DIR,B:DIR`; refused (naming `--pareto`) when a part is not
/// `QUANTITY:min|max` or A and B are the same quantity.
pub fn parse_pareto(spec: &str) -> Result<(Goal, Goal), crate::Error> {
    let bad = |problem: String| -> crate::Error {
        DesignError::Argument {
            arg: format!("--pareto {spec}"),
            problem,
        }
        .into()
    };
    let parts: Vec<&str> = spec.split(',').map(str::trim).collect();
    let [a, b] = parts.as_slice() else {
        return Err(bad(format!(
            "{} parts; give two, A:DIR,B:DIR, e.g. \
             stroke_reduction_pct:max,current_120hz_ratio:min",
            parts.len()
        )));
    };
    let (a, b) = (Goal::parse(a).map_err(bad)?, Goal::parse(b).map_err(bad)?);
    if a.quantity == b.quantity {
        return Err(bad(format!(
            "A and B are both {}: a front needs two quantities",
            a.quantity.key()
        )));
    }
    Ok((a, b))
}

/// Checks `--points N` against [`crate::limits::flags::PARETO_POINTS`] (2 to [`MAX_POINTS`]).
pub fn check_points(n: usize) -> Result<usize, crate::Error> {
    Ok(crate::limits::Source::FLAGS.count(&crate::limits::flags::PARETO_POINTS, "--points", n)?)
}

/// `shard` of an `n`-point front: at most `n` shards ([`Shard::within`]), since a shard whose
/// index is above `n` has no point of its own and would spend its time on the two anchors only.
pub fn check_shard(shard: Shard, n: usize) -> Result<Shard, crate::Error> {
    shard.within(
        n,
        &format!("a front of {n} points (--points)"),
        "run the two anchors and no point of their own",
    )
}

/// One optimisation of the front: what to optimise and under which level.
#[derive(Debug, Clone, Copy)]
pub struct Task {
    /// The point's index, 0 to N-1.
    pub k: usize,
    /// What is optimised (A, or B for the anchor of B).
    pub objective: Goal,
    /// A and B.
    pub a: Goal,
    /// B.
    pub b: Goal,
    /// The level B must be no worse than (None: an anchor).
    pub level: Option<f64>,
}

/// The end of one optimisation.
#[derive(Debug, Clone)]
pub struct Run<D> {
    /// The variables at its end.
    pub x: Vec<f64>,
    /// A there (None: not computed).
    pub a: Option<f64>,
    /// B there.
    pub b: Option<f64>,
    /// Every constraint of the run met there.
    pub feasible: bool,
    /// Model evaluations of the run.
    pub evaluations: usize,
    /// How it ended, in words (the optimiser's status, the worst constraint).
    pub message: String,
    /// What else the model reports of the point.
    pub detail: D,
}

/// What the front needs of a model: one optimisation per call.
pub trait FrontRuns {
    /// Per point: what else is recorded (the design's quantities, constraints, multipliers).
    type Detail: Clone + Serialize;
    /// Optimises `task.objective` under the model's constraints and, with `task.level`, B no
    /// worse than it, from `start` (the variables' values). An error fails the point.
    fn optimise(&mut self, task: &Task, start: &[f64]) -> Result<Run<Self::Detail>, crate::Error>;
}

/// How a point's run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Every constraint met.
    Feasible,
    /// A constraint violated at the run's end.
    Infeasible,
    /// The run stopped with an error.
    Failed,
}

impl Status {
    /// As written in pareto.csv.
    pub fn word(self) -> &'static str {
        match self {
            Status::Feasible => "feasible",
            Status::Infeasible => "infeasible",
            Status::Failed => "failed",
        }
    }
}

/// One point of the front.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FrontPoint<D> {
    /// Index, 0 (anchor of A) to N-1 (anchor of B).
    pub k: usize,
    /// `anchor_a`, `epsilon` or `anchor_b`.
    pub role: String,
    /// The level of B (None for an anchor).
    pub level: Option<f64>,
    /// The point the run started from (None: the file's values).
    pub start_from: Option<usize>,
    /// How its run ended.
    pub status: Status,
    /// The variables at its end (None when failed).
    pub x: Option<Vec<f64>>,
    /// A there.
    pub a: Option<f64>,
    /// B there.
    pub b: Option<f64>,
    /// Model evaluations of its run.
    pub evaluations: usize,
    /// How the run ended, or its error.
    pub message: String,
    /// A better point in both A and B on the front (only for feasible points).
    pub dominated_by: Option<usize>,
    /// What else the model reports (None when failed).
    pub detail: Option<D>,
}

/// The anchors' values: they define the levels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Anchors {
    /// A and B at the anchor of A.
    pub at_a: [f64; 2],
    /// A and B at the anchor of B.
    pub at_b: [f64; 2],
}

/// A front (or one shard of it).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Front<D> {
    /// A.
    pub a: Goal,
    /// B.
    pub b: Goal,
    /// Points of the whole front (N).
    pub n: usize,
    /// The anchors' A and B.
    pub anchors: Anchors,
    /// eps_k for k = 1..N-2.
    pub levels: Vec<f64>,
    /// The points this run computed (a shard's share), in k order.
    pub points: Vec<FrontPoint<D>>,
}

/// The levels eps_k, k = 1..N-2, spread evenly from B at the anchor of A to B at the anchor of
/// B (module docs).
pub fn levels(b_at_a: f64, b_at_b: f64, n: usize) -> Vec<f64> {
    let steps = n.saturating_sub(1).max(1) as f64;
    (1..n.saturating_sub(1))
        .map(|k| b_at_a + (k as f64 / steps) * (b_at_b - b_at_a))
        .collect()
}

fn point_of<D>(task: &Task, start_from: Option<usize>, r: Result<Run<D>, String>) -> FrontPoint<D> {
    let n_role = match (task.k, task.level) {
        (0, None) => "anchor_a",
        (_, None) => "anchor_b",
        _ => "epsilon",
    };
    let base = FrontPoint {
        k: task.k,
        role: n_role.into(),
        level: task.level,
        start_from,
        status: Status::Failed,
        x: None,
        a: None,
        b: None,
        evaluations: 0,
        message: String::new(),
        dominated_by: None,
        detail: None,
    };
    match r {
        Err(message) => FrontPoint { message, ..base },
        Ok(run) => {
            let computed = run.a.is_some_and(f64::is_finite) && run.b.is_some_and(f64::is_finite);
            let (status, message) = match (computed, run.feasible) {
                (false, _) => (
                    Status::Failed,
                    format!("A or B not computed at the run's end; {}", run.message),
                ),
                (true, true) => (Status::Feasible, run.message),
                (true, false) => (Status::Infeasible, run.message),
            };
            FrontPoint {
                status,
                x: Some(run.x),
                a: run.a,
                b: run.b,
                evaluations: run.evaluations,
                message,
                detail: Some(run.detail),
                ..base
            }
        }
    }
}

/// An anchor's A and B, or why it cannot define the levels (an error of the command).
fn anchor_values<D>(p: &FrontPoint<D>, name: &str) -> Result<[f64; 2], crate::Error> {
    match (p.status, p.a, p.b) {
        (Status::Feasible, Some(a), Some(b)) => Ok([a, b]),
        _ => Err(DesignError::Stage {
            stage: "pareto".into(),
            problem: format!(
                "the anchor of {name} (point {}) is {}: the levels between the anchors are \
                 undefined ({})",
                p.k,
                p.status.word(),
                p.message
            ),
        }
        .into()),
    }
}

/// Computes the front of `a` against `b` with `n` points (module docs), or the share of
/// `shard`; `x0` is the file's values of the variables. `on_point` is told of each point as it
/// starts (its task). Errors: an anchor failed or infeasible.
pub fn front<R: FrontRuns>(
    runs: &mut R,
    (a, b): (Goal, Goal),
    n: usize,
    x0: &[f64],
    shard: Shard,
    on_point: &dyn Fn(&Task),
) -> Result<Front<R::Detail>, crate::Error> {
    let n = check_points(n)?;
    let task = |k: usize, objective: Goal, level: Option<f64>| Task {
        k,
        objective,
        a,
        b,
        level,
    };
    let mut run = |t: Task, start: &[f64], from: Option<usize>| {
        on_point(&t);
        let r = runs.optimise(&t, start).map_err(|e| e.to_string());
        point_of(&t, from, r)
    };
    let anchor_a = run(task(0, a, None), x0, None);
    let at_a = anchor_values(&anchor_a, "A")?;
    let anchor_b = run(task(n - 1, b, None), x0, None);
    let at_b = anchor_values(&anchor_b, "B")?;
    let levels = levels(at_a[1], at_b[1], n);
    let mut points = Vec::new();
    if shard.takes(0) {
        points.push(anchor_a.clone());
    }
    let mut warm = (anchor_a.x.clone().unwrap_or_else(|| x0.to_vec()), 0);
    for (i, &eps) in levels.iter().enumerate() {
        let k = i + 1;
        if !shard.takes(k) {
            continue;
        }
        let p = run(task(k, a, Some(eps)), &warm.0.clone(), Some(warm.1));
        if let (Status::Feasible, Some(x)) = (p.status, &p.x) {
            warm = (x.clone(), k);
        }
        points.push(p);
    }
    if shard.takes(n - 1) && n > 1 {
        points.push(anchor_b);
    }
    mark_dominated(&mut points, a, b);
    Ok(Front {
        a,
        b,
        n,
        anchors: Anchors { at_a, at_b },
        levels,
        points,
    })
}

/// Marks each feasible point that another feasible point beats in both A and B (at least as
/// good in both, better in one by more than 1e-9 of the front's span in it).
pub fn mark_dominated<D>(points: &mut [FrontPoint<D>], a: Goal, b: Goal) {
    let ok: Vec<(usize, f64, f64)> = points
        .iter()
        .filter(|p| p.status == Status::Feasible)
        .filter_map(|p| Some((p.k, p.a?, p.b?)))
        .collect();
    let span = |f: fn(&(usize, f64, f64)) -> f64| {
        let v: Vec<f64> = ok.iter().map(f).collect();
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        1e-9 * (hi - lo).abs().max(hi.abs().max(lo.abs()) * 1e-6)
    };
    let (ta, tb) = (span(|p| p.1), span(|p| p.2));
    for p in points.iter_mut() {
        p.dominated_by = None;
        let (Status::Feasible, Some(pa), Some(pb)) = (p.status, p.a, p.b) else {
            continue;
        };
        p.dominated_by = ok
            .iter()
            .find(|&&(k, qa, qb)| {
                k != p.k
                    && !a.better(pa, qa, ta)
                    && !b.better(pb, qb, tb)
                    && (a.better(qa, pa, ta) || b.better(qb, pb, tb))
            })
            .map(|q| q.0);
    }
}

/// The design's quantities at a front point, on its run's last mesh.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PointDetail {
    /// Every quantity, [`super::chain::QUANTITIES`] order (the operating time by its
    /// transient; None: not computed).
    pub quantities: Vec<Option<f64>>,
    /// Each constraint's value g (>= 0 met), in its quantity's unit, the request's order (the
    /// level of B last for an epsilon point; None: its quantity not computed).
    pub constraints: Vec<Option<f64>>,
    /// The active constraints at the end with their multipliers.
    pub active: Vec<ActiveConstraint>,
    /// Rounds (meshes) of the run.
    pub rounds: usize,
    /// Transient runs of the run.
    pub transient_runs: usize,
    /// Wall time of the run, s.
    pub elapsed_s: f64,
}

/// The design as the front's model: each point one `stiffact optimize` run
/// ([`optimum::run`]) with the request's constraints and, for a level, B's.
pub struct DesignRuns<'a> {
    /// The file.
    pub input: &'a DesignInput,
    /// The request (its objective replaced per point).
    pub request: Request,
    /// Told of every evaluation.
    pub on_record: OnRecord<'a>,
}

impl DesignRuns<'_> {
    /// The input at variable values `x` (the variables' paths with those tied to them, as the
    /// first run resolved them).
    fn at(&self, x: &[f64]) -> Result<DesignInput, crate::Error> {
        moved_input(self.input, &self.request.vars, x)
    }
}

impl FrontRuns for DesignRuns<'_> {
    type Detail = PointDetail;

    fn optimise(&mut self, task: &Task, start: &[f64]) -> Result<Run<PointDetail>, crate::Error> {
        let mut req = self.request.clone();
        req.objective = task.objective.quantity;
        req.maximize = task.objective.maximize;
        if let Some(level) = task.level {
            req.constraints.push(
                task.b
                    .no_worse_than(level, format!("the level of point {} of the front", task.k)),
            );
        }
        let from = self.at(start)?;
        let opt = optimum::run(&from, &req, self.on_record)?;
        // later runs move the tied values too (the first run resolved the ties)
        self.request.vars = opt
            .request
            .vars
            .iter()
            .zip(&self.request.vars)
            .map(|(resolved, given)| Variable {
                start: given.start,
                ..resolved.clone()
            })
            .collect();
        let mut q = opt.fixed_mesh.clone();
        let op = Quantity::OperatingTime;
        if (task.a.quantity == op || task.b.quantity == op) && q[op.index()].is_none() {
            q[op.index()] = operating_time(&self.at(&opt.values)?)?;
        }
        let feasible = opt.constraints_fixed_mesh.iter().all(|g| *g >= 0.0);
        let share = |c: &Constraint, g: f64| g / if c.limit != 0.0 { c.limit.abs() } else { 1.0 };
        let worst = req
            .constraints
            .iter()
            .zip(&opt.constraints_fixed_mesh)
            .min_by(|x, y| share(x.0, *x.1).total_cmp(&share(y.0, *y.1)))
            .map(|(c, g)| format!("; least met: {} (g = {g:.4e})", c.name()))
            .unwrap_or_default();
        let status = opt.rounds.last().map_or("no round", |r| r.status.as_str());
        Ok(Run {
            x: opt.values.clone(),
            a: q[task.a.quantity.index()],
            b: q[task.b.quantity.index()],
            feasible,
            evaluations: opt.evaluations,
            message: format!("{} rounds, last ended {status}{worst}", opt.rounds.len()),
            detail: PointDetail {
                quantities: q,
                constraints: opt
                    .constraints_fixed_mesh
                    .iter()
                    .map(|g| g.is_finite().then_some(*g))
                    .collect(),
                active: opt.active().to_vec(),
                rounds: opt.rounds.len(),
                transient_runs: opt.transient_runs,
                elapsed_s: opt.elapsed_s,
            },
        })
    }
}

/// The operating time by the transient at `input` (None: no contact).
fn operating_time(input: &DesignInput) -> Result<Option<f64>, crate::Error> {
    let limit = input.requirements.limits.operating_time_max_s;
    super::chain::operating_time(input, None, limit)
}

#[cfg(test)]
mod tests {
    use super::super::optimize::{self, Evaluation, Linear, Model, Refused, Settings};
    use super::super::pareto_record::{merge, FrontRecord, FrontRequest};
    use super::super::shard::StudyHeader;
    use super::*;

    /// The stand-in's two quantities: f1 = x^2 + y^2 (named `actuator_height_mm`), f2 =
    /// (x - 1)^2 + y^2 (named `actuator_outer_diameter_mm`), and -f2 (named
    /// `stroke_reduction_pct`, to be maximised). Minimising f1 and f2 together, the front is
    /// y = 0, x in [0, 1]: sqrt(f1) + sqrt(f2) = 1.
    fn value(q: Quantity, x: &[f64]) -> (f64, [f64; 2]) {
        let (f1, g1) = (x[0] * x[0] + x[1] * x[1], [2.0 * x[0], 2.0 * x[1]]);
        let (f2, g2) = (
            (x[0] - 1.0).powi(2) + x[1] * x[1],
            [2.0 * (x[0] - 1.0), 2.0 * x[1]],
        );
        match q {
            Quantity::Height => (f1, g1),
            Quantity::OuterDiameter => (f2, g2),
            Quantity::StrokeReduction => (-f2, [-g2[0], -g2[1]]),
            _ => unreachable!("the stand-in has three quantities"),
        }
    }

    /// One run's model: the objective of the task, and B no worse than its level.
    struct Bowl {
        task: Task,
    }

    impl Model for Bowl {
        fn dim(&self) -> usize {
            2
        }
        fn bounds(&self) -> Vec<(f64, f64)> {
            vec![(-2.0, 2.0), (-2.0, 2.0)]
        }
        fn linear(&self) -> Vec<Linear> {
            Vec::new()
        }
        fn constraint_names(&self) -> Vec<String> {
            self.task
                .level
                .map(|l| vec![format!("B no worse than {l}")])
                .unwrap_or_default()
        }
        fn evaluate(&mut self, x: &[f64]) -> Result<Evaluation, Refused> {
            let s = if self.task.objective.maximize {
                -1.0
            } else {
                1.0
            };
            let (f, g) = value(self.task.objective.quantity, x);
            let (constraints, jacobian) = match self.task.level {
                None => (Vec::new(), Vec::new()),
                Some(l) => {
                    let (b, gb) = value(self.task.b.quantity, x);
                    let t = if self.task.b.maximize { 1.0 } else { -1.0 };
                    (vec![t * (b - l)], vec![vec![t * gb[0], t * gb[1]]])
                }
            };
            Ok(Evaluation {
                objective: s * f,
                gradient: vec![s * g[0], s * g[1]],
                constraints,
                jacobian,
            })
        }
    }

    /// Feasible: B within this of its level on the right side (the optimiser's accuracy).
    const FEASIBLE_TOL: f64 = 1e-6;

    /// The stand-in's runs through the optimiser core; point `fail_at` errors and point
    /// `starve.0` gets `starve.1` evaluations.
    #[derive(Default)]
    struct Bowls {
        fail_at: Option<usize>,
        starve: Option<(usize, usize)>,
        /// Start every run from here instead of the warm start.
        cold: Option<[f64; 2]>,
    }

    impl FrontRuns for Bowls {
        /// The multiplier of the level's constraint (None: an anchor).
        type Detail = Option<f64>;
        fn optimise(
            &mut self,
            task: &Task,
            start: &[f64],
        ) -> Result<Run<Option<f64>>, crate::Error> {
            if self.fail_at == Some(task.k) {
                return Err(DesignError::Stage {
                    stage: "stand-in".into(),
                    problem: format!("point {} fails", task.k),
                }
                .into());
            }
            let mut settings = Settings::default();
            if let Some((k, n)) = self.starve.filter(|s| s.0 == task.k) {
                let _ = k;
                settings.max_evaluations = n;
            }
            let start = self.cold.as_ref().map_or(start, |c| c.as_slice());
            let out = optimize::minimize(&mut Bowl { task: *task }, start, &settings)?;
            let (a, b) = (
                value(task.a.quantity, &out.x).0,
                value(task.b.quantity, &out.x).0,
            );
            let feasible = task
                .level
                .is_none_or(|l| !task.b.better(l, b, FEASIBLE_TOL));
            Ok(Run {
                x: out.x,
                a: Some(a),
                b: Some(b),
                feasible,
                evaluations: out.history.len(),
                message: out.status,
                detail: out
                    .active
                    .iter()
                    .find(|a| a.what.starts_with("B no worse"))
                    .map(|a| a.multiplier),
            })
        }
    }

    fn goals(b: &str) -> (Goal, Goal) {
        parse_pareto(&format!("actuator_height_mm:min,{b}")).unwrap()
    }

    /// Checks that the feasible points of `f` lie on the closed-form front y = 0,
    /// sqrt(f1) + sqrt(f2) = 1 within `tol`, and returns the worst distance.
    fn on_front(f: &Front<Option<f64>>, tol: f64) -> f64 {
        let mut worst: f64 = 0.0;
        for p in f.points.iter().filter(|p| p.status == Status::Feasible) {
            let x = p.x.as_ref().unwrap();
            let (f1, f2) = (
                value(Quantity::Height, x).0,
                value(Quantity::OuterDiameter, x).0,
            );
            let d = (x[1].abs()).max((f1.sqrt() + f2.sqrt() - 1.0).abs());
            assert!(d < tol, "point {}: {x:?} is {d:.2e} off the front", p.k);
            worst = worst.max(d);
        }
        worst
    }

    #[test]
    fn the_epsilon_front_of_two_bowls_lies_on_the_closed_form_front_and_is_monotone() {
        let ab = goals("actuator_outer_diameter_mm:min");
        let f = front(
            &mut Bowls::default(),
            ab,
            6,
            &[0.3, 0.8],
            Shard::WHOLE,
            &|_| {},
        )
        .unwrap();
        assert_eq!(f.points.len(), 6);
        assert!(f.points.iter().all(|p| p.status == Status::Feasible));
        // the anchors are the two bowls' minima: (0, 0) with f2 = 1, (1, 0) with f1 = 1
        assert!((f.anchors.at_a[1] - 1.0).abs() < 1e-6 && f.anchors.at_a[0].abs() < 1e-6);
        assert!((f.anchors.at_b[0] - 1.0).abs() < 1e-6 && f.anchors.at_b[1].abs() < 1e-6);
        let worst = on_front(&f, 1e-5);
        eprintln!("worst distance from the closed-form front: {worst:.2e}");
        for p in &f.points {
            eprintln!(
                "k {} level {:?} A {:.8} B {:.8} from {:?} ({} evaluations)",
                p.k,
                p.level,
                p.a.unwrap(),
                p.b.unwrap(),
                p.start_from,
                p.evaluations
            );
        }
        for w in f.points.windows(2) {
            let (p, q) = (&w[0], &w[1]);
            assert!(q.a.unwrap() > p.a.unwrap(), "A worsens along the front");
            assert!(q.b.unwrap() < p.b.unwrap(), "B improves along the front");
        }
        for (p, eps) in f.points[1..5].iter().zip(&f.levels) {
            // the level is active: f1 = (1 - sqrt(eps))^2 at B = eps
            assert_eq!(p.level, Some(*eps));
            assert!((p.b.unwrap() - eps).abs() < 1e-6, "{:?} vs {eps}", p.b);
            assert!((p.a.unwrap() - (1.0 - eps.sqrt()).powi(2)).abs() < 1e-5);
            assert_eq!(
                p.start_from,
                Some(p.k - 1),
                "warm-started from the last point"
            );
            // the level's multiplier is the front's slope: A gained per unit of B given up,
            // -dA/deps = (1 - sqrt(eps)) / sqrt(eps)
            let slope = (1.0 - eps.sqrt()) / eps.sqrt();
            let m = p.detail.flatten().expect("the level is active");
            eprintln!("level {eps:.3}: multiplier {m:.8}, slope of the front {slope:.8}");
            assert!((m - slope).abs() < 1e-5 * slope.max(1.0), "{m} vs {slope}");
        }
        assert!(f.points.iter().all(|p| p.dominated_by.is_none()));
        let eps: Vec<f64> = f.levels.iter().map(|l| (l * 1e6).round() / 1e6).collect();
        assert_eq!(eps, vec![0.8, 0.6, 0.4, 0.2]);
        // from a start off the front (y = 0.8) every level still reaches it, y included
        let mut cold = Bowls {
            cold: Some([0.3, 0.8]),
            ..Default::default()
        };
        let c = front(&mut cold, ab, 6, &[0.3, 0.8], Shard::WHOLE, &|_| {}).unwrap();
        let worst = on_front(&c, 1e-5);
        let evals = |f: &Front<Option<f64>>| f.points.iter().map(|p| p.evaluations).sum::<usize>();
        eprintln!(
            "cold starts: worst distance {worst:.2e}, {} evaluations (warm: {})",
            evals(&c),
            evals(&f)
        );
    }

    #[test]
    fn a_maximised_b_gives_the_same_front_with_its_levels_from_below() {
        let ab = goals("stroke_reduction_pct:max");
        let f = front(
            &mut Bowls::default(),
            ab,
            4,
            &[0.3, 0.8],
            Shard::WHOLE,
            &|_| {},
        )
        .unwrap();
        on_front(&f, 1e-5);
        for w in f.points.windows(2) {
            assert!(w[1].a.unwrap() > w[0].a.unwrap());
            assert!(w[1].b.unwrap() > w[0].b.unwrap(), "B (maximised) improves");
        }
        let eps: Vec<f64> = f.levels.iter().map(|l| (l * 1e6).round() / 1e6).collect();
        assert_eq!(
            eps,
            [-2.0 / 3.0, -1.0 / 3.0].map(|l: f64| (l * 1e6).round() / 1e6)
        );
    }

    #[test]
    fn failed_and_infeasible_levels_are_recorded_and_the_front_goes_on_from_the_last_feasible() {
        let ab = goals("actuator_outer_diameter_mm:min");
        let mut runs = Bowls {
            fail_at: Some(1),
            starve: Some((2, 2)),
            ..Default::default()
        };
        let f = front(&mut runs, ab, 6, &[0.3, 0.8], Shard::WHOLE, &|_| {}).unwrap();
        let status: Vec<Status> = f.points.iter().map(|p| p.status).collect();
        use Status::{Failed, Feasible, Infeasible};
        assert_eq!(
            status,
            vec![Feasible, Failed, Infeasible, Feasible, Feasible, Feasible]
        );
        assert!(f.points[1].message.contains("point 1 fails"));
        assert!(f.points[1].x.is_none() && f.points[1].a.is_none());
        assert!(f.points[2].evaluations <= 3, "{}", f.points[2].evaluations);
        // both started from the anchor of A, the last feasible point before them
        assert_eq!(f.points[2].start_from, Some(0));
        assert_eq!(f.points[3].start_from, Some(0));
        assert_eq!(f.points[4].start_from, Some(3));
        on_front(&f, 1e-5);
    }

    #[test]
    fn a_failed_anchor_ends_the_front_with_an_error_naming_it() {
        let ab = goals("actuator_outer_diameter_mm:min");
        let mut runs = Bowls {
            fail_at: Some(4),
            ..Default::default()
        };
        let e = front(&mut runs, ab, 5, &[0.3, 0.8], Shard::WHOLE, &|_| {}).unwrap_err();
        assert!(e.to_string().contains("anchor of B"), "{e}");
    }

    fn record(f: Front<Option<f64>>, shard: Shard) -> FrontRecord<Option<f64>> {
        FrontRecord {
            header: StudyHeader {
                input_sha256: "ab".repeat(32),
                total_points: f.n,
                shard: shard.recorded(),
            },
            request: FrontRequest {
                variables: Vec::new(),
                constraints: Vec::new(),
                max_evaluations: 100,
                max_rounds: 1,
                move_limit: 1.0,
            },
            front: f,
        }
    }

    #[test]
    fn shards_of_a_front_merge_into_every_point_once_on_the_closed_form_front() {
        let ab = goals("actuator_outer_diameter_mm:min");
        let x0 = [0.3, 0.8];
        let whole = front(&mut Bowls::default(), ab, 7, &x0, Shard::WHOLE, &|_| {}).unwrap();
        let shard = |i| Shard { index: i, count: 3 };
        let parts: Vec<(String, FrontRecord<Option<f64>>)> = [2, 3, 1]
            .into_iter()
            .map(|i| {
                let f = front(&mut Bowls::default(), ab, 7, &x0, shard(i), &|_| {}).unwrap();
                assert!(f.points.iter().all(|p| shard(i).takes(p.k)));
                (format!("dir{i}"), record(f, shard(i)))
            })
            .collect();
        let merged = merge(parts.clone()).unwrap();
        assert_eq!(merged.header.shard, None);
        let ks: Vec<usize> = merged.front.points.iter().map(|p| p.k).collect();
        assert_eq!(ks, (0..7).collect::<Vec<_>>());
        assert_eq!(
            merged.front.levels, whole.levels,
            "the same levels as one run"
        );
        on_front(&merged.front, 1e-5);
        // within a shard, a level starts from the shard's last feasible point
        assert_eq!(merged.front.points[4].start_from, Some(1));
        assert_eq!(merged.front.points[1].start_from, Some(0));
        for (p, q) in merged.front.points.iter().zip(&whole.points) {
            let d = (p.a.unwrap() - q.a.unwrap()).abs();
            assert!(
                d < 1e-5,
                "point {}: A {:?} vs one run's {:?}",
                p.k,
                p.a,
                q.a
            );
        }
        let e = merge(parts[..2].to_vec()).unwrap_err().to_string();
        assert!(e.contains("missing: 1/3"), "{e}");
        let mut other = parts.clone();
        other[1].1.front.levels[0] += 1e-12;
        let e = merge(other).unwrap_err().to_string();
        assert!(e.contains("levels differ"), "{e}");
        let mut twice = parts.clone();
        twice[1] = twice[0].clone();
        let e = merge(twice).unwrap_err().to_string();
        assert!(e.contains("given twice"), "{e}");
    }

    #[test]
    fn pareto_specs_and_point_counts_out_of_reach_are_refused_naming_the_flag() {
        for (bad, why) in [
            ("actuator_height_mm:min", "1 parts"),
            ("actuator_height_mm:min,nothing:max", "not a quantity"),
            ("actuator_height_mm:min,actuator_height_mm:max", "both"),
            ("actuator_height_mm,f1_hz:max", "QUANTITY:min"),
            ("actuator_height_mm:low,f1_hz:max", "not min or max"),
        ] {
            let e = parse_pareto(bad).unwrap_err().to_string();
            assert!(e.contains("--pareto") && e.contains(why), "{bad}: {e}");
        }
        let (a, b) = parse_pareto(" stroke_reduction_pct:max , current_120hz_ratio:min").unwrap();
        assert!(a.maximize && !b.maximize && b.quantity == Quantity::Current120Hz);
        for n in [0, 1, MAX_POINTS + 1] {
            assert!(check_points(n)
                .unwrap_err()
                .to_string()
                .contains("--points"));
        }
        assert_eq!(check_points(2).unwrap(), 2);
        let json = serde_json::to_string(&a).unwrap();
        assert_eq!(
            json,
            r#"{"quantity":"stroke_reduction_pct","direction":"max","unit":"%"}"#
        );
        assert_eq!(serde_json::from_str::<Goal>(&json).unwrap(), a);
    }
}
