//! A plain force and flux-linkage table without slopes (`magnetic_map.json` of `stiffact
//! sweep --out`, or any table a user gives `--map`) and its interpolant: tensor-product
//! monotone piecewise-cubic Hermite interpolation (PCHIP, Fritsch & Carlson 1980, slopes by
//! the Fritsch-Butland harmonic mean, one-sided three-point end slopes limited as in Moler's
//! `pchip`). First along the current at each of the four gap rows around the query point, then
//! along the gap through those four values. Each 1-D interpolant is C1, reproduces the table's
//! points exactly and is monotone wherever the data are. Negative currents use the symmetry
//! F(g, -i) = F(g, i), lambda(g, -i) = -lambda(g, i). A point outside the table is an error.
//! The table carries no error bound (bounds are 0): the FEM model ([`super::MagneticResponse`])
//! is the design answer.

use super::{Response, ResponseError, Value};

/// Force and flux linkage tables on a tensor grid.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MagneticMap {
    /// Gaps, m, strictly increasing.
    pub gaps_m: Vec<f64>,
    /// Currents, A, strictly increasing, starting at 0.
    pub currents_a: Vec<f64>,
    /// Attractive force on the plate, N (full revolution), row-major: `force_n[ig * nc + ic]`.
    pub force_n: Vec<f64>,
    /// Coil flux linkage, Wb, same layout.
    pub flux_linkage_wb: Vec<f64>,
}

/// Which table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Table {
    /// The force table, N.
    Force,
    /// The flux-linkage table, Wb.
    FluxLinkage,
}

/// A validated map with precomputed current-direction slopes.
#[derive(Debug, Clone)]
pub struct MapInterp {
    /// The map as given.
    pub map: MagneticMap,
    /// d/di slopes of force and flux linkage at every node, same layout as the tables.
    slope_force: Vec<f64>,
    slope_flux: Vec<f64>,
}

/// PCHIP node slopes for data (x, y).
pub fn pchip_slopes(x: &[f64], y: &[f64]) -> Vec<f64> {
    let n = x.len();
    if n < 2 {
        return vec![0.0; n];
    }
    let h: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
    let del: Vec<f64> = (0..n - 1).map(|k| (y[k + 1] - y[k]) / h[k]).collect();
    if n == 2 {
        return vec![del[0], del[0]];
    }
    let mut d = vec![0.0; n];
    for k in 1..n - 1 {
        if del[k - 1] * del[k] > 0.0 {
            let w1 = 2.0 * h[k] + h[k - 1];
            let w2 = h[k] + 2.0 * h[k - 1];
            d[k] = (w1 + w2) / (w1 / del[k - 1] + w2 / del[k]);
        }
    }
    let end = |h0: f64, h1: f64, d0: f64, d1: f64| {
        let s = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1);
        if s * d0 <= 0.0 {
            0.0
        } else if d0 * d1 <= 0.0 && s.abs() > 3.0 * d0.abs() {
            3.0 * d0
        } else {
            s
        }
    };
    d[0] = end(h[0], h[1], del[0], del[1]);
    d[n - 1] = end(h[n - 2], h[n - 3], del[n - 2], del[n - 3]);
    d
}

/// Interval index k with x[k] <= t <= x[k+1] (t clamped to the range).
fn interval(x: &[f64], t: f64) -> usize {
    let n = x.len();
    match x.partition_point(|v| *v <= t) {
        0 => 0,
        p if p >= n => n - 2,
        p => p - 1,
    }
}

