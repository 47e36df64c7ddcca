//! `stiffact optimize`'s run: SLSQP ([`super::optimize`]) over the design model
//! ([`super::design_model`]) in rounds, each on one mesh, the mesh re-adapted at the point the
//! last round reached; the operating time's linear model renewed by transient runs at each
//! round's start and checked by one at its end.
//!
//! # Rounds
//! Round 1 runs on the design's mesh at the file's values (adapted there when the file asks
//! for adaptation); each next round re-builds the mesh at the point the last one reached (the
//! re-adaptation) and goes on from there. A round's objective is smooth (fixed topology: the
//! mesh moves, its connectivity does not). Each round moves every variable by at most
//! [`Request::move_limit`] of its range (a trust region: SLSQP's first steps, with an identity
//! Hessian, would otherwise jump across the design space to where the linearised constraints
//! mean nothing, e.g. a plate of no thickness); the limit is halved after a round that ends
//! with a constraint violated (unless it started infeasible and ended closer to feasibility:
//! halving then would make the steps towards feasibility a converging series that may never
//! get there) or that SLSQP ends where it started without converging at a point that is not a
//! KKT point (stalled on an infeasible first step: retried down to [`MIN_MOVE_LIMIT`]), and
//! doubled, up to the request's, after a round that ends on its box feasible or closer to
//! feasibility. The rounds stop when one ends inside its move limits, moves the objective by less
//! than [`ROUND_TOL`] of itself and meets every requirement (to [`optimize::FEASIBILITY_TOL`],
//! without the optimiser's margin: `end_feasible`; the operating time by its transient) and
//! either SLSQP converged or the end is a KKT point
//! ([`optimize::Outcome::stationary`]: SLSQP's line search ends on round-off there, its
//! search direction being zero), or after [`Request::max_rounds`], or when the evaluation
//! budget is spent.
//!
//! # Constraints
//! The `--require` constraints, or without them the file's `[requirements]` (defaults where it
//! says nothing: [`file_constraints`]); the validity of the geometry (bounds, the linear
//! clearance and edge-length constraints of [`super::size`], the moved file validating, the
//! moved mesh not tangling); each coil holding its turns of its wire (N d^2 <= window area)
//! where the file gives the wire diameter.

use serde::Serialize;

use super::chain::{self, Quantity, N_QUANTITIES};
use super::design_model::{
    moved_input, values_in, Constraint, DesignModel, OperatingTimeModel, Record, RoundSpec,
    Variable,
};
use super::input::DesignInput;
use super::optimize::{self, Active, Model, Settings};
use super::optimum_transient::{op_model, op_time};
use super::requirements::Bound;
use super::round_end::valid_end;
use super::DesignError;

/// A round that moves the objective by less than this (relative) ends the run.
pub const ROUND_TOL: f64 = 1e-4;

/// The smallest move limit a stalled round is retried with (a share of each variable's range).
pub const MIN_MOVE_LIMIT: f64 = 1e-3;

/// What to optimise.
#[derive(Debug, Clone, Serialize)]
pub struct Request {
    /// The variables (paths moved together, bounds of the first).
    pub vars: Vec<Variable>,
    /// The objective.
    pub objective: Quantity,
    /// Maximise instead of minimise.
    pub maximize: bool,
    /// The constraints.
    pub constraints: Vec<Constraint>,
    /// Model evaluations allowed over all rounds.
    pub max_evaluations: usize,
    /// Most rounds (meshes).
    pub max_rounds: usize,
    /// Largest move of a variable in one round, as a share of its range (the trust region:
    /// halved after a round that ends infeasible or stalls, doubled back up to this after a
    /// feasible round that ends on it).
    pub move_limit: f64,
}

use super::optimum_specs::arg;
pub use super::optimum_specs::{parse_require, parse_requires, parse_varies, parse_vary};

/// The file's `[requirements]` as constraints (defaults where it says nothing), as the design
/// report judges them; both loops' margins (the dual-stage loop's are constants of the design:
/// the paper's f1 = 90 Hz).
pub fn file_constraints(input: &DesignInput) -> Result<Vec<Constraint>, crate::Error> {
    let set = &input.requirements.set;
    Ok(requirement_bounds(&input.requirements.limits)
        .into_iter()
        .map(|(quantity, bound, limit, key)| Constraint {
            quantity,
            bound,
            limit,
            source: if set.iter().any(|k| k == key) {
                format!("file [requirements] {key}")
            } else {
                format!("default requirements.{key}")
            },
        })
        .collect())
}

