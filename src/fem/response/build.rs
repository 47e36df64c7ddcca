//! Building the model: the starting nodes solved, then rounds of midpoint checks against
//! direct solves on the same mesh, splitting the intervals whose estimate exceeds the
//! tolerance (module docs of [`super`]). Gap rows are solved in parallel, each row's currents
//! in increasing order from warm starts; the result does not depend on the thread count.

use std::collections::HashMap;

use rayon::prelude::*;
use serde::Serialize;

use super::grid::{split_current, split_gap, Domain};
use super::table::{CellBound, ResponseTable, TableInterp};
use super::{Response, ResponseError, Value};
use crate::fem::api::{Problem, SweepResult};
use crate::fem::engine::SolveReport;
use crate::fem::FemError;

/// Share of a tolerance given to the interpolation (the rest to the discretisation): 1/2.
pub const DEFAULT_INTERPOLATION_SHARE: f64 = 0.5;

/// How the model is sampled.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct ResponseSettings {
    /// Relative interpolation tolerance of force and flux linkage (estimated at the checks).
    pub tolerance: f64,
    /// Most rounds of checks (each splits every interval that fails).
    pub max_rounds: usize,
    /// Most gaps (rows) and most currents (columns) of the node grid.
    pub max_lines: usize,
}

impl ResponseSettings {
    /// Interpolation to `tolerance`, at most 8 rounds and 40 gaps or currents.
    pub fn with_tolerance(tolerance: f64) -> ResponseSettings {
        ResponseSettings {
            tolerance,
            max_rounds: 8,
            max_lines: 40,
        }
    }
}

/// What building the model cost and what it reached.
#[derive(Debug, Clone, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct BuildStats {
    /// The interpolation tolerance asked for (relative).
    pub tolerance: f64,
    /// Every interval's estimate is within the tolerance (false: the round or size limit
    /// stopped the refinement first; the bounds then carry the larger estimates).
    pub tolerance_met: bool,
    /// Rounds of checks.
    pub rounds: usize,
    /// Solves that are nodes of the model.
    pub node_solves: usize,
    /// Check solves that did not become nodes.
    pub check_solves: usize,
    /// Newton steps of all solves.
    pub newton_iterations: usize,
    /// Worst estimated relative interpolation error of the force over the cells.
    pub worst_force_rel: f64,
    /// Worst estimated relative interpolation error of the flux linkage over the cells.
    pub worst_flux_linkage_rel: f64,
    /// Worst relative discretisation bound of a node's force.
    pub worst_force_discretisation_rel: f64,
    /// Worst relative discretisation bound of a node's flux linkage.
    pub worst_flux_linkage_discretisation_rel: f64,
    /// Wall time of the sampling (after the mesh was built), s.
    pub elapsed_s: f64,
}

/// The magnetic model of one design input: the problem it was solved on, the node table with
/// its interpolant, the node solves' reports and what the sampling cost.
#[derive(Serialize)]
pub struct MagneticResponse {
    /// Where it was sampled.
    pub domain: Domain,
    /// The sampling settings.
    pub settings: ResponseSettings,
    /// Nodes, slopes, bounds and cell estimates.
    pub table: ResponseTable,
    /// Sampling statistics.
    pub stats: BuildStats,
    /// The node solves as a sweep (gaps x currents of the table), for tables and plots.
    #[serde(skip)]
    pub sweep: SweepResult,
    #[serde(skip)]
    interp: TableInterp,
    #[serde(skip)]
    problem: Option<Problem>,
    /// The node solves at the domain's required points (gaps x currents of [`Domain`]), with
    /// their fields: field pictures and probes there show the model's own solve.
    #[serde(skip)]
    kept: Vec<crate::fem::Solution>,
}

impl std::fmt::Debug for MagneticResponse {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MagneticResponse")
            .field("domain", &self.domain)
            .field("stats", &self.stats)
            .finish()
    }
}

/// One solved point: its report, field and tangent, and (at I = 0) lim F / I^2.
struct Node {
    report: SolveReport,
    a: Vec<f64>,
    da: Vec<f64>,
    k0: f64,
}

/// The node grid during sampling: `rows[ig][ic]`.
struct Grid {
    /// The domain's required gaps: their rows are solved bounded.
    required: Vec<f64>,
    /// The problem has a fine level: the other rows' nodes take the relative bound of the
    /// nearest required row ([`Grid::node_bounds`]).
    borrow: bool,
    gaps: Vec<f64>,
    currents: Vec<f64>,
    rows: Vec<Vec<Node>>,
}

/// A solve to make: at `current`, from `start` (a nodal field) or the previous solve's tangent.
type Job = (f64, Option<Vec<f64>>);

