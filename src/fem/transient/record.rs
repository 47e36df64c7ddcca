//! What a run returns: the per-step record, the energy accounts, the eddy loss per region and
//! the kept current-density fields.

use serde::Serialize;

use super::adapt::SpaceReport;
use super::energy::EnergyAccount;
use super::integrator::Scheme;
use super::problem::Setup;
use crate::mesh::Mesh;

/// The eddy-current density J_phi = -sigma DA/Dt of one accepted step.
#[derive(Debug, Clone, Serialize)]
pub struct CurrentSnapshot {
    /// Time of the step, s.
    pub t_s: f64,
    /// The requested time it answers (None: the peak-eddy-loss snapshot), s.
    pub requested_t_s: Option<f64>,
    /// Gap of the (morphed) mesh at that time, m.
    pub gap_m: f64,
    /// Coil current at that time, A.
    pub current_a: f64,
    /// The solver's total eddy loss at that step (2 pi int sigma (DA/Dt)^2 dV over the
    /// quadrature points), W.
    pub eddy_loss_w: f64,
    /// The mesh at that time.
    #[serde(skip)]
    pub mesh: Mesh,
    /// Nodal A_phi, Wb/m.
    #[serde(skip)]
    pub a_nodes: Vec<f64>,
    /// Per cell of `mesh`: mean J_phi over the cell, A/m^2.
    #[serde(skip)]
    pub cell_j_a_per_m2: Vec<f64>,
    /// Per cell: conductivity, S/m.
    #[serde(skip)]
    pub cell_sigma_s_per_m: Vec<f64>,
}

/// Eddy-current loss of one region.
#[derive(Debug, Clone, Serialize)]
pub struct RegionLoss {
    /// Mesh region name.
    pub region: String,
    /// Loss per accepted step, W.
    pub loss_w: Vec<f64>,
    /// Time integral of the loss, J.
    pub energy_j: f64,
}

/// The record of a run: one entry per accepted step, plus t = 0.
#[derive(Debug, Clone, Serialize)]
pub struct TransientResult {
    /// Time of each entry, s.
    pub t_s: Vec<f64>,
    /// Coil current, A.
    pub current_a: Vec<f64>,
    /// Coil flux linkage (full revolution), Wb.
    pub flux_linkage_wb: Vec<f64>,
    /// Magnetic force on the plate, attraction positive (virtual work), N.
    pub force_n: Vec<f64>,
    /// Gap of the (morphed) mesh, um.
    pub gap_um: Vec<f64>,
    /// Total eddy-current loss, W.
    pub eddy_loss_w: Vec<f64>,
    /// Drive value: the supply voltage V(t) (voltage drive) or the coil voltage d lambda/dt
    /// (current drive), V.
    pub voltage_v: Vec<f64>,
    /// Stored magnetic energy, J.
    pub field_energy_j: Vec<f64>,
    /// Eddy-current loss per mesh region.
    pub eddy_loss_by_region: Vec<RegionLoss>,
    /// Time at which the plate reaches the contact (moving runs), s.
    pub operating_time_s: Option<f64>,
    /// Time at which the plate leaves the contact again, s.
    pub release_time_s: Option<f64>,
    /// Plate velocity at the contact, m/s.
    pub impact_velocity_m_per_s: Option<f64>,
    /// Energy accounts over the run.
    pub energy: EnergyAccount,
    /// The balance residual (`energy.residual`).
    pub energy_residual: f64,
    /// The time integration scheme used.
    pub scheme: Scheme,
    /// Accepted steps.
    pub accepted_steps: usize,
    /// Rejected steps (local error too large, or cut to land on a contact).
    pub rejected_steps: usize,
    /// Newton iterations over every field solve.
    pub newton_iterations: usize,
    /// Field solves (more than the steps when the motion coupling iterates).
    pub field_solves: usize,
    /// Numeric Cholesky factorizations (fewer than the Newton steps when they are reused).
    pub factorizations: usize,
    /// A_phi at the probe nodes per entry, Wb/m.
    #[serde(skip)]
    pub probe_a: Vec<Vec<f64>>,
    /// Nodal A_phi at the end, Wb/m.
    #[serde(skip)]
    pub final_a: Vec<f64>,
    /// The requested eddy-current density fields (requested times first, in order, then the
    /// peak-loss one).
    pub snapshots: Vec<CurrentSnapshot>,
    /// Per entry: the local-error estimate of the plate travel of its step, m (0 while the
    /// plate is held or stuck, and for steps without an estimate).
    #[serde(skip)]
    pub travel_local_error_m: Vec<f64>,
    /// What the error control of the mesh did (None: the run stayed on its mesh).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub space: Option<SpaceReport>,
}

/// The record with its t = 0 entry (everything at rest).
pub(super) fn start_record(setup: &Setup) -> TransientResult {
    let p = setup.p;
    TransientResult {
        t_s: vec![0.0],
        current_a: vec![0.0],
        flux_linkage_wb: vec![0.0],
        force_n: vec![0.0],
        gap_um: vec![setup.g_start * 1e6],
        eddy_loss_w: vec![0.0],
        voltage_v: vec![p.excitation.waveform().value(0.0)],
        field_energy_j: vec![0.0],
        eddy_loss_by_region: setup
            .eng
            .region_names()
            .iter()
            .map(|n| RegionLoss {
                region: n.clone(),
                loss_w: vec![0.0],
                energy_j: 0.0,
            })
            .collect(),
        operating_time_s: None,
        release_time_s: None,
        impact_velocity_m_per_s: None,
        energy: EnergyAccount::default(),
        energy_residual: 0.0,
        scheme: setup.s.scheme,
        accepted_steps: 0,
        rejected_steps: 0,
        newton_iterations: 0,
        field_solves: 0,
        factorizations: 0,
        probe_a: vec![p.probe_nodes.iter().map(|_| 0.0).collect()],
        final_a: Vec::new(),
        snapshots: Vec::new(),
        travel_local_error_m: vec![0.0],
        space: None,
    }
}
