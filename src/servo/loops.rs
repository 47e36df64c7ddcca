//! The two servo loops: the conventional dual-stage loop of Eq. 1 / Fig. 2 and the
//! secondary-actuator servo (SAS) of Fig. 16.
//!
//! Dual-stage loop (DSA). Signals: position error `e = -(y_v + y_m + v)` (`v` a displacement
//! disturbance at the head, e.g. carriage vibration), secondary-actuator command `u_m = C_m e`,
//! `y_m = P_m u_m`, VCM command `u_v = C_v (e + K u_m)` (the VCM loop is fed the error plus the
//! estimated secondary-actuator displacement `K u_m`), `y_v = P_v (u_v + d)` with `d` the
//! acceleration disturbance at the VCM input. Broken at `e`, the loop gain is
//! `L = (1 + K C_m) C_v P_v + C_m P_m`, and `y_m / d = -C_m P_m P_v / (1 + L)`, Eq. 1 up to the
//! sign.
//!
//! SAS. The VCM is not in the feedback loop (it follows the RRO by feed-forward):
//! `e = -(y_m + v)`, `u_m = C_SAS e`, `L = C_SAS P_m`.

use super::models;
use super::ss::{Interconnection, Signal, StateSpace};
use super::tf::Tf;
use super::ServoError;
use num_complex::Complex64;

/// Time scale of all state-space realisations: 2 pi 10 kHz (rad/s).
pub const OMEGA0: f64 = 2.0 * std::f64::consts::PI * 1.0e4;

/// Exogenous inputs of the closed loops.
pub const IN_D: usize = 0;
/// Input `v`: displacement disturbance at the head, m (`IN_D`: acceleration `d` at the VCM input).
pub const IN_V: usize = 1;
/// Outputs of the closed loops.
pub const OUT_E: usize = 0;
/// Output `y_m`: secondary-actuator displacement, m (`OUT_E`: position error).
pub const OUT_YM: usize = 1;
/// Output `u_v`: the VCM command.
pub const OUT_UV: usize = 2;

/// The dual-stage loop of Eq. 1.
#[derive(Debug, Clone)]
pub struct DsaLoop {
    /// VCM plant (carriage with its first mode).
    pub p_v: Tf,
    /// Secondary-actuator plant.
    pub p_m: Tf,
    /// VCM controller.
    pub c_v: Tf,
    /// Secondary-actuator controller.
    pub c_m: Tf,
    /// Gain `K` of the secondary-actuator displacement estimate `K u_m` (m per unit command).
    pub k: f64,
}

impl DsaLoop {
    /// The paper's loop with first mode `f1_hz` (Hz), damping `zeta1` and estimator gain `k`.
    pub fn paper(f1_hz: f64, zeta1: f64, k: f64) -> Result<Self, ServoError> {
        if !k.is_finite() {
            return Err(ServoError::InvalidParameter {
                name: "k_estimator".into(),
                value: k,
                problem: "must be finite".into(),
            });
        }
        Ok(DsaLoop {
            p_v: models::p_v(f1_hz, zeta1, models::K_P)?,
            p_m: models::p_m(),
            c_v: models::c_v(),
            c_m: models::c_m(),
            k,
        })
    }

    /// Loop gain `L(j omega)` (omega in rad/s).
    pub fn open_loop(&self, omega: f64) -> Complex64 {
        let cm = self.c_m.at(omega);
        (1.0 + self.k * cm) * self.c_v.at(omega) * self.p_v.at(omega) + cm * self.p_m.at(omega)
    }

    /// Sensitivity `S = 1 / (1 + L)`: from head displacement disturbance `v` to error `-e`.
    pub fn sensitivity(&self, omega: f64) -> Complex64 {
        1.0 / (1.0 + self.open_loop(omega))
    }

    /// Complementary sensitivity `T = L / (1 + L)`.
    pub fn complementary_sensitivity(&self, omega: f64) -> Complex64 {
        let l = self.open_loop(omega);
        l / (1.0 + l)
    }

    /// `y_m / d = C_m P_m P_v / (1 + L)` (Eq. 1), m per unit acceleration disturbance.
    pub fn ym_over_d(&self, omega: f64) -> Complex64 {
        self.c_m.at(omega) * self.p_m.at(omega) * self.p_v.at(omega) * self.sensitivity(omega)
    }

    /// `y_m / v = C_m P_m / (1 + L)` (magnitude; sign dropped).
    pub fn ym_over_v(&self, omega: f64) -> Complex64 {
        self.c_m.at(omega) * self.p_m.at(omega) * self.sensitivity(omega)
    }