/// Cubic Hermite on one interval: value and derivative at t.
fn hermite(x0: f64, x1: f64, y0: f64, y1: f64, d0: f64, d1: f64, t: f64) -> (f64, f64) {
    let h = x1 - x0;
    let s = (t - x0) / h;
    let (s2, s3) = (s * s, s * s * s);
    let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
    let h10 = s3 - 2.0 * s2 + s;
    let h01 = -2.0 * s3 + 3.0 * s2;
    let h11 = s3 - s2;
    let v = h00 * y0 + h10 * h * d0 + h01 * y1 + h11 * h * d1;
    let dv = ((6.0 * s2 - 6.0 * s) * y0
        + (3.0 * s2 - 4.0 * s + 1.0) * h * d0
        + (-6.0 * s2 + 6.0 * s) * y1
        + (3.0 * s2 - 2.0 * s) * h * d1)
        / h;
    (v, dv)
}

impl MagneticMap {
    /// Checks shape, ordering and finiteness.
    pub fn validate(&self) -> Result<(), ResponseError> {
        let (ng, nc) = (self.gaps_m.len(), self.currents_a.len());
        let err = |m: String| Err(ResponseError::Table(m));
        if ng < 2 || nc < 2 {
            return err(format!(
                "need at least 2 gaps and 2 currents, got {ng} x {nc}"
            ));
        }
        if self.force_n.len() != ng * nc || self.flux_linkage_wb.len() != ng * nc {
            return err(format!(
                "tables must have {ng} x {nc} = {} entries (force {}, flux linkage {})",
                ng * nc,
                self.force_n.len(),
                self.flux_linkage_wb.len()
            ));
        }
        for (name, v) in [("gaps_m", &self.gaps_m), ("currents_a", &self.currents_a)] {
            if v.iter().any(|x| !x.is_finite()) || v.windows(2).any(|w| w[1] <= w[0]) {
                return err(format!("{name} must be finite and strictly increasing"));
            }
        }
        if self.gaps_m[0] <= 0.0 {
            return err("gaps must be positive".into());
        }
        if self.currents_a[0] != 0.0 {
            return err(format!(
                "currents must start at 0, got {}",
                self.currents_a[0]
            ));
        }
        if let Some(p) = self
            .force_n
            .iter()
            .chain(&self.flux_linkage_wb)
            .position(|v| !v.is_finite())
        {
            return err(format!("non-finite table entry at index {p}"));
        }
        Ok(())
    }
}

impl MapInterp {
    /// Validates `map` ([`MagneticMap::validate`]: at least 2 x 2, strictly increasing gaps > 0 and
    /// currents from 0, finite tables of the right size; otherwise [`ResponseError::Table`]) and
    /// precomputes the current-direction slopes.
    pub fn new(map: &MagneticMap) -> Result<Self, ResponseError> {
        map.validate()?;
        let nc = map.currents_a.len();
        let mut slope_force = Vec::with_capacity(map.force_n.len());
        let mut slope_flux = Vec::with_capacity(map.force_n.len());
        for ig in 0..map.gaps_m.len() {
            let r = ig * nc..(ig + 1) * nc;
            slope_force.extend(pchip_slopes(&map.currents_a, &map.force_n[r.clone()]));
            slope_flux.extend(pchip_slopes(&map.currents_a, &map.flux_linkage_wb[r]));
        }
        Ok(MapInterp {
            map: map.clone(),
            slope_force,
            slope_flux,
        })
    }

    /// Value and d/di at gap row `ig`, current |i| (>= 0).
    fn row(&self, t: Table, ig: usize, i: f64) -> (f64, f64) {
        let nc = self.map.currents_a.len();
        let (y, d) = match t {
            Table::Force => (&self.map.force_n, &self.slope_force),
            Table::FluxLinkage => (&self.map.flux_linkage_wb, &self.slope_flux),
        };
        let c = &self.map.currents_a;
        let k = interval(c, i);
        let o = ig * nc;
        hermite(
            c[k],
            c[k + 1],
            y[o + k],
            y[o + k + 1],
            d[o + k],
            d[o + k + 1],
            i,
        )
    }

