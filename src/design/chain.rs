//! The headline numbers of a design at fixed magnetic inputs and their derivatives with respect
//! to every file value, by the chain rule: the magnetic derivative from the adjoint
//! ([`crate::fem::sensitivity`]), the mechanics by central differences of its cheap functions at
//! that fixed magnetic input, the servo numbers through the engaged carriage mode.
//!
//! # What depends on what
//! The headlines read the field at one exact point: the magnetic force F at the contact current
//! and at the gap the file's reading of Eq. 10 uses (the rest gap for `literal-rest-gap`, else
//! the contact gap, the rest gap minus `contact.clearance_um`). With F given,
//! - the contact force, f1 and zeta1, the stick margin and the spring's fatigue safety factor
//!   are functions M(p, F) of the file values p ([`crate::mechanics::evaluate::contact_point`]);
//! - the stroke and NRPE reductions, the 120 Hz current ratio and both loops' margins are
//!   functions S(f1, zeta1) of the engaged mode alone ([`servo_at`]);
//! - the size (height, outer diameter, iron volume) is a function of the regions
//!   ([`super::size`], exact derivatives);
//! - the operating time is the eddy-current transient's ([`super::transient::evaluate`], its
//!   own mesh built from the file): its derivatives are central differences of whole transient
//!   runs with the file value moved ([`transient_derivative`]).
//!
//! So, for a parameter p,
//!
//! ```text
//! dM/dp = dM/dF . dF/dp + dM/dp|_F          dS/dp = dS/df1 . df1/dp + dS/dzeta1 . dzeta1/dp
//! ```
//! with dF/dp the adjoint derivative on the design's mesh (through the parameter's velocity
//! field: fixed topology), dF/dI = (N / I) dF/dN for the contact current (the field depends on
//! N I alone), dF/dc = -dF/dg for the clearance (contact-gap readings), and every partial at
//! fixed F a central difference of the file value moved by +-h ([`FD_STEP`] of the value; of
//! the force and the mode by [`FD_STEP`] too).
//!
//! # Where the magnetic input comes from
//! The design's one magnetic model ([`super::model::build`]): [`solve_point`] takes the force
//! the design reads ([`crate::fem::response::Response::force_at_point`] at the reading's gap and
//! the contact current, a node of the model, with its bound) and the adjoint derivatives on the
//! model's own converged field there ([`MagneticResponse::node_solve`]; a direct solve on the
//! model's mesh when the point is not a node), so the table's values are the design's numbers.
//! The optimiser moves that mesh ([`design_problem`], [`super::design_model`]) and solves on it
//! with [`magnetic_point`].

use serde::Serialize;

use super::input::DesignInput;
use super::shape::{ParamKind, ParameterSet};
use super::size::{self, Size};
use super::{params, DesignError};
use crate::fem::response::{MagneticResponse, Response};
use crate::fem::sensitivity::sensitivity;
use crate::fem::system::LinearSolver;
use crate::fem::{Engine, Problem};
use crate::mechanics::evaluate::{contact_point, ContactPoint, Eq10Readings};
use crate::mesh::Mesh;
use crate::servo::evaluate::FirstMode;

/// Relative step of the central differences of the mechanics and the servo (of the file
/// value, the force, f1 and zeta1).
pub const FD_STEP: f64 = 1e-4;

/// A headline quantity, named as in report.json.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// Normal contact force at the contact current, N.
    ContactForce,
    /// Operating time by the eddy-current transient, s.
    OperatingTime,
    /// New first resonance, Hz.
    F1,
    /// Its damping ratio.
    Zeta1,
    /// Stick margin.
    StickMargin,
    /// Spring fatigue safety factor at the full stroke.
    FatigueSafetyFactor,
    /// Stroke reduction, %.
    StrokeReduction,
    /// NRPE reduction, %.
    NrpeReduction,
    /// 120 Hz current ratio.
    Current120Hz,
    /// Gain margin of the dual-stage loop (paper's f1 = 90 Hz), dB.
    DsaGainMargin,
    /// Phase margin of the dual-stage loop, deg.
    DsaPhaseMargin,
    /// Gain margin of the SAS loop, dB.
    SasGainMargin,
    /// Phase margin of the SAS loop, deg.
    SasPhaseMargin,
    /// Actuator height, mm.
    Height,
    /// Actuator outer diameter, mm.
    OuterDiameter,
    /// Volume of the magnetic-material regions, mm^3.
    MagnetVolume,
    /// Copper fill factor of the fullest coil winding (bare wire over window area).
    CoilFillFactor,
}

