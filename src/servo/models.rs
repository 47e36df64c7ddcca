//! The paper's plant and controller models (Section 2, Eqs. 2-9, and Section 4.2, Eq. 11).
//! All frequencies in rad/s inside the transfer functions; tables in Hz as printed.

use super::tf::{ModeTerm, Section, Tf};
use super::ServoError;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Plant gain of the VCM, `K_p` of Eq. 2 (m per A-ish benchmark units times (rad/s)^2).
pub const K_P: f64 = 3.94e9;

/// Table 1 (modes i = 1..7): frequency (Hz), damping ratio, residue `A_i`. Mode 1 is
/// replaced by the `f1`, `zeta1` parameters of [`p_v`].
pub const TABLE1: [(f64, f64, f64); 7] = [
    (90.0, 0.5, 1.0),
    (3000.0, 0.01, -0.01),
    (4100.0, 0.03, -1.0),
    (5000.0, 0.01, 0.3),
    (7000.0, 0.01, -1.0),
    (12300.0, 0.005, 1.0),
    (16400.0, 0.005, -1.0),
];

/// Table 2: secondary actuator frequency (Hz), damping ratio, gain `B_m`.
pub const TABLE2: (f64, f64, f64) = (20000.0, 0.01, 1.0);

/// Table 3 (notches j = 1..5): frequency (Hz), denominator damping `xi_j`, numerator
/// damping `eta_j`.
pub const TABLE3: [(f64, f64, f64); 5] = [
    (4100.0, 0.25, 0.025),
    (5000.0, 0.15, 0.015),
    (7000.0, 0.4, 0.012),
    (12300.0, 0.4, 0.004),
    (16400.0, 0.45, 0.0045),
];

/// Which form of Eq. 11's notch numerator constant to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Eq11Form {
    /// `(40000 pi)^2`, as in Eq. 9: the notch cancels the 20 kHz secondary-actuator mode.
    /// Reproduces the printed SAS margins (see `validation/servo.md`).
    #[default]
    Corrected,
    /// `(4000 pi)^2` as printed.
    Printed,
}

fn w(f_hz: f64) -> f64 {
    2.0 * PI * f_hz
}

/// `P_v(s) = K_p sum_i A_i / (s^2 + 2 zeta_i w_i s + w_i^2)` (Eqs. 2-3, Table 1), with the first
/// mode's frequency `f1_hz` (Hz) and damping `zeta1` as parameters; `gain` is `K_p`.
pub fn p_v(f1_hz: f64, zeta1: f64, gain: f64) -> Result<Tf, ServoError> {
    check_positive("f1_hz", f1_hz)?;
    if !(zeta1.is_finite() && zeta1 >= 0.0) {
        return Err(ServoError::InvalidParameter {
            name: "zeta1".into(),
            value: zeta1,
            problem: "damping ratio must be finite and >= 0".into(),
        });
    }
    let modes = TABLE1
        .iter()
        .enumerate()
        .map(|(i, &(f, z, a))| {
            let (f, z) = if i == 0 { (f1_hz, zeta1) } else { (f, z) };
            ModeTerm {
                omega: w(f),
                zeta: z,
                residue: gain * a,
            }
        })
        .collect();
    Ok(Tf::Modal { modes })
}

/// `P_v` with the first mode replaced by a free rigid body `K_p A_1 / s^2` (no rotational
/// stiffness, the "typical VCM" reference of the 120 Hz current ratio). Evaluation only (its
/// pole at `s = 0` has no state-space realisation here).
pub fn p_v_rigid_value(omega: f64, gain: f64) -> num_complex::Complex64 {
    let s = num_complex::Complex64::new(0.0, omega);
    let mut v = gain * TABLE1[0].2 / (s * s);
    for &(f, z, a) in &TABLE1[1..] {
        v += gain * a / ((s + 2.0 * z * w(f)) * s + w(f) * w(f));
    }
    v
}

/// `P_m(s) = B_m w_m^2 / (s^2 + 2 zeta_m w_m s + w_m^2)` (Eqs. 4-5, Table 2).
pub fn p_m() -> Tf {
    let (f, z, b) = TABLE2;
    Tf::Modal {
        modes: vec![ModeTerm {
            omega: w(f),
            zeta: z,
            residue: b * w(f) * w(f),
        }],
    }
}

/// `C_N = prod_j (s^2 + 2 eta_j w_j s + w_j^2) / (s^2 + 2 xi_j w_j s + w_j^2)` (Eqs. 7-8, Table 3).
pub fn c_n_sections() -> Vec<Section> {
    TABLE3
        .iter()
        .map(|&(f, xi, eta)| Section::notch(w(f), eta, xi))
        .collect()
}

