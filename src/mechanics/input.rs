//! The mechanics sections of a design file: `[spring]`, `[moving]`, `[contact]`, `[carriage]`
//! and `[drive]` (their serde mirrors are in [`crate::schema`], which refuses unknown keys).
//! Lengths in the file are in mm (clearance in um, as in the `[gap]` section), each key says
//! its unit; values are converted to SI here, once.
//!
//! Every key has a documented default, and every value its accepted range: both are the
//! entries of the one table [`crate::limits`] (a test checks this table of defaults against it). Defaults taken from the paper are marked "paper", those
//! from a standard or a handbook "handbook", and the rest "ASSUMED": each ASSUMED default that is
//! used is listed in [`MechanicsInput::assumptions`] (and so in every report). Unknown keys are
//! errors (typos must not silently fall back to a default). One quantity has one key: the rest
//! gap is `gap.nominal_um` and the turns are the coil region's `coil.turns` (`contact.gap_um`
//! and `drive.turns` are refused naming them).
//!
//! | section.key | default | origin |
//! |---|---|---|
//! | spring.kind | "cross" (or "polyline" with `[[spring.arm]]` tables) | paper (cross-shaped) |
//! | spring.arms | 4 | paper (cross) |
//! | spring.hub_radius_mm | 1.5 | ASSUMED |
//! | spring.ring_radius_mm | 6.5 (inner radius of the clamped ring) | ASSUMED |
//! | spring.arm_width_mm | 1.5 | ASSUMED |
//! | spring.thickness_mm | 0.1 | ASSUMED |
//! | spring.material | "C5191P-H" | paper |
//! | spring.youngs_modulus_gpa | from the material library | handbook (proxies, see materials) |
//! | spring.poisson | from the material library | handbook |
//! | spring.proof_strength_mpa | from the material library | handbook |
//! | spring.fatigue_strength_mpa | from the material library | handbook |
//! | spring.density_kg_m3 | from the material library | handbook |
//! | spring.tensile_strength_mpa | 590 | handbook (JIS H3110 minimum) |
//! | spring.elements_per_segment | 6 | numerical |
//! | spring.shear_deformation | true | numerical (Timoshenko) |
//! | spring.axial_stiffness_n_per_m | none: the frame model's k_z | override, e.g. the paper's 5000 |
//! | `[[spring.arm]]` points_mm = [[x, y], ...], width_mm, thickness_mm | hub to ring | polyline arms |
//! | moving.mass_g | none: from the geometry's moving regions | explicit path |
//! | moving.regions | [] = all moving regions | geometry |
//! | moving.diametral_inertia_kg_mm2 | none: from the geometry's moving regions | geometry |
//! | moving.extra_mass_g | 0 | ASSUMED (spring hub, glue) |
//! | moving.shaft_diameter_mm | 2 x the `shaft` region's outer radius, else 2.0 | geometry / ASSUMED |
//! | moving.tip_height_mm | 3.6 (spring plane to the contact end) | ASSUMED |
//! | moving.shaft_youngs_modulus_gpa | 71 | handbook (aluminium) |
//! | moving.shaft_poisson | 0.33 | handbook (aluminium) |
//! | moving.damping_ratio | 0.02 | ASSUMED |
//! | contact.clearance_um | 50 | paper |
//! | contact.tip_shape | "flat" (full-face contact of the shaft's end; or "sphere") | paper ("top surface"); full-face contact ASSUMED |
//! | contact.tip_radius_mm | 2.0 (crowned tip, used with tip_shape = "sphere") | ASSUMED |
//! | contact.face_radius_mm | none: the tip's rotation held rigidly (guided) | calibration DOF: land radius of the flat end face (shaft radius minus its edge chamfer), 0.5 mm to the shaft radius; the face then tilts elastically with K_rot = (4/3) E* a^3 (`contact` module docs) |
//! | contact.friction_coefficient | 0.3 | ASSUMED (Al-Al clean 1.05-1.35, Al-steel 0.61; films lower it) |
//! | contact.tip_youngs_modulus_gpa | 71 | handbook (aluminium shaft) |
//! | contact.tip_poisson | 0.33 | handbook (aluminium shaft) |
//! | contact.carriage_youngs_modulus_gpa | 71 | ASSUMED (aluminium carriage) |
//! | contact.carriage_poisson | 0.33 | ASSUMED (aluminium carriage) |
//! | contact.radius_from_pivot_mm | 17 | paper |
//! | contact.eq10_reading | "remaining-gap" | ASSUMED reading of Eq. 10 |
//! | contact.airflow_amplitude_nm | 50 (carriage vibration at the contact point) | ASSUMED |
//! | contact.loss_factor | 0.02 (hysteretic loss of the new support path) | ASSUMED |
//! | carriage.inertia_kg_m2 | 6.4e-6 | ASSUMED (textbook 3.5-inch carriage; the paper gives no J) |
//! | carriage.equivalent_mass_kg | alternative to inertia_kg_m2, with head_radius_mm: J = m r^2 | benchmark (1e-3 kg) |
//! | carriage.head_radius_mm | with equivalent_mass_kg | - |
//! | carriage.own_mode_hz | 90 | paper (Table 1, benchmark plant) |
//! | carriage.own_damping_ratio | 0.5 | paper (Table 1) |
//! | drive.supply_voltage_v | 5 | paper |
//! | drive.coil_resistance_ohm | the geometry's coil resistance (then refused here), else from its wire, else V / 0.145 A | geometry / ASSUMED |
//! | drive.operating_current_a | 0.145 (sets the series resistance V/I - R_coil) | paper |
//! | drive.series_resistance_ohm | alternative to operating_current_a | - |
//! | drive.contact_current_a | 0.15 (current of the contact-force estimate) | paper |
//! | drive.sine_frequency_hz | 50 | paper (Fig. 12) |
//! | drive.sine_amplitude_a | 0.5 x the static pull-in current | ASSUMED |
//! | drive.hold_ms | 8 electrical time constants after contact | numerical |