/// The bounds of `l` the optimiser holds (quantity, bound, limit, `[requirements]` key), in
/// [`file_constraints`] order.
fn requirement_bounds(
    l: &super::requirements::RequirementLimits,
) -> Vec<(Quantity, Bound, f64, &'static str)> {
    use Bound::{AtLeast, AtMost};
    use Quantity as Q;
    let always = [
        (
            Q::ContactForce,
            AtLeast,
            l.contact_force_min_n,
            "contact_force_min_n",
        ),
        (
            Q::OperatingTime,
            AtMost,
            l.operating_time_max_s,
            "operating_time_max_s",
        ),
        (
            Q::StickMargin,
            AtLeast,
            l.stick_margin_min,
            "stick_margin_min",
        ),
        (
            Q::FatigueSafetyFactor,
            AtLeast,
            l.fatigue_safety_factor_min,
            "fatigue_safety_factor_min",
        ),
        (
            Q::DsaGainMargin,
            AtLeast,
            l.dsa_gain_margin_min_db,
            "dsa_gain_margin_min_db",
        ),
        (
            Q::DsaPhaseMargin,
            AtLeast,
            l.dsa_phase_margin_min_deg,
            "dsa_phase_margin_min_deg",
        ),
        (
            Q::SasGainMargin,
            AtLeast,
            l.dsa_gain_margin_min_db,
            "dsa_gain_margin_min_db",
        ),
        (
            Q::SasPhaseMargin,
            AtLeast,
            l.dsa_phase_margin_min_deg,
            "dsa_phase_margin_min_deg",
        ),
    ];
    // judged only when the file sets them (no default, see design::requirements)
    let optional = [
        (
            Q::Current120Hz,
            AtMost,
            l.current_120hz_ratio_max,
            "current_120hz_ratio_max",
        ),
        (
            Q::CoilFillFactor,
            AtMost,
            l.coil_fill_factor_max,
            "coil_fill_factor_max",
        ),
    ];
    let given = optional
        .into_iter()
        .filter_map(|(q, b, max, key)| max.map(|m| (q, b, m, key)));
    always.into_iter().chain(given).collect()
}

/// The coil fill factor is defined when the request names it (objective or constraint): some
/// coil of the file gives its wire diameter.
fn check_fill_defined(input: &DesignInput, req: &Request) -> Result<(), crate::Error> {
    let named_by = req
        .constraints
        .iter()
        .find(|c| c.quantity == Quantity::CoilFillFactor)
        .map(|c| c.source.clone())
        .or_else(|| {
            (req.objective == Quantity::CoilFillFactor)
                .then(|| "--minimize/--maximize coil_fill_factor".to_string())
        });
    match named_by {
        Some(src) if super::size::fullest_coil(&input.geometry).is_none() => Err(arg(
            &src,
            format!(
                "no coil of {} gives wire_diameter_mm: its fill factor is not defined",
                input.geometry.source
            ),
        )),
        _ => Ok(()),
    }
}

/// An active constraint at the optimum, in physical units.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct ActiveConstraint {
    /// The constraint.
    pub what: String,
    /// Its value (about 0), in its unit.
    pub value: f64,
    /// What the objective would gain per unit of the constraint relaxed (objective unit per
    /// constraint unit; a variable's bound: per unit of the variable).
    pub multiplier: f64,
}

/// One round (one mesh).
#[derive(Debug, Clone, Serialize)]
pub struct Round {
    /// Round number, from 1.
    pub round: usize,
    /// Nodes of its mesh.
    pub nodes: usize,
    /// Variable values at its start.
    pub start: Vec<f64>,
    /// Variable values at its end.
    pub end: Vec<f64>,
    /// Objective at its start and end on its mesh.
    pub objective: [f64; 2],
    /// SLSQP's termination status.
    pub status: String,
    /// Model evaluations (refused ones included).
    pub evaluations: usize,
    /// Refused trial points.
    pub refused: usize,
    /// The operating time's linear model at its start.
    pub operating_time_model: Option<OperatingTimeModel>,
    /// The operating time by the transient at its end, s.
    pub operating_time_end_s: Option<f64>,
    /// Active constraints at its end.
    pub active: Vec<ActiveConstraint>,
    /// The stationarity residual at its end ([`optimize::Outcome::kkt_residual`]).
    pub kkt_residual: f64,
}

