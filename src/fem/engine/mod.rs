//! The solve driver on a given mesh topology: setup (numbering, symbolic factorization) once,
//! then `prepare` per node-coordinate set (morphed gap) and `solve` per current, with
//! continuation from a previous field. What a solve reports is computed in `quantities.rs`,
//! its error estimate in `error_estimate.rs`, the words of a failed solve in `diagnose.rs`.

mod diagnose;
mod error_estimate;
mod quantities;

use serde::Serialize;
use std::f64::consts::PI;

use super::newton::{self, NewtonReport, NewtonSettings};
use super::system::{CellData, Discretization, LinearSolver, OuterCondition, Topology};
use super::FemError;
use crate::materials::MagneticLaw;
use crate::mesh::Mesh;

/// A coil: a region index (into `Mesh::region_names`) and its turns; connected in series.
#[derive(Debug, Clone, Serialize)]
pub struct CoilSpec {
    /// Index of the coil's region.
    pub region: usize,
    /// Number of turns.
    pub turns: f64,
}

/// What the solver needs besides the mesh: a magnetic law per region, the coils, and which
/// regions form the moving body whose force is reported.
#[derive(Debug, Clone)]
pub struct MagneticModel {
    /// Per region of `Mesh::region_names`.
    pub laws: Vec<MagneticLaw>,
    /// The coils, in series (one current).
    pub coils: Vec<CoilSpec>,
    /// Per region: part of the moving body whose force is reported (the moving regions of a
    /// magnetic material: the plate).
    pub body: Vec<bool>,
    /// Per region: moves with the gap (plate and shaft, magnetic or not).
    pub moving: Vec<bool>,
}

impl MagneticModel {
    /// Sum of the turns of all coils (N of the paper's Eq. 10).
    pub fn total_turns(&self) -> f64 {
        self.coils.iter().map(|c| c.turns).sum()
    }
}

/// Peak |B| in one region.
#[derive(Debug, Clone, Serialize)]
pub struct RegionPeak {
    /// Name of the region.
    pub region: String,
    /// Peak |B| over the region's quadrature points, T.
    pub b_max_t: f64,
}

/// The scalar results of one solve (the JSON of `stiffact solve`). Forces in N and energies in J
/// for the full revolution; force positive when the body is attracted towards the stator.
#[derive(Debug, Clone, Serialize)]
pub struct SolveReport {
    /// Gap of the solve, m.
    pub gap_m: f64,
    /// Coil current, A.
    pub current_a: f64,
    /// Recommended force (virtual work), N.
    pub force_n: f64,
    /// Weighted Maxwell stress tensor (one-element band around the body), N.
    pub force_stress_tensor_n: f64,
    /// Local Jacobian derivative virtual work on the gap-morphing field, N.
    pub force_virtual_work_n: f64,
    /// |F_vw - F_mst| / |F_vw|: the accuracy indicator (None, JSON null, when F_vw = 0, e.g.
    /// at zero current: a ratio of two zeros is not defined).
    pub force_disagreement: Option<f64>,
    /// Flux linkage of the coils lambda = 2 pi c . A, Wb.
    pub flux_linkage_wb: f64,
    /// lambda / I, H.
    pub inductance_h: f64,
    /// d lambda / dI, H.
    pub incremental_inductance_h: f64,
    /// dF/dI = F'(A)\[dA/dI\] (the virtual-work force's derivative along the tangent's
    /// dA/dI), N/A; 0 at I = 0 (F is even in I).
    pub force_di_n_per_a: f64,
    /// Stored magnetic energy int int H dB dV, J.
    pub energy_j: f64,
    /// Magnetic co-energy int int B dH dV, J.
    pub coenergy_j: f64,
    /// K(z) = 2 mu0 F / (N I)^2 (Eq. 10), (H/m)^2 = N^2/A^4 (None, JSON null, at zero current,
    /// where it is 0/0).
    pub k_permeance: Option<f64>,
    /// Peak |B| over all regions, T.
    pub b_max_t: f64,
    /// Peak |B| per region (the saturation table).
    pub region_b_max: Vec<RegionPeak>,
    /// Nodes of the mesh (vertices and P2 midpoints).
    pub nodes: usize,
    /// Unknowns (nodes not constrained to A = 0).
    pub unknowns: usize,
    /// Newton steps of the solve (0 when the load is zero).
    pub newton_iterations: usize,
    /// Estimated relative discretisation errors (estimated true minus computed, over
    /// |computed|) of `force_n`, `flux_linkage_wb` and the energy norm ([`super::estimate`]).
    pub estimated_error: super::estimate::Estimate,
    /// The Newton iteration's report.
    pub newton: NewtonReport,
    /// Time of the pieces after Newton (profiling; not serialized).
    #[serde(skip)]
    pub timing: SolveTiming,
}

