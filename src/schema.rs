//! The schema of a design file: the whole TOML document deserialised once (serde,
//! `deny_unknown_fields` at every level) into a [`DesignFile`], a mirror of the file in file
//! units (mm, um, g, GPa, ...). A misspelt section or key is refused with the file, the line and
//! the key; a key that duplicates another (one quantity, one key) is refused naming the key to
//! use. The stages validate their sections of a `DesignFile` into SI types: `geometry` (`[gap]`,
//! `[outer]`, `[mesh]`, `[materials]`, `[[region]]`), `mechanics` (`[spring]`, `[moving]`,
//! `[contact]`, `[carriage]`, `[drive]`), `design` (`[design]`, `[tolerances]`), and
//! `design::input::DesignInput` runs them all, the one validator.
//!
//! This module is a leaf: it depends on serde and toml only.
//!
//! | section | read by | documented in |
//! |---|---|---|
//! | `title` | reports | - |
//! | `[gap]`, `[outer]`, `[mesh]`, `[materials.NAME]`, `[[region]]` | geometry | `geometries/README.md` |
//! | `[spring]`, `[moving]`, `[contact]`, `[carriage]`, `[drive]` | mechanics | `mechanics::input` |
//! | `[design]` | design loop | `design::config` |
//! | `[tolerances]` | Monte Carlo study | `design::tolerance` |
//! | `[requirements]` | requirement limits (any table accepted: not typed here yet) | `design::requirements` |
//! | `[report]`, `[[report.lines]]` | design report (B along lines) | `design::input::ReportLine` |

use serde::de::{self, Deserializer, MapAccess, Visitor};
use serde::Deserialize;
use std::fmt;
use std::marker::PhantomData;
use thiserror::Error;

/// A file that does not fit the schema: the file, the line (when read from text) and what is
/// wrong, naming the key.
#[derive(Debug, Clone, Error)]
#[error("{file}: {}{message}", where_prefix(*.line, .field.as_deref()))]
pub struct SchemaError {
    /// The file (or document) name.
    pub file: String,
    /// 1-based line of the offending key or value, when the document was read from text.
    pub line: Option<usize>,
    /// The key at that line with its section, e.g. `mesh.method`, `region[2].colour`,
    /// `sprng` (a section), when read from text.
    pub field: Option<String>,
    /// What is wrong (names the key).
    pub message: String,
}

/// A TOML error of `text` with its line and key.
fn located(text: &str, file: &str, e: &toml::de::Error) -> SchemaError {
    let (line, field) = match e.span() {
        Some(span) => {
            let (line, field) = locate(text, span);
            (Some(line), field)
        }
        None => (None, None),
    };
    SchemaError {
        file: file.to_string(),
        line,
        field,
        message: e.message().trim().to_string(),
    }
}

fn where_prefix(line: Option<usize>, field: Option<&str>) -> String {
    match (line, field) {
        (Some(l), Some(f)) => format!("line {l}: {f}: "),
        (Some(l), None) => format!("line {l}: "),
        _ => String::new(),
    }
}

impl DesignFile {
    /// Deserialises a whole document from its text; errors name `file`, the line and the key.
    pub fn from_text(text: &str, file: &str) -> Result<DesignFile, SchemaError> {
        toml::from_str(text).map_err(|e| located(text, file, &e))
    }

    /// Parses a document once into its table (kept where the document is edited) and its
    /// typed sections. The typed sections are deserialised from the table; only when that
    /// fails is the text deserialised again, so the error names the line and the key.
    pub fn parse(text: &str, file: &str) -> Result<(DesignFile, toml::Table), SchemaError> {
        let table: toml::Table = toml::from_str(text).map_err(|e| located(text, file, &e))?;
        match DesignFile::from_table(&table, file) {
            Ok(doc) => Ok((doc, table)),
            Err(plain) => Err(DesignFile::from_text(text, file).err().unwrap_or(plain)),
        }
    }

    /// Deserialises an already parsed (for example edited) document; no line numbers.
    pub fn from_table(table: &toml::Table, file: &str) -> Result<DesignFile, SchemaError> {
        table
            .clone()
            .try_into()
            .map_err(|e: toml::de::Error| SchemaError {
                file: file.to_string(),
                line: None,
                field: None,
                message: e.message().trim().to_string(),
            })
    }
}