/// The run's outcome.
#[derive(Debug, Clone, Serialize)]
pub struct Optimum {
    /// The input file.
    pub source: String,
    /// What was asked.
    pub request: Request,
    /// The variables at the optimum (rounded to 6 significant digits, as written).
    pub values: Vec<f64>,
    /// Every quantity at the optimum on the last round's fixed mesh (the operating time by
    /// its transient).
    pub fixed_mesh: Vec<Option<f64>>,
    /// Every constraint's value g (>= 0 met) there.
    pub constraints_fixed_mesh: Vec<f64>,
    /// The rounds.
    pub rounds: Vec<Round>,
    /// Every evaluation.
    pub history: Vec<Record>,
    /// Model evaluations over all rounds.
    pub evaluations: usize,
    /// Transient runs (two solves each: with and without eddy currents).
    pub transient_runs: usize,
    /// Wall time, s.
    pub elapsed_s: f64,
}

impl Optimum {
    /// The active constraints of the last round.
    pub fn active(&self) -> &[ActiveConstraint] {
        self.rounds.last().map_or(&[], |r| r.active.as_slice())
    }
}

/// The active constraints of `out` in physical units, at the round's end values `end`. A
/// variable on a bound of the round that is not its `--vary` bound is on the round's move
/// limit (the next round may go further), and is named so.
fn physical_active(model: &DesignModel, active: &[Active], end: &[f64]) -> Vec<ActiveConstraint> {
    let names = model.constraint_names();
    active
        .iter()
        .map(|a| {
            let (scale, what) = if let Some(j) = names.iter().position(|n| *n == a.what) {
                (model.g_scale.get(j).copied().unwrap_or(1.0), a.what.clone())
            } else if let Some(i) = a
                .what
                .strip_prefix("lower bound on x_")
                .or_else(|| a.what.strip_prefix("upper bound on x_"))
                .and_then(|i| i.parse::<usize>().ok())
            {
                let var = &model.vars[i];
                let side = if a.what.starts_with("lower") {
                    "lower"
                } else {
                    "upper"
                };
                let bound = if side == "lower" { var.lo } else { var.hi };
                let on_bound = end
                    .get(i)
                    .is_some_and(|x| (x - bound).abs() <= 1e-6 * (var.hi - var.lo));
                let what = if on_bound {
                    format!("{side} bound of {} ({bound})", var.paths[0])
                } else {
                    format!(
                        "{side} move limit of the round on {} (at {})",
                        var.paths[0],
                        end.get(i).copied().unwrap_or(f64::NAN)
                    )
                };
                (var.hi - var.lo, what)
            } else {
                (1.0, a.what.clone())
            };
            ActiveConstraint {
                what,
                value: a.value * scale,
                multiplier: a.multiplier * model.f_scale / scale,
            }
        })
        .collect()
}

/// The last evaluation of the model at scaled point `u` in its log (None when not evaluated).
fn last_record<'m>(model: &'m DesignModel, u: &[f64]) -> Option<&'m Record> {
    let v = model.physical(u);
    model.log.iter().rev().find(|r| r.values == v)
}

/// The worst constraint's share (g over its scale, negative when violated) at the last
/// evaluation of the model at scaled point `u` (None when refused or not evaluated).
fn worst_share(model: &DesignModel, u: &[f64]) -> Option<f64> {
    last_record(model, u).and_then(|r| r.worst.as_ref().map(|w| w.1))
}

/// Whether a round from the infeasible start `u0` ended at `x` closer to feasibility (its
/// worst constraint less violated): then the move limit is not what failed, and halving it
/// would make the steps towards feasibility a converging series that may never get there.
fn closer_to_feasible(model: &DesignModel, u0: &[f64], x: &[f64]) -> bool {
    let (w0, w1) = (worst_share(model, u0), worst_share(model, x));
    w0.is_some_and(|a| a < -optimize::FEASIBILITY_TOL) && w1.zip(w0).is_some_and(|(b, a)| b > a)
}