use serde::{Deserialize, Serialize};

use super::contact::Elastic;
use super::spring::{Arm, Spring, SpringMaterial};
use super::MechanicsError;
use crate::geometry::Geometry;
use crate::limits::{self, Limit, Refusal, Source};
use crate::schema::{
    ArmFile, CarriageFile, ContactFile, DesignFile, DriveFile, MovingFile, SpringFile, SpringKind,
};

/// Copper resistivity at 20 C, ohm m (IACS).
pub const COPPER_RESISTIVITY_OHM_M: f64 = 1.7241e-8;

pub use crate::schema::{Eq10Reading, TipShape};

/// Moving-part inputs (SI).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MovingInput {
    /// Moving mass, kg.
    pub mass_kg: f64,
    /// "explicit" or the list of geometry regions.
    pub mass_source: String,
    /// Diametral moment of inertia about the centre of mass, kg m^2 (when known).
    pub diametral_inertia_kg_m2: Option<f64>,
    /// Shaft diameter, m.
    pub shaft_diameter_m: f64,
    /// Height of the contact end above the spring plane, m.
    pub tip_height_m: f64,
    /// The shaft's elastic constants.
    pub shaft: Elastic,
    /// Damping ratio of the plate on its spring.
    pub damping_ratio: f64,
}

/// Contact inputs (SI).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ContactInput {
    /// Rest gap between stator and plate, m.
    pub gap_m: f64,
    /// Travel to the carriage, m.
    pub clearance_m: f64,
    /// Shape of the contact end.
    pub tip_shape: TipShape,
    /// Radius of a spherical tip, m.
    pub tip_radius_m: f64,
    /// Flat tip only: land radius of the end face, m (`None`: the tip's rotation is held
    /// rigidly). The face then tilts elastically on the carriage with K_rot = (4/3) E* a^3 (see
    /// [`super::contact::elastic_face`]).
    pub face_radius_m: Option<f64>,
    /// Friction coefficient of the contact.
    pub friction_coefficient: f64,
    /// The tip's elastic constants.
    pub tip: Elastic,
    /// The carriage surface's elastic constants.
    pub carriage_surface: Elastic,
    /// Contact point's distance from the carriage pivot, m.
    pub radius_from_pivot_m: f64,
    /// The reading of Eq. 10 for the contact force.
    pub eq10_reading: Eq10Reading,
    /// Expected carriage vibration amplitude at the contact point, m.
    pub airflow_amplitude_m: f64,
    /// Hysteretic loss factor of the new support path.
    pub loss_factor: f64,
}

/// Carriage inputs (SI).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CarriageInput {
    /// Carriage moment of inertia, kg m^2.
    pub inertia_kg_m2: f64,
    /// The carriage's own first mode, Hz.
    pub own_mode_hz: f64,
    /// Its damping ratio.
    pub own_damping_ratio: f64,
}

/// Drive inputs (SI).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DriveInput {
    /// Supply voltage, V.
    pub supply_voltage_v: f64,
    /// Coil resistance, ohm.
    pub coil_resistance_ohm: f64,
    /// Series resistance, ohm.
    pub series_resistance_ohm: f64,
    /// Current of the contact-force estimate, A.
    pub contact_current_a: f64,
    /// Frequency of the sinusoidal response, Hz.
    pub sine_frequency_hz: f64,
    /// `None`: half the static pull-in current.
    pub sine_amplitude_a: Option<f64>,
    /// How long the voltage step is held (`None`: 8 time constants after contact), s.
    pub hold_s: Option<f64>,
}

impl DriveInput {
    /// Coil plus series resistance, ohm.
    pub fn total_resistance_ohm(&self) -> f64 {
        self.coil_resistance_ohm + self.series_resistance_ohm
    }
}

/// Everything the mechanics stage reads from a file, in SI units.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MechanicsInput {
    /// The input file.
    pub source: String,
    /// The flat spring.
    pub spring: Spring,
    /// Override of the out-of-plane stiffness used by dynamics and contact, N/m.
    pub axial_stiffness_override_n_per_m: Option<f64>,
    /// The moving part.
    pub moving: MovingInput,
    /// The contact with the carriage.
    pub contact: ContactInput,
    /// The carriage.
    pub carriage: CarriageInput,
    /// The coil circuit and its test signals.
    pub drive: DriveInput,
    /// Every ASSUMED default that was used: "section.key = value (why)".
    pub assumptions: Vec<String>,
}

impl From<Refusal> for MechanicsError {
    fn from(r: Refusal) -> Self {
        MechanicsError::Input {
            file: r.file.unwrap_or_else(|| "<input>".into()),
            section: r.section,
            field: r.key,
            problem: r.problem,
        }
    }
}

impl MechanicsInput {
    /// Parses the mechanics sections of a document given as text, without a geometry: mass and
    /// coil data must then be explicit (or the defaults are used).
    pub fn from_text(text: &str, source_name: &str) -> Result<Self, MechanicsError> {
        let doc = DesignFile::from_text(text, source_name)?;
        Self::from_document(&doc, source_name, None)
    }

    /// The mechanics sections of a validated geometry's document (`geo.raw`), validated with
    /// that geometry: the same validator as [`MechanicsInput::from_document`], which
    /// `design::input::DesignInput` runs.
    pub fn from_geometry(geo: &Geometry) -> Result<Self, MechanicsError> {
        let doc = DesignFile::from_table(&geo.raw, &geo.source)?;
        Self::from_document(&doc, &geo.source, Some(geo))
    }

