//! The mechanics evaluation: spring, moving part, dynamics and contact from an input and a
//! magnetic response ([`Response`]), into one serialisable [`MechanicsReport`].

use serde::{Deserialize, Serialize};

use super::contact::{CarriageMode, ElasticFace, HertzContact, LateralChain};
use super::dynamics::{self, Plate, SineResponse, Statics, Transient};
use super::input::{Eq10Reading, MechanicsInput};
pub use super::parts::{resonance, Resonance, Stick};
use super::parts::{step_setup, stick_of};
use super::spring::{SpringStiffness, SpringStress};
use super::MechanicsError;
use crate::fem::response::Response;

/// Contact force by the three readings of Eq. 10, N.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct Eq10Readings {
    /// F(g0 - c, I) - k c (physically consistent; the default).
    pub remaining_gap_n: f64,
    /// F(g0 - c, I) - k (g0 - c): z the remaining gap in both terms.
    pub literal_remaining_gap_n: f64,
    /// F(g0, I) - k g0: z the rest gap in both terms.
    pub literal_rest_gap_n: f64,
    /// Magnetic force at the remaining gap, N.
    pub magnetic_at_contact_n: f64,
    /// Bound on `magnetic_at_contact_n` from the magnetic model, N.
    pub magnetic_at_contact_bound_n: f64,
    /// Magnetic force at the rest gap, N.
    pub magnetic_at_rest_n: f64,
    /// Bound on `magnetic_at_rest_n` from the magnetic model, N.
    pub magnetic_at_rest_bound_n: f64,
}

/// The coil circuit as resolved.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct DriveSummary {
    /// Supply voltage, V.
    pub supply_voltage_v: f64,
    /// Coil resistance, ohm.
    pub coil_resistance_ohm: f64,
    /// Series resistance in the circuit, ohm.
    pub series_resistance_ohm: f64,
    /// V / (R_coil + R_series), A.
    pub steady_current_a: f64,
    /// L = lambda / i at the rest gap and the steady current, H.
    pub inductance_rest_h: f64,
}

/// Everything the mechanics stage computes.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MechanicsReport {
    /// The input file.
    pub source: String,
    /// The spring's stiffness (frame model).
    pub spring: SpringStiffness,
    /// Out-of-plane stiffness used by dynamics and contact (frame model or the override), N/m.
    pub stiffness_used_n_per_m: f64,
    /// Where `stiffness_used_n_per_m` comes from.
    pub stiffness_origin: String,
    /// Stress with the hub at the clearance (operating stroke).
    pub spring_stress_operating: SpringStress,
    /// Stress with the hub at the full gap (plate on the stator, worst case).
    pub spring_stress_full: SpringStress,
    /// Moving mass, kg.
    pub moving_mass_kg: f64,
    /// Where the mass comes from ("explicit" or the geometry regions).
    pub mass_source: String,
    /// The lateral chain from the spring to the contact.
    pub chain: LateralChain,
    /// Current of the contact-force estimate, A.
    pub contact_current_a: f64,
    /// The reading of Eq. 10 used for `contact_force_n`.
    pub eq10_reading: Eq10Reading,
    /// All three readings of Eq. 10.
    pub eq10: Eq10Readings,
    /// Normal force at the contact by the chosen reading, N (<= 0: no contact).
    pub contact_force_n: f64,
    /// The contact's stiffness (Hertz, flat punch or elastic face).
    pub hertz: HertzContact,
    /// The elastic face's contact and rotational restraint (`contact.face_radius_mm` given).
    pub face: Option<ElasticFace>,
    /// The carriage's new first mode.
    pub carriage: CarriageMode,
    /// Friction margin of the contact.
    pub stick: Stick,
    /// The coil circuit.
    pub drive: DriveSummary,
    /// Pull-in and static equilibria.
    pub statics: Statics,
    /// Voltage-step response with the static magnetic map.
    pub transient: Transient,
    /// Sinusoidal-current response.
    pub sine: SineResponse,
    /// Error bounds of the headline numbers from the magnetic model.
    pub bounds: super::bounds::MechanicsBounds,
    /// Every ASSUMED default used.
    pub assumptions: Vec<String>,
}