impl SolveReport {
    /// The discretisation-error bound of this solve's force and flux linkage
    /// ([`super::estimate::Estimate::bound`]).
    pub fn error_bound(&self) -> super::estimate::ErrorBound {
        self.estimated_error
            .bound(self.force_n, self.flux_linkage_wb)
    }
}

/// The fine level's answer for one coarse solve: the functionals of the fine solution and the
/// per-coarse-cell shares of their difference from the coarse ones (for marking).
#[derive(Debug, Clone)]
pub struct FineSolve {
    /// Virtual-work force of the fine solution, N.
    pub force_n: f64,
    /// Flux linkage of the fine solution, Wb.
    pub flux_linkage_wb: f64,
    /// The fine nodal field.
    pub a_phi: Vec<f64>,
    /// The fine Newton iteration.
    pub newton: super::newton::NewtonReport,
    /// Per coarse cell: its share of F_f - F_h (N, signed; dual-weighted, see
    /// the two-level estimate's `FineLevel::solve`).
    pub force_share: Vec<f64>,
    /// Per coarse cell: its share of lambda_f - lambda_h (Wb, signed).
    pub flux_share: Vec<f64>,
    /// Energy norm of A_f - P A_h relative to that of A_f (tangent at A_f).
    pub energy_rel: f64,
}

/// A solve: the scalar report and the nodal field A_phi (Wb/m, one value per mesh point).
#[derive(Debug, Clone, Serialize)]
pub struct Solution {
    /// The scalar results.
    pub report: SolveReport,
    /// A_phi at every node of the mesh, Wb/m.
    pub a_phi: Vec<f64>,
    /// dA_phi/dI at the solution (nodal, Wb/(m A)): the tangent predictor for continuation.
    #[serde(skip)]
    pub da_di: Vec<f64>,
    /// Per cell: the share of the estimated errors (energy norm squared, flux linkage and force
    /// dual-weighted terms, each relative), for marking cells to refine.
    #[serde(skip)]
    pub cell_indicator: Vec<f64>,
    /// The fine level's solve behind the two-level estimate (with a fine level only).
    #[serde(skip)]
    pub fine: Option<Box<FineSolve>>,
}

impl Solution {
    /// The fine level's nodal field behind the two-level estimate, when there is one.
    pub fn solution_fine_a(&self) -> Option<&[f64]> {
        self.fine.as_ref().map(|f| &f.a_phi[..])
    }
}

/// Wall time (s) of the steps of [`Engine::solve`] after Newton (for the benchmark profile).
#[derive(Debug, Clone, Copy, Default)]
pub struct SolveTiming {
    /// d lambda/dI and dA/dI (one triangular solve, plus a factorization at zero current).
    pub incremental_s: f64,
    /// Virtual-work and stress-tensor forces.
    pub forces_s: f64,
    /// Energies, flux linkage and peak |B|.
    pub other_post_s: f64,
    /// Error estimate (recoveries, the force's dual solve, the weighted integrals).
    pub estimate_s: f64,
}

/// Numbering, symbolic factorization and model for one mesh topology.
pub struct Engine {
    /// Numbering, sparsity and symbolic factorization of the mesh topology.
    pub topo: Topology,
    /// Magnetic laws, coils and moving body.
    pub model: MagneticModel,
    /// Newton settings of every solve.
    pub newton: NewtonSettings,
    region_names: Vec<String>,
    /// Material of each region (for the diagnosis of a failed solve; empty when unknown).
    region_materials: Vec<String>,
    cell_region: Vec<usize>,
    linear: bool,
    /// Whether [`Engine::solve`] computes the recovered estimate ([`Engine::estimate`],
    /// default true); off where the two-level estimate (`fem::twolevel`) replaces it.
    pub recovered_estimate: bool,
}