    /// Validates the mechanics sections of a deserialised document. With a geometry, the
    /// moving mass comes from its moving regions, the coil from its coil region, the rest gap
    /// from its `[gap]` and materials from its library.
    pub fn from_document(
        doc: &DesignFile,
        file: &str,
        geo: Option<&Geometry>,
    ) -> Result<Self, MechanicsError> {
        let mut notes = Vec::new();
        let src = Source::file(file);
        let (spring, k_override) = parse_spring(
            &doc.spring.clone().unwrap_or_default(),
            src.section("spring"),
            geo,
            &mut notes,
        )?;
        let moving = parse_moving(
            &doc.moving.clone().unwrap_or_default(),
            src.section("moving"),
            geo,
            &mut notes,
        )?;
        let contact = parse_contact(
            &doc.contact.clone().unwrap_or_default(),
            src.section("contact"),
            geo,
            &mut notes,
        )?;
        let carriage = parse_carriage(
            &doc.carriage.clone().unwrap_or_default(),
            src.section("carriage"),
            &mut notes,
        )?;
        let drive = parse_drive(
            &doc.drive.clone().unwrap_or_default(),
            src.section("drive"),
            geo,
            &mut notes,
        )?;
        Ok(MechanicsInput {
            source: file.into(),
            spring,
            axial_stiffness_override_n_per_m: k_override,
            moving,
            contact,
            carriage,
            drive,
            assumptions: notes,
        })
    }
}

/// An elastic pair (E in GPa, Poisson's ratio), each with its table entry and default.
fn elastic(
    s: &Source,
    (e_limit, e): (&Limit, Option<f64>),
    (nu_limit, nu): (&Limit, Option<f64>),
    notes: &mut Vec<String>,
) -> Result<Elastic, MechanicsError> {
    let key = |l: &Limit| l.name().rsplit('.').next().unwrap_or_default().to_string();
    let e = s.or_default(e_limit, &key(e_limit), e, notes)?;
    let n = s.or_default(nu_limit, &key(nu_limit), nu, notes)?;
    Ok(Elastic {
        youngs_modulus_pa: e * 1e9,
        poisson: n,
    })
}

/// A value given in the file (checked) or, when absent, `default` (from another input).
fn given_or(
    s: &Source,
    limit: &Limit,
    key: &str,
    v: Option<f64>,
    default: f64,
) -> Result<f64, Refusal> {
    match v {
        Some(v) => s.check(limit, key, v),
        None => Ok(default),
    }
}

fn spring_material(
    s: &Source,
    f: &SpringFile,
    geo: Option<&Geometry>,
) -> Result<SpringMaterial, MechanicsError> {
    let mat_name = f.material.clone().unwrap_or_else(|| "C5191P-H".to_string());
    let mut mat = SpringMaterial::c5191p_h();
    mat.name = mat_name.clone();
    if let Some(m) = geo.and_then(|g| g.materials.get(&mat_name).ok()) {
        mat.youngs_modulus_pa = m.youngs_modulus;
        mat.poisson = m.poisson;
        mat.proof_strength_pa = m.yield_strength;
        mat.fatigue_strength_pa = m.fatigue_strength;
        mat.density_kg_m3 = m.density;
    } else if mat_name != "C5191P-H" && geo.is_some() {
        return Err(s
            .err("material", format!("unknown material {mat_name:?}"))
            .into());
    }
    let e = given_or(
        s,
        &limits::mechanics::SPRING_E_GPA,
        "youngs_modulus_gpa",
        f.youngs_modulus_gpa,
        mat.youngs_modulus_pa * 1e-9,
    )?;
    mat.youngs_modulus_pa =
        s.check(&limits::mechanics::SPRING_E_GPA, "youngs_modulus_gpa", e)? * 1e9;
    let nu = given_or(
        s,
        &limits::mechanics::SPRING_POISSON,
        "poisson",
        f.poisson,
        mat.poisson,
    )?;
    mat.poisson = s.check(&limits::mechanics::SPRING_POISSON, "poisson", nu)?;
    for (key, value, slot, limit) in [
        (
            "proof_strength_mpa",
            f.proof_strength_mpa,
            &mut mat.proof_strength_pa,
            &limits::mechanics::SPRING_STRENGTH_MPA,
        ),
        (
            "fatigue_strength_mpa",
            f.fatigue_strength_mpa,
            &mut mat.fatigue_strength_pa,
            &limits::mechanics::SPRING_STRENGTH_MPA,
        ),
        (
            "tensile_strength_mpa",
            f.tensile_strength_mpa,
            &mut mat.tensile_strength_pa,
            &limits::mechanics::SPRING_TENSILE_MPA,
        ),
    ] {
        let v = given_or(s, limit, key, value, *slot * 1e-6)?;
        *slot = s.check(limit, key, v)? * 1e6;
    }
    let rho = given_or(
        s,
        &limits::geometry::DENSITY_KG_M3,
        "density_kg_m3",
        f.density_kg_m3,
        mat.density_kg_m3,
    )?;
    mat.density_kg_m3 = s.check(&limits::geometry::DENSITY_KG_M3, "density_kg_m3", rho)?;
    Ok(mat)
}

fn parse_spring(
    f: &SpringFile,
    s: Source,
    geo: Option<&Geometry>,
    notes: &mut Vec<String>,
) -> Result<(Spring, Option<f64>), MechanicsError> {
    let s = &s;
    let kind = f.kind.unwrap_or(SpringKind::Cross);
    let mat = spring_material(s, f, geo)?;
    let dims = spring_dims(s, f, notes)?;
    let n_arms = s.or_default(&limits::mechanics::SPRING_ARMS, "arms", f.arms, notes)?;
    let ne = s.or_default(
        &limits::mechanics::SPRING_ELEMENTS,
        "elements_per_segment",
        f.elements_per_segment,
        notes,
    )?;
    let k_override = s.check_opt(
        &limits::mechanics::SPRING_AXIAL_K,
        "axial_stiffness_n_per_m",
        f.axial_stiffness_n_per_m,
    )?;
    let mut spring = match kind {
        SpringKind::Cross => cross_spring(s, n_arms, &dims, mat)?,
        SpringKind::Polyline => polyline_spring(s, f, &dims, mat)?,
    };
    spring.elements_per_segment = ne as usize;
    check_frame_size(s, &spring)?;
    spring.shear_deformation = f.shear_deformation.unwrap_or(true);
    spring.validate().map_err(|e| e.in_file(s.file_name()))?;
    Ok((spring, k_override))
}