/// Solves the jobs at one gap in increasing |I|, each without a start continued from the
/// previous (first-order predictor A + dI dA/dI). `bounded`: through the problem's own solve,
/// so that with a fine level (an adapted problem) each node carries its two-level bound;
/// otherwise the coarse solve alone (module docs of [`super`]: which rows are bounded).
fn solve_row(
    p: &Problem,
    gap: f64,
    mut jobs: Vec<Job>,
    bounded: bool,
) -> Result<Vec<Node>, FemError> {
    enum State {
        Bounded(Box<crate::fem::api::AtGap>),
        Coarse(Box<(crate::fem::Prepared, crate::fem::system::LinearSolver)>),
    }
    let mut state = if bounded {
        State::Bounded(Box::new(p.at_gap(gap)?))
    } else {
        let mesh = p.morph.at_gap(gap)?;
        State::Coarse(Box::new((
            p.engine.prepare(&mesh)?,
            p.engine.linear_solver(),
        )))
    };
    let mut order: Vec<usize> = (0..jobs.len()).collect();
    order.sort_by(|&a, &b| jobs[a].0.total_cmp(&jobs[b].0));
    let mut out: Vec<Option<Node>> = (0..jobs.len()).map(|_| None).collect();
    let mut prev: Option<(f64, Vec<f64>, Vec<f64>)> = None;
    for k in order {
        let (i, start) = (jobs[k].0, jobs[k].1.take());
        let start = start.or_else(|| {
            prev.as_ref()
                .map(|(ip, a, d)| a.iter().zip(d).map(|(a, d)| a + (i - ip) * d).collect())
        });
        let (s, prep) = match &mut state {
            State::Bounded(at) => (p.solve_point(at, i, start.as_deref())?, &at.prep),
            State::Coarse(c) => {
                let (prep, ls) = &mut **c;
                (p.engine.solve(prep, i, start.as_deref(), ls)?, &*prep)
            }
        };
        let k0 = if i == 0.0 {
            force_per_a2_at_zero(p, prep, &s.da_di)
        } else {
            0.0
        };
        prev = Some((i, s.a_phi.clone(), s.da_di.clone()));
        out[k] = Some(Node {
            report: s.report,
            a: s.a_phi,
            da: s.da_di,
            k0,
        });
    }
    Ok(out.into_iter().flatten().collect())
}

/// Scale of the field dA/dI (per ampere) at which the force is evaluated for lim F / I^2: far
/// inside the linear start of every B-H curve (|B| ~ 1e-8 T), where F is quadratic in A.
const SMALL_CURRENT_A: f64 = 1e-9;

/// lim F / I^2 at I -> 0, N/A^2: the force of the field I dA/dI at a small current, over
/// I^2. (Not the force of dA/dI itself: the gap-velocity field can reach into a nonlinear
/// region, where F(A) is quadratic only at small |B|.)
fn force_per_a2_at_zero(p: &Problem, prep: &crate::fem::Prepared, da_di: &[f64]) -> f64 {
    let e = SMALL_CURRENT_A;
    let a: Vec<f64> = da_di.iter().map(|x| e * x).collect();
    p.engine.forces(prep, &a).0 / (e * e)
}

/// The cubic Hermite predictor in I of the field between two solved currents.
fn hermite_field(lo: &Node, hi: &Node, i: f64) -> Vec<f64> {
    let (i0, i1) = (lo.report.current_a, hi.report.current_a);
    let h = i1 - i0;
    let s = (i - i0) / h;
    let (s2, s3) = (s * s, s * s * s);
    let (h00, h10, h01, h11) = (
        2.0 * s3 - 3.0 * s2 + 1.0,
        s3 - 2.0 * s2 + s,
        -2.0 * s3 + 3.0 * s2,
        s3 - s2,
    );
    (0..lo.a.len())
        .map(|n| h00 * lo.a[n] + h10 * h * lo.da[n] + h01 * hi.a[n] + h11 * h * hi.da[n])
        .collect()
}

/// The field interpolated in ln g between two rows' solves at one current.
fn gap_field(lo: &Node, hi: &Node, g: f64) -> Vec<f64> {
    let (g0, g1) = (lo.report.gap_m.ln(), hi.report.gap_m.ln());
    let w = (g.ln() - g0) / (g1 - g0);
    lo.a.iter()
        .zip(&hi.a)
        .map(|(a, b)| (1.0 - w) * a + w * b)
        .collect()
}

/// The interpolation error estimate of an interval: the relative differences (force, flux
/// linkage) at the check point, scaled to the interval's worst point by the cubic error shape
/// (at relative position `s`: 1/16 over s^2 (1 - s)^2).
fn scaled(e: (f64, f64), s: f64) -> (f64, f64) {
    let f = 0.0625 / (s * s * (1.0 - s) * (1.0 - s));
    (e.0 * f, e.1 * f)
}

fn rel(a: f64, b: f64) -> f64 {
    if b != 0.0 {
        ((a - b) / b).abs()
    } else {
        (a - b).abs()
    }
}

impl Grid {
    /// Whether the row at `gap` is solved bounded (a required gap of the domain).
    fn bounded(&self, gap: f64) -> bool {
        self.required.contains(&gap)
    }