/// The keys `stiffact mechanics` prints.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MechanicsSummary {
    /// Spring's out-of-plane stiffness, N/m.
    pub spring_axial_n_per_m: f64,
    /// Spring's lateral stiffness, N/m.
    pub spring_lateral_n_per_m: f64,
    /// Spring's rocking stiffness, N m/rad.
    pub spring_rocking_nm_per_rad: f64,
    /// Lateral stiffness at the tip, N/m.
    pub tip_lateral_n_per_m: f64,
    /// The path that dominates the tip's lateral compliance.
    pub tip_lateral_dominant_path: String,
    /// Current of the contact-force estimate, A.
    pub contact_current_a: f64,
    /// Contact normal force, N.
    pub contact_force_n: f64,
    /// Bound on `contact_force_n` from the magnetic model, N (null: no bound available).
    pub contact_force_bound_n: Option<f64>,
    /// Magnetic force at the rest gap and the contact current, N.
    pub magnetic_force_rest_n: f64,
    /// Bound on `magnetic_force_rest_n`, N.
    pub magnetic_force_rest_bound_n: Option<f64>,
    /// Magnetic force at the contact gap and the contact current, N.
    pub magnetic_force_contact_n: f64,
    /// Bound on `magnetic_force_contact_n`, N.
    pub magnetic_force_contact_bound_n: Option<f64>,
    /// Tangential contact stiffness, N/m.
    pub contact_tangential_n_per_m: f64,
    /// Rotational stiffness imparted to the carriage, N m/rad.
    pub rotational_stiffness_nm_per_rad: f64,
    /// New first resonance, Hz.
    pub f1_hz: f64,
    /// Bound on `f1_hz`, Hz.
    pub f1_bound_hz: Option<f64>,
    /// Its damping ratio.
    pub zeta1: f64,
    /// Friction margin (> 1: the contact holds).
    pub stick_margin: f64,
    /// Bound on `stick_margin`.
    pub stick_margin_bound: Option<f64>,
    /// Voltage step to contact, s.
    pub operating_time_s: Option<f64>,
    /// Bound on `operating_time_s`, s.
    pub operating_time_bound_s: Option<f64>,
    /// Switch-off to loss of contact, s.
    pub release_time_s: Option<f64>,
    /// Bound on `release_time_s`, s.
    pub release_time_bound_s: Option<f64>,
    /// Static pull-in current, A.
    pub pull_in_current_a: Option<f64>,
    /// Bound on `pull_in_current_a`, A.
    pub pull_in_current_bound_a: Option<f64>,
    /// Moving mass, kg.
    pub moving_mass_kg: f64,
    /// Fatigue safety factor of the spring at the full stroke.
    pub spring_safety_factor_fatigue: f64,
}