/// The cross spring's radii and the arms' default section, m.
struct SpringDims {
    hub_radius_m: f64,
    ring_radius_m: f64,
    arm_width_m: f64,
    thickness_m: f64,
}

fn spring_dims(
    s: &Source,
    f: &SpringFile,
    notes: &mut Vec<String>,
) -> Result<SpringDims, MechanicsError> {
    let rh = s.or_default(
        &limits::mechanics::SPRING_HUB_RADIUS_MM,
        "hub_radius_mm",
        f.hub_radius_mm,
        notes,
    )?;
    let ro = s.or_default(
        &limits::mechanics::SPRING_RING_RADIUS_MM,
        "ring_radius_mm",
        f.ring_radius_mm,
        notes,
    )?;
    let w = s.or_default(
        &limits::mechanics::SPRING_ARM_WIDTH_MM,
        "arm_width_mm",
        f.arm_width_mm,
        notes,
    )?;
    let t = s.or_default(
        &limits::mechanics::SPRING_THICKNESS_MM,
        "thickness_mm",
        f.thickness_mm,
        notes,
    )?;
    Ok(SpringDims {
        hub_radius_m: rh * 1e-3,
        ring_radius_m: ro * 1e-3,
        arm_width_m: w * 1e-3,
        thickness_m: t * 1e-3,
    })
}

/// `n_arms` straight arms from the hub to the ring.
fn cross_spring(
    s: &Source,
    n_arms: f64,
    d: &SpringDims,
    mat: SpringMaterial,
) -> Result<Spring, MechanicsError> {
    if d.ring_radius_m <= d.hub_radius_m {
        return Err(s
            .err(
                "ring_radius_mm",
                format!("must exceed hub_radius_mm ({} mm)", d.hub_radius_m * 1e3),
            )
            .into());
    }
    Ok(Spring::cross(
        n_arms as usize,
        d.hub_radius_m,
        d.ring_radius_m,
        d.arm_width_m,
        d.thickness_m,
        mat,
    ))
}

/// The arms of the `[[spring.arm]]` tables (section defaults from `d`).
fn polyline_spring(
    s: &Source,
    f: &SpringFile,
    d: &SpringDims,
    mat: SpringMaterial,
) -> Result<Spring, MechanicsError> {
    let arms = f
        .arm
        .as_ref()
        .ok_or_else(|| s.err("arm", "kind = \"polyline\" needs [[spring.arm]] tables"))?;
    s.count(
        &limits::mechanics::SPRING_ARM_TABLES,
        "arm (tables)",
        arms.len(),
    )?;
    let arms = arms
        .iter()
        .enumerate()
        .map(|(i, a)| parse_arm(s, i, a, d.arm_width_m, d.thickness_m))
        .collect::<Result<_, _>>()?;
    Ok(Spring {
        arms,
        material: mat,
        elements_per_segment: 6,
        shear_deformation: true,
    })
}

/// Refuses a frame model above [`MAX_FRAME_NODES`] nodes (its dense stiffness).
fn check_frame_size(s: &Source, spring: &Spring) -> Result<(), MechanicsError> {
    let nodes: usize = spring
        .arms
        .iter()
        .map(|a| a.points_m.len().saturating_sub(1) * spring.elements_per_segment)
        .sum();
    if nodes > MAX_FRAME_NODES {
        return Err(s
            .err(
                "elements_per_segment",
                format!(
                    "the frame model would have {nodes} nodes ({} arms x segments x {} elements \
                     per segment), above {MAX_FRAME_NODES}: its dense stiffness would need about \
                     {:.2} GB (6 elements per segment already converge the stiffness)",
                    spring.arms.len(),
                    spring.elements_per_segment,
                    frame_bytes(nodes) / 1e9
                ),
            )
            .into());
    }
    Ok(())
}

fn parse_arm(s: &Source, i: usize, a: &ArmFile, w: f64, t: f64) -> Result<Arm, MechanicsError> {
    let field = |k: &str| format!("arm[{i}].{k}");
    s.count(
        &limits::mechanics::SPRING_ARM_POINTS,
        &field("points_mm (points)"),
        a.points_mm.len(),
    )?;
    let mut points_m = Vec::with_capacity(a.points_mm.len());
    for (k, p) in a.points_mm.iter().enumerate() {
        let [x, y] = p[..] else {
            return Err(s
                .err(
                    field("points_mm"),
                    format!("bad point {p:?}: write [x, y] in mm"),
                )
                .into());
        };
        let key = field(&format!("points_mm[{k}]"));
        let x = s.check(&limits::mechanics::SPRING_ARM_POINT_MM, &key, x)?;
        let y = s.check(&limits::mechanics::SPRING_ARM_POINT_MM, &key, y)?;
        points_m.push([x * 1e-3, y * 1e-3]);
    }
    let width = s.check_opt(
        &limits::mechanics::SPRING_ARM_WIDTH_MM,
        &field("width_mm"),
        a.width_mm,
    )?;
    let thickness = s.check_opt(
        &limits::mechanics::SPRING_THICKNESS_MM,
        &field("thickness_mm"),
        a.thickness_mm,
    )?;
    Ok(Arm {
        points_m,
        width_m: width.map_or(w, |x| x * 1e-3),
        thickness_m: thickness.map_or(t, |x| x * 1e-3),
    })
}