    /// Value, d/dg and d/di of a table at gap `g_m` and current `i_a` (any sign).
    pub fn eval(&self, t: Table, g_m: f64, i_a: f64) -> Result<(f64, f64, f64), ResponseError> {
        let ia = i_a.abs();
        if !(g_m.is_finite() && i_a.is_finite()) {
            return Err(ResponseError::NonFinite { gap_m: g_m, x: i_a });
        }
        let gs = &self.map.gaps_m;
        let (g0, g1) = self.gap_range_m();
        let imax = self.max_current_a();
        if ia > imax * (1.0 + 1e-9) || g_m < g0 * (1.0 - 1e-12) || g_m > g1 * (1.0 + 1e-12) {
            return Err(ResponseError::OutOfDomain {
                what: match t {
                    Table::Force => "force",
                    Table::FluxLinkage => "flux linkage",
                },
                gap_um: g_m * 1e6,
                current_a: i_a,
                gap_lo_um: g0 * 1e6,
                gap_hi_um: g1 * 1e6,
                current_max_a: imax,
            });
        }
        let g = g_m.clamp(g0, g1);
        let ia = ia.min(imax);
        let n = gs.len();
        let k = interval(gs, g);
        let lo = k.saturating_sub(1);
        let hi = (k + 2).min(n - 1);
        let xs = &gs[lo..=hi];
        let rows: Vec<(f64, f64)> = (lo..=hi).map(|ig| self.row(t, ig, ia)).collect();
        let ys: Vec<f64> = rows.iter().map(|r| r.0).collect();
        let dis: Vec<f64> = rows.iter().map(|r| r.1).collect();
        let sl = pchip_slopes(xs, &ys);
        let kk = k - lo;
        let (v, dg) = hermite(
            xs[kk],
            xs[kk + 1],
            ys[kk],
            ys[kk + 1],
            sl[kk],
            sl[kk + 1],
            g,
        );
        // d/di: the gap interpolant is nonlinear in the row values (slope limiting), so the
        // current derivative uses the Hermite basis with the row derivatives as data, which is
        // exact wherever the limiter is inactive and continuous everywhere.
        let sd = pchip_slopes(xs, &dis);
        let (di, _) = hermite(
            xs[kk],
            xs[kk + 1],
            dis[kk],
            dis[kk + 1],
            sd[kk],
            sd[kk + 1],
            g,
        );
        let sign = if t == Table::FluxLinkage && i_a < 0.0 {
            -1.0
        } else {
            1.0
        };
        Ok((sign * v, sign * dg, di))
    }
}

impl Response for MapInterp {
    fn force(&self, gap_m: f64, current_a: f64) -> Result<Value, ResponseError> {
        let (value, d_gap_per_m, d_current_per_a) = self.eval(Table::Force, gap_m, current_a)?;
        Ok(Value {
            value,
            d_gap_per_m,
            d_current_per_a,
            bound: 0.0,
        })
    }

    fn flux_linkage(&self, gap_m: f64, current_a: f64) -> Result<Value, ResponseError> {
        let (value, d_gap_per_m, d_current_per_a) =
            self.eval(Table::FluxLinkage, gap_m, current_a)?;
        Ok(Value {
            value,
            d_gap_per_m,
            d_current_per_a,
            bound: 0.0,
        })
    }

    fn gap_range_m(&self) -> (f64, f64) {
        (self.map.gaps_m[0], *self.map.gaps_m.last().unwrap_or(&0.0))
    }

    fn max_current_a(&self) -> f64 {
        *self.map.currents_a.last().unwrap_or(&0.0)
    }
}