/// The 1-based line of `span` in `text` and the dotted key there (`mesh.method`,
/// `region[2].colour`; a section name for an error on a table header).
fn locate(text: &str, span: std::ops::Range<usize>) -> (usize, Option<String>) {
    let start = floor_char(text, span.start.min(text.len()));
    let end = floor_char(text, span.end.clamp(start, text.len()));
    let line_no = text[..start].matches('\n').count() + 1;
    let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
    let line_end = text[start..].find('\n').map_or(text.len(), |i| start + i);
    let line = &text[line_start..line_end];
    if let Some(name) = header_name(line) {
        return (line_no, Some(name.to_string()));
    }
    let before = &text[line_start..start];
    let key = match before.rfind('=') {
        Some(eq) => last_word(&before[..eq]),
        None => last_word(&text[start..end]),
    };
    let section = section_above(&text[..line_start]);
    let field = match (section, key) {
        (Some(s), Some(k)) => Some(format!("{s}.{k}")),
        (Some(s), None) => Some(s),
        (None, k) => k,
    };
    (line_no, field)
}

fn floor_char(text: &str, mut i: usize) -> usize {
    while !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// `mesh` of a `[mesh]` line, `region` of a `[[region]]` line.
fn header_name(line: &str) -> Option<&str> {
    let l = line.trim_start();
    let inner = l.strip_prefix('[')?;
    let inner = inner.strip_prefix('[').unwrap_or(inner);
    let close = inner.find(']')?;
    Some(inner[..close].trim())
}

/// The last key-like word (letters, digits, `_`, `-`, `.`, quotes removed) of `s`.
fn last_word(s: &str) -> Option<String> {
    let t = s.trim_end().trim_end_matches(['"', '\'']);
    let w: String = t
        .chars()
        .rev()
        .take_while(|c| c.is_alphanumeric() || matches!(c, '_' | '-' | '.'))
        .collect::<Vec<_>>()
        .into_iter()
        .rev()
        .collect();
    (!w.is_empty()).then_some(w)
}

/// The section of the last table header in `above`: `mesh`, or `region[2]` for the third
/// `[[region]]`.
fn section_above(above: &str) -> Option<String> {
    let mut last: Option<(String, bool)> = None;
    let mut counts: Vec<(String, usize)> = Vec::new();
    for line in above.lines() {
        let Some(name) = header_name(line) else {
            continue;
        };
        let array = line.trim_start().starts_with("[[");
        if array {
            match counts.iter_mut().find(|(n, _)| n == name) {
                Some((_, c)) => *c += 1,
                None => counts.push((name.to_string(), 1)),
            }
        }
        last = Some((name.to_string(), array));
    }
    let (name, array) = last?;
    if array {
        let n = counts.iter().find(|(k, _)| *k == name).map_or(1, |c| c.1);
        Some(format!("{name}[{}]", n - 1))
    } else {
        Some(name)
    }
}

/// A key that is refused because its quantity has another key: deserialising it always fails
/// with a message naming the key to use.
pub trait MovedKey {
    /// The refused key, `section.key`.
    const KEY: &'static str;
    /// The key to use instead, with a word on why.
    const USE: &'static str;
}

/// A refused duplicate key (see [`MovedKey`]); never constructed.
#[derive(Debug, Clone)]
pub struct Refused<K>(PhantomData<K>);

impl<'de, K: MovedKey> Deserialize<'de> for Refused<K> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        de::IgnoredAny::deserialize(d)?;
        Err(de::Error::custom(format!(
            "{} is not accepted: {}",
            K::KEY,
            K::USE
        )))
    }
}

/// `contact.gap_um` duplicated the rest gap.
#[derive(Debug, Clone)]
pub struct ContactGap;
impl MovedKey for ContactGap {
    const KEY: &'static str = "contact.gap_um";
    const USE: &'static str = "the rest gap has one key, gap.nominal_um (in [gap])";
}

/// `drive.turns` duplicated the coil's turns.
#[derive(Debug, Clone)]
pub struct DriveTurns;
impl MovedKey for DriveTurns {
    const KEY: &'static str = "drive.turns";
    const USE: &'static str =
        "the number of turns has one key, coil.turns of the coil region (in [[region]])";
}

/// A table of named entries (`[materials.NAME]`, `[tolerances]`) in key order, the order in
/// which a `toml::Table` iterates them (so a document and its edited table agree).
#[derive(Debug, Clone)]
pub struct Named<T>(pub Vec<(String, T)>);