/// Number of quantities.
pub const N_QUANTITIES: usize = 17;

/// Every quantity, in table order.
pub const QUANTITIES: [Quantity; N_QUANTITIES] = [
    Quantity::ContactForce,
    Quantity::OperatingTime,
    Quantity::F1,
    Quantity::Zeta1,
    Quantity::StickMargin,
    Quantity::FatigueSafetyFactor,
    Quantity::StrokeReduction,
    Quantity::NrpeReduction,
    Quantity::Current120Hz,
    Quantity::DsaGainMargin,
    Quantity::DsaPhaseMargin,
    Quantity::SasGainMargin,
    Quantity::SasPhaseMargin,
    Quantity::Height,
    Quantity::OuterDiameter,
    Quantity::MagnetVolume,
    Quantity::CoilFillFactor,
];

/// The mechanics quantities (functions of the file and F), in [`Mechanics::values`] order.
pub const MECHANICS: [Quantity; 5] = [
    Quantity::ContactForce,
    Quantity::F1,
    Quantity::Zeta1,
    Quantity::StickMargin,
    Quantity::FatigueSafetyFactor,
];

/// The servo quantities (functions of f1, zeta1), in [`ServoNumbers::values`] order.
pub const SERVO: [Quantity; 7] = [
    Quantity::StrokeReduction,
    Quantity::NrpeReduction,
    Quantity::Current120Hz,
    Quantity::DsaGainMargin,
    Quantity::DsaPhaseMargin,
    Quantity::SasGainMargin,
    Quantity::SasPhaseMargin,
];

impl Quantity {
    /// The report.json key (`contact_force_n`, ...); size quantities as `design::size` names them.
    pub fn key(self) -> &'static str {
        match self {
            Quantity::ContactForce => "contact_force_n",
            Quantity::OperatingTime => "operating_time_s",
            Quantity::F1 => "f1_hz",
            Quantity::Zeta1 => "zeta1",
            Quantity::StickMargin => "stick_margin",
            Quantity::FatigueSafetyFactor => "spring_safety_factor_fatigue",
            Quantity::StrokeReduction => "stroke_reduction_pct",
            Quantity::NrpeReduction => "nrpe_reduction_pct",
            Quantity::Current120Hz => "current_120hz_ratio",
            Quantity::DsaGainMargin => "dsa_gain_margin_db",
            Quantity::DsaPhaseMargin => "dsa_phase_margin_deg",
            Quantity::SasGainMargin => "sas_gain_margin_db",
            Quantity::SasPhaseMargin => "sas_phase_margin_deg",
            Quantity::Height => "actuator_height_mm",
            Quantity::OuterDiameter => "actuator_outer_diameter_mm",
            Quantity::MagnetVolume => "magnet_volume_mm3",
            Quantity::CoilFillFactor => "coil_fill_factor",
        }
    }

    /// Unit of the value.
    pub fn unit(self) -> &'static str {
        match self {
            Quantity::ContactForce => "N",
            Quantity::OperatingTime => "s",
            Quantity::F1 => "Hz",
            Quantity::StrokeReduction | Quantity::NrpeReduction => "%",
            Quantity::DsaGainMargin | Quantity::SasGainMargin => "dB",
            Quantity::DsaPhaseMargin | Quantity::SasPhaseMargin => "deg",
            Quantity::Height | Quantity::OuterDiameter => "mm",
            Quantity::MagnetVolume => "mm^3",
            _ => "-",
        }
    }

    /// Index into [`QUANTITIES`] (and every per-quantity array).
    pub fn index(self) -> usize {
        QUANTITIES.iter().position(|&q| q == self).unwrap_or(0)
    }

    /// The quantity named `key` (its report.json key).
    pub fn parse(key: &str) -> Option<Quantity> {
        QUANTITIES.iter().copied().find(|q| q.key() == key.trim())
    }

    /// Every key, for error messages.
    pub fn keys() -> String {
        QUANTITIES.map(|q| q.key()).join(", ")
    }
}

