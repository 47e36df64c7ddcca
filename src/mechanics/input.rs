//! The mechanics sections of a design file: `[spring]`, `[moving]`, `[contact]`, `[carriage]`
//! and `[drive]` (their serde mirrors are in [`crate::schema`], which refuses unknown keys).
//! Lengths in the file are in mm (clearance in um, as in the `[gap]` section), each key says
//! its unit; values are converted to SI here, once.
//!
//! Every key has a documented default. Defaults taken from the paper are marked "paper", those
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
//! | spring.youngs_modulus_gpa, poisson, proof_strength_mpa, fatigue_strength_mpa, density_kg_m3 | from the material library | handbook (proxies, see materials) |
//! | spring.tensile_strength_mpa | 590 | handbook (JIS H3110 minimum) |
//! | spring.elements_per_segment | 6 | numerical |
//! | spring.shear_deformation | true | numerical (Timoshenko) |
//! | spring.axial_stiffness_n_per_m | none: the frame model's k_z | override, e.g. the paper's 5000 |
//! | `[[spring.arm]]` points_mm = [[x, y], ...], width_mm, thickness_mm | hub to ring | polyline arms |
//! | moving.mass_g | none: from the geometry's moving regions | explicit path |
//! | moving.regions | [] = all moving regions | geometry |
//! | moving.extra_mass_g | 0 | ASSUMED (spring hub, glue) |
//! | moving.shaft_diameter_mm | 2 x the `shaft` region's outer radius, else 2.0 | geometry / ASSUMED |
//! | moving.tip_height_mm | 3.6 (spring plane to the contact end) | ASSUMED |
//! | moving.shaft_youngs_modulus_gpa, shaft_poisson | 71, 0.33 | handbook (aluminium) |
//! | moving.damping_ratio | 0.02 | ASSUMED |
//! | contact.clearance_um | 50 | paper |
//! | contact.tip_shape | "flat" (full-face contact of the shaft's end; or "sphere") | paper ("top surface"); full-face contact ASSUMED |
//! | contact.tip_radius_mm | 2.0 (crowned tip, used with tip_shape = "sphere") | ASSUMED |
//! | contact.face_radius_mm | none: the tip's rotation held rigidly (guided) | calibration DOF: land radius of the flat end face (shaft radius minus its edge chamfer), 0.5 mm to the shaft radius; the face then tilts elastically with K_rot = (4/3) E* a^3 (`contact` module docs) |
//! | contact.friction_coefficient | 0.3 | ASSUMED (Al-Al clean 1.05-1.35, Al-steel 0.61; films lower it) |
//! | contact.tip_youngs_modulus_gpa, tip_poisson | 71, 0.33 | handbook (aluminium shaft) |
//! | contact.carriage_youngs_modulus_gpa, carriage_poisson | 71, 0.33 | ASSUMED (aluminium carriage) |
//! | contact.radius_from_pivot_mm | 17 | paper |
//! | contact.eq10_reading | "remaining-gap" | ASSUMED reading of Eq. 10 |
//! | contact.airflow_amplitude_nm | 50 (carriage vibration at the contact point) | ASSUMED |
//! | contact.loss_factor | 0.02 (hysteretic loss of the new support path) | ASSUMED |
//! | carriage.inertia_kg_m2 | 6.4e-6 | ASSUMED (textbook 3.5-inch carriage; the paper gives no J) |
//! | carriage.equivalent_mass_kg + head_radius_mm | alternative: J = m r^2 | benchmark (1e-3 kg) |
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

/// Errors and checks for the keys of one section.
struct Keys<'a> {
    file: &'a str,
    section: &'static str,
}

/// Where a default comes from: ASSUMED defaults are listed in the report.
enum Origin {
    Paper,
    Handbook,
    Assumed(&'static str),
    Other,
}

impl Keys<'_> {
    fn err(&self, field: &str, problem: String) -> MechanicsError {
        MechanicsError::Input {
            file: self.file.into(),
            section: self.section.into(),
            field: field.into(),
            problem,
        }
    }

    /// The file's value (which must be finite) or the default; records ASSUMED defaults.
    fn num(
        &self,
        key: &str,
        value: Option<f64>,
        default: f64,
        origin: Origin,
        notes: &mut Vec<String>,
    ) -> Result<f64, MechanicsError> {
        match value {
            Some(v) => self.finite(key, v),
            None => {
                if let Origin::Assumed(why) = origin {
                    notes.push(format!(
                        "{}.{key} = {default} (assumed: {why})",
                        self.section
                    ));
                }
                Ok(default)
            }
        }
    }

