//! The model's node table (what a `magnetic_model.json` holds) and its interpolant: cubic
//! Hermite in the current with the solves' exact slopes, not-a-knot spline in ln g of the
//! transformed values (the maths is in the module docs of [`super`]).

use serde::{Deserialize, Serialize};

use super::{Response, ResponseError, Value};

/// Estimated interpolation error of one cell of the node grid (relative to the value).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct CellBound {
    /// Relative interpolation error of the force.
    pub force_rel: f64,
    /// Relative interpolation error of the flux linkage.
    pub flux_linkage_rel: f64,
}

/// The nodes of a magnetic response: gap x current grid of solves with their exact current
/// slopes and discretisation bounds, and the interpolation estimate of every cell. All tables
/// are row-major, `[ig * currents + ic]`; cells `[ig * (currents - 1) + ic]` between gaps ig,
/// ig + 1 and currents ic, ic + 1.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResponseTable {
    /// Gaps, m, strictly increasing.
    pub gaps_m: Vec<f64>,
    /// Currents, A, strictly increasing from 0.
    pub currents_a: Vec<f64>,
    /// Force on the plate, N (0 at I = 0).
    pub force_n: Vec<f64>,
    /// dF/dI from the solve's tangent, N/A (0 at I = 0).
    pub force_di_n_per_a: Vec<f64>,
    /// Per gap: lim F / I^2 at I -> 0 (the force of dA/dI at I = 0), N/A^2.
    pub force_per_a2_at_zero: Vec<f64>,
    /// Flux linkage, Wb (0 at I = 0).
    pub flux_linkage_wb: Vec<f64>,
    /// d lambda / dI (incremental inductance), H.
    pub flux_linkage_di_h: Vec<f64>,
    /// Discretisation bound of each node's force, N (0 at I = 0).
    pub force_bound_n: Vec<f64>,
    /// Discretisation bound of each node's flux linkage, Wb.
    pub flux_linkage_bound_wb: Vec<f64>,
    /// Interpolation estimate of each cell.
    pub cells: Vec<CellBound>,
}

/// Power transforms of k = F / I^2 and l = lambda / I in the gap direction (see [`super`]).
const FORCE_POWER: f64 = -0.5;
const FLUX_POWER: f64 = -1.0;

/// A cubic spline in x over fixed knots: values and second derivatives.
#[derive(Debug, Clone)]
struct Spline {
    y: Vec<f64>,
    m: Vec<f64>,
}

/// Second derivatives of the not-a-knot cubic spline through (x, y) (n = 2: the line, n = 3:
/// the parabola).
fn spline_moments(x: &[f64], y: &[f64]) -> Vec<f64> {
    let n = x.len();
    if n < 3 {
        return vec![0.0; n];
    }
    let h: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
    let d: Vec<f64> = (0..n - 1).map(|k| (y[k + 1] - y[k]) / h[k]).collect();
    if n == 3 {
        return vec![2.0 * (d[1] - d[0]) / (h[0] + h[1]); 3];
    }
    let mut a = nalgebra::DMatrix::<f64>::zeros(n, n);
    let mut b = nalgebra::DVector::<f64>::zeros(n);
    for i in 1..n - 1 {
        a[(i, i - 1)] = h[i - 1];
        a[(i, i)] = 2.0 * (h[i - 1] + h[i]);
        a[(i, i + 1)] = h[i];
        b[i] = 6.0 * (d[i] - d[i - 1]);
    }
    // not-a-knot: the third derivative is continuous at the second and last-but-one knots
    a[(0, 0)] = h[1];
    a[(0, 1)] = -(h[0] + h[1]);
    a[(0, 2)] = h[0];
    a[(n - 1, n - 3)] = h[n - 2];
    a[(n - 1, n - 2)] = -(h[n - 3] + h[n - 2]);
    a[(n - 1, n - 1)] = h[n - 3];
    match a.lu().solve(&b) {
        Some(m) => m.iter().copied().collect(),
        None => vec![0.0; n],
    }
}

impl Spline {
    fn new(x: &[f64], y: Vec<f64>) -> Spline {
        let m = spline_moments(x, &y);
        Spline { y, m }
    }

