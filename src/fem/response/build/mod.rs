//! Building the model: the starting nodes solved, then rounds of midpoint checks against
//! direct solves on the same mesh, splitting the intervals whose estimate exceeds the
//! tolerance (module docs of [`super`]). Gap rows are solved in parallel, each row's currents
//! in increasing order from warm starts; the result does not depend on the thread count.

mod nodes;
mod rounds;

use rayon::prelude::*;
use serde::Serialize;

use super::grid::Domain;
use super::table::{ResponseTable, TableInterp};
use super::{Response, ResponseError, Value};
use crate::fem::engine::SolveReport;
use crate::fem::problem::{Problem, SweepResult};
use crate::fem::FemError;
use nodes::{solve_row, Grid, Node};
use rounds::{cell_bounds, check_solves, insert, judge, key, Estimates};

/// Share of a tolerance given to the interpolation (the rest to the discretisation): 1/2.
pub const DEFAULT_INTERPOLATION_SHARE: f64 = 0.5;

/// Factor on a cell's interpolation estimate in its bound. An interval is checked at one point
/// and the difference scaled to the interval's peak by the error shape of cubic Hermite
/// interpolation; the gap spline's error is not exactly of that shape, and the cell's error
/// is of both directions at once. Measured (`the_model_is_within_its_interpolation_estimate_of_direct_solves_at_random_points`,
/// 50 random points, error / unscaled estimate): at most 0.91 on the coarse prototype,
/// 0.71 on geometries/prototype.toml and 1.09 on geometries/prototype-calibrated.toml (a
/// point at 13.5 um between gap nodes 12.4 and 15 um, whose check at 14 um scaled to 2.4e-4
/// against 2.6e-4 on the columns). 1.5 keeps every measured point inside its bound.
pub const INTERPOLATION_SAFETY: f64 = 1.5;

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

fn response_err(e: ResponseError) -> FemError {
    FemError::Mesh(format!("magnetic model: {e}"))
}

impl MagneticResponse {
    /// Samples the response of `problem` over `domain` to `settings` (see the module docs of
    /// [`super`]). `on_solve` is called after every solve (from any thread). The steps: the
    /// start nodes solved (`start_grid`), rounds of checks that split the intervals above the
    /// tolerance (`refine`), the table, its bounds and the statistics (`finish`).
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
        let mut stats = BuildStats {
            tolerance: settings.tolerance,
            ..Default::default()
        };
        let mut grid = start_grid(&problem, domain, on_solve)?;
        stats.newton_iterations = grid
            .rows
            .iter()
            .flatten()
            .map(|n| n.report.newton_iterations)
            .sum();
        let (est_i, est_g) = refine(&problem, &mut grid, settings, &mut stats, on_solve)?;
        // met: every interval of the final grid was checked and is within the tolerance
        let within = |est: &Estimates, x: &[f64]| {
            x.windows(2).all(|w| {
                est.get(&key(w[0], w[1]))
                    .is_some_and(|e| e.0 <= settings.tolerance && e.1 <= settings.tolerance)
            })
        };
        stats.tolerance_met = within(&est_i, &grid.currents) && within(&est_g, &grid.gaps);
        Self::finish(problem, domain, settings, grid, (&est_i, &est_g), stats, t0)
    }

    /// The model from the refined `grid` and the estimates of its intervals: the node table
    /// with its cell bounds and interpolant, the kept solves at the domain's required points,
    /// the node solves as a sweep, the statistics completed.
    fn finish(
        problem: Problem,
        domain: &Domain,
        settings: &ResponseSettings,
        mut grid: Grid,
        (est_i, est_g): (&Estimates, &Estimates),
        mut stats: BuildStats,
        t0: std::time::Instant,
    ) -> Result<MagneticResponse, FemError> {
        let cells = cell_bounds(&grid, est_i, est_g);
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
            debug_timings(&reports);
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

/// The start nodes of `domain` solved, one row per gap in parallel.
fn start_grid(
    problem: &Problem,
    domain: &Domain,
    on_solve: &(dyn Fn() + Sync),
) -> Result<Grid, FemError> {
    let (gaps, currents) = domain.start_nodes();
    let rows: Vec<Result<Vec<Node>, FemError>> = gaps
        .par_iter()
        .map(|&g| {
            let jobs = currents.iter().map(|&i| (i, None)).collect();
            let r = solve_row(problem, g, jobs, domain.gaps_m.contains(&g));
            for _ in &currents {
                on_solve();
            }
            r
        })
        .collect();
    let grid = Grid {
        required: domain.gaps_m.clone(),
        borrow: problem.fine.is_some(),
        gaps,
        currents,
        rows: rows.into_iter().collect::<Result<_, _>>()?,
    };
    Ok(grid)
}

/// Rounds of checks until every interval is estimated within the tolerance or a limit stops
/// them: per round the check solves, the estimates and the intervals to split ([`judge`]),
/// the checks inserted as nodes. Returns the estimates of the current and the gap intervals.
fn refine(
    problem: &Problem,
    grid: &mut Grid,
    settings: &ResponseSettings,
    stats: &mut BuildStats,
    on_solve: &(dyn Fn() + Sync),
) -> Result<(Estimates, Estimates), FemError> {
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
        let checks = check_solves(problem, grid, &pending_i, &pending_g, on_solve)?;
        let split = judge(grid, &checks, settings, &mut est_i, &mut est_g, stats)?;
        stats.newton_iterations += insert(problem, grid, checks, split, on_solve)?;
    }
    Ok((est_i, est_g))
}

/// The time per part of the node solves, to stderr (`STIFFACT_MODEL_DEBUG`).
fn debug_timings(reports: &[SolveReport]) {
    let (mut nt, mut ti, mut tf, mut to, mut te, mut n) = (0.0, 0.0, 0.0, 0.0, 0.0, 0);
    for r in reports {
        nt += r.newton.timing.total_s;
        ti += r.timing.incremental_s;
        tf += r.timing.forces_s;
        to += r.timing.other_post_s;
        te += r.timing.estimate_s;
        n += 1;
    }
    eprintln!("{n} node solves: newton {nt:.3} s, incremental {ti:.3}, forces {tf:.3}, other {to:.3}, estimate {te:.3}");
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
        let e = super::nodes::SMALL_CURRENT_A;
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

    const REFERENCE: &str = include_str!("../../../../geometries/reference.toml");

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