/// One value per quantity, [`QUANTITIES`] order (NaN: not computed).
pub type Values = [f64; N_QUANTITIES];

fn stage(problem: impl Into<String>) -> crate::Error {
    crate::Error::Design(DesignError::Stage {
        stage: "sensitivities".into(),
        problem: problem.into(),
    })
}

/// The mesh and engine of the design's magnetic model ([`super::model::problem`]: the same
/// call the model is built on), for the optimiser's fixed-topology run. The sensitivity table
/// reads the model itself ([`solve_point`]).
pub fn design_problem(input: &DesignInput) -> Result<Problem, crate::Error> {
    super::model::problem(input)
}

/// The gap the file's reading of Eq. 10 takes the magnetic force at, m, and whether it is the
/// rest gap (else the contact gap).
pub fn reading_gap(input: &DesignInput) -> (f64, bool) {
    let c = &input.mechanics.contact;
    if Eq10Readings::reads_rest_gap(c.eq10_reading) {
        (c.gap_m, true)
    } else {
        (c.gap_m - c.clearance_m, false)
    }
}

/// The magnetic input of the headlines at its exact point, with its derivatives.
#[derive(Debug, Clone, Serialize)]
pub struct MagneticPoint {
    /// Gap, m.
    pub gap_m: f64,
    /// Whether `gap_m` is the rest gap (else the contact gap).
    pub at_rest_gap: bool,
    /// Contact current, A.
    pub current_a: f64,
    /// Magnetic force there (virtual work, full revolution), N.
    pub force_n: f64,
    /// Bound on `force_n` (the magnetic model's; 0 on the optimiser's moved mesh, where no
    /// estimate is made), N.
    pub force_bound_n: f64,
    /// Newton iterations of the solve.
    pub newton_iterations: usize,
    /// Mesh nodes.
    pub nodes: usize,
    /// dF/dI at fixed geometry, N/A.
    pub d_force_d_current: f64,
    /// dF/dg at this gap (the mesh's gap morph), N per um.
    pub d_force_d_gap_um: f64,
    /// dF/dp per parameter of the [`ParameterSet`] the point was solved with, N per unit.
    #[serde(skip)]
    pub d_force: Vec<f64>,
    /// The converged field (Newton start of the next solve on the same topology).
    #[serde(skip)]
    pub a_phi: Vec<f64>,
    /// The solve's sensitivities (for derivatives along other velocity fields).
    #[serde(skip)]
    pub sensitivity: Option<crate::fem::sensitivity::MagneticSensitivity>,
}

/// Solves on `mesh` (the engine's topology, at the reading's gap) at `current_a` from `start`
/// and takes the adjoint derivatives of the force with respect to every parameter of `set`.
pub fn magnetic_point(
    engine: &Engine,
    mesh: &Mesh,
    set: &ParameterSet,
    current_a: f64,
    start: Option<&[f64]>,
    solver: &mut LinearSolver,
    at_rest_gap: bool,
) -> Result<MagneticPoint, crate::Error> {
    let prep = engine.prepare(mesh)?;
    let sol = engine.solve(&prep, current_a, start, solver)?;
    let field = Field {
        a_phi: sol.a_phi,
        newton_iterations: sol.report.newton_iterations,
    };
    magnetic_point_at(engine, mesh, set, current_a, field, solver, at_rest_gap)
}

