//! The design as a model for the optimiser ([`super::optimize::Model`]): chosen file values as
//! variables, a headline or size quantity as the objective, requirements as constraints, on one
//! fixed mesh topology.
//!
//! # One evaluation
//! At a trial point v (one value per variable, the file's unit):
//! 1. every file value of every variable moved by v_i minus its start value, the file
//!    re-validated and the linear validity constraints checked
//!    ([`super::shape::ParameterSet::check`]); an invalid point is refused;
//! 2. the mesh moved: X = X_0 + sum_i (v_i - v_i0) V_i, with V_i the sum of the velocity fields
//!    of the parameters the variable moves (the morph is linear in v, so V_i is the exact
//!    velocity of the moved mesh at every point, and the adjoint gradient is the gradient of
//!    the discrete objective); then the gap morph to the reading's gap of the moved file. A
//!    cell whose area falls below [`MIN_AREA_RATIO`] of its start area refuses the point;
//! 3. the magnetic force solved there (from the last converged field) with its adjoint
//!    gradient, the headlines and their derivatives by [`super::chain`];
//! 4. the operating time from its linear model at the round's start
//!    ([`OperatingTimeModel`]: the transient is run at the start of each round and at its
//!    end, not at every evaluation).
//!
//! Variables are scaled to [0, 1] over their bounds, the objective by its start value, each
//! constraint by its limit, before SLSQP sees them.
//!
//! This file holds the model's types, its construction for a round and the moved mesh;
//! `point.rs` one evaluation (steps 1-4), `slsqp.rs` the scaled view SLSQP works on.

mod point;
mod slsqp;

pub use point::QuantitiesAt;

use serde::Serialize;

use super::chain::Quantity;
use super::input::DesignInput;
use super::optimize::Refused;
use super::params;
use super::requirements::Bound;
use super::shape::{Effect, ParamKind, ParameterSet};
use crate::fem::system::LinearSolver;
use crate::fem::{Engine, Problem};
use crate::mesh::MorphableMesh;

/// A moved cell keeping less than this share of its start area refuses the point (the morph
/// tangles the mesh, or squeezes a cell flat).
pub const MIN_AREA_RATIO: f64 = 1e-3;

/// Share of its limit by which the optimiser keeps each requirement constraint met (it asks
/// for g / limit at least this, not 0): the written file's values (9 significant digits) and the full design
/// loop's re-adapted mesh move an active constraint by less than that, so the optimum meets its
/// constraints when re-evaluated; a larger difference shows in that re-evaluation (exit 1).
pub const CONSTRAINT_MARGIN: f64 = 1e-4;

/// Relative error Newton may leave in A in the optimiser's solves (the error-controlled stop
/// of [`crate::fem::newton::NewtonSettings::error_tol`]). The design's own solves stop at
/// 1e-3 of the mesh target (5e-7 at the bundled 5e-4, 2e-5 at a loosened 2e-2): as much as the
/// optimiser's feasibility tolerance (1e-6 of a constraint's scale) or more, and warm-started
/// from the last evaluation, so one point evaluated twice differed by that much and SLSQP's
/// line searches near an active constraint failed on the noise (a 1-variable run on the 2e-2
/// model: the contact force 5.6e-5 N apart at points 3e-8 mm apart).
pub const NEWTON_TOL: f64 = 1e-10;