/// True when the last evaluation of the model at scaled point `u` met every requirement (to
/// [`optimize::FEASIBILITY_TOL`] of its scale). The requirement itself, not SLSQP's constraint
/// with its margin ([`super::design_model::CONSTRAINT_MARGIN`], 1e-4 of the scale): the margin
/// is there for the re-adapted mesh of the next round and of the final design loop, which moves
/// an active constraint by up to 8e-5 of its scale (the height run's stick margin); judged with
/// it, a round's end re-evaluated on its new mesh missed the margin by that jitter and the run
/// went on for rounds that could not move it.
fn end_feasible(model: &DesignModel, u: &[f64]) -> bool {
    last_record(model, u).is_some_and(|r| {
        r.refused.is_none()
            && model
                .shares(&r.constraints)
                .all(|x| x >= -optimize::FEASIBILITY_TOL)
    })
}

/// Significant digits of the optimized values written to the file.
pub const WRITTEN_DIGITS: i32 = 9;

/// Rounds `v` to [`WRITTEN_DIGITS`] significant digits (the precision the file writer keeps).
fn rounded(v: &[f64]) -> Vec<f64> {
    v.iter()
        .map(|&x| super::calibrate::round_sig(x, WRITTEN_DIGITS))
        .collect()
}

/// Runs the optimisation of `input` (see the module docs); `on_record` sees every evaluation.
/// The steps: the variables' start values checked, the rounds (`Trust::round`) until one
/// ends the run or the budget is spent, the optimum rounded and evaluated (`Trust::finish`).
pub fn run(
    input: &DesignInput,
    req: &Request,
    on_record: super::design_model::OnRecord<'_>,
) -> Result<Optimum, crate::Error> {
    let t0 = std::time::Instant::now();
    let mut vars = req.vars.clone();
    let start = values_in(input, &vars)?;
    for (var, &x) in vars.iter_mut().zip(&start) {
        if !(var.lo..=var.hi).contains(&x) {
            return Err(arg(
                &format!("--vary {}", var.paths[0]),
                format!("the file's value {x} is outside {}..{}", var.lo, var.hi),
            ));
        }
        var.start = x;
    }
    check_fill_defined(input, req)?;
    let limit_op = input.requirements.limits.operating_time_max_s;
    let needs_op = req.objective == Quantity::OperatingTime
        || req
            .constraints
            .iter()
            .any(|c| c.quantity == Quantity::OperatingTime);
    let mut trust = Trust {
        req,
        limit_op,
        needs_op,
        vars,
        v: start.clone(),
        cur: input.clone(),
        rounds: Vec::new(),
        history: Vec::new(),
        transient_runs: 0,
        f_scale: f64::NAN,
        move_limit: req.move_limit,
        carried: None,
    };
    let mut last_model: Option<DesignModel> = None;
    for round in 1..=req.max_rounds.max(1) {
        let budget = req.max_evaluations.saturating_sub(trust.history.len());
        if budget < 2 {
            break;
        }
        let (model, done) = trust.round(round, budget, on_record)?;
        last_model = Some(model);
        if done {
            break;
        }
    }
    let Some(model) = last_model else {
        return Err(arg(
            "--max-evaluations",
            format!(
                "{} evaluations are too few for a round",
                req.max_evaluations
            ),
        ));
    };
    trust.finish(input, model, t0)
}

/// The optimisation between its rounds: the request, the point reached (values `v`, the file
/// moved there `cur`), the rounds and evaluations so far, the objective's scale (from the
/// first round's start) and the move limit of the next round.
struct Trust<'r> {
    req: &'r Request,
    /// The operating-time requirement's limit (the transient's end).
    limit_op: f64,
    /// The objective or a constraint is the operating time (transient runs needed).
    needs_op: bool,
    vars: Vec<Variable>,
    v: Vec<f64>,
    cur: DesignInput,
    rounds: Vec<Round>,
    history: Vec<Record>,
    transient_runs: usize,
    f_scale: f64,
    move_limit: f64,
    /// The previous round's end, meshed (and its operating time computed, when needed) when
    /// it was accepted: the next round's problem and the operating time at its start.
    carried: Option<(crate::fem::Problem, Option<f64>)>,
}