    /// Per node (row-major): the discretisation bounds (force N, flux linkage Wb). A bounded
    /// row's nodes carry their own; with [`Grid::borrow`], a node of another row takes the
    /// larger of the worst relative bounds (over the row's currents) of the two required rows
    /// that bracket it, times its own values. (On geometries/prototype.toml this is at or above
    /// every node's own two-level bound: module docs of [`super`].)
    fn node_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        let own = |n: &Node| {
            let b = n.report.error_bound();
            (b.force_n, b.flux_linkage_wb)
        };
        let rel = |b: f64, v: f64| if v != 0.0 { (b / v).abs() } else { 0.0 };
        let worst = |ig: usize| {
            self.rows[ig].iter().fold((0.0f64, 0.0f64), |w, n| {
                let (bf, bl) = own(n);
                (
                    w.0.max(rel(bf, n.report.force_n)),
                    w.1.max(rel(bl, n.report.flux_linkage_wb)),
                )
            })
        };
        let donors: Vec<usize> = (0..self.gaps.len())
            .filter(|&ig| self.bounded(self.gaps[ig]))
            .collect();
        let (mut fb, mut lb) = (Vec::new(), Vec::new());
        for (ig, row) in self.rows.iter().enumerate() {
            let borrowed = (self.borrow && !self.bounded(self.gaps[ig])).then(|| {
                let below = donors.iter().rev().find(|&&d| d < ig);
                let above = donors.iter().find(|&&d| d > ig);
                below
                    .into_iter()
                    .chain(above)
                    .map(|&d| worst(d))
                    .fold((0.0f64, 0.0f64), |a, b| (a.0.max(b.0), a.1.max(b.1)))
            });
            for n in row {
                let (f, l) = match borrowed {
                    Some((rf, rl)) => (
                        rf * n.report.force_n.abs(),
                        rl * n.report.flux_linkage_wb.abs(),
                    ),
                    None => own(n),
                };
                fb.push(f);
                lb.push(l);
            }
        }
        (fb, lb)
    }

    fn table(&self, cells: &[CellBound]) -> ResponseTable {
        let (ng, nc) = (self.gaps.len(), self.currents.len());
        let all = |f: &dyn Fn(&Node) -> f64| -> Vec<f64> {
            self.rows.iter().flat_map(|r| r.iter().map(f)).collect()
        };
        let (force_bound_n, flux_linkage_bound_wb) = self.node_bounds();
        ResponseTable {
            gaps_m: self.gaps.clone(),
            currents_a: self.currents.clone(),
            force_n: all(&|n| n.report.force_n),
            force_di_n_per_a: all(&|n| n.report.force_di_n_per_a),
            force_per_a2_at_zero: self.rows.iter().map(|r| r[0].k0).collect(),
            flux_linkage_wb: all(&|n| n.report.flux_linkage_wb),
            flux_linkage_di_h: all(&|n| n.report.incremental_inductance_h),
            force_bound_n,
            flux_linkage_bound_wb,
            cells: if cells.len() == (ng - 1) * (nc - 1) {
                cells.to_vec()
            } else {
                vec![CellBound::default(); (ng - 1) * (nc - 1)]
            },
        }
    }

    fn interp(&self) -> Result<TableInterp, FemError> {
        self.table(&[]).interpolant().map_err(response_err)
    }
}

fn response_err(e: ResponseError) -> FemError {
    FemError::Mesh(format!("magnetic model: {e}"))
}

/// Key of an interval by its ends' bits.
fn key(a: f64, b: f64) -> (u64, u64) {
    (a.to_bits(), b.to_bits())
}

/// The estimates of the intervals checked so far: by (lo, hi) bits, (force, flux) relative.
type Estimates = HashMap<(u64, u64), (f64, f64)>;

/// One round's checks: per pending current interval a check current solved on the check rows,
/// and per pending gap interval a check gap solved at the check columns' currents.
struct Checks {
    /// Per pending current interval k (index into the grid's currents): the check current.
    currents: Vec<(usize, f64)>,
    /// The rows the current checks were solved on, and their solves (order of `currents`).
    at_rows: Vec<(usize, Vec<Node>)>,
    /// Per pending gap interval j: the check gap and its solves at the check columns.
    rows: Vec<(usize, f64, Vec<Node>)>,
}