/// Per-mesh (per-gap) data: quadrature data, source and linkage vectors, force weights.
pub struct Prepared {
    /// Quadrature data of the mesh at this gap.
    pub disc: Discretization,
    /// Per dof: sum over coils of (N/S) int N_i dV (1/m per radian... A/m^2 per A times m^3).
    unit_load: Vec<f64>,
    /// Per node: virtual displacement fields (gap velocity; body indicator times direction).
    gap_velocity: Vec<f64>,
    body_weight: Vec<f64>,
    /// Per node: the virtual displacement of the transient's force ([`air_weight`]).
    air_weight: Vec<f64>,
    /// +1 when the body moves in +z as the gap opens, -1 otherwise.
    direction: f64,
    /// The gap of this mesh, m.
    pub gap_m: f64,
    /// Node coordinates of the mesh (for the flux recovery of the error estimate), m.
    points: Vec<[f64; 2]>,
}

impl Prepared {
    /// Per dof: sum over coils of (N/S) int N_i dV (per radian, 1/m): the coil's source vector
    /// per ampere and its flux-linkage functional, lambda = 2 pi unit_load . A.
    pub fn unit_load(&self) -> &[f64] {
        &self.unit_load
    }

    /// Node coordinates of the mesh, m (what the flux recovery of an error estimate averages
    /// over).
    pub fn points(&self) -> &[[f64; 2]] {
        &self.points
    }

    /// Per node: the gap-morphing velocity dz/dg, the virtual displacement of the
    /// virtual-work force.
    pub fn gap_velocity(&self) -> &[f64] {
        &self.gap_velocity
    }

    /// Per node: the transient force's virtual displacement, supported in the air only: the
    /// moving regions' direction on their nodes, 0 on every other region's nodes, the gap
    /// velocity on the remaining air nodes ([`Engine::force_air`]).
    pub fn air_weight(&self) -> &[f64] {
        &self.air_weight
    }
}

impl Engine {
    /// Sets up numbering and the symbolic factorization for `mesh`'s topology.
    pub fn new(
        mesh: &Mesh,
        model: MagneticModel,
        outer: OuterCondition,
        newton: NewtonSettings,
    ) -> Result<Self, FemError> {
        let nr = mesh.region_names.len();
        if model.laws.len() != nr || model.body.len() != nr {
            return Err(FemError::ModelMismatch {
                laws: model.laws.len(),
                body_flags: model.body.len(),
                regions: nr,
            });
        }
        if let Some(&bad) = mesh.cell_region.iter().find(|&&r| r >= nr) {
            return Err(FemError::Mesh(format!(
                "cell region index {bad} out of range"
            )));
        }
        for c in &model.coils {
            if c.region >= nr || !(c.turns.is_finite() && c.turns > 0.0) {
                return Err(FemError::Coil {
                    region: c.region,
                    turns: c.turns,
                    regions: nr,
                });
            }
        }
        let topo = Topology::new(mesh, outer)?;
        let linear = model.laws.iter().all(|l| l.is_linear());
        Ok(Engine {
            topo,
            model,
            newton,
            region_names: mesh.region_names.clone(),
            region_materials: Vec::new(),
            cell_region: mesh.cell_region.clone(),
            linear,
            recovered_estimate: true,
        })
    }