/// Moving mass (kg), its source and diametral inertia: explicit, or from the geometry.
fn moving_mass(
    s: &Source,
    f: &MovingFile,
    geo: Option<&Geometry>,
) -> Result<(f64, String, Option<f64>), MechanicsError> {
    let names = f.regions.clone().unwrap_or_default();
    match (
        s.check_opt(&limits::mechanics::MOVING_MASS_G, "mass_g", f.mass_g)?,
        geo,
    ) {
        (Some(m), _) => Ok((m * 1e-3, "explicit".to_string(), None)),
        (None, Some(g)) => {
            let mp = super::moving::from_geometry(g, &names)?;
            let list: Vec<&str> = mp.regions.iter().map(|r| r.0.as_str()).collect();
            Ok((
                mp.mass_kg,
                format!("geometry regions: {}", list.join(", ")),
                Some(mp.diametral_inertia_kg_m2),
            ))
        }
        (None, None) => Err(s.err("mass_g", "needed when no geometry is given").into()),
    }
}

fn parse_moving(
    f: &MovingFile,
    s: Source,
    geo: Option<&Geometry>,
    notes: &mut Vec<String>,
) -> Result<MovingInput, MechanicsError> {
    let s = &s;
    let extra = s.or_default(
        &limits::mechanics::MOVING_EXTRA_MASS_G,
        "extra_mass_g",
        f.extra_mass_g,
        notes,
    )?;
    let extra = extra * 1e-3;
    let (mass, source, jxx) = moving_mass(s, f, geo)?;
    let jxx = match s.check_opt(
        &limits::mechanics::MOVING_INERTIA_KG_MM2,
        "diametral_inertia_kg_mm2",
        f.diametral_inertia_kg_mm2,
    )? {
        Some(j) => Some(j * 1e-6),
        None => jxx,
    };
    let shaft_r = geo.and_then(|g| g.region("shaft")).map(|r| {
        r.shape
            .polygon_at(0.0)
            .iter()
            .map(|p| p[0])
            .fold(0.0, f64::max)
    });
    let d = match (
        s.check_opt(
            &limits::mechanics::SHAFT_DIAMETER_MM,
            "shaft_diameter_mm",
            f.shaft_diameter_mm,
        )?,
        shaft_r,
    ) {
        (Some(d), _) => d,
        (None, Some(r)) => 2e3 * r,
        (None, None) => {
            notes.push("moving.shaft_diameter_mm = 2.0 (assumed: no shaft region)".into());
            2.0
        }
    };
    let h = s.or_default(
        &limits::mechanics::TIP_HEIGHT_MM,
        "tip_height_mm",
        f.tip_height_mm,
        notes,
    )?;
    let shaft = elastic(
        s,
        (&limits::mechanics::SHAFT_E_GPA, f.shaft_youngs_modulus_gpa),
        (&limits::mechanics::SHAFT_POISSON, f.shaft_poisson),
        notes,
    )?;
    let zeta = s.or_default(
        &limits::mechanics::MOVING_DAMPING,
        "damping_ratio",
        f.damping_ratio,
        notes,
    )?;
    Ok(MovingInput {
        mass_kg: mass + extra,
        mass_source: source,
        diametral_inertia_kg_m2: jxx,
        shaft_diameter_m: s.check(
            &limits::mechanics::SHAFT_DIAMETER_MM,
            "shaft_diameter_mm",
            d,
        )? * 1e-3,
        tip_height_m: h * 1e-3,
        shaft,
        damping_ratio: zeta,
    })
}

fn parse_contact(
    f: &ContactFile,
    s: Source,
    geo: Option<&Geometry>,
    notes: &mut Vec<String>,
) -> Result<ContactInput, MechanicsError> {
    let s = &s;
    let (gap, c) = rest_gap_and_clearance(s, f, geo, notes)?;
    let tip_shape = f.tip_shape.unwrap_or_else(|| {
        notes.push(
            "contact.tip_shape = \"flat\" (assumed: full-face contact of the shaft's top surface)"
                .into(),
        );
        TipShape::Flat
    });
    let (r, face) = tip_radii(s, f, tip_shape, notes)?;
    let mu = s.or_default(
        &limits::mechanics::FRICTION,
        "friction_coefficient",
        f.friction_coefficient,
        notes,
    )?;
    let tip = elastic(
        s,
        (&limits::mechanics::TIP_E_GPA, f.tip_youngs_modulus_gpa),
        (&limits::mechanics::TIP_POISSON, f.tip_poisson),
        notes,
    )?;
    let car = elastic(
        s,
        (
            &limits::mechanics::CARRIAGE_E_GPA,
            f.carriage_youngs_modulus_gpa,
        ),
        (&limits::mechanics::CARRIAGE_POISSON, f.carriage_poisson),
        notes,
    )?;
    let rc = s.or_default(
        &limits::mechanics::RADIUS_FROM_PIVOT_MM,
        "radius_from_pivot_mm",
        f.radius_from_pivot_mm,
        notes,
    )?;
    let reading = f.eq10_reading.unwrap_or_else(|| {
        notes.push("contact.eq10_reading = \"remaining-gap\" (assumed: K(z) at the remaining gap, spring force k x clearance)".into());
        Eq10Reading::RemainingGap
    });
    let amp = s.or_default(
        &limits::mechanics::AIRFLOW_NM,
        "airflow_amplitude_nm",
        f.airflow_amplitude_nm,
        notes,
    )?;
    let eta = s.or_default(
        &limits::mechanics::LOSS_FACTOR,
        "loss_factor",
        f.loss_factor,
        notes,
    )?;
    Ok(ContactInput {
        gap_m: gap,
        clearance_m: c,
        tip_shape,
        tip_radius_m: r * 1e-3,
        face_radius_m: face,
        friction_coefficient: mu,
        tip,
        carriage_surface: car,
        radius_from_pivot_m: rc * 1e-3,
        eq10_reading: reading,
        airflow_amplitude_m: amp * 1e-9,
        loss_factor: eta,
    })
}