impl<T> Default for Named<T> {
    fn default() -> Self {
        Named(Vec::new())
    }
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for Named<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<T>(PhantomData<T>);
        impl<'de, T: Deserialize<'de>> Visitor<'de> for V<T> {
            type Value = Named<T>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a table of named entries")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut m: A) -> Result<Named<T>, A::Error> {
                let mut out = Vec::new();
                while let Some((k, v)) = m.next_entry::<String, T>()? {
                    out.push((k, v));
                }
                out.sort_by(|a, b| a.0.cmp(&b.0));
                Ok(Named(out))
            }
        }
        d.deserialize_map(V(PhantomData))
    }
}

/// The whole design file. Every section is optional here; the stage that needs one says so.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DesignFile {
    /// A name for reports.
    pub title: Option<String>,
    /// `[gap]`: the working gap, um.
    pub gap: Option<GapFile>,
    /// `[outer]`: the far-field boundary.
    pub outer: Option<OuterFile>,
    /// `[mesh]`: mesh controls, mm.
    pub mesh: Option<MeshFile>,
    /// `[materials.NAME]`: inline materials.
    pub materials: Option<Named<MaterialFile>>,
    /// `[[region]]`: the named regions.
    pub region: Option<Vec<RegionFile>>,
    /// `[spring]`.
    pub spring: Option<SpringFile>,
    /// `[moving]`.
    pub moving: Option<MovingFile>,
    /// `[contact]`.
    pub contact: Option<ContactFile>,
    /// `[carriage]`.
    pub carriage: Option<CarriageFile>,
    /// `[drive]`.
    pub drive: Option<DriveFile>,
    /// `[design]`: what the design loop sweeps.
    pub design: Option<DesignSectionFile>,
    /// `[tolerances]`: Monte Carlo spreads by dotted path.
    pub tolerances: Option<Named<ToleranceFile>>,
    /// `[requirements]`: requirement limits, read by `design::requirements`; any table is
    /// accepted here (the section has no typed schema yet).
    pub requirements: Option<toml::Table>,
    /// `[calibration]`: which targets `stiffact calibrate` fitted (read by the report).
    pub calibration: Option<CalibrationFile>,
    /// `[report]`: what the design report adds (lines along which B is plotted).
    pub report: Option<ReportFile>,
}

/// `[report]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReportFile {
    /// `[[report.lines]]`: B along each line, as a plot and a CSV, beside the mid-gap line.
    pub lines: Option<Vec<ReportLineFile>>,
}

/// One `[[report.lines]]`: a straight line in the r-z half-plane, mm.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReportLineFile {
    /// Name (file names and captions; letters, digits, `-`, `_`).
    pub name: String,
    /// Start [r, z], mm.
    pub from_mm: [f64; 2],
    /// End [r, z], mm.
    pub to_mm: [f64; 2],
    /// Samples along the line (default 201).
    pub points: Option<i64>,
}

/// `[calibration]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationFile {
    /// Target names (`contact_force_n`, `f1_hz`, ...) the file was calibrated on.
    pub fitted_targets: Vec<String>,
}

// ---------------------------------------------------------------------------------------------
// Geometry sections.

/// `[gap]`, um.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GapFile {
    /// Rest gap, um.
    pub nominal_um: f64,
    /// Smallest gap of the sweep range, um.
    pub min_um: f64,
    /// Largest gap of the sweep range, um.
    pub max_um: f64,
}

/// The far-field boundary condition (`outer.kind`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum OuterKind {
    /// A = 0 on the outer boundary (the default).
    #[default]
    Dirichlet,
    /// Open-boundary (asymptotic) condition.
    Asymptotic,
}

/// `[outer]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OuterFile {
    /// Extent of the air region, mm.
    pub extent_mm: f64,
    /// Boundary condition (default dirichlet).
    #[serde(default)]
    pub kind: OuterKind,
}

/// The meshing method (`mesh.method` in the file).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MeshMethod {
    /// Structured when every region edge is horizontal or vertical, else Delaunay; the default.
    Auto,
    /// Graded tensor-product mesh (rectangles and axis-aligned polygons only).
    Structured,
    /// Constrained Delaunay triangulation with refinement (spade); any straight-edged polygon.
    Delaunay,
}

impl MeshMethod {
    /// The name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            MeshMethod::Auto => "auto",
            MeshMethod::Structured => "structured",
            MeshMethod::Delaunay => "delaunay",
        }
    }

    /// Parses a name used in files and on the command line.
    pub fn from_name(s: &str) -> Option<MeshMethod> {
        match s {
            "auto" => Some(MeshMethod::Auto),
            "structured" => Some(MeshMethod::Structured),
            "delaunay" => Some(MeshMethod::Delaunay),
            _ => None,
        }
    }
}