    /// Closed loop with inputs `[d, v]` and outputs `[e, y_m, u_v]`. With `vibration`, input
    /// `v` is replaced by white acceleration driving that displacement model (m per m/s^2).
    pub fn closed_loop(&self, vibration: Option<&Tf>) -> Result<StateSpace, ServoError> {
        let mut blocks = vec![
            self.c_m.to_state_space(OMEGA0)?,
            self.p_m.to_state_space(OMEGA0)?,
            self.c_v.to_state_space(OMEGA0)?,
            self.p_v.to_state_space(OMEGA0)?,
        ];
        let (cm, pm, cv, pv) = (0, 1, 2, 3);
        let v_terms: Vec<(Signal, f64)> = match vibration {
            Some(g) => {
                blocks.push(g.to_state_space(OMEGA0)?);
                vec![(Signal::Block(4), -1.0)]
            }
            None => vec![(Signal::Exogenous(IN_V), -1.0)],
        };
        let mut e = vec![(Signal::Block(pv), -1.0), (Signal::Block(pm), -1.0)];
        e.extend(v_terms);
        let mut ic = Interconnection::new(blocks, 2);
        ic.feed(cm, &e);
        ic.feed(pm, &[(Signal::Block(cm), 1.0)]);
        let mut cv_in = e.clone();
        cv_in.push((Signal::Block(cm), self.k));
        ic.feed(cv, &cv_in);
        ic.feed(
            pv,
            &[(Signal::Block(cv), 1.0), (Signal::Exogenous(IN_D), 1.0)],
        );
        if vibration.is_some() {
            ic.feed(4, &[(Signal::Exogenous(IN_V), 1.0)]);
        }
        ic.output(&e);
        ic.output(&[(Signal::Block(pm), 1.0)]);
        ic.output(&[(Signal::Block(cv), 1.0)]);
        ic.build()
    }
}

/// The secondary-actuator servo of Fig. 16.
#[derive(Debug, Clone)]
pub struct SasLoop {
    /// Secondary-actuator plant.
    pub p_m: Tf,
    /// SAS controller (Eq. 11).
    pub c_sas: Tf,
}

impl SasLoop {
    /// The paper's SAS loop with Eq. 11 read as `form`.
    pub fn paper(form: models::Eq11Form) -> Self {
        SasLoop {
            p_m: models::p_m(),
            c_sas: models::c_sas(form),
        }
    }

    /// Loop gain `L = C_SAS P_m` at `omega` (rad/s).
    pub fn open_loop(&self, omega: f64) -> Complex64 {
        self.c_sas.at(omega) * self.p_m.at(omega)
    }

    /// Sensitivity `S = 1 / (1 + L)` at `omega` (rad/s).
    pub fn sensitivity(&self, omega: f64) -> Complex64 {
        1.0 / (1.0 + self.open_loop(omega))
    }

    /// Complementary sensitivity `T = L / (1 + L)`.
    pub fn complementary_sensitivity(&self, omega: f64) -> Complex64 {
        let l = self.open_loop(omega);
        l / (1.0 + l)
    }

    /// `y_m / v = C_SAS P_m / (1 + L)` (complementary sensitivity; sign dropped).
    pub fn ym_over_v(&self, omega: f64) -> Complex64 {
        self.open_loop(omega) * self.sensitivity(omega)
    }

    /// Closed loop with inputs `[d (unused), v]` and outputs `[e, y_m]`; `vibration` as for
    /// [`DsaLoop::closed_loop`].
    pub fn closed_loop(&self, vibration: Option<&Tf>) -> Result<StateSpace, ServoError> {
        let mut blocks = vec![
            self.c_sas.to_state_space(OMEGA0)?,
            self.p_m.to_state_space(OMEGA0)?,
        ];
        let v_terms: Vec<(Signal, f64)> = match vibration {
            Some(g) => {
                blocks.push(g.to_state_space(OMEGA0)?);
                vec![(Signal::Block(2), -1.0)]
            }
            None => vec![(Signal::Exogenous(IN_V), -1.0)],
        };
        let mut e = vec![(Signal::Block(1), -1.0)];
        e.extend(v_terms);
        let mut ic = Interconnection::new(blocks, 2);
        ic.feed(0, &e);
        ic.feed(1, &[(Signal::Block(0), 1.0)]);
        if vibration.is_some() {
            ic.feed(2, &[(Signal::Exogenous(IN_V), 1.0)]);
        }
        ic.output(&e);
        ic.output(&[(Signal::Block(1), 1.0)]);
        ic.build()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::servo::models::Eq11Form;

    #[test]
    fn closed_loop_state_space_matches_block_algebra() {
        let dsa = DsaLoop::paper(210.0, 0.5, 1.0).expect("loop");
        let cl = dsa.closed_loop(None).expect("closed loop");
        for f in [20.0, 300.0, 4000.0, 12300.0] {
            let w = 2.0 * std::f64::consts::PI * f;
            let s = cl.response(w, OUT_E, IN_V).expect("S");
            assert!((s + dsa.sensitivity(w)).norm() < 1e-9 * dsa.sensitivity(w).norm());
            let ym = cl.response(w, OUT_YM, IN_D).expect("ym/d");
            assert!((ym + dsa.ym_over_d(w)).norm() < 1e-9 * dsa.ym_over_d(w).norm());
        }
        let sas = SasLoop::paper(Eq11Form::Corrected);
        let cl = sas.closed_loop(None).expect("closed loop");
        for f in [20.0, 4000.0] {
            let w = 2.0 * std::f64::consts::PI * f;
            let t = cl.response(w, OUT_YM, IN_V).expect("T");
            assert!((t + sas.ym_over_v(w)).norm() < 1e-9 * sas.ym_over_v(w).norm());
        }
    }
}
