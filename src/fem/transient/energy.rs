//! The energy accounts: trapezoidal (BDF2) or right-point (BE) time integrals of the supplied
//! power, the copper and eddy losses and the mechanical work, and the balance residual.

use serde::Serialize;

/// Energy accounts over the run (J) and the balance residual.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct EnergyAccount {
    /// int V i dt (voltage drive) or int i d lambda/dt dt (current drive: the power into the
    /// coil's field, copper loss not counted on either side).
    pub supplied_j: f64,
    /// int R i^2 dt (voltage drive; 0 for a current drive).
    pub copper_loss_j: f64,
    /// int 2 pi sigma (dA/dt)^2 dV dt, J.
    pub eddy_loss_j: f64,
    /// Stored magnetic energy at the end (zero at the start).
    pub field_energy_j: f64,
    /// int F v dt (work on the plate, including what the impact dissipates).
    pub mechanical_work_j: f64,
    /// (supplied - copper - eddy - field - mechanical) / supplied.
    pub residual: f64,
}

/// The running energy integrals and the last step's powers.
#[derive(Clone)]
pub(super) struct EnergyBook {
    pub(super) account: EnergyAccount,
    /// Supply, copper, eddy and mechanical power of the last accepted step, W.
    pub(super) prev_power: [f64; 4],
    /// Eddy-loss energy per region, J.
    pub(super) region: Vec<f64>,
    /// Eddy loss per region of the last accepted step, W.
    pub(super) prev_region: Vec<f64>,
}

/// The drive value and the total eddy loss of an accepted step (for the record).
pub(super) struct StepPowers {
    /// Supply voltage (voltage drive) or coil voltage d lambda/dt (current drive), V.
    pub(super) volt: f64,
    /// Total eddy loss, W.
    pub(super) eddy_total: f64,
}

impl EnergyBook {
    pub(super) fn new(n_regions: usize) -> Self {
        EnergyBook {
            account: EnergyAccount::default(),
            prev_power: [0.0; 4],
            region: vec![0.0; n_regions],
            prev_region: vec![0.0; n_regions],
        }
    }

    /// The closed account with its balance residual, and the eddy-loss energy per region.
    pub(super) fn close(self) -> (EnergyAccount, Vec<f64>) {
        let mut e = self.account;
        e.residual = if e.supplied_j != 0.0 {
            (e.supplied_j
                - e.copper_loss_j
                - e.eddy_loss_j
                - e.field_energy_j
                - e.mechanical_work_j)
                / e.supplied_j
        } else {
            0.0
        };
        (e, self.region)
    }
}