    /// Value and d/dx on interval `j` of knots `x` at `t`.
    fn eval(&self, x: &[f64], j: usize, t: f64) -> (f64, f64) {
        let h = x[j + 1] - x[j];
        let a = (x[j + 1] - t) / h;
        let b = 1.0 - a;
        let (m0, m1) = (self.m[j], self.m[j + 1]);
        let v = a * self.y[j]
            + b * self.y[j + 1]
            + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * h * h / 6.0;
        let dv = (self.y[j + 1] - self.y[j]) / h
            + (-(3.0 * a * a - 1.0) * m0 + (3.0 * b * b - 1.0) * m1) * h / 6.0;
        (v, dv)
    }
}

/// One current column of one quantity: the transformed value t^p and slope p t^(p-1) dt/dI as
/// splines in ln g (p = 1: untransformed).
#[derive(Debug, Clone)]
struct Column {
    power: f64,
    value: Spline,
    slope: Spline,
}

/// Back-transformed column data at one gap: (t, dt/dI, dt/dg, d(dt/dI)/dg).
type ColumnAt = (f64, f64, f64, f64);

impl Column {
    fn new(x: &[f64], t: &[f64], td: &[f64], power: f64) -> Column {
        let p = if t.iter().all(|v| *v > 0.0) {
            power
        } else {
            1.0
        };
        let u = t.iter().map(|v| v.powf(p)).collect();
        let ud = t
            .iter()
            .zip(td)
            .map(|(v, d)| p * v.powf(p - 1.0) * d)
            .collect();
        Column {
            power: p,
            value: Spline::new(x, u),
            slope: Spline::new(x, ud),
        }
    }

    fn at(&self, x: &[f64], j: usize, lx: f64, g: f64) -> Result<ColumnAt, ResponseError> {
        let (u, du) = self.value.eval(x, j, lx);
        let (ud, dud) = self.slope.eval(x, j, lx);
        let p = self.power;
        if p == 1.0 {
            return Ok((u, ud, du / g, dud / g));
        }
        if u <= 0.0 {
            return Err(ResponseError::Table(format!(
                "the gap interpolant of a positive column turned non-positive at {:.4} um",
                g * 1e6
            )));
        }
        let t = u.powf(1.0 / p);
        let f = t.powf(1.0 - p) / p;
        let td = ud * f;
        let dt = du * f;
        let dtd = (dud * t.powf(1.0 - p) + ud * (1.0 - p) * t.powf(-p) * dt) / p;
        Ok((t, td, dt / g, dtd / g))
    }
}

/// Cubic Hermite on [x0, x1]: value and derivative at `t`.
fn hermite(x0: f64, x1: f64, y: [f64; 2], d: [f64; 2], t: f64) -> (f64, f64) {
    let h = x1 - x0;
    let s = (t - x0) / h;
    let (s2, s3) = (s * s, s * s * s);
    let v = (2.0 * s3 - 3.0 * s2 + 1.0) * y[0]
        + (s3 - 2.0 * s2 + s) * h * d[0]
        + (-2.0 * s3 + 3.0 * s2) * y[1]
        + (s3 - s2) * h * d[1];
    let dv = ((6.0 * s2 - 6.0 * s) * y[0]
        + (3.0 * s2 - 4.0 * s + 1.0) * h * d[0]
        + (-6.0 * s2 + 6.0 * s) * y[1]
        + (3.0 * s2 - 2.0 * s) * h * d[1])
        / h;
    (v, dv)
}

/// Interval k of sorted `x` with x[k] <= t <= x[k + 1] (t inside the range).
fn interval(x: &[f64], t: f64) -> usize {
    let n = x.len();
    match x.partition_point(|v| *v <= t) {
        0 => 0,
        p if p >= n => n - 2,
        p => p - 1,
    }
}

/// A table with its interpolant: the [`Response`] of a `magnetic_model.json` or of the FEM
/// model.
#[derive(Debug, Clone)]
pub struct TableInterp {
    /// The nodes.
    pub table: ResponseTable,
    ln_gaps: Vec<f64>,
    /// Per current column: force (k = F / I^2) and flux linkage (l = lambda / I).
    force: Vec<Column>,
    flux: Vec<Column>,
    worst: (f64, f64),
}