/// A converged field on a mesh and the Newton iterations it took.
pub struct Field {
    /// A_phi at every node, Wb/m.
    pub a_phi: Vec<f64>,
    /// Newton iterations of its solve.
    pub newton_iterations: usize,
}

/// [`magnetic_point`] on the converged field `field` (no solve).
pub fn magnetic_point_at(
    engine: &Engine,
    mesh: &Mesh,
    set: &ParameterSet,
    current_a: f64,
    field: Field,
    solver: &mut LinearSolver,
    at_rest_gap: bool,
) -> Result<MagneticPoint, crate::Error> {
    let prep = engine.prepare(mesh)?;
    let s = sensitivity(engine, &prep, mesh, current_a, &field.a_phi, solver)?;
    let d = set.derivatives(&s)?;
    let d_force: Vec<f64> = d.iter().map(|d| d.force_n).collect();
    let d_force_d_current = engine
        .model
        .coils
        .iter()
        .enumerate()
        .map(|(c, coil)| coil.turns / current_a * s.turns(c).force_n)
        .sum();
    let d_force_d_gap_um = set
        .params
        .iter()
        .position(|p| p.kind == ParamKind::Gap)
        .map_or(0.0, |k| d_force[k]);
    Ok(MagneticPoint {
        gap_m: mesh.gap_m,
        at_rest_gap,
        current_a,
        force_n: s.force_n,
        force_bound_n: 0.0,
        newton_iterations: field.newton_iterations,
        nodes: mesh.points.len(),
        d_force_d_current,
        d_force_d_gap_um,
        d_force,
        a_phi: field.a_phi,
        sensitivity: Some(s),
    })
}

/// The mechanics headlines at a given magnetic force, [`MECHANICS`] order.
#[derive(Debug, Clone)]
pub struct Mechanics {
    /// The contact point (Eq. 10, contact, carriage mode, stick, spring stress).
    pub point: ContactPoint,
}

impl Mechanics {
    /// At force `force_n` (N, at the reading's gap) for `input`.
    pub fn at(input: &DesignInput, force_n: f64, bound_n: f64) -> Result<Mechanics, crate::Error> {
        // the reading uses one of the two forces; the other reading is not used
        let f = (force_n, bound_n);
        let point = contact_point(&input.mechanics, f, f)?;
        Ok(Mechanics { point })
    }

    /// [`MECHANICS`] values.
    pub fn values(&self) -> [f64; 5] {
        let p = &self.point;
        [
            p.contact_force_n,
            p.carriage.f1_hz,
            p.carriage.zeta1,
            p.stick.margin,
            p.fatigue_safety_factor,
        ]
    }

    /// The engaged carriage mode.
    pub fn mode(&self) -> FirstMode {
        FirstMode {
            f1_hz: self.point.carriage.f1_hz,
            zeta: self.point.carriage.zeta1,
        }
    }
}

/// The servo headlines at an engaged mode, [`SERVO`] order.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ServoNumbers {
    /// [`SERVO`] values (a margin without a crossover is NaN here).
    pub values: [f64; 7],
    /// True when the SAS loop is stable.
    pub sas_closed_loop_stable: bool,
}

/// The servo numbers with the engaged mode `mode`: the design's servo stage (no sweep, no
/// damping study), its summary numbers.
pub fn servo_at(mode: FirstMode) -> Result<ServoNumbers, crate::Error> {
    let s = crate::servo::evaluate(&super::evaluate::servo_config_for(mode, false))?;
    let o = |v: Option<f64>| v.unwrap_or(f64::NAN);
    Ok(ServoNumbers {
        values: [
            s.noise.stroke_reduction_percent,
            s.noise.nrpe_reduction_percent,
            s.sas.rro_current_ratio,
            o(s.dsa_nominal.gain_margin_db),
            o(s.dsa_nominal.phase_margin_deg),
            o(s.sas.gain_margin_db),
            o(s.sas.phase_margin_deg),
        ],
        sas_closed_loop_stable: s.sas.closed_loop_stable,
    })
}

