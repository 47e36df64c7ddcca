//! One round of the model's refinement: check solves at a point inside every interval not yet
//! estimated ([`check_solves`]), the estimates from them and the intervals to split
//! ([`judge`]), the checks inserted as nodes and the grid completed around them ([`insert`]);
//! at the end each cell's bound from its intervals' estimates ([`cell_bounds`]).

use std::collections::HashMap;

use rayon::prelude::*;

use super::nodes::{gap_field, hermite_field, solve_row, Grid, Job, Node};
use super::{response_err, BuildStats, ResponseSettings, INTERPOLATION_SAFETY};
use crate::fem::problem::Problem;
use crate::fem::response::grid::{split_current, split_gap};
use crate::fem::response::table::{CellBound, TableInterp};
use crate::fem::response::{Response, Value};
use crate::fem::FemError;

/// Key of an interval by its ends' bits.
pub(super) fn key(a: f64, b: f64) -> (u64, u64) {
    (a.to_bits(), b.to_bits())
}

/// The estimates of the intervals checked so far: by (lo, hi) bits, (force, flux) relative.
pub(super) type Estimates = HashMap<(u64, u64), (f64, f64)>;

/// One round's checks: per pending current interval a check current solved on the check rows,
/// and per pending gap interval a check gap solved at the check columns' currents.
pub(super) struct Checks {
    /// Per pending current interval k (index into the grid's currents): the check current.
    currents: Vec<(usize, f64)>,
    /// The rows the current checks were solved on, and their solves (order of `currents`).
    at_rows: Vec<(usize, Vec<Node>)>,
    /// Per pending gap interval j: the check gap and its solves at the check columns.
    rows: Vec<(usize, f64, Vec<Node>)>,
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

/// Solves one round's checks: a row at a round gap inside each pending gap interval (at the
/// check columns' currents, started from the neighbouring rows' fields), and on the check rows
/// a solve at a round current inside each pending current interval (started from the Hermite
/// predictor of the bracketing nodes).
pub(super) fn check_solves(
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
            // when it is inserted (`insert_columns`)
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
pub(super) struct Split {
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
pub(super) fn judge(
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
pub(super) fn insert(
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
    let newton = insert_columns(p, grid, &currents, at_rows, &split, on_solve)?;
    Ok(newton + insert_rows(p, grid, rows, &split, on_solve)?)
}

/// The split current intervals' check currents become columns: every row's check solve, on a
/// bounded row solved again bounded (from its converged field). Returns the Newton steps.
fn insert_columns(
    p: &Problem,
    grid: &mut Grid,
    currents: &[(usize, f64)],
    at_rows: Vec<(usize, Vec<Node>)>,
    split: &Split,
    on_solve: &(dyn Fn() + Sync),
) -> Result<usize, FemError> {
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
    Ok(newton)
}

/// The split gap intervals' check rows become rows, solved at every current they were not
/// checked at (from the neighbouring rows' fields). Returns the Newton steps.
fn insert_rows(
    p: &Problem,
    grid: &mut Grid,
    rows: Vec<(usize, f64, Vec<Node>)>,
    split: &Split,
    on_solve: &(dyn Fn() + Sync),
) -> Result<usize, FemError> {
    let mut newton = 0;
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

/// Per cell: [`INTERPOLATION_SAFETY`] times the estimate of its current interval plus that
/// of its gap interval (an interval never checked, e.g. made by the last round's splits,
/// takes its parent's).
pub(super) fn cell_bounds(grid: &Grid, est_i: &Estimates, est_g: &Estimates) -> Vec<CellBound> {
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
