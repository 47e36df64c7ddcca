//! The a-posteriori error estimate of a solve (module docs of `fem::estimate`): the recovered
//! field's energy-norm indicator and the dual-weighted estimates of the flux linkage and the
//! force, with their per-cell indicators.

use std::f64::consts::PI;

use super::{Engine, Prepared, SolveReport};
use crate::fem::system::LinearSolver;

impl Engine {
    /// The error estimate (and per-cell indicators) of a solve `a` with dA/dI `da_di` (nodal),
    /// the force gradient at `a` (per dof, as [`crate::fem::estimate::force_gradient`]) and its report, using the
    /// factorized tangent in `solver` for the force's dual problem (see [`crate::fem::estimate`]).
    pub fn estimate(
        &self,
        prep: &Prepared,
        a: &[f64],
        da_di: &[f64],
        force_gradient: &[f64],
        report: &SolveReport,
        solver: &mut LinearSolver,
    ) -> (crate::fem::estimate::Estimate, Vec<f64>) {
        use crate::fem::estimate as est;
        if report.current_a == 0.0 {
            return (est::Estimate::default(), vec![0.0; self.topo.cells.len()]);
        }
        let data = self.cell_data();
        let (topo, disc) = (&self.topo, &prep.disc);
        let nr = self.region_names.len();
        let recover = |x: &[f64]| {
            est::recover(
                topo,
                &prep.points,
                &self.cell_region,
                &disc.cell_area,
                nr,
                x,
            )
        };
        let rec_a = recover(a);
        // energy norm
        let eta2: Vec<f64> = est::dual_weighted(topo, disc, &data, a, &rec_a, a, &rec_a);
        let scale = est::energy_scale(topo, disc, &data, a);
        // flux linkage: dual 2 pi dA/dI
        let z_l: Vec<f64> = da_di.iter().map(|x| 2.0 * PI * x).collect();
        let rec_l = recover(&z_l);
        let w_l = est::dual_weighted(topo, disc, &data, a, &rec_a, &z_l, &rec_l);
        // force: dual K z = dF/dA
        let mut g = force_gradient.to_vec();
        g.iter_mut().for_each(|x| *x *= 2.0 * PI);
        solver.solve(&mut g);
        let mut z_f = vec![0.0; topo.n_nodes];
        for (n, &d) in topo.dof.iter().enumerate() {
            if d != usize::MAX {
                z_f[n] = g[d];
            }
        }
        let rec_f = recover(&z_f);
        let w_f = est::dual_weighted(topo, disc, &data, a, &rec_a, &z_f, &rec_f);
        let q =
            2.0 * PI * est::force_quadratic_term(topo, disc, &data, a, &rec_a, &prep.gap_velocity);
        let d_lambda: f64 = w_l.iter().sum();
        let d_force: f64 = w_f.iter().sum::<f64>() + q;
        let rel = |d: f64, v: f64| if v != 0.0 { d / v.abs() } else { 0.0 };
        let e2: f64 = eta2.iter().sum();
        let fl = report.flux_linkage_wb.abs().max(f64::MIN_POSITIVE);
        let ff = report.force_n.abs().max(f64::MIN_POSITIVE);
        let cell_indicator = (0..eta2.len())
            .map(|c| {
                eta2[c].abs() / (scale * scale).max(f64::MIN_POSITIVE)
                    + w_l[c].abs() / fl
                    + w_f[c].abs() / ff
            })
            .collect();
        let e = est::Estimate::recovered(
            rel(d_force, report.force_n),
            rel(d_lambda, report.flux_linkage_wb),
            if scale > 0.0 {
                e2.max(0.0).sqrt() / scale
            } else {
                0.0
            },
        );
        (e, cell_indicator)
    }
}
