//! The energy accounts: trapezoidal (BDF2) or right-point (BE) time integrals of the supplied
//! power, the copper and eddy losses and the mechanical work, and the balance residual.

use super::drive::Excitation;
use super::problem::TransientProblem;
use super::record::EnergyAccount;
use super::step::{Candidate, Mode};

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

    /// Adds the accepted step's powers to the integrals (BE steps: the right-point rule, the
    /// scheme's own discrete energy identity, exact across a restart; BDF2 steps: trapezoid).
    pub(super) fn accumulate(
        &mut self,
        p: &TransientProblem,
        cand: &Candidate,
        t0: f64,
        order: usize,
        mode: Mode,
    ) -> StepPowers {
        let lvl = &cand.level;
        let dt = lvl.t - t0;
        let volt = match &p.excitation {
            Excitation::Voltage { volts, .. } => volts.value(lvl.t),
            Excitation::Current(_) => cand.dlambda_dt,
        };
        let supply = match &p.excitation {
            Excitation::Voltage { .. } => volt * lvl.i,
            Excitation::Current(_) => lvl.i * cand.dlambda_dt,
        };
        let copper = match &p.excitation {
            Excitation::Voltage { resistance_ohm, .. } => resistance_ohm * lvl.i * lvl.i,
            Excitation::Current(_) => 0.0,
        };
        let eddy_total: f64 = cand.eddy.iter().sum();
        let mech = if mode == Mode::Free {
            cand.force * lvl.v
        } else {
            0.0
        };
        let power = [supply, copper, eddy_total, mech];
        let rule = |prev: f64, now: f64| {
            if order == 1 {
                dt * now
            } else {
                0.5 * dt * (prev + now)
            }
        };
        let prev = self.prev_power;
        let acc = |k: usize| rule(prev[k], power[k]);
        let e = &mut self.account;
        e.supplied_j += acc(0);
        e.copper_loss_j += acc(1);
        e.eddy_loss_j += acc(2);
        e.mechanical_work_j += acc(3);
        for r in 0..self.region.len() {
            self.region[r] += rule(self.prev_region[r], cand.eddy[r]);
        }
        self.prev_region.clone_from(&cand.eddy);
        self.prev_power = power;
        self.account.field_energy_j = cand.energy;
        StepPowers { volt, eddy_total }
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