impl ResponseTable {
    /// Checks shape, ordering and finiteness (errors name the problem).
    pub fn validate(&self) -> Result<(), ResponseError> {
        let (ng, nc) = (self.gaps_m.len(), self.currents_a.len());
        let bad = |m: String| Err(ResponseError::Table(m));
        if ng < 2 || nc < 2 {
            return bad(format!(
                "need at least 2 gaps and 2 currents, got {ng} x {nc}"
            ));
        }
        for (name, v) in [("gaps_m", &self.gaps_m), ("currents_a", &self.currents_a)] {
            if v.iter().any(|x| !x.is_finite()) || v.windows(2).any(|w| w[1] <= w[0]) {
                return bad(format!("{name} must be finite and strictly increasing"));
            }
        }
        if self.gaps_m[0] <= 0.0 || self.currents_a[0] != 0.0 {
            return bad("gaps must be > 0 and currents start at 0".into());
        }
        let tables = [
            ("force_n", &self.force_n),
            ("force_di_n_per_a", &self.force_di_n_per_a),
            ("flux_linkage_wb", &self.flux_linkage_wb),
            ("flux_linkage_di_h", &self.flux_linkage_di_h),
            ("force_bound_n", &self.force_bound_n),
            ("flux_linkage_bound_wb", &self.flux_linkage_bound_wb),
        ];
        for (name, t) in tables {
            if t.len() != ng * nc {
                return bad(format!("{name} has {} entries, not {ng} x {nc}", t.len()));
            }
            if t.iter().any(|x| !x.is_finite()) {
                return bad(format!("{name} holds a non-finite entry"));
            }
        }
        if self.force_per_a2_at_zero.len() != ng
            || self.force_per_a2_at_zero.iter().any(|x| !x.is_finite())
        {
            return bad(format!("force_per_a2_at_zero needs {ng} finite entries"));
        }
        if self.cells.len() != (ng - 1) * (nc - 1) {
            return bad(format!(
                "cells has {} entries, not {}",
                self.cells.len(),
                (ng - 1) * (nc - 1)
            ));
        }
        Ok(())
    }

    /// The table with its interpolant precomputed.
    pub fn interpolant(self) -> Result<TableInterp, ResponseError> {
        self.validate()?;
        let (ng, nc) = (self.gaps_m.len(), self.currents_a.len());
        let ln_gaps: Vec<f64> = self.gaps_m.iter().map(|g| g.ln()).collect();
        // per column: k = F / I^2, dk/dI, l = lambda / I, dl/dI at every gap
        let mut cols: Vec<[Vec<f64>; 4]> = Vec::with_capacity(nc);
        for ic in 0..nc {
            let i = self.currents_a[ic];
            let mut c: [Vec<f64>; 4] = Default::default();
            for ig in 0..ng {
                let n = ig * nc + ic;
                let (f, fd) = (self.force_n[n], self.force_di_n_per_a[n]);
                let (lam, lamd) = (self.flux_linkage_wb[n], self.flux_linkage_di_h[n]);
                let v = if ic == 0 {
                    [self.force_per_a2_at_zero[ig], 0.0, lamd, 0.0]
                } else {
                    [
                        f / (i * i),
                        (fd * i - 2.0 * f) / (i * i * i),
                        lam / i,
                        (lamd * i - lam) / (i * i),
                    ]
                };
                for (x, v) in c.iter_mut().zip(v) {
                    x.push(v);
                }
            }
            cols.push(c);
        }
        // At I = 0+ the slopes of k and l are not 0: a B-H curve whose permeability rises
        // linearly from H = 0 (Rayleigh's law) gives k = k0 + c |I| + O(I^2). The slope there
        // is that of the parabola through k0, k1 with the slope dk/dI at I1 (exact for that
        // form), and likewise for l.
        let i1 = self.currents_a[1];
        for ig in 0..ng {
            let (k1, kd1, l1, ld1) = (
                cols[1][0][ig],
                cols[1][1][ig],
                cols[1][2][ig],
                cols[1][3][ig],
            );
            cols[0][1][ig] = 2.0 * (k1 - cols[0][0][ig]) / i1 - kd1;
            cols[0][3][ig] = 2.0 * (l1 - cols[0][2][ig]) / i1 - ld1;
        }
        let force = cols
            .iter()
            .map(|c| Column::new(&ln_gaps, &c[0], &c[1], FORCE_POWER))
            .collect();
        let flux = cols
            .iter()
            .map(|c| Column::new(&ln_gaps, &c[2], &c[3], FLUX_POWER))
            .collect();
        let worst = self.worst_relative_bounds();
        Ok(TableInterp {
            table: self,
            ln_gaps,
            force,
            flux,
            worst,
        })
    }