impl MechanicsReport {
    /// The keys `stiffact mechanics` prints.
    pub fn summary(&self) -> MechanicsSummary {
        let b = &self.bounds;
        MechanicsSummary {
            spring_axial_n_per_m: self.spring.axial_n_per_m,
            spring_lateral_n_per_m: self.spring.lateral_n_per_m,
            spring_rocking_nm_per_rad: self.spring.rocking_nm_per_rad,
            tip_lateral_n_per_m: self.chain.tip_lateral_n_per_m,
            tip_lateral_dominant_path: self.chain.dominant.clone(),
            contact_current_a: self.contact_current_a,
            contact_force_n: self.contact_force_n,
            contact_force_bound_n: b.contact_force_bound_n,
            magnetic_force_rest_n: self.eq10.magnetic_at_rest_n,
            magnetic_force_rest_bound_n: b
                .contact_force_bound_n
                .map(|_| self.eq10.magnetic_at_rest_bound_n),
            magnetic_force_contact_n: self.eq10.magnetic_at_contact_n,
            magnetic_force_contact_bound_n: b
                .contact_force_bound_n
                .map(|_| self.eq10.magnetic_at_contact_bound_n),
            contact_tangential_n_per_m: self.hertz.tangential_stiffness_n_per_m,
            rotational_stiffness_nm_per_rad: self.carriage.rotational_stiffness_nm_per_rad,
            f1_hz: self.carriage.f1_hz,
            f1_bound_hz: b.f1_bound_hz,
            zeta1: self.carriage.zeta1,
            stick_margin: self.stick.margin,
            stick_margin_bound: b.stick_margin_bound,
            operating_time_s: self.transient.operating_time_s,
            operating_time_bound_s: b.operating_time_bound_s,
            release_time_s: self.transient.release_time_s,
            release_time_bound_s: b.release_time_bound_s,
            pull_in_current_a: self.statics.pull_in_current_a,
            pull_in_current_bound_a: b.pull_in_current_bound_a,
            moving_mass_kg: self.moving_mass_kg,
            spring_safety_factor_fatigue: self.spring_stress_full.safety_factor_fatigue,
        }
    }
}

/// The largest current the dynamics drive the response to: the steady current V / R and the
/// sine amplitude (the contact force is taken at its exact point, [`Response::force_at_point`]).
fn required_current_a(input: &MechanicsInput) -> f64 {
    let d = &input.drive;
    let i_ss = d.supply_voltage_v / d.total_resistance_ohm();
    i_ss.max(d.sine_amplitude_a.unwrap_or(0.0))
}

/// Runs the whole mechanics evaluation. `current_a` overrides the contact current.
pub fn evaluate(
    input: &MechanicsInput,
    model: &dyn Response,
    current_a: Option<f64>,
) -> Result<MechanicsReport, MechanicsError> {
    let interp = model;
    check_map_gaps(input, interp)?;
    let i_c = contact_current(input, interp, current_a)?;
    let sp = spring_part(input)?;
    let c = &input.contact;
    let plate = plate_of(input, sp.k);
    let eq10 = eq10_readings(input, interp, sp.k, i_c)?;
    let f_n = eq10.chosen(c.eq10_reading);
    let Resonance {
        contact: hz,
        chain,
        carriage: mode,
        face: crown,
    } = resonance(input, &sp.spring, f_n).map_err(|e| {
        e.during(format!(
            "contact and carriage resonance at the contact force {f_n:.4} N"
        ))
    })?;
    let stick = stick_of(input, &chain, &hz, f_n);
    let motion = plate_motion(input, interp, &plate, i_c)?;
    let drive = drive_summary(input, interp)?;
    let bounds = super::bounds::Nominal {
        input,
        spring: &sp.spring,
        plate: &plate,
        contact_force_n: f_n,
        contact_force_bound_n: eq10.chosen_bound(c.eq10_reading),
        f1_hz: mode.f1_hz,
        stick_margin: stick.margin,
        statics: &motion.statics,
        transient: &motion.transient,
    }
    .bounds(interp)?;
    Ok(MechanicsReport {
        source: input.source.clone(),
        spring: sp.spring,
        stiffness_used_n_per_m: sp.k,
        stiffness_origin: sp.origin,
        spring_stress_operating: sp.stress_operating,
        spring_stress_full: sp.stress_full,
        moving_mass_kg: input.moving.mass_kg,
        mass_source: input.moving.mass_source.clone(),
        chain,
        contact_current_a: i_c,
        eq10_reading: c.eq10_reading,
        eq10,
        contact_force_n: f_n,
        hertz: hz,
        face: crown,
        carriage: mode,
        stick,
        drive,
        statics: motion.statics,
        transient: motion.transient,
        sine: motion.sine,
        bounds,
        assumptions: input.assumptions.clone(),
    })
}

