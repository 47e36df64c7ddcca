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
//! One file per section (`spring.rs`, `moving.rs`, `contact.rs`, `carriage.rs`, `drive.rs`) turns
//! its serde mirror into the SI struct declared here; this file holds those structs, the entry
//! points ([`MechanicsInput::from_document`] and the two that parse first), the helpers the
//! sections share and the size limits.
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

mod carriage;
mod contact;
mod drive;
mod moving;
mod spring;

use serde::{Deserialize, Serialize};

use super::contact::Elastic;
use super::spring::Spring;
use super::MechanicsError;
use crate::geometry::Geometry;
use crate::limits::{self, Limit, Refusal, Source};
use crate::schema::DesignFile;
use carriage::parse_carriage;
use contact::parse_contact;
use drive::parse_drive;
use moving::parse_moving;
use spring::parse_spring;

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

    /// The mechanics sections of a validated geometry's document ([`Geometry::doc`], as
    /// deserialised when the geometry was read), validated with that geometry: the same
    /// validator as [`MechanicsInput::from_document`], which `design::input::DesignInput` runs.
    pub fn from_geometry(geo: &Geometry) -> Result<Self, MechanicsError> {
        Self::from_document(&geo.doc, &geo.source, Some(geo))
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
        let rows: Vec<Vec<String>> = include_str!("mod.rs")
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