impl Trust<'_> {
    /// One round on the mesh at the point reached: SLSQP within the move limits, the end cut
    /// back to a valid file, the round recorded. Returns its model and whether the run ends
    /// (the round ended feasible, inside its move limits, the objective not moved).
    fn round<'a>(
        &mut self,
        round: usize,
        budget: usize,
        on_record: super::design_model::OnRecord<'a>,
    ) -> Result<(DesignModel<'a>, bool), crate::Error> {
        let req = self.req;
        let (mut model, nodes, om) = self.round_model(round)?;
        let u0: Vec<f64> = model
            .scaled(&self.v)
            .iter()
            .map(|u| u.clamp(0.0, 1.0))
            .collect();
        let q0 = model.quantities(&model.physical(&u0)).map_err(|r| {
            arg(
                "optimisation start",
                format!("the start point cannot be evaluated: {}", r.0),
            )
        })?;
        let f0 = q0.values[req.objective.index()];
        if round == 1 {
            self.f_scale = f0.abs().max(1e-12);
        }
        model.f_scale = self.f_scale;
        let settings = Settings {
            max_evaluations: budget,
            ftol_rel: 1e-8,
            active_tol: 1e-4,
        };
        model.on_record = Some(on_record);
        let out = optimize::minimize(&mut model, &u0, &settings)?;
        let end = valid_end(
            &self.cur,
            &self.vars,
            &self.v,
            model.physical(&out.x),
            self.needs_op.then_some(self.limit_op),
        )?;
        let (v_new, next) = (end.v, end.input);
        self.carried = Some((end.problem, end.op_s));
        let f1 = out.objective * self.f_scale * if req.maximize { -1.0 } else { 1.0 };
        let op_end = end.op_s;
        if self.needs_op {
            self.transient_runs += 1;
        }
        let refused = model.log.iter().filter(|r| r.refused.is_some()).count();
        self.rounds.push(Round {
            round,
            nodes,
            start: self.v.clone(),
            end: v_new.clone(),
            objective: [f0, f1],
            status: out.status.clone(),
            evaluations: model.log.len(),
            refused,
            operating_time_model: om,
            operating_time_end_s: op_end,
            active: physical_active(&model, &out.active, &v_new),
            kkt_residual: out.kkt_residual,
        });
        // judged before the round's log moves into the history (end_feasible reads it)
        let (feasible, at_limit) = self.judge_end(&model, &out.x, op_end);
        let closer = !feasible && closer_to_feasible(&model, &u0, &out.x);
        self.history.append(&mut model.log);
        let moved = (f1 - f0).abs() > ROUND_TOL * f0.abs().max(1e-12);
        // SLSQP stuck where it started, not at a KKT point (a first step its linearisation
        // cannot recover from): not an optimum, so the round is retried with half the limit
        // down to MIN_MOVE_LIMIT. Stuck at a KKT point, it has nowhere to go: the run ends.
        let stalled = !moved && !out.converged && !out.stationary();
        self.next_move_limit(closer, !feasible || stalled, at_limit);
        self.v = v_new;
        self.cur = next;
        let settled = !stalled || self.move_limit < MIN_MOVE_LIMIT;
        Ok((model, feasible && !at_limit && !moved && settled))
    }

    /// The next round's move limit: kept after a round that brought an infeasible start
    /// `closer` to feasibility, halved after a round that `failed` (ended infeasible or
    /// stalled), grown back (up to the request's) after one stopped by its box (`at_limit`).
    fn next_move_limit(&mut self, closer: bool, failed: bool, at_limit: bool) {
        if failed && !closer {
            self.move_limit *= 0.5;
        } else if at_limit {
            self.move_limit = (2.0 * self.move_limit).min(self.req.move_limit);
        }
    }

    /// The round's model on the mesh at the point reached (re-adapted there), with the mesh's
    /// nodes and the operating time's linear model there (when needed); after round 1 the
    /// variables are the model's (their scales set).
    fn round_model<'a>(
        &mut self,
        round: usize,
    ) -> Result<(DesignModel<'a>, usize, Option<OperatingTimeModel>), crate::Error> {
        let (problem, op_start) = match self.carried.take() {
            Some(c) => c,
            None => (chain::design_problem(&self.cur)?, None),
        };
        let nodes = problem.nodes();
        let om = if self.needs_op {
            self.transient_runs += usize::from(op_start.is_none()) + self.vars.len();
            Some(op_model(
                &self.cur,
                &self.vars,
                &self.v,
                self.limit_op,
                op_start,
            )?)
        } else {
            None
        };
        let spec = RoundSpec {
            start: self.cur.clone(),
            vars: self.vars.clone(),
            objective: (self.req.objective, self.req.maximize),
            f_scale: 1.0,
            constraints: self.req.constraints.clone(),
            op_model: om.clone(),
            round,
            move_limit: self.move_limit,
        };
        let model = DesignModel::new(spec, problem)?;
        if round == 1 {
            self.vars = model.vars.clone();
        }
        Ok((model, nodes, om))
    }

    /// Whether the round's end `x` (scaled; `op_end` its operating time by the transient) met
    /// every constraint, and whether it is at its move limits.
    fn judge_end(&self, model: &DesignModel, x: &[f64], op_end: Option<f64>) -> (bool, bool) {
        let op_ok = op_end.is_none_or(|t| {
            self.req
                .constraints
                .iter()
                .filter(|c| c.quantity == Quantity::OperatingTime)
                .all(|c| c.slack(t).0 >= 0.0)
        });
        let feasible = op_ok && end_feasible(model, x);
        let at_limit = model
            .move_box
            .iter()
            .zip(x)
            .any(|(b, &u)| (b.0 > 0.0 && u - b.0 < 1e-6) || (b.1 < 1.0 && b.1 - u < 1e-6));
        (feasible, at_limit)
    }

    /// The optimum: the values reached rounded as the file keeps them, every quantity there on
    /// the last round's mesh (the operating time by its transient), the record of the run.
    fn finish(
        self,
        input: &DesignInput,
        mut model: DesignModel,
        t0: std::time::Instant,
    ) -> Result<Optimum, crate::Error> {
        let req = self.req;
        let v_final = rounded(&self.v);
        let q = model.quantities(&v_final).map_err(|r| {
            crate::Error::Design(DesignError::Stage {
                stage: "optimisation".into(),
                problem: format!("the optimum (rounded) cannot be evaluated: {}", r.0),
            })
        })?;
        let mut fixed: Vec<Option<f64>> = q
            .values
            .iter()
            .map(|x| x.is_finite().then_some(*x))
            .collect();
        let mut transient_runs = self.transient_runs;
        if self.needs_op {
            let final_input = moved_input(input, &self.vars, &v_final)?;
            transient_runs += 1;
            fixed[Quantity::OperatingTime.index()] = Some(op_time(&final_input, self.limit_op)?);
        } else {
            fixed[Quantity::OperatingTime.index()] = None;
        }
        let constraints_fixed_mesh = req
            .constraints
            .iter()
            .map(|c| c.slack(fixed[c.quantity.index()].unwrap_or(f64::NAN)).0)
            .collect();
        debug_assert_eq!(fixed.len(), N_QUANTITIES);
        let evaluations = self.history.len();
        Ok(Optimum {
            source: input.geometry.source.clone(),
            request: Request {
                vars: self.vars,
                ..req.clone()
            },
            values: v_final,
            fixed_mesh: fixed,
            constraints_fixed_mesh,
            rounds: self.rounds,
            history: self.history,
            evaluations,
            transient_runs,
            elapsed_s: t0.elapsed().as_secs_f64(),
        })
    }
}

