//! The error bounds the mechanics headlines inherit from the magnetic response.
//!
//! * At exact points: the contact force and the magnetic forces at the rest and contact gaps are
//!   values of the response at a node (or a direct solve), so their bound is the response's
//!   there (the spring term k x is exact).
//! * Through the contact force: f1 and the stick margin are recomputed at the contact force
//!   plus and minus its bound; the bound is the larger change.
//! * Through the whole response: the pull-in current, the operating time and the release time
//!   are recomputed with the force and the flux linkage scaled everywhere by (1 +/- e_F) and
//!   (1 +/- e_lambda), e_F and e_lambda the response's worst relative bounds over its domain
//!   ([`crate::fem::response::Response::worst_relative_bounds`]); the bound is the largest
//!   change over the four sign combinations (pull-in: over the two of the force). A quantity that
//!   exists nominally but not in a perturbed run (e.g. no contact) has no bound (null).
//!
//! Every bound is absolute, in the quantity's unit, and >= 0.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::dynamics::{self, Plate, Statics, Transient};
use super::input::MechanicsInput;
use super::parts::{resonance, step_setup, stick_of};
use super::spring::SpringStiffness;
use super::MechanicsError;
use crate::fem::response::{Response, Scaled};

/// Bounds of the mechanics headlines (absolute, same units as the numbers; null: not bounded).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MechanicsBounds {
    /// Bound on the contact force, N.
    pub contact_force_bound_n: Option<f64>,
    /// Bound on f1, Hz.
    pub f1_bound_hz: Option<f64>,
    /// Bound on the stick margin.
    pub stick_margin_bound: Option<f64>,
    /// Bound on the pull-in current, A.
    pub pull_in_current_bound_a: Option<f64>,
    /// Bound on the static-map operating time, s.
    pub operating_time_bound_s: Option<f64>,
    /// Bound on the release time, s.
    pub release_time_bound_s: Option<f64>,
    /// The response's worst relative bound of the force over its domain (the scaling used).
    pub force_rel: f64,
    /// The response's worst relative bound of the flux linkage over its domain.
    pub flux_linkage_rel: f64,
}

/// The nominal results the bounds are taken around.
pub struct Nominal<'a> {
    /// The mechanics input.
    pub input: &'a MechanicsInput,
    /// The spring's stiffness.
    pub spring: &'a SpringStiffness,
    /// The plate of the dynamics.
    pub plate: &'a Plate,
    /// Contact force, N.
    pub contact_force_n: f64,
    /// Its bound, N.
    pub contact_force_bound_n: f64,
    /// New first resonance, Hz.
    pub f1_hz: f64,
    /// Stick margin.
    pub stick_margin: f64,
    /// Pull-in and drop-out.
    pub statics: &'a Statics,
    /// The voltage-step transient.
    pub transient: &'a Transient,
}

/// The largest |perturbed - nominal| over `runs`; None when the nominal is None (no bound
/// needed: the quantity does not exist) or a run loses the quantity (unbounded).
fn spread(nominal: Option<f64>, runs: &[Option<f64>]) -> Option<f64> {
    let v = nominal?;
    runs.iter()
        .map(|r| r.map(|x| (x - v).abs()))
        .try_fold(0.0f64, |m, d| d.map(|d| m.max(d)))
}

impl Nominal<'_> {
    /// The bounds of the headlines on `model`.
    pub fn bounds(&self, model: &dyn Response) -> Result<MechanicsBounds, MechanicsError> {
        let input = self.input;
        let b = self.contact_force_bound_n;
        let (mut df1, mut dstick) = (0.0f64, 0.0f64);
        for f in [self.contact_force_n - b, self.contact_force_n + b] {
            let r = resonance(input, self.spring, f)?;
            df1 = df1.max((r.carriage.f1_hz - self.f1_hz).abs());
            let s = stick_of(input, &r.chain, &r.contact, f);
            dstick = dstick.max((s.margin - self.stick_margin).abs());
        }
        let (ef, el) = model.worst_relative_bounds();
        let (drive, settings) = step_setup(input);
        let combos = [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)];
        type Run = Result<(Option<f64>, Option<f64>, Option<f64>), MechanicsError>;
        let runs: Vec<Run> = combos
            .par_iter()
            .map(|&(sf, sl)| {
                let scaled = Scaled {
                    inner: model,
                    force_rel: sf * ef,
                    flux_rel: sl * el,
                };
                let pull_in = if sl > 0.0 {
                    dynamics::statics(&scaled, self.plate)?.pull_in_current_a
                } else {
                    None
                };
                let t = dynamics::step_response(&scaled, self.plate, &drive, &settings)?;
                Ok((pull_in, t.operating_time_s, t.release_time_s))
            })
            .collect();
        let runs = runs.into_iter().collect::<Result<Vec<_>, _>>()?;
        let pull: Vec<Option<f64>> = runs.iter().step_by(2).map(|r| r.0).collect();
        let op: Vec<Option<f64>> = runs.iter().map(|r| r.1).collect();
        let rel: Vec<Option<f64>> = runs.iter().map(|r| r.2).collect();
        Ok(MechanicsBounds {
            contact_force_bound_n: Some(b),
            f1_bound_hz: Some(df1),
            stick_margin_bound: Some(dstick),
            pull_in_current_bound_a: spread(self.statics.pull_in_current_a, &pull),
            operating_time_bound_s: spread(self.transient.operating_time_s, &op),
            release_time_bound_s: spread(self.transient.release_time_s, &rel),
            force_rel: ef,
            flux_linkage_rel: el,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::spread;

    #[test]
    fn the_spread_is_the_largest_change_and_none_when_a_run_loses_the_quantity() {
        assert_eq!(spread(Some(1.0), &[Some(1.5), Some(0.8)]), Some(0.5));
        assert_eq!(spread(Some(1.0), &[Some(1.5), None]), None);
        assert_eq!(spread(None, &[Some(1.5)]), None);
    }
}