/// The rest gap and the clearance (travel to the carriage, smaller than the gap), m.
fn rest_gap_and_clearance(
    s: &Source,
    f: &ContactFile,
    geo: Option<&Geometry>,
    notes: &mut Vec<String>,
) -> Result<(f64, f64), MechanicsError> {
    // The rest gap is the geometry's `gap.nominal_um` (its one key); without a geometry the
    // paper's measured 62.4 um. Taken through um as before (`* 1e6 * 1e-6`, which can move it
    // by one ulp) so that reports stay bit-identical.
    let gap = geo.map_or(62.4, |g| g.gap.nominal_m * 1e6) * 1e-6;
    let c = s.or_default(
        &limits::mechanics::CLEARANCE_UM,
        "clearance_um",
        f.clearance_um,
        notes,
    )? * 1e-6;
    if c >= gap {
        return Err(s
            .err(
                "clearance_um",
                format!(
                    "clearance {} um must be smaller than the gap {} um (gap.nominal_um)",
                    c * 1e6,
                    gap * 1e6
                ),
            )
            .into());
    }
    Ok((gap, c))
}

/// The tip radius (mm) and the flat tip's face radius (m).
fn tip_radii(
    s: &Source,
    f: &ContactFile,
    tip_shape: TipShape,
    notes: &mut Vec<String>,
) -> Result<(f64, Option<f64>), MechanicsError> {
    let r = match f.tip_radius_mm {
        Some(r) => s.check(&limits::mechanics::TIP_RADIUS_MM, "tip_radius_mm", r)?,
        None if tip_shape == TipShape::Sphere => s.or_default(
            &limits::mechanics::TIP_RADIUS_MM,
            "tip_radius_mm",
            None,
            notes,
        )?,
        None => s.or_default(
            &limits::mechanics::TIP_RADIUS_MM,
            "tip_radius_mm",
            None,
            &mut Vec::new(),
        )?,
    };
    let face = match s.check_opt(
        &limits::mechanics::FACE_RADIUS_MM,
        "face_radius_mm",
        f.face_radius_mm,
    )? {
        Some(r) if tip_shape == TipShape::Flat => Some(r * 1e-3),
        Some(_) => {
            return Err(s
                .err(
                    "face_radius_mm",
                    "applies to tip_shape = \"flat\" only (a sphere has tip_radius_mm)",
                )
                .into())
        }
        None => None,
    };
    Ok((r, face))
}

fn parse_carriage(
    f: &CarriageFile,
    s: Source,
    notes: &mut Vec<String>,
) -> Result<CarriageInput, MechanicsError> {
    let s = &s;
    let j = match (
        s.check_opt(
            &limits::mechanics::CARRIAGE_INERTIA,
            "inertia_kg_m2",
            f.inertia_kg_m2,
        )?,
        s.check_opt(
            &limits::mechanics::CARRIAGE_MASS_KG,
            "equivalent_mass_kg",
            f.equivalent_mass_kg,
        )?,
        s.check_opt(
            &limits::mechanics::HEAD_RADIUS_MM,
            "head_radius_mm",
            f.head_radius_mm,
        )?,
    ) {
        (Some(j), None, None) => j,
        (None, Some(m), Some(r)) => m * (r * 1e-3).powi(2),
        (None, None, None) => {
            notes.push("carriage.inertia_kg_m2 = 6.4e-6 (assumed: textbook 3.5-inch carriage; the paper gives no J)".into());
            6.4e-6
        }
        _ => {
            return Err(s
                .err(
                    "inertia_kg_m2",
                    "give either inertia_kg_m2 or both equivalent_mass_kg and head_radius_mm",
                )
                .into())
        }
    };
    let f0 = s.or_default(
        &limits::mechanics::CARRIAGE_MODE_HZ,
        "own_mode_hz",
        f.own_mode_hz,
        notes,
    )?;
    let z0 = s.or_default(
        &limits::mechanics::CARRIAGE_DAMPING,
        "own_damping_ratio",
        f.own_damping_ratio,
        notes,
    )?;
    Ok(CarriageInput {
        inertia_kg_m2: j,
        own_mode_hz: f0,
        own_damping_ratio: z0,
    })
}

/// The coil resistance the geometry states or implies (copper wire over the mean turn), ohm.
fn geometry_coil_resistance(geo: Option<&Geometry>) -> Option<f64> {
    let reg = geo.and_then(|g| g.coils().next())?;
    let c = reg.coil.as_ref()?;
    if let Some(r) = c.resistance_ohm {
        return Some(r);
    }
    let d = c.wire_diameter_m?;
    let poly = reg.shape.polygon_at(0.0);
    let r_mean = 0.5
        * (poly.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min)
            + poly.iter().map(|p| p[0]).fold(0.0, f64::max));
    let len = c.turns * 2.0 * std::f64::consts::PI * r_mean;
    Some(COPPER_RESISTIVITY_OHM_M * len / (std::f64::consts::PI * d * d / 4.0))
}