/// `[mesh]`, mm.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshFile {
    /// Global element size inside the device, mm.
    pub size_mm: f64,
    /// Element layers across the gap.
    pub gap_layers: i64,
    /// Growth rate of element sizes.
    pub growth: f64,
    /// Element size at edges and corners, mm (default size / 10).
    pub fine_size_mm: Option<f64>,
    /// Largest element size in the far air, mm (default 10 x size).
    pub far_size_mm: Option<f64>,
    /// Factor on every size (default 1).
    pub refine: Option<f64>,
    /// Node budget.
    pub max_nodes: Option<i64>,
    /// The mesher (default auto).
    pub method: Option<MeshMethod>,
    /// Relative error of force and flux linkage the mesh is adapted to (the sizes above are
    /// then the start mesh); absent: the default tolerance
    /// ([`crate::geometry::DEFAULT_TARGET_ERROR`]) from a start mesh 6x coarser than the sizes.
    pub target_error: Option<f64>,
    /// `false`: no adaptation, the sizes as given (the one opt-out of error control; `true` is
    /// the default and may be written).
    pub adapt: Option<bool>,
}

/// `[materials.NAME]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialFile {
    /// Relative permeability (linear law).
    pub mu_r: Option<f64>,
    /// (H A/m, B T) pairs (nonlinear law).
    pub bh: Option<Vec<[f64; 2]>>,
    /// Built-in material whose mechanical and electrical constants are copied.
    pub like: Option<String>,
    /// kg/m^3.
    pub density_kg_m3: Option<f64>,
    /// GPa.
    pub youngs_modulus_gpa: Option<f64>,
    /// Poisson's ratio.
    pub poisson: Option<f64>,
    /// MPa.
    pub yield_strength_mpa: Option<f64>,
    /// MPa.
    pub fatigue_strength_mpa: Option<f64>,
    /// ohm m.
    pub resistivity_ohm_m: Option<f64>,
    /// Where the data come from.
    pub source: Option<String>,
}

/// A coordinate in the file: a number (mm) or a string such as `"3.0 + g"` (g, the gap, in mm).
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub enum CoordFile {
    /// A fixed coordinate, mm.
    Num(f64),
    /// An expression in the gap g.
    Expr(String),
}

/// `coil = { ... }` of a region.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoilFile {
    /// Number of turns (the one key for them).
    pub turns: Option<f64>,
    /// Wire diameter, mm.
    pub wire_diameter_mm: Option<f64>,
    /// Coil resistance, ohm.
    pub resistance_ohm: Option<f64>,
}

/// `[[region]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegionFile {
    /// Region name.
    pub name: String,
    /// Material name.
    pub material: String,
    /// [r0, r1, z0, z1], mm.
    pub rect: Option<Vec<CoordFile>>,
    /// [[r, z], ...], mm.
    pub polygon: Option<Vec<Vec<CoordFile>>>,
    /// The coil of this region.
    pub coil: Option<CoilFile>,
    /// Optional statement; checked against the coordinates.
    pub moving: Option<bool>,
    /// Rounded corners.
    pub fillets: Option<Vec<FilletFile>>,
    /// Eddy currents in this region (transient solver; default true): false models a
    /// laminated or slotted part. Ignored by the magnetostatic solver.
    pub eddy: Option<bool>,
}

/// One fillet of a region.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FilletFile {
    /// Vertex index (rectangles: corners counter-clockwise from (r0, z0)).
    pub corner: i64,
    /// Radius, mm.
    pub radius_mm: f64,
    /// Straight segments per quarter turn of arc (default 16).
    pub segments: Option<i64>,
}

// ---------------------------------------------------------------------------------------------
// Mechanics sections (defaults and origins: `mechanics::input`).

/// `spring.kind`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SpringKind {
    /// Straight radial arms between hub and ring.
    Cross,
    /// `[[spring.arm]]` polylines.
    Polyline,
}

/// `[spring]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct SpringFile {
    pub kind: Option<SpringKind>,
    pub material: Option<String>,
    pub youngs_modulus_gpa: Option<f64>,
    pub poisson: Option<f64>,
    pub proof_strength_mpa: Option<f64>,
    pub fatigue_strength_mpa: Option<f64>,
    pub tensile_strength_mpa: Option<f64>,
    pub density_kg_m3: Option<f64>,
    pub hub_radius_mm: Option<f64>,
    pub ring_radius_mm: Option<f64>,
    pub arm_width_mm: Option<f64>,
    pub thickness_mm: Option<f64>,
    pub arms: Option<f64>,
    pub elements_per_segment: Option<f64>,
    pub shear_deformation: Option<bool>,
    pub axial_stiffness_n_per_m: Option<f64>,
    /// `[[spring.arm]]` polyline arms.
    pub arm: Option<Vec<ArmFile>>,
}