impl MagneticResponse {
    /// Samples the response of `problem` over `domain` to `settings` (see the module docs of
    /// [`super`]). `on_solve` is called after every solve (from any thread).
    pub fn build(
        problem: Problem,
        domain: &Domain,
        settings: &ResponseSettings,
        on_solve: &(dyn Fn() + Sync),
    ) -> Result<MagneticResponse, FemError> {
        let t0 = std::time::Instant::now();
        for &g in [domain.gaps_m[0], domain.gaps_m[domain.gaps_m.len() - 1]].iter() {
            problem.morph.check_gap(g)?;
        }
        let (gaps, currents) = domain.start_nodes();
        let mut stats = BuildStats {
            tolerance: settings.tolerance,
            ..Default::default()
        };
        let rows: Vec<Result<Vec<Node>, FemError>> = gaps
            .par_iter()
            .map(|&g| {
                let jobs = currents.iter().map(|&i| (i, None)).collect();
                let r = solve_row(&problem, g, jobs, domain.gaps_m.contains(&g));
                for _ in &currents {
                    on_solve();
                }
                r
            })
            .collect();
        let mut grid = Grid {
            required: domain.gaps_m.clone(),
            borrow: problem.fine.is_some(),
            gaps,
            currents,
            rows: rows.into_iter().collect::<Result<_, _>>()?,
        };
        stats.newton_iterations = grid
            .rows
            .iter()
            .flatten()
            .map(|n| n.report.newton_iterations)
            .sum();
        let (mut est_i, mut est_g) = (Estimates::new(), Estimates::new());
        for round in 0..settings.max_rounds {
            let pending_i: Vec<usize> = (0..grid.currents.len() - 1)
                .filter(|&k| !est_i.contains_key(&key(grid.currents[k], grid.currents[k + 1])))
                .collect();
            let pending_g: Vec<usize> = (0..grid.gaps.len() - 1)
                .filter(|&j| !est_g.contains_key(&key(grid.gaps[j], grid.gaps[j + 1])))
                .collect();
            if pending_i.is_empty() && pending_g.is_empty() {
                break;
            }
            stats.rounds = round + 1;
            let checks = check_solves(&problem, &grid, &pending_i, &pending_g, on_solve)?;
            let split = judge(&grid, &checks, settings, &mut est_i, &mut est_g, &mut stats)?;
            stats.newton_iterations += insert(&problem, &mut grid, checks, split, on_solve)?;
        }
        // met: every interval of the final grid was checked and is within the tolerance
        let within = |est: &Estimates, x: &[f64]| {
            x.windows(2).all(|w| {
                est.get(&key(w[0], w[1]))
                    .is_some_and(|e| e.0 <= settings.tolerance && e.1 <= settings.tolerance)
            })
        };
        stats.tolerance_met = within(&est_i, &grid.currents) && within(&est_g, &grid.gaps);
        let cells = cell_bounds(&grid, &est_i, &est_g);
        let table = grid.table(&cells);
        let interp = table.clone().interpolant().map_err(response_err)?;
        let (wf, wl) = (
            cells.iter().map(|c| c.force_rel).fold(0.0f64, f64::max),
            cells
                .iter()
                .map(|c| c.flux_linkage_rel)
                .fold(0.0f64, f64::max),
        );
        stats.worst_force_rel = wf;
        stats.worst_flux_linkage_rel = wl;
        let reports: Vec<SolveReport> = grid
            .rows
            .iter()
            .flat_map(|r| r.iter().map(|n| n.report.clone()))
            .collect();
        let kept = grid
            .rows
            .iter_mut()
            .flatten()
            .filter(|n| {
                domain.gaps_m.contains(&n.report.gap_m)
                    && domain.currents_a.contains(&n.report.current_a)
            })
            .map(|n| crate::fem::Solution {
                report: n.report.clone(),
                a_phi: std::mem::take(&mut n.a),
                da_di: std::mem::take(&mut n.da),
                cell_indicator: Vec::new(),
                fine: None,
            })
            .collect();
        (
            stats.worst_force_discretisation_rel,
            stats.worst_flux_linkage_discretisation_rel,
        ) = table.worst_discretisation_rel();
        stats.node_solves = reports.len();
        stats.elapsed_s = t0.elapsed().as_secs_f64();
        if std::env::var_os("STIFFACT_MODEL_DEBUG").is_some() {
            let (mut nt, mut ti, mut tf, mut to, mut te, mut n) = (0.0, 0.0, 0.0, 0.0, 0.0, 0);
            for r in &reports {
                nt += r.newton.timing.total_s;
                ti += r.timing.incremental_s;
                tf += r.timing.forces_s;
                to += r.timing.other_post_s;
                te += r.timing.estimate_s;
                n += 1;
            }
            eprintln!("{n} node solves: newton {nt:.3} s, incremental {ti:.3}, forces {tf:.3}, other {to:.3}, estimate {te:.3}");
        }
        let sweep = SweepResult {
            gaps_m: grid.gaps.clone(),
            currents_a: grid.currents.clone(),
            points: reports,
            nodes: problem.nodes(),
            adaptation: problem.adaptation.clone(),
            order: problem.settings.order,
            elapsed_s: stats.elapsed_s,
        };
        Ok(MagneticResponse {
            domain: domain.clone(),
            settings: *settings,
            table,
            stats,
            sweep,
            interp,
            problem: Some(problem),
            kept,
        })
    }

    /// The model's own solve at a required point of its domain (bitwise the node), with its
    /// mesh: None elsewhere.
    pub fn node_solve(
        &self,
        gap_m: f64,
        current_a: f64,
    ) -> Option<Result<crate::fem::Solved, FemError>> {
        let s = self
            .kept
            .iter()
            .find(|s| s.report.gap_m == gap_m && s.report.current_a == current_a)?;
        let p = self.problem.as_ref()?;
        Some(
            p.morph
                .at_gap(gap_m)
                .map_err(FemError::from)
                .map(|mesh| crate::fem::Solved {
                    mesh,
                    solution: s.clone(),
                }),
        )
    }

    /// The problem (mesh and engine) the model was solved on.
    pub fn problem(&self) -> Option<&Problem> {
        self.problem.as_ref()
    }

    /// The interpolant of the node table.
    pub fn interpolant(&self) -> &TableInterp {
        &self.interp
    }
}

