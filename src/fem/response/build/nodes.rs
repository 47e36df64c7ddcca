//! The node grid of the model while it is sampled: one row of solved nodes per gap, each
//! node's report, field and current tangent; the solves of a row from warm starts, the
//! predictors of a new node's field, and the table and interpolant of the grid.

use super::response_err;
use crate::fem::engine::SolveReport;
use crate::fem::problem::Problem;
use crate::fem::response::table::{CellBound, ResponseTable, TableInterp};
use crate::fem::FemError;

/// One solved point: its report, field and tangent, and (at I = 0) lim F / I^2.
pub(super) struct Node {
    pub(super) report: SolveReport,
    pub(super) a: Vec<f64>,
    pub(super) da: Vec<f64>,
    pub(super) k0: f64,
}

/// The node grid during sampling: `rows[ig][ic]`.
pub(super) struct Grid {
    /// The domain's required gaps: their rows are solved bounded.
    pub(super) required: Vec<f64>,
    /// The problem has a fine level: the other rows' nodes take the relative bound of the
    /// nearest required row ([`Grid::node_bounds`]).
    pub(super) borrow: bool,
    pub(super) gaps: Vec<f64>,
    pub(super) currents: Vec<f64>,
    pub(super) rows: Vec<Vec<Node>>,
}

/// A solve to make: at `current`, from `start` (a nodal field) or the previous solve's tangent.
pub(super) type Job = (f64, Option<Vec<f64>>);

/// Solves the jobs at one gap in increasing |I|, each without a start continued from the
/// previous (first-order predictor A + dI dA/dI). `bounded`: through the problem's own solve,
/// so that with a fine level (an adapted problem) each node carries its two-level bound;
/// otherwise the coarse solve alone (module docs of [`super`]: which rows are bounded).
pub(super) fn solve_row(
    p: &Problem,
    gap: f64,
    mut jobs: Vec<Job>,
    bounded: bool,
) -> Result<Vec<Node>, FemError> {
    enum State {
        Bounded(Box<crate::fem::problem::AtGap>),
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
pub(super) const SMALL_CURRENT_A: f64 = 1e-9;

/// lim F / I^2 at I -> 0, N/A^2: the force of the field I dA/dI at a small current, over
/// I^2. (Not the force of dA/dI itself: the gap-velocity field can reach into a nonlinear
/// region, where F(A) is quadratic only at small |B|.)
pub(super) fn force_per_a2_at_zero(p: &Problem, prep: &crate::fem::Prepared, da_di: &[f64]) -> f64 {
    let e = SMALL_CURRENT_A;
    let a: Vec<f64> = da_di.iter().map(|x| e * x).collect();
    p.engine.forces(prep, &a).0 / (e * e)
}

/// The cubic Hermite predictor in I of the field between two solved currents.
pub(super) fn hermite_field(lo: &Node, hi: &Node, i: f64) -> Vec<f64> {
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
pub(super) fn gap_field(lo: &Node, hi: &Node, g: f64) -> Vec<f64> {
    let (g0, g1) = (lo.report.gap_m.ln(), hi.report.gap_m.ln());
    let w = (g.ln() - g0) / (g1 - g0);
    lo.a.iter()
        .zip(&hi.a)
        .map(|(a, b)| (1.0 - w) * a + w * b)
        .collect()
}

impl Grid {
    /// Whether the row at `gap` is solved bounded (a required gap of the domain).
    pub(super) fn bounded(&self, gap: f64) -> bool {
        self.required.contains(&gap)
    }

    /// Per node (row-major): the discretisation bounds (force N, flux linkage Wb). A bounded
    /// row's nodes carry their own; with [`Grid::borrow`], a node of another row takes the
    /// larger of the worst relative bounds (over the row's currents) of the two required rows
    /// that bracket it, times its own values. (On geometries/prototype.toml this is at or above
    /// every node's own two-level bound: module docs of [`super`].)
    pub(super) fn node_bounds(&self) -> (Vec<f64>, Vec<f64>) {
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

    pub(super) fn table(&self, cells: &[CellBound]) -> ResponseTable {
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

    pub(super) fn interp(&self) -> Result<TableInterp, FemError> {
        self.table(&[]).interpolant().map_err(response_err)
    }
}
