//! Validation cases of the mechanics stage (documented in `validation/mechanics.md`): closed
//! forms first (frame model, dynamics, contact), then the paper's numbers where the comparison
//! is meaningful as pass/fail. Paper figures that depend on unknown dimensions (operating time,
//! contact force, f1) are compared in the note, not here. Runs in well under a second.

use super::analytic::{constant_circuit, ReluctanceModel};
use super::contact::{self, Elastic};
use super::dynamics::{self, Drive, Plate, TransientSettings};
use super::frame::Section;
use super::spring::{Spring, SpringMaterial};
use crate::case::CaseResult;

const SRC_CF: &str = "closed form";

fn four_arm(shear: bool) -> Spring {
    let mut s = Spring::cross(
        4,
        1.5e-3,
        6.5e-3,
        1.5e-3,
        0.1e-3,
        SpringMaterial::c5191p_h(),
    );
    s.shear_deformation = shear;
    s
}

fn nan_on_err<T>(r: Result<T, super::MechanicsError>, f: impl Fn(T) -> f64) -> f64 {
    r.map(f).unwrap_or(f64::NAN)
}

/// All mechanics validation cases.
pub fn validation_cases() -> Vec<CaseResult> {
    let mut out = Vec::new();
    let e = 110e9;
    let (l, w, t): (f64, f64, f64) = (5e-3, 1.5e-3, 0.1e-3);
    // 1. Four guided arms, Euler-Bernoulli: k_z = 4 E w t^3 / L^3.
    let eb = four_arm(false).stiffness();
    out.push(CaseResult::relative(
        "mech-spring-kz-4arm",
        "closed form 4 E w t^3 / L^3",
        "k_z (N/m)",
        4.0 * e * w * t.powi(3) / l.powi(3),
        nan_on_err(eb, |k| k.axial_n_per_m),
        1e-6,
    ));
    // 2. In-plane: 2 E w t / L + 2 E t w^3 / L^3 (Euler-Bernoulli).
    out.push(CaseResult::relative(
        "mech-spring-kx-4arm",
        "closed form 2 E w t / L + 2 E t w^3 / L^3",
        "k_x (N/m)",
        2.0 * e * w * t / l + 2.0 * e * t * w.powi(3) / l.powi(3),
        nan_on_err(four_arm(false).stiffness(), |k| k.lateral_n_per_m),
        1e-6,
    ));
    // 3. Timoshenko: strong-axis term / (1 + Phi).
    let sec = Section::rectangle(e, 0.33, w, t, true);
    let phi = sec.phi(sec.iz_m4, l);
    out.push(CaseResult::relative(
        "mech-spring-kx-4arm-timoshenko",
        "closed form, strong-axis bending / (1 + Phi)",
        "k_x (N/m)",
        2.0 * e * w * t / l + 2.0 * e * t * w.powi(3) / (l.powi(3) * (1.0 + phi)),
        nan_on_err(four_arm(true).stiffness(), |k| k.lateral_n_per_m),
        1e-6,
    ));
    // 4. Guided-beam root stress at 50 um stroke: sigma = 6 E d t / (2 L^2).
    let d = 50e-6;
    out.push(CaseResult::relative(
        "mech-spring-stroke-stress",
        "closed form guided beam 3 E d t / L^2",
        "max stress (Pa)",
        3.0 * e * d * t / (l * l),
        nan_on_err(four_arm(false).stress_at_stroke(d), |s| s.max_von_mises_pa),
        1e-6,
    ));
    // 5. Paper: k = 5000 N/m out of plane, with the prototype's ASSUMED round dimensions
    //    (tolerance 10 %: the dimensions are not from the paper and not fitted).
    out.push(CaseResult::relative(
        "mech-spring-kz-paper",
        "paper Sect. 4 (k = 5000 N/m); assumed spring dimensions",
        "k_z (N/m)",
        5000.0,
        nan_on_err(four_arm(true).stiffness(), |k| k.axial_n_per_m),
        0.10,
    ));
    // 6. Hertz-Mindlin ratio k_t / k_n = 2 (1 - nu) / (2 - nu) for identical bodies.
    let al = Elastic {
        youngs_modulus_pa: 71e9,
        poisson: 0.33,
    };
    let h = contact::hertz(1.24, 2e-3, &al, &al);
    out.push(CaseResult::relative(
        "mech-mindlin-ratio",
        "Johnson, Contact Mechanics, eq. 7.42",
        "k_t / k_n",
        2.0 * (1.0 - 0.33) / (2.0 - 0.33),
        h.tangential_stiffness_n_per_m / h.normal_stiffness_n_per_m,
        1e-12,
    ));
    out.extend(dynamic_cases());
    out
}

fn dynamic_cases() -> Vec<CaseResult> {
    let mut out = Vec::new();
    let plate = Plate {
        mass_kg: 1e-3,
        stiffness_n_per_m: 5000.0,
        damping_n_s_per_m: 0.0,
        gap0_m: 62.4e-6,
        clearance_m: 50e-6,
    };
    // 7. Constant force on a spring-mass: contact at acos(1 - c k / F0) / w + 1.5 L / R.
    let (l_h, v, r) = (1e-6, 5.0, 10.0);
    let f0 = 20.0 * (v / r) * (v / r);
    let w = (plate.stiffness_n_per_m / plate.mass_kg).sqrt();
    let t_exact =
        (1.0 - plate.clearance_m * plate.stiffness_n_per_m / f0).acos() / w + 1.5 * l_h / r;
    let constant = constant_circuit(20.0, l_h);
    let t = dynamics::step_response(
        &constant,
        &plate,
        &Drive {
            supply_voltage_v: v,
            resistance_ohm: r,
        },
        &TransientSettings::default(),
    )
    .ok()
    .and_then(|tr| tr.operating_time_s)
    .unwrap_or(f64::NAN);
    out.push(CaseResult::relative(
        "mech-dyn-constant-force",
        SRC_CF,
        "contact time (s)",
        t_exact,
        t,
        1e-6,
    ));
    // 8. Energy balance to contact with a consistent (reluctance) model.
    let model = ReluctanceModel::test_actuator().response((5e-6, 120e-6), 0.3);
    let mut p2 = plate;
    p2.damping_n_s_per_m = 2.0 * 0.02 * (5000.0f64 * 1e-3).sqrt();
    let resid = dynamics::step_response(
        &model,
        &p2,
        &Drive {
            supply_voltage_v: 5.0,
            resistance_ohm: 34.5,
        },
        &TransientSettings::default(),
    )
    .ok()
    .map_or(f64::NAN, |tr| tr.energy_to_contact.electrical_residual_rel);
    out.push(CaseResult::absolute(
        "mech-dyn-energy-balance",
        "conservation: V i = R i^2 + dW/dt + F v",
        "relative residual",
        0.0,
        resid,
        2e-3,
    ));
    out
}

// The cases run once in `cargo test`, with every stage's: the integration test
// `design::every_validation_case_of_every_stage_passes`.