/// A variable's node velocity field on the mesh (m per unit of the variable, per node) and the
/// name of what it moves.
pub type NodeVelocity = (Vec<[f64; 2]>, &'static str);

/// One variable: the file values moved together by the same amount.
#[derive(Debug, Clone, Serialize)]
pub struct Variable {
    /// The paths as given, then the values tied to them on the mesh.
    pub paths: Vec<String>,
    /// Lower bound of the first path's value.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// Value of the first path at the start of the run.
    pub start: f64,
    /// Indices into the round's parameter set of the magnetic parameters it moves.
    #[serde(skip)]
    pub shape: Vec<usize>,
    /// Moves `drive.contact_current_a` (the solve's current).
    #[serde(skip)]
    pub current: bool,
}

/// A constraint on a quantity.
#[derive(Debug, Clone, Serialize)]
pub struct Constraint {
    /// The quantity.
    pub quantity: Quantity,
    /// At least or at most the limit.
    pub bound: Bound,
    /// The limit, in the quantity's unit.
    pub limit: f64,
    /// Where it comes from (the flag or the file's requirement).
    pub source: String,
}

impl Constraint {
    /// Its name: "contact_force_n >= 0.03".
    pub fn name(&self) -> String {
        format!(
            "{} {} {}",
            self.quantity.key(),
            self.bound.symbol(),
            self.limit
        )
    }

    /// Its value g >= 0 when met, in the quantity's unit, and the sign of dg/dQ.
    pub fn slack(&self, value: f64) -> (f64, f64) {
        match self.bound {
            Bound::AtLeast => (value - self.limit, 1.0),
            Bound::AtMost => (self.limit - value, -1.0),
        }
    }
}

/// The coil fill constraint: the wire's squares fit the window, N d^2 <= window area.
#[derive(Debug, Clone, Serialize)]
pub struct CoilFill {
    /// Index of the coil region in the geometry.
    pub region: usize,
    /// Coil region name.
    pub name: String,
    /// Wire diameter, mm.
    pub wire_mm: f64,
}

/// The operating time as a linear function of the variables: its transient value at the
/// round's start and forward differences of the transient there.
#[derive(Debug, Clone, Serialize)]
pub struct OperatingTimeModel {
    /// The point, in the variables' units.
    pub at: Vec<f64>,
    /// Operating time there, s.
    pub value_s: f64,
    /// d(operating time)/dv_i, s per unit.
    pub gradient: Vec<f64>,
}

impl OperatingTimeModel {
    /// Its value at `v`, s.
    pub fn at(&self, v: &[f64]) -> f64 {
        self.value_s
            + self
                .gradient
                .iter()
                .zip(v.iter().zip(&self.at))
                .map(|(g, (a, b))| g * (a - b))
                .sum::<f64>()
    }
}

/// One evaluation, in physical units.
#[derive(Debug, Clone, Serialize)]
pub struct Record {
    /// Round of the run (a new mesh each round).
    pub round: usize,
    /// The variables' values.
    pub values: Vec<f64>,
    /// Every quantity there (op time from its model; None where not computed).
    pub quantities: Vec<Option<f64>>,
    /// The objective (None when refused).
    pub objective: Option<f64>,
    /// Each constraint's value g (>= 0 met), in its quantity's unit; coil fill last.
    pub constraints: Vec<f64>,
    /// Why the point was refused.
    pub refused: Option<String>,
    /// The most violated (or least met) of SLSQP's constraints and its value there: the share
    /// ([`DesignModel::shares`]: negative when violated) less [`CONSTRAINT_MARGIN`] for a
    /// requirement, the share itself for the coil fill.
    pub worst: Option<(String, f64)>,
}

/// Sees every evaluation as it is made, with the constraints' names.
pub type OnRecord<'a> = &'a dyn Fn(&Record, &[String]);

/// The model of one round (one mesh).
pub struct DesignModel<'a> {
    /// The design at the round's start.
    pub start: DesignInput,
    /// Its parameters on the round's mesh.
    pub set: ParameterSet,
    morph: MorphableMesh,
    engine: Engine,
    solver: LinearSolver,
    /// The variables.
    pub vars: Vec<Variable>,
    /// Variable values at the round's start.
    pub v0: Vec<f64>,
    /// The objective and whether it is maximised.
    pub objective: (Quantity, bool),
    /// Objective scale (|start value|).
    pub f_scale: f64,
    /// The constraints.
    pub constraints: Vec<Constraint>,
    /// Their scales (|limit|, or 1).
    pub g_scale: Vec<f64>,
    /// The coil fill constraints.
    pub fill: Vec<CoilFill>,
    /// The operating time's linear model (None: not needed).
    pub op_model: Option<OperatingTimeModel>,
    /// Round number.
    pub round: usize,
    /// The round's box in the scaled variables (the bounds cut to the move limit around the
    /// round's start).
    pub move_box: Vec<(f64, f64)>,
    warm: Option<Vec<f64>>,
    start_area: Vec<f64>,
    /// Per variable: the node velocity of the mesh (None: it moves no node) and how it was
    /// built ("grid lines" or "Laplace extension").
    pub node_velocity: Vec<Option<NodeVelocity>>,
    /// Every evaluation.
    pub log: Vec<Record>,
    /// Told of every evaluation.
    pub on_record: Option<OnRecord<'a>>,
    last: Option<(Vec<f64>, QuantitiesAt)>,
}