/// The headlines at one point and the partials the chain needs there.
#[derive(Debug, Clone)]
pub struct Point {
    /// The design input at this point.
    pub input: DesignInput,
    /// The magnetic force at its exact point.
    pub force_n: f64,
    /// Its bound (0 where none is estimated), N.
    pub force_bound_n: f64,
    /// The mechanics at that force.
    pub mechanics: Mechanics,
    /// The servo at the engaged mode.
    pub servo: ServoNumbers,
    /// The size of the regions.
    pub size: Size,
    /// Every quantity (the operating time NaN: the transient is run apart).
    pub values: Values,
    /// d(mechanics)/dF, per N.
    dm_df: [f64; 5],
    /// d(servo)/d(f1, zeta1).
    ds_dmode: [[f64; 2]; 7],
}

/// `f(x + h) - f(x - h)) / 2h` of a vector function, componentwise.
fn central<const K: usize>(plus: [f64; K], minus: [f64; K], h: f64) -> [f64; K] {
    std::array::from_fn(|i| (plus[i] - minus[i]) / (2.0 * h))
}

impl Point {
    /// The headlines of `input` with the magnetic force `force_n` (N, bound `bound_n`) at the
    /// reading's point.
    pub fn new(input: &DesignInput, force_n: f64, bound_n: f64) -> Result<Point, crate::Error> {
        let mechanics = Mechanics::at(input, force_n, bound_n)?;
        let servo = servo_at(mechanics.mode())?;
        let size = size::size_of(&input.geometry);
        let hf = FD_STEP * force_n.abs().max(1e-3);
        let dm_df = central(
            Mechanics::at(input, force_n + hf, bound_n)?.values(),
            Mechanics::at(input, force_n - hf, bound_n)?.values(),
            hf,
        );
        let mode = mechanics.mode();
        let (h1, hz) = (FD_STEP * mode.f1_hz, FD_STEP * mode.zeta);
        let s = |f1: f64, z: f64| -> Result<[f64; 7], crate::Error> {
            Ok(servo_at(FirstMode { f1_hz: f1, zeta: z })?.values)
        };
        let d1 = central(
            s(mode.f1_hz + h1, mode.zeta)?,
            s(mode.f1_hz - h1, mode.zeta)?,
            h1,
        );
        let dz = central(
            s(mode.f1_hz, mode.zeta + hz)?,
            s(mode.f1_hz, mode.zeta - hz)?,
            hz,
        );
        let ds_dmode = std::array::from_fn(|i| [d1[i], dz[i]]);
        let mut values = [f64::NAN; N_QUANTITIES];
        for (q, v) in MECHANICS.iter().zip(mechanics.values()) {
            values[q.index()] = v;
        }
        for (q, v) in SERVO.iter().zip(servo.values) {
            values[q.index()] = v;
        }
        values[Quantity::Height.index()] = size.actuator_height_mm;
        values[Quantity::OuterDiameter.index()] = size.actuator_outer_diameter_mm;
        values[Quantity::MagnetVolume.index()] = size.magnet_volume_mm3;
        values[Quantity::CoilFillFactor.index()] = size.coil_fill_factor;
        Ok(Point {
            input: input.clone(),
            force_n,
            force_bound_n: bound_n,
            mechanics,
            servo,
            size,
            values,
            dm_df,
            ds_dmode,
        })
    }

    /// The mechanics at this force with the file values `paths` moved by `delta` (file units).
    fn moved_mechanics(&self, paths: &[String], delta: f64) -> Result<[f64; 5], String> {
        let g = &self.input.geometry;
        let mut raw = g.raw.clone();
        for p in paths {
            let v = params::get(&raw, p, &g.source).map_err(|e| e.to_string())?;
            params::set(&mut raw, p, v + delta, &g.source).map_err(|e| e.to_string())?;
        }
        let input = DesignInput::from_table(raw, &g.source).map_err(|e| e.to_string())?;
        Mechanics::at(&input, self.force_n, self.force_bound_n)
            .map(|m| m.values())
            .map_err(|e| e.to_string())
    }