    /// An optional value, finite when given.
    fn opt(&self, key: &str, value: Option<f64>) -> Result<Option<f64>, MechanicsError> {
        value.map(|v| self.finite(key, v)).transpose()
    }

    fn finite(&self, key: &str, v: f64) -> Result<f64, MechanicsError> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.err(key, format!("must be a finite number, got {v}")))
        }
    }

    fn positive(&self, key: &str, v: f64) -> Result<f64, MechanicsError> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.err(key, format!("must be positive, got {v}")))
        }
    }

    fn non_negative(&self, key: &str, v: f64) -> Result<f64, MechanicsError> {
        if v.is_finite() && v >= 0.0 {
            Ok(v)
        } else {
            Err(self.err(key, format!("must be >= 0, got {v}")))
        }
    }

    fn poisson(&self, key: &str, v: f64) -> Result<f64, MechanicsError> {
        if v > -1.0 && v < 0.5 {
            Ok(v)
        } else {
            Err(self.err(
                key,
                format!("Poisson's ratio must lie in (-1, 0.5), got {v}"),
            ))
        }
    }

    /// An elastic pair (E in GPa, Poisson's ratio) with defaults.
    #[allow(clippy::too_many_arguments)]
    fn elastic(
        &self,
        (e_key, e): (&str, Option<f64>),
        (nu_key, nu): (&str, Option<f64>),
        e_gpa: f64,
        nu_default: f64,
        origin: fn() -> Origin,
        notes: &mut Vec<String>,
    ) -> Result<Elastic, MechanicsError> {
        let e = self.num(e_key, e, e_gpa, origin(), notes)?;
        let n = self.num(nu_key, nu, nu_default, origin(), notes)?;
        Ok(Elastic {
            youngs_modulus_pa: self.positive(e_key, e)? * 1e9,
            poisson: self.poisson(nu_key, n)?,
        })
    }
}

impl MechanicsInput {
    /// Parses the mechanics sections of a document given as text, without a geometry: mass and
    /// coil data must then be explicit (or the defaults are used).
    pub fn from_text(text: &str, source_name: &str) -> Result<Self, crate::Error> {
        let doc = DesignFile::from_text(text, source_name)
            .map_err(crate::geometry::GeometryError::from)?;
        Ok(Self::from_document(&doc, source_name, None)?)
    }