    fn cell_data(&self) -> CellData<'_> {
        CellData {
            laws: &self.model.laws,
            cell_law: &self.cell_region,
        }
    }

    #[cfg(test)]
    pub(crate) fn cell_data_for_tests(&self) -> CellData<'_> {
        self.cell_data()
    }

    /// Region index of each cell (into the mesh's `region_names`).
    pub fn cell_region_public(&self) -> &[usize] {
        &self.cell_region
    }

    /// Names the material of each region (per `region_names`), for the message of a failed
    /// solve.
    pub fn set_region_materials(&mut self, materials: Vec<String>) {
        self.region_materials = materials;
    }

    /// The material of each region, as set by [`Engine::set_region_materials`] (empty when
    /// unknown).
    pub fn region_materials(&self) -> &[String] {
        &self.region_materials
    }

    /// Region names of the mesh this engine was built for.
    pub fn region_names(&self) -> &[String] {
        &self.region_names
    }

    /// True when every material law is linear.
    pub fn is_linear(&self) -> bool {
        self.linear
    }

    /// The per-cell material data (for benchmarks and diagnostics).
    pub fn cell_data_public(&self) -> CellData<'_> {
        self.cell_data()
    }

    /// Quadrature data and loads for a mesh of this topology (e.g. morphed to another gap).
    pub fn prepare(&self, mesh: &Mesh) -> Result<Prepared, FemError> {
        let disc = Discretization::new(&self.topo, mesh)?;
        let mut unit_load = vec![0.0; self.topo.n_dof];
        for coil in &self.model.coils {
            let area: f64 = (0..mesh.triangles.len())
                .filter(|&c| mesh.cell_region[c] == coil.region)
                .map(|c| disc.cell_area[c])
                .sum();
            if area <= 0.0 {
                return Err(FemError::Region {
                    region: self.region_names[coil.region].clone(),
                    problem: "coil region has no cells".into(),
                });
            }
            let j = coil.turns / area;
            for (c, nodes) in self.topo.cells.iter().enumerate() {
                if mesh.cell_region[c] != coil.region {
                    continue;
                }
                for q in 0..disc.nq {
                    let iq = c * disc.nq + q;
                    for i in 0..disc.nn {
                        let d = self.topo.dof[nodes[i]];
                        if d != usize::MAX {
                            unit_load[d] += j * disc.dv[iq] * disc.n[iq * disc.nn + i];
                        }
                    }
                }
            }
        }
        let n = mesh.points.len();
        let mut body_weight = vec![0.0; n];
        for (c, t) in mesh.triangles.iter().enumerate() {
            if self.model.body[mesh.cell_region[c]] {
                for &v in t {
                    body_weight[v] = 1.0;
                }
            }
        }
        let (mut s, mut cnt) = (0.0, 0.0);
        for (i, &w) in body_weight.iter().enumerate() {
            if w > 0.0 {
                s += mesh.gap_velocity.get(i).copied().unwrap_or(0.0);
                cnt += 1.0;
            }
        }
        let direction = if cnt > 0.0 && s < 0.0 { -1.0 } else { 1.0 };
        let gap_velocity = if mesh.gap_velocity.len() == n {
            mesh.gap_velocity.clone()
        } else {
            vec![0.0; n]
        };
        let air_weight = air_weight(mesh, &self.model, &gap_velocity, direction);
        Ok(Prepared {
            disc,
            unit_load,
            gap_velocity,
            body_weight,
            air_weight,
            direction,
            gap_m: mesh.gap_m,
            points: mesh.points.clone(),
        })
    }

    /// The load vector (per dof) of a distributed current density `j(r, z)` (A/m^2), for
    /// manufactured solutions.
    pub fn source_load(&self, prep: &Prepared, j: &dyn Fn(f64, f64) -> f64) -> Vec<f64> {
        let disc = &prep.disc;
        let mut f = vec![0.0; self.topo.n_dof];
        for (c, nodes) in self.topo.cells.iter().enumerate() {
            for q in 0..disc.nq {
                let iq = c * disc.nq + q;
                let jq = j(disc.r[iq], disc.z[iq]) * disc.dv[iq];
                for i in 0..disc.nn {
                    let d = self.topo.dof[nodes[i]];
                    if d != usize::MAX {
                        f[d] += jq * disc.n[iq * disc.nn + i];
                    }
                }
            }
        }
        f
    }

    /// Solves for an explicit load vector; returns nodal A_phi and the Newton report.
    pub fn solve_load(
        &self,
        prep: &Prepared,
        f: &[f64],
        solver: &mut LinearSolver,
    ) -> Result<(Vec<f64>, NewtonReport), FemError> {
        let mut a = vec![0.0; self.topo.n_nodes];
        let data = self.cell_data();
        let rep = newton::solve(
            &self.topo,
            &prep.disc,
            &data,
            f,
            &mut a,
            self.linear,
            &self.newton,
            solver,
            None,
        )?;
        Ok((a, rep))
    }

    /// A per-thread linear solver (numeric factorization buffers) for this topology.
    pub fn linear_solver(&self) -> LinearSolver {
        LinearSolver::new(&self.topo)
    }

    /// Solves at `current_a` (A), starting from `warm` (nodal A_phi of a previous solve on
    /// this topology) when given.
    pub fn solve(
        &self,
        prep: &Prepared,
        current_a: f64,
        warm: Option<&[f64]>,
        solver: &mut LinearSolver,
    ) -> Result<Solution, FemError> {
        let (a, report) = self.solve_field(prep, current_a, warm, solver)?;
        let t = std::time::Instant::now();
        let (incremental, x) = self.incremental(prep, solver);
        let mut timing = SolveTiming {
            incremental_s: t.elapsed().as_secs_f64(),
            ..Default::default()
        };
        let mut da_di = vec![0.0; self.topo.n_nodes];
        for (n, &d) in self.topo.dof.iter().enumerate() {
            if d != usize::MAX {
                da_di[n] = x[d];
            }
        }
        let mut report = self.report(prep, &a, current_a, incremental, report, &mut timing);
        // dF/dA at the solution, once: for dF/dI here and the force's dual in the estimate
        let data = self.cell_data();
        let g =
            super::estimate::force_gradient(&self.topo, &prep.disc, &data, &a, &prep.gap_velocity);
        report.force_di_n_per_a = self.along(&g, &da_di);
        let t = std::time::Instant::now();
        let (estimate, cell_indicator) = if self.recovered_estimate {
            self.estimate(prep, &a, &da_di, &g, &report, solver)
        } else {
            (Default::default(), Vec::new())
        };
        report.estimated_error = estimate;
        timing.estimate_s = t.elapsed().as_secs_f64();
        report.timing = timing;
        Ok(Solution {
            report,
            a_phi: a,
            da_di,
            cell_indicator,
            fine: None,
        })
    }

    /// The Newton part of [`Engine::solve`]: the nodal field at `current_a` and the iteration's
    /// report; `solver` then holds the factorized tangent of the last step (at A = 0 for zero
    /// current).
    pub fn solve_field(
        &self,
        prep: &Prepared,
        current_a: f64,
        warm: Option<&[f64]>,
        solver: &mut LinearSolver,
    ) -> Result<(Vec<f64>, NewtonReport), FemError> {
        if !current_a.is_finite() {
            return Err(FemError::out_of_range(
                "current",
                current_a,
                "A",
                super::Requirement::Finite,
            ));
        }
        let mut a = match warm {
            Some(w) if w.len() == self.topo.n_nodes => w.to_vec(),
            _ => vec![0.0; self.topo.n_nodes],
        };
        let f: Vec<f64> = prep.unit_load.iter().map(|u| u * current_a).collect();
        let data = self.cell_data();
        let goal = |a: &[f64], delta: &[f64]| self.goal_error(prep, a, delta);
        let report = newton::solve(
            &self.topo,
            &prep.disc,
            &data,
            &f,
            &mut a,
            self.linear,
            &self.newton,
            solver,
            Some(&goal),
        )
        .map_err(|e| FemError::Solve {
            gap_um: prep.gap_m * 1e6,
            current_a,
            field: self.diagnose(prep, &a, &f),
            source: Box::new(e),
        })?;
        if report.iterations == 0 {
            // zero current: factorize the tangent at A = 0
            super::system::assemble(&self.topo, &prep.disc, &data, &a, Some(&mut solver.values));
            solver.factorize(&self.topo)?;
        }
        Ok((a, report))
    }

    /// (d lambda / dI in H, dA/dI per dof) from the factorized tangent at the solution.
    fn incremental(&self, prep: &Prepared, solver: &mut LinearSolver) -> (f64, Vec<f64>) {
        let mut x = prep.unit_load.clone();
        solver.solve(&mut x);
        let l = 2.0
            * PI
            * prep
                .unit_load
                .iter()
                .zip(&x)
                .map(|(u, x)| u * x)
                .sum::<f64>();
        (l, x)
    }
}