    /// The largest relative discretisation bound of a node (|bound / value| over the nodes
    /// of non-zero value), of the force and of the flux linkage.
    pub fn worst_discretisation_rel(&self) -> (f64, f64) {
        let rel = |b: &[f64], v: &[f64]| {
            b.iter()
                .zip(v)
                .filter(|(_, v)| **v != 0.0)
                .map(|(b, v)| (b / v).abs())
                .fold(0.0f64, f64::max)
        };
        (
            rel(&self.force_bound_n, &self.force_n),
            rel(&self.flux_linkage_bound_wb, &self.flux_linkage_wb),
        )
    }

    /// The worst relative bound of force and flux linkage: the largest relative
    /// discretisation bound of a node plus the largest interpolation estimate of a cell.
    pub fn worst_relative_bounds(&self) -> (f64, f64) {
        let (df, dl) = self.worst_discretisation_rel();
        let cf = self
            .cells
            .iter()
            .map(|c| c.force_rel)
            .fold(0.0f64, f64::max);
        let cl = self
            .cells
            .iter()
            .map(|c| c.flux_linkage_rel)
            .fold(0.0f64, f64::max);
        (df + cf, dl + cl)
    }
}

impl TableInterp {
    fn out_of_domain(&self, what: &'static str, g: f64, i: f64) -> ResponseError {
        let t = &self.table;
        ResponseError::OutOfDomain {
            what,
            gap_um: g * 1e6,
            current_a: i,
            gap_lo_um: t.gaps_m[0] * 1e6,
            gap_hi_um: t.gaps_m[t.gaps_m.len() - 1] * 1e6,
            current_max_a: t.currents_a[t.currents_a.len() - 1],
        }
    }

    /// Whether (g, I) lies in the domain (within 1e-12 relative of its edges).
    pub fn contains(&self, gap_m: f64, current_a: f64) -> bool {
        let (lo, hi) = self.gap_range_m();
        gap_m >= lo * (1.0 - 1e-12)
            && gap_m <= hi * (1.0 + 1e-12)
            && current_a.abs() <= self.max_current_a() * (1.0 + 1e-12)
    }

    /// The cell holding (g, |I|) (clamped into the domain): the clamped gap and |current|, the
    /// gap interval j and the current interval k.
    fn locate(&self, gap_m: f64, current_a: f64) -> (f64, f64, usize, usize) {
        let t = &self.table;
        let (lo, hi) = self.gap_range_m();
        let g = gap_m.clamp(lo, hi);
        let ia = current_a.abs().min(self.max_current_a());
        (g, ia, interval(&t.gaps_m, g), interval(&t.currents_a, ia))
    }

    /// The interpolation estimate of cell (j, k).
    fn cell(&self, j: usize, k: usize) -> CellBound {
        self.table.cells[j * (self.table.currents_a.len() - 1) + k]
    }

    /// The interpolation estimate (relative; force, flux linkage) of the cell holding (g, |I|):
    /// how far the interpolant may be from a direct solve on the same mesh inside it.
    pub fn interpolation_estimate(&self, gap_m: f64, current_a: f64) -> (f64, f64) {
        let (_, _, j, k) = self.locate(gap_m, current_a);
        let c = self.cell(j, k);
        (c.force_rel, c.flux_linkage_rel)
    }