fn coil_resistance(
    s: &Source,
    f: &DriveFile,
    v: f64,
    geo: Option<&Geometry>,
    notes: &mut Vec<String>,
) -> Result<f64, MechanicsError> {
    let stated = geo
        .and_then(|g| g.coils().next())
        .and_then(|r| r.coil.as_ref())
        .is_some_and(|c| c.resistance_ohm.is_some());
    let limit = &limits::geometry::COIL_RESISTANCE_OHM;
    let r = match (
        s.check_opt(limit, "coil_resistance_ohm", f.coil_resistance_ohm)?,
        geometry_coil_resistance(geo),
    ) {
        (Some(_), Some(_)) if stated => {
            return Err(s
                .err(
                    "coil_resistance_ohm",
                    "the coil region already states resistance_ohm: the coil resistance has \
                     one key, coil.resistance_ohm of the coil region",
                )
                .into())
        }
        (Some(r), _) | (None, Some(r)) => r,
        (None, None) => {
            // No resistance anywhere: the whole circuit resistance is the coil's, chosen so
            // that the paper's 5 V / 145 mA operating point holds.
            let r = v / 0.145;
            notes.push(format!(
                "drive.coil_resistance_ohm = {r:.3} (assumed: V / 0.145 A, no coil resistance or wire in the file)"
            ));
            r
        }
    };
    Ok(s.check(limit, "coil_resistance_ohm", r)?)
}

/// Most beam elements per spring-arm segment ([`limits::mechanics::SPRING_ELEMENTS`]).
pub const MAX_ELEMENTS_PER_SEGMENT: f64 = limits::mechanics::SPRING_ELEMENTS.max;
/// Largest drive current in the file, A (the magnetic solver's limit).
pub const MAX_DRIVE_CURRENT_A: f64 = limits::mechanics::CONTACT_CURRENT_A.max;
/// Largest supply voltage, V ([`limits::mechanics::SUPPLY_VOLTAGE_V`]).
pub const MAX_SUPPLY_VOLTAGE_V: f64 = limits::mechanics::SUPPLY_VOLTAGE_V.max;
/// Range of `drive.sine_frequency_hz`, Hz ([`limits::mechanics::SINE_FREQUENCY_HZ`]).
pub const SINE_FREQUENCY_RANGE_HZ: (f64, f64) = (
    limits::mechanics::SINE_FREQUENCY_HZ.min,
    limits::mechanics::SINE_FREQUENCY_HZ.max,
);
/// Longest `drive.hold_ms`, ms ([`limits::mechanics::HOLD_MS`]).
pub const MAX_HOLD_MS: f64 = limits::mechanics::HOLD_MS.max;
/// Most arms of a spring (`spring.arms`, `[[spring.arm]]`).
pub const MAX_SPRING_ARMS: usize = limits::mechanics::SPRING_ARMS.max_count();
/// Most points of one `[[spring.arm]]` polyline.
pub const MAX_ARM_POINTS: usize = limits::mechanics::SPRING_ARM_POINTS.max_count();
/// Most nodes of the spring's frame model: its stiffness is a dense matrix of 6 dofs per node
/// (1000 nodes: 6000 dofs, 2 x 288 MB and about 10^11 flops to factor).
pub const MAX_FRAME_NODES: usize = limits::mechanics::FRAME_NODES.max_count();
/// Bytes of the frame model for `nodes` free nodes: the dense global stiffness and its free
/// block, 8 bytes per entry.
pub fn frame_bytes(nodes: usize) -> f64 {
    let n = 6.0 * (nodes as f64 + 1.0);
    2.0 * 8.0 * n * n
}

fn parse_drive(
    f: &DriveFile,
    s: Source,
    geo: Option<&Geometry>,
    notes: &mut Vec<String>,
) -> Result<DriveInput, MechanicsError> {
    let s = &s;
    let v = s.or_default(
        &limits::mechanics::SUPPLY_VOLTAGE_V,
        "supply_voltage_v",
        f.supply_voltage_v,
        notes,
    )?;
    let r_coil = coil_resistance(s, f, v, geo, notes)?;
    let series = series_resistance(s, f, v, r_coil)?;
    let ic = s.or_default(
        &limits::mechanics::CONTACT_CURRENT_A,
        "contact_current_a",
        f.contact_current_a,
        notes,
    )?;
    let fs = s.or_default(
        &limits::mechanics::SINE_FREQUENCY_HZ,
        "sine_frequency_hz",
        f.sine_frequency_hz,
        notes,
    )?;
    let amp = s.check_opt(
        &limits::mechanics::SINE_AMPLITUDE_A,
        "sine_amplitude_a",
        f.sine_amplitude_a,
    )?;
    if amp.is_none() {
        notes.push(
            "drive.sine_amplitude_a = 0.5 x pull-in current (assumed: Fig. 12 gives no amplitude)"
                .into(),
        );
    }
    let hold = s.check_opt(&limits::mechanics::HOLD_MS, "hold_ms", f.hold_ms)?;
    Ok(DriveInput {
        supply_voltage_v: v,
        coil_resistance_ohm: r_coil,
        series_resistance_ohm: series,
        contact_current_a: ic,
        sine_frequency_hz: fs,
        sine_amplitude_a: amp,
        hold_s: hold.map(|h| h * 1e-3),
    })
}