/// Everything a round's model is built from.
pub struct RoundSpec {
    /// The design at the round's start.
    pub start: DesignInput,
    /// The variables (bounds, start values of the run).
    pub vars: Vec<Variable>,
    /// Objective and maximise flag.
    pub objective: (Quantity, bool),
    /// Objective scale.
    pub f_scale: f64,
    /// The constraints.
    pub constraints: Vec<Constraint>,
    /// Operating-time model.
    pub op_model: Option<OperatingTimeModel>,
    /// Round number.
    pub round: usize,
    /// Largest move of a scaled variable in the round (share of its range).
    pub move_limit: f64,
}

fn refuse(e: impl std::fmt::Display) -> Refused {
    Refused(e.to_string())
}

/// The first value of each variable's paths in `input`.
pub fn values_in(input: &DesignInput, vars: &[Variable]) -> Result<Vec<f64>, crate::Error> {
    vars.iter()
        .map(|v| {
            // every path of the variable must name a number of the file: a flag error
            let mut first = None;
            for p in &v.paths {
                let x =
                    params::get(&input.geometry.raw, p, &input.geometry.source).map_err(|e| {
                        crate::Error::Argument {
                            arg: format!("--vary {p}"),
                            problem: e.to_string(),
                        }
                    })?;
                first.get_or_insert(x);
            }
            first.ok_or_else(|| crate::Error::Argument {
                arg: "--vary".into(),
                problem: "no path".into(),
            })
        })
        .collect()
}

/// `input` with every variable moved to `v` (each of its paths by v_i - its value now).
pub fn moved_input(
    input: &DesignInput,
    vars: &[Variable],
    v: &[f64],
) -> Result<DesignInput, crate::Error> {
    let g = &input.geometry;
    let mut raw = g.raw.clone();
    for (var, &x) in vars.iter().zip(v) {
        let delta = x - params::get(&raw, &var.paths[0], &g.source)?;
        for p in &var.paths {
            let old = params::get(&raw, p, &g.source)?;
            params::set(&mut raw, p, old + delta, &g.source)?;
        }
    }
    DesignInput::from_table(raw, &g.source)
}

impl DesignModel<'_> {
    /// Each constraint's value over its scale (>= 0 met, no margin), from the values `g_phys`
    /// of a [`Record::constraints`]: a requirement over its [`DesignModel::g_scale`], the coil
    /// fill (last, dimensionless) as it is.
    pub fn shares<'r>(&'r self, g_phys: &'r [f64]) -> impl Iterator<Item = f64> + 'r {
        let scales = self.g_scale.iter().copied().chain(std::iter::repeat(1.0));
        g_phys.iter().zip(scales).map(|(g, s)| g / s)
    }
}