/// Solves one round's checks: a row at a round gap inside each pending gap interval (at the
/// check columns' currents, started from the neighbouring rows' fields), and on the check rows
/// a solve at a round current inside each pending current interval (started from the Hermite
/// predictor of the bracketing nodes).
fn check_solves(
    p: &Problem,
    grid: &Grid,
    pending_i: &[usize],
    pending_g: &[usize],
    on_solve: &(dyn Fn() + Sync),
) -> Result<Checks, FemError> {
    let currents: Vec<(usize, f64)> = pending_i
        .iter()
        .map(|&k| (k, split_current(grid.currents[k], grid.currents[k + 1])))
        .collect();
    enum Task {
        Row(usize),
        NewRow(usize, f64),
    }
    let mut tasks: Vec<Task> = Vec::new();
    if !currents.is_empty() {
        tasks.extend((0..grid.gaps.len()).map(Task::Row));
    }
    tasks.extend(
        pending_g
            .iter()
            .map(|&j| Task::NewRow(j, split_gap(grid.gaps[j], grid.gaps[j + 1]))),
    );
    let cols: Vec<usize> = (0..grid.currents.len()).collect();
    let done: Vec<Result<Vec<Node>, FemError>> = tasks
        .par_iter()
        .map(|t| {
            let (gap, jobs): (f64, Vec<Job>) = match *t {
                Task::Row(ig) => (
                    grid.gaps[ig],
                    currents
                        .iter()
                        .map(|&(k, i)| {
                            let r = &grid.rows[ig];
                            (i, Some(hermite_field(&r[k], &r[k + 1], i)))
                        })
                        .collect(),
                ),
                Task::NewRow(j, g) => (
                    g,
                    cols.iter()
                        .map(|&ic| {
                            let (lo, hi) = (&grid.rows[j][ic], &grid.rows[j + 1][ic]);
                            (grid.currents[ic], Some(gap_field(lo, hi, g)))
                        })
                        .collect(),
                ),
            };
            let n = jobs.len();
            // coarse: a check that becomes a node of a bounded row is solved again bounded
            // when it is inserted (`insert`)
            let r = solve_row(p, gap, jobs, false);
            for _ in 0..n {
                on_solve();
            }
            r
        })
        .collect();
    let mut at_rows = Vec::new();
    let mut rows = Vec::new();
    for (t, r) in tasks.iter().zip(done) {
        let nodes = r?;
        match *t {
            Task::Row(ig) => at_rows.push((ig, nodes)),
            Task::NewRow(j, g) => rows.push((j, g, nodes)),
        }
    }
    Ok(Checks {
        currents,
        at_rows,
        rows,
    })
}

/// Which intervals to split: current intervals (index k) and gap intervals (index j).
struct Split {
    currents: Vec<usize>,
    gaps: Vec<usize>,
}

/// The interpolant's relative errors (force, flux linkage) at the solved `node`; at I = 0 of
/// lim F / I^2 and d lambda / dI (evaluated at a current 1e-6 of the first node current).
fn node_error(m: &TableInterp, node: &Node, first_current: f64) -> Result<(f64, f64), FemError> {
    let (g, i) = (node.report.gap_m, node.report.current_a);
    if i == 0.0 {
        let e = 1e-6 * first_current;
        let f = m.force(g, e).map_err(response_err)?.value / (e * e);
        let l = m.flux_linkage(g, e).map_err(response_err)?.value / e;
        return Ok((
            rel(f, node.k0),
            rel(l, node.report.incremental_inductance_h),
        ));
    }
    let f: Value = m.force(g, i).map_err(response_err)?;
    let l: Value = m.flux_linkage(g, i).map_err(response_err)?;
    Ok((
        rel(f.value, node.report.force_n),
        rel(l.value, node.report.flux_linkage_wb),
    ))
}