/// `C_v = 3.10e-3 (3s + 1000 pi)(s + 200 pi) / (s (s + 3000 pi)) C_N` (Eq. 6).
pub fn c_v() -> Tf {
    let mut sections = vec![
        Section::first_order(3.0, 1000.0 * PI, 1.0, 3000.0 * PI),
        Section::first_order(1.0, 200.0 * PI, 1.0, 0.0),
    ];
    sections.extend(c_n_sections());
    Tf::Cascade {
        gain: 3.10e-3,
        sections,
    }
}

/// `C_m = 8.20 * 1000 pi / (s + 1000 pi) * (s^2 + 800 pi s + (40000 pi)^2) /
/// (s^2 + 80000 pi s + (40000 pi)^2)` (Eq. 9).
pub fn c_m() -> Tf {
    Tf::Cascade {
        gain: 8.20,
        sections: vec![
            Section::first_order(0.0, 1000.0 * PI, 1.0, 1000.0 * PI),
            Section {
                num: [(40000.0 * PI).powi(2), 800.0 * PI, 1.0],
                den: [(40000.0 * PI).powi(2), 80000.0 * PI, 1.0],
            },
        ],
    }
}

/// `C_SAS = 20.8 * 400 pi / (s + 400 pi) * (s^2 + 800 pi s + c) / (s^2 + 80000 pi s +
/// (40000 pi)^2)` (Eq. 11) with `c = (40000 pi)^2` ([`Eq11Form::Corrected`], default) or the
/// printed `(4000 pi)^2`.
pub fn c_sas(form: Eq11Form) -> Tf {
    let c = match form {
        Eq11Form::Corrected => (40000.0 * PI).powi(2),
        Eq11Form::Printed => (4000.0 * PI).powi(2),
    };
    Tf::Cascade {
        gain: 20.8,
        sections: vec![
            Section::first_order(0.0, 400.0 * PI, 1.0, 400.0 * PI),
            Section {
                num: [c, 800.0 * PI, 1.0],
                den: [(40000.0 * PI).powi(2), 80000.0 * PI, 1.0],
            },
        ],
    }
}

/// Carriage-mode displacement response to acceleration, `1 / (s^2 + 2 zeta w s + w^2)`
/// (s^2, i.e. m per m/s^2), used for the carriage-vibration spectrum model.
pub fn carriage_mode(f_hz: f64, zeta: f64) -> Result<Tf, ServoError> {
    check_positive("carriage mode frequency (Hz)", f_hz)?;
    check_positive("carriage mode damping", zeta)?;
    Ok(Tf::Modal {
        modes: vec![ModeTerm {
            omega: w(f_hz),
            zeta,
            residue: 1.0,
        }],
    })
}

pub(crate) fn check_positive(name: &str, v: f64) -> Result<(), ServoError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ServoError::InvalidParameter {
            name: name.into(),
            value: v,
            problem: "must be finite and > 0".into(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn p_m_has_unit_dc_gain_and_20khz_resonance() {
        let pm = p_m();
        assert!((pm.at(1e-3).norm() - 1.0).abs() < 1e-9);
        // At resonance |P_m| = B_m / (2 zeta_m) = 50.
        assert!((pm.at(w(20000.0)).norm() - 50.0).abs() < 1e-9);
    }

    #[test]
    fn c_m_notch_cancels_p_m_resonance() {
        let cp = |f: f64| (c_m().at(w(f)) * p_m().at(w(f))).norm();
        // The product is smooth through 20 kHz: no 34 dB peak.
        assert!(cp(20000.0) < 1.5 * cp(18000.0));
    }

    #[test]
    fn c_v_has_integrator_and_notches() {
        let cv = c_v();
        // Integrator: |C_v| ~ 1/w at low frequency.
        let r = cv.at(w(0.1)).norm() / cv.at(w(0.2)).norm();
        assert!((r - 2.0).abs() < 1e-3, "{r}");
        // Notch depth at 4.1 kHz: eta/xi = 0.1 relative to the neighbourhood.
        assert!(cv.at(w(4100.0)).norm() < 0.2 * cv.at(w(3000.0)).norm());
    }

    #[test]
    fn invalid_first_mode_is_rejected() {
        for f in [0.0, -90.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                p_v(f, 0.5, K_P),
                Err(ServoError::InvalidParameter { .. })
            ));
        }
        assert!(p_v(90.0, f64::NAN, K_P).is_err());
    }
}