/// The virtual displacement of the moving regions supported in the air only: `direction` on
/// every node of a moving region's cells (plate and shaft move rigidly), 0 on every node of
/// another region's cells, the gap velocity on the remaining (air) nodes. Its gradient is zero
/// in every cell that carries current (coil, eddy currents in the steel and the shaft), so the
/// virtual work at fixed A is the Maxwell stress in the air around the moving regions: the total
/// force on them, eddy currents included. The gap morph's own field is a function of z alone and
/// deforms the stator's and the shaft's cells, where the eddy currents would add their
/// field-weighted Lorentz force (validation/transient.md section 8).
fn air_weight(
    mesh: &Mesh,
    model: &MagneticModel,
    gap_velocity: &[f64],
    direction: f64,
) -> Vec<f64> {
    let n = mesh.points.len();
    let moving = |r: usize| model.moving.get(r).copied().unwrap_or(false);
    let mut w = gap_velocity.to_vec();
    let mut fixed = vec![false; n];
    for (c, t) in mesh.triangles.iter().enumerate() {
        let r = mesh.cell_region[c];
        if moving(r) {
            for &v in t {
                w[v] = direction;
                fixed[v] = true;
            }
        }
    }
    for (c, t) in mesh.triangles.iter().enumerate() {
        let r = mesh.cell_region[c];
        let air = mesh.region_names.get(r).is_some_and(|name| name == "air");
        if !air && !moving(r) {
            for &v in t {
                if !fixed[v] {
                    w[v] = 0.0;
                }
            }
        }
    }
    w
}