/// `[[spring.arm]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmFile {
    /// [[x, y], ...], mm.
    pub points_mm: Vec<Vec<f64>>,
    /// Arm width, mm (default spring.arm_width_mm).
    pub width_mm: Option<f64>,
    /// Arm thickness, mm (default spring.thickness_mm).
    pub thickness_mm: Option<f64>,
}

/// `[moving]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct MovingFile {
    pub regions: Option<Vec<String>>,
    pub extra_mass_g: Option<f64>,
    pub mass_g: Option<f64>,
    pub diametral_inertia_kg_mm2: Option<f64>,
    pub shaft_diameter_mm: Option<f64>,
    pub tip_height_mm: Option<f64>,
    pub shaft_youngs_modulus_gpa: Option<f64>,
    pub shaft_poisson: Option<f64>,
    pub damping_ratio: Option<f64>,
}

/// Shape of the shaft's contact end (`contact.tip_shape`: "flat" or "sphere").
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TipShape {
    /// Flat end face of the shaft's diameter, full-face contact; the carriage holds the tip's
    /// rotation.
    Flat,
    /// Crowned (spherical) tip of `tip_radius_m`: Hertz point contact, tip free to rotate.
    Sphere,
}

/// How to read the paper's Eq. 10, F = K(z) (N I)^2 / (2 mu0) - k z, where z is used both
/// for the gap (in K) and for the spring deflection (`contact.eq10_reading`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Eq10Reading {
    /// Physically consistent: K at the remaining gap g0 - c, spring force at the travelled
    /// clearance c (default).
    RemainingGap,
    /// Literal, z = the remaining gap g0 - c in both terms.
    LiteralRemainingGap,
    /// Literal, z = the rest gap g0 in both terms (the plate not yet moved).
    LiteralRestGap,
}

/// `[contact]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct ContactFile {
    /// Refused: the rest gap is `gap.nominal_um`.
    pub gap_um: Option<Refused<ContactGap>>,
    pub clearance_um: Option<f64>,
    pub tip_shape: Option<TipShape>,
    pub tip_radius_mm: Option<f64>,
    /// Land radius of the flat end face, mm (calibration DOF, `mechanics::contact`).
    pub face_radius_mm: Option<f64>,
    pub friction_coefficient: Option<f64>,
    pub tip_youngs_modulus_gpa: Option<f64>,
    pub tip_poisson: Option<f64>,
    pub carriage_youngs_modulus_gpa: Option<f64>,
    pub carriage_poisson: Option<f64>,
    pub radius_from_pivot_mm: Option<f64>,
    pub eq10_reading: Option<Eq10Reading>,
    pub airflow_amplitude_nm: Option<f64>,
    pub loss_factor: Option<f64>,
}

/// `[carriage]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct CarriageFile {
    pub inertia_kg_m2: Option<f64>,
    pub equivalent_mass_kg: Option<f64>,
    pub head_radius_mm: Option<f64>,
    pub own_mode_hz: Option<f64>,
    pub own_damping_ratio: Option<f64>,
}

/// `[drive]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct DriveFile {
    pub supply_voltage_v: Option<f64>,
    pub coil_resistance_ohm: Option<f64>,
    /// Refused: the turns are the coil region's `coil.turns`.
    pub turns: Option<Refused<DriveTurns>>,
    pub operating_current_a: Option<f64>,
    pub series_resistance_ohm: Option<f64>,
    pub contact_current_a: Option<f64>,
    pub sine_frequency_hz: Option<f64>,
    pub sine_amplitude_a: Option<f64>,
    pub hold_ms: Option<f64>,
}

// ---------------------------------------------------------------------------------------------
// Design-loop sections.

/// `design.element_order`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ElementOrder {
    /// 3-node triangles.
    Linear,
    /// 6-node triangles (the default).
    Quadratic,
}

/// `[design]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DesignSectionFile {
    /// Magnetic sweep gaps, um.
    pub sweep_gaps_um: Option<Vec<f64>>,
    /// Magnetic sweep currents, A.
    pub sweep_currents_a: Option<Vec<f64>>,
    /// Element order (default quadratic).
    pub element_order: Option<ElementOrder>,
    /// Factor on every mesh size of `[mesh]` (default 1).
    pub mesh_scale: Option<f64>,
}