    /// The mechanics sections of a validated geometry's document (`geo.raw`), validated with
    /// that geometry: the same validator as [`MechanicsInput::from_document`], which
    /// `design::input::DesignInput` runs.
    pub fn from_geometry(geo: &Geometry) -> Result<Self, crate::Error> {
        let doc = DesignFile::from_table(&geo.raw, &geo.source)
            .map_err(crate::geometry::GeometryError::from)?;
        Ok(Self::from_document(&doc, &geo.source, Some(geo))?)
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
        let (spring, k_override) = parse_spring(
            &doc.spring.clone().unwrap_or_default(),
            file,
            geo,
            &mut notes,
        )?;
        let moving = parse_moving(
            &doc.moving.clone().unwrap_or_default(),
            file,
            geo,
            &mut notes,
        )?;
        let contact = parse_contact(
            &doc.contact.clone().unwrap_or_default(),
            file,
            geo,
            &mut notes,
        )?;
        let carriage = parse_carriage(&doc.carriage.clone().unwrap_or_default(), file, &mut notes)?;
        let drive = parse_drive(
            &doc.drive.clone().unwrap_or_default(),
            file,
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

fn spring_material(
    s: &Keys,
    f: &SpringFile,
    geo: Option<&Geometry>,
    notes: &mut Vec<String>,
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
        return Err(s.err("material", format!("unknown material {mat_name:?}")));
    }
    let e = s.num(
        "youngs_modulus_gpa",
        f.youngs_modulus_gpa,
        mat.youngs_modulus_pa * 1e-9,
        Origin::Handbook,
        notes,
    )?;
    mat.youngs_modulus_pa = s.positive("youngs_modulus_gpa", e)? * 1e9;
    let nu = s.num("poisson", f.poisson, mat.poisson, Origin::Handbook, notes)?;
    mat.poisson = s.poisson("poisson", nu)?;
    for (key, value, slot) in [
        (
            "proof_strength_mpa",
            f.proof_strength_mpa,
            &mut mat.proof_strength_pa,
        ),
        (
            "fatigue_strength_mpa",
            f.fatigue_strength_mpa,
            &mut mat.fatigue_strength_pa,
        ),
        (
            "tensile_strength_mpa",
            f.tensile_strength_mpa,
            &mut mat.tensile_strength_pa,
        ),
    ] {
        let v = s.num(key, value, *slot * 1e-6, Origin::Handbook, notes)?;
        *slot = s.positive(key, v)? * 1e6;
    }
    let rho = s.num(
        "density_kg_m3",
        f.density_kg_m3,
        mat.density_kg_m3,
        Origin::Handbook,
        notes,
    )?;
    mat.density_kg_m3 = s.non_negative("density_kg_m3", rho)?;
    Ok(mat)
}

fn parse_spring(
    f: &SpringFile,
    file: &str,
    geo: Option<&Geometry>,
    notes: &mut Vec<String>,
) -> Result<(Spring, Option<f64>), MechanicsError> {
    let s = Keys {
        file,
        section: "spring",
    };
    let kind = f.kind.unwrap_or(SpringKind::Cross);
    let mat = spring_material(&s, f, geo, notes)?;
    let dims = spring_dims(&s, f, notes)?;
    let n_arms = s.num("arms", f.arms, 4.0, Origin::Paper, notes)?;
    let ne = s.num(
        "elements_per_segment",
        f.elements_per_segment,
        6.0,
        Origin::Other,
        notes,
    )?;
    let k_override = match s.opt("axial_stiffness_n_per_m", f.axial_stiffness_n_per_m)? {
        Some(k) => Some(s.positive("axial_stiffness_n_per_m", k)?),
        None => None,
    };
    if ne < 1.0 || ne.fract() != 0.0 || ne > MAX_ELEMENTS_PER_SEGMENT {
        return Err(s.err(
            "elements_per_segment",
            format!(
                "must be an integer in [1, {MAX_ELEMENTS_PER_SEGMENT}] (beam elements per arm \
                 segment; 6 already converges the stiffness), got {ne}"
            ),
        ));
    }
    let mut spring = match kind {
        SpringKind::Cross => cross_spring(&s, n_arms, &dims, mat)?,
        SpringKind::Polyline => polyline_spring(&s, f, &dims, mat)?,
    };
    spring.elements_per_segment = ne as usize;
    check_frame_size(&s, &spring)?;
    spring.shear_deformation = f.shear_deformation.unwrap_or(true);
    spring.validate().map_err(|e| e.in_file(file))?;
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
    s: &Keys,
    f: &SpringFile,
    notes: &mut Vec<String>,
) -> Result<SpringDims, MechanicsError> {
    let rh = s.num(
        "hub_radius_mm",
        f.hub_radius_mm,
        1.5,
        Origin::Assumed("no spring drawing in the paper"),
        notes,
    )?;
    let ro = s.num(
        "ring_radius_mm",
        f.ring_radius_mm,
        6.5,
        Origin::Assumed("inside the 15 mm outer diameter"),
        notes,
    )?;
    let w = s.num(
        "arm_width_mm",
        f.arm_width_mm,
        1.5,
        Origin::Assumed("round value; not fitted to k"),
        notes,
    )?;
    let t = s.num(
        "thickness_mm",
        f.thickness_mm,
        0.1,
        Origin::Assumed("typical spring sheet"),
        notes,
    )?;
    Ok(SpringDims {
        hub_radius_m: s.positive("hub_radius_mm", rh)? * 1e-3,
        ring_radius_m: s.positive("ring_radius_mm", ro)? * 1e-3,
        arm_width_m: s.positive("arm_width_mm", w)? * 1e-3,
        thickness_m: s.positive("thickness_mm", t)? * 1e-3,
    })
}

/// `n_arms` straight arms from the hub to the ring.
fn cross_spring(
    s: &Keys,
    n_arms: f64,
    d: &SpringDims,
    mat: SpringMaterial,
) -> Result<Spring, MechanicsError> {
    if n_arms < 2.0 || n_arms.fract() != 0.0 || n_arms > MAX_SPRING_ARMS as f64 {
        return Err(s.err(
            "arms",
            format!("must be an integer in [2, {MAX_SPRING_ARMS}], got {n_arms}"),
        ));
    }
    if d.ring_radius_m <= d.hub_radius_m {
        return Err(s.err(
            "ring_radius_mm",
            format!("must exceed hub_radius_mm ({} mm)", d.hub_radius_m * 1e3),
        ));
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
    s: &Keys,
    f: &SpringFile,
    d: &SpringDims,
    mat: SpringMaterial,
) -> Result<Spring, MechanicsError> {
    let arms = f.arm.as_ref().ok_or_else(|| {
        s.err(
            "arm",
            "kind = \"polyline\" needs [[spring.arm]] tables".into(),
        )
    })?;
    if arms.len() > MAX_SPRING_ARMS {
        return Err(s.err(
            "arm",
            format!(
                "{} [[spring.arm]] tables; at most {MAX_SPRING_ARMS}",
                arms.len()
            ),
        ));
    }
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
fn check_frame_size(s: &Keys, spring: &Spring) -> Result<(), MechanicsError> {
    let nodes: usize = spring
        .arms
        .iter()
        .map(|a| a.points_m.len().saturating_sub(1) * spring.elements_per_segment)
        .sum();
    if nodes > MAX_FRAME_NODES {
        return Err(s.err(
            "elements_per_segment",
            format!(
                "the frame model would have {nodes} nodes ({} arms x segments x {} elements \
                 per segment), above {MAX_FRAME_NODES}: its dense stiffness would need about \
                 {:.2} GB (6 elements per segment already converge the stiffness)",
                spring.arms.len(),
                spring.elements_per_segment,
                frame_bytes(nodes) / 1e9
            ),
        ));
    }
    Ok(())
}

fn parse_arm(s: &Keys, i: usize, a: &ArmFile, w: f64, t: f64) -> Result<Arm, MechanicsError> {
    let field = |k: &str| format!("arm[{i}].{k}");
    let num = |k: &str, v: Option<f64>, d: f64| -> Result<f64, MechanicsError> {
        match v {
            None => Ok(d),
            Some(x) if x > 0.0 && x.is_finite() => Ok(x * 1e-3),
            Some(x) => Err(s.err(&field(k), format!("must be a positive number, got {x}"))),
        }
    };
    if a.points_mm.len() > MAX_ARM_POINTS {
        return Err(s.err(
            &field("points_mm"),
            format!("{} points; at most {MAX_ARM_POINTS}", a.points_mm.len()),
        ));
    }
    let mut points_m = Vec::with_capacity(a.points_mm.len());
    for p in &a.points_mm {
        match p[..] {
            [x, y] if x.is_finite() && y.is_finite() => points_m.push([x * 1e-3, y * 1e-3]),
            _ => {
                return Err(s.err(
                    &field("points_mm"),
                    format!("bad point {p:?}: write [x, y] in mm"),
                ))
            }
        }
    }
    Ok(Arm {
        points_m,
        width_m: num("width_mm", a.width_mm, w)?,
        thickness_m: num("thickness_mm", a.thickness_mm, t)?,
    })
}

/// Moving mass (kg), its source and diametral inertia: explicit, or from the geometry.
fn moving_mass(
    s: &Keys,
    f: &MovingFile,
    geo: Option<&Geometry>,
) -> Result<(f64, String, Option<f64>), MechanicsError> {
    let names = f.regions.clone().unwrap_or_default();
    match (s.opt("mass_g", f.mass_g)?, geo) {
        (Some(m), _) => Ok((
            s.positive("mass_g", m)? * 1e-3,
            "explicit".to_string(),
            None,
        )),
        (None, Some(g)) => {
            let mp = super::moving::from_geometry(g, &names)?;
            let list: Vec<&str> = mp.regions.iter().map(|r| r.0.as_str()).collect();
            Ok((
                mp.mass_kg,
                format!("geometry regions: {}", list.join(", ")),
                Some(mp.diametral_inertia_kg_m2),
            ))
        }
        (None, None) => Err(s.err("mass_g", "needed when no geometry is given".into())),
    }
}

fn parse_moving(
    f: &MovingFile,
    file: &str,
    geo: Option<&Geometry>,
    notes: &mut Vec<String>,
) -> Result<MovingInput, MechanicsError> {
    let s = Keys {
        file,
        section: "moving",
    };
    let extra = s.num(
        "extra_mass_g",
        f.extra_mass_g,
        0.0,
        Origin::Assumed("spring hub and glue neglected"),
        notes,
    )?;
    let extra = s.non_negative("extra_mass_g", extra)? * 1e-3;
    let (mass, source, jxx) = moving_mass(&s, f, geo)?;
    let jxx = match s.opt("diametral_inertia_kg_mm2", f.diametral_inertia_kg_mm2)? {
        Some(j) => Some(s.positive("diametral_inertia_kg_mm2", j)? * 1e-6),
        None => jxx,
    };
    let shaft_r = geo.and_then(|g| g.region("shaft")).map(|r| {
        r.shape
            .polygon_at(0.0)
            .iter()
            .map(|p| p[0])
            .fold(0.0, f64::max)
    });
    let d = match (s.opt("shaft_diameter_mm", f.shaft_diameter_mm)?, shaft_r) {
        (Some(d), _) => d,
        (None, Some(r)) => 2e3 * r,
        (None, None) => {
            notes.push("moving.shaft_diameter_mm = 2.0 (assumed: no shaft region)".into());
            2.0
        }
    };
    let h = s.num(
        "tip_height_mm",
        f.tip_height_mm,
        3.6,
        Origin::Assumed("spring plane to contact end, not in the paper"),
        notes,
    )?;
    let shaft = s.elastic(
        ("shaft_youngs_modulus_gpa", f.shaft_youngs_modulus_gpa),
        ("shaft_poisson", f.shaft_poisson),
        71.0,
        0.33,
        || Origin::Handbook,
        notes,
    )?;
    let zeta = s.num(
        "damping_ratio",
        f.damping_ratio,
        0.02,
        Origin::Assumed("not measured in the paper"),
        notes,
    )?;
    Ok(MovingInput {
        mass_kg: mass + extra,
        mass_source: source,
        diametral_inertia_kg_m2: jxx,
        shaft_diameter_m: s.positive("shaft_diameter_mm", d)? * 1e-3,
        tip_height_m: s.positive("tip_height_mm", h)? * 1e-3,
        shaft,
        damping_ratio: s.non_negative("damping_ratio", zeta)?,
    })
}

fn parse_contact(
    f: &ContactFile,
    file: &str,
    geo: Option<&Geometry>,
    notes: &mut Vec<String>,
) -> Result<ContactInput, MechanicsError> {
    let s = Keys {
        file,
        section: "contact",
    };
    let (gap, c) = rest_gap_and_clearance(&s, f, geo, notes)?;
    let tip_shape = f.tip_shape.unwrap_or_else(|| {
        notes.push(
            "contact.tip_shape = \"flat\" (assumed: full-face contact of the shaft's top surface)"
                .into(),
        );
        TipShape::Flat
    });
    let (r, face) = tip_radii(&s, f, tip_shape, notes)?;
    let mu = s.num(
        "friction_coefficient",
        f.friction_coefficient,
        0.3,
        Origin::Assumed("Al on Al with surface films"),
        notes,
    )?;
    if mu.is_nan() || mu <= 0.0 {
        return Err(s.err("friction_coefficient", format!("mu must be > 0, got {mu}")));
    }
    let tip = s.elastic(
        ("tip_youngs_modulus_gpa", f.tip_youngs_modulus_gpa),
        ("tip_poisson", f.tip_poisson),
        71.0,
        0.33,
        || Origin::Handbook,
        notes,
    )?;
    let car = s.elastic(
        ("carriage_youngs_modulus_gpa", f.carriage_youngs_modulus_gpa),
        ("carriage_poisson", f.carriage_poisson),
        71.0,
        0.33,
        || Origin::Assumed("aluminium carriage"),
        notes,
    )?;
    let rc = s.num(
        "radius_from_pivot_mm",
        f.radius_from_pivot_mm,
        17.0,
        Origin::Paper,
        notes,
    )?;
    let reading = f.eq10_reading.unwrap_or_else(|| {
        notes.push("contact.eq10_reading = \"remaining-gap\" (assumed: K(z) at the remaining gap, spring force k x clearance)".into());
        Eq10Reading::RemainingGap
    });
    let amp = s.num(
        "airflow_amplitude_nm",
        f.airflow_amplitude_nm,
        50.0,
        Origin::Assumed("not given by the paper"),
        notes,
    )?;
    let eta = s.num(
        "loss_factor",
        f.loss_factor,
        0.02,
        Origin::Assumed("not measured"),
        notes,
    )?;
    Ok(ContactInput {
        gap_m: gap,
        clearance_m: c,
        tip_shape,
        tip_radius_m: s.positive("tip_radius_mm", r)? * 1e-3,
        face_radius_m: face,
        friction_coefficient: mu,
        tip,
        carriage_surface: car,
        radius_from_pivot_m: s.positive("radius_from_pivot_mm", rc)? * 1e-3,
        eq10_reading: reading,
        airflow_amplitude_m: s.positive("airflow_amplitude_nm", amp)? * 1e-9,
        loss_factor: s.non_negative("loss_factor", eta)?,
    })
}

/// The rest gap and the clearance (travel to the carriage, smaller than the gap), m.
fn rest_gap_and_clearance(
    s: &Keys,
    f: &ContactFile,
    geo: Option<&Geometry>,
    notes: &mut Vec<String>,
) -> Result<(f64, f64), MechanicsError> {
    // The rest gap is the geometry's `gap.nominal_um` (its one key); without a geometry the
    // paper's measured 62.4 um. Taken through um as before (`* 1e6 * 1e-6`, which can move it
    // by one ulp) so that reports stay bit-identical.
    let gap = geo.map_or(62.4, |g| g.gap.nominal_m * 1e6) * 1e-6;
    let c = s.num("clearance_um", f.clearance_um, 50.0, Origin::Paper, notes)?;
    let c = s.positive("clearance_um", c)? * 1e-6;
    if c >= gap {
        return Err(s.err(
            "clearance_um",
            format!(
                "clearance {} um must be smaller than the gap {} um (gap.nominal_um)",
                c * 1e6,
                gap * 1e6
            ),
        ));
    }
    Ok((gap, c))
}

/// The tip radius (mm as given, checked by the caller) and the flat tip's face radius (m).
fn tip_radii(
    s: &Keys,
    f: &ContactFile,
    tip_shape: TipShape,
    notes: &mut Vec<String>,
) -> Result<(f64, Option<f64>), MechanicsError> {
    let r = match s.opt("tip_radius_mm", f.tip_radius_mm)? {
        Some(r) => r,
        None => {
            if tip_shape == TipShape::Sphere {
                notes.push("contact.tip_radius_mm = 2 (assumed: crowned shaft tip)".into());
            }
            2.0
        }
    };
    let face = match s.opt("face_radius_mm", f.face_radius_mm)? {
        Some(r) if tip_shape == TipShape::Flat => Some(s.positive("face_radius_mm", r)? * 1e-3),
        Some(_) => {
            return Err(s.err(
                "face_radius_mm",
                "applies to tip_shape = \"flat\" only (a sphere has tip_radius_mm)".to_string(),
            ))
        }
        None => None,
    };
    Ok((r, face))
}

fn parse_carriage(
    f: &CarriageFile,
    file: &str,
    notes: &mut Vec<String>,
) -> Result<CarriageInput, MechanicsError> {
    let s = Keys {
        file,
        section: "carriage",
    };
    let j = match (
        s.opt("inertia_kg_m2", f.inertia_kg_m2)?,
        s.opt("equivalent_mass_kg", f.equivalent_mass_kg)?,
        s.opt("head_radius_mm", f.head_radius_mm)?,
    ) {
        (Some(j), None, None) => s.positive("inertia_kg_m2", j)?,
        (None, Some(m), Some(r)) => {
            s.positive("equivalent_mass_kg", m)? * (s.positive("head_radius_mm", r)? * 1e-3).powi(2)
        }
        (None, None, None) => {
            notes.push("carriage.inertia_kg_m2 = 6.4e-6 (assumed: textbook 3.5-inch carriage; the paper gives no J)".into());
            6.4e-6
        }
        _ => {
            return Err(s.err(
                "inertia_kg_m2",
                "give either inertia_kg_m2 or both equivalent_mass_kg and head_radius_mm".into(),
            ))
        }
    };
    let f0 = s.num("own_mode_hz", f.own_mode_hz, 90.0, Origin::Paper, notes)?;
    let z0 = s.num(
        "own_damping_ratio",
        f.own_damping_ratio,
        0.5,
        Origin::Paper,
        notes,
    )?;
    Ok(CarriageInput {
        inertia_kg_m2: j,
        own_mode_hz: s.positive("own_mode_hz", f0)?,
        own_damping_ratio: s.non_negative("own_damping_ratio", z0)?,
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
    s: &Keys,
    f: &DriveFile,
    v: f64,
    geo: Option<&Geometry>,
    notes: &mut Vec<String>,
) -> Result<f64, MechanicsError> {
    let stated = geo
        .and_then(|g| g.coils().next())
        .and_then(|r| r.coil.as_ref())
        .is_some_and(|c| c.resistance_ohm.is_some());
    let r = match (
        s.opt("coil_resistance_ohm", f.coil_resistance_ohm)?,
        geometry_coil_resistance(geo),
    ) {
        (Some(_), Some(_)) if stated => {
            return Err(s.err(
                "coil_resistance_ohm",
                "the coil region already states resistance_ohm: the coil resistance has one key, \
                 coil.resistance_ohm of the coil region"
                    .into(),
            ))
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
    s.positive("coil_resistance_ohm", r)
}

/// Most beam elements per spring-arm segment.
pub const MAX_ELEMENTS_PER_SEGMENT: f64 = 1000.0;
/// Largest drive current in the file, A (the magnetic solver's limit).
pub const MAX_DRIVE_CURRENT_A: f64 = 1e4;
/// Largest supply voltage, V (the paper's supply is 5 V; magnet-wire insulation is rated for
/// hundreds of volts, and above this the series resistance makes the electrical time constant
/// so short that the transient exhausts its step budget).
pub const MAX_SUPPLY_VOLTAGE_V: f64 = 1000.0;
/// Range of `drive.sine_frequency_hz`, Hz: the sine test (paper Fig. 12, 50 Hz) integrates 3
/// periods, so below 1 Hz it runs longer than the integrator's step budget allows; above
/// 100 kHz the rigid plate on a massless spring (first spring mode in the kHz range) is no
/// model.
pub const SINE_FREQUENCY_RANGE_HZ: (f64, f64) = (1.0, 1e5);
/// Longest `drive.hold_ms`, ms: the plate settles within a few milliseconds; a hold of 1 s
/// already uses a large part of the transient's step budget.
pub const MAX_HOLD_MS: f64 = 1000.0;
/// Most arms of a spring (`spring.arms`, `[[spring.arm]]`).
pub const MAX_SPRING_ARMS: usize = 64;
/// Most points of one `[[spring.arm]]` polyline.
pub const MAX_ARM_POINTS: usize = 1000;
/// Most nodes of the spring's frame model: its stiffness is a dense matrix of 6 dofs per node
/// (1000 nodes: 6000 dofs, 2 x 288 MB and about 10^11 flops to factor).
pub const MAX_FRAME_NODES: usize = 1000;
/// Bytes of the frame model for `nodes` free nodes: the dense global stiffness and its free
/// block, 8 bytes per entry.
pub fn frame_bytes(nodes: usize) -> f64 {
    let n = 6.0 * (nodes as f64 + 1.0);
    2.0 * 8.0 * n * n
}

fn parse_drive(
    f: &DriveFile,
    file: &str,
    geo: Option<&Geometry>,
    notes: &mut Vec<String>,
) -> Result<DriveInput, MechanicsError> {
    let s = Keys {
        file,
        section: "drive",
    };
    let v = supply_voltage(&s, f, notes)?;
    let r_coil = coil_resistance(&s, f, v, geo, notes)?;
    let series = series_resistance(&s, f, v, r_coil)?;
    let ic = s.num(
        "contact_current_a",
        f.contact_current_a,
        0.15,
        Origin::Paper,
        notes,
    )?;
    let fs = s.num(
        "sine_frequency_hz",
        f.sine_frequency_hz,
        50.0,
        Origin::Paper,
        notes,
    )?;
    let amp = s.opt("sine_amplitude_a", f.sine_amplitude_a)?;
    for (key, i) in [("contact_current_a", Some(ic)), ("sine_amplitude_a", amp)] {
        if let Some(i) = i.filter(|i| i.abs() > MAX_DRIVE_CURRENT_A) {
            return Err(s.err(
                key,
                format!(
                    "{i} A is above {MAX_DRIVE_CURRENT_A} A, the magnetic solver's limit (the \
                     actuator is driven with about 0.15 A)"
                ),
            ));
        }
    }
    if amp.is_none() {
        notes.push(
            "drive.sine_amplitude_a = 0.5 x pull-in current (assumed: Fig. 12 gives no amplitude)"
                .into(),
        );
    }
    let hold = s.opt("hold_ms", f.hold_ms)?;
    check_hold_and_frequency(&s, hold, fs)?;
    Ok(DriveInput {
        supply_voltage_v: v,
        coil_resistance_ohm: r_coil,
        series_resistance_ohm: series,
        contact_current_a: s.positive("contact_current_a", ic)?,
        sine_frequency_hz: s.positive("sine_frequency_hz", fs)?,
        sine_amplitude_a: amp.map(|a| s.positive("sine_amplitude_a", a)).transpose()?,
        hold_s: hold
            .map(|h| s.positive("hold_ms", h).map(|h| h * 1e-3))
            .transpose()?,
    })
}

/// `drive.supply_voltage_v`, positive and at most [`MAX_SUPPLY_VOLTAGE_V`], V.
fn supply_voltage(s: &Keys, f: &DriveFile, notes: &mut Vec<String>) -> Result<f64, MechanicsError> {
    let v = s.num(
        "supply_voltage_v",
        f.supply_voltage_v,
        5.0,
        Origin::Paper,
        notes,
    )?;
    let v = s.positive("supply_voltage_v", v)?;
    if v > MAX_SUPPLY_VOLTAGE_V {
        return Err(s.err(
            "supply_voltage_v",
            format!(
                "{v} V is above {MAX_SUPPLY_VOLTAGE_V} V (the paper's supply is 5 V; the coil's \
                 magnet wire is not insulated for more)"
            ),
        ));
    }
    Ok(v)
}

/// The series resistance (ohm): given, or what the operating current (default 0.145 A) at the
/// supply voltage `v` (V) needs beyond the coil's `r_coil` (ohm).
fn series_resistance(s: &Keys, f: &DriveFile, v: f64, r_coil: f64) -> Result<f64, MechanicsError> {
    let series = match (
        s.opt("series_resistance_ohm", f.series_resistance_ohm)?,
        s.opt("operating_current_a", f.operating_current_a)?,
    ) {
        (Some(_), Some(_)) => {
            return Err(s.err(
                "series_resistance_ohm",
                "give series_resistance_ohm or operating_current_a, not both".into(),
            ))
        }
        (Some(r), None) => s.non_negative("series_resistance_ohm", r)?,
        (None, i) => {
            let i = s.positive("operating_current_a", i.unwrap_or(0.145))?;
            let r = v / i - r_coil;
            if r < -1e-9 * r_coil {
                return Err(s.err(
                    "operating_current_a",
                    format!(
                        "{i} A needs {} ohm in total, less than the coil's {r_coil} ohm",
                        v / i
                    ),
                ));
            }
            r.max(0.0)
        }
    };
    Ok(series)
}

/// `drive.hold_ms` (when given) at most [`MAX_HOLD_MS`] and `drive.sine_frequency_hz` (Hz) in
/// [`SINE_FREQUENCY_RANGE_HZ`].
fn check_hold_and_frequency(s: &Keys, hold: Option<f64>, fs: f64) -> Result<(), MechanicsError> {
    if let Some(h) = hold.filter(|&h| h > MAX_HOLD_MS) {
        return Err(s.err(
            "hold_ms",
            format!(
                "{h} ms is above {MAX_HOLD_MS} ms (the plate settles within milliseconds; a \
                 longer hold only exhausts the transient's step budget)"
            ),
        ));
    }
    let (flo, fhi) = SINE_FREQUENCY_RANGE_HZ;
    if !(flo..=fhi).contains(&fs) {
        return Err(s.err(
            "sine_frequency_hz",
            format!(
                "{fs} Hz is outside [{flo}, {fhi}] Hz (the paper's sine test is at 50 Hz; 3 \
                 periods below 1 Hz exceed the integrator's step budget, and above 100 kHz the \
                 rigid plate on a spring is no model)"
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<MechanicsInput, crate::Error> {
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