/// The map's gaps must cover the plate's travel, from the contact gap to the rest gap.
fn check_map_gaps(input: &MechanicsInput, interp: &dyn Response) -> Result<(), MechanicsError> {
    let c = &input.contact;
    let (g0, cl) = (c.gap_m, c.clearance_m);
    let (glo, ghi) = interp.gap_range_m();
    if glo > (g0 - cl) * (1.0 + 1e-9) || ghi < g0 * (1.0 - 1e-9) {
        return Err(MechanicsError::Map(format!(
            "gaps {:.4} to {:.4} um do not cover the plate's travel from the contact gap \
             {:.4} um to the rest gap {:.4} um (gap.nominal_um - contact.clearance_um)",
            glo * 1e6,
            ghi * 1e6,
            (g0 - cl) * 1e6,
            g0 * 1e6
        )));
    }
    Ok(())
}

/// The contact current (the override or `drive.contact_current_a`, A), positive, with the map
/// covering every current the evaluation needs.
fn contact_current(
    input: &MechanicsInput,
    interp: &dyn Response,
    current_a: Option<f64>,
) -> Result<f64, MechanicsError> {
    let i_c = current_a.unwrap_or(input.drive.contact_current_a);
    if !(i_c.is_finite() && i_c > 0.0) {
        return Err(MechanicsError::ContactCurrent { current_a: i_c });
    }
    let need = required_current_a(input);
    if need > interp.max_current_a() {
        return Err(MechanicsError::Map(format!(
            "currents up to {} A do not cover the {need} A needed (the larger of the \
             steady current drive.supply_voltage_v / R and drive.sine_amplitude_a)",
            interp.max_current_a()
        )));
    }
    Ok(i_c)
}

/// The spring's stiffness, the out-of-plane stiffness used and its origin, and the stresses at
/// the two strokes.
struct SpringPart {
    spring: SpringStiffness,
    /// N/m.
    k: f64,
    origin: String,
    stress_operating: SpringStress,
    stress_full: SpringStress,
}

fn spring_part(input: &MechanicsInput) -> Result<SpringPart, MechanicsError> {
    let c = &input.contact;
    let spring = input
        .spring
        .stiffness()
        .map_err(|e| e.during("spring stiffness (frame model of [spring])"))?;
    let (k, origin) = match input.axial_stiffness_override_n_per_m {
        Some(k) => (k, "spring.axial_stiffness_n_per_m (override)".to_string()),
        None => (spring.axial_n_per_m, "frame model".to_string()),
    };
    let stress_operating = input
        .spring
        .stress_at_stroke(c.clearance_m)
        .map_err(|e| e.during("spring stress at the clearance stroke (contact.clearance_um)"))?;
    let stress_full = input
        .spring
        .stress_at_stroke(c.gap_m)
        .map_err(|e| e.during("spring stress at the full stroke (gap.nominal_um)"))?;
    Ok(SpringPart {
        spring,
        k,
        origin,
        stress_operating,
        stress_full,
    })
}

/// The moving plate of the dynamics with the out-of-plane stiffness `k` (N/m).
fn plate_of(input: &MechanicsInput, k: f64) -> Plate {
    let mv = &input.moving;
    Plate {
        mass_kg: mv.mass_kg,
        stiffness_n_per_m: k,
        damping_n_s_per_m: 2.0 * mv.damping_ratio * (k * mv.mass_kg).sqrt(),
        gap0_m: input.contact.gap_m,
        clearance_m: input.contact.clearance_m,
    }
}