/// A tolerance's distribution (`distribution` in `[tolerances]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DistributionKind {
    /// Normal, `sigma` (the default).
    #[default]
    Normal,
    /// Uniform, `half_width`.
    Uniform,
}

/// One entry of `[tolerances]`: `"path" = { distribution = "normal", sigma = 1.0 }`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ToleranceFile {
    /// Default normal.
    #[serde(default)]
    pub distribution: DistributionKind,
    /// Standard deviation (normal), file units.
    pub sigma: Option<f64>,
    /// Half width (uniform), file units.
    pub half_width: Option<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_parse_gives_the_texts_sections_and_its_errors_their_line() {
        let text = crate::design::validation::PROTOTYPE_TOML;
        let (doc, table) = DesignFile::parse(text, "p.toml").unwrap();
        let from_text = DesignFile::from_text(text, "p.toml").unwrap();
        assert_eq!(format!("{doc:?}"), format!("{from_text:?}"));
        assert_eq!(table, toml::from_str::<toml::Table>(text).unwrap());
        // a schema error (found on the table, which has no lines) still names its line
        let e = DesignFile::parse("title = \"x\"\n\n[sprng]\narms = 4\n", "f.toml").unwrap_err();
        assert_eq!(
            (e.line, e.field.as_deref()),
            (Some(3), Some("sprng")),
            "{e}"
        );
        // and so does a syntax error
        let e = DesignFile::parse("title = \"x\"\n[gap\n", "f.toml").unwrap_err();
        assert_eq!(e.line, Some(2), "{e}");
    }

    #[test]
    fn a_misspelt_section_is_refused_naming_line_and_key() {
        let e =
            DesignFile::from_text("title = \"x\"\n\n[sprng]\narms = 4\n", "f.toml").unwrap_err();
        assert_eq!(e.line, Some(3), "{e}");
        assert_eq!(e.field.as_deref(), Some("sprng"));
        let msg = e.to_string();
        assert!(msg.contains("f.toml") && msg.contains("sprng"), "{msg}");
    }

    #[test]
    fn a_misspelt_key_is_refused_naming_line_section_and_key() {
        let e = DesignFile::from_text(
            "[mesh]\nsize_mm = 1\ngap_layers = 2\ngrowth = 1.2\nsizee_mm = 1\n",
            "f.toml",
        )
        .unwrap_err();
        assert_eq!(e.line, Some(5), "{e}");
        assert_eq!(e.field.as_deref(), Some("mesh.sizee_mm"));
        assert!(e.to_string().contains("sizee_mm"), "{e}");
    }

    #[test]
    fn duplicate_keys_are_refused_naming_the_key_to_use() {
        let e = DesignFile::from_text("[contact]\nclearance_um = 50\ngap_um = 62.4\n", "f.toml")
            .unwrap_err();
        assert_eq!(e.line, Some(3), "{e}");
        assert_eq!(e.field.as_deref(), Some("contact.gap_um"));
        assert!(e.to_string().contains("gap.nominal_um"), "{e}");
        let e = DesignFile::from_text("[drive]\nturns = 252\n", "f.toml").unwrap_err();
        assert!(e.to_string().contains("coil.turns"), "{e}");
    }

    #[test]
    fn keys_of_arrays_of_tables_are_named_by_index() {
        let text = "[[region]]\nname = \"a\"\nmaterial = \"air\"\n[[region]]\nname = \"b\"\n\
                    material = \"air\"\ncolour = \"red\"\n";
        let e = DesignFile::from_text(text, "f").unwrap_err();
        assert_eq!(e.field.as_deref(), Some("region[1].colour"), "{e}");
        let e = DesignFile::from_text("[mesh]\nmethod = \"voronoi\"\n", "f").unwrap_err();
        assert_eq!(e.field.as_deref(), Some("mesh.method"), "{e}");
    }

    #[test]
    fn named_tables_are_in_key_order_like_a_toml_table() {
        let d = DesignFile::from_text(
            "[tolerances]\n\"z.a\" = { sigma = 1 }\n\"a.b\" = { distribution = \"uniform\", half_width = 2 }\n",
            "f",
        )
        .unwrap();
        let t = d.tolerances.unwrap();
        assert_eq!(t.0[0].0, "a.b");
        assert_eq!(t.0[0].1.distribution, DistributionKind::Uniform);
        assert_eq!(t.0[1].0, "z.a");
    }
}