/// Estimates every checked interval (the worst over its rows or columns) and picks those to
/// split: above the tolerance, within the size limit.
fn judge(
    grid: &Grid,
    checks: &Checks,
    settings: &ResponseSettings,
    est_i: &mut Estimates,
    est_g: &mut Estimates,
    stats: &mut BuildStats,
) -> Result<Split, FemError> {
    let m = grid.interp()?;
    let tol = settings.tolerance;
    let first = grid.currents[1];
    let mut split = Split {
        currents: Vec::new(),
        gaps: Vec::new(),
    };
    for (c, &(k, i)) in checks.currents.iter().enumerate() {
        let (a, b) = (grid.currents[k], grid.currents[k + 1]);
        let mut worst = (0.0f64, 0.0f64);
        for (_, row) in &checks.at_rows {
            let e = scaled(node_error(&m, &row[c], first)?, (i - a) / (b - a));
            worst = (worst.0.max(e.0), worst.1.max(e.1));
        }
        if std::env::var_os("STIFFACT_MODEL_DEBUG").is_some() {
            eprintln!("I [{a}, {b}] at {i}: {worst:?}");
        }
        est_i.insert(key(a, b), worst);
        if (worst.0 > tol || worst.1 > tol) && grid.currents.len() < settings.max_lines {
            split.currents.push(k);
        }
    }
    for (j, g, nodes) in &checks.rows {
        let (a, b) = (grid.gaps[*j], grid.gaps[j + 1]);
        let s = (g.ln() - a.ln()) / (b.ln() - a.ln());
        let mut worst = (0.0f64, 0.0f64);
        for n in nodes {
            let e = scaled(node_error(&m, n, first)?, s);
            worst = (worst.0.max(e.0), worst.1.max(e.1));
        }
        if std::env::var_os("STIFFACT_MODEL_DEBUG").is_some() {
            let per: Vec<String> = nodes
                .iter()
                .map(|n| {
                    let e = node_error(&m, n, first).unwrap_or((f64::NAN, f64::NAN));
                    format!("{:.0e}/{:.0e}", e.0, e.1)
                })
                .collect();
            eprintln!(
                "g [{}, {}] at {}: {worst:?} {}",
                a * 1e6,
                b * 1e6,
                g * 1e6,
                per.join(" ")
            );
        }
        est_g.insert(key(a, b), worst);
        if (worst.0 > tol || worst.1 > tol) && grid.gaps.len() < settings.max_lines {
            split.gaps.push(*j);
        }
    }
    // the checks of the intervals split become nodes; the others were extra solves
    let per_row = checks.rows.first().map_or(0, |r| r.2.len());
    let per_col = checks.at_rows.len();
    let kept = split.gaps.len() * per_row + split.currents.len() * per_col;
    let made = checks.rows.len() * per_row + checks.currents.len() * per_col;
    stats.check_solves += made - kept;
    let extra: usize = checks
        .rows
        .iter()
        .flat_map(|r| r.2.iter())
        .chain(checks.at_rows.iter().flat_map(|r| r.1.iter()))
        .map(|n| n.report.newton_iterations)
        .sum();
    stats.newton_iterations += extra;
    Ok(split)
}

/// Inserts the split intervals' checks as nodes and completes them: a new current column's
/// checks on a bounded row are solved again bounded, a new gap row is solved at every current
/// it was not checked at (the new columns included). Returns the Newton steps of those solves.
fn insert(
    p: &Problem,
    grid: &mut Grid,
    checks: Checks,
    split: Split,
    on_solve: &(dyn Fn() + Sync),
) -> Result<usize, FemError> {
    let Checks {
        currents,
        at_rows,
        rows,
    } = checks;
    let new_cols: Vec<(usize, f64)> = currents
        .iter()
        .enumerate()
        .filter(|(_, (k, _))| split.currents.contains(k))
        .map(|(c, &(_, i))| (c, i))
        .collect();
    // the new columns on every row (each row is a check row); on a bounded row the kept
    // checks are solved again bounded, from their converged fields (the same solution, now
    // with its two-level bound)
    let grid_ref = &*grid;
    type Row = Result<(usize, Vec<Option<Node>>, usize), FemError>;
    let rows_done: Vec<Row> = at_rows
        .into_par_iter()
        .map(|(ig, r)| {
            let g = grid_ref.gaps[ig];
            let mut r: Vec<Option<Node>> = r.into_iter().map(Some).collect();
            if new_cols.is_empty() || !grid_ref.bounded(g) {
                return Ok((ig, r, 0));
            }
            let jobs: Vec<Job> = new_cols
                .iter()
                .map(|&(c, i)| (i, r[c].as_ref().map(|n| n.a.clone())))
                .collect();
            let n = jobs.len();
            let redone = solve_row(p, g, jobs, true)?;
            for _ in 0..n {
                on_solve();
            }
            let steps = redone.iter().map(|m| m.report.newton_iterations).sum();
            for (&(c, _), node) in new_cols.iter().zip(redone) {
                r[c] = Some(node);
            }
            Ok((ig, r, steps))
        })
        .collect();
    let mut newton = 0;
    let mut checked: HashMap<usize, Vec<Option<Node>>> = HashMap::new();
    for r in rows_done {
        let (ig, r, steps) = r?;
        newton += steps;
        checked.insert(ig, r);
    }
    for (ig, row) in grid.rows.iter_mut().enumerate() {
        for &(c, _) in &new_cols {
            if let Some(n) = checked.get_mut(&ig).and_then(|r| r[c].take()) {
                let pos = row.partition_point(|x| x.report.current_a < n.report.current_a);
                row.insert(pos, n);
            }
        }
    }
    for &(_, i) in &new_cols {
        let pos = grid.currents.partition_point(|x| *x < i);
        grid.currents.insert(pos, i);
    }
    // the new rows at every current they lack, from the neighbouring rows' fields
    let new_rows: Vec<(usize, f64, Vec<Node>)> = rows
        .into_iter()
        .filter(|(j, _, _)| split.gaps.contains(j))
        .collect();
    let grid_ref = &*grid;
    // per new row: its gap, its nodes and the solves it took
    type Added = Result<(f64, Vec<Node>, usize), FemError>;
    let added: Vec<Added> = new_rows
        .into_par_iter()
        .map(|(j, g, mut nodes)| {
            let jobs: Vec<Job> = (0..grid_ref.currents.len())
                .filter(|&ic| {
                    let i = grid_ref.currents[ic];
                    !nodes.iter().any(|n| n.report.current_a == i)
                })
                .map(|ic| {
                    let (lo, hi) = (&grid_ref.rows[j][ic], &grid_ref.rows[j + 1][ic]);
                    (grid_ref.currents[ic], Some(gap_field(lo, hi, g)))
                })
                .collect();
            let n = jobs.len();
            let more = solve_row(p, g, jobs, grid_ref.bounded(g))?;
            for _ in 0..n {
                on_solve();
            }
            let newton = more.iter().map(|m| m.report.newton_iterations).sum();
            for m in more {
                let pos = nodes.partition_point(|x| x.report.current_a < m.report.current_a);
                nodes.insert(pos, m);
            }
            Ok((g, nodes, newton))
        })
        .collect();
    for r in added {
        let (g, nodes, n) = r?;
        newton += n;
        let pos = grid.gaps.partition_point(|x| *x < g);
        grid.gaps.insert(pos, g);
        grid.rows.insert(pos, nodes);
    }
    Ok(newton)
}