/// Every quantity of a full design evaluation (the values `stiffact design` reports; the
/// operating time the one its requirement is judged on), [`chain::QUANTITIES`] order.
pub fn full_loop_values(
    eval: &super::evaluate::Evaluation,
    geom: &crate::geometry::Geometry,
) -> Vec<Option<f64>> {
    let s = &eval.summary;
    let size = super::size::size_of(geom);
    let op = eval
        .transient
        .as_ref()
        .map_or(s.operating_time_s, |t| t.operating_time_s);
    chain::QUANTITIES
        .iter()
        .map(|q| match q {
            Quantity::ContactForce => Some(s.contact_force_n),
            Quantity::OperatingTime => op,
            Quantity::F1 => Some(s.f1_hz),
            Quantity::Zeta1 => Some(s.zeta1),
            Quantity::StickMargin => Some(s.stick_margin),
            Quantity::FatigueSafetyFactor => {
                Some(eval.mechanics.spring_stress_full.safety_factor_fatigue)
            }
            Quantity::StrokeReduction => Some(s.stroke_reduction_pct),
            Quantity::NrpeReduction => Some(s.nrpe_reduction_pct),
            Quantity::Current120Hz => Some(s.current_120hz_ratio),
            Quantity::DsaGainMargin => s.dsa_gain_margin_db,
            Quantity::DsaPhaseMargin => s.dsa_phase_margin_deg,
            Quantity::SasGainMargin => s.sas_gain_margin_db,
            Quantity::SasPhaseMargin => s.sas_phase_margin_deg,
            Quantity::Height => Some(size.actuator_height_mm),
            Quantity::OuterDiameter => Some(size.actuator_outer_diameter_mm),
            Quantity::MagnetVolume => Some(size.magnet_volume_mm3),
            Quantity::CoilFillFactor => Some(size.coil_fill_factor),
        })
        .map(|v| v.filter(|x| x.is_finite()))
        .collect()
}