    /// Value of quantity `force` (else flux linkage) at (g, I): the interpolant, and at a node
    /// its exact value and bound.
    fn eval(&self, force: bool, g: f64, i: f64) -> Result<Value, ResponseError> {
        let what = if force { "force" } else { "flux linkage" };
        if !(g.is_finite() && i.is_finite()) {
            return Err(ResponseError::NonFinite { gap_m: g, x: i });
        }
        if !self.contains(g, i) {
            return Err(self.out_of_domain(what, g, i));
        }
        let t = &self.table;
        let (g, ia, j, k) = self.locate(g, i);
        let nc = t.currents_a.len();
        let lx = g.ln();
        let cols = if force { &self.force } else { &self.flux };
        let a = cols[k].at(&self.ln_gaps, j, lx, g)?;
        let b = cols[k + 1].at(&self.ln_gaps, j, lx, g)?;
        let (c0, c1) = (t.currents_a[k], t.currents_a[k + 1]);
        let (v, dv_di) = hermite(c0, c1, [a.0, b.0], [a.1, b.1], ia);
        let (dv_dg, _) = hermite(c0, c1, [a.2, b.2], [a.3, b.3], ia);
        let (value, d_i, d_g) = if force {
            (ia * ia * v, 2.0 * ia * v + ia * ia * dv_di, ia * ia * dv_dg)
        } else {
            (ia * v, v + ia * dv_di, ia * dv_dg)
        };
        // signs: F even in I (dF/dI odd), lambda odd (d lambda/dI even)
        let s = if i < 0.0 { -1.0 } else { 1.0 };
        let (value, d_i, d_g) = if force {
            (value, s * d_i, d_g)
        } else {
            (s * value, d_i, s * d_g)
        };
        // exactly the node's value and bound where (g, |I|) is a node
        let node_g = [j, j + 1].into_iter().find(|&n| t.gaps_m[n] == g);
        let node_i = [k, k + 1].into_iter().find(|&n| t.currents_a[n] == ia);
        let (value, bound) = match (node_g, node_i) {
            (Some(ig), Some(ic)) => {
                let n = ig * nc + ic;
                if force {
                    (t.force_n[n], t.force_bound_n[n])
                } else {
                    (s * t.flux_linkage_wb[n], t.flux_linkage_bound_wb[n])
                }
            }
            _ => (value, self.bound_at(force, j, k, value)),
        };
        Ok(Value {
            value,
            d_gap_per_m: d_g,
            d_current_per_a: d_i,
            bound,
        })
    }

    /// Bound inside cell (j, k) at a point of value `value`: the largest relative
    /// discretisation bound of the cell's corners (I > 0) plus the cell's interpolation
    /// estimate, times |value|.
    fn bound_at(&self, force: bool, j: usize, k: usize, value: f64) -> f64 {
        let t = &self.table;
        let nc = t.currents_a.len();
        let mut rel = 0.0f64;
        for ig in [j, j + 1] {
            for ic in [k, k + 1] {
                let n = ig * nc + ic;
                let (b, v) = if force {
                    (t.force_bound_n[n], t.force_n[n])
                } else {
                    (t.flux_linkage_bound_wb[n], t.flux_linkage_wb[n])
                };
                if v != 0.0 {
                    rel = rel.max((b / v).abs());
                }
            }
        }
        let c = self.cell(j, k);
        rel += if force {
            c.force_rel
        } else {
            c.flux_linkage_rel
        };
        rel * value.abs()
    }
}

impl Response for TableInterp {
    fn force(&self, gap_m: f64, current_a: f64) -> Result<Value, ResponseError> {
        self.eval(true, gap_m, current_a)
    }

    fn flux_linkage(&self, gap_m: f64, current_a: f64) -> Result<Value, ResponseError> {
        self.eval(false, gap_m, current_a)
    }

    fn gap_range_m(&self) -> (f64, f64) {
        let g = &self.table.gaps_m;
        (g[0], g[g.len() - 1])
    }

    fn max_current_a(&self) -> f64 {
        let c = &self.table.currents_a;
        c[c.len() - 1]
    }

