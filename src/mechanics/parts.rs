//! The parts of the mechanics evaluation that need no magnetic model: the contact's stiffness,
//! lateral chain and new first resonance at a normal force ([`resonance`]), the friction and
//! tilt margin of the contact ([`stick_of`]) and the voltage-step drive of the dynamics
//! ([`step_setup`]). [`super::evaluate()`] and [`super::bounds`] both build on them.

use serde::{Deserialize, Serialize};

use super::contact::{self, CarriageMode, ElasticFace, HertzContact, LateralChain, TipCondition};
use super::dynamics::{Drive, TransientSettings};
use super::input::{MechanicsInput, TipShape};
use super::spring::SpringStiffness;
use super::MechanicsError;

/// Friction margin of the activated contact.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct Stick {
    /// mu F_n, N.
    pub friction_limit_n: f64,
    /// Largest carriage amplitude at the contact that sticks: mu F_n / k_chain, m.
    pub stick_amplitude_m: f64,
    /// Flat tip only: the tangential force at which the moment carried by the face
    /// (|moment arm| x F_t) reaches the lift-off limit F_n a / 3, N (`None` for a sphere).
    pub tilt_limit_n: Option<f64>,
    /// The smaller of the friction and tilt limits over k_chain, m.
    pub limiting_amplitude_m: f64,
    /// Expected air-flow vibration amplitude at the contact (input), m.
    pub expected_amplitude_m: f64,
    /// limiting amplitude / expected amplitude (> 1: the contact holds).
    pub margin: f64,
}

/// The friction (and, for a flat tip, tilt) limit of the contact at the normal force `f_n` (N)
/// against the expected air-flow amplitude.
pub fn stick_of(
    input: &MechanicsInput,
    chain: &LateralChain,
    hz: &HertzContact,
    f_n: f64,
) -> Stick {
    let c = &input.contact;
    let limit = c.friction_coefficient * f_n.max(0.0);
    let per_k = |f: f64| {
        if chain.chain_n_per_m > 0.0 {
            f / chain.chain_n_per_m
        } else {
            0.0
        }
    };
    let tilt = match chain.tip_condition {
        TipCondition::Guided | TipCondition::Restrained if chain.moment_arm_m.abs() > 0.0 => {
            Some(f_n.max(0.0) * hz.contact_radius_m / 3.0 / chain.moment_arm_m.abs())
        }
        TipCondition::Guided | TipCondition::Restrained => Some(f64::INFINITY),
        TipCondition::Pinned => None,
    };
    let x_lim = per_k(limit.min(tilt.unwrap_or(f64::INFINITY)));
    Stick {
        friction_limit_n: limit,
        stick_amplitude_m: per_k(limit),
        tilt_limit_n: tilt,
        limiting_amplitude_m: x_lim,
        expected_amplitude_m: c.airflow_amplitude_m,
        margin: x_lim / c.airflow_amplitude_m,
    }
}

/// The drive circuit and the settings of the voltage-step transient of `input`.
pub fn step_setup(input: &MechanicsInput) -> (Drive, TransientSettings) {
    let d = &input.drive;
    (
        Drive {
            supply_voltage_v: d.supply_voltage_v,
            resistance_ohm: d.total_resistance_ohm(),
        },
        TransientSettings {
            hold_s: d.hold_s,
            ..TransientSettings::default()
        },
    )
}

/// The contact, the lateral chain and the carriage's new mode for a normal force `f_n` (N; <= 0:
/// no contact, the carriage keeps its own mode).
#[derive(Debug, Clone)]
pub struct Resonance {
    /// The contact's stiffness.
    pub contact: HertzContact,
    /// The lateral chain from the spring to the contact.
    pub chain: LateralChain,
    /// The carriage's new first mode.
    pub carriage: CarriageMode,
    /// The elastic face (flat tip with `face_radius_mm`).
    pub face: Option<ElasticFace>,
}

/// Contact stiffness, lateral chain and new first resonance at the normal force `f_n`, N. This is
/// the part of [`super::evaluate::evaluate`] that needs no magnetic map (the calibration evaluates f1 with it).
pub fn resonance(
    input: &MechanicsInput,
    spring: &SpringStiffness,
    f_n: f64,
) -> Result<Resonance, MechanicsError> {
    let c = &input.contact;
    let mv = &input.moving;
    let face = 0.5 * mv.shaft_diameter_m;
    let (hz, tip, crown) = match (c.tip_shape, c.face_radius_m) {
        (TipShape::Sphere, _) => (
            contact::hertz(f_n.max(0.0), c.tip_radius_m, &c.tip, &c.carriage_surface),
            TipCondition::Pinned,
            None,
        ),
        (TipShape::Flat, None) => (
            contact::flat_punch(f_n.max(0.0), face, &c.tip, &c.carriage_surface),
            TipCondition::Guided,
            None,
        ),
        (TipShape::Flat, Some(a)) => {
            let ef = contact::elastic_face(f_n.max(0.0), a, &c.tip, &c.carriage_surface);
            (ef.contact, TipCondition::Restrained, Some(ef))
        }
    };
    let shaft = contact::shaft_tip_compliance(mv.shaft_diameter_m, mv.tip_height_m, &mv.shaft);
    let chain = contact::lateral_chain_restrained(
        spring,
        mv.tip_height_m,
        shaft,
        hz.tangential_stiffness_n_per_m,
        tip,
        crown.map(|c| c.rotational_stiffness_nm_per_rad),
    )
    .ok_or(MechanicsError::Singular {
        matrix: "spring hub stiffness",
        meaning: "the spring does not restrain the hub in every direction: no lateral chain",
    })?;
    let car = &input.carriage;
    let mode = contact::carriage_mode(
        car.inertia_kg_m2,
        car.own_mode_hz,
        car.own_damping_ratio,
        c.radius_from_pivot_m,
        if f_n > 0.0 { chain.chain_n_per_m } else { 0.0 },
        if f_n > 0.0 { mv.mass_kg } else { 0.0 },
        c.loss_factor,
    );
    Ok(Resonance {
        contact: hz,
        chain,
        carriage: mode,
        face: crown,
    })
}