/// The series resistance (ohm): given, or what the operating current (default 0.145 A) at the
/// supply voltage `v` (V) needs beyond the coil's `r_coil` (ohm).
fn series_resistance(
    s: &Source,
    f: &DriveFile,
    v: f64,
    r_coil: f64,
) -> Result<f64, MechanicsError> {
    let series = match (f.series_resistance_ohm, f.operating_current_a) {
        (Some(_), Some(_)) => {
            return Err(s
                .err(
                    "series_resistance_ohm",
                    "give series_resistance_ohm or operating_current_a, not both",
                )
                .into())
        }
        (Some(r), None) => s.check(
            &limits::mechanics::SERIES_RESISTANCE_OHM,
            "series_resistance_ohm",
            r,
        )?,
        (None, i) => {
            let i = s.or_default(
                &limits::mechanics::OPERATING_CURRENT_A,
                "operating_current_a",
                i,
                &mut Vec::new(),
            )?;
            let r = v / i - r_coil;
            if r < -1e-9 * r_coil {
                return Err(s
                    .err(
                        "operating_current_a",
                        format!(
                            "{i} A needs {} ohm in total, less than the coil's {r_coil} ohm",
                            v / i
                        ),
                    )
                    .into());
            }
            r.max(0.0)
        }
    };
    Ok(series)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<MechanicsInput, MechanicsError> {
        MechanicsInput::from_text(text, "test.toml")
    }

    const BASE: &str = "[moving]\nmass_g = 1.0\n[drive]\ncoil_resistance_ohm = 33.0\n";

    #[test]
    fn defaults_are_applied_and_assumptions_listed() {
        let m = parse(BASE).unwrap();
        assert!((m.contact.clearance_m - 50e-6).abs() < 1e-18);
        assert!((m.drive.total_resistance_ohm() - 5.0 / 0.145).abs() < 1e-9);
        assert!(m
            .assumptions
            .iter()
            .any(|a| a.starts_with("carriage.inertia_kg_m2")));
        assert!(m
            .assumptions
            .iter()
            .any(|a| a.starts_with("spring.arm_width_mm")));
        // Paper values are not listed as assumptions.
        assert!(!m
            .assumptions
            .iter()
            .any(|a| a.starts_with("contact.clearance_um")));
    }

    #[test]
    fn bad_values_name_file_section_and_field() {
        let cases = [
            (
                "[spring]\naxial_stiffness_n_per_m = -5000\n",
                "axial_stiffness_n_per_m",
            ),
            (
                "[moving]\nmass_g = 0.0\n[drive]\ncoil_resistance_ohm = 33.0\n",
                "mass_g",
            ),
            (
                "[contact]\nfriction_coefficient = 0.0\n",
                "friction_coefficient",
            ),
            ("[contact]\nclearance_um = 70.0\n", "clearance_um"),
            ("[contact]\ngap_um = nan\n", "gap_um"),
            ("[spring]\nthickness_mm = -0.1\n", "thickness_mm"),
            ("[spring]\nthicknes_mm = 0.1\n", "thicknes_mm"),
            (
                "[carriage]\ninertia_kg_m2 = 1e-6\nequivalent_mass_kg = 1e-3\n",
                "inertia_kg_m2",
            ),
        ];
        for (extra, field) in cases {
            let text = if extra.contains("[moving]") {
                extra.to_string()
            } else {
                format!("{BASE}{extra}")
            };
            let e = parse(&text).unwrap_err().to_string();
            assert!(e.contains("test.toml") && e.contains(field), "{extra}: {e}");
        }
    }

    #[test]
    fn the_table_of_defaults_above_is_the_limits_table() {
        let rows: Vec<Vec<String>> = include_str!("input.rs")
            .lines()
            .filter_map(|l| l.strip_prefix("//! | "))
            .map(|l| l.split(" | ").map(|c| c.trim().to_string()).collect())
            .collect();
        let mut checked = 0;
        for l in crate::limits::TABLE {
            for key in l.keys {
                let section = key.split('.').next().unwrap_or_default();
                if !["spring", "moving", "contact", "carriage", "drive"].contains(&section)
                    || key.contains('*')
                {
                    continue;
                }
                let row = rows
                    .iter()
                    .find(|r| r[0] == *key)
                    .unwrap_or_else(|| panic!("no row for {key} in the table of defaults"));
                match l.default {
                    crate::limits::Default::Value(v, origin) => {
                        let first: f64 = row[1]
                            .split_whitespace()
                            .next()
                            .and_then(|t| t.parse().ok())
                            .unwrap_or_else(|| panic!("{key}: {:?} is not a number", row[1]));
                        assert_eq!(first, v, "{key}: the docs say {}, the table {v}", row[1]);
                        let word = match origin {
                            crate::limits::Origin::Paper => "paper",
                            crate::limits::Origin::Handbook => "handbook",
                            crate::limits::Origin::Assumed(_) => "ASSUMED",
                            crate::limits::Origin::Numerical => "numerical",
                        };
                        assert!(
                            row[2].starts_with(word),
                            "{key}: origin {:?} vs {word}",
                            row[2]
                        );
                    }
                    crate::limits::Default::Derived(_) | crate::limits::Default::None => {
                        assert!(
                            row[1].parse::<f64>().is_err(),
                            "{key}: the docs give the number {} the table does not have",
                            row[1]
                        );
                    }
                }
                checked += 1;
            }
        }
        assert!(checked > 40, "{checked}");
    }

    #[test]
    fn polyline_spring_arms_are_read_in_mm() {
        let text = format!(
            "{BASE}[spring]\nkind = \"polyline\"\n[[spring.arm]]\npoints_mm = [[1.5, 0.0], [4.0, 1.0], [6.5, 0.0]]\nwidth_mm = 0.5\n[[spring.arm]]\npoints_mm = [[-1.5, 0.0], [-6.5, 0.0]]\n"
        );
        let m = parse(&text).unwrap();
        assert_eq!(m.spring.arms.len(), 2);
        assert!((m.spring.arms[0].points_m[1][0] - 4e-3).abs() < 1e-15);
        assert_eq!(m.spring.arms[0].width_m, 0.5e-3);
        assert_eq!(m.spring.arms[1].width_m, 1.5e-3);
    }

    #[test]
    fn prototype_file_parses_with_geometry_mass() {
        let geo = Geometry::from_file(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/geometries/prototype.toml"
        ))
        .unwrap();
        let m = MechanicsInput::from_geometry(&geo).unwrap();
        assert!(m.moving.mass_source.contains("plate"));
        assert!(m.moving.mass_kg > 5e-4 && m.moving.mass_kg < 2e-3);
        assert!((m.contact.gap_m - 62.4e-6).abs() < 1e-12);
        assert!((m.moving.shaft_diameter_m - 2e-3).abs() < 1e-12);
    }
}