    fn worst_relative_bounds(&self) -> (f64, f64) {
        self.worst
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A reluctance circuit R(g) = a + b g with a saturating current law: F = (N i)^2 b /
    /// (2 R^2) s(i), lambda = N^2 i / R s(i)... tabulated exactly with its slopes.
    fn circuit(gaps: &[f64], currents: &[f64]) -> ResponseTable {
        let (a, b) = (2e6, 3e10);
        let f = |g: f64, i: f64| 0.5 * (252.0 * i).powi(2) * b / (a + b * g).powi(2);
        let fd = |g: f64, i: f64| (252.0f64).powi(2) * i * b / (a + b * g).powi(2);
        let l = |g: f64, i: f64| 252.0f64.powi(2) * i / (a + b * g);
        let (mut fo, mut fdi, mut lo, mut ldi) = (vec![], vec![], vec![], vec![]);
        for &g in gaps {
            for &i in currents {
                fo.push(f(g, i));
                fdi.push(fd(g, i));
                lo.push(l(g, i));
                ldi.push(l(g, 1.0));
            }
        }
        let n = gaps.len() * currents.len();
        ResponseTable {
            gaps_m: gaps.to_vec(),
            currents_a: currents.to_vec(),
            force_n: fo,
            force_di_n_per_a: fdi,
            force_per_a2_at_zero: gaps.iter().map(|&g| f(g, 1.0)).collect(),
            flux_linkage_wb: lo,
            flux_linkage_di_h: ldi,
            force_bound_n: vec![0.0; n],
            flux_linkage_bound_wb: vec![0.0; n],
            cells: vec![CellBound::default(); (gaps.len() - 1) * (currents.len() - 1)],
        }
    }

    /// Worst relative error of force and flux linkage, and of dF/dI and dF/dg, of the
    /// circuit's table on `n` gaps log-spaced over 10-80 um, at points between the nodes.
    fn circuit_errors(n: usize) -> [f64; 4] {
        let gaps: Vec<f64> = (0..n)
            .map(|k| 10e-6 * 8f64.powf(k as f64 / (n - 1) as f64))
            .collect();
        let m = circuit(&gaps, &[0.0, 0.1, 0.2]).interpolant().unwrap();
        let (a, b) = (2e6, 3e10);
        let mut worst = [0.0f64; 4];
        for k in 0..40 {
            let g = 10e-6 * 8f64.powf((k as f64 + 0.37) / 40.0);
            let i = 0.2 * ((k * 7) % 40) as f64 / 40.0 - 0.1;
            let f = m.force(g, i).unwrap();
            let l = m.flux_linkage(g, i).unwrap();
            let fe = 0.5 * (252.0 * i).powi(2) * b / (a + b * g).powi(2);
            let le = 252.0f64.powi(2) * i / (a + b * g);
            let fdi = 252.0f64.powi(2) * i * b / (a + b * g).powi(2);
            let fdg = -2.0 * fe * b / (a + b * g);
            let r = |x: f64, y: f64| {
                if y != 0.0 {
                    (x / y - 1.0).abs()
                } else {
                    x.abs()
                }
            };
            let e = [
                r(f.value, fe),
                r(l.value, le),
                r(f.d_current_per_a, fdi),
                r(f.d_gap_per_m, fdg),
            ];
            for (w, e) in worst.iter_mut().zip(e) {
                *w = w.max(e);
            }
        }
        worst
    }

    #[test]
    fn a_reluctance_circuit_is_exact_in_the_current_and_converges_at_fourth_order_in_the_gap() {
        // F = c i^2 / R(g)^2 and lambda = d i / R(g), R = a + b g: k and l do not depend on I
        // (the Hermite interpolant in I is exact), k^(-1/2) and 1/l are linear in g (not in
        // ln g: the spline's error is what remains, O(h^4))
        let coarse = circuit_errors(5);
        let fine = circuit_errors(9);
        eprintln!("5 gaps {coarse:?}, 9 gaps {fine:?}");
        // measured: 1.4e-3 -> 1.1e-4 (12.7x for h / 2) in value and dF/dI, 9.5x in dF/dg
        for q in 0..3 {
            assert!(fine[q] < coarse[q] / 8.0, "{q}: {coarse:?} {fine:?}");
        }
        assert!(fine[3] < coarse[3] / 4.0, "{coarse:?} {fine:?}");
        // at a node gap the current dependence is exact; nodes exactly; the flux linkage odd
        let gaps = [10e-6, 20e-6, 35e-6, 50e-6, 80e-6];
        let cur = [0.0, 0.1, 0.2];
        let tab = circuit(&gaps, &cur);
        let m = tab.clone().interpolant().unwrap();
        let (a, b) = (2e6, 3e10);
        let fe = 0.5 * (252.0f64 * 0.137).powi(2) * b / (a + b * 35e-6).powi(2);
        assert!((m.force(35e-6, 0.137).unwrap().value / fe - 1.0).abs() < 1e-12);
        assert_eq!(m.force(35e-6, 0.2).unwrap().value, tab.force_n[2 * 3 + 2]);
        assert_eq!(
            m.flux_linkage(35e-6, -0.1).unwrap().value,
            -tab.flux_linkage_wb[2 * 3 + 1]
        );
        assert_eq!(m.force(42e-6, 0.0).unwrap().value, 0.0);
    }

    #[test]
    fn requests_outside_the_domain_are_errors_not_clamped() {
        let m = circuit(&[10e-6, 80e-6], &[0.0, 0.2]).interpolant().unwrap();
        for (g, i) in [(9e-6, 0.1), (81e-6, 0.1), (40e-6, 0.21), (40e-6, -0.21)] {
            let e = m.force(g, i).unwrap_err();
            assert!(matches!(e, ResponseError::OutOfDomain { .. }), "{e}");
        }
        assert!(m.force(f64::NAN, 0.1).is_err());
    }
}