/// The input file `text` with every variable's values replaced by the optimum and their lines
/// marked `# OPTIMIZED ...` (comments kept, by the writer of `calibrated.toml`); a header gives
/// the command and the result.
pub fn optimized_file(
    text: &str,
    opt: &Optimum,
    command: &str,
    summary: &[String],
) -> Result<String, crate::Error> {
    marked_file(
        text,
        &opt.source,
        &opt.request.vars,
        &opt.values,
        command,
        summary,
    )
}

/// The input file `text` (of `source`) with each variable of `vars` moved from its `start` to
/// `values`, every moved line marked `# OPTIMIZED ...` and a header of the command and
/// `summary` lines.
pub fn marked_file(
    text: &str,
    source: &str,
    vars: &[Variable],
    values: &[f64],
    command: &str,
    summary: &[String],
) -> Result<String, crate::Error> {
    let perr = |path: &str, problem: String| -> crate::Error {
        DesignError::Parameter {
            file: source.to_string(),
            path: path.to_string(),
            problem,
        }
        .into()
    };
    let mut doc: toml_edit::DocumentMut = text
        .parse()
        .map_err(|e: toml_edit::TomlError| perr("(file)", e.to_string()))?;
    let raw: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| perr("(file)", e.to_string()))?;
    for (var, &v) in vars.iter().zip(values) {
        let delta = v - var.start;
        for p in &var.paths {
            let old = super::params::get(&raw, p, source)?;
            let new = super::calibrate::round_sig(old + delta, WRITTEN_DIGITS);
            let note = format!(
                " # OPTIMIZED: {p} = {new} (was {old}; {} in {}..{}) |",
                var.paths[0], var.lo, var.hi
            );
            let missing = || perr(p, "not found while writing the optimized file".into());
            super::calibrate::mark_value(&mut doc, p, new, &note, &missing)?;
        }
    }
    let mut head = String::from("# OPTIMIZED by `stiffact optimize` (src/design/optimum.rs):\n");
    head.push_str(&format!("#   {command}\n"));
    for line in summary {
        head.push_str(&format!("#   {line}\n"));
    }
    head.push_str("# Optimized values are marked \"# OPTIMIZED\" on their lines.\n#\n");
    Ok(format!("{head}{doc}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::validation::coarse_prototype;

    #[test]
    fn a_round_end_that_cannot_be_meshed_is_cut_back_towards_the_start() {
        let input = coarse_prototype(3.0);
        let vars = vec![parse_vary("region.coil.rect.0=2.6:3.2").unwrap()];
        // the coil's inner radius 1e-7 mm outside the bobbin (2.6): the file is valid, its mesh
        // is not buildable
        let sliver = 2.600_000_1;
        let direct = moved_input(&input, &vars, &[sliver]).unwrap();
        assert!(chain::design_problem(&direct).is_err());
        let end = valid_end(&input, &vars, &[2.75], vec![sliver], None).unwrap();
        assert!(end.v[0] > sliver && end.v[0] <= 2.75, "{:?}", end.v);
        assert!(end.problem.nodes() > 0);
    }
}