/// The magnetic forces at the contact and rest gaps at the contact current `i_c` (A) and the
/// three readings of Eq. 10 with the stiffness `k` (N/m).
fn eq10_readings(
    input: &MechanicsInput,
    interp: &dyn Response,
    k: f64,
    i_c: f64,
) -> Result<Eq10Readings, MechanicsError> {
    let (g0, cl) = (input.contact.gap_m, input.contact.clearance_m);
    let f_contact = interp.force_at_point(g0 - cl, i_c).map_err(|e| {
        MechanicsError::from(e).during(format!(
            "magnetic force at the contact gap {:.4} um and the contact current {i_c} A",
            (g0 - cl) * 1e6
        ))
    })?;
    let f_rest = interp.force_at_point(g0, i_c).map_err(|e| {
        MechanicsError::from(e).during(format!(
            "magnetic force at the rest gap {:.4} um and the contact current {i_c} A",
            g0 * 1e6
        ))
    })?;
    Ok(Eq10Readings::from_forces(
        input,
        k,
        (f_contact.value, f_contact.bound),
        (f_rest.value, f_rest.bound),
    ))
}

impl Eq10Readings {
    /// The contact force by `reading`, N.
    pub fn chosen(&self, reading: Eq10Reading) -> f64 {
        match reading {
            Eq10Reading::RemainingGap => self.remaining_gap_n,
            Eq10Reading::LiteralRemainingGap => self.literal_remaining_gap_n,
            Eq10Reading::LiteralRestGap => self.literal_rest_gap_n,
        }
    }

    /// The bound of the contact force by `reading` (that of the magnetic force it reads; the
    /// spring term is exact), N.
    pub fn chosen_bound(&self, reading: Eq10Reading) -> f64 {
        match reading {
            Eq10Reading::RemainingGap | Eq10Reading::LiteralRemainingGap => {
                self.magnetic_at_contact_bound_n
            }
            Eq10Reading::LiteralRestGap => self.magnetic_at_rest_bound_n,
        }
    }
}

/// The contact force (N) at the contact current `i_c` (A) by the file's reading of Eq. 10, and
/// its bound from the magnetic model's (N): the number [`evaluate`] reports as
/// `contact_force_n`, without the dynamics.
pub fn contact_force(
    input: &MechanicsInput,
    model: &dyn Response,
    i_c: f64,
) -> Result<(f64, f64), MechanicsError> {
    let sp = spring_part(input)?;
    let e = eq10_readings(input, model, sp.k, i_c)?;
    let r = input.contact.eq10_reading;
    Ok((e.chosen(r), e.chosen_bound(r)))
}

/// The plate's statics, voltage-step transient and sinusoidal response.
struct PlateMotion {
    statics: Statics,
    transient: Transient,
    sine: SineResponse,
}

fn plate_motion(
    input: &MechanicsInput,
    interp: &dyn Response,
    plate: &Plate,
    i_c: f64,
) -> Result<PlateMotion, MechanicsError> {
    let d = &input.drive;
    let (drive, settings) = step_setup(input);
    let statics = dynamics::statics(interp, plate)
        .map_err(|e| e.during("plate statics (pull-in current, spring against magnet)"))?;
    let transient = dynamics::step_response(interp, plate, &drive, &settings).map_err(|e| {
        e.during(format!(
            "voltage-step transient (drive.supply_voltage_v = {} V through {:.4} ohm, hold {})",
            d.supply_voltage_v,
            d.total_resistance_ohm(),
            d.hold_s
                .map_or("8 time constants after contact".into(), |h| format!(
                    "drive.hold_ms = {} ms",
                    h * 1e3
                ))
        ))
    })?;
    let sine_amp = d
        .sine_amplitude_a
        .unwrap_or(0.5 * statics.pull_in_current_a.unwrap_or(i_c));
    let sine =
        dynamics::sine_response(interp, plate, d.sine_frequency_hz, sine_amp, 3).map_err(|e| {
            e.during(format!(
                "sinusoidal response (drive.sine_frequency_hz = {} Hz, amplitude {sine_amp:.4} A)",
                d.sine_frequency_hz
            ))
        })?;
    Ok(PlateMotion {
        statics,
        transient,
        sine,
    })
}