    /// dM/dp at fixed F for the file values `paths` moved together (value `value`): central
    /// differences (a whole turn for a coil's turns, which the file keeps whole), one-sided
    /// where one side does not validate. Err: why neither side does.
    pub fn mechanics_partial(&self, paths: &[String], value: f64) -> Result<[f64; 5], String> {
        if paths.is_empty() {
            return Ok([0.0; 5]);
        }
        let h = if paths.iter().all(|p| p.ends_with(".turns")) {
            1.0
        } else {
            FD_STEP * value.abs().max(1e-3)
        };
        let base = self.mechanics.values();
        match (
            self.moved_mechanics(paths, h),
            self.moved_mechanics(paths, -h),
        ) {
            (Ok(p), Ok(m)) => Ok(central(p, m, h)),
            (Ok(p), Err(_)) => Ok(std::array::from_fn(|i| (p[i] - base[i]) / h)),
            (Err(_), Ok(m)) => Ok(std::array::from_fn(|i| (base[i] - m[i]) / h)),
            (Err(a), Err(_)) => Err(a),
        }
    }

    /// The derivative of every quantity for a parameter with force derivative `d_force` (N per
    /// unit), mechanics partial `dm_dp` ([`Point::mechanics_partial`]) and size derivative
    /// `d_size`; the operating time is NaN (see [`transient_derivative`]).
    pub fn derivative(&self, d_force: f64, dm_dp: [f64; 5], d_size: Size) -> Values {
        let dm: [f64; 5] = std::array::from_fn(|i| self.dm_df[i] * d_force + dm_dp[i]);
        let (df1, dz) = (dm[1], dm[2]);
        let mut out = [f64::NAN; N_QUANTITIES];
        for (q, v) in MECHANICS.iter().zip(dm) {
            out[q.index()] = v;
        }
        for (k, q) in SERVO.iter().enumerate() {
            out[q.index()] = self.ds_dmode[k][0] * df1 + self.ds_dmode[k][1] * dz;
        }
        out[Quantity::Height.index()] = d_size.actuator_height_mm;
        out[Quantity::OuterDiameter.index()] = d_size.actuator_outer_diameter_mm;
        out[Quantity::MagnetVolume.index()] = d_size.magnet_volume_mm3;
        out[Quantity::CoilFillFactor.index()] = d_size.coil_fill_factor;
        out
    }
}

/// The operating time of the design transient for `input` (s; None: no contact): its judged
/// run alone ([`super::transient::judged_operating_time`]: the design report's number, without
/// the bound's check runs), with the run's end fixed by `static_op_s` and the limit.
pub fn operating_time(
    input: &DesignInput,
    static_op_s: Option<f64>,
    limit_s: f64,
) -> Result<Option<f64>, crate::Error> {
    super::transient::judged_operating_time(
        &input.geometry,
        &input.mechanics,
        &input.design,
        static_op_s,
        limit_s,
    )
}

/// Relative step of the operating time's central differences: the transient's adaptive time
/// steps and its mesh rebuilt from the moved file make a smaller step noisy (measured in
/// validation/sensitivity.md).
pub const TRANSIENT_STEP: f64 = 1e-2;

/// The step of a transient difference for a value `value` in `unit`: [`TRANSIENT_STEP`] of the
/// value, at least that share of a typical size of the unit (1 mm, 10 um, 0.1 g; 1e-3
/// otherwise), so a value at 0 moves by a step the transient resolves.
pub fn transient_step(value: f64, unit: &str) -> f64 {
    let floor = match unit {
        "mm" => 1.0,
        "um" => 10.0,
        "g" => 0.1,
        _ => 1e-3,
    };
    TRANSIENT_STEP * value.abs().max(floor)
}