impl<'a> DesignModel<'a> {
    /// The model on `problem` (the mesh of `spec.start`).
    pub fn new(spec: RoundSpec, problem: Problem) -> Result<DesignModel<'a>, crate::Error> {
        let geom = &spec.start.geometry;
        let set = ParameterSet::enumerate(geom, &problem.morph.base)?;
        let mut vars = spec.vars;
        for var in &mut vars {
            var.shape = resolve(&set, &var.paths)?;
            for &k in &var.shape {
                for p in &set.params[k].paths {
                    if !var.paths.contains(p) {
                        var.paths.push(p.clone());
                    }
                }
            }
            var.current = var.paths.iter().any(|p| p == "drive.contact_current_a");
        }
        let v0 = values_in(&spec.start, &vars)?;
        let move_box = vars
            .iter()
            .zip(&v0)
            .map(|(var, &x)| {
                let u = ((x - var.lo) / (var.hi - var.lo)).clamp(0.0, 1.0);
                (
                    (u - spec.move_limit).max(0.0),
                    (u + spec.move_limit).min(1.0),
                )
            })
            .collect();
        let g_scale = spec
            .constraints
            .iter()
            .map(|c| if c.limit != 0.0 { c.limit.abs() } else { 1.0 })
            .collect();
        let fill = coil_fill_constraints(&spec.start);
        let start_area = (0..problem.morph.base.triangles.len())
            .map(|c| problem.morph.base.triangle_area(c))
            .collect();
        let solver = problem.engine.linear_solver();
        let node_velocity = node_velocities(&set, &problem.morph.base, &vars);
        let mut engine = problem.engine;
        engine.newton = engine.newton.stopping_at(NEWTON_TOL);
        Ok(DesignModel {
            node_velocity,
            start: spec.start,
            set,
            morph: problem.morph,
            engine,
            solver,
            vars,
            v0,
            objective: spec.objective,
            f_scale: spec.f_scale,
            constraints: spec.constraints,
            g_scale,
            fill,
            op_model: spec.op_model,
            round: spec.round,
            move_box,
            warm: None,
            start_area,
            log: Vec::new(),
            on_record: None,
            last: None,
        })
    }

    /// Variable values at scaled point `u` (in [0, 1]).
    pub fn physical(&self, u: &[f64]) -> Vec<f64> {
        self.vars
            .iter()
            .zip(u)
            .map(|(v, &x)| v.lo + x * (v.hi - v.lo))
            .collect()
    }

    /// The scaled point of values `v`.
    pub fn scaled(&self, v: &[f64]) -> Vec<f64> {
        self.vars
            .iter()
            .zip(v)
            .map(|(var, &x)| (x - var.lo) / (var.hi - var.lo))
            .collect()
    }

    /// The full parameter vector of the set at variable values `v`.
    fn set_point(&self, v: &[f64]) -> Vec<f64> {
        let mut xs: Vec<f64> = self.set.params.iter().map(|p| p.value).collect();
        for ((var, &x), &x0) in self.vars.iter().zip(v).zip(&self.v0) {
            for &k in &var.shape {
                xs[k] += x - x0;
            }
        }
        xs
    }

    /// The mesh moved to variable values `v` (base at the build gap), or why not.
    fn moved_morph(&self, v: &[f64]) -> Result<MorphableMesh, Refused> {
        let mut morph = self.morph.clone();
        for ((nv, &x), &x0) in self.node_velocity.iter().zip(v).zip(&self.v0) {
            let (Some((vel, _)), delta) = (nv, x - x0) else {
                continue;
            };
            if delta == 0.0 {
                continue;
            }
            for (p, w) in morph.base.points.iter_mut().zip(vel) {
                p[0] += delta * w[0];
                p[1] += delta * w[1];
            }
        }
        for (c, &a0) in self.start_area.iter().enumerate() {
            let a = morph.base.triangle_area(c);
            if a.is_nan() || a <= MIN_AREA_RATIO * a0 {
                return Err(Refused(format!(
                    "the moved mesh tangles: cell {c} keeps {:.3} of its area (region {})",
                    a / a0,
                    morph.base.region_names[morph.base.cell_region[c]]
                )));
            }
        }
        Ok(morph)
    }
}

/// True when parameter `k` of the set moves mesh nodes (a coordinate or fillet radius; the gap
/// moves them by the gap morph instead).
fn moves_nodes(set: &ParameterSet, k: usize) -> bool {
    matches!(
        set.params[k].kind,
        ParamKind::Coordinate | ParamKind::FilletRadius
    )
}