impl crate::fem::SweepResult {
    /// The force and flux linkage tables for the mechanics stage; a zero-current column
    /// (force and flux linkage 0, exact without permanent magnets) is added when the sweep has
    /// none, and negative currents are dropped (the force is even in I).
    pub fn magnetic_map(&self) -> MagneticMap {
        let cols: Vec<usize> = (0..self.currents_a.len())
            .filter(|&c| self.currents_a[c] > 0.0)
            .collect();
        let mut currents = vec![0.0];
        currents.extend(cols.iter().map(|&c| self.currents_a[c]));
        let mut force = Vec::new();
        let mut flux = Vec::new();
        for ig in 0..self.gaps_m.len() {
            force.push(0.0);
            flux.push(0.0);
            for &c in &cols {
                force.push(self.at(ig, c).force_n);
                flux.push(self.at(ig, c).flux_linkage_wb);
            }
        }
        MagneticMap {
            gaps_m: self.gaps_m.clone(),
            currents_a: currents,
            force_n: force,
            flux_linkage_wb: flux,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::response::Response;

    fn quad_map() -> MagneticMap {
        // F = a i^2 / g^2, lambda = b i / g (a linear magnetic circuit).
        let gaps: Vec<f64> = (0..12).map(|k| 10e-6 + 10e-6 * k as f64).collect();
        let cur: Vec<f64> = (0..9).map(|k| 0.025 * k as f64).collect();
        let (a, b) = (1e-9, 1e-6);
        let mut f = vec![];
        let mut l = vec![];
        for g in &gaps {
            for i in &cur {
                f.push(a * i * i / (g * g));
                l.push(b * i / g);
            }
        }
        MagneticMap {
            gaps_m: gaps,
            currents_a: cur,
            force_n: f,
            flux_linkage_wb: l,
        }
    }

    #[test]
    fn interpolant_reproduces_table_points() {
        let m = quad_map();
        let it = MapInterp::new(&m).unwrap();
        let nc = m.currents_a.len();
        for (ig, g) in m.gaps_m.iter().enumerate() {
            for (ic, i) in m.currents_a.iter().enumerate() {
                let f = it.force(*g, *i).unwrap().value;
                assert!((f - m.force_n[ig * nc + ic]).abs() <= 1e-12 * f.abs().max(1e-12));
            }
        }
    }

    #[test]
    fn interpolant_is_monotone_between_points() {
        let it = MapInterp::new(&quad_map()).unwrap();
        let mut prev = f64::INFINITY;
        for k in 0..=500 {
            let g = 10e-6 + 110e-6 * k as f64 / 500.0;
            let f = it.force(g, 0.13).unwrap().value;
            assert!(f <= prev, "force not decreasing in gap at {g}");
            prev = f;
        }
        let mut prev = -1.0;
        for k in 0..=500 {
            let i = 0.2 * k as f64 / 500.0;
            let l = it.flux_linkage(37e-6, i).unwrap().value;
            assert!(l >= prev);
            prev = l;
        }
    }

    #[test]
    fn flux_inversion_round_trips() {
        let it = MapInterp::new(&quad_map()).unwrap();
        for (g, i) in [(12e-6, 0.01), (55e-6, -0.17), (100e-6, 0.2), (33e-6, 0.0)] {
            let l = it.flux_linkage(g, i).unwrap().value;
            let back = it.current_from_flux(g, l).unwrap();
            assert!((back - i).abs() < 1e-12, "{i} -> {back}");
        }
    }

    #[test]
    fn coenergy_of_linear_circuit_is_half_l_i_squared() {
        let it = MapInterp::new(&quad_map()).unwrap();
        let (g, i) = (40e-6, 0.15);
        let w = it.coenergy(g, i).unwrap();
        let l_h = 1e-6 / g;
        assert!((w - 0.5 * l_h * i * i).abs() < 1e-9 * w);
    }

    #[test]
    fn malformed_maps_are_rejected() {
        let mut m = quad_map();
        m.gaps_m[3] = m.gaps_m[2];
        assert!(MapInterp::new(&m).is_err());
        let mut m = quad_map();
        m.force_n[5] = f64::NAN;
        assert!(MapInterp::new(&m)
            .unwrap_err()
            .to_string()
            .contains("non-finite"));
        let it = MapInterp::new(&quad_map()).unwrap();
        assert!(it.force(50e-6, 0.5).is_err());
    }
}