/// Factor on a cell's interpolation estimate in its bound. An interval is checked at one point
/// and the difference scaled to the interval's peak by the error shape of cubic Hermite
/// interpolation; the gap spline's error is not exactly of that shape, and the cell's error
/// is of both directions at once. Measured (`the_model_is_within_its_interpolation_estimate_of_direct_solves_at_random_points`,
/// 50 random points, error / unscaled estimate): at most 0.91 on the coarse prototype,
/// 0.71 on geometries/prototype.toml and 1.09 on geometries/prototype-calibrated.toml (a
/// point at 13.5 um between gap nodes 12.4 and 15 um, whose check at 14 um scaled to 2.4e-4
/// against 2.6e-4 on the columns). 1.5 keeps every measured point inside its bound.
pub const INTERPOLATION_SAFETY: f64 = 1.5;

/// Per cell: [`INTERPOLATION_SAFETY`] times the estimate of its current interval plus that
/// of its gap interval (an interval never checked, e.g. made by the last round's splits,
/// takes its parent's).
fn cell_bounds(grid: &Grid, est_i: &Estimates, est_g: &Estimates) -> Vec<CellBound> {
    let lookup = |est: &Estimates, a: f64, b: f64| -> (f64, f64) {
        if let Some(e) = est.get(&key(a, b)) {
            return *e;
        }
        // the smallest checked interval containing [a, b]
        est.iter()
            .filter(|((lo, hi), _)| f64::from_bits(*lo) <= a && f64::from_bits(*hi) >= b)
            .min_by(|x, y| {
                let w = |k: &(u64, u64)| f64::from_bits(k.1) - f64::from_bits(k.0);
                w(x.0).total_cmp(&w(y.0))
            })
            .map_or((0.0, 0.0), |(_, e)| *e)
    };
    let (ng, nc) = (grid.gaps.len(), grid.currents.len());
    let mut cells = Vec::with_capacity((ng - 1) * (nc - 1));
    for j in 0..ng - 1 {
        let eg = lookup(est_g, grid.gaps[j], grid.gaps[j + 1]);
        for k in 0..nc - 1 {
            let ei = lookup(est_i, grid.currents[k], grid.currents[k + 1]);
            cells.push(CellBound {
                force_rel: INTERPOLATION_SAFETY * (eg.0 + ei.0),
                flux_linkage_rel: INTERPOLATION_SAFETY * (eg.1 + ei.1),
            });
        }
    }
    cells
}

impl Response for MagneticResponse {
    fn force(&self, gap_m: f64, current_a: f64) -> Result<Value, ResponseError> {
        self.interp.force(gap_m, current_a)
    }

    fn flux_linkage(&self, gap_m: f64, current_a: f64) -> Result<Value, ResponseError> {
        self.interp.flux_linkage(gap_m, current_a)
    }

    fn gap_range_m(&self) -> (f64, f64) {
        self.interp.gap_range_m()
    }

    fn max_current_a(&self) -> f64 {
        self.interp.max_current_a()
    }

    fn worst_relative_bounds(&self) -> (f64, f64) {
        self.interp.worst_relative_bounds()
    }

    fn force_at_point(&self, gap_m: f64, current_a: f64) -> Result<Value, ResponseError> {
        if self.interp.contains(gap_m, current_a) {
            return self.force(gap_m, current_a);
        }
        let p = self.problem.as_ref().ok_or_else(|| {
            ResponseError::Solve("the model's mesh is not at hand (a stored model)".into())
        })?;
        let s = p
            .solve(gap_m, current_a)
            .map_err(|e| ResponseError::Solve(e.to_string()))?;
        let r = &s.solution.report;
        Ok(Value {
            value: r.force_n,
            d_gap_per_m: f64::NAN,
            d_current_per_a: r.force_di_n_per_a,
            bound: r.error_bound().force_n,
        })
    }
}

#[cfg(test)]
mod tests {
    use crate::fem::testmesh::PotCoreMesh;
    use crate::fem::tests::{pot_engine, reference_steel};
    use crate::mesh::Order;