/// The circuit as resolved, with the inductance at the rest gap and the steady current.
fn drive_summary(
    input: &MechanicsInput,
    interp: &dyn Response,
) -> Result<DriveSummary, MechanicsError> {
    let d = &input.drive;
    let i_ss = d.supply_voltage_v / d.total_resistance_ohm();
    Ok(DriveSummary {
        supply_voltage_v: d.supply_voltage_v,
        coil_resistance_ohm: d.coil_resistance_ohm,
        series_resistance_ohm: d.series_resistance_ohm,
        steady_current_a: i_ss,
        inductance_rest_h: interp
            .flux_linkage(input.contact.gap_m, i_ss)
            .map_err(|e| {
                MechanicsError::from(e).during("inductance at the rest gap and the steady current")
            })?
            .value
            / i_ss,
    })
}
/// The headline mechanics at given magnetic forces: what [`evaluate`] computes from the map at
/// the contact current (Eq. 10, contact, carriage mode, friction margin, spring stress at the
/// full stroke), without the map and the plate's dynamics. For sensitivities and optimisation:
/// the magnetic forces are inputs here, their derivatives come from the field solution.
#[derive(Debug, Clone, Serialize)]
pub struct ContactPoint {
    /// Out-of-plane stiffness used (frame model or the override), N/m.
    pub stiffness_n_per_m: f64,
    /// All three readings of Eq. 10.
    pub eq10: Eq10Readings,
    /// Normal force at the contact by the file's reading, N.
    pub contact_force_n: f64,
    /// The carriage's new first mode.
    pub carriage: CarriageMode,
    /// Friction margin of the contact.
    pub stick: Stick,
    /// Goodman safety factor of the spring at the full stroke (the gap).
    pub fatigue_safety_factor: f64,
}

/// [`ContactPoint`] with the magnetic force at the contact gap (rest gap minus the clearance)
/// and at the rest gap, both at the contact current, each as (value, bound), N.
pub fn contact_point(
    input: &MechanicsInput,
    contact: (f64, f64),
    rest: (f64, f64),
) -> Result<ContactPoint, MechanicsError> {
    let sp = spring_part(input)?;
    let eq10 = Eq10Readings::from_forces(input, sp.k, contact, rest);
    let f_n = eq10.chosen(input.contact.eq10_reading);
    let r = resonance(input, &sp.spring, f_n).map_err(|e| {
        e.during(format!(
            "contact and carriage resonance at the contact force {f_n:.4} N"
        ))
    })?;
    let stick = stick_of(input, &r.chain, &r.contact, f_n);
    Ok(ContactPoint {
        stiffness_n_per_m: sp.k,
        eq10,
        contact_force_n: f_n,
        carriage: r.carriage,
        stick,
        fatigue_safety_factor: sp.stress_full.safety_factor_fatigue,
    })
}

impl Eq10Readings {
    /// The readings from the magnetic forces at the contact gap and at the rest gap, each
    /// (value, bound) in N, and the stiffness `k` (N/m).
    pub fn from_forces(
        input: &MechanicsInput,
        k: f64,
        (f_contact, bound_contact): (f64, f64),
        (f_rest, bound_rest): (f64, f64),
    ) -> Self {
        let (g0, cl) = (input.contact.gap_m, input.contact.clearance_m);
        Eq10Readings {
            remaining_gap_n: f_contact - k * cl,
            literal_remaining_gap_n: f_contact - k * (g0 - cl),
            literal_rest_gap_n: f_rest - k * g0,
            magnetic_at_contact_n: f_contact,
            magnetic_at_contact_bound_n: bound_contact,
            magnetic_at_rest_n: f_rest,
            magnetic_at_rest_bound_n: bound_rest,
        }
    }

    /// True when the file's reading uses the force at the rest gap (else the contact gap).
    pub fn reads_rest_gap(reading: Eq10Reading) -> bool {
        matches!(reading, Eq10Reading::LiteralRestGap)
    }
}
