//! What a solve reports, from its nodal field: flux linkage, energies, the virtual-work and
//! stress-tensor forces, the force's derivative along a field direction (dF/dI, Newton's stop
//! test on the goal quantities) and the [`SolveReport`].

use std::f64::consts::PI;

use super::{Engine, Prepared, RegionPeak, SolveReport, SolveTiming};
use crate::fem::newton::NewtonReport;
use crate::fem::post;
use crate::materials::MU0;

impl Engine {
    /// The derivative of the (virtual-work) force at the nodal field `a` along the nodal
    /// direction `dir`, N per unit of `dir` (with `dir` = dA/dI: dF/dI).
    pub fn force_derivative(&self, prep: &Prepared, a: &[f64], dir: &[f64]) -> f64 {
        let data = self.cell_data();
        let g = crate::fem::estimate::force_gradient(
            &self.topo,
            &prep.disc,
            &data,
            a,
            &prep.gap_velocity,
        );
        self.along(&g, dir)
    }

    /// The force gradient `g` (per dof, per radian, [`crate::fem::estimate::force_gradient`]) along
    /// the nodal direction `dir`: 2 pi g . dir, N per unit of `dir`.
    pub(super) fn along(&self, g: &[f64], dir: &[f64]) -> f64 {
        let topo = &self.topo;
        let d: f64 = topo
            .dof
            .iter()
            .enumerate()
            .filter(|(_, &k)| k != usize::MAX)
            .map(|(n, &k)| g[k] * dir[n])
            .sum();
        2.0 * PI * d
    }

    /// The relative changes of the flux linkage and of the (virtual-work) force, the larger,
    /// when the nodal field `a` moves by the small correction `delta` (linearised: the flux
    /// linkage is linear in A, the force through its gradient at `a`): Newton's stop test.
    pub(super) fn goal_error(&self, prep: &Prepared, a: &[f64], delta: &[f64]) -> f64 {
        let rel = |d: f64, v: f64| {
            if v != 0.0 {
                (d / v).abs()
            } else if d == 0.0 {
                0.0
            } else {
                f64::INFINITY
            }
        };
        let flux = rel(self.flux_linkage(prep, delta), self.flux_linkage(prep, a));
        let data = self.cell_data();
        let (topo, disc) = (&self.topo, &prep.disc);
        let g = crate::fem::estimate::force_gradient(topo, disc, &data, a, &prep.gap_velocity);
        let dw: f64 = topo
            .dof
            .iter()
            .enumerate()
            .filter(|(_, &d)| d != usize::MAX)
            .map(|(n, &d)| g[d] * delta[n])
            .sum();
        let w = post::virtual_work_fz(topo, disc, &data, a, &prep.gap_velocity);
        flux.max(rel(dw, w))
    }

    /// Flux linkage (Wb, full revolution) of the coils in series for nodal field `a`.
    pub fn flux_linkage(&self, prep: &Prepared, a: &[f64]) -> f64 {
        let mut s = 0.0;
        for (n, &d) in self.topo.dof.iter().enumerate() {
            if d != usize::MAX {
                s += prep.unit_load[d] * a[n];
            }
        }
        2.0 * PI * s
    }

    /// (energy, co-energy), J, full revolution.
    pub fn energies(&self, prep: &Prepared, a: &[f64]) -> (f64, f64) {
        let (w, wc) = post::energies(&self.topo, &prep.disc, &self.cell_data(), a);
        (2.0 * PI * w, 2.0 * PI * wc)
    }

    /// The virtual-work attractive force, N, full revolution (the reported `force_n`).
    pub fn force_vw(&self, prep: &Prepared, a: &[f64]) -> f64 {
        let data = self.cell_data();
        -2.0 * PI * post::virtual_work_fz(&self.topo, &prep.disc, &data, a, &prep.gap_velocity)
    }

    /// The attractive force on the moving regions by virtual work on a field supported in the
    /// air only (`air_weight`), N, full revolution: the transient's force (eddy currents in the
    /// stator and the shaft leave it unchanged).
    pub fn force_air(&self, prep: &Prepared, a: &[f64]) -> f64 {
        let data = self.cell_data();
        -2.0 * PI * post::virtual_work_fz(&self.topo, &prep.disc, &data, a, &prep.air_weight)
    }

    /// (virtual work, stress tensor) attractive forces, N, full revolution.
    pub fn forces(&self, prep: &Prepared, a: &[f64]) -> (f64, f64) {
        let data = self.cell_data();
        let fg = post::virtual_work_fz(&self.topo, &prep.disc, &data, a, &prep.gap_velocity);
        let fz = post::virtual_work_fz(&self.topo, &prep.disc, &data, a, &prep.body_weight);
        (-2.0 * PI * fg, -2.0 * PI * prep.direction * fz)
    }

    pub(super) fn report(
        &self,
        prep: &Prepared,
        a: &[f64],
        current_a: f64,
        incremental: f64,
        newton: NewtonReport,
        timing: &mut SolveTiming,
    ) -> SolveReport {
        let t = std::time::Instant::now();
        let (f_vw, f_mst) = self.forces(prep, a);
        timing.forces_s = t.elapsed().as_secs_f64();
        let t = std::time::Instant::now();
        let lambda = self.flux_linkage(prep, a);
        let (energy, coenergy) = self.energies(prep, a);
        let peaks = post::region_peaks(
            &self.topo,
            &prep.disc,
            &self.cell_region,
            self.region_names.len(),
            a,
        );
        timing.other_post_s = t.elapsed().as_secs_f64();
        let ni = self.model.total_turns() * current_a;
        let k = (ni != 0.0).then(|| 2.0 * MU0 * f_vw / (ni * ni));
        let disagreement = (f_vw != 0.0).then(|| ((f_vw - f_mst) / f_vw).abs());
        SolveReport {
            gap_m: prep.gap_m,
            current_a,
            force_n: f_vw,
            force_stress_tensor_n: f_mst,
            force_virtual_work_n: f_vw,
            force_disagreement: disagreement,
            flux_linkage_wb: lambda,
            inductance_h: if current_a != 0.0 {
                lambda / current_a
            } else {
                incremental
            },
            incremental_inductance_h: incremental,
            force_di_n_per_a: 0.0,
            energy_j: energy,
            coenergy_j: coenergy,
            k_permeance: k,
            b_max_t: peaks.iter().cloned().fold(0.0, f64::max),
            region_b_max: self
                .region_names
                .iter()
                .zip(&peaks)
                .map(|(n, &b)| RegionPeak {
                    region: n.clone(),
                    b_max_t: b,
                })
                .collect(),
            nodes: self.topo.n_nodes,
            unknowns: self.topo.n_dof,
            newton_iterations: newton.iterations,
            estimated_error: Default::default(),
            newton,
            timing: SolveTiming::default(),
        }
    }
}