    #[test]
    fn current_slopes_from_the_tangent_are_central_differences_of_direct_solves() {
        let c = PotCoreMesh {
            h_device_m: 0.8e-3,
            ..Default::default()
        };
        let (eng, m) = pot_engine(Order::Quadratic, 50e-6, reference_steel(), &c);
        let prep = eng.prepare(&m).unwrap();
        let mut ls = eng.linear_solver();
        let mut at = |i: f64| eng.solve(&prep, i, None, &mut ls).unwrap();
        for i in [0.1, 0.3, 0.6] {
            let s = at(i);
            let h = 1e-4 * i;
            let (p, q) = (at(i + h).report, at(i - h).report);
            let fd_f = (p.force_n - q.force_n) / (2.0 * h);
            let fd_l = (p.flux_linkage_wb - q.flux_linkage_wb) / (2.0 * h);
            let r = &s.report;
            eprintln!(
                "I {i}: dF/dI {} vs {fd_f}, dl/dI {} vs {fd_l}",
                r.force_di_n_per_a, r.incremental_inductance_h
            );
            assert!((r.force_di_n_per_a / fd_f - 1.0).abs() < 1e-5, "{i}");
            assert!(
                (r.incremental_inductance_h / fd_l - 1.0).abs() < 1e-5,
                "{i}"
            );
        }
        // at I = 0: dF/dI = 0 and lim F / I^2 = F(I dA/dI) / I^2 at a small I
        let s0 = at(0.0);
        assert_eq!(s0.report.force_di_n_per_a, 0.0);
        let e = super::SMALL_CURRENT_A;
        let a: Vec<f64> = s0.da_di.iter().map(|x| e * x).collect();
        let k0 = eng.forces(&prep, &a).0 / (e * e);
        let i = 1e-4;
        let k = at(i).report.force_n / (i * i);
        eprintln!("k0 {k0} vs F/I^2 at {i} A: {k}");
        assert!((k0 / k - 1.0).abs() < 1e-4);
    }
}

#[cfg(test)]
mod borrowed_bounds {
    use super::*;
    use crate::fem::response::grid::Domain;
    use crate::fem::FemSettings;
    use crate::geometry::{Geometry, MeshScale};

    const REFERENCE: &str = include_str!("../../../geometries/reference.toml");

    /// The model of reference.toml on a coarse mesh (sizes x 4) with the fine level, sampled
    /// with `gaps` required.
    fn model(gaps: &[f64]) -> MagneticResponse {
        let geom = Geometry::from_str(REFERENCE, "geometries/reference.toml").unwrap();
        let settings = FemSettings {
            mesh_scale: MeshScale::new(4.0).unwrap(),
            ..Default::default()
        };
        let p = Problem::new(&geom, &settings, gaps[0])
            .unwrap()
            .bounded()
            .unwrap();
        let domain = Domain::new(gaps, &[0.0, 0.3]).unwrap();
        let s = ResponseSettings {
            max_rounds: 1,
            ..ResponseSettings::with_tolerance(1e-2)
        };
        MagneticResponse::build(p, &domain, &s, &|| ()).unwrap()
    }

    #[test]
    fn a_row_between_bounded_rows_borrows_a_relative_bound_at_or_above_its_own() {
        let sparse = model(&[20e-6, 100e-6]);
        let t = &sparse.table;
        assert!(t.gaps_m.len() > 2, "rows were inserted: {:?}", t.gaps_m);
        // the same rows all required: every node carries its own two-level bound
        let dense = model(&t.gaps_m);
        let d = &dense.table;
        let (mut compared, mut worst) = (0, f64::INFINITY);
        for (ig, g) in t.gaps_m.iter().enumerate() {
            for (ic, i) in t.currents_a.iter().enumerate() {
                let (Some(jg), Some(jc)) = (
                    d.gaps_m.iter().position(|x| x == g),
                    d.currents_a.iter().position(|x| x == i),
                ) else {
                    continue;
                };
                let (n, m) = (ig * t.currents_a.len() + ic, jg * d.currents_a.len() + jc);
                if *i == 0.0 || t.gaps_m[0] == *g || t.gaps_m[t.gaps_m.len() - 1] == *g {
                    continue;
                }
                // the same node to the Newton tolerance, far below its bound (the starts differ)
                let same = (t.force_n[n] / d.force_n[m] - 1.0).abs();
                assert!(same < 1e-5, "same solve at {g} m, {i} A: {same:e}");
                assert!(d.force_bound_n[m] > 0.0 && d.flux_linkage_bound_wb[m] > 0.0);
                let rf = t.force_bound_n[n] / d.force_bound_n[m];
                let rl = t.flux_linkage_bound_wb[n] / d.flux_linkage_bound_wb[m];
                worst = worst.min(rf).min(rl);
                compared += 1;
            }
        }
        eprintln!("{compared} nodes, smallest borrowed / own bound {worst:.3}");
        assert!(compared >= 3, "{compared}");
        assert!(
            worst >= 1.0,
            "a borrowed bound below the node's own: {worst}"
        );
    }
}
