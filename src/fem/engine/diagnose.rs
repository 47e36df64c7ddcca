//! The words of a failed solve: where the residual is largest and how far each nonlinear
//! region's field reaches along its B-H table.

use super::{Engine, Prepared};
use crate::fem::post;
use crate::materials::MagneticLaw;

impl Engine {
    /// The field at the last iterate `a` of a failed solve for the load `f`, in words: the
    /// region holding the largest share of the squared residual, and each nonlinear region's
    /// peak |B| against the end of its B-H table (beyond it the curve is extrapolated with
    /// slope mu0).
    pub(super) fn diagnose(&self, prep: &Prepared, a: &[f64], f: &[f64]) -> String {
        if a.iter().any(|x| !x.is_finite()) {
            return "the field of the last iterate is not finite".into();
        }
        let name = |k: usize| match self.region_materials.get(k) {
            Some(m) => format!("{} ({m})", self.region_names[k]),
            None => self.region_names[k].clone(),
        };
        let nr = self.region_names.len();
        let data = self.cell_data();
        let asm = crate::fem::system::assemble(&self.topo, &prep.disc, &data, a, None);
        let nn = prep.disc.nn;
        let mut share = vec![0.0f64; nr];
        let mut seen = vec![usize::MAX; self.topo.n_nodes];
        for k in 0..nr {
            for (c, nodes) in self.topo.cells.iter().enumerate() {
                if self.cell_region[c] != k {
                    continue;
                }
                for &n in &nodes[..nn] {
                    let d = self.topo.dof[n];
                    if d != usize::MAX && seen[n] != k {
                        seen[n] = k;
                        let r = asm.internal[d] - f[d];
                        share[k] += r * r;
                    }
                }
            }
        }
        let total: f64 = share.iter().sum();
        let mut parts = Vec::new();
        if let Some(k) = (0..nr).max_by(|&x, &y| share[x].total_cmp(&share[y])) {
            if total > 0.0 && total.is_finite() {
                parts.push(format!(
                    "largest residual in region {} ({:.0} % of |R|^2)",
                    name(k),
                    100.0 * share[k] / total
                ));
            }
        }
        let peaks = post::region_peaks(&self.topo, &prep.disc, &self.cell_region, nr, a);
        for (k, law) in self.model.laws.iter().enumerate() {
            if let MagneticLaw::Nonlinear(curve) = law {
                let (h_end, b_end) = (
                    curve.h.last().copied().unwrap_or(0.0),
                    curve.b.last().copied().unwrap_or(0.0),
                );
                let verdict = if peaks[k] > b_end {
                    "beyond its B-H table, extrapolated with slope mu0"
                } else {
                    "within its B-H table"
                };
                parts.push(format!(
                    "region {}: peak |B| {:.3} T at the last iterate, {verdict} (last point \
                     {b_end:.3} T at {h_end:.4e} A/m)",
                    name(k),
                    peaks[k]
                ));
            }
        }
        if parts.is_empty() {
            "every material is linear".into()
        } else {
            parts.join("; ")
        }
    }
}