/// Per variable: the node velocity of its coordinates, by the grid-line morph when the
/// polygons are axis-aligned and the variable moves whole lines, else the sum of the set's
/// Laplace-extended fields (see the module docs).
fn node_velocities(
    set: &ParameterSet,
    mesh: &crate::mesh::Mesh,
    vars: &[Variable],
) -> Vec<Option<NodeVelocity>> {
    let polys = super::shape::polygons(set.geometry(), mesh.gap_m);
    let pts = polys.iter().flatten();
    let rmax = pts.clone().map(|p| p[0]).fold(0.0, f64::max);
    let zspan = pts.clone().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max)
        - pts.map(|p| p[1]).fold(f64::INFINITY, f64::min);
    let grid = crate::mesh::velocity::GridMorph::new(mesh, &polys, rmax.max(zspan));
    vars.iter()
        .map(|var| {
            let ks: Vec<usize> = var
                .shape
                .iter()
                .copied()
                .filter(|&k| moves_nodes(set, k))
                .collect();
            if ks.is_empty() {
                return None;
            }
            let vv: Vec<Vec<[f64; 2]>> = polys
                .iter()
                .enumerate()
                .map(|(r, p)| {
                    (0..p.len())
                        .map(|i| {
                            ks.iter().fold([0.0, 0.0], |acc, &k| {
                                let w = set.vertex_velocity[k]
                                    .get(r)
                                    .and_then(|x| x.get(i))
                                    .copied()
                                    .unwrap_or([0.0, 0.0]);
                                [acc[0] + w[0], acc[1] + w[1]]
                            })
                        })
                        .collect()
                })
                .collect();
            if let Some(g) = &grid {
                if let Some((vr, vz)) = g.breakpoint_velocities(&polys, &vv) {
                    return Some((g.velocity(&vr, &vz), "grid lines"));
                }
            }
            let mut sum = vec![[0.0, 0.0]; mesh.points.len()];
            for &k in &ks {
                if let Effect::Nodes(vel) = &set.effects[k] {
                    for (s, w) in sum.iter_mut().zip(vel) {
                        s[0] += w[0];
                        s[1] += w[1];
                    }
                }
            }
            Some((sum, "Laplace extension"))
        })
        .collect()
}

/// The set's parameters the paths move: a path of a tied group brings the group; each once.
pub fn resolve(set: &ParameterSet, paths: &[String]) -> Result<Vec<usize>, crate::Error> {
    let mut out: Vec<usize> = Vec::new();
    for p in paths {
        if let Some(k) = set.params.iter().position(|q| q.paths.contains(p)) {
            let kind = set.params[k].kind;
            if matches!(kind, ParamKind::MuR | ParamKind::PermeabilityFactor) {
                return Err(super::DesignError::Argument {
                    arg: format!("--vary {p}"),
                    problem: "a permeability is not an optimisation variable (vary the geometry, \
                              the gap, the turns or the mechanics)"
                        .into(),
                }
                .into());
            }
            if !out.contains(&k) {
                out.push(k);
            }
        } else if let Some(f) = set.fixed.iter().find(|f| &f.path == p) {
            return Err(super::DesignError::Argument {
                arg: format!("--vary {p}"),
                problem: format!("cannot move on a fixed mesh topology: {}", f.reason),
            }
            .into());
        }
    }
    Ok(out)
}

/// The coil fill constraints of the file's coils with a wire diameter.
fn coil_fill_constraints(input: &DesignInput) -> Vec<CoilFill> {
    input
        .geometry
        .regions
        .iter()
        .enumerate()
        .filter_map(|(k, r)| {
            let d = r.coil.as_ref()?.wire_diameter_m?;
            Some(CoilFill {
                region: k,
                name: r.name.clone(),
                wire_mm: d * 1e3,
            })
        })
        .collect()
}