/// d(operating time)/dp (s per unit) by central differences of whole transient runs with the
/// file values `paths` moved by +-`h` ([`transient_step`]); one-sided where one side does not
/// validate.
pub fn transient_derivative(
    input: &DesignInput,
    paths: &[String],
    h: f64,
    static_op_s: Option<f64>,
    limit_s: f64,
) -> Result<f64, String> {
    let at = |delta: f64| -> Result<f64, String> {
        let g = &input.geometry;
        let mut raw = g.raw.clone();
        for p in paths {
            let v = params::get(&raw, p, &g.source).map_err(|e| e.to_string())?;
            params::set(&mut raw, p, v + delta, &g.source).map_err(|e| e.to_string())?;
        }
        let moved = DesignInput::from_table(raw, &g.source).map_err(|e| e.to_string())?;
        operating_time(&moved, static_op_s, limit_s)
            .map_err(|e| e.to_string())?
            .ok_or_else(|| "no contact within the simulated time".to_string())
    };
    let (p, m) = rayon::join(|| at(h), || at(-h));
    match (p, m) {
        (Ok(p), Ok(m)) => Ok((p - m) / (2.0 * h)),
        (Ok(p), Err(_)) => Ok((p - at(0.0)?) / h),
        (Err(_), Ok(m)) => Ok((at(0.0)? - m) / h),
        (Err(a), Err(_)) => Err(a),
    }
}

/// Relative difference allowed between the force of the model's field recomputed by the
/// adjoint pass and the model's value at the same point (the same field and formula: only
/// rounding differs).
pub const FORCE_AGREEMENT: f64 = 1e-9;

/// The headlines of `input` read from its magnetic model `model` (built by
/// [`super::model::build`] from the same input), and the magnetic point with its derivatives
/// over `set` (enumerated on the model's mesh). The force is the model's value at the
/// reading's point, the number the design reads.
pub fn solve_point(
    input: &DesignInput,
    model: &MagneticResponse,
    set: &ParameterSet,
) -> Result<(MagneticPoint, Point), crate::Error> {
    let problem = model
        .problem()
        .ok_or_else(|| stage("the magnetic model's mesh is not at hand"))?;
    let (gap, rest) = reading_gap(input);
    let i_c = input.mechanics.drive.contact_current_a;
    let value = model.force_at_point(gap, i_c).map_err(|e| {
        stage(format!(
            "magnetic force at the gap {:.4} um and the contact current {i_c} A: {e}",
            gap * 1e6
        ))
    })?;
    let mut solver = problem.engine.linear_solver();
    let mut mag = match model.node_solve(gap, i_c) {
        Some(solved) => {
            let solved = solved?;
            let field = Field {
                a_phi: solved.solution.a_phi,
                newton_iterations: solved.solution.report.newton_iterations,
            };
            magnetic_point_at(
                &problem.engine,
                &solved.mesh,
                set,
                i_c,
                field,
                &mut solver,
                rest,
            )?
        }
        None => {
            let mesh = problem.morph.at_gap(gap)?;
            magnetic_point(&problem.engine, &mesh, set, i_c, None, &mut solver, rest)?
        }
    };
    let scale = value.value.abs().max(f64::MIN_POSITIVE);
    if ((mag.force_n - value.value) / scale).abs() > FORCE_AGREEMENT.max(value.bound / scale) {
        return Err(stage(format!(
            "the adjoint's force {:e} N differs from the magnetic model's {:e} N (bound {:e} N) \
             at the gap {:.4} um, {i_c} A",
            mag.force_n,
            value.value,
            value.bound,
            gap * 1e6
        )));
    }
    mag.force_n = value.value;
    mag.force_bound_n = value.bound;
    let point =
        Point::new(input, mag.force_n, mag.force_bound_n).map_err(|e| stage(e.to_string()))?;
    Ok((mag, point))
}
